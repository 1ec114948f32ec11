"""The needs arbiter on hand-made cases whose right answer is written out here, not taken from the code."""

import math

import numpy as np

from hrt.arbiter import (HUMAN_REQUEST, HUMAN_SAFETY, ROBOT_BASIC, ROBOT_SAFETY, UTILITY, Arbiter, MissionModel,
                         RobotTable, Task, why)
from hrt.capabilities import Capability, RobotKind
from hrt.team_formation import Candidate
from hrt.world import Rect

C, O = RobotKind.CARRIER, RobotKind.OBSERVER
CARRIER_EPM = 0.0045  # 0.045 % of a battery per 0.1 m
OBSERVER_EPM = 0.0015


def model(obstacles=0, t_c_s=0.0):
    return MissionModel(n_obstacles=obstacles, c_m=1.0, t_c_s=t_c_s, e_c_fraction=0.0, charger_xy=(0.0, 0.0),
                        shelter_xy=(0.0, 0.0), rescue_area=Rect(-25, 25, 30, 70), duration_s=300.0, cooperative=True)


def table(rows, **changes):
    """rows: (id, kind, x, y, energy, speed, room, sensing)."""
    n = len(rows)
    t = RobotTable(
        ids=[r[0] for r in rows], kinds=[r[1] for r in rows], xy=np.array([[r[2], r[3]] for r in rows], float),
        energy=np.array([r[4] for r in rows]), speed_m_s=np.array([r[5] for r in rows]),
        room=np.array([r[6] for r in rows], float), resources=np.zeros(n),
        sensing_m=np.array([r[7] for r in rows]),
        energy_per_m=np.array([CARRIER_EPM if r[1] == C else OBSERVER_EPM for r in rows]),
        alive=np.ones(n, bool), linked=np.ones(n, bool), free=np.ones(n, bool))
    for name, value in changes.items():
        setattr(t, name, value)
    return t


def arbiter_for(rows, **kw):
    caps = {C: Capability(1.0, 10.0, 1.5, 1.0, 0.0, 8.0), O: Capability(5.0, 500.0, 500.0, 1.0, 0.0, 1.0)}
    return Arbiter(model(**kw), [Candidate(r[0], r[1], r[7], r[2], r[3]) for r in rows], caps)


def carry(site, task_id="r1"):
    return Task(task_id, HUMAN_REQUEST, "carry", "h1", site, {"capacity": 1}, victim=7)


def test_the_nearest_carrier_alone_carries_a_victim_when_nothing_slows_a_round():
    rows = [("c000", C, 0, 0, 1.0, 1.0, 8, 1.5), ("c001", C, 10, 0, 1.0, 1.0, 8, 1.5),
            ("o000", O, 50, 0, 1.0, 5.0, 1, 500.0)]
    arbiter = arbiter_for(rows)
    scored, best = arbiter.score(0.0, table(rows), carry((2.0, 0.0)), np.ones(3, bool), set())
    assert best.robots == ("c000",)
    # by hand: l = 2 m, lambda = 2 l / v = 4 s; rounds in 300 s = 300 (1 - e^-4) / 4 = 74.45, but its battery
    # allows floor((1.0 - 0.1) / (2 * 2 m * 0.0045)) = 50 rounds; the trip there and to the charger (0, 0): 4 m
    assert best.round_s == 4.0
    assert best.utility == 50.0
    assert math.isclose(best.energy_percent, 4 * CARRIER_EPM * 100)
    assert scored[0] is best


def test_with_obstacles_the_model_picks_the_mixed_team_an_observer_makes_faster():
    # Eq. 9's point: pooled sensing (an observer's) takes the obstacle term out of a carrier's round. A pure
    # observer (capacity 0) cannot carry alone; with the carrier: l = 3, v = 1, sen = 501.5,
    # lambda = 2*3/1 + 2*10*10*1/501.5 = 6.40 s, against the carrier alone: 2*2/1 + 2*10*10*1/1.5 = 137.3 s.
    rows = [("c000", C, 2, 0, 1.0, 1.0, 8, 1.5), ("o000", O, 3, 0, 1.0, 5.0, 0, 500.0)]
    arbiter = arbiter_for(rows, obstacles=10, t_c_s=10.0)
    scored, best = arbiter.score(0.0, table(rows), carry((0.0, 0.0)), np.ones(2, bool), set())
    assert best.robots == ("c000", "o000")
    assert math.isclose(best.round_s, 6.399, abs_tol=1e-3)
    alone = next(s for s in scored if s.robots == ("c000",))
    assert math.isclose(alone.round_s, 137.333, abs_tol=1e-3)
    observer = next(s for s in scored if s.robots == ("o000",))
    assert not observer.feasible and observer.reason == "capacity 0 < 1"
    decision = arbiter.decide(0.0, table(rows), [carry((0.0, 0.0))], "request")
    lead = {o.robot_id: o.role for o in decision.orders}
    assert lead == {"c000": "lead", "o000": "support"}


