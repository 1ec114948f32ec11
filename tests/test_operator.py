"""Operator commands in the lockstep runner, tick by tick: each command's effect on the tree, the body, the
task, and its acks."""

import numpy as np
import pytest
from sim_harness import advance, scenario, statuses

from hrt import keys
from hrt.body import BodyMode
from hrt.errors import UserInputError
from hrt.messages import Command
from hrt.runner import Trial
from hrt.scenario import parse_scenario

TASK = "Agreement & Execution"


def send(trial: Trial, verb: str, target: str = "c000", **fields) -> str:
    command_id = f"t{len(trial.acks)}-{verb}"
    trial.bus.publish(keys.robot_cmd(target), Command(command_id=command_id, verb=verb, target=target,
                                                      operator="alice", **fields))
    return command_id


def acks_of(trial: Trial, command_id: str) -> list[tuple[str, str, str]]:
    return [(a.robot_id, a.status, a.reason) for a in trial.acks if a.command_id == command_id]


def step(trial: Trial, seconds: float = 0.5) -> None:
    trial.decide()
    advance(trial, seconds)


def on_its_way(victims: int = 1) -> Trial:
    """A carrier awarded a victim 20 m north and driving to it."""
    trial = Trial(scenario(victims=victims), seed=0)
    for _ in range(3):
        step(trial)
    assert statuses(trial)[TASK] == "RUNNING"
    return trial


def test_pause_preempts_the_task_holds_and_keeps_the_award():
    trial = on_its_way()
    brain = trial.brains[0]
    cid = send(trial, "pause")
    trial.decide()
    table = statuses(trial)
    assert (table["Operator"], table["Obey operator"], table[TASK]) == ("RUNNING", "RUNNING", "INVALID")
    assert brain.body.mode == BodyMode.HOLDING
    assert brain.beliefs.award == 0  # its task keeps its state
    held = trial.fleet.xy[0].copy()
    advance(trial, 5.0)
    assert np.array_equal(trial.fleet.xy[0], held)  # it does not move while paused
    trial.decide()
    assert acks_of(trial, cid) == [("c000", "accepted", ""), ("c000", "done", "")]
    assert trial.acks[0].operator == "alice"


def test_resume_goes_back_to_the_task_it_left():
    trial = on_its_way()
    send(trial, "pause")
    step(trial, 3.0)
    paused_at = trial.fleet.xy[0].copy()
    cid = send(trial, "resume")
    trial.decide()
    table = statuses(trial)
    assert (table["Operator"], table["Obey operator"], table[TASK]) == ("FAILURE", "INVALID", "RUNNING")
    assert acks_of(trial, cid) == [("c000", "accepted", ""), ("c000", "done", "")]
    assert np.array_equal(trial.fleet.goal[0], trial.world.victims_xy[0])
    advance(trial, 1.0)
    assert trial.fleet.xy[0][1] > paused_at[1]  # moving north to the victim again
    result = trial.run()
    assert result.rescued == 1


def test_resume_with_nothing_to_resume_is_rejected_and_changes_nothing():
    trial = on_its_way()
    goal = trial.fleet.goal[0].copy()
    cid = send(trial, "resume")
    trial.decide()
    assert acks_of(trial, cid) == [("c000", "rejected", "nothing to resume: no pause, goto or return under way")]
    assert statuses(trial)[TASK] == "RUNNING" and np.array_equal(trial.fleet.goal[0], goal)


def test_abort_gives_the_task_back_to_the_team():
    # two carriers, one victim: c000 wins it; aborted, it is free again and a carrier takes it
    trial = Trial(scenario(team="carrier = 2", victims=1, cooperative=True), seed=0)
    for _ in range(3):
        step(trial)
    winner = next(b for b in trial.brains if b.beliefs.award == 0)
    market = trial.markets["all"]
    assert market.owner[("carry", 0)] == winner.beliefs.robot_id
    cid = send(trial, "abort", winner.beliefs.robot_id)
    trial.decide()
    assert acks_of(trial, cid) == [(winner.beliefs.robot_id, "accepted", ""), (winner.beliefs.robot_id, "done", "")]
    assert winner.beliefs.award is None
    assert market.owner.get(("carry", 0)) != winner.beliefs.robot_id or market.awarded_total > 1
    assert trial.run().rescued == 1


