"""``hrt run-mission FILE``: run a scripted mission in the lockstep runner and check its assertions.

One trial of the scenario (seed ``--seed``): its people, operator commands, requests, faults and walks happen
at their times; then every ``[[assertions]]`` entry is checked and printed with the times that decide it. Exit
code 0 when every assertion holds, 1 when one fails (each failure named with its times), 2 for a bad file.
It prints every event of the mission log (the people's walks, requests and replies, faults, links, each rule the
world applied: pick_up, supply, drop_off, restock, recharge, and each robot's ack of an operator command) and
every arbiter record. ``--out DIR`` writes ``log.jsonl`` (the same events and records in time order, in the
format of a live mission's ``mission.log``, which ``hrt log`` reads) and ``result.json``; ``--why ROBOT``
prints the arbiter's latest record about that robot.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "run a scripted mission file (people, requests, faults, assertions) in the lockstep runner; exit 1 if an assertion fails"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="FILE", help="a scenario file (.toml) or a packaged scenario name")
    parser.add_argument("--seed", type=int, default=0, help="seed of the trial (default 0)")
    parser.add_argument("--out", type=Path, default=None, help="directory for log.jsonl and result.json")
    parser.add_argument("--why", metavar="ROBOT", action="append", default=[],
                        help="print the arbiter's latest record about ROBOT (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="print only the verdicts")


def run(args: argparse.Namespace) -> int:
    from hrt.arbiter import why
    from hrt.errors import UserInputError
    from hrt.output import out_folder
    from hrt.runner import Trial
    from hrt.scenario import load_scenario

    if args.seed < 0:
        raise UserInputError(f"--seed must be >= 0, got {args.seed}")
    scenario = load_scenario(args.scenario)  # a robot-only scenario runs with form_teams, and asserts nothing
    known = [robot_id for robot_id, _ in scenario.roster()] + [h.id for h in scenario.humans]
    for name in args.why:
        if name not in known:
            shown = ", ".join(known[:8]) + (f" and {len(known) - 8} more" if len(known) > 8 else "")
            raise UserInputError(f"--why {name}: no robot or person of scenario {scenario.name} has that id ({shown})")
    with out_folder(args.out, ("log.jsonl", "result.json")):  # made and checked before the trial runs
        trial = Trial(scenario, args.seed)
        result = trial.run()
    session = trial.session
    verdicts = session.verdicts() if session is not None else []
    if args.out is not None:  # before printing: a reader that stops early (| head) must not cost the files
        write_outputs(args.out, session, result, verdicts)
    if not args.quiet:
        print(f"{scenario.name}: seed {args.seed}, {result.duration_s:g} s: rescued {result.rescued}, "
              f"energy per rescued {result.energy_per_rescued:.1f} % of a battery")
        if session is not None:
            for event in session.log:
                print(f"  {event.stamp_s:7.1f} s  {event.event:<16} {event.robot_id:<8} {_detail(event)}")
            print("arbiter:")
            for record in session.records:
                print(f"  {record.stamp_s:7.1f} s  rev {record.revision:<3} {record.text}")
    for robot in args.why:
        record = why(session.records, robot) if session is not None else None
        print(f"why {robot}: " + (record.text if record else "no arbiter record names it"))
    for verdict in verdicts:
        print(str(verdict))
    failed = [v for v in verdicts if not v.passed]
    if failed:
        print(f"{len(failed)} of {len(verdicts)} assertion(s) failed")
        return 1
    return 0


def _detail(event) -> str:
    """An event's detail, or for a rule's event (which has none) its victims and how many were rescued."""
    if event.detail or not event.victims:
        return event.detail
    victims = "victim" + ("s " if len(event.victims) > 1 else " ") + ", ".join(str(v) for v in event.victims)
    return victims + (f": {event.count} rescued" if event.event == "drop_off" else "")


def write_outputs(out: Path, session, result, verdicts) -> None:
    """``log.jsonl``: the mission log as a live mission writes it (one :class:`hrt.messages.MissionEvent` per
    line, an arbiter record as event ``arbiter`` with the record in ``detail``: what ``hrt log`` reads), in time
    order; ``result.json``: the trial's result and the verdicts."""
    import msgspec

    from hrt.live_team import arbiter_event

    events = list(session.log) if session is not None else []
    records = [arbiter_event(r) for r in session.records] if session is not None else []
    entries = sorted([(e.stamp_s, 0, e) for e in events] + [(e.stamp_s, 1, e) for e in records], key=lambda x: x[:2])
    with (out / "log.jsonl").open("wb") as handle:
        for _, _, event in entries:
            handle.write(msgspec.json.encode(event) + b"\n")
    (out / "result.json").write_text(json.dumps({
        "result": msgspec.to_builtins(result),
        "verdicts": [{"assertion": v.assertion, "passed": v.passed, "detail": v.detail} for v in verdicts],
    }, indent=2, default=str) + "\n")
