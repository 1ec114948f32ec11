"""A mission's Zenoh router as a process of its own: ``python -m comms.router --listen EP [--credentials FILE]``.

``hrt mission`` starts it when the mission is secured (the default): the router checks every session's user and
password and applies the access rules of :mod:`comms.zenoh_auth` (only operators may put commands). Zenoh
reports each refused message only in the router's own log, so this process runs with the access-control log on
(``RUST_LOG`` is set by the launcher). That log also has a line for every allowed message, so with
``--credentials`` the process reads its own output (:class:`AclLogFilter`) and passes on only summaries of the
refusals, and any other line, to its standard output: a file that the launcher reads, counts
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
    if args.credentials and "RUST_LOG" not in os.environ:
        # the refusals are only in Zenoh's access-control log: on for a secured router started by hand too
        from comms.zenoh_auth import ACL_LOG_FILTER

        os.environ["RUST_LOG"] = ACL_LOG_FILTER
        os.environ.setdefault("NO_COLOR", "1")  # plain lines, as the summary reads them
    summary = AclLogFilter.install() if args.credentials else None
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
    finally:
        if summary is not None:
            summary.close()
    return 0


PIPE_BYTES = 1 << 20
READ_EVERY_S = 0.05


def _widen(fd: int) -> None:
    """Give the pipe room for a burst of log lines (Zenoh writes its log from its routing threads: a full pipe
    would hold them up until the reader caught up). Linux only; elsewhere the default size stays."""
    import fcntl

    try:
        fcntl.fcntl(fd, getattr(fcntl, "F_SETPIPE_SZ", 1031), PIPE_BYTES)
    except OSError:
        pass


class AclLogFilter:
    """This process's standard output and error through a pipe that a thread reads: Zenoh's access-control lines
    become :class:`comms.zenoh_auth.AclLogSummary` counts (written every ``every_s``), everything else is passed
    on to where the output went (the launcher's ``router.log``).

    The thread reads what has gathered every ``READ_EVERY_S``, not as each line comes: Zenoh writes a line for
    every message it routes (two or three for an ack), and a reader woken for each took a third of the router's
    CPU and, in a ``pause all`` to fifty robots, the cores the acks needed (bench/bench_console.py). The pipe is
    widened to hold far more than gathers meanwhile.
    """

    def __init__(self, every_s: float = 0.2) -> None:
        from comms.zenoh_auth import AclLogSummary

        self.every_s = every_s
        self.summary = AclLogSummary()
        self._out = os.dup(1)
        read, write = os.pipe()
        _widen(write)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(write, 1)
        os.dup2(write, 2)
        os.close(write)
        self._read = read
        self._thread = threading.Thread(target=self._pump, name="acl-log", daemon=True)
        self._thread.start()

    @classmethod
    def install(cls) -> "AclLogFilter":
        return cls()

    def _write(self, lines: list[str]) -> None:
        if lines:
            os.write(self._out, ("\n".join(lines) + "\n").encode())

    def _pump(self) -> None:
        import select
        import time

        pending = b""
        last = time.monotonic()
        ended = False
        while not ended:
            time.sleep(READ_EVERY_S)
            for _ in range(4):  # what gathered meanwhile (a full pipe at most a few times over), then sleep again
                if not select.select([self._read], [], [], 0)[0]:
                    break
                chunk = os.read(self._read, PIPE_BYTES)
                if not chunk:
                    ended = True  # every writer closed: the process is ending
                    break
                pending += chunk
            *lines, pending = pending.split(b"\n")
            self._write([out for line in lines if (out := self.summary.feed(line.decode(errors="replace")))])
            if time.monotonic() - last >= self.every_s:
                last = time.monotonic()
                self._write(self.summary.summary())
        self._write([pending.decode(errors="replace")] if pending else [])
        self._write(self.summary.summary())

    def close(self) -> None:
        """Write what is left: restore the real output (the pipe ends) and wait for the reader's last summary."""
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(self._out, 1)
        os.dup2(self._out, 2)
        self._thread.join(timeout=5.0)


if __name__ == "__main__":
    sys.exit(main())
