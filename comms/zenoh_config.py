"""Zenoh configuration for every command that opens a session: the shared flags, the config they build, and opening.

Flags (:func:`add_zenoh_arguments`): ``--mode {peer,client,router}``, ``--connect EP`` and ``--listen EP``
(repeatable), ``--zenoh-config FILE`` (a Zenoh JSON5 config file), ``--mission NAME`` (the key space is
``hrt/<mission>/``, default ``default``) and ``--multicast-scouting``.

How a config is made (:func:`config_from_args`): the file if one is given, else Zenoh's defaults; then hrt's two
choices, then the flags, which win over the file.

* Multicast scouting is off unless ``--multicast-scouting`` is given or the file sets
  ``scouting/multicast/enabled`` itself: a test machine must not find strangers' sessions on the LAN, and nodes of
  one mission meet through ``--connect``/``--listen`` (the launcher's embedded router on loopback by default).
* The link lease is 1 s with 4 keep-alives per lease (Zenoh's default is 10 s), so that a node that hangs is seen
  gone within about a second (STACK.md, liveliness); a file that sets its own lease keeps it.

Endpoints are checked before Zenoh sees them (``tcp/127.0.0.1:7447``, ``udp/[::1]:7447``, ``tls/host:7447``,
``quic/...``, ``unixsock-stream/PATH``), and :func:`open_session` turns Zenoh's errors (a port already taken, an
unreachable router) into :class:`hrt.errors.UserInputError` with one line naming the endpoint or the file.
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from comms.zenoh_flags import (  # noqa: F401  (the flags live apart: a parser builds without zenoh)
    DEFAULT_MISSION, MODES, PROTOCOLS, add_zenoh_arguments, validate_endpoint, validate_mission,
)
from hrt.errors import UserInputError

LEASE_MS = 1000
KEEP_ALIVE_PER_LEASE = 4
_ZENOH_DEFAULT_LEASE_MS = 10000

if TYPE_CHECKING:  # zenoh is imported where a config is built, so that adding the flags to a parser stays light
    import zenoh


def load_config_file(path: str | Path) -> zenoh.Config:
    """The Zenoh config in a JSON5 file; UserInputError naming the file if it cannot be read."""
    import zenoh

    path = Path(path)
    if not path.is_file():
        raise UserInputError(f"Zenoh config file {str(path)!r} does not exist")
    try:
        return zenoh.Config.from_file(str(path))
    except zenoh.ZError as exc:
        raise UserInputError(f"bad Zenoh config file {str(path)!r}: {_explain_file_error(exc)}") from None


def build_config(
    mode: str | None = None,
    connect: Iterable[str] = (),
    listen: Iterable[str] = (),
    config_file: str | Path | None = None,
    multicast_scouting: bool = False,
    default_mode: str = "peer",
) -> zenoh.Config:
    """A Zenoh config from the file (if any), hrt's defaults (see the module docstring), then these settings."""
    import zenoh

    if mode is not None and mode not in MODES:
        raise UserInputError(f"bad Zenoh mode {mode!r}: expected one of {', '.join(MODES)}")
    connect = [validate_endpoint(e) for e in connect]
    listen = [validate_endpoint(e) for e in listen]
    config = load_config_file(config_file) if config_file is not None else zenoh.Config()
    from_file = config_file is not None
    if multicast_scouting:
        config.insert_json5("scouting/multicast/enabled", "true")
    elif _get(config, "scouting/multicast/enabled") is None:  # None: the file did not choose
        config.insert_json5("scouting/multicast/enabled", "false")
    if _get(config, "transport/link/tx/lease") == _ZENOH_DEFAULT_LEASE_MS:
        config.insert_json5("transport/link/tx/lease", str(LEASE_MS))
        config.insert_json5("transport/link/tx/keep_alive", str(KEEP_ALIVE_PER_LEASE))
    if mode is not None or not from_file:
        config.insert_json5("mode", json.dumps(mode or default_mode))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(connect))
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(listen))
    return config


