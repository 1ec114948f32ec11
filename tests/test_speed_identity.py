"""The fast paths of the experiment decide exactly as the reference ones, decision by decision.

On every packaged scenario, two trials of one seed run side by side: in one every robot's needs tree is
ticked by py_trees itself (``tick_once``), in the other by the lean engine the runner uses
(:class:`hrt.tick_engine.TickEngine`). After every decision, every node of every robot's tree must have the
same status and the same running child, and the fleets must be in the same state to the bit. Batteries start
low and spread, so that recharging preempts tasks within the few simulated seconds a test can afford.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt.runner import Trial
from hrt.scenario import load_scenario, packaged_names

DECISIONS = {"large": 12}  # a thousand robots ticked twice by py_trees: a few seconds of the suite


def tree_states(trial: Trial) -> list[list[tuple]]:
    out = []
    for brain in trial.brains:
        nodes = list(brain.tree.iterate())
        where = {id(n): k for k, n in enumerate(nodes)}
        out.append([(n.status, where.get(id(getattr(n, "current_child", None)))) for n in nodes])
    return out


def fleet_state(trial: Trial) -> list[bytes]:
    f = trial.fleet
    return [np.ascontiguousarray(a).tobytes() for a in (f.xy, f.goal, f.mode, f.energy, f.busy_until_s, f.speed)]


def low_batteries(trial: Trial) -> None:
    n = len(trial.fleet)
    trial.fleet.energy[:] = 0.32 + 0.1 * (np.arange(n) % 7) / 7  # some fall below the 30 % threshold mid-task


@pytest.mark.parametrize("name", packaged_names("scenarios"))
def test_the_lean_tick_decides_as_py_trees_after_every_decision(name):
    scenario = load_scenario(name)
    reference, lean = Trial(scenario, seed=3), Trial(scenario, seed=3)
    for brain in reference.brains:
        brain.tick = brain.tree.tick_once  # py_trees' own tick
    low_batteries(reference)
    low_batteries(lean)
    sim = scenario.simulation
    decide_every = max(1, int(round(sim.decision_dt_s / sim.physics_dt_s)))
    preempted = 0
    for decision in range(DECISIONS.get(name, 120)):
        running = [{k for k, (status, _) in enumerate(robot) if status.name == "RUNNING"}
                   for robot in tree_states(reference)]
        reference.decide()
        lean.decide()
        states = tree_states(reference)
        assert tree_states(lean) == states, f"decision {decision}"
        assert fleet_state(lean) == fleet_state(reference), f"decision {decision}"
        preempted += sum(1 for robot, was in zip(states, running) for k in was if robot[k][0].name == "INVALID")
        for _ in range(decide_every):
            for trial in (reference, lean):
                trial.fleet.step(sim.physics_dt_s)
                trial.clock.advance(sim.physics_dt_s)
    assert preempted > 0  # a running branch was cut off by a more urgent need at least once
    assert lean.result() == reference.result()
