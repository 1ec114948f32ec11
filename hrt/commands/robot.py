"""``hrt robot``: one robot of a live mission, its brain in this process.

``--body kinematic`` (default): the experiment's kinematic model in this process (vehicles/ugv), advanced by
the mission clock. ``--body mavlink:udp:HOST:PORT``: an observer flown through MAVLink: the node listens on
HOST:PORT for its drone (an ``hrt uav`` whose ``--gcs`` points there, or any MAVLink 2 vehicle) and flies it
through :class:`comms.mavlink_body.MavlinkBody`, the mission origin given by ``--origin LAT,LON,ALT``.

The node asks the world service for the mission constants and its team, waits for mission time to start, then
runs until the world says the mission is over (or SIGTERM/SIGINT), leaving its body holding.

``--id c000,c001,c002`` runs several kinematic robots in this one process (:mod:`hrt.robot_group`): one Zenoh
session and one loop, each robot with its own brain, body, liveliness token, keys and envelope sender
(:meth:`comms.zenoh_bus.ZenohBus.endpoint`). ``kill -9`` of the process then ends all of them.
"""

from __future__ import annotations

import argparse

HELP = "run one robot (carrier, supplier or observer) of a live mission, or several kinematic ones in one process"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from hrt.commands.world import add_live_arguments

    parser.add_argument("--id", required=True, dest="robot_id",
                        help="robot id in the scenario's team (c000, s000, o000 ...), or several separated by commas: "
                             "a group of kinematic robots in one process, each its own brain, token and keys")
    parser.add_argument("--kind", choices=("carrier", "supplier", "observer"), default=None,
                        help="its kind (checked against the scenario's team; default: from the id)")
    parser.add_argument("--body", default="kinematic", metavar="kinematic|mavlink:udp:HOST:PORT",
                        help="what it moves (default: kinematic)")
    parser.add_argument("--sysid", type=int, default=1, metavar="N",
                        help="MAVLink system id of its drone (default 1)")
    parser.add_argument("--origin", default=None, metavar="LAT,LON,ALT",
                        help="mission origin for a MAVLink body (default: hrt uav's default home)")
    parser.add_argument("--lockstep", action="store_true",
                        help="decide only when the world service steps it (hrt world --lockstep); kinematic body only")
    parser.add_argument("--timeout", type=float, default=30.0, metavar="S",
                        help="real seconds to wait for the world service and for mission start (default 30)")
    add_live_arguments(parser)


def parse_body(text: str) -> tuple[str, tuple[str, int] | None]:
    from hrt.errors import UserInputError

    if text == "kinematic":
        return "kinematic", None
    if text.startswith("mavlink:"):
        rest = text[len("mavlink:"):]
        scheme, _, address = rest.partition(":")
        host, _, port = address.rpartition(":")
        if scheme == "udp" and host and port.isdigit() and 0 < int(port) < 65536:
            return "mavlink", (host, int(port))
    raise UserInputError(f"--body {text!r}: expected 'kinematic' or 'mavlink:udp:HOST:PORT'")


def parse_origin(text: str | None):
    from comms.mavlink_companion import GeoPosition
    from hrt.errors import UserInputError
    from vehicles.uav.command import DEFAULT_ALT_M, DEFAULT_LAT_DEG, DEFAULT_LON_DEG

    if text is None:
        return GeoPosition(DEFAULT_LAT_DEG, DEFAULT_LON_DEG, DEFAULT_ALT_M)
    try:
        lat, lon, alt = (float(p) for p in text.split(","))
    except ValueError:
        raise UserInputError(f"--origin {text!r}: expected LAT,LON,ALT in degrees and metres") from None
    if not (-90 < lat < 90 and -180 <= lon <= 180):
        raise UserInputError(f"--origin {text!r}: latitude or longitude out of range")
    return GeoPosition(lat, lon, alt)


