"""``hrt world``: the world service of a live mission (ground truth, sensing, rules, markets, score, log).

It serves the scenario's world on the mission's bus (see :mod:`hrt.world_service`), waits until the robots it
is told to expect are present (``--expect``), starts mission time (``world/start``: the epoch and speed every
node builds its clock from), runs for the scenario's duration (or ``--duration``), then publishes
``world/end`` with the final score and writes ``results.json`` beside the log. ``--resume LOG`` rebuilds the
state of a killed service from its log and goes on with the same epoch.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

HELP = "run the world service of a live mission (ground truth, sensing, rules, score, mission log)"

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def positive(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number > 0, got {text}")
        return value
    return parse


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every live node shares: Zenoh's, the scenario and seed, the speed of mission time."""
    from comms.zenoh_flags import add_zenoh_arguments

    parser.add_argument("--scenario", default="default", help="packaged scenario name or .toml file (default: default)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the victims' layout (default 0)")
    parser.add_argument("--credentials", default=None, metavar="FILE",
                        help="the mission's credentials (hrt mission writes them): log in to its router as --user")
    parser.add_argument("--user", default=None, help="the user to log in as (with --credentials)")
    add_zenoh_arguments(parser, default_mode="client")


def zenoh_defaults(args: argparse.Namespace) -> None:
    """A node given no endpoint and no config file connects to the launcher's default router."""
    if args.mode is None:
        args.mode = args.zenoh_default_mode
    if args.mode == "client" and not args.connect and not getattr(args, "zenoh_config", None):
        args.connect = [DEFAULT_ENDPOINT]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_live_arguments(parser)
    parser.add_argument("--speed", type=positive("--speed"), default=None,
                        help="mission time runs K times faster than real time (default 1; resumed: the mission's)")
    parser.add_argument("--duration", type=positive("--duration"), default=None, metavar="S",
                        help="mission seconds (default: the scenario's; resumed: the mission's)")
    parser.add_argument("--log", type=Path, default=Path("mission.log"),
                        help="mission log file (JSON Lines; a new mission refuses one that holds events)")
    parser.add_argument("--resume", type=Path, default=None, metavar="LOG",
                        help="rebuild the state of a mission whose world is gone from its log, and go on with it "
                             "(its mission name, scenario, seed, speed and duration)")
    parser.add_argument("--expect", type=int, default=None, metavar="N",
                        help="wait until N robots of the team are present before mission time starts (default: all)")
    parser.add_argument("--lockstep", action="store_true",
                        help="drive time step by step: the lockstep runner here, every robot's brain in its node "
                             "(hrt robot --lockstep); gives exactly hrt experiment's trial for the scenario and seed")
    parser.add_argument("--start-timeout", type=positive("--start-timeout"), default=60.0, metavar="S",
                        help="real seconds to wait for them (default 60)")


