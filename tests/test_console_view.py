"""What the operator sees, rendered from snapshots without a terminal; the snapshot and the ack tracker."""

from console_harness import CONSTANTS

from hrt.messages import Ack, MissionEvent, RobotState, Score, TreeSnapshot, VictimReport
from human_interface import view
from human_interface.acks import AckTracker
from human_interface.snapshot import MissionSnapshot


def state(robot_id, kind="carrier", x=10.0, y=20.0, operator_mode="", body_mode="moving", **kw):
    fields = dict(robot_id=robot_id, kind=kind, team="t1", stamp_s=3.0, x_m=x, y_m=y, z_m=0.0, vx_m_s=1.0,
                  vy_m_s=0.0, energy_fraction=0.42, body_mode=body_mode, operator_mode=operator_mode,
                  need="capability", task="carry victim 3", load=1, award=3, rounds=2)
    fields.update(kw)
    return RobotState(**fields)


def ack(robot_id, status, command_id="op-1", verb="pause", reason=""):
    return Ack(command_id=command_id, robot_id=robot_id, verb=verb, status=status, reason=reason, operator="alice")


def snapshot_of(*messages, constants=CONSTANTS):
    snapshot = MissionSnapshot(constants=constants)
    for m in messages:
        snapshot.take(m)
    return snapshot


def test_the_table_has_a_row_per_robot_with_every_column():
    snap = snapshot_of(state("c1"), state("o1", kind="observer", x=55.5, y=7.25, z_m=20.0, operator_mode="paused",
                                        body_mode="holding", need="operator", task="paused"),
                       ack("o1", "accepted"), ack("o1", "done"))
    text = view.to_text(view.robot_table(snap), width=140)
    lines = text.splitlines()
    header = next(line for line in lines if "kind" in line)
    for column in ("id", "kind", "x, y, z m", "energy", "need", "task", "mode", "last ack"):
        assert column in header
    rows = {line.split("│")[1].strip(): line for line in lines if line.startswith("│")}
    c1 = rows["c1"]
    assert "carrier" in c1 and "10.0, 20.0, 0.0" in c1 and "42%" in c1 and "carry victim 3" in c1 and "moving" in c1
    o1 = rows["o1"]
    assert "55.5, 7.2, 20.0" in o1 or "55.5, 7.3, 20.0" in o1
    assert "paused" in o1 and "pause done" in o1  # the operator's mode wins over the body's; the latest ack
    assert lines.index(c1) < lines.index(o1)  # sorted by id


def test_the_table_says_when_no_robot_was_seen_and_a_rejection_shows_its_reason():
    assert "no robot seen yet" in view.to_text(view.robot_table(MissionSnapshot()))
    snap = snapshot_of(state("c1"), ack("c1", "rejected", verb="resume", reason="nothing to resume"))
    assert "resume rejected (nothing to resume)" in view.to_text(view.robot_table(snap), width=160)


def test_the_map_places_robots_victims_shelter_and_charger():
    snap = snapshot_of(
        state("c1", x=0.0, y=80.0),  # north-west corner: top left
        state("o1", kind="observer", x=100.0, y=0.0),  # south-east corner: bottom right
        VictimReport(robot_id="o1", victim_ids=(4, 5), xy_m=((50.0, 40.0), (99.0, 79.0)), needs_supply=(False, True)),
    )
    text = view.area_map(snap, width=20, height=8)
    lines = text.splitlines()
    rows = [line[1:-1] for line in lines if line.startswith("|")]
    assert len(rows) == 8 and all(len(r) == 20 for r in rows)
    assert rows[0][0] == "1" and rows[-1][-1] == "2"
    assert rows[4][10] == "v"  # the middle of the area
    assert rows[0][19] == "+"  # needs supplies, near the north-east corner
    # shelter (5, 5) and charger (5, 70) of the harness's constants
    assert rows[7][1] == "S" and rows[1][1] == "C"
    assert lines[-1] == "robots: 1 c1  2 o1"
    assert "x 0..100 m" in lines[0]


def test_the_map_marks_cells_with_several_things_and_skips_what_is_far_outside():
    snap = snapshot_of(state("c1", x=50.0, y=41.0), state("c2", x=50.5, y=41.5), state("c3", x=1e6, y=40.0))
    rows = [line[1:-1] for line in view.area_map(snap, width=10, height=4).splitlines() if line.startswith("|")]
    assert "".join(rows).count("*") == 1
    assert "3" not in "".join(rows)