def parse_ids(text: str) -> list[str]:
    """``--id``: one robot id, or several separated by commas (a group in one process)."""
    from hrt.errors import UserInputError
    from hrt.keys import check_chunk

    ids = [part.strip() for part in text.split(",")]
    try:
        for robot_id in ids:
            check_chunk(robot_id, "robot id")
    except ValueError as exc:
        raise UserInputError(f"--id {text!r}: {exc}") from None
    twice = sorted({r for r in ids if ids.count(r) > 1})
    if twice:
        raise UserInputError(f"--id {text!r}: {', '.join(twice)} named twice")
    return ids


def run(args: argparse.Namespace) -> int:
    import logging
    import sys

    import numpy as np

    from comms.live_node import MissionClock, StopFlag, open_node, report_refused, settle_heap
    from hrt import keys
    from hrt.clock import WallClock
    from hrt.commands.world import zenoh_defaults
    from hrt.crew import beliefs_for, roster_index
    from hrt.errors import UserInputError
    from hrt.bus import typed
    from hrt.messages import MissionEnd, MissionStart, TeamAssignment
    from hrt.robot_group import GroupCommands, RobotGroup, decision_phase_s
    from hrt.robot_node import RobotNode
    from hrt.scenario import load_scenario
    from hrt.world_client import BusWorld, WorldUnreachable

    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    zenoh_defaults(args)
    scenario = load_scenario(args.scenario)
    ids = parse_ids(args.robot_id)
    roster = {}
    for robot_id in ids:
        try:
            roster[robot_id] = roster_index(scenario, robot_id)
        except ValueError as exc:
            raise UserInputError(str(exc)) from None
        kind = roster[robot_id][1]
        if args.kind is not None and args.kind != kind.value:
            raise UserInputError(f"--kind {args.kind}: robot {robot_id} is a {kind.value} in scenario {scenario.name!r}")
    body_kind, address = parse_body(args.body)
    if len(ids) > 1 and (args.lockstep or body_kind != "kinematic"):
        raise UserInputError(f"--id {args.robot_id!r}: several robots in one process need kinematic bodies "
                             "and real time (no --lockstep, no --body mavlink)")
    if args.lockstep and body_kind != "kinematic":
        raise UserInputError("--lockstep needs a kinematic body: the world service steps every body then")
    if body_kind == "mavlink" and roster[ids[0]][1].value != "observer":
        raise UserInputError(f"--body {args.body}: only observers fly; {ids[0]} is a {roster[ids[0]][1].value}")
    origin = parse_origin(args.origin) if body_kind == "mavlink" else None
    if not 1 <= args.sysid <= 255:
        raise UserInputError(f"--sysid must be within 1..255, got {args.sysid}")
    if not args.timeout > 0:
        raise UserInputError(f"--timeout must be > 0, got {args.timeout}")
    stop = StopFlag().install()
    clock = MissionClock()
    real = WallClock(1.0)
    with open_node(args, ids[0], clock) as (bus, presence):
        seen: dict[str, bool] = {}
        presence.watch(lambda node, alive: seen.__setitem__(node, alive))
        settle = real.now_s() + 0.3
        while real.now_s() < settle:  # the watch's history tells who is there already
            bus.pump(timeout_s=0.05)
        for robot_id in ids:
            if seen.get(robot_id):
                raise UserInputError(f"robot id {robot_id!r} is already in use in mission {args.mission!r}")
        if not args.lockstep:
            for robot_id in ids:
                presence.announce(robot_id)
        # each robot of a group publishes and asks as itself; a single robot uses the bus as it is
        buses = {robot_id: bus if len(ids) == 1 else bus.endpoint(robot_id) for robot_id in ids}
        # the world may come after the robots: ask until --timeout (with no world on the bus a query comes back
        # at once, so the tries are counted in real time, not in requests)
        deadline = real.now_s() + args.timeout
        first = None
        while first is None:
            try:
                first = BusWorld(buses[ids[0]], ids[0], timeout_s=1.0)
            except WorldUnreachable:
                if stop():
                    return 0  # (as a stop while waiting for the mission's start)
                if real.now_s() > deadline:
                    raise UserInputError(f"the world service did not answer on {keys.WORLD_CONSTANTS} within "
                                         f"{args.timeout:g} s; is `hrt world` running in mission {args.mission!r}?"
                                         ) from None
                bus.pump(timeout_s=0.2)
        worlds = {robot_id: first if robot_id == ids[0] else
                  BusWorld(buses[robot_id], robot_id, timeout_s=1.0, constants=first.constants) for robot_id in ids}
        if args.lockstep:
            return _run_lockstep(args, scenario, bus, presence, first, stop, real)
        start = assignment = None
        deadline = real.now_s() + args.timeout
        while (start is None or assignment is None) and not stop():
            if real.now_s() > deadline:
                raise UserInputError(f"mission {args.mission!r} did not start within {args.timeout:g} s")
            if assignment is None:
                reply = bus.request(keys.ASSIGNMENT, _assignment_request(ids[0]), 1.0)
                assignment = reply if isinstance(reply, TeamAssignment) else None
            reply = bus.request(keys.WORLD_START, _assignment_request(ids[0]), 1.0)
            start = reply if isinstance(reply, MissionStart) else None
            if start is None:
                bus.pump(timeout_s=0.1)
        if stop():
            return 0
        # the asks while the world was not there yet went unanswered by design: not drops to report at the end
        bus.forget_unanswered(keys.WORLD_CONSTANTS, keys.WORLD_START, keys.ASSIGNMENT)
        if (start.scenario, start.seed) != (scenario.name, args.seed):
            # its roster, its map and its victims would not be the world's: it would act on another mission
            raise UserInputError(f"mission {args.mission!r} runs scenario {start.scenario!r} seed {start.seed}, not "
                                 f"{scenario.name!r} seed {args.seed}: start the robot with the world's --scenario "
                                 f"and --seed")
        clock.start(start)
        nodes = []
        closer = None
        for robot_id in ids:
            index, kind = roster[robot_id]
            beliefs = beliefs_for(scenario, index)
            advance = None
            if body_kind == "kinematic":
                from vehicles.ugv.kinematic import KinematicBody

                rng = np.random.default_rng(np.random.SeedSequence([args.seed, index]))  # its own obstacle draws
                body = KinematicBody(robot_id, kind, float(beliefs.berth_xy[0]), float(beliefs.berth_xy[1]),
                                     beliefs.energy_per_m, clock, physics_dt_s=scenario.simulation.physics_dt_s,
                                     world=scenario.world, sensing_range_m=beliefs.sensing_range_m, rng=rng,
                                     safety_distance_m=scenario.simulation.safety_distance_m)
                advance = body.advance_to
            else:
                body, closer = _mavlink_body(args, address, origin, clock)
                wait_until = real.now_s() + args.timeout
                while not stop() and not np.isfinite(body.xy).all():  # its drone's first position
                    if real.now_s() > wait_until:
                        closer()
                        raise UserInputError(f"no position from the drone at udp:{address[0]}:{address[1]} "
                                             f"within {args.timeout:g} s (is its `hrt uav --gcs` pointing there?)")
                    body.update()
                    bus.pump(timeout_s=0.05)
                mismatch = _drone_speed_mismatch(body, real, bus, start.speed, stop)
                if mismatch:
                    closer()
                    raise UserInputError(f"the drone at udp:{address[0]}:{address[1]} {mismatch}")
            nodes.append(RobotNode(buses[robot_id], scenario, robot_id, body, clock, worlds[robot_id], assignment,
                                   advance_body=advance, own_commands=False))
        commands = GroupCommands(bus, nodes, [rid for rid, _ in scenario.roster()])  # one subscription for all
        presence.watch(lambda n, alive: [node.world_present(alive) for node in nodes] if n == "world" else None)
        ended = []
        bus.subscribe(keys.WORLD_END, typed(MissionEnd, lambda key, end: ended.append(end)))
        for node in nodes:
            node.publish_state()  # where it stands, before its first decision: the others' reflexes keep clear of it
            print(f"hrt robot {node.robot_id}: {node.kind.value} in team {node.brain.beliefs.team!r}, body {args.body}",
                  file=sys.stderr, flush=True)
        sim = scenario.simulation
        group = RobotGroup(nodes, bus, clock, sim.decision_dt_s, sim.physics_dt_s,
                           phases_s=[decision_phase_s(node.index, scenario.team_size, sim.decision_dt_s)
                                     for node in nodes])
        settle_heap()
        try:
            group.run(until_s=float("inf"), should_stop=lambda: stop() or bool(ended))
        finally:
            group.stop_safely()
            bus.pump(timeout_s=0.05)
            commands.close()
            report_refused(commands.refused, ",".join(ids))
            for node in nodes:
                report_refused(node.refused, node.robot_id)
            group.close()
            if closer is not None:
                closer()
    return 0