def run(args: argparse.Namespace) -> int:
    import logging
    import sys

    import msgspec

    from comms.live_node import MissionClock, StopFlag, open_node, settle_heap
    from hrt import keys
    from hrt.clock import WallClock
    from hrt.errors import UserInputError
    from hrt.mission_log import MissionLog
    from hrt.output import tell
    from hrt.scenario import cut_off_note, load_scenario, lockstep_refusal
    from hrt.world_service import WorldService

    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    zenoh_defaults(args)
    if args.seed < 0:
        raise UserInputError(f"--seed must be >= 0, got {args.seed}")
    scenario = load_scenario(args.scenario)
    if args.lockstep and args.resume is not None:
        raise UserInputError("--resume does not go with --lockstep (a lockstep run repeats from its seed)")
    events = []
    if args.resume is not None:
        events = _resumable_events(args, scenario)
        args.log = args.resume
    elif args.log.exists() and args.log.stat().st_size > 0 and not args.lockstep:
        raise UserInputError(f"--log {str(args.log)!r} already holds a mission's events: give another --log (a new "
                             f"mission, a new log), or --resume it to go on with that mission")
    if args.speed is None:
        args.speed = 1.0
    if args.duration is not None:
        scenario = scenario.with_duration(args.duration)
        tell(cut_off_note(scenario))
    expect = scenario.team_size if args.expect is None else args.expect
    if not 0 <= expect <= scenario.team_size:
        raise UserInputError(f"--expect must be within 0..{scenario.team_size} (the team), got {expect}")
    if args.lockstep:
        if lockstep_refusal(scenario):
            raise UserInputError(lockstep_refusal(scenario))
        return _run_lockstep(args, scenario, expect)
    stop = StopFlag().install()
    clock = MissionClock()
    real = WallClock(1.0)
    with open_node(args, "world", clock) as (bus, presence):
        if not _alone(bus, presence, real):  # (before its log is opened: a refused world writes nothing)
            raise UserInputError(f"a world service is already running in mission {args.mission!r} (one world per "
                                 f"mission; --resume only a world that is gone)")
        log = MissionLog(args.log, real)
        service = WorldService(bus, scenario, args.seed, args.mission, clock, log,
                               link_up=_router_link(presence.session))
        presence.watch(service.robot_present)
        presence.announce("world")
        if events:
            service.resume(events)
            start = service.start
            clock.start(start)
            service.begin(start.epoch_unix_s, start.speed)
        else:
            deadline = real.now_s() + args.start_timeout
            while len(service.alive) < expect and not stop():
                if real.now_s() > deadline:
                    print(f"hrt world: only {len(service.alive)} of {expect} robots came within "
                          f"{args.start_timeout:g} s; starting anyway", file=sys.stderr)
                    break
                bus.pump(timeout_s=0.05)
            epoch = WallClock(args.speed)  # now is mission time zero
            start = service.begin(epoch.epoch_unix_s, args.speed)
            clock.start(start)
        print(f"hrt world: mission {args.mission!r} {'resumed' if events else 'started'} ({scenario.name}, seed "
              f"{args.seed}, {args.speed:g}x, {scenario.simulation.duration_s:g} s)", file=sys.stderr, flush=True)
        duration = scenario.simulation.duration_s
        period_real_s = scenario.simulation.decision_dt_s / args.speed / 4
        republish_s = -1.0
        settle_heap()
        while not stop() and clock.now_s() < duration:
            service.step()
            if clock.now_s() - republish_s >= 1.0:  # late joiners learn when time began and who is in which team
                republish_s = clock.now_s()
                bus.publish(keys.WORLD_START, start)
                bus.publish(keys.ASSIGNMENT, service.assignment)
            bus.pump(timeout_s=period_real_s)
        end = service.end("interrupted" if stop() else "duration reached")
        for _ in range(3):  # let the end reach everyone (a lost message would leave a robot running)
            bus.pump(timeout_s=0.05)
            bus.publish(keys.WORLD_END, end)
        results = {"mission": args.mission, "scenario": scenario.name, "seed": args.seed, "speed": args.speed,
                   "duration_s": round(end.stamp_s, 3), "end": end.reason, **msgspec.to_builtins(end.score)}
        if service.team is not None:
            results["people"] = service.team.summary()
        out = args.log.with_name("world_results.json")
        out.write_text(msgspec.json.format(msgspec.json.encode(results)).decode() + "\n")
        service.close()
    print(f"hrt world: mission over ({end.reason}): {end.score.rescued} of {end.score.victims} rescued",
          file=sys.stderr, flush=True)
    if not service.ever_present and expect > 0:
        print(f"hrt world: no robot of the team took part in mission {args.mission!r} (were they started with "
              f"--mission {args.mission} and this world's router?)", file=sys.stderr, flush=True)
        return 1
    return 0


def _run_lockstep(args: argparse.Namespace, scenario, expect: int) -> int:
    """The lockstep runner here, its brains in the robots' nodes (see hrt.lockstep_bus)."""
    import sys

    import msgspec

    from comms.live_node import StopFlag, open_node
    from hrt import keys
    from hrt.clock import LockstepClock, WallClock
    from hrt.errors import UserInputError
    from hrt.lockstep_bus import NodeDidNotAnswer, remote_brains, serve_rules
    from hrt.messages import MissionEnd, MissionStart
    from hrt.runner import Trial
    from hrt.world_service import score_of

    stop = StopFlag().install()
    real = WallClock(1.0)
    clock = LockstepClock()
    with open_node(args, "world", clock) as (bus, presence):
        trial = Trial(scenario, args.seed, brain_factory=remote_brains(bus, timeout_s=30.0))
        clock = trial.clock
        bus.clock = clock  # envelopes carry the trial's mission time
        serve_rules(bus, trial.world_port, trial.assignment)
        present: set[str] = set()
        presence.watch(lambda node, alive: present.add(node) if alive else present.discard(node))
        presence.announce("world")
        robots = {rid for rid, _ in scenario.roster()}
        deadline = real.now_s() + args.start_timeout
        while len(present & robots) < expect and not stop():
            if real.now_s() > deadline:
                raise UserInputError(f"lockstep needs every robot: only {len(present & robots)} of {expect} came "
                                     f"within {args.start_timeout:g} s")
            bus.pump(timeout_s=0.05)
        start = MissionStart(mission=args.mission, scenario=scenario.name, seed=args.seed, epoch_unix_s=real.epoch_unix_s,
                             speed=0.0, duration_s=scenario.simulation.duration_s)
        bus.publish(keys.WORLD_START, start)
        print(f"hrt world: lockstep mission {args.mission!r} started ({scenario.name}, seed {args.seed}, "
              f"{scenario.simulation.duration_s:g} s)", file=sys.stderr, flush=True)
        try:
            result = trial.run()
            reason = "duration reached"
        except NodeDidNotAnswer as exc:
            print(f"hrt world: {exc}: the lockstep run stops", file=sys.stderr, flush=True)
            result, reason = trial.result(), f"stopped: {exc}"
        score = score_of(trial.world)
        end = MissionEnd(reason=reason, stamp_s=clock.now_s(), score=score)
        for _ in range(3):
            bus.publish(keys.WORLD_END, end)
            bus.pump(timeout_s=0.05)
        out = args.log.with_name("world_results.json")
        document = {"mission": args.mission, "lockstep": True, "end": reason, "trial": msgspec.to_builtins(result)}
        out.write_text(msgspec.json.format(msgspec.json.encode(document)).decode() + "\n")
    print(f"hrt world: lockstep mission over ({reason}): {result.rescued} of {score.victims} rescued",
          file=sys.stderr, flush=True)
    return 0 if reason == "duration reached" else 1


