"""The console without a terminal, against the fake mission over real Zenoh on loopback (in process and as `hrt console`)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from console_harness import FakeMission
from zenoh_harness import free_tcp_endpoint

from comms.zenoh_bus import ZenohBus
from comms.zenoh_config import build_config
from hrt.clock import WallClock
from hrt.envelope import EnvelopeCodec
from hrt.messages import MESSAGE_TYPES
from human_interface.command import session_reaches_others
from human_interface.console import run_console

ROBOTS = {"c1": "carrier", "c2": "carrier", "o1": "observer", "s1": "supplier"}
HRT = [sys.executable, "-m", "hrt.cli", "console"]


@pytest.fixture
def mission():
    endpoint = free_tcp_endpoint()
    with FakeMission(ROBOTS, listen=endpoint, silent=["s1"]) as fake:
        fake.endpoint = endpoint
        yield fake


def console(mission, lines, ack_timeout_s=1.0):
    config = build_config(mode="client", connect=[mission.endpoint])
    out = io.StringIO()
    with ZenohBus.open(config, "default", EnvelopeCodec(MESSAGE_TYPES), sender="alice", clock=WallClock()) as bus:
        code = run_console(bus, None, "alice", script=lines, output=out, ack_timeout_s=ack_timeout_s,
                           link_up=session_reaches_others, where=mission.endpoint)
    return code, out.getvalue().splitlines()


def after(lines, echo):
    """The lines a script line printed (up to the next echo)."""
    start = lines.index(f"> {echo}") + 1
    rest = lines[start:]
    end = next((i for i, line in enumerate(rest) if line.startswith("> ")), len(rest))
    return rest[:end]


def test_pause_shows_the_acks_and_the_expectation_holds_then_resume(mission):
    code, lines = console(mission, ["wait 0.3", "pause c1", "expect c1 paused within 2", "status c1",
                                    "resume c1", "expect c1 free within 2", "expect c1 moving"])
    assert code == 0, lines
    pause = after(lines, "pause c1")
    assert pause[0].startswith("sent pause c1 (alice-") and pause[0].endswith(") to c1")
    assert "c1: pause c1: accepted" in pause + after(lines, "expect c1 paused within 2")
    assert "ok: expect c1 paused within 2" in after(lines, "expect c1 paused within 2")
    assert "  energy 80%; body holding; operator paused" in after(lines, "status c1")
    assert "c1: resume c1: done" in after(lines, "resume c1") + after(lines, "expect c1 free within 2")
    assert after(lines, "expect c1 moving") == ["ok: expect c1 moving"]


def test_a_kind_target_reaches_every_robot_of_the_kind_and_a_rejection_shows_its_reason(mission):
    code, lines = console(mission, ["wait 0.3", "estop carrier", "resume c2", "release all"])
    assert code == 0, lines
    estop = after(lines, "estop carrier")
    assert estop[0].endswith("to c1, c2")
    assert {"c1: estop carrier: accepted", "c2: estop carrier: accepted", "c1: estop carrier: done"} <= set(estop)
    assert "c2: resume c2: rejected: estopped: only release resumes" in after(lines, "resume c2")
    release = after(lines, "release all")
    assert "c1: release all: done" in release and "o1: release all: rejected: not estopped: nothing to release" in release
    assert any(line.startswith("no answer to release all") and line.endswith("from: s1") for line in release)


def test_bad_lines_do_not_stop_the_script_and_nothing_is_sent_for_them(mission):
    code, lines = console(mission, ["wait 0.3", "fly c1", "goto c1 500 5", "pause nobody", "pause o1",
                                    "expect o1 paused within 2"])
    assert code == 2  # the script ran to its end, but some of its lines were refused
    assert after(lines, "fly c1") == [lines[lines.index("> fly c1") + 1]] and "unknown command 'fly'" in after(lines, "fly c1")[0]
    assert after(lines, "goto c1 500 5") == ["goto: (500, 5) is outside the mission area x 0..100, y 0..80"]
    assert after(lines, "pause nobody")[0].startswith("unknown robot or kind 'nobody'")
    assert "ok: expect o1 paused within 2" in after(lines, "expect o1 paused within 2")
    assert mission.commands_received == 1  # only `pause o1` went out


def test_an_expectation_that_fails_stops_the_script_and_names_itself(mission):
    code, lines = console(mission, ["wait 0.3", "expect c1 paused within 0.3", "pause c1"])
    assert code == 1
    assert lines[-1] == "expectation failed: expect c1 paused within 0.3 (c1 is operator free, body moving)"
    assert "> pause c1" not in lines
    assert mission.commands_received == 0


def test_a_goto_is_obeyed_and_tree_and_map_show_the_mission(mission):
    code, lines = console(mission, ["wait 0.3", "goto o1 50 40", "expect o1 holding within 5", "tree o1", "map"])
    assert code == 0, lines
    assert "o1: goto o1 50 40: done" in after(lines, "goto o1 50 40") + after(lines, "expect o1 holding within 5")
    tree = after(lines, "tree o1")
    assert tree[0].startswith("tree o1 at ") and tree[0].endswith("running Needs > Operator > GoTo")
    drawn = after(lines, "map")
    assert drawn[-1] == "robots: 1 c1  2 c2  3 o1  4 s1"
    rows = [line[1:-1] for line in drawn if line.startswith("|")]
    assert rows[len(rows) // 2][len(rows[0]) // 2] == "3"  # o1 holds at the middle of the 100 x 80 area


def test_hrt_console_runs_a_script_file_and_reads_stdin_when_it_is_not_a_terminal(mission, tmp_path: Path):
    script = tmp_path / "pause.hrt"
    script.write_text("# pause the observer and check it\nwait 0.3\npause observer\nexpect o1 paused within 2\n")
    done = subprocess.run([*HRT, "--connect", mission.endpoint, "--operator", "bob", "--script", str(script)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "o1: pause observer: accepted" in done.stdout and "ok: expect o1 paused within 2" in done.stdout
    piped = subprocess.run([*HRT, "--connect", mission.endpoint], input="wait 0.3\nexpect o1 estop\n",
                           capture_output=True, text=True, timeout=60)
    assert piped.returncode == 1
    assert piped.stdout.splitlines()[-1].startswith("expectation failed: expect o1 estop (o1 is operator paused")


def test_with_no_mission_reachable_an_order_is_one_line_and_the_console_keeps_running(tmp_path: Path):
    endpoint = free_tcp_endpoint()  # nobody listens there
    done = subprocess.run([*HRT, "--connect", endpoint], input="pause all\nhelp pause\nestop c1\n",
                          capture_output=True, text=True, timeout=60, env={**os.environ, "HRT_STATE_DIR": str(tmp_path)})
    lines = done.stdout.splitlines()
    # no credentials either: a secured router would refuse the session just as an absent one does, so both are named
    missing = tmp_path / "default" / "credentials.json"
    assert lines[0] == (f"hrt console: cannot reach a Zenoh router at {endpoint}: is it running? (orders are not sent "
                        f"until it answers); and no credentials were found for mission 'default' at {str(missing)!r}: "
                        "a secured mission wants them (is the mission name right? or give --credentials FILE)")
    assert after(lines, "pause all") == [f"no mission reachable at {endpoint}: nothing sent"]
    assert after(lines, "help pause") == ["pause TARGET: hold where it is (a UGV stops, a UAV hovers), keeping its task"]
    assert after(lines, "estop c1") == [f"no mission reachable at {endpoint}: nothing sent"]
    assert done.returncode == 2


def test_a_script_is_any_readable_file_but_a_folder_or_a_missing_one_is_one_line(tmp_path: Path):
    endpoint = free_tcp_endpoint()
    env = {**os.environ, "HRT_STATE_DIR": str(tmp_path)}
    for script, code, said in ((str(tmp_path / "none.hrt"), 2, "does not exist"),
                               (str(tmp_path), 2, "is a directory, not a file of commands"),
                               ("/dev/null", 0, "")):  # an empty script: nothing to do, done
        done = subprocess.run([*HRT, "--connect", endpoint, "--script", script], capture_output=True, text=True,
                              timeout=60, env=env)
        assert done.returncode == code, done.stdout + done.stderr
        assert said in done.stderr and "Traceback" not in done.stderr


def test_a_console_knows_the_missions_robots_from_the_team_assignment_before_their_first_states():
    from hrt import keys
    from hrt.bus import InMemoryBus
    from hrt.clock import LockstepClock
    from hrt.messages import Command, ConstantsRequest, TeamAssignment, TeamMember
    from human_interface.session import BAD, DONE, OperatorSession

    def member(robot_id, kind):
        return TeamMember(robot_id=robot_id, kind=kind, team="t0", strip_index=0, strip_count=1, sees_whole_area=False)

    clock = LockstepClock()
    bus = InMemoryBus(EnvelopeCodec(MESSAGE_TYPES), clock=clock)
    lines: list[str] = []
    sent: list[tuple[str, Command]] = []
    bus.subscribe(keys.ALL_COMMANDS, lambda key, c: sent.append((key, c)))
    session = OperatorSession(bus, "alice", lines.append, clock=clock)
    # no world yet: only robots heard of are known
    assert session.execute("pause c000") == BAD and sent == []
    assert lines[-1].startswith("unknown robot or kind 'c000'")
    team = TeamAssignment(members=(member("c000", "carrier"), member("o000", "observer")))
    asked: list[ConstantsRequest] = []
    bus.serve(keys.ASSIGNMENT, lambda key, request: asked.append(request) or team)
    clock.advance(10.0)  # past the console's pause between asks
    # a world that answers: every robot of the mission is known, though none has published a state yet
    assert session.execute("pause c000") == DONE
    assert session.execute("pause observer") == DONE
    bus.pump()
    assert [(key, c.target) for key, c in sent] == [("robot/c000/cmd", "c000"), ("robot/observer/cmd", "observer")]
    assert lines[-1].startswith("sent pause observer") and lines[-1].endswith("to o000")
    assert len(asked) == 1  # asked once; later changes come on the key
    bus.publish(keys.ASSIGNMENT, TeamAssignment(members=(*team.members, member("s000", "supplier")), revision=1))
    bus.pump()
    assert session.execute("resume s000") == DONE
