"""The ``hrt`` command line: the composition root of the project.

Each subcommand lives in a module of its own that exposes ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``. Those modules import their heavy adapters (zenoh, pymavlink, jsbsim, terminal
libraries) inside ``run``, so ``hrt --help`` and ``hrt theory`` stay light.

A user's mistake (:class:`hrt.errors.UserInputError`, or a bad flag) prints one line naming the problem and
exits with code 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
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
}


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
    try:
        return int(args._run(args) or 0)
    except UserInputError as exc:
        print(f"hrt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hrt {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
