"""Scripted missions with people live: real processes, real Zenoh on loopback, high speed, seconds of wall time.

The medic mission served by the teams the world's needs arbiter forms; a failed assertion is exit 1 naming it;
a plain Zenoh tool's request for a person the mission does not have is refused with the reason while the mission
goes on; a carrier killed (kill -9) with the requested victim on board: the team is formed again and the victim
still rescued."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import pytest
from mission_harness import ROOT, free_port, hrt, launched, pid_of, processes_of, wait_for, wait_for_start
from test_live_parts import check_log_against_score
from test_mission_live import credentials

from hrt.live_team import records_of
from hrt.mission_log import read_log

pytestmark = pytest.mark.timeout(240)

CARRIER_FAILS = (ROOT / "examples" / "missions" / "carrier-fails.toml").read_text()


def live(scenario: str, mission: str, port: int, out, speed: float, *extra: str) -> list[str]:
    return hrt("mission", "--scenario", str(scenario), "--uav-model", "kinematic", "--speed", str(speed), "--headless",
               "--listen", f"tcp/127.0.0.1:{port}", "--out", str(out), "--mission", mission, *extra)


def without_faults(text: str) -> str:
    return re.sub(r"\[\[faults\]\]\n(?:[^\[\n].*\n)*", "", text)


def test_the_medic_mission_live_serves_both_kinds_of_request_and_its_log_says_why_each_robot_went(tmp_path):
    mission = f"medic{os.getpid()}"
    done = subprocess.run(live("examples/missions/medic.toml", mission, free_port(), tmp_path, 30.0),
                          capture_output=True, text=True, timeout=200, cwd=ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    verdicts = [line for line in done.stdout.splitlines() if line.startswith(("PASS", "FAIL"))]
    assert [v.split(":")[0] for v in verdicts] == [
        "PASS rescued at least 40", "PASS no robot within 3 m of a person faster than 0.5 m/s",
        "PASS every request served within 150 s"]
    log = read_log(tmp_path / "mission.log")
    assert log.bad_lines == []
    served = [e for e in log.events if e.event == "request_served"]
    assert {e.detail.split("(")[1].split(" ")[0] for e in served} == {"supplies", "carry"}
    records = records_of(log.events)
    for e in served:  # each robot that served a request was sent by an arbiter record about that request
        request_id = e.detail.split(" ")[0]
        assert any(r.subject == request_id and r.need == "human request" and e.robot_id in r.robots for r in records), e
    assert any(e.event == "hand_over" and e.robot_id == "s000" for e in log.events)
    assert processes_of(mission) == []


def test_a_failed_assertion_exits_1_naming_it_and_a_tools_request_for_a_stranger_is_refused_meanwhile(tmp_path):
    scenario = tmp_path / "impossible.toml"
    scenario.write_text(CARRIER_FAILS + '\n[[assertions]]\nkind = "rescued_at_least"\ncount = 1000\n')
    mission = f"fails{os.getpid()}"
    port = free_port()
    argv = live(scenario, mission, port, tmp_path / "m", 20.0, "--duration", "60")
    with launched(argv, tmp_path / "mission.out", mission) as launcher:
        wait_for_start(tmp_path / "m")
        asked = subprocess.run([sys.executable, "examples/request.py", "ghost", "carry", "--connect",
                                f"tcp/127.0.0.1:{port}", "--mission", mission, "--credentials", str(credentials(mission))],
                               capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert asked.returncode == 0, asked.stderr
        assert "refused: unknown person 'ghost'" in asked.stdout
        assert launcher.wait(timeout=120) == 1
    out = (tmp_path / "mission.out").read_text()
    assert "FAIL rescued at least 1000: rescued " in out
    assert "PASS every request served within 200 s" in out
    assert re.search(r"\n[12] of 4 assertion\(s\) failed \(times good to 1 s\)\n", out)
    log = read_log(tmp_path / "m" / "mission.log")
    assert any(e.event == "request_refused" and "unknown person 'ghost'" in e.detail for e in log.events)
    assert any(e.event == "mission_end" and e.detail == "duration reached" for e in log.events)


def test_a_carrier_killed_with_the_requested_victim_on_board_the_team_is_formed_again_and_the_victim_rescued(tmp_path):
    scenario = tmp_path / "carrier-killed.toml"
    scenario.write_text(without_faults(CARRIER_FAILS))
    mission = f"killed{os.getpid()}"
    out = tmp_path / "m"
    log_path = out / "mission.log"
    argv = live(scenario, mission, free_port(), out, 20.0, "--duration", "240")
    with launched(argv, tmp_path / "mission.out", mission) as launcher:
        wait_for_start(out)

        def carrying():
            events = read_log(log_path).events
            teams = [r for r in records_of(events) if r.subject == "script-0" and r.robots]
            request = next((e for e in events if e.event == "request" and e.detail.startswith("script-0")), None)
            if not teams or request is None:
                return None
            victim = int(request.detail.split("victim ")[1])
            lead = teams[-1].robots[0]
            if any(e.event == "pick_up" and e.robot_id == lead and e.victims == (victim,) for e in events):
                return lead, victim
            return None
        lead, victim = wait_for(carrying, "the lead to pick the requested victim up")
        os.kill(pid_of(mission, lead), signal.SIGKILL)
        assert launcher.wait(timeout=150) == 0, (tmp_path / "mission.out").read_text()
    events = read_log(log_path).events
    assert [e.robot_id for e in events if e.event == "robot_left"] == [lead]
    assert any(e.event == "dropped" and e.robot_id == lead and victim in e.victims for e in events)
    again = [r for r in records_of(events) if r.subject == "script-0" and "failure" in r.trigger and r.robots]
    assert again and lead not in again[0].robots
    rescued_by = [e.robot_id for e in events if e.event == "drop_off" and victim in e.victims]
    assert len(rescued_by) == 1 and rescued_by[0] != lead
    assert any(e.event == "request_served" and e.detail.startswith("script-0") for e in events)
    results = (out / "results.json").read_text()
    check_log_against_score(events, int(re.search(r'"rescued": (\d+)', results).group(1)))


def test_a_bad_scenario_file_is_one_line_and_exit_2_before_anything_starts(tmp_path):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(CARRIER_FAILS.replace("at_s = 2.0", "at_s = -2.0"))
    mission = f"bad{os.getpid()}"
    done = subprocess.run(live(scenario, mission, free_port(), tmp_path / "m", 20.0), capture_output=True, text=True,
                          timeout=60, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "requests[0]" in done.stderr and "at_s" in done.stderr, done.stderr
    assert not (tmp_path / "m" / "mission.log").exists() and processes_of(mission) == []
