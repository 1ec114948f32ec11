"""``hrt log FILE``: what a mission log says: events by type, rescued, per robot its pick-ups and rescues, and the
people who walked, asked or were in danger."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "summarise a mission log (events by type, rescued, per robot)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a mission log (JSON Lines), e.g. out/mission/mission.log")
    parser.add_argument("--json", action="store_true", help="the summary as JSON")


def run(args: argparse.Namespace) -> int:
    import msgspec
    from rich.table import Table

    from hrt.errors import UserInputError
    from hrt.mission_log import read_log, summarise
    from hrt.output import print_table, stdout_console

    if not args.file.is_file():
        raise UserInputError(f"no log file {str(args.file)!r}")
    read = read_log(args.file)
    if not read.events:
        raise UserInputError(f"{str(args.file)!r} holds no mission event")
    summary = summarise(read)
    if args.json:
        print(msgspec.json.format(msgspec.json.encode(summary)).decode())
        return 0
    console = stdout_console()
    console.print(f"[bold]{args.file}[/bold]: {summary.events} events from {summary.first_s:.1f} s to "
                  f"{summary.last_s:.1f} s, {summary.rescued} rescued"
                  + (f"; {len(summary.bad_lines)} unreadable line(s): {summary.bad_lines}" if summary.bad_lines else ""))
    types = Table(title="events by type")
    types.add_column("event")
    types.add_column("count", justify="right")
    for name, count in summary.by_type.items():
        types.add_row(name, str(count))
    print_table(console, types)
    robots = Table(title="per robot")
    for column in ("robot", "picked up", "rescued"):
        robots.add_column(column, justify="left" if column == "robot" else "right")
    for robot in summary.robots:
        robots.add_row(robot, str(summary.picked_up_by.get(robot, 0)), str(summary.rescued_by.get(robot, 0)))
    print_table(console, robots)
    if summary.people:
        console.print("people: " + ", ".join(summary.people))
    return 0
