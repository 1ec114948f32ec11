"""Small scenarios for the simulation tests, written inline so that each test shows its whole world."""

from __future__ import annotations

from hrt.runner import Trial
from hrt.scenario import Scenario, parse_scenario

ROBOTS_TEMPLATE = """
[robots]
moving_step_m = 0.1
[robots.carrier]
speed_m_s = 1.0
sensing_range_m = {carrier_sensing_m}
capacity = 2
energy_per_step_percent = 0.045
max_yield_ticks = 2
[robots.observer]
speed_m_s = 10.0
sensing_range_m = 500.0
capacity = 1
energy_per_step_percent = 0.015
[robots.supplier]
speed_m_s = 1.0
sensing_range_m = 100.0
capacity = 0
resources = 1
energy_per_step_percent = 0.03
"""


def scenario(team: str = "carrier = 1", victims: int = 1, cooperative: bool = False,
             victim_box: tuple[float, float, float, float] = (0.0, 0.001, 20.0, 20.001), extra_world: str = "",
             duration_s: float = 60.0, carrier_sensing_m: float = 100.0) -> Scenario:
    x0, x1, y0, y1 = victim_box
    text = f"""
name = "test"
cooperative = {str(cooperative).lower()}
[team]
{team}
[map.world]
victims = {victims}
drop_off_time_s = 1.0
pick_up_time_s = 1.0
{extra_world}
[map.world.area]
x_min_m = -100.0
x_max_m = 100.0
y_min_m = -100.0
y_max_m = 100.0
[map.world.shelter]
x_m = 0.0
y_m = 0.0
radius_m = 5.0
berths_per_row = 4
rows = 2
[map.world.charger]
x_m = 12.0
y_m = 0.0
radius_m = 5.0
berths_per_row = 4
rows = 2
[map.world.rescue_area]
x_min_m = {x0}
x_max_m = {x1}
y_min_m = {y0}
y_max_m = {y1}
[map.simulation]
duration_s = {duration_s}
physics_dt_s = 0.25
decision_dt_s = 0.5
{ROBOTS_TEMPLATE.format(carrier_sensing_m=carrier_sensing_m)}
"""
    return parse_scenario(text, "test scenario")


def statuses(trial: Trial, robot: int = 0) -> dict[str, str]:
    """Name -> status of every node of a robot's tree after its last tick."""
    return {node.name: node.status.name for node in trial.brains[robot].tree.iterate()}


def advance(trial: Trial, seconds: float) -> None:
    """Physics only (no decision ticks) for ``seconds``."""
    dt = trial.scenario.simulation.physics_dt_s
    for _ in range(int(round(seconds / dt))):
        trial.fleet.step(dt)
        trial.clock.advance(dt)


def between_decisions(trial: Trial) -> None:
    """Physics only, from one decision tick to the next: the steps :meth:`Trial.run` makes between two
    decisions (without hazards or people)."""
    sim = trial.scenario.simulation
    for _ in range(sim.steps_per_decision):
        trial.fleet.step(sim.physics_dt_s)
        trial.clock.advance(sim.physics_dt_s)