def test_estop_latches_and_only_release_resumes():
    trial = on_its_way()
    brain = trial.brains[0]
    cid = send(trial, "estop")
    trial.decide()
    assert brain.body.mode == BodyMode.STOPPED
    assert acks_of(trial, cid) == [("c000", "accepted", ""), ("c000", "done", "")]
    for verb, fields in (("resume", {}), ("goto", {"x_m": 1.0, "y_m": 1.0}), ("pause", {}), ("return", {})):
        rid = send(trial, verb, **fields)
        step(trial, 2.0)
        assert acks_of(trial, rid) == [("c000", "rejected", "estopped: only release resumes")]
        assert brain.body.mode == BodyMode.STOPPED
    stopped_at = trial.fleet.xy[0].copy()
    advance(trial, 5.0)
    assert np.array_equal(trial.fleet.xy[0], stopped_at)
    rid = send(trial, "release")
    trial.decide()
    assert acks_of(trial, rid) == [("c000", "accepted", ""), ("c000", "done", "")]
    assert statuses(trial)[TASK] == "RUNNING" and brain.body.mode == BodyMode.MOVING
    assert trial.run().rescued == 1


def test_release_without_an_estop_is_rejected():
    trial = on_its_way()
    cid = send(trial, "release")
    trial.decide()
    assert acks_of(trial, cid) == [("c000", "rejected", "not estopped: nothing to release")]


def test_goto_travels_then_holds_and_reports_done_on_arrival():
    trial = on_its_way()
    cid = send(trial, "goto", x_m=-10.0, y_m=5.0)
    trial.decide()
    assert acks_of(trial, cid) == [("c000", "accepted", "")]
    assert np.array_equal(trial.fleet.goal[0], [-10.0, 5.0])
    for _ in range(60):
        step(trial)
    assert np.allclose(trial.fleet.xy[0], [-10.0, 5.0])
    assert acks_of(trial, cid)[-1] == ("c000", "done", "")
    assert trial.brains[0].body.mode == BodyMode.HOLDING
    assert statuses(trial)["Obey operator"] == "RUNNING"  # it holds there until resumed


@pytest.mark.parametrize("fields, reason", [
    ({"x_m": 500.0, "y_m": 0.0}, "goto target (500, 0) is outside the mission area x -100..100, y -100..100"),
    ({"x_m": 1.0}, "goto needs x_m and y_m"),
])
def test_a_bad_goto_is_rejected_and_changes_nothing(fields, reason):
    trial = on_its_way()
    goal = trial.fleet.goal[0].copy()
    cid = send(trial, "goto", **fields)
    trial.decide()
    assert acks_of(trial, cid) == [("c000", "rejected", reason)]
    assert np.array_equal(trial.fleet.goal[0], goal) and statuses(trial)[TASK] == "RUNNING"


def test_return_to_the_shelter_delivers_what_it_carries():
    trial = Trial(scenario(victims=2, victim_box=(0.0, 0.001, 20.0, 20.001)), seed=0)
    brain = trial.brains[0]
    while len(brain.beliefs.load) < 1:
        step(trial)
    cid = send(trial, "return")
    for _ in range(80):
        step(trial)
    assert trial.world.rescued >= 1
    assert acks_of(trial, cid)[-1] == ("c000", "done", "")
    assert np.allclose(trial.fleet.xy[0], brain.beliefs.berth_xy)


def test_return_to_the_charger_charges_there():
    trial = on_its_way()
    trial.fleet.energy[0] = 0.8
    cid = send(trial, "return", place="charger")
    for _ in range(80):
        step(trial)
    assert acks_of(trial, cid)[-1] == ("c000", "done", "")
    assert trial.world.recharges == 1 and trial.fleet.energy[0] == 1.0