def test_a_robot_on_a_victim_or_at_the_shelter_is_drawn_over_it():
    snap = snapshot_of(state("c1", x=5.0, y=5.0),  # at the harness's shelter
                       state("c2", x=50.0, y=40.0),
                       VictimReport(robot_id="c2", victim_ids=(4,), xy_m=((50.0, 40.0),), needs_supply=(False,)))
    rows = [line[1:-1] for line in view.area_map(snap, width=20, height=8).splitlines() if line.startswith("|")]
    assert rows[7][1] == "1" and rows[4][10] == "2"  # not "*": the robots stay on the map
    assert "S" not in "".join(rows) and "v" not in "".join(rows)


def test_the_map_draws_people_over_victims_and_names_them_under_it():
    from hrt.messages import HumanState

    def person(human_id, x, y, specialty="medic", activity="walking"):
        return HumanState(human_id=human_id, specialty=specialty, stamp_s=3.0, x_m=x, y_m=y, vx_m_s=0.0, vy_m_s=0.0,
                          need="", activity=activity)

    snap = snapshot_of(state("c1", x=0.0, y=80.0), person("medic1", 50.0, 40.0),
                       person("searcher1", 99.0, 1.0, specialty="searcher", activity="idle"),
                       VictimReport(robot_id="c1", victim_ids=(4,), xy_m=((50.0, 40.0),), needs_supply=(False,)))
    lines = view.area_map(snap, width=20, height=8).splitlines()
    rows = [line[1:-1] for line in lines if line.startswith("|")]
    assert rows[4][10] == "@" and rows[7][19] == "@"  # the medic stands on the victim: she is what is drawn
    assert "@ person" in lines[0]
    assert lines[-1] == "people (@): medic1 (medic, walking), searcher1 (searcher, idle)"


def test_the_map_without_constants_spans_what_was_seen_and_says_when_nothing_was():
    assert "not known yet" in view.area_map(MissionSnapshot())
    text = view.area_map(snapshot_of(state("c1", x=3.0, y=4.0), constants=None), width=10, height=4)
    assert "1" in "".join(line for line in text.splitlines() if line.startswith("|"))


def test_tree_status_and_log_views():
    tree = TreeSnapshot(robot_id="c1", stamp_s=2.5, tip="Hold", active_path=("Needs", "Operator", "Hold"),
                        drawing="{-} Needs\n    --> Hold [*]\n")
    snap = snapshot_of(state("c1"), tree, ack("c1", "accepted"),
                       MissionEvent(event="pick_up", stamp_s=12.0, robot_id="c1", victims=(3,), detail="at (1, 2)"),
                       MissionEvent(event="drop_off", stamp_s=20.0, robot_id="c1", count=2))
    assert view.tree_view(snap, "c1").splitlines() == [
        "tree c1 at 2.5 s: running Needs > Operator > Hold", "{-} Needs", "    --> Hold [*]"]
    assert "no tree snapshot received from o1" in view.tree_view(snap, "o1")
    status = "\n".join(view.status_lines(snap, "c1"))
    for part in ("c1 (carrier, team t1)", "energy 42%", "body moving", "operator none", "task carry victim 3",
                 "load 1", "award 3", "rounds 2", "last ack pause accepted (op-1, by alice)"):
        assert part in status
    assert view.status_lines(snap, "o1") == ["status o1: no state received from o1 yet"]
    log = view.log_lines(snap, 1)
    assert len(log) == 1 and "drop_off" in log[0] and "x2" in log[0]
    assert "victims 3" in view.log_lines(snap, 5)[0]
    assert view.log_lines(MissionSnapshot(), 5) == ["log: no mission event received yet"]


def test_score_line():
    assert view.score_line(MissionSnapshot()) == "score: not reported yet"
    snap = snapshot_of(Score(rescued=3, victims=10, victims_found=6, supplies=1, recharges=0))
    assert view.score_line(snap) == "rescued 3/10, found 6, supplies 1, recharges 0"


def test_the_ack_tracker_names_each_answer_and_each_silent_robot_once():
    tracker = AckTracker(timeout_s=2.0)
    tracker.expect("op-1", "pause carrier", ("c1", "c2"), now_s=10.0)
    assert tracker.on_ack(ack("c1", "accepted")) == "c1: pause carrier: accepted"
    assert tracker.on_ack(ack("c1", "rejected", reason="estopped")) == "c1: pause carrier: rejected: estopped"
    assert tracker.outstanding()
    assert tracker.overdue(11.9) == []
    assert tracker.overdue(12.0) == ["no answer to pause carrier (op-1) within 2 s from: c2"]
    assert tracker.overdue(20.0) == []  # once
    assert not tracker.outstanding()
    # an ack to a command another console sent still gets a line
    assert tracker.on_ack(ack("o1", "done", command_id="bob-7")) == "o1: pause (bob-7, by alice): done"


def test_rendering_to_ansi_keeps_the_text():
    snap = snapshot_of(state("c1"))
    assert "c1" in view.to_ansi(view.robot_table(snap)) and "\x1b[" in view.to_ansi(view.robot_table(snap))
