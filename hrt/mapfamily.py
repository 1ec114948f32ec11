"""A family of maps: the paper's four scenarios laid on random maps drawn within stated ranges.

The paper does not give its map, and ours (``hrt/data/maps/paper.toml``) was chosen, among others tried, so
that the paper's claims hold on it. A family says what else would have been as reasonable a choice: how many
buildings, how far from the shelter, how well a carrier senses, how fast each kind moves, how many obstacles.
One draw fixes those for the four scenarios alike (only the team and cooperation differ between them, as on
the shipped map); the victims still vary per trial around the drawn buildings.

:data:`FAMILIES` holds the packaged families; :func:`draw_map` draws map ``k`` of a family from a seed,
reproducibly and independently of the other maps.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import msgspec
import numpy as np

from hrt.capabilities import RobotKind
from hrt.scenario import PAPER_SCENARIOS, Scenario, load_scenario
from hrt.world import Obstacles


@dataclass(frozen=True)
class MapFamily:
    """The ranges a map of the family is drawn from (uniform; integers inclusive at both ends)."""

    name: str
    description: str
    scenarios: tuple[str, ...]  # the packaged scenarios laid on each map (they share one map and robot set)
    buildings: tuple[int, int]
    building_distance_m: tuple[float, float]  # from the shelter, each building independently, inside the rescue area
    carrier_sensing_m: tuple[float, float]
    carrier_speed_m_s: tuple[float, float]
    observer_speed_m_s: tuple[float, float]
    obstacles: tuple[int, int]  # count; the coefficient and costs below apply when there are some
    obstacle_coefficient: float = 0.002
    obstacle_time_s: float = 3.0
    obstacle_energy_percent: float = 0.2


# The ranges around the shipped paper map: its 8 buildings lie 37-58 m from the shelter, carriers sense 1.5 m and
# move 1 m/s, observers 10 m/s, no obstacles (Section V). The ranges are ours: plausible neighbours of those
# choices, none of them excluded by the paper's text.
PAPER_FAMILY = MapFamily(
    name="paper",
    description="the paper's four scenarios on maps like the shipped one",
    scenarios=PAPER_SCENARIOS,
    buildings=(6, 10),
    building_distance_m=(37.0, 58.0),
    carrier_sensing_m=(1.0, 3.0),
    carrier_speed_m_s=(0.8, 1.2),
    observer_speed_m_s=(8.0, 12.0),
    obstacles=(0, 10),
)

# The same ranges around the authors' scene (hrt/data/maps/authors.toml): buildings 66-76 m out, as 700-730 units.
AUTHORS_FAMILY = MapFamily(
    name="authors",
    description="the paper's four scenarios on maps like the authors' Unity scene",
    scenarios=tuple(f"authors-{name}" for name in PAPER_SCENARIOS),
    buildings=(6, 10),
    building_distance_m=(66.0, 76.0),
    carrier_sensing_m=(1.0, 3.0),
    carrier_speed_m_s=(0.8, 1.2),
    observer_speed_m_s=(8.0, 12.0),
    obstacles=(0, 10),
)

FAMILIES = {family.name: family for family in (PAPER_FAMILY, AUTHORS_FAMILY)}

PARAMETERS = ("buildings", "mean_distance_m", "carrier_sensing_m", "carrier_speed_m_s", "observer_speed_m_s",
              "obstacles")


@dataclass(frozen=True)
class MapDraw:
    """One map of a family: its buildings and the parameters drawn for it."""

    family: str
    index: int
    sites: tuple[tuple[float, float], ...]
    carrier_sensing_m: float
    carrier_speed_m_s: float
    observer_speed_m_s: float
    obstacles: int

    @property
    def name(self) -> str:
        return f"{self.family}-{self.index:03d}"

    def parameters(self) -> dict[str, float]:
        """The drawn values a claim may depend on, by the names of :data:`PARAMETERS`."""
        return {
            "buildings": float(len(self.sites)),
            "mean_distance_m": float(np.mean([np.hypot(x, y) for x, y in self.sites])),
            "carrier_sensing_m": self.carrier_sensing_m,
            "carrier_speed_m_s": self.carrier_speed_m_s,
            "observer_speed_m_s": self.observer_speed_m_s,
            "obstacles": float(self.obstacles),
        }


def family(name: str) -> MapFamily:
    from hrt.errors import UserInputError

    if name not in FAMILIES:
        raise UserInputError(f"unknown map family {name!r} (known: {', '.join(sorted(FAMILIES))})")
    return FAMILIES[name]


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def draw_map(fam: MapFamily, index: int, seed: int) -> MapDraw:
    """Map ``index`` of the family under ``seed``: its own random stream, so adding maps changes none drawn before."""
    rng = np.random.default_rng([seed, 0x6D6170, index])  # "map"
    base = load_scenario(fam.scenarios[0])
    area = base.world.rescue_area
    shelter = np.array([base.world.shelter.x_m, base.world.shelter.y_m])
    low, high = fam.building_distance_m
    count = int(rng.integers(fam.buildings[0], fam.buildings[1] + 1))
    sites: list[tuple[float, float]] = []
    while len(sites) < count:  # uniform over the part of the rescue area inside the distance band
        xy = np.array([rng.uniform(area.x_min_m, area.x_max_m), rng.uniform(area.y_min_m, area.y_max_m)])
        if low <= float(np.hypot(*(xy - shelter))) <= high:
            sites.append((round(float(xy[0]), 1), round(float(xy[1]), 1)))
    return MapDraw(
        family=fam.name,
        index=index,
        sites=tuple(sites),
        carrier_sensing_m=round(_uniform(rng, fam.carrier_sensing_m), 2),
        carrier_speed_m_s=round(_uniform(rng, fam.carrier_speed_m_s), 2),
        observer_speed_m_s=round(_uniform(rng, fam.observer_speed_m_s), 2),
        obstacles=int(rng.integers(fam.obstacles[0], fam.obstacles[1] + 1)),
    )


def lay(draw: MapDraw, scenario: Scenario, fam: MapFamily) -> Scenario:
    """``scenario`` on the drawn map: its buildings, obstacles and the drawn robot parameters; the team stays."""
    replace = msgspec.structs.replace
    obstacles = Obstacles(count=draw.obstacles, coefficient=fam.obstacle_coefficient if draw.obstacles else 0.0,
                          tackle_time_s=fam.obstacle_time_s, tackle_energy_percent=fam.obstacle_energy_percent)
    world = replace(scenario.world, victim_sites=draw.sites, obstacles=obstacles)
    robots = scenario.robots
    carrier, observer = robots.kind(RobotKind.CARRIER), robots.kind(RobotKind.OBSERVER)
    assert carrier is not None and observer is not None
    robots = replace(robots,
                     carrier=replace(carrier, sensing_range_m=draw.carrier_sensing_m, speed_m_s=draw.carrier_speed_m_s),
                     observer=replace(observer, speed_m_s=draw.observer_speed_m_s))
    # the claims name the paper's scenarios: "authors-6C" on a map of the family is the family's 6C
    name = scenario.name.removeprefix(f"{fam.name}-")
    return dataclasses.replace(scenario, name=name, world=world, robots=robots, map_name=draw.name,
                               robots_name=f"{scenario.robots_name}@{draw.name}")


def scenarios_on(draw: MapDraw, fam: MapFamily, duration_s: float | None = None) -> list[Scenario]:
    scenarios = [lay(draw, load_scenario(name), fam) for name in fam.scenarios]
    return scenarios if duration_s is None else [s.with_duration(duration_s) for s in scenarios]
