"""``hrt log FILE``: what a mission log says: events by type, rescued, per robot its pick-ups and rescues, and the
people who walked, asked or were in danger (a refused request alone does not make someone one: it may name a person
the mission does not have)."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "summarise a mission log (events by type, rescued, per robot)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a mission log (JSON Lines), e.g. out/mission/mission.log")
    parser.add_argument("--json", action="store_true", help="the summary as JSON")


def run(args: argparse.Namespace) -> int:
    import msgspec
    from rich.markup import escape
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
    # one line however long (soft_wrap: rich would break it, and a list of bad lines wrapped onto the next line
    # read as none), the file's name escaped (a "[" in it is not markup)
    console.print(f"[bold]{escape(str(args.file))}[/bold]: {summary.events} events from {summary.first_s:.1f} s to "
                  f"{summary.last_s:.1f} s, {summary.rescued} rescued" + _unreadable(summary.bad_lines), soft_wrap=True)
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
        console.print("people its events name (who walked, asked or was in danger): " + ", ".join(summary.people))
    return 0


def _unreadable(bad_lines: list[int], shown: int = 10) -> str:
    """"; line 47 is not a mission event" / "; 3 lines are not mission events: 4, 9, 12" (the first ``shown``)."""
    if not bad_lines:
        return ""
    if len(bad_lines) == 1:
        return f"; line {bad_lines[0]} is not a mission event"
    listed = ", ".join(str(n) for n in bad_lines[:shown])
    more = f" and {len(bad_lines) - shown} more" if len(bad_lines) > shown else ""
    return f"; {len(bad_lines)} lines are not mission events: {listed}{more}"
