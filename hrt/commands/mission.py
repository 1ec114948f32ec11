"""``hrt mission``: a live mission as processes over Zenoh, its report at the end.

On a terminal the operator console (:mod:`human_interface.console`) runs beside the mission: the robot table,
orders with completion, Ctrl-X to stop every robot; quitting it ends the mission. ``--no-console`` shows a
status table instead, ``--headless`` neither.

It starts an embedded Zenoh router on ``--listen`` (default ``tcp/127.0.0.1:7447``), the world service, one
``hrt uav`` per observer (JSBSim F450s by default; ``--uav-model kinematic`` flies observers on the kinematic
model instead, without MAVLink) and one ``hrt robot`` per robot of the scenario's team, each its own process.
On a terminal it shows a live status table (``--headless``: a line every 30 mission seconds). At the end (the
scenario's duration, ``--duration``, or Ctrl-C) every robot holds and every process ends, and it prints the
mission report and writes ``results.json``, ``mission.log`` and ``mission_map.png`` into ``--out``.

A scenario file with people, requests, faults or assertions (the files ``hrt run-mission`` runs,
``examples/missions/``) runs live the same way: the world service hosts the people and the needs arbiter and plays
the walks, requests and faults at their mission times (:mod:`hrt.live_team`); the operator ``[[commands]]`` are
sent from this process's operator session when mission time reaches them (it learns mission time from
``world/start``). At the end each assertion is checked on the live outcome (with the tolerance of
:data:`hrt.live_team.TOLERANCE_DECISIONS` decision periods on times) and printed; exit code 0 when every one holds,
1 when one fails (or a node failed), 2 for a bad file or flag, 130 when interrupted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hrt.executors import default_workers

HELP = "run a live mission: world service, drones and robots as processes over Zenoh, with a report at the end"

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"
DRONE_COMPANION_PORT = 14600  # + k: where robot node k hears its drone
DRONE_VEHICLE_PORT = 18570  # + sysid - 1: where drone k listens (hrt uav's default; a ground station points here)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from comms.zenoh_flags import endpoint_arg as endpoint
    from comms.zenoh_flags import mission_arg as mission
    from hrt.commands.world import positive

    parser.add_argument("--scenario", default="mission", help="packaged scenario or .toml file (default: mission)")
    parser.add_argument("--speed", type=positive("--speed"), default=1.0, help="times faster than real time (default 1)")
    parser.add_argument("--duration", type=positive("--duration"), default=None, metavar="S",
                        help="mission seconds (default: the scenario's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the victims' layout (default 0)")
    parser.add_argument("--headless", action="store_true", help="no console: a progress line now and then")
    parser.add_argument("--no-console", action="store_true",
                        help="on a terminal, a status table instead of the operator console")
    parser.add_argument("--operator", default="operator", help="the console's operator name (default: operator)")
    parser.add_argument("--credentials", type=Path, default=None, metavar="FILE",
                        help="the mission's credentials (made if missing; default: in $HRT_STATE_DIR or "
                             "~/.local/state/hrt/<mission>/credentials.json)")
    parser.add_argument("--open", action="store_true",
                        help="no user check on the router: anyone who reaches it may command (a trusted network only)")
    parser.add_argument("--out", type=Path, default=Path("out/mission"), help="where the report, log and map go")
    parser.add_argument("--listen", type=endpoint, default=DEFAULT_LISTEN, metavar="EP",
                        help=f"the embedded router's endpoint (default {DEFAULT_LISTEN})")
    parser.add_argument("--connect", type=endpoint, default=None, metavar="EP",
                        help="use the Zenoh router at EP instead of starting one (nodes on several machines; "
                             "that router's own access rules apply)")
    parser.add_argument("--mission", type=mission, default="default", help="mission name: keys live under hrt/NAME/")
    parser.add_argument("--lockstep", action="store_true",
                        help="time driven step by step by the world service (observers kinematic): the result is "
                             "exactly the lockstep runner's (hrt experiment) for the scenario and seed")
    parser.add_argument("--drone-port-offset", type=int, default=0, metavar="N",
                        help=f"add N to the drones' UDP ports (companion {DRONE_COMPANION_PORT}+k, ground stations "
                             f"{DRONE_VEHICLE_PORT}+k), so that missions with drones can run side by side")
    parser.add_argument("--robots-per-process", type=_per_process, default=None, metavar="N",
                        help="kinematic robots share processes, N to a process (default: 1 up to "
                             f"{GROUP_ABOVE} robots, else one process per core: {GROUP_PROCESSES}); "
                             "kill -9 of one ends all its robots")
    parser.add_argument("--uav-model", choices=("jsbsim", "point-mass", "kinematic"), default="jsbsim",
                        help="observers as JSBSim F450s or point masses behind MAVLink, or on the kinematic model")


GROUP_ABOVE = 12  # robots: up to this many, one process each
# above it: one robot process per core (bench/bench_mission.py acks, 50 robots on 2 cores: 2 processes of 25
# answered a command sooner than 8 of 7, p99 14-19 ms against 18-24 ms in five runs each)
GROUP_PROCESSES = max(2, default_workers())  # the cores this process may run on, not the machine's


def _per_process(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def robots_per_process(robot_count: int, asked: int | None) -> int:
    """How many kinematic robots share a process: ``asked``, or 1 up to GROUP_ABOVE robots, else enough for
    GROUP_PROCESSES processes (one per core)."""
    if asked is not None:
        return asked
    return 1 if robot_count <= GROUP_ABOVE else -(-robot_count // GROUP_PROCESSES)


def run(args: argparse.Namespace) -> int:
    import math
    import sys

    import msgspec

    from comms.launcher import DroneSpec, MissionLauncher, check_port_free, check_udp_ports_free
    from comms.live_node import codec, settle_heap
    from comms.zenoh_bus import ZenohBus
    from hrt import keys
    from hrt.bus import typed
    from hrt.clock import WallClock
    from comms.live_node import MissionClock
    from hrt.messages import MissionEnd, MissionEvent, MissionStart, RobotState, Score
    from hrt.mission_script import CommandPlayer
    from hrt.errors import UserInputError
    from hrt.mission_log import commands_obeyed, read_log
    from hrt.mission_report import MissionWatch, keep_up_note, report, write_map
    from hrt.output import tell
    from hrt.scenario import cut_off_note, load_scenario, lockstep_refusal, rescue_note, resume_refusal
    from hrt.world_port import constants_of
    from vehicles.uav.command import DEFAULT_ALT_M, DEFAULT_LAT_DEG, DEFAULT_LON_DEG
    from vehicles.uav.geo import GeoPoint, LocalFrame

    if args.seed < 0:
        raise UserInputError(f"--seed must be >= 0, got {args.seed}")
    scenario = load_scenario(args.scenario)
    if args.lockstep and lockstep_refusal(scenario):
        raise UserInputError(lockstep_refusal(scenario))
    tell(rescue_note(scenario))
    if args.duration is not None:
        scenario = scenario.with_duration(args.duration)
        tell(cut_off_note(scenario))
    if args.out.exists() and not args.out.is_dir():
        raise UserInputError(f"--out {str(args.out)!r} exists and is not a directory")
    if args.connect is None:
        check_port_free(args.listen)
    else:
        args.open = True  # the router is someone else's: its users and rules are its own
    roster = scenario.roster()
    origin = (DEFAULT_LAT_DEG, DEFAULT_LON_DEG, DEFAULT_ALT_M)
    frame = LocalFrame(GeoPoint(*origin))
    from hrt.crew import berths

    shelter, _ = berths(scenario)
    drones = []
    if args.lockstep and args.uav_model != "kinematic":
        args.uav_model = "kinematic"  # the world steps every body in lockstep: no flight model of its own
    if args.uav_model != "kinematic":
        for i, (robot_id, kind) in enumerate(roster):
            if kind.value == "observer":
                k = len(drones)
                lat, lon, _ = frame.to_lat_lon_alt(float(shelter[i, 1]), float(shelter[i, 0]), 0.0)
                drones.append(DroneSpec(robot_id, sysid=k + 1,
                                        companion_port=DRONE_COMPANION_PORT + args.drone_port_offset + k,
                                        vehicle_port=DRONE_VEHICLE_PORT + args.drone_port_offset + k, lat_deg=lat,
                                        lon_deg=lon, alt_m=DEFAULT_ALT_M))
        check_udp_ports_free({**{d.companion_port: f"drone {d.robot_id}'s companion link" for d in drones},
                              **{d.vehicle_port: f"drone {d.robot_id}'s ground-station port" for d in drones}},
                             hint=" (another mission's drones? --drone-port-offset N moves them)")
    credentials = None if args.open else _credentials(args)
    args.out.mkdir(parents=True, exist_ok=True)
    log_path = args.out / "mission.log"
    if log_path.exists():
        log_path.unlink()  # a new mission, a new log (resume a killed world with `hrt world --resume`)
    if (args.out / "world_results.json").exists():
        (args.out / "world_results.json").unlink()  # the verdicts read at the end are this mission's
    launcher = MissionLauncher(mission=args.mission, scenario=args.scenario, seed=args.seed, speed=args.speed,
                               duration_s=scenario.simulation.duration_s, listen=args.connect or args.listen,
                               out=args.out, external_router=args.connect is not None,
                               drones=drones, robot_ids=[r for r, _ in roster], origin=origin,
                               uav_model="point-mass" if args.uav_model == "point-mass" else "jsbsim",
                               lockstep=args.lockstep, credentials=credentials, operator=args.operator,
                               robots_per_process=robots_per_process(len(roster), args.robots_per_process))
    watch = MissionWatch(robot_ids=frozenset(robot_id for robot_id, _ in roster))
    real = WallClock(1.0)
    err = sys.stderr
    print(f"hrt mission: {scenario.name} ({len(roster)} robots), {args.speed:g}x, "
          f"{scenario.simulation.duration_s:g} s of mission time; router "
          f"{'at ' + args.connect if args.connect else 'on ' + args.listen}, mission {args.mission!r}",
          file=err, flush=True)
    if credentials is not None:
        print(f"  secured: only operators may command (credentials {credentials.path}; operators: "
              f"{', '.join(credentials.of_role('operator'))})", file=err, flush=True)
    for d in drones:
        print(f"  drone {d.robot_id}: MAVLink 2 system {d.sysid}, a ground station reaches it at "
              f"udp:127.0.0.1:{d.vehicle_port}", file=err, flush=True)
    import signal

    def interrupt(*_):
        raise KeyboardInterrupt  # SIGTERM or a closed terminal (SIGHUP) end the mission as Ctrl-C does

    signal.signal(signal.SIGTERM, interrupt)
    signal.signal(signal.SIGHUP, interrupt)
    interrupted = False
    failed = None  # a node that failed before the mission started: the launch fails
    lost: list[str] = []  # nodes that died during the mission: it goes on without them
    world = None  # the world service's child: when it is lost, the mission waits for a resumed one
    launcher.start()
    try:
        bus = ZenohBus(launcher.session, args.mission, codec(), "launcher", real)
        refused: dict[tuple[str, str], int] = {}

        started = []

        def on_start(key: str, event: MissionEvent) -> None:
            # Zenoh's router also logs a refused put for each subscriber a robot declares on its command keys
            # (at its start, before the mission's): what the router refused before the start is not counted
            if event.event == "mission_start" and not started:
                started.append(True)
                launcher.refusals()

        # the scenario's operator commands, sent from the operator's session at their mission times
        script = CommandPlayer(() if args.lockstep else scenario.commands)
        mission_clock = MissionClock()

        def on_world_start(key: str, start: MissionStart) -> None:
            if not mission_clock.started and start.speed > 0:  # a lockstep world's start has no speed (and no script)
                mission_clock.start(start)
        if len(script):
            bus.subscribe(keys.WORLD_START, typed(MissionStart, on_world_start))
        # often enough that a command goes out within a quarter of a decision period of its time
        pump_s = min(0.1, scenario.simulation.decision_dt_s / args.speed / 4) if len(script) else 0.1

        def play_script() -> None:
            if mission_clock.started and len(script):
                for command in script.due(mission_clock.now_s()):
                    bus.publish(keys.robot_cmd(command.target), command)

        def report_refusals() -> None:
            if not started:
                return
            for (user, key), n in launcher.refusals().items():
                refused[(user, key)] = refused.get((user, key), 0) + n
                text = f"the router refused {n} command(s) from user {user!r} on {key}: only operators may command"
                bus.publish(keys.LOG, MissionEvent(event="refused", stamp_s=watch_time(watch), robot_id="",
                                                   detail=text, count=n))
                if args.headless or not sys.stdout.isatty():
                    print(f"hrt mission: {text}", file=err, flush=True)
        live_refusals = report_refusals
        bus.subscribe(keys.ALL_STATES, typed(RobotState, watch.on_state))
        bus.subscribe(keys.WORLD_SCORE, typed(Score, watch.on_score))

        def on_event(key: str, event: MissionEvent) -> None:  # one subscription: each event decoded once
            on_start(key, event)
            watch.on_event(key, event)
        bus.subscribe(keys.LOG, typed(MissionEvent, on_event))
        bus.subscribe(keys.WORLD_END, typed(MissionEnd, watch.on_end))
        live = _status_view(args, watch, scenario, real)
        settle_heap()
        refusals_checked = [real.now_s()]

        def between_pumps() -> None:
            """The scenario's commands when due, the router's refusals every second: after each pump of the loop
            below, or each poll of the console."""
            play_script()
            if real.now_s() - refusals_checked[0] >= 1.0:
                refusals_checked[0] = real.now_s()
                live_refusals()
        if isinstance(live, _Console):
            failed = live.run(bus, launcher, watch, constants_of(scenario.world, scenario.world.victims),
                              tuple(z.name for z in scenario.zones), every_poll=between_pumps)
            if watch.end is None and not launcher.world_done() and failed is None:
                interrupted = True  # the operator quit the console: the mission ends with it
                print("hrt mission: the operator left the console: ending the mission (every robot holds)",
                      file=err, flush=True)
            live = _Headless(watch, scenario, real)
        world = launcher.children[0] if launcher.children else None
        resume_by = [-math.inf]  # real time until which a lost world may be resumed
        try:
            while watch.end is None and failed is None and not interrupted:
                for child in launcher.failed_children():
                    if child.name in lost:
                        continue
                    if not watch.started:
                        failed = child
                        break
                    lost.append(child.name)
                    if child is world and not args.lockstep:  # (a lockstep mission's time stops with its world)
                        refusal = resume_refusal(scenario)
                        print(_world_lost_hint(child, watch_time(watch), refusal), file=err, flush=True)
                        if not refusal:
                            # in real time, so that it ends even if every robot has gone quiet too
                            resume_by[0] = real.now_s() + max(0.0, scenario.simulation.duration_s + RESUME_GRACE_S
                                                              - watch_time(watch)) / args.speed
                    else:
                        print(f"hrt mission: {child.name} ended with code {child.process.returncode} during the "
                              f"mission; it goes on without it", file=err, flush=True)
                if failed is not None:
                    break
                if launcher.world_done() and real.now_s() >= resume_by[0]:
                    break  # its world ended the mission; or it died and was not resumed in time
                bus.pump(timeout_s=pump_s)
                between_pumps()
                live.update()
            bus.pump(timeout_s=0.2)
        except KeyboardInterrupt:
            interrupted = True
            print("hrt mission: interrupted: ending the mission (every robot holds)", file=err, flush=True)
        finally:
            live.close()
        launcher.stop(keep_router=True)  # the world ends the mission; its end and the last states still arrive
        bus.pump(timeout_s=0.2)
        report_refusals()
        bus.close()
        launcher.stop()
    finally:
        launcher.stop()
    if failed is not None:
        line = failed.first_error_line() or f"exit code {failed.process.returncode}"
        if watch.end is None and failed.process.returncode == 2:
            raise UserInputError(f"{failed.name}: {line}")  # a node refused its arguments: nothing ran
        print(f"hrt mission: {failed.name} failed: {line} (its output: {failed.stderr_path})", file=err, flush=True)
    if args.lockstep:
        return _lockstep_report(args, failed, interrupted)
    constants = constants_of(scenario.world, scenario.world.victims)
    if log_path.exists():
        watch.obeyed = commands_obeyed(read_log(log_path).events)
    doc = report(watch, {"mission": args.mission, "scenario": scenario.name, "seed": args.seed, "speed": args.speed,
                         "duration_s": scenario.simulation.duration_s, "interrupted": interrupted,
                         "observers": args.uav_model, "nodes_lost": lost, "secured": credentials is not None,
                         "commands_refused_by_router": sum(refused.values())})
    verdicts = _people_verdicts(args.out, doc)
    (args.out / "results.json").write_text(msgspec.json.format(msgspec.json.encode(doc)).decode() + "\n")
    write_map(watch, constants, args.out / "mission_map.png")
    _print_report(doc)
    tell(keep_up_note(doc, scenario.simulation.decision_dt_s))
    print(f"wrote {args.out / 'results.json'}, {log_path}, {args.out / 'mission_map.png'}", file=err)
    failed_verdicts = [v for v in verdicts if not v["passed"]]
    for v in verdicts:
        print(f"{'PASS' if v['passed'] else 'FAIL'} {v['assertion']}: {v['detail']}")
    if failed_verdicts:
        print(f"{len(failed_verdicts)} of {len(verdicts)} assertion(s) failed (times good to "
              f"{doc['people']['tolerance_s']:g} s)")
    # its world died and no resumed one ended the mission
    unresumed = world is not None and world.name in lost and watch.end is None and not args.lockstep
    if unresumed:
        print("hrt mission: the world service was lost and not resumed: the mission has no end and its assertions "
              "were not checked", file=err, flush=True)
    if interrupted:
        return 130
    return 1 if failed is not None or failed_verdicts or unresumed else 0


def _people_verdicts(out, doc: dict) -> list[dict]:
    """The world's account of the people's side (requests, arbiter, safety, the assertions' verdicts), put into
    the report; the verdicts."""
    import json

    path = out / "world_results.json"
    try:
        people = json.loads(path.read_text()).get("people") if path.exists() else None
    except (OSError, ValueError):
        people = None
    if people is None:
        return []
    doc["people"] = people
    return people.get("verdicts", [])


REPORTING_S = 5.0  # ten decision ticks: a robot's states come every tick


class _Headless:
    def __init__(self, watch, scenario, real) -> None:
        self.watch, self.real = watch, real
        self.next_s = 30.0

    def update(self) -> None:
        import sys

        states = [t.last for t in self.watch.tracks.values() if t.last is not None]
        now = max((s.stamp_s for s in states), default=0.0)
        if now >= self.next_s:
            self.next_s += 30.0
            score = self.watch.score
            # reporting: heard within the last REPORTING_S of mission time (a robot that is gone has stopped)
            reporting = sum(1 for s in states if now - s.stamp_s <= REPORTING_S)
            print(f"  t = {now:5.0f} s: {score.rescued if score else 0} rescued, {reporting} robots reporting",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


class _LiveTable:
    """The status table on a terminal (rich Live), refreshed from the watch twice a second."""

    def __init__(self, watch, scenario, real) -> None:
        from rich.live import Live

        self.watch, self.real = watch, real
        self.live = Live(self._table(), refresh_per_second=2, transient=False)
        self.live.start()
        self.last_s = real.now_s()

    def _table(self):
        from rich.table import Table

        score = self.watch.score
        table = Table(title=f"live mission: {score.rescued if score else 0} rescued")
        for column in ("robot", "kind", "x, y (m)", "energy", "need", "task", "mode", "operator"):
            table.add_column(column)
        for robot_id, t in sorted(self.watch.tracks.items()):
            s = t.last
            if s is None:
                continue
            table.add_row(robot_id, s.kind, f"{s.x_m:6.1f}, {s.y_m:6.1f}", f"{100 * s.energy_fraction:4.0f} %", s.need,
                          s.task, s.body_mode, s.operator_mode or "-")
        return table

    def update(self) -> None:
        if self.real.now_s() - self.last_s >= 0.5:
            self.last_s = self.real.now_s()
            self.live.update(self._table())

    def close(self) -> None:
        self.live.stop()


class _Console:
    """On a terminal: the operator console (human_interface) beside the mission, until the mission ends or the
    operator quits (``quit`` or Ctrl-D), which ends the mission. ``every_poll`` runs at each of the console's polls
    (the scenario's scripted commands, the router's refusals: what the headless loop does between its pumps)."""

    def __init__(self, operator: str) -> None:
        self.operator = operator

    def run(self, bus, launcher, watch, constants, zones=None, every_poll=None):
        from human_interface.console import run_console

        failed: list = []

        def until() -> str | None:
            if every_poll is not None:
                every_poll()
            if watch.end is not None or launcher.world_done() and launcher.children[0].process.returncode == 0:
                return "the mission is over: the report follows"
            if launcher.world_done() and watch.started:
                return ("the world service died: the console closes, every robot holds, and the mission waits for "
                        "the world to be resumed (the command that does it follows)")
            for child in launcher.failed_children():
                if not watch.started:
                    failed.append(child)
                    return f"{child.name} failed: {child.first_error_line()}"
            return None

        run_console(bus, constants, self.operator, until=until, zones=zones, quit_ends_mission=True)
        return failed[0] if failed else None

    def update(self) -> None:
        pass

    def close(self) -> None:
        pass


def _status_view(args, watch, scenario, real):
    import sys

    if args.headless or not (sys.stdout.isatty() and sys.stdin.isatty()):
        return _Headless(watch, scenario, real)
    if args.no_console:
        return _LiveTable(watch, scenario, real)
    return _Console(args.operator)


def _print_report(doc: dict) -> None:
    from rich.table import Table

    from hrt.output import print_table, stdout_console

    console = stdout_console()
    epr = doc["energy_per_rescued"]
    table = Table(title=f"mission report: {doc['rescued']} of {doc['victims']} rescued, energy per rescued "
                        f"{'-' if epr is None else f'{epr:.2f}'} % of a battery ({doc['end']})")
    for column in ("robot", "kind", "distance (m)", "energy (%)", "rounds", "recharges", "rescued", "commands obeyed"):
        table.add_column(column, justify="left" if column in ("robot", "kind") else "right")
    for robot_id, r in doc["robots"].items():
        table.add_row(robot_id, r["kind"], f"{r['distance_m']:.0f}", f"{r['energy_percent']:.1f}", str(r["rounds"]),
                      str(r["recharges"]), str(r["rescued"]), str(r["commands_obeyed"]))
    print_table(console, table)


def _lockstep_report(args, failed, interrupted) -> int:
    import json
    import sys

    from rich.table import Table

    from hrt.output import print_table, stdout_console

    path = args.out / "world_results.json"
    if not path.exists():
        print(f"hrt mission: the lockstep world wrote no result ({path})", file=sys.stderr)
        return 1
    document = json.loads(path.read_text())
    document["interrupted"] = interrupted
    (args.out / "results.json").write_text(json.dumps(document, indent=2) + "\n")
    trial = document["trial"]
    table = Table(title=f"lockstep mission: {trial['rescued']} rescued ({document['end']})")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in trial.items():
        table.add_row(key, str(value))
    print_table(stdout_console(), table)
    print(f"wrote {args.out / 'results.json'}", file=sys.stderr)
    return 130 if interrupted else (1 if failed is not None or document["end"] != "duration reached" else 0)


def _credentials(args):
    """The mission's credentials: the file given or the default one, made (0600) with random passwords if missing."""
    from comms.zenoh_auth import create_credentials, default_credentials_path, load_credentials
    from hrt.errors import UserInputError

    path = args.credentials or default_credentials_path(args.mission)
    if path.exists():
        credentials = load_credentials(path)
        if args.operator not in credentials.of_role("operator"):
            raise UserInputError(f"--operator {args.operator!r} is not an operator in {str(path)!r} (operators: "
                                 f"{', '.join(credentials.of_role('operator'))}); add one with "
                                 f"python -c \"from comms.zenoh_auth import add_operator; print(add_operator('{path}', "
                                 f"'{args.operator}'))\"")
        return credentials
    return create_credentials(path, args.mission, operators=(args.operator,), robots=("robot",), world=("world",))


RESUME_GRACE_S = 10.0  # mission seconds past the end a lost world has to come back and end the mission


def _world_lost_hint(world, now_s: float, refusal: str = "") -> str:
    """What to do when the mission's world service died: the command that resumes it from its log (its own
    command line, --log read back with --resume), and what happens if nobody does; or, for a mission that cannot
    be resumed (``refusal``, :func:`hrt.scenario.resume_refusal`), why it ends now."""
    import shlex

    lost = (f"hrt mission: the world service ended with code {world.process.returncode} at {now_s:.0f} s of the "
            f"mission: every robot holds.")
    if refusal:
        return f"{lost} The mission {refusal}: it ends now"
    argv = list(world.argv)
    if "--log" in argv:
        argv[argv.index("--log")] = "--resume"
    return (f"{lost} To go on, resume it from its log: {shlex.join(argv)} (the mission ends {RESUME_GRACE_S:g} s "
            f"past its duration if no world ends it; Ctrl-C ends it now)")


def watch_time(watch) -> float:
    states = [t.last.stamp_s for t in watch.tracks.values() if t.last is not None]
    return max(states, default=0.0)
