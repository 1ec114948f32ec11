"""The ``hrt`` command line: the composition root of the project.

Each subcommand lives in a module of its own that exposes ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``. Those modules import their heavy adapters (zenoh, pymavlink, jsbsim, terminal
libraries) inside ``run``, so ``hrt --help`` and ``hrt theory`` stay light.

A user's mistake (:class:`hrt.errors.UserInputError`, or a bad flag) prints one line naming the problem and
exits with code 2, without a traceback. A reader that goes away (``hrt tree | head -1``) ends any command
quietly with exit code 141, as a shell reports a program killed by SIGPIPE (see :func:`main`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import threading
from typing import Sequence

from hrt import __version__
from hrt.errors import UserInputError

# name -> module implementing it. Order is the order of `hrt --help`.
COMMANDS: dict[str, str] = {
    "theory": "hrt.commands.theory",
    "experiment": "hrt.commands.experiment",
    "sweep": "hrt.commands.sweep",
    "tree": "hrt.commands.tree",
    "uav": "vehicles.uav.command",
    "mission": "hrt.commands.mission",
    "run-mission": "hrt.commands.run_mission",
    "console": "human_interface.command",
    "world": "hrt.commands.world",
    "robot": "hrt.commands.robot",
    "log": "hrt.commands.log",
    "schema": "hrt.commands.schema",
    "credentials": "comms.credentials_command",
}


BROKEN_PIPE = 141  # exit code when stdout's reader has gone (128 + SIGPIPE)


def _closed_pipe_reaches_main() -> None:
    """rich ends the process itself on a closed stdout (``Console.on_broken_pipe``: stdout to /dev/null and
    exit code 1, its documented point to override); make its consoles raise BrokenPipeError instead, so that
    :func:`main` ends every command, rich or print, the same way."""
    try:
        from rich.console import Console
    except ImportError:  # no rich, no rich consoles
        return
    if getattr(Console.on_broken_pipe, "reaches_main", False):
        return
    rich_own = Console.on_broken_pipe

    def on_broken_pipe(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return rich_own(self)  # a live display's refresh thread: rich's SystemExit ends just that thread quietly
        self.quiet = True
        raise BrokenPipeError

    on_broken_pipe.reaches_main = True  # type: ignore[attr-defined]
    Console.on_broken_pipe = on_broken_pipe  # type: ignore[method-assign]


def _stdout_to_devnull() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (AttributeError, OSError, ValueError):  # stdout is no file (a test's capture): nothing to redirect
        pass


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="hrt", description="Needs-driven human-robot teaming testbed for search and rescue.")
    parser.add_argument("--version", action="version", version=f"hrt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        command_parser = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(command_parser)
        command_parser.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    _closed_pipe_reaches_main()
    try:
        code = int(args._run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit where it cannot be caught
        return code
    except BrokenPipeError:
        # The reader of stdout is gone (`hrt tree | head -1`): nothing is left to say and no one to say it to.
        # Point stdout at /dev/null so Python's own flush at exit cannot raise again, and exit 141 (128 +
        # SIGPIPE), what the shell reports for `seq 9 | head -1` under `set -o pipefail`. Not 1: for
        # `hrt run-mission` 1 means an assertion failed, and a closed pipe says nothing about the mission.
        _stdout_to_devnull()
        return BROKEN_PIPE
    except UserInputError as exc:
        print(f"hrt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hrt {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
