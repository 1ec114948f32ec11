"""A mission's Zenoh router as a process of its own: ``python -m comms.router --listen EP [--credentials FILE]``.

``hrt mission`` starts it when the mission is secured (the default): the router checks every session's user and
password and applies the access rules of :mod:`comms.zenoh_auth` (only operators may put commands). Zenoh
reports each refused message only in the router's own log, so this process runs with the access-control log on
(``RUST_LOG`` is set by the launcher) and its standard output goes to a file that the launcher reads, counts
(:func:`comms.zenoh_auth.count_denials`) and reports to the operator on the mission log. It prints ``ready`` once
it listens, and ends on SIGTERM or SIGINT.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading


def main(argv: list[str] | None = None) -> int:
    import zenoh

    from comms.zenoh_auth import apply_settings, load_credentials, router_auth_settings
    from comms.zenoh_config import embedded_router_config, open_session
    from hrt.errors import UserInputError

    parser = argparse.ArgumentParser(prog="python -m comms.router", description=__doc__.splitlines()[0])
    parser.add_argument("--listen", action="append", required=True, metavar="EP")
    parser.add_argument("--credentials", default=None, metavar="FILE")
    args = parser.parse_args(argv)
    zenoh.init_log_from_env_or("error")
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    try:
        config = embedded_router_config(args.listen)
        if args.credentials:
            apply_settings(config, router_auth_settings(load_credentials(args.credentials)))
        parent = os.environ.get("HRT_LAUNCHER_PID", "")
        with open_session(config):
            print("ready", flush=True)
            while not stop.wait(0.5):
                if parent.isdigit() and os.getppid() != int(parent):
                    break  # the launcher is gone: so is its mission
    except UserInputError as exc:
        print(f"router: error: {exc}", file=sys.stderr, flush=True)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
