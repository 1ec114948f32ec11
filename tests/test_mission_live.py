"""Whole-stack missions: real processes, real Zenoh on loopback, at 20x real time, seconds of wall time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from mission_harness import (ROOT, free_port, hrt, kill_all, launched, pid_of, processes_of, read_json, start,
                             wait_for, wait_for_start)
from test_live_parts import check_log_against_score

from hrt.mission_log import read_log

pytestmark = pytest.mark.timeout(240)


def mission_argv(mission: str, port: int, out, duration_s: float, speed: float = 20.0,
                 scenario: str = "3C3O-C") -> list[str]:
    return hrt("mission", "--scenario", scenario, "--uav-model", "kinematic", "--speed", str(speed),
               "--duration", str(duration_s), "--headless", "--listen", f"tcp/127.0.0.1:{port}", "--out", str(out),
               "--mission", mission)


def credentials(mission: str):
    from comms.zenoh_auth import default_credentials_path

    return default_credentials_path(mission)


def operator_config(mission: str, port: int, user: str = "operator"):
    """A client config logged in to the mission's router as ``user`` (the operator by default)."""
    import json as json_module

    import zenoh

    password = json_module.loads(credentials(mission).read_text())["users"][user]["password"]
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json_module.dumps([f"tcp/127.0.0.1:{port}"]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("transport/auth/usrpwd", json_module.dumps({"user": user, "password": password}))
    return config


def test_a_whole_mission_rescues_and_its_log_agrees_with_the_score(tmp_path):
    mission = f"whole{os.getpid()}"
    done = subprocess.run(mission_argv(mission, free_port(), tmp_path, 80.0), capture_output=True, text=True,
                          timeout=200, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    results = read_json(tmp_path / "results.json")
    assert results["end"] == "duration reached"
    assert results["rescued"] > 5
    assert sorted(results["robots"]) == ["c000", "c001", "c002", "o000", "o001", "o002"]
    assert sum(r["rescued"] for r in results["robots"].values()) == results["rescued"]
    log = read_log(tmp_path / "mission.log")
    assert log.bad_lines == []
    check_log_against_score(log.events, results["rescued"])
    kinds = {e.event for e in log.events}
    assert {"mission_start", "robot_joined", "pick_up", "drop_off", "mission_end"} <= kinds
    assert (tmp_path / "mission_map.png").stat().st_size > 10_000
    assert processes_of(mission) == []
    for robot in results["robots"]:  # its asks while the world was not up yet are not reported as lost messages
        said = (tmp_path / "logs" / f"{robot}.err").read_text()
        assert "world/start: no reply" not in said and "world/constants: no reply" not in said, said


def test_outside_tools_watch_and_command_a_live_mission_and_ctrl_c_ends_it_cleanly(tmp_path):
    mission = f"tools{os.getpid()}"
    port = free_port()
    connect = ["--connect", f"tcp/127.0.0.1:{port}", "--mission", mission, "--credentials", str(credentials(mission))]
    with launched(mission_argv(mission, port, tmp_path, 3000.0), tmp_path / "mission.out", mission) as launcher:
        wait_for_start(tmp_path)
        watch = subprocess.run([sys.executable, "examples/watch.py", *connect, "--seconds", "3"], capture_output=True,
                               text=True, timeout=60, cwd=ROOT)
        assert watch.returncode == 0, watch.stderr
        lines = watch.stdout.splitlines()
        assert {robot for robot in ("c000", "o002") if any(f" {robot} " in line for line in lines)} == {"c000", "o002"}
        command = subprocess.run([sys.executable, "examples/command.py", "pause", "c000", *connect,
                                  "--operator", "alice"], capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert command.returncode == 0, command.stderr
        assert "c000: accepted" in command.stdout and "c000: done" in command.stdout
        rejected = subprocess.run([sys.executable, "examples/command.py", "release", "c000", *connect],
                                  capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert "c000: rejected: not estopped: nothing to release" in rejected.stdout
        launcher.send_signal(signal.SIGINT)
        assert launcher.wait(timeout=60) == 130
    results = read_json(tmp_path / "results.json")
    assert results["interrupted"] is True and results["end"] == "interrupted"
    assert results["robots"]["c000"]["commands_obeyed"] == 1
    wait_for(lambda: processes_of(mission) == [], "every process of the mission to end", timeout_s=10)
    log = read_log(tmp_path / "mission.log")
    assert any(e.event == "ack" and e.robot_id == "c000" and "by alice" in e.detail for e in log.events)


def test_a_robot_killed_mid_mission_is_seen_gone_and_nothing_counts_twice(tmp_path):
    mission = f"kill{os.getpid()}"
    with launched(mission_argv(mission, free_port(), tmp_path, 160.0), tmp_path / "mission.out", mission) as launcher:
        log_path = tmp_path / "mission.log"
        wait_for(lambda: log_path.exists() and log_path.read_text().count('"pick_up"') >= 4, "pick-ups")
        os.kill(pid_of(mission, "c001"), signal.SIGKILL)
        assert launcher.wait(timeout=120) == 0
    log = read_log(tmp_path / "mission.log")
    left = [e for e in log.events if e.event == "robot_left"]
    assert [e.robot_id for e in left] == ["c001"]
    results = read_json(tmp_path / "results.json")
    check_log_against_score(log.events, results["rescued"])
    assert results["rescued"] > 0


def test_the_world_killed_under_hrt_mission_is_resumed_by_the_command_it_prints_and_the_mission_ends_whole(tmp_path):
    import shlex

    mission = f"lostw{os.getpid()}"
    with launched(mission_argv(mission, free_port(), tmp_path, 120.0, speed=8.0), tmp_path / "mission.out",
                  mission) as launcher:
        log_path = tmp_path / "mission.log"
        wait_for(lambda: log_path.exists() and log_path.read_text().count('"pick_up"') >= 2, "pick-ups")
        world = subprocess.run(["pgrep", "-f", "--", f"hrt.cli world --mission {mission} "], capture_output=True,
                               text=True).stdout.split()
        assert len(world) == 1
        os.kill(int(world[0]), signal.SIGKILL)
        said = tmp_path / "mission.out"
        wait_for(lambda: "resume it from its log: " in said.read_text(), "the resume hint")
        line = [ln for ln in said.read_text().splitlines() if "resume it from its log: " in ln][0]
        command = line.split("resume it from its log: ", 1)[1].split(" (the mission ends", 1)[0]
        assert "--resume" in command and "--log" not in command
        resumed = start(shlex.split(command), tmp_path / "resumed.out")
        try:
            assert launcher.wait(timeout=120) == 0, said.read_text()[-2000:]
            assert resumed.wait(timeout=60) == 0
        finally:
            if resumed.poll() is None:
                resumed.kill()
    log = read_log(log_path)
    assert "resumed" in [e.event for e in log.events]
    results = read_json(tmp_path / "results.json")
    assert results["end"] == "duration reached" and results["nodes_lost"] == ["world"]
    check_log_against_score(log.events, results["rescued"])
    assert processes_of(mission) == []


def test_the_world_killed_under_a_scripted_mission_ends_it_at_once_saying_it_cannot_be_resumed(tmp_path):
    mission = f"lostp{os.getpid()}"
    argv = mission_argv(mission, free_port(), tmp_path, 200.0, speed=10.0,
                        scenario="examples/missions/operator-and-faults.toml")
    with launched(argv, tmp_path / "mission.out", mission) as launcher:
        log_path = tmp_path / "mission.log"
        wait_for(lambda: log_path.exists() and '"mission_start"' in log_path.read_text(), "the mission's start")
        world = subprocess.run(["pgrep", "-f", "--", f"hrt.cli world --mission {mission} "], capture_output=True,
                               text=True).stdout.split()
        assert len(world) == 1
        os.kill(int(world[0]), signal.SIGKILL)
        # it does not wait out the mission's 200 s (20 s of wall time) for a world that may not come back
        assert launcher.wait(timeout=15) == 1
    said = (tmp_path / "mission.out").read_text()
    assert "The mission operator-and-faults has people, requests, faults, assertions" in said
    assert "cannot be resumed: it ends now" in said and "resume it from its log" not in said
    assert processes_of(mission) == []


def test_a_console_script_started_before_its_secured_mission_logs_in_once_the_mission_is_up(tmp_path):
    mission = f"early{os.getpid()}"
    port = free_port()
    script = tmp_path / "script.txt"
    script.write_text("wait 20\npause c000\nexpect c000 paused within 10\n")  # the wait lets the mission come up
    console = start(hrt("console", "--mission", mission, "--connect", f"tcp/127.0.0.1:{port}", "--script",
                        str(script)), tmp_path / "console.out")
    try:
        time.sleep(1.0)  # it starts first: no router, and no credentials file yet
        with launched(mission_argv(mission, port, tmp_path, 90.0, speed=4.0), tmp_path / "mission.out", mission):
            assert console.wait(timeout=120) == 0, (tmp_path / "console.out").read_text()
    finally:
        if console.poll() is None:
            console.kill()
    said = (tmp_path / "console.out").read_text()
    assert "connected to" in said and "c000: pause c000: accepted" in said and "ok: expect c000 paused" in said


def test_robots_grouped_in_processes_are_each_themselves_and_a_killed_group_loses_each_of_its_robots(tmp_path):
    mission = f"group{os.getpid()}"
    argv = mission_argv(mission, free_port(), tmp_path, 160.0) + ["--robots-per-process", "3"]
    with launched(argv, tmp_path / "mission.out", mission) as launcher:
        log_path = tmp_path / "mission.log"
        wait_for(lambda: log_path.exists() and log_path.read_text().count('"pick_up"') >= 4, "pick-ups")
        groups = {ids: pids_of_group(mission, ids) for ids in ("c000,c001,c002", "o000,o001,o002")}
        assert all(len(p) == 1 for p in groups.values()), groups  # six robots, two processes
        os.kill(groups["c000,c001,c002"][0], signal.SIGKILL)
        assert launcher.wait(timeout=120) == 0, (tmp_path / "mission.out").read_text()
    log = read_log(tmp_path / "mission.log")
    assert sorted(e.robot_id for e in log.events if e.event == "robot_joined") == [
        "c000", "c001", "c002", "o000", "o001", "o002"]  # a token each
    assert sorted(e.robot_id for e in log.events if e.event == "robot_left") == ["c000", "c001", "c002"]
    results = read_json(tmp_path / "results.json")
    check_log_against_score(log.events, results["rescued"])
    assert results["rescued"] > 0 and results["nodes_lost"] == ["c000-c002"]
    assert all(results["robots"][r]["states_heard"] > 0 for r in ("c000", "c001", "c002", "o000", "o001", "o002"))
    # each group logged in as itself: the mission's credentials bind one login to each group's robots
    import json as json_module

    users = json_module.loads(credentials(mission).read_text())["users"]
    assert {name: u["robots"] for name, u in users.items() if "robots" in u} == {
        "robot-c000": ["c000", "c001", "c002"], "robot-o000": ["o000", "o001", "o002"]}


def pids_of_group(mission: str, ids: str) -> list[int]:
    found = subprocess.run(["pgrep", "-f", "--", f"robot --id {ids} .*--mission {mission}( |$)"],
                           capture_output=True, text=True)
    return [int(p) for p in found.stdout.split()]


def test_the_world_killed_mid_mission_robots_hold_and_a_resumed_world_goes_on(tmp_path):
    """By hand, as on several machines: the robots start before the world and wait for it; a robot of another
    scenario and a second world are refused; the world killed, robots hold; resumed from its log alone (its
    speed and duration are the log's), the mission goes on to its end; the ended mission is not resumed again."""
    mission = f"world{os.getpid()}"
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    common = ["--mission", mission, "--connect", endpoint, "--scenario", "3C3O-C"]
    log_path = tmp_path / "mission.log"
    router = start([sys.executable, "-c", "import sys, time; from comms.zenoh_config import embedded_router_config, "
                    "open_session; s = open_session(embedded_router_config([sys.argv[1]])); time.sleep(600)",
                    endpoint, "--mission", mission], tmp_path / "router.out")
    procs = [router]

    def refused(*argv: str) -> str:
        done = subprocess.run(hrt(*argv), capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert done.returncode == 2, done.stderr
        return done.stderr

    try:
        time.sleep(0.5)
        robots = {r: start(hrt("robot", "--id", r, *common, "--timeout", "60"), tmp_path / f"{r}.out")
                  for r in ("c000", "c001", "c002", "o000", "o001", "o002")}
        procs += robots.values()
        time.sleep(4.0)  # no world yet: they wait for it (they had given up within two seconds)
        assert all(p.poll() is None for p in robots.values()), [(tmp_path / f"{r}.out").read_text() for r in robots]
        # 600 s at 20x: 30 s of wall time, so that robots slow to start on a loaded machine still pick up three
        # victims, and the refusals below run, before the mission ends (with 200 s it timed out twice in full runs
        # at load 8-14; with 400 s it ended before the kill once the refusals were added)
        world_argv = hrt("world", *common, "--speed", "20", "--duration", "600", "--log", str(log_path))
        world = start(world_argv, tmp_path / "world.out")
        procs.append(world)
        try:
            wait_for(lambda: log_path.exists() and log_path.read_text().count('"pick_up"') >= 3, "pick-ups")
        except AssertionError as timed_out:  # say what the world and a robot said, for the next one to read
            said = {name: (tmp_path / f"{name}.out").read_text()[-2000:] for name in ("world", "c000")}
            raise AssertionError(f"{timed_out}; log: {log_path.exists() and log_path.read_text()[-1000:]}; {said}")
        stranger = refused("robot", "--id", "c003", "--mission", mission, "--connect", endpoint, "--scenario", "6C")
        assert f"mission {mission!r} runs scenario '3C3O-C' seed 0, not '6C' seed 0" in stranger
        second = refused("world", *common, "--log", str(tmp_path / "second.log"))
        assert f"a world service is already running in mission {mission!r}" in second
        assert not (tmp_path / "second.log").exists()  # the refused world wrote nothing
        world.kill()
        world.wait()
        before = read_log(log_path)
        rescued_before = sum(e.count for e in before.events if e.event == "drop_off")
        time.sleep(2.0)
        assert all(p.poll() is None for p in robots.values())  # they wait for the world, they do not give up
        assert "is not the mission's 20x" in refused("world", *common, "--speed", "5", "--resume", str(log_path))
        resumed = start(hrt("world", *common, "--resume", str(log_path)), tmp_path / "resumed.out")
        procs.append(resumed)
        assert resumed.wait(timeout=120) == 0, (tmp_path / "resumed.out").read_text()
        for p in robots.values():
            assert p.wait(timeout=30) == 0
        # a world whose robots never come (another mission's name) runs its time out and says so, exit 1
        (tmp_path / "alone").mkdir()
        alone = subprocess.run(hrt("world", "--mission", f"{mission}x", "--connect", endpoint, "--scenario", "3C3O-C",
                                   "--start-timeout", "1", "--speed", "100", "--duration", "20", "--log",
                                   str(tmp_path / "alone" / "mission.log")), capture_output=True, text=True,
                               timeout=60, cwd=ROOT)  # (its own folder: a world writes world_results.json beside it)
        assert alone.returncode == 1 and "no robot of the team took part" in alone.stderr, alone.stderr
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        kill_all(mission)
    after = read_log(log_path)
    assert after.bad_lines in ([], [len(before.events) + 1])  # at most a line torn by the kill
    kinds = [e.event for e in after.events]
    assert "resumed" in kinds
    final = read_json(tmp_path / "world_results.json")
    check_log_against_score(after.events, final["rescued"])
    assert final["rescued"] >= rescued_before
    assert final["end"] == "duration reached"
    assert final["speed"] == 20.0 and final["duration_s"] == pytest.approx(600.0, abs=1.0)  # the log's, not defaults
    # (a robot whose sensing was under way at the kill may see it time out before the world's token goes)
    lost = {r for r in robots if any(said in (tmp_path / f"{r}.out").read_text()
                                     for said in ("world service gone", "world service not answering"))}
    assert lost == set(robots)
    again = subprocess.run(hrt("world", *common, "--resume", str(log_path)), capture_output=True, text=True,
                           timeout=60, cwd=ROOT)
    assert again.returncode == 2 and "ended at 600 s (duration reached): there is nothing to resume" in again.stderr


@pytest.mark.parametrize("args, message", [
    (["--scenario", "nope"], "unknown scenario 'nope'"),
    (["--listen", "tcp/127.0.0.1:99999"], "port must be 1-65535"),
    (["--speed", "0"], "--speed must be a finite number > 0"),
    (["--duration", "-5"], "--duration must be a finite number > 0"),
    (["--robots-per-process", "0"], "--robots-per-process: expected a whole number >= 1, got '0'"),
    (["--lockstep", "--scenario", "examples/missions/medic.toml"],
     "--lockstep steps a scenario's robots only, and medic has people, assertions: run it with hrt run-mission FILE"),
])
def test_bad_input_is_one_line_and_exit_2_with_nothing_left_running(tmp_path, args, message):
    mission = f"bad{os.getpid()}"
    done = subprocess.run(hrt("mission", "--headless", "--out", str(tmp_path), "--mission", mission, *args),
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert processes_of(mission) == []


def test_a_world_resumed_from_no_mission_log_or_for_a_scripted_mission_is_refused_in_one_line(tmp_path):
    import msgspec

    from hrt.messages import MissionEvent, MissionStart

    start = MissionStart(mission="m", scenario="medic", seed=0, epoch_unix_s=1.0, speed=1.0, duration_s=300.0)
    log = tmp_path / "mission.log"
    log.write_bytes(msgspec.json.encode(MissionEvent(event="mission_start", stamp_s=0.0,
                                                     detail=msgspec.json.encode(start).decode())) + b"\n")
    not_a_log = tmp_path / "other.log"
    not_a_log.write_text('{"event": "pick_up", "stamp_s": 1.0}\n')
    for resume, scenario, message in [
            (tmp_path / "none.log", "3C3O-C", "--resume: no log file"),
            (not_a_log, "3C3O-C", "has no mission_start event: not a mission log"),
            # a resumed world would walk the people and play the requests and faults (a drain) again
            (log, "3C3O-C", "the log is of mission 'm', not "),  # another mission's log
            (log, "examples/missions/operator-and-faults.toml",
             "--resume: operator-and-faults has people, requests, faults, assertions, whose state the mission log "
             "does not hold")]:
        done = subprocess.run(hrt("world", "--mission", f"res{os.getpid()}", "--scenario", scenario, "--resume",
                                  str(resume)), capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert done.returncode == 2 and message in done.stderr, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1
    # and a new mission does not write into a log that holds one: it would read back as a single mission
    done = subprocess.run(hrt("world", "--mission", f"res{os.getpid()}", "--scenario", "3C3O-C", "--log", str(log)),
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 2 and "already holds a mission's events" in done.stderr
    assert log.read_bytes().count(b"\n") == 1  # untouched
    assert processes_of(f"res{os.getpid()}") == []


def test_a_taken_port_is_named(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = subprocess.run(hrt("mission", "--headless", "--out", str(tmp_path), "--listen", f"tcp/127.0.0.1:{port}"),
                              capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 2
    assert f"--listen tcp/127.0.0.1:{port}: the port is already taken" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


GARBAGE = {
    "malformed JSON": b'{"schema": "hrt.command/1", "sender": ',
    "wrong schema": b'{"schema": "hrt.nope/9", "sender": "x", "stamp_s": 0, "seq": 0, "data": {}}',
    "wrong types": b'{"schema": "hrt.command/1", "sender": "x", "stamp_s": 0, "seq": 0, '
                   b'"data": {"command_id": 5, "verb": "fly", "target": []}}',
    "oversize": b'{"schema": "hrt.command/1", "pad": "' + b"x" * 300_000 + b'"}',
    "another type": b'{"schema": "hrt.tick_done/1", "sender": "x", "stamp_s": 0, "seq": 0, '
                    b'"data": {"node_id": "x", "step": 1}}',
    "ids out of range": b'{"schema": "hrt.awards/1", "sender": "x", "stamp_s": 0, "seq": 0, '
                        b'"data": {"won": {"c000": 99999}, "owned": {"carry": [99999]}, "reserved": {}}}',
}
# every key a node listens to, with the login that may put there (the router drops any other's put): a tool of
# each role gone wrong
LISTENED = {"operator": ["robot/c000/cmd", "robot/carrier/cmd", "robot/all/cmd"],
            "robot": ["team/all/victims/x", "team/all/bid", "team/all/release", "robot/c000/state", "robot/c000/ack"],
            "world": ["team/all/awards", "team/conflicts", "team/assignment", "world/end", "world/start"]}
QUERIED = ["world/sense", "world/rule/c000", "world/constants", "world/start", "team/assignment"]


def test_malformed_payloads_on_every_key_are_dropped_and_counted_and_nothing_crashes(tmp_path):
    import zenoh

    mission = f"junk{os.getpid()}"
    port = free_port()
    with launched(mission_argv(mission, port, tmp_path, 120.0), tmp_path / "mission.out", mission) as launcher:
        wait_for_start(tmp_path)
        sessions = {user: zenoh.open(operator_config(mission, port, user)) for user in LISTENED}
        try:
            for _ in range(20):
                for user, listened in LISTENED.items():
                    for key in listened:
                        for payload in GARBAGE.values():
                            sessions[user].put(f"hrt/{mission}/{key}", payload)
                time.sleep(0.05)  # a burst at a time: Zenoh drops what a congested link cannot carry
            for key in QUERIED:
                for payload in GARBAGE.values():
                    list(sessions["robot"].get(f"hrt/{mission}/{key}", payload=payload, timeout=1.0))
        finally:
            for session in sessions.values():
                session.close()
        assert launcher.wait(timeout=120) == 0, (tmp_path / "mission.out").read_text()
    results = read_json(tmp_path / "results.json")
    assert results["end"] == "duration reached" and results["nodes_lost"] == []
    assert results["rescued"] > 0
    assert all(r["states_heard"] > 100 for r in results["robots"].values())  # nobody stopped talking
    robot_log = (tmp_path / "logs" / "c000.err").read_text()
    world_log = (tmp_path / "logs" / "world.err").read_text()
    for key in ("robot/c000/cmd", "robot/all/cmd", "team/all/awards", "team/conflicts", "world/end"):
        assert f"hrt/{mission}/{key}: dropped a message" in robot_log, key
    for key in ("team/all/bid", "robot/c000/state", "world/sense", "world/rule/c000"):
        assert f"hrt/{mission}/{key}: " in world_log, key
    summary = [line for line in robot_log.splitlines() if f"c000: dropped on hrt/{mission}/team/all/awards:" in line]
    assert len(summary) == 1
    for reason in ("malformed JSON", "unknown schema", "bad data", "oversize"):
        assert reason in summary[0], reason
    assert "a TickDone where a Awards belongs" in robot_log
    assert "awards naming victims the mission does not have" in robot_log


@pytest.mark.parametrize("scenario", ["default", "6O"])
def test_lockstep_over_zenoh_gives_exactly_the_in_process_trial(tmp_path, scenario):
    import msgspec

    from hrt.runner import run_trial
    from hrt.scenario import load_scenario

    mission = f"lock{os.getpid()}{scenario}"
    done = subprocess.run(hrt("mission", "--lockstep", "--scenario", scenario, "--duration", "60", "--seed", "3",
                              "--headless", "--listen", f"tcp/127.0.0.1:{free_port()}", "--out", str(tmp_path),
                              "--mission", mission), capture_output=True, text=True, timeout=200, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    over_zenoh = read_json(tmp_path / "results.json")["trial"]
    in_process = msgspec.to_builtins(run_trial(load_scenario(scenario).with_duration(60.0), 3))
    assert over_zenoh == in_process
    assert in_process["rescued"] > 0
    assert processes_of(mission) == []


def test_only_operators_may_command_thousands_of_attempts_none_obeyed_and_the_operator_is_told(tmp_path):
    import json as json_module

    import zenoh

    mission = f"sec{os.getpid()}"
    port = free_port()
    attempts = 2000
    with launched(mission_argv(mission, port, tmp_path, 3000.0), tmp_path / "mission.out", mission) as launcher:
        wait_for_start(tmp_path)
        config = operator_config(mission, port)
        config.insert_json5("transport/auth/usrpwd", '{"user": "intruder", "password": "guess"}')
        with pytest.raises(zenoh.ZError):  # no credentials of the mission: no session at all
            zenoh.open(config)
        robot = json_module.loads(credentials(mission).read_text())["users"]["robot"]["password"]
        config.insert_json5("transport/auth/usrpwd", json_module.dumps({"user": "robot", "password": robot}))
        with zenoh.open(config) as session:  # a robot's credentials: connected, but may not command
            for k in range(attempts):
                command = {"command_id": f"forged-{k}", "verb": "estop", "target": "all", "operator": "robot"}
                session.put(f"hrt/{mission}/robot/all/cmd", json_module.dumps(
                    {"schema": "hrt.command/1", "sender": "robot", "stamp_s": 0.0, "seq": k, "data": command}))
                if k % 200 == 199:
                    time.sleep(0.05)
            time.sleep(2.0)
        command = subprocess.run([sys.executable, "examples/command.py", "pause", "c000", "--connect",
                                  f"tcp/127.0.0.1:{port}", "--mission", mission, "--credentials",
                                  str(credentials(mission))], capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert "c000: accepted" in command.stdout  # an operator's command gets through
        time.sleep(2.0)
        launcher.send_signal(signal.SIGINT)
        assert launcher.wait(timeout=60) == 130
    log = read_log(tmp_path / "mission.log")
    acks = [e for e in log.events if e.event == "ack"]
    assert not any("forged-" in e.detail for e in acks)  # 0 obeyed: no robot even saw one
    assert any(e.robot_id == "c000" and " pause accepted " in f" {e.detail} " for e in acks)
    refused = [e for e in log.events if e.event == "refused"]
    assert sum(e.count for e in refused) == attempts and all("'robot'" in e.detail for e in refused)
    results = read_json(tmp_path / "results.json")
    assert results["secured"] is True and results["commands_refused_by_router"] == attempts


def test_a_launcher_killed_outright_leaves_no_process_behind(tmp_path):
    mission = f"orphan{os.getpid()}"
    launcher = start(hrt("mission", "--speed", "5", "--duration", "3000", "--headless", "--scenario", "mission",
                         "--listen", f"tcp/127.0.0.1:{free_port()}", "--out", str(tmp_path), "--mission", mission),
                     tmp_path / "mission.out")
    try:
        wait_for_start(tmp_path)
        found = subprocess.run(["pgrep", "-P", str(launcher.pid)], capture_output=True, text=True)
        children = [int(p) for p in found.stdout.split()]
        assert len(children) == 12  # the router, the world, 3 drones, 7 robots
        launcher.kill()
        launcher.wait()

        def gone(pid: int) -> bool:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return True
            return subprocess.run(["ps", "-o", "stat=", "-p", str(pid)], capture_output=True,
                                  text=True).stdout.strip().startswith("Z")

        wait_for(lambda: all(gone(p) for p in children), "every process of the mission to end", timeout_s=30)
    finally:
        kill_all(mission)


def test_a_mission_on_an_ordinary_router_and_a_robot_id_used_twice(tmp_path):
    mission = f"ext{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = start([sys.executable, "-m", "comms.router", "--listen", endpoint], tmp_path / "router.out")
    try:
        wait_for(lambda: "ready" in (tmp_path / "router.out").read_text(), "the router")
        # 200 s at 20x: long enough that the second c001 (a process that takes seconds to start on a loaded
        # machine) still finds the first one there (60 s ended first now and then)
        launcher = start(hrt("mission", "--scenario", "3C3O-C", "--uav-model", "kinematic", "--speed", "20",
                             "--duration", "200", "--headless", "--connect", endpoint, "--out", str(tmp_path / "m"),
                             "--mission", mission), tmp_path / "mission.out")
        wait_for_start(tmp_path / "m")
        twice = subprocess.run(hrt("robot", "--id", "c001", "--connect", endpoint, "--mission", mission,
                                   "--scenario", "3C3O-C"), capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert twice.returncode == 2
        assert f"robot id 'c001' is already in use in mission '{mission}'" in twice.stderr
        assert len(twice.stderr.strip().splitlines()) == 1
        # the router dies and comes back: every node loses every token at once, the robots hold, and nobody
        # counts as gone (the world had put every robot's load down, and the robots were never told)
        log_path = tmp_path / "m" / "mission.log"
        wait_for(lambda: log_path.read_text().count('"pick_up"') >= 3, "pick-ups")
        router.kill()
        router.wait()
        time.sleep(2.0)
        router = start([sys.executable, "-m", "comms.router", "--listen", endpoint], tmp_path / "router2.out")
        assert launcher.wait(timeout=120) == 0, (tmp_path / "mission.out").read_text()
    finally:
        router.terminate()
        router.wait(timeout=10)
        kill_all(mission)
    results = read_json(tmp_path / "m" / "results.json")
    assert results["rescued"] > 0 and results["nodes_lost"] == []
    events = read_log(tmp_path / "m" / "mission.log").events
    assert [e for e in events if e.event in ("robot_left", "dropped")] == []
    assert {e.robot_id for e in events if e.event == "world_back"} == {"c000", "c001", "c002", "o000", "o001", "o002"}
    check_log_against_score(events, results["rescued"])


@pytest.mark.parametrize("ids, extra, message", [
    ("c000,c000", [], "--id 'c000,c000': c000 named twice"),
    ("c000,o000", ["--body", "mavlink:udp:127.0.0.1:14999"], "several robots in one process need kinematic bodies"),
    ("c000,c001", ["--lockstep"], "several robots in one process need kinematic bodies"),
    ("c000,zz9", [], "robot 'zz9' is not in scenario"),
])
def test_a_bad_robot_group_is_one_line_and_exit_2(ids, extra, message):
    done = subprocess.run(hrt("robot", "--id", ids, "--scenario", "3C3O-C", "--connect", f"tcp/127.0.0.1:{free_port()}",
                              "--mission", f"badgroup{os.getpid()}", "--timeout", "1", *extra),
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_a_drone_started_at_another_speed_than_the_mission_is_named_and_one_at_its_speed_flies(tmp_path):
    mission = f"pace{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    common = ["--mission", mission, "--connect", endpoint, "--scenario", "3C3O-C"]
    router = start([sys.executable, "-m", "comms.router", "--listen", endpoint], tmp_path / "router.out")
    procs = [router]
    try:
        wait_for(lambda: "ready" in (tmp_path / "router.out").read_text(), "the router")
        procs.append(start(hrt("world", *common, "--speed", "20", "--duration", "600", "--expect", "1",
                               "--log", str(tmp_path / "mission.log")), tmp_path / "world.out"))
        for uav_speed, expected in (("1", "refused"), ("20", "flies")):
            link = free_port()
            drone = start(hrt("uav", "--model", "point-mass", "--speed", uav_speed, "--gcs", f"udp:127.0.0.1:{link}",
                              "--listen", "udp:127.0.0.1:0", "--param", "FS_LINK_ENABLE=0"),
                          tmp_path / f"uav{uav_speed}.out")
            procs.append(drone)
            robot = start(hrt("robot", "--id", "o000", *common, "--body", f"mavlink:udp:127.0.0.1:{link}"),
                          tmp_path / f"o000-{uav_speed}.out")
            procs.append(robot)
            said = tmp_path / f"o000-{uav_speed}.out"
            if expected == "refused":
                assert robot.wait(timeout=60) == 2, said.read_text()
                assert "runs at about 1x, the mission at 20x" in said.read_text()
                assert "start its hrt uav with --speed 20" in said.read_text()
                drone.kill()
                drone.wait()
            else:
                wait_for(lambda: "hrt robot o000: observer" in said.read_text(), "the drone's robot at work")
                assert robot.poll() is None, said.read_text()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        kill_all(mission)


def test_a_drone_port_already_taken_is_named_and_the_offset_moves_the_drones(tmp_path):
    import socket

    mission = f"udp{os.getpid()}"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        offset = port - 14600 - 1  # the second drone's companion link would take it
        done = subprocess.run(hrt("mission", "--headless", "--out", str(tmp_path), "--mission", mission,
                                  "--listen", f"tcp/127.0.0.1:{free_port()}", "--drone-port-offset", str(offset)),
                              capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.strip() == (f"hrt mission: error: drone o001's companion link: udp port {port} is already "
                                   "taken (Address already in use) (another mission's drones? --drone-port-offset N "
                                   "moves them)")
    assert processes_of(mission) == []
