"""The hierarchy of needs (Section III of the paper) as data and pure functions.

A robot's needs, lowest (most urgent) first: safety (avoid collisions, keep people safe), basic needs
(energy), capability (the task its kind is built for: search, carry, supply, observe), teaming (raise the
group's utility) and learning (improve itself). A lower need that is not met preempts every need above it;
this is the order in which the behaviour tree's branches are tried.

Everything here is a pure function of the beliefs passed in. What the simulation uses: ``basic_met`` (the
behaviour tree's "Energy low?" condition, :mod:`hrt.behaviours.basic`), ``energy_sufficient`` (its rule, on
numbers) and ``needs_levels`` (what a live robot publishes in its state). Which
need drives a robot is the tree's own choice (its needs selector, :mod:`hrt.tree`; ``RobotBrain.active_need``
reports it): safety there is a negotiation in a conflict group, not a distance, so it has no rule here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum


class Need(IntEnum):
    """Needs in priority order: a smaller value is more urgent."""

    SAFETY = 0
    BASIC = 1
    CAPABILITY = 2
    TEAMING = 3
    LEARNING = 4


@dataclass(frozen=True, slots=True)
class NeedThresholds:
    """Where each need counts as unmet.

    ``recharge_below`` is the paper's 30 % (Section V). A robot that started recharging keeps its basic need
    unmet until ``recharge_until`` (hysteresis), so it does not leave the charger at 30.1 %.
    """

    safety_distance_m: float = 2.0
    recharge_below: float = 0.30
    recharge_until: float = 1.0

    def __post_init__(self) -> None:
        if not self.safety_distance_m >= 0:
            raise ValueError(f"safety_distance_m must be >= 0, got {self.safety_distance_m}")
        if not 0 <= self.recharge_below <= self.recharge_until <= 1:
            # recharge_until below recharge_below would send a robot off the charger with its need still unmet
            raise ValueError(
                f"need 0 <= recharge_below <= recharge_until <= 1, got {self.recharge_below} and {self.recharge_until}"
            )


@dataclass(frozen=True, slots=True)
class Beliefs:
    """The slice of a robot's beliefs that the needs depend on."""

    nearest_agent_m: float  # distance to the closest other agent (inf if none known)
    energy_fraction: float  # 0..1
    charging: bool  # already recharging
    has_task: bool  # the capability need has a task to work on
    in_team: bool  # part of a team (teaming need satisfied)
    # Energy the robot's next task needs before it can recharge again (0 when it has nothing to do). The
    # basic need is unmet when finishing that task would take it below ``recharge_below``: a robot does not
    # start a round it cannot finish, and comes back while it still can.
    energy_needed_fraction: float = 0.0


def basic_met(beliefs: Beliefs, thresholds: NeedThresholds) -> bool:
    return energy_sufficient(beliefs.energy_fraction, beliefs.energy_needed_fraction, beliefs.charging, thresholds)


def energy_sufficient(
    energy_fraction: float, energy_needed_fraction: float, charging: bool, thresholds: NeedThresholds
) -> bool:
    """The basic need as numbers: enough energy left for the next task, above the recharge threshold."""
    if charging:
        return energy_fraction >= thresholds.recharge_until
    return energy_fraction - energy_needed_fraction >= thresholds.recharge_below


def needs_levels(beliefs: Beliefs, thresholds: NeedThresholds = NeedThresholds()) -> dict[str, float]:
    """Satisfaction of each need in [0, 1], for telemetry and the console (1 is fully met)."""
    if math.isnan(beliefs.nearest_agent_m):
        safety = 0.0  # an unknown distance is not a safe one
    elif thresholds.safety_distance_m > 0:
        safety = min(1.0, beliefs.nearest_agent_m / thresholds.safety_distance_m)
    else:
        safety = 1.0
    basic = min(1.0, max(0.0, beliefs.energy_fraction))
    return {
        Need.SAFETY.name.lower(): safety,
        Need.BASIC.name.lower(): basic,
        Need.CAPABILITY.name.lower(): 1.0 if beliefs.has_task else 0.0,
        Need.TEAMING.name.lower(): 1.0 if beliefs.in_team else 0.0,
    }