def test_a_robot_that_could_not_get_back_to_the_charger_is_not_sent():
    # c000 is nearest, but 0.12 - (10 m there + 10 m to the charger) * 0.0045 = 0.03 < the floor 0.10
    rows = [("c000", C, 20, 0, 0.12, 1.0, 8, 1.5), ("c001", C, 25, 0, 1.0, 1.0, 8, 1.5)]
    arbiter = arbiter_for(rows)
    scored, best = arbiter.score(0.0, table(rows), carry((10.0, 0.0)), np.ones(2, bool), set())
    assert best.robots == ("c001",)
    c000 = next(s for s in scored if s.robots == ("c000",))
    assert not c000.feasible and c000.reason == "c000 would have 0.03 < 0.10 of its battery left"


def test_a_persons_safety_beats_a_robots_low_battery():
    rows = [("c000", C, 2, 0, 0.25, 1.0, 8, 1.5), ("c001", C, 40, 0, 1.0, 1.0, 8, 1.5)]
    arbiter = arbiter_for(rows)
    danger = Task("safety-h1", HUMAN_SAFETY, "escort", "h1", (0.0, 0.0), {"speed_m_s": 1.0})
    decision = arbiter.decide(0.0, table(rows), [danger], "safety")
    record = next(r for r in decision.records if r.subject == "safety-h1")
    assert record.need == HUMAN_SAFETY and record.robots == ("c000",)
    assert record.overrides == ("c000 basic: energy 0.25 < 0.30",)
    assert not any(r.need == ROBOT_BASIC for r in decision.records)  # its basic need did not win
    # once the person is safe, the escort is withdrawn and the robot's basic need is the one that speaks
    later = arbiter.decide(5.0, table(rows), [], "safety")
    assert [(o.robot_id, o.kind) for o in later.orders] == [("c000", "none")]
    assert [(r.need, r.subject) for r in later.records] == [(ROBOT_BASIC, "c000")]


def test_a_persons_safety_comes_before_a_request_for_the_only_robot():
    rows = [("c000", C, 0, 0, 1.0, 1.0, 8, 1.5)]
    arbiter = arbiter_for(rows)
    request = carry((5.0, 0.0))  # made first
    danger = Task("safety-h2", HUMAN_SAFETY, "escort", "h2", (3.0, 0.0), {"speed_m_s": 1.0})
    decision = arbiter.decide(0.0, table(rows), [request, danger], "request")
    assert arbiter.teams == {"safety-h2": ("c000",)}
    unserved = next(r for r in decision.records if r.subject == "r1")
    assert unserved.robots == () and "no feasible team" in unserved.text


def test_a_request_takes_a_robot_off_the_utility_team():
    rows = [("c000", C, 0, 0, 1.0, 1.0, 8, 1.5), ("c001", C, 30, 0, 1.0, 1.0, 8, 1.5)]
    arbiter = arbiter_for(rows)
    start = arbiter.decide(0.0, table(rows), [], "start")
    assert [r.need for r in start.records] == [UTILITY]
    assert {m.robot_id for m in start.assignment.team_of("all")} == {"c000", "c001"}
    decision = arbiter.decide(1.0, table(rows), [carry((4.0, 0.0))], "request")
    assert decision.assignment is None  # the utility teams stand; the request tasks one of their robots
    assert [(o.robot_id, o.kind, o.role, o.victim) for o in decision.orders] == [("c000", "carry", "lead", 7)]
    assert why(start.records + decision.records, "c000").need == HUMAN_REQUEST


def test_a_failed_robot_is_replaced_and_leaves_every_team():
    rows = [("c000", C, 0, 0, 1.0, 1.0, 8, 1.5), ("c001", C, 30, 0, 1.0, 1.0, 8, 1.5)]
    arbiter = arbiter_for(rows)
    arbiter.decide(0.0, table(rows), [], "start")
    arbiter.decide(1.0, table(rows), [carry((4.0, 0.0))], "request")
    assert arbiter.teams == {"r1": ("c000",)}
    dead = table(rows, alive=np.array([False, True]))
    decision = arbiter.decide(20.0, dead, [carry((6.0, 0.0))], "failure")
    assert arbiter.teams == {"r1": ("c001",)}
    assert [(o.robot_id, o.kind) for o in decision.orders] == [("c001", "carry")]
    again = next(r for r in decision.records if r.subject == "r1")
    assert again.text.startswith("failure: c000 can no longer serve; human request r1")
    assert [m.robot_id for m in decision.assignment.members] == ["c001"]
    assert any(r.need == ROBOT_SAFETY and r.subject == "c000" for r in decision.records)


def test_a_team_is_kept_while_it_can_serve():
    rows = [("c000", C, 0, 0, 1.0, 1.0, 8, 1.5), ("c001", C, 3, 0, 1.0, 1.0, 8, 1.5)]
    arbiter = arbiter_for(rows)
    arbiter.decide(0.0, table(rows), [carry((1.0, 0.0))], "request")
    moved = table(rows)
    moved.xy = np.array([[20.0, 0.0], [1.0, 0.0]])  # c001 is nearer now, but c000 is under way
    decision = arbiter.decide(5.0, moved, [carry((1.0, 0.0))], "retry")
    assert arbiter.teams == {"r1": ("c000",)} and decision.orders == []