def _resumable_events(args: argparse.Namespace, scenario) -> list:
    """The events of ``--resume LOG``, once it is a log of this very mission that can go on: it has begun and not
    ended, it is of the mission name, scenario and seed given, and a mission with a script is not resumed
    (:func:`hrt.scenario.resume_refusal`). The mission's speed and duration are its log's: given otherwise,
    refused; not given, taken from it."""
    import msgspec

    from hrt.errors import UserInputError
    from hrt.messages import MissionStart
    from hrt.mission_log import read_log
    from hrt.scenario import resume_refusal

    where = f"--resume {str(args.resume)!r}"
    if not args.resume.is_file():
        raise UserInputError(f"--resume: no log file {str(args.resume)!r}")
    events = read_log(args.resume).events
    begun = [e for e in events if e.event == "mission_start"]
    if not begun:
        raise UserInputError(f"--resume: {str(args.resume)!r} has no mission_start event: not a mission log")
    try:
        start = msgspec.json.decode(begun[0].detail, type=MissionStart)
    except (msgspec.DecodeError, msgspec.ValidationError):
        raise UserInputError(f"{where}: its mission_start event is not readable: not a log hrt world wrote") from None
    ended = [e for e in events if e.event == "mission_end"]
    if ended:
        raise UserInputError(f"{where}: mission {start.mission!r} ended at {ended[-1].stamp_s:.0f} s "
                             f"({ended[-1].detail or 'its end'}): there is nothing to resume")
    if resume_refusal(scenario):
        raise UserInputError(f"--resume: {resume_refusal(scenario)}")
    if start.mission != args.mission:
        raise UserInputError(f"{where}: the log is of mission {start.mission!r}, not {args.mission!r} (--mission)")
    if start.scenario != scenario.name or start.seed != args.seed:
        raise UserInputError(f"--resume: the log is of scenario {start.scenario!r} seed {start.seed}, "
                             f"not {scenario.name!r} seed {args.seed}")
    for flag, given, own, unit in (("--speed", args.speed, start.speed, "x"),
                                   ("--duration", args.duration, start.duration_s, " s")):
        if given is not None and given != own:
            raise UserInputError(f"{where}: {flag} {given:g} is not the mission's {own:g}{unit} (its log's "
                                 f"mission_start): a resumed mission goes on at its own; leave {flag} out")
    args.speed, args.duration = start.speed, start.duration_s
    return events


def _alone(bus, presence, real, settle_s: float = 0.3) -> bool:
    """No other world service's liveliness token is on the bus (``alive/world``): a mission has one world."""
    seen: dict[str, bool] = {}
    watch = presence.watch(lambda node, alive: seen.__setitem__(node, alive), node_expr="world")
    until = real.now_s() + settle_s
    while real.now_s() < until:  # the watch's history tells who is there already
        bus.pump(timeout_s=0.05)
    watch.close()
    return not seen.get("world", False)


def _router_link(session):
    """Whether this node reaches a router now, for a node that reached one when it started (a client's link);
    None for one that never did (a peer, a router itself): its tokens' going is then the only news of a robot."""
    if not list(session.info.routers_zid()):
        return None
    return lambda: bool(list(session.info.routers_zid()))
