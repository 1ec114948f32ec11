"""``hrt console``: the operator console, connected to a running mission over Zenoh.

By default it is a Zenoh client of the mission launcher's router at ``tcp/127.0.0.1:7447``; ``--connect EP``
(repeatable), ``--mode`` and ``--zenoh-config FILE`` point it elsewhere, ``--mission NAME`` picks the key space.
When the mission's credentials file exists, now or once the mission writes it (``--credentials FILE``, default
:func:`comms.zenoh_auth.default_credentials_path`), it logs in as ``--operator NAME`` with that user's password;
without one it connects without credentials (a mission that has none). If nothing answers at start, the console
still runs: every order says that no mission is reachable and nothing is sent, and it keeps trying to connect.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hrt.errors import UserInputError

HELP = "the operator console: watch, pause, resume, re-task and stop the robots of a live mission"
DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
DEFAULT_OPERATOR = "operator"


def _timeout(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--ack-timeout must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and 0 < value <= 60):
        raise argparse.ArgumentTypeError(f"--ack-timeout must be more than 0 and at most 60 s, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from comms.zenoh_config import add_zenoh_arguments

    parser.add_argument("--operator", default=DEFAULT_OPERATOR, metavar="NAME",
                        help=f"who gives the orders: named in every command and, with credentials, the user to log in as (default {DEFAULT_OPERATOR})")
    parser.add_argument("--script", metavar="FILE", default=None,
                        help="run the commands of FILE without a terminal (with wait S and expect ROBOT MODE [within S])")
    parser.add_argument("--credentials", metavar="FILE", default=None,
                        help="the mission's credentials file (default: the one hrt mission writes for --mission, if it exists)")
    parser.add_argument("--ack-timeout", metavar="S", type=_timeout, default=2.0,
                        help="seconds a targeted robot has to answer before the console says it did not (default 2)")
    add_zenoh_arguments(parser, default_mode="client")


def run(args: argparse.Namespace) -> int:
    from comms.zenoh_auth import apply_settings, client_auth_settings, default_credentials_path, load_credentials
    from comms.live_node import settle_heap
    from comms.zenoh_bus import ZenohBus
    from comms.zenoh_config import config_from_args
    from hrt.clock import WallClock
    from hrt.envelope import EnvelopeCodec
    from hrt.keys import check_chunk
    from hrt.messages import MESSAGE_TYPES
    from human_interface.console import run_console

    try:
        check_chunk(args.operator, "operator name")
    except ValueError as exc:
        raise UserInputError(str(exc)) from None
    if args.script is not None:  # a file, or anything readable that is not a folder (/dev/stdin, a pipe)
        script = Path(args.script)
        if not script.exists():
            raise UserInputError(f"script {args.script!r} does not exist")
        if script.is_dir():
            raise UserInputError(f"script {args.script!r} is a directory, not a file of commands")
    if not args.connect and args.zenoh_config is None:
        args.connect = [DEFAULT_CONNECT]
    credentials_path = Path(args.credentials) if args.credentials else default_credentials_path(args.mission)

    def operators_credentials():
        credentials = load_credentials(credentials_path)
        if credentials.user(args.operator).role != "operator":
            raise UserInputError(f"user {args.operator!r} in {str(credentials_path)!r} is not an operator")
        return credentials

    # a console started before its mission finds the credentials hrt mission writes once it starts: looked for
    # again at each try to connect
    found = [operators_credentials() if args.credentials or credentials_path.exists() else None]

    def connect() -> ZenohBus:
        if found[0] is None and credentials_path.exists():
            found[0] = operators_credentials()
        credentials = found[0]
        config = config_from_args(args)
        if credentials is not None:
            apply_settings(config, client_auth_settings(credentials, args.operator))
        return ZenohBus.open(config, args.mission, EnvelopeCodec(MESSAGE_TYPES), sender=args.operator,
                             clock=WallClock(speed=1.0))

    where = ", ".join(args.connect) if args.connect else f"the routers of {args.zenoh_config}"
    try:
        bus = connect()
    except UserInputError as exc:
        # a secured router refuses a session without credentials just as a missing one would: say which it may be
        login = "" if found[0] is not None else (
            f"; and no credentials were found for mission {args.mission!r} at {str(credentials_path)!r}: a secured "
            "mission wants them (is the mission name right? or give --credentials FILE)")
        print(f"hrt console: {exc} (orders are not sent until it answers){login}", flush=True)
        bus = None
    settle_heap()
    try:
        return run_console(bus, None, args.operator, script=args.script, ack_timeout_s=args.ack_timeout,
                           link_up=session_reaches_others, connect=connect, where=where)
    finally:
        if bus is not None:
            bus.close()


def session_reaches_others(bus) -> bool:
    """The Zenoh session under ``bus`` has a router or a peer now."""
    info = bus.session.info
    return bool(list(info.routers_zid()) or list(info.peers_zid()))