def config_from_args(args: argparse.Namespace) -> zenoh.Config:
    """The Zenoh config that the flags of :func:`add_zenoh_arguments` describe."""
    return build_config(
        mode=args.mode,
        connect=args.connect,
        listen=args.listen,
        config_file=args.zenoh_config,
        multicast_scouting=args.multicast_scouting,
        default_mode=getattr(args, "zenoh_default_mode", "peer"),
    )


def embedded_router_config(listen: list[str]) -> zenoh.Config:
    """The launcher's in-process router: mode router on ``listen``, multicast scouting off, hrt's lease."""
    if not listen:
        raise UserInputError("an embedded router needs at least one --listen endpoint")
    return build_config(mode="router", listen=listen)


def client_config(connect: list[str]) -> zenoh.Config:
    """A client that reaches the mission only through the routers at ``connect``."""
    if not connect:
        raise UserInputError("a client needs at least one --connect endpoint")
    return build_config(mode="client", connect=connect)


def open_session(config: zenoh.Config) -> zenoh.Session:
    """``zenoh.open(config)``, with Zenoh's errors turned into one-line UserInputErrors naming the endpoint.

    The caller owns the session: use it as a context manager (``with open_session(c) as session:``).
    """
    import zenoh

    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        raise UserInputError(_explain_open_error(config, exc)) from None


def _explain_open_error(config: zenoh.Config, exc: Exception) -> str:
    text = _clean(exc)
    bound = re.search(r"bound to (\S+?):?\s*\[", text)
    if "Address already in use" in text or "address in use" in text.lower():
        endpoint = bound.group(1) if bound else ", ".join(_as_list(_get(config, "listen/endpoints")))
        return f"cannot listen on {endpoint}: the address is already in use (another hrt mission or router?)"
    if "Unable to connect to any of" in text:
        listed = _as_list(_get(config, "connect/endpoints"))
        endpoints = ", ".join(listed)
        answering = [e for e in listed if _tcp_answers(e)]
        if answering:  # something listens there, yet no session: a secured router that refused the login
            return (f"the Zenoh router at {', '.join(answering)} refused the session: is it secured? Log in with the "
                    f"mission's --credentials FILE and --user (operator, robot or world), the ones its router was "
                    f"started with")
        return f"cannot reach a Zenoh router at {endpoints or 'the configured endpoints'}: is it running?"
    if bound is not None:
        return f"cannot listen on {bound.group(1)}: {text}"
    return f"cannot open a Zenoh session: {text}"


def _tcp_answers(endpoint: str, timeout_s: float = 0.5) -> bool:
    """Whether a TCP connection to ``tcp/HOST:PORT`` is accepted (other protocols: not known, False)."""
    import socket

    match = re.fullmatch(r"tcp/\[?([^\]]+?)\]?:(\d+)(#.*)?", endpoint)
    if match is None:
        return False
    try:
        with socket.create_connection((match.group(1), int(match.group(2))), timeout=timeout_s):
            return True
    except OSError:
        return False


def _get(config: zenoh.Config, key: str) -> object:
    # Config.get_json returns the value as JSON text.
    return json.loads(config.get_json(key))


def _as_list(value: object) -> list[str]:
    if isinstance(value, list):
        return [str(v) for v in value]
    if isinstance(value, dict):  # per-mode endpoints: {"router": [...], "peer": [...]}
        return [str(v) for values in value.values() for v in values]
    return []


def _explain_file_error(exc: Exception) -> str:
    text = _clean(exc)
    serde = re.search(r'msg: "(.*?)", location: Some\(Location \{ line: (\d+), column: (\d+)', text)
    if serde:  # an unknown or mistyped key
        message, line, column = serde.groups()
        return f"{message.split(', expected one of')[0]} (line {line}, column {column})".replace("`", "'")
    syntax = re.search(r"--> (\d+):(\d+).*= (.+)$", text)
    if syntax:  # JSON5 that does not parse
        line, column, message = syntax.groups()
        return f"{message} (line {line}, column {column})"
    return text


def _clean(exc: Exception) -> str:
    # Zenoh's messages end with " at /path/to/source.rs:61." and may span lines: keep the first, without the path.
    text = " ".join(str(exc).split())
    return re.sub(r"\s+at\s+\S+\.rs:\d+\.?", "", text).strip(" .") or type(exc).__name__
