"""The launcher's report of a live mission: only the mission's robots, each on its own key, make its tracks."""

from __future__ import annotations

from hrt import keys
from hrt.messages import RobotState
from hrt.mission_report import MissionWatch, report


def state(robot_id: str, t_s: float, x_m: float, energy: float = 1.0) -> RobotState:
    return RobotState(robot_id=robot_id, kind="carrier", team="t0", stamp_s=t_s, x_m=x_m, y_m=0.0, z_m=0.0,
                      vx_m_s=0.0, vy_m_s=0.0, energy_fraction=energy, body_mode="moving", operator_mode="", need="",
                      task="", load=0, award=None, rounds=0)


def test_states_of_robots_the_mission_does_not_have_or_on_another_robots_key_are_counted_not_tracked():
    watch = MissionWatch(robot_ids=frozenset({"c000", "c001"}))
    watch.on_state(keys.robot_state("c000"), state("c000", 0.0, 0.0))
    watch.on_state(keys.robot_state("c000"), state("c000", 0.5, 3.0, energy=0.9))
    watch.on_state(keys.robot_state("zz01"), state("zz01", 0.5, 1.0))  # a robot the mission does not have
    watch.on_state(keys.robot_state("c000"), state("c001", 0.5, 50.0))  # c001's name on c000's key
    watch.on_state(keys.robot_state("c000"), state("zz01", 0.5, 9.0))
    doc = report(watch, {})
    assert sorted(doc["robots"]) == ["c000"]
    assert doc["robots"]["c000"]["distance_m"] == 3.0 and doc["robots"]["c000"]["states_heard"] == 2
    assert doc["states_ignored"] == {"robot/c000/state": 2, "robot/zz01/state": 1}
    anyone = MissionWatch()  # not told the roster: every state is a robot's
    anyone.on_state(keys.robot_state("zz01"), state("zz01", 0.0, 0.0))
    assert sorted(report(anyone, {})["robots"]) == ["zz01"] and report(anyone, {})["states_ignored"] == {}


def test_the_printed_report_cuts_no_cell_off_a_terminal(capsys, monkeypatch):
    from hrt.commands.mission import _print_report

    monkeypatch.delenv("COLUMNS", raising=False)
    watch = MissionWatch(robot_ids=frozenset({"o000"}))
    watch.on_state(keys.robot_state("o000"), RobotState(
        robot_id="o000", kind="observer", team="t0", stamp_s=0.0, x_m=0.0, y_m=0.0, z_m=10.0, vx_m_s=0.0,
        vy_m_s=0.0, energy_fraction=1.0, body_mode="moving", operator_mode="", need="", task="", load=0, award=None,
        rounds=12))
    _print_report({**report(watch, {}), "victims": 130})
    printed = capsys.readouterr().out
    for whole in ("observer", "recharges", "commands obeyed", "distance (m)", "energy (%)", "o000"):
        assert whole in printed, whole
    assert "…" not in printed


def test_the_headless_progress_line_counts_only_the_robots_still_reporting(capsys):
    from types import SimpleNamespace

    from hrt.commands.mission import _Headless

    def track(stamp_s):
        return SimpleNamespace(last=SimpleNamespace(stamp_s=stamp_s))

    # nine robots of a killed process last spoke at 20 s; eight others speak on
    tracks = {f"c{k:03d}": track(20.0) for k in range(9)} | {f"c{k:03d}": track(59.5) for k in range(9, 17)}
    watch = SimpleNamespace(tracks=tracks, score=SimpleNamespace(rescued=3))
    _Headless(watch, scenario=None, real=None).update()
    assert capsys.readouterr().err.strip() == "t =    60 s: 3 rescued, 8 robots reporting"


def test_a_team_that_did_not_keep_up_is_told_and_one_that_did_is_not():
    from hrt.mission_report import keep_up_note

    def doc(heard: list[int]) -> dict:  # 60 s of mission at 2 Hz: 120 decision ticks
        return {"mission_time_s": 60.0, "speed": 30.0,
                "robots": {f"c{k:03d}": {"states_heard": n} for k, n in enumerate(heard)}}

    assert keep_up_note(doc([118, 120, 119, 117]), 0.5) == ""
    assert keep_up_note(doc([118, 120, 10, 0]), 0.5) == ""  # two robots lost: the rest kept up
    note = keep_up_note(doc([30, 2, 2, 118]), 0.5)
    assert note.startswith("note: 3 of 4 robots published less than 50 % of their decision ticks (median 25 %)")
    assert "at --speed 30" in note and "try a lower --speed" in note
