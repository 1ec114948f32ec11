"""`hrt log FILE` as a user runs it: a real subprocess over a mission log written by MissionLog."""

import json
import subprocess
import sys

from hrt.clock import LockstepClock
from hrt.messages import MissionEvent
from hrt.mission_log import MissionLog


def hrt_log(*args):
    return subprocess.run([sys.executable, "-m", "hrt.cli", "log", *args], capture_output=True, text=True, timeout=60)


def write(path, events):
    log = MissionLog(path, LockstepClock())
    for event in events:
        log.append(event)
    log.close()


def test_a_log_is_summarised_with_its_robots_and_its_people_apart(tmp_path):
    path = tmp_path / "mission.log"
    write(path, [
        MissionEvent(event="mission_start", stamp_s=0.0),
        MissionEvent(event="robot_joined", stamp_s=0.0, robot_id="c000"),
        MissionEvent(event="request", stamp_s=3.0, robot_id="medic1", detail="r1: carry victim 4"),
        MissionEvent(event="pick_up", stamp_s=10.0, robot_id="c000", victims=(4,)),
        MissionEvent(event="pick_up", stamp_s=12.0, robot_id="c000", victims=(7,)),
        MissionEvent(event="danger", stamp_s=14.0, robot_id="medic1"),
        # a tool asked for someone the mission does not have: refused, and not one of its people for that
        MissionEvent(event="request_refused", stamp_s=15.0, robot_id="nobody", detail="t1: unknown person 'nobody'"),
        MissionEvent(event="drop_off", stamp_s=40.0, robot_id="c000", victims=(4, 7), count=2),
    ])
    with open(path, "ab") as f:
        f.write(b"{not json\n")  # a torn last line, as after kill -9
    out = hrt_log(str(path), "--json")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["robots"] == ["c000"] and summary["people"] == ["medic1"]
    assert summary["rescued"] == 2 and summary["picked_up_by"] == {"c000": 2}
    assert summary["by_type"]["pick_up"] == 2 and summary["bad_lines"] == [9]
    assert (summary["first_s"], summary["last_s"]) == (0.0, 40.0)
    table = hrt_log(str(path))
    assert table.returncode == 0 and "people its events name (who walked, asked or was in danger): medic1" in table.stdout and "2 rescued" in table.stdout


def test_a_missing_or_empty_log_is_one_line_and_exit_2(tmp_path):
    missing = hrt_log(str(tmp_path / "nope.log"))
    empty = tmp_path / "empty.log"
    empty.write_text("")
    blank = hrt_log(str(empty))
    for out, what in ((missing, "no log file"), (blank, "holds no mission event")):
        assert out.returncode == 2 and what in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_the_unreadable_lines_are_named_on_the_summary_line_however_narrow(tmp_path):
    import os

    path = tmp_path / "torn [1].log"  # a "[" in the name is not markup either
    write(path, [MissionEvent(event="mission_start", stamp_s=0.0), MissionEvent(event="pick_up", stamp_s=1.0,
                                                                              robot_id="c000", victims=(3,))])
    with open(path, "ab") as f:
        f.write(b"{not json\n")  # line 3
        f.write(b'{"event": "drop_off"}\n')  # line 4: JSON, but not an event (no stamp_s)
    out = subprocess.run([sys.executable, "-m", "hrt.cli", "log", str(path)], capture_output=True, text=True,
                         timeout=60, env={**os.environ, "COLUMNS": "40"})
    assert out.returncode == 0, out.stderr
    first = out.stdout.splitlines()[0]
    assert first.startswith(f"{path}: 2 events") and first.endswith("; 2 lines are not mission events: 3, 4")