def _assignment_request(robot_id: str):
    from hrt.messages import ConstantsRequest

    return ConstantsRequest(robot_id)


def _drone_speed_mismatch(body, real, bus, mission_speed: float, stop, beats: int = 4, within_s: float = 6.0) -> str:
    """Why the drone's own time does not run at the mission's speed ("" when it does, or when too few heartbeats
    came to tell): its heartbeats come once a second of its time, so on the mission clock (the companion's) one
    every second when both run at one speed, every K seconds when the mission runs K times faster. The mean gap
    over a few heartbeats is taken: each is stamped when this loop hears it, some milliseconds of real time late
    (0.4 s of a 40x mission), and one lost on UDP lengthens the mean by a third at most; a drone at half or twice
    the mission's speed is told apart."""
    stamps: list[float] = []
    last = body.companion.telemetry.heartbeat_s
    until = real.now_s() + within_s
    while len(stamps) < beats and real.now_s() < until and not stop():
        body.update()
        bus.pump(timeout_s=0.01)
        heard = body.companion.telemetry.heartbeat_s
        if heard is not None and heard != last:
            stamps.append(heard)
            last = heard
    if len(stamps) < 3:
        return ""
    gap_s = (stamps[-1] - stamps[0]) / (len(stamps) - 1)
    if 0.55 <= gap_s <= 1.8:
        return ""
    return (f"runs at about {round(mission_speed / gap_s, 1):g}x, the mission at {mission_speed:g}x (its heartbeats "
            f"come every {gap_s:.2g} s of mission time instead of 1 s): start its hrt uav with --speed {mission_speed:g}")


