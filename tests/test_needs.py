"""The needs hierarchy as the simulation uses it: the order of the behaviour tree's needs, the basic need that
its "Energy low?" condition reads, and the levels a live robot publishes."""

import math

import pytest

from hrt.needs import Beliefs, Need, NeedThresholds, basic_met, needs_levels
from hrt.tree import build_needs_tree

CONTENT = dict(nearest_agent_m=math.inf, energy_fraction=0.9, charging=False, has_task=True, in_team=True)


def beliefs(**changes) -> Beliefs:
    return Beliefs(**{**CONTENT, **changes})


def test_needs_are_ordered_from_safety_to_learning():
    assert sorted(Need) == [Need.SAFETY, Need.BASIC, Need.CAPABILITY, Need.TEAMING, Need.LEARNING]
    assert Need.SAFETY < Need.BASIC < Need.CAPABILITY < Need.TEAMING < Need.LEARNING


def test_the_trees_needs_selector_tries_the_needs_in_that_order():
    # the branches of Fig. 2 under the needs selector, most urgent first; teaming sits inside capability
    needs = build_needs_tree().children[1]
    names = [child.name for child in needs.children]
    assert names.index("Safety") < names.index("Basic needs") < names.index("Capability")
    capability = needs.children[names.index("Capability")]
    assert "Teaming" in [child.name for child in capability.children]


def test_the_safety_level_is_full_from_the_safety_distance_on():
    thresholds = NeedThresholds(safety_distance_m=2.0)
    assert needs_levels(beliefs(nearest_agent_m=2.0), thresholds)["safety"] == 1.0
    assert needs_levels(beliefs(nearest_agent_m=1.5), thresholds)["safety"] == pytest.approx(0.75)
    assert needs_levels(beliefs(nearest_agent_m=math.inf), thresholds)["safety"] == 1.0


def test_the_recharge_threshold_is_the_papers_thirty_percent():
    thresholds = NeedThresholds()
    assert thresholds.recharge_below == 0.30
    assert basic_met(beliefs(energy_fraction=0.30), thresholds)
    assert not basic_met(beliefs(energy_fraction=0.29), thresholds)


def test_a_charging_robot_stays_until_full():
    thresholds = NeedThresholds(recharge_below=0.3, recharge_until=0.95)
    # the same 50 % is enough for a robot at work, not for one on the charger
    assert basic_met(beliefs(energy_fraction=0.5, charging=False), thresholds)
    assert not basic_met(beliefs(energy_fraction=0.5, charging=True), thresholds)
    assert basic_met(beliefs(energy_fraction=0.95, charging=True), thresholds)


def test_the_basic_need_keeps_the_energy_of_the_next_task():
    # 60 % left, a round that needs 35 %: it would come back with 25 %, below the 30 % threshold
    assert not basic_met(beliefs(energy_fraction=0.6, energy_needed_fraction=0.35), NeedThresholds())
    assert basic_met(beliefs(energy_fraction=0.6, energy_needed_fraction=0.25), NeedThresholds())


def test_levels_are_fractions_of_met():
    levels = needs_levels(beliefs(nearest_agent_m=1.0, energy_fraction=0.4, has_task=False, in_team=True), NeedThresholds(safety_distance_m=4.0))
    assert levels == {"safety": 0.25, "basic": 0.4, "capability": 0.0, "teaming": 1.0}


def test_levels_are_clamped_to_zero_and_one():
    levels = needs_levels(beliefs(nearest_agent_m=50.0, energy_fraction=1.3))
    assert levels["safety"] == 1.0 and levels["basic"] == 1.0
    assert needs_levels(beliefs(energy_fraction=-0.2))["basic"] == 0.0
    assert needs_levels(beliefs(nearest_agent_m=math.inf))["safety"] == 1.0


def test_a_zero_safety_distance_is_always_safe():
    thresholds = NeedThresholds(safety_distance_m=0.0)
    assert needs_levels(beliefs(nearest_agent_m=0.0), thresholds)["safety"] == 1.0


def test_an_unknown_distance_is_reported_as_unsafe():
    b = beliefs(nearest_agent_m=float("nan"), energy_fraction=0.9, has_task=True, in_team=True)
    assert needs_levels(b)["safety"] == 0.0


@pytest.mark.parametrize(
    "fields",
    [
        {"recharge_below": 0.5, "recharge_until": 0.4},  # would leave the charger with the need unmet
        {"recharge_below": -0.1},
        {"recharge_until": 1.2},
        {"safety_distance_m": -1.0},
        {"safety_distance_m": float("nan")},
    ],
)
def test_inconsistent_thresholds_are_refused(fields):
    with pytest.raises(ValueError):
        NeedThresholds(**fields)
