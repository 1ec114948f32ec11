"""The robots of a scenario as brains: one place that turns a scenario's team into beliefs and brains.

The lockstep runner (every robot in one process) and a live robot node (one robot per process) build a robot
the same way, so that the same scenario gives the same robots: the same ids (:meth:`hrt.scenario.Scenario.roster`),
berths at the shelter and the charger (by the robot's place in the roster), speeds, ranges and capacities.
"""

from __future__ import annotations

import numpy as np

from hrt.beliefs import RobotBeliefs
from hrt.body import Body
from hrt.brain import RobotBrain
from hrt.bus import Bus
from hrt.capabilities import RobotKind
from hrt.clock import Clock
from hrt.messages import TeamAssignment
from hrt.needs import NeedThresholds
from hrt.scenario import Scenario
from hrt.team_formation import Candidate, form_teams
from hrt.tree import build_needs_tree
from hrt.world_port import WorldPort


def berths(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's berth at the shelter and at the charger, in roster order (read-only: copy to change)."""
    return scenario.berths


def initial_teams(scenario: Scenario) -> TeamAssignment:
    """The scenario's teams (:func:`hrt.team_formation.form_teams`) from the robots' berths."""
    shelter, _ = berths(scenario)
    return form_teams(
        [Candidate(robot_id, kind, scenario.robots.kind(kind).sensing_range_m, float(shelter[i, 0]), float(shelter[i, 1]))
         for i, (robot_id, kind) in enumerate(scenario.roster())],
        scenario.cooperative, scenario.world.rescue_area)


def beliefs_for(scenario: Scenario, index: int) -> RobotBeliefs:
    """The starting beliefs of robot ``index`` of the roster."""
    robot_id, kind = scenario.roster()[index]
    spec = scenario.robots.kind(kind)
    shelter, charger = berths(scenario)
    return RobotBeliefs(
        robot_id=robot_id,
        kind=kind,
        team="",
        capacity=spec.capacity,
        resources_max=spec.resources,
        speed_m_s=scenario.speed_m_s(kind),
        sensing_range_m=spec.sensing_range_m,
        energy_per_m=scenario.energy_per_m(kind),
        max_yield_ticks=spec.max_yield_ticks,
        berth_xy=shelter[index].copy(),
        charger_xy=charger[index].copy(),
        com_range_m=spec.com_range_m,
        xy=shelter[index].copy(),
    )


def brain_for(scenario: Scenario, index: int, body: Body, clock: Clock, world: WorldPort, bus: Bus,
              assignment: TeamAssignment) -> RobotBrain:
    """The brain of robot ``index`` of the roster, plugged into the given ports."""
    beliefs = beliefs_for(scenario, index)
    sim = scenario.simulation
    return RobotBrain(beliefs, body, clock, world, bus, build_needs_tree(beliefs.robot_id),
                      NeedThresholds(safety_distance_m=sim.safety_distance_m), sim.safety_distance_m, assignment)


def roster_index(scenario: Scenario, robot_id: str) -> tuple[int, RobotKind]:
    """Where ``robot_id`` stands in the scenario's roster, and its kind; ValueError if it is not in the team."""
    for i, (rid, kind) in enumerate(scenario.roster()):
        if rid == robot_id:
            return i, kind
    ids = [rid for rid, _ in scenario.roster()]
    raise ValueError(f"robot {robot_id!r} is not in scenario {scenario.name!r} (its robots: {', '.join(ids)})")
