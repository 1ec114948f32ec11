"""The Zenoh flags every command that opens a session shares, and their checks, without importing zenoh.

:func:`add_zenoh_arguments` adds ``--mode``, ``--connect``, ``--listen``, ``--zenoh-config``, ``--mission`` and
``--multicast-scouting``; :mod:`comms.zenoh_config` turns them into a Zenoh config. This module imports no
Zenoh, so that ``hrt --help`` builds every parser without loading it.
"""

from __future__ import annotations

import argparse
import ipaddress
import re

from hrt.errors import UserInputError

MODES = ("peer", "client", "router")
DEFAULT_MISSION = "default"
PROTOCOLS = ("tcp", "udp", "quic", "tls", "unixsock-stream")

_HOSTNAME = re.compile(r"^(?=.{1,253}$)([A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*$")
_MISSION = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def validate_endpoint(endpoint: str) -> str:
    """``endpoint`` unchanged if it is a Zenoh locator hrt accepts; UserInputError naming it otherwise.

    Zenoh's optional metadata and config suffixes (``?...``, ``#...``) are passed through unchecked.
    """
    locator = re.split(r"[?#]", endpoint, maxsplit=1)[0]
    protocol, sep, address = locator.partition("/")
    if not sep or protocol not in PROTOCOLS:
        raise UserInputError(
            f"malformed endpoint {endpoint!r}: expected PROTOCOL/HOST:PORT with PROTOCOL one of {', '.join(PROTOCOLS)}"
        )
    if protocol == "unixsock-stream":
        if not address:
            raise UserInputError(f"malformed endpoint {endpoint!r}: expected unixsock-stream/PATH")
        return endpoint
    host, colon, port = address.rpartition(":")
    if not colon or not host:
        raise UserInputError(f"malformed endpoint {endpoint!r}: expected {protocol}/HOST:PORT")
    if not (port.isdigit() and 1 <= int(port) <= 65535):
        raise UserInputError(f"malformed endpoint {endpoint!r}: port must be 1-65535, got {port!r}")
    if host.startswith("[") and host.endswith("]"):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            raise UserInputError(f"malformed endpoint {endpoint!r}: {host} is not an IPv6 address") from None
    elif not _is_ipv4(host) and (host.replace(".", "").isdigit() or not _HOSTNAME.match(host)):
        raise UserInputError(f"malformed endpoint {endpoint!r}: {host!r} is neither an IP address nor a host name")
    return endpoint


def _is_ipv4(host: str) -> bool:
    try:
        ipaddress.IPv4Address(host)
    except ValueError:
        return False
    return True


def validate_mission(mission: str) -> str:
    """``mission`` unchanged if it can be one chunk of a key (letters, digits, ``_ . -``); UserInputError otherwise."""
    if not _MISSION.match(mission):
        raise UserInputError(f"bad mission name {mission!r}: use 1-64 letters, digits, '_', '.' or '-'")
    return mission


def endpoint_arg(text: str) -> str:
    """An argparse type: a checked endpoint, or the check's message as the flag's error."""
    try:
        return validate_endpoint(text)
    except UserInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def mission_arg(text: str) -> str:
    """An argparse type: a checked mission name, or the check's message as the flag's error."""
    try:
        return validate_mission(text)
    except UserInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_zenoh_arguments(parser: argparse.ArgumentParser, default_mode: str = "peer") -> argparse.ArgumentParser:
    """Add the Zenoh flags to ``parser`` (in their own group) and return it."""
    group = parser.add_argument_group("Zenoh")
    group.add_argument("--mode", choices=MODES, default=None, help=f"Zenoh session mode (default: {default_mode})")
    group.add_argument(
        "--connect", metavar="EP", action="append", default=[], type=endpoint_arg,
        help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)",
    )
    group.add_argument(
        "--listen", metavar="EP", action="append", default=[], type=endpoint_arg,
        help="endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)",
    )
    group.add_argument("--zenoh-config", metavar="FILE", default=None, help="Zenoh JSON5 config file; flags override it")
    group.add_argument(
        "--mission", metavar="NAME", default=DEFAULT_MISSION, type=mission_arg,
        help=f"mission name: every key lives under hrt/NAME/ (default: {DEFAULT_MISSION})",
    )
    group.add_argument(
        "--multicast-scouting", action="store_true",
        help="find other sessions by UDP multicast on the LAN (off by default)",
    )
    parser.set_defaults(zenoh_default_mode=default_mode)
    return parser