def _mavlink_body(args, address, origin, clock):
    from comms.mavlink_body import MavlinkBody
    from comms.mavlink_companion import MavlinkCompanion

    host, port = address
    companion = MavlinkCompanion(f"udpin:{host}:{port}", clock, target_system=args.sysid)
    body = MavlinkBody(companion, args.robot_id, origin=origin, cruise_alt_m=10.0)
    body.arrival_tolerance_m = 1.0  # a hovering drone wanders by decimetres; the berth rule needs a margin
    return body, companion.close


def _run_lockstep(args, scenario, bus, presence, world, stop, real) -> int:
    """Answer the world's steps until it says the mission is over (see hrt.lockstep_bus)."""
    import sys

    from hrt import keys
    from hrt.bus import typed
    from hrt.errors import UserInputError
    from hrt.lockstep_bus import LockstepRobot
    from hrt.messages import ConstantsRequest, MissionEnd, StepInput, TeamAssignment

    assignment = None
    deadline = real.now_s() + args.timeout
    while assignment is None:
        reply = bus.request(keys.ASSIGNMENT, ConstantsRequest(args.robot_id), 1.0)
        assignment = reply if isinstance(reply, TeamAssignment) else None
        if real.now_s() > deadline:
            raise UserInputError(f"no team assignment from the world within {args.timeout:g} s")
    robot = LockstepRobot(scenario, args.robot_id, world, assignment)
    bus.serve(keys.robot_step(args.robot_id), typed(StepInput, robot.step))
    ended = []
    bus.subscribe(keys.WORLD_END, typed(MissionEnd, lambda key, end: ended.append(end)))
    presence.announce(args.robot_id)  # the world starts stepping once every robot is here
    print(f"hrt robot {args.robot_id}: lockstep, team {robot.brain.beliefs.team!r}", file=sys.stderr, flush=True)
    while not stop() and not ended:
        bus.pump(timeout_s=0.1)
    return 0
