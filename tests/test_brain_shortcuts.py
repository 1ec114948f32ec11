"""The brain's cheap formulas answer exactly as the plain ones they replace, on what a trial feeds them.

The experiment's hot paths avoid numpy's per-call cost on single numbers; each shortcut here is held to the
formula it replaced: the distance (``np.hypot``, to the bit), the basic need (``basic_met`` on the brain's
whole ``needs_beliefs()``), arrival and "already on its way" (numpy array comparisons).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from py_trees.common import Status

from hrt.behaviours.basic import EnergyLow
from hrt.body import BodyMode
from hrt.brain import _hypot
from hrt.needs import basic_met
from hrt.runner import Trial
from hrt.scenario import load_scenario, packaged_names
from sim_harness import between_decisions



def test_hypot_is_numpys_to_the_bit():
    rng = np.random.default_rng(0)
    xy = np.concatenate([rng.normal(0.0, scale, (20_000, 2)) for scale in (1e-3, 1.0, 50.0, 1e4)])
    xy[:10] = [(0.0, 0.0), (3.0, 4.0), (-0.0, 1.0), (1e-300, 1e-300), (1e300, 1e300), (0.1, 0.2), (5.0, 0.0),
               (-3.0, -4.0), (0.3, 0.4), (1.5, 2.0)]
    expected = np.hypot(xy[:, 0], xy[:, 1])
    got = np.array([_hypot(x, y) for x, y in xy.tolist()])
    assert got.tobytes() == expected.tobytes()
    # the sample tells the C library's hypot from Python's own: math.hypot would not pass
    assert any(math.hypot(x, y) != e for (x, y), e in zip(xy.tolist(), expected.tolist()))


def energy_low(brain) -> EnergyLow:
    return next(n for n in brain.tree.iterate() if isinstance(n, EnergyLow))


@pytest.mark.parametrize("name", packaged_names("scenarios"))
def test_the_shortcuts_answer_as_the_plain_formulas_through_a_trial(name):
    scenario = load_scenario(name)
    trial = Trial(scenario, seed=5)
    n = len(trial.fleet)
    trial.fleet.energy[:] = 0.31 + 0.2 * (np.arange(n) % 5) / 5  # some run low: the basic need flips
    brains = trial.brains if n <= 50 else trial.brains[::37]
    flipped = moving_there = arrived = 0
    for decision in range(8 if name == "large" else 80):
        trial.decide()
        for brain in brains:
            b = brain.beliefs
            reference = Status.FAILURE if basic_met(brain.needs_beliefs(), brain.thresholds) else Status.SUCCESS
            assert energy_low(brain).update() == reference, (decision, b.robot_id)
            flipped += reference == Status.SUCCESS
            for target in (b.berth_xy, b.charger_xy, brain.goal_xy, brain.goal_xy + (0.0, 1e-12), brain.body.xy):
                for tolerance in (0.01, 0.5, 1.0):
                    plain = float(np.hypot(*(brain.body.xy - target))) <= max(tolerance, brain.arrival_tolerance_m)
                    assert brain.arrived(target, tolerance) == plain
                    arrived += plain
                for owner in (brain.goal_owner, object()):
                    plain = (brain.body.mode == BodyMode.MOVING and np.array_equal(brain.goal_xy, target)
                             and brain.goal_owner is owner)
                    assert brain.moving_to(target, owner) == plain
                    moving_there += plain
        between_decisions(trial)
    assert moving_there > 0 and arrived > 0  # both answers were seen both ways
    if name != "large":
        assert flipped > 0



# -- a robot of capacity 1 that sees the whole area plans from the victims nearest its berth ------------------


def plans(trial: Trial) -> list:
    return [(b.beliefs.candidates.tobytes(), b.beliefs.candidates.dtype, b.beliefs.candidate_cost_s.tobytes(),
             repr(b.beliefs.energy_needed_fraction), b._open_ids.tobytes()) for b in trial.brains]


def wide_large(robots: int):
    """The large scenario's mix at ``robots`` robots and two victims per robot (the benchmark's rows)."""
    from hrt.scenario import parse_scenario

    carriers, suppliers = round(robots * 0.4), round(robots * 0.1)
    return parse_scenario(f"""
name = "large-{robots}"
robots = "paper"
cooperative = true
[team]
carrier = {carriers}
supplier = {suppliers}
observer = {robots - carriers - suppliers}
[map]
base = "large"
[map.world]
victims = {2 * robots}
victim_clusters = {max(1, robots // 25)}
""", "test scenario")


@pytest.mark.parametrize("name, decisions", [("6O", 300), ("3C3O-C", 300), ("humans-3", 200), ("large", 12),
                                             ("wide-300", 40)])
def test_a_single_robot_plans_from_its_berths_nearest_victims_as_from_all(name, decisions, monkeypatch):
    from hrt import brain
    from hrt.bus import InMemoryBus

    scenario = wide_large(300) if name == "wide-300" else load_scenario(name)
    fast, full = Trial(scenario, seed=5, bus=InMemoryBus()), Trial(scenario, seed=5, bus=InMemoryBus())
    for trial in (fast, full):
        n = len(trial.fleet)
        trial.fleet.energy[:] = 0.32 + 0.1 * (np.arange(n) % 7) / 7  # some cannot afford the far victims
    nearby = brain.RobotBrain._plan_single_nearby
    answered = {True: 0, False: 0}

    def counted(self, *args):
        got = nearby(self, *args)
        answered[got] += 1
        return got

    for decision in range(decisions):
        monkeypatch.setattr(brain.RobotBrain, "_plan_single_nearby", counted)
        fast.decide()
        monkeypatch.setattr(brain.RobotBrain, "_plan_single_nearby", lambda self, *args: False)
        full.decide()
        assert plans(fast) == plans(full), f"decision {decision}"
        for trial in (fast, full):
            between_decisions(trial)
    assert fast.result() == full.result()
    if name in ("large", "wide-300", "6O"):
        assert answered[True] > 0  # the shortcut did answer
