"""The needs tree tick by tick: expected statuses when needs change, and preemption that cancels cleanly."""

import numpy as np
import py_trees
from sim_harness import advance, scenario, statuses

from hrt.body import BodyMode
from hrt.messages import Conflicts
from hrt.negotiation import CONFLICTS_KEY, ConflictGroup
from hrt.runner import Trial
from hrt.tree import build_needs_tree, render_tree

FIG2 = ("Perception", "Safety", "Basic needs", "Capability", "Utility", "Plan", "Negotiation", "Agreement & Execution")


def pick(table: dict[str, str], *names: str) -> tuple[str, ...]:
    return tuple(table[n] for n in names)


def test_the_tree_has_every_layer_of_fig_2_in_priority_order():
    names = [node.name for node in build_needs_tree().iterate()]
    for name in FIG2:
        assert name in names
    needs = [n for n in names if n in ("Safety", "Basic needs", "Capability")]
    assert needs == ["Safety", "Basic needs", "Capability"]
    assert "Agreement & Execution" in render_tree()


def test_a_robot_bids_then_executes_then_delivers():
    trial = Trial(scenario(), seed=0)
    columns = ("Utility", "Plan", "Negotiation", "Agreement & Execution", "Deliver to shelter")
    trial.decide()  # tick 1: a victim is known, the robot bids and waits for the award
    assert pick(statuses(trial), *columns) == ("SUCCESS", "SUCCESS", "RUNNING", "INVALID", "INVALID")
    assert trial.brains[0].beliefs.award == 0  # the market awarded it after the tick, in the same decision round
    advance(trial, 0.5)
    trial.decide()  # tick 2: awarded, it drives to the victim
    assert pick(statuses(trial), *columns) == ("SUCCESS", "SUCCESS", "SUCCESS", "RUNNING", "INVALID")
    assert np.allclose(trial.fleet.goal[0], trial.world.victims_xy[0])
    for _ in range(60):  # 20 m at 1 m/s, then a 1 s pick-up
        advance(trial, 0.5)
        trial.decide()
        if statuses(trial)["Deliver to shelter"] == "RUNNING":
            break
    assert trial.brains[0].beliefs.load == [0]
    assert statuses(trial)["Load ready?"] == "SUCCESS"  # it knows the whole area: nothing more to fetch


def test_energy_below_the_threshold_preempts_the_task():
    trial = Trial(scenario(), seed=0)
    trial.decide()
    advance(trial, 0.5)
    trial.decide()
    advance(trial, 2.0)
    trial.decide()
    assert statuses(trial)["Agreement & Execution"] == "RUNNING"
    brain = trial.brains[0]
    trial.fleet.energy[0] = 0.25  # below 30 %
    trial.decide()
    table = statuses(trial)
    assert pick(table, "Energy low?", "Recharge", "Basic needs", "Agreement & Execution", "Capability") == (
        "SUCCESS", "RUNNING", "RUNNING", "INVALID", "INVALID")
    # terminate released the award; initialise sent the body to its charging berth (and nothing cancelled that)
    assert brain.beliefs.award is None
    assert ("carry", 0) not in trial.markets["carrier"].owner
    assert np.allclose(trial.fleet.goal[0], brain.beliefs.charger_xy)
    assert brain.body.mode == BodyMode.MOVING
    # it charges, and once full the task branch takes over again
    for _ in range(80):
        advance(trial, 0.5)
        trial.decide()
        if statuses(trial)["Recharge"] == "INVALID" and trial.fleet.energy[0] == 1.0:
            break
    assert trial.fleet.energy[0] == 1.0 and trial.world.recharges == 1
    assert statuses(trial)["Energy low?"] == "FAILURE"


def test_a_collision_conflict_preempts_moving_and_the_task_resumes_after_giving_way():
    trial = Trial(scenario(), seed=0)
    brain = trial.brains[0]
    trial.decide()
    advance(trial, 0.5)
    trial.decide()
    advance(trial, 2.0)
    trial.decide()
    me = tuple(float(v) for v in trial.fleet.xy[0])
    other = ConflictGroup(members=("a-first", brain.beliefs.robot_id), energy=(0.5, float(trial.fleet.energy[0])),
                          xy=((me[0], me[1] + 3.0), me), heading=((0.0, -1.0), (0.0, 1.0)))
    rows = []
    for _ in range(4):
        trial.bus.publish(CONFLICTS_KEY, Conflicts((other,)))  # the other robot keeps coming
        trial.decide()
        rows.append(pick(statuses(trial), "Collision conflict?", "Give way", "Agreement & Execution"))
        if rows[-1][1] == "RUNNING":
            assert trial.fleet.goal[0][0] != me[0]  # stepping aside, off the other's line
        advance(trial, 0.5)
    # max_yield_ticks = 2: it gives way for two ticks, then insists (the safety reflex still guards it)
    assert rows == [
        ("SUCCESS", "RUNNING", "INVALID"),
        ("SUCCESS", "RUNNING", "INVALID"),
        ("FAILURE", "INVALID", "RUNNING"),
        ("FAILURE", "INVALID", "RUNNING"),
    ]
    assert np.allclose(trial.fleet.goal[0], trial.world.victims_xy[0])  # the task re-initialised its goto
    assert brain.beliefs.award == 0 and brain.beliefs.yields == 1


def test_the_robot_with_less_energy_does_not_give_way():
    trial = Trial(scenario(), seed=0)
    brain = trial.brains[0]
    trial.decide()
    advance(trial, 0.5)
    trial.decide()
    me = tuple(float(v) for v in trial.fleet.xy[0])
    group = ConflictGroup(members=("zz", brain.beliefs.robot_id), energy=(1.0, 0.9),
                          xy=((me[0], me[1] + 3.0), me), heading=((0.0, -1.0), (0.0, 1.0)))
    trial.fleet.energy[0] = 0.9
    trial.bus.publish(CONFLICTS_KEY, Conflicts((group,)))
    trial.decide()
    assert pick(statuses(trial), "Collision conflict?", "Agreement & Execution") == ("FAILURE", "RUNNING")


def test_a_searcher_that_cannot_see_the_victim_searches_its_strip():
    trial = Trial(scenario(victim_box=(-10.0, 10.0, 50.0, 60.0), carrier_sensing_m=2.0), seed=0)
    trial.decide()
    assert pick(statuses(trial), "Utility", "Search") == ("FAILURE", "RUNNING")
    assert trial.brains[0].body.mode == BodyMode.MOVING


def test_trees_are_ticked_by_the_runner_not_by_tick_tock(monkeypatch):
    called = []
    monkeypatch.setattr(py_trees.trees.BehaviourTree, "tick_tock", lambda *a, **k: called.append(1))
    Trial(scenario(duration_s=5.0), seed=0).run()
    assert called == []


def test_the_drawing_in_docs_is_what_hrt_tree_prints_and_it_is_ascii(capsys):
    from pathlib import Path

    from hrt.cli import main

    assert main(["tree"]) == 0
    printed = capsys.readouterr().out
    assert main(["tree", "--ascii"]) == 0
    assert capsys.readouterr().out == printed
    assert printed.isascii() and "Operator" in printed and "Human request" in printed
    docs = (Path(__file__).resolve().parent.parent / "docs" / "simulation.md").read_text()
    section = docs[docs.index("## The brain: the needs tree of Fig. 2"):]
    start = section.index("```\n") + 4
    drawing = section[start:section.index("\n```", start)]
    assert drawing == printed.rstrip("\n")