@pytest.mark.parametrize("branch", ["Search", "Deliver to shelter", "Recharge"])
def test_pause_preempts_every_branch(branch):
    if branch == "Search":
        trial = Trial(scenario(victims=1, carrier_sensing_m=1.0, victim_box=(50.0, 60.0, 50.0, 60.0)), seed=0)
    else:
        trial = Trial(scenario(victims=1), seed=0)
    if branch == "Recharge":
        trial.fleet.energy[0] = 0.2
    for _ in range(200):
        step(trial)
        if statuses(trial).get(branch) == "RUNNING":
            break
    assert statuses(trial)[branch] == "RUNNING"
    send(trial, "pause")
    trial.decide()
    table = statuses(trial)
    assert table["Obey operator"] == "RUNNING" and table[branch] == "INVALID"
    held = trial.fleet.xy[0].copy()
    advance(trial, 3.0)
    assert np.array_equal(trial.fleet.xy[0], held)


def test_a_command_to_a_kind_or_to_all_reaches_each_robot_it_names():
    trial = Trial(scenario(team="carrier = 2\nobserver = 1", victims=3, cooperative=True), seed=0)
    step(trial)
    cid = send(trial, "pause", "carrier")
    trial.decide()
    assert sorted(r for r, s, _ in acks_of(trial, cid) if s == "accepted") == ["c000", "c001"]
    cid = send(trial, "estop", "all")
    trial.decide()
    assert sorted(r for r, s, _ in acks_of(trial, cid) if s == "done") == ["c000", "c001", "o000"]
    assert all(b.body.mode == BodyMode.STOPPED for b in trial.brains)


SCRIPTED = """
name = "scripted"
map = "paper"
robots = "paper"
cooperative = true
[team]
carrier = 3
observer = 3
[[commands]]
at_s = 40.0
verb = "pause"
target = "c001"
[[commands]]
at_s = 20.0
verb = "estop"
target = "observer"
[[commands]]
at_s = 60.0
verb = "resume"
target = "c001"
"""


def test_a_scenario_scripts_commands_at_their_times():
    sc = parse_scenario(SCRIPTED, "scripted").with_duration(90.0)
    trial = Trial(sc, seed=0)
    result = trial.run()
    by = {(a.command_id, a.robot_id, a.status): a.stamp_s for a in trial.acks}
    # sorted by time: the estop at 20 s is script-0, the pause at 40 s script-1
    assert by[("script-0", "o000", "accepted")] == pytest.approx(20.0, abs=0.5)
    assert by[("script-1", "c001", "accepted")] == pytest.approx(40.0, abs=0.5)
    assert by[("script-2", "c001", "done")] == pytest.approx(60.0, abs=0.5)
    assert all(b.body.mode == BodyMode.STOPPED for b in trial.brains if b.beliefs.kind.value == "observer")
    assert result.rescued > 0


def test_a_scripted_command_for_an_unknown_robot_is_refused():
    bad = SCRIPTED.replace('target = "c001"\n[[commands]]\nat_s = 20.0', 'target = "c009"\n[[commands]]\nat_s = 20.0')
    with pytest.raises(UserInputError, match="unknown target 'c009'"):
        parse_scenario(bad, "scripted")
    with pytest.raises(UserInputError, match="at_s"):
        parse_scenario(SCRIPTED.replace("at_s = 40.0", "at_s = -1.0"), "scripted")


def test_a_goto_to_nan_is_rejected_on_the_wire_and_in_the_robot():
    # JSON has no NaN: it crosses the wire as null, so the robot sees a goto without a coordinate
    trial = on_its_way()
    goal = trial.fleet.goal[0].copy()
    cid = send(trial, "goto", x_m=float("nan"), y_m=0.0)
    trial.decide()
    assert acks_of(trial, cid) == [("c000", "rejected", "goto needs x_m and y_m")]
    assert np.array_equal(trial.fleet.goal[0], goal)
    brain = trial.brains[0]  # handed one directly (in process, no wire), it refuses it by name
    assert not brain.on_command(Command(command_id="n", verb="goto", target="c000", x_m=float("nan"), y_m=0.0))
    assert brain.orders.outbox[-1].reason == "goto target (nan, 0.0) is not finite"
