"""The world of a rescue mission: ground truth and the rules that change it.

It owns the area, the shelter (safe zone) where victims are delivered, the charging place, the victims
(positions, whether they need a resource first, whether they wait, ride or are rescued), the obstacles as the
paper models them (Section IV-A: a robot meets them as a Poisson process, ``lambda = c * n / sen``, each
encounter costing ``t_c`` seconds and ``e_c`` energy) and hazards (discs where moving costs more energy).

Robots learn about victims only through :meth:`World.sense` (hidden until a sensing range covers them) and
change the world only through the rules: :meth:`World.pick_up`, :meth:`World.supply`, :meth:`World.drop_off`,
:meth:`World.restock` and :meth:`World.may_recharge` (a brain reaches them through the World port,
:mod:`hrt.world_port`). Every rule says yes or no with a reason and never trusts the caller about
where the robot is: positions come from the fleet. One seed makes one world, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Annotated

import msgspec
import numpy as np

# Every number of a map is finite: the upper bounds refuse inf (and a bound's comparison refuses nan).
MAX_MAGNITUDE = 1e12
Coordinate = Annotated[float, msgspec.Meta(ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)]
Positive = Annotated[float, msgspec.Meta(gt=0, le=MAX_MAGNITUDE)]
NonNegative = Annotated[float, msgspec.Meta(ge=0, le=MAX_MAGNITUDE)]
Fraction = Annotated[float, msgspec.Meta(ge=0, le=1)]


class Rect(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    x_min_m: Coordinate
    x_max_m: Coordinate
    y_min_m: Coordinate
    y_max_m: Coordinate

    def contains(self, x_m: float, y_m: float) -> bool:
        return self.x_min_m <= x_m <= self.x_max_m and self.y_min_m <= y_m <= self.y_max_m


MAX_VICTIMS = 1_000_000  # victims of one map (the 3000-robot bench has 6000)


class Place(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A place with berths: robots park on their own berth, spaced apart, so that they never collide there."""

    x_m: Coordinate
    y_m: Coordinate
    radius_m: Positive  # robots within this distance of (x, y) are "at" the place
    berth_spacing_m: Positive = 2.0
    berths_per_row: Annotated[int, msgspec.Meta(ge=1)] = 10
    rows: Annotated[int, msgspec.Meta(ge=1)] = 1


class Obstacles(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Section IV-A: encounters per metre travelled are ``coefficient * count / sensing_range_m``."""

    count: Annotated[int, msgspec.Meta(ge=0)] = 0
    coefficient: NonNegative = 0.0
    tackle_time_s: NonNegative = 0.0
    tackle_energy_percent: NonNegative = 0.0


class Hazard(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    x_m: Coordinate
    y_m: Coordinate
    radius_m: Positive
    energy_factor: Annotated[float, msgspec.Meta(ge=1, le=MAX_MAGNITUDE)] = 2.0  # moving inside costs this many times more


class WorldSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One map: everything about the place, nothing about the robots."""

    area: Rect
    shelter: Place
    charger: Place
    rescue_area: Rect  # where victims lie (uniformly at random)
    # at most MAX_VICTIMS: every trial holds a few arrays of that length and each sensing scans them, so a
    # hundred million (a typo's worth) ran out of memory or on for minutes instead of being refused
    victims: Annotated[int, msgspec.Meta(ge=0, le=MAX_VICTIMS)]
    # Victims lie in clusters (collapsed buildings): this many centres, uniform in the rescue area, victims
    # spread around them with this standard deviation. 0 clusters: victims uniform over the rescue area.
    victim_clusters: Annotated[int, msgspec.Meta(ge=0, le=MAX_VICTIMS)] = 0
    cluster_spread_m: Positive = 3.0
    # Fixed cluster centres (the buildings of the map), as [x_m, y_m] pairs: victims vary from trial to
    # trial, the buildings do not. When given, ``victim_clusters`` is not used.
    victim_sites: tuple[tuple[Coordinate, Coordinate], ...] = ()
    needs_supply_fraction: Fraction = 0.0  # share of victims that need a resource before they can be carried
    # share of victims that need a medic (a human responder) to stabilise them before a robot may carry them
    needs_care_fraction: Fraction = 0.0
    reach_m: Positive = 1.0  # a robot this close to a victim may pick it up or supply it
    pick_up_time_s: NonNegative = 1.0  # per victim
    drop_off_time_s: NonNegative = 1.0  # per round, whatever the load
    supply_time_s: NonNegative = 1.0
    recharge_time_s: NonNegative = 10.0  # Section V: "charging 10 seconds"
    obstacles: Obstacles = Obstacles()
    hazards: tuple[Hazard, ...] = ()


class VictimStatus(IntEnum):
    WAITING = 0
    CARRIED = 1
    RESCUED = 2


_WAITING = int(VictimStatus.WAITING)  # a plain int: numpy asks an enum member for its array protocols first


@dataclass(frozen=True, slots=True)
class RuleResult:
    ok: bool
    reason: str = ""
    count: int = 0  # victims delivered by a drop-off


def berth_positions(place: Place, count: int) -> np.ndarray:
    """``count`` berth positions (x, y) on a grid centred on the place, row by row."""
    per_row = place.berths_per_row
    index = np.arange(count)
    col, row = index % per_row, index // per_row
    x = place.x_m + (col - (per_row - 1) / 2.0) * place.berth_spacing_m
    y = place.y_m - row * place.berth_spacing_m
    return np.column_stack([x, y]).astype(float)


@dataclass
class World:
    """Ground truth of one trial."""

    spec: WorldSpec
    victims_xy: np.ndarray  # (N, 2)
    needs_supply: np.ndarray  # (N,) bool
    supplied: np.ndarray  # (N,) bool
    status: np.ndarray  # (N,) int8 VictimStatus
    discovered: np.ndarray  # (N,) bool: some robot has sensed it
    rescued: int = 0
    supplies: int = 0
    recharges: int = 0
    encounters: int = 0
    # Victims that need a medic first: hidden from the robots (not sensed, not picked up) until stabilised.
    needs_care: np.ndarray | None = None  # (N,) bool
    stabilised: np.ndarray | None = None  # (N,) bool
    stabilisations: int = 0

    def __post_init__(self) -> None:
        n = len(self.status)
        if self.needs_care is None:
            self.needs_care = np.zeros(n, dtype=bool)
        if self.stabilised is None:
            self.stabilised = np.zeros(n, dtype=bool)
        self.held = self.needs_care & ~self.stabilised  # needs a medic now

    @classmethod
    def generate(cls, spec: WorldSpec, rng: np.random.Generator) -> "World":
        area = spec.rescue_area
        n = spec.victims
        if spec.victim_sites or spec.victim_clusters > 0:
            if spec.victim_sites:
                centres = np.array(spec.victim_sites, dtype=float)
                k = len(centres)
            else:
                k = spec.victim_clusters
                centres = np.column_stack(
                    [rng.uniform(area.x_min_m, area.x_max_m, k), rng.uniform(area.y_min_m, area.y_max_m, k)]
                )
            xy = centres[rng.integers(0, k, n)] + rng.normal(0.0, spec.cluster_spread_m, (n, 2))
            xy = np.clip(xy, [area.x_min_m, area.y_min_m], [area.x_max_m, area.y_max_m])
        else:
            xy = np.column_stack(
                [rng.uniform(area.x_min_m, area.x_max_m, n), rng.uniform(area.y_min_m, area.y_max_m, n)]
            )
        needs_supply = rng.random(n) < spec.needs_supply_fraction
        # drawn after everything else, and only when asked for: maps without it draw exactly as before
        needs_care = rng.random(n) < spec.needs_care_fraction if spec.needs_care_fraction > 0 else None
        return cls(
            spec=spec,
            victims_xy=xy,
            needs_supply=needs_supply,
            supplied=np.zeros(n, dtype=bool),
            status=np.zeros(n, dtype=np.int8),
            discovered=np.zeros(n, dtype=bool),
            needs_care=needs_care,
        )

    # -- perception ---------------------------------------------------------------------------------------

    def sense(self, xy: np.ndarray, sensing_range_m: np.ndarray,
              waiting: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
        """For each robot (row of ``xy``): the ids of waiting victims inside its sensing range, and of the
        victims inside it that are no longer there (carried or rescued), so that a robot can forget them.
        ``waiting`` is :meth:`available` as of now, when the caller has it already (it is only read)."""
        if len(xy) == 0:
            return []
        ranges = np.asarray(sensing_range_m, dtype=float)
        if waiting is None:
            waiting = self.available()
        if len(xy) * len(self.victims_xy) <= 100_000:
            dx = xy[:, 0, None] - self.victims_xy[None, :, 0]
            dy = xy[:, 1, None] - self.victims_xy[None, :, 1]
            inside = dx * dx + dy * dy <= (ranges * ranges)[:, None]
            seen = inside & waiting
            self.discovered[seen.any(axis=0)] = True
            robot_w, victim_w = np.nonzero(seen)
            robot_g, victim_g = np.nonzero(inside & ~waiting)
        else:
            from hrt.kinematics import neighbours  # the spatial search lives with the fleet

            pairs = neighbours(xy, self.victims_xy, float(ranges.max()) + 1e-9)  # sorted by robot, victim
            robot, victim = pairs[:, 0], pairs[:, 1]
            d = xy[robot] - self.victims_xy[victim]
            keep = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= ranges[robot] ** 2
            robot, victim = robot[keep], victim[keep]
            w = waiting[victim]
            self.discovered[victim[w]] = True
            robot_w, victim_w, robot_g, victim_g = robot[w], victim[w], robot[~w], victim[~w]
        # one search for every robot's share of the pairs (both lists are sorted by robot, then victim)
        rows = np.arange(len(xy) + 1)
        bw, bg = np.searchsorted(robot_w, rows).tolist(), np.searchsorted(robot_g, rows).tolist()
        return [(victim_w[bw[k]:bw[k + 1]], victim_g[bg[k]:bg[k + 1]]) for k in range(len(xy))]

    def waiting_mask(self, waiting: np.ndarray | None = None) -> np.ndarray:
        """What a robot whose sensing covers the whole map sees: which victims wait (a fresh array, or
        ``waiting``: :meth:`available` as of now, when the caller has it already)."""
        if waiting is None:
            waiting = self.available()
        self.discovered |= waiting
        return waiting

    def available(self) -> np.ndarray:
        """Waiting victims a robot may see and serve: not those that still need a medic (a fresh array)."""
        waiting = self.status == _WAITING
        if self.held.any():
            waiting &= ~self.held
        return waiting

    # -- rules ---------------------------------------------------------------------------------------------

    def _near(self, robot_xy: np.ndarray, victim: int) -> bool:
        return float(np.hypot(*(self.victims_xy[victim] - robot_xy))) <= self.spec.reach_m

    def pick_up(self, robot_xy: np.ndarray, victim: int, load: int, capacity: int) -> RuleResult:
        """A robot within reach of a waiting victim, with room left, takes it (after supply, if it needs one)."""
        if not 0 <= victim < len(self.status):
            return RuleResult(False, f"no victim {victim}")
        if self.status[victim] != VictimStatus.WAITING:
            return RuleResult(False, "victim is not waiting")
        if load >= capacity:
            return RuleResult(False, "robot is full")
        if not self._near(robot_xy, victim):
            return RuleResult(False, "victim out of reach")
        if self.needs_supply[victim] and not self.supplied[victim]:
            return RuleResult(False, "victim needs a resource first")
        if self.held[victim]:
            return RuleResult(False, "victim needs a medic first")
        self.status[victim] = VictimStatus.CARRIED
        return RuleResult(True)

    def stabilise(self, medic_xy: np.ndarray, victim: int) -> RuleResult:
        """A medic within reach of a waiting victim that needs care stabilises it: robots may carry it now."""
        if not 0 <= victim < len(self.status):
            return RuleResult(False, f"no victim {victim}")
        if self.status[victim] != VictimStatus.WAITING:
            return RuleResult(False, "victim is not waiting")
        if not self.held[victim]:
            return RuleResult(False, "victim needs no care")
        if not self._near(medic_xy, victim):
            return RuleResult(False, "victim out of reach")
        self.stabilised[victim] = True
        self.held[victim] = False
        self.stabilisations += 1
        return RuleResult(True)

    def beside_stopped_robot(self, robot_xy, step_m: float) -> np.ndarray:
        """Where the victims of a robot that failed at ``robot_xy`` are put down: ``step_m`` towards the shelter
        (straight down the map when it stopped on it), so that another robot can reach them without coming
        within the safety distance of the one that stopped."""
        here = np.array(robot_xy, dtype=float)
        way = np.array([self.spec.shelter.x_m, self.spec.shelter.y_m]) - here
        norm = float(np.hypot(*way))
        way = way / norm if norm > 1e-9 else np.array([0.0, -1.0])
        return here + way * step_m

    def put_down(self, victims: list[int], xy: np.ndarray) -> list[int]:
        """Victims on a robot that failed are left where it stopped, waiting again; returns those put down."""
        down = [v for v in victims if self.status[v] == VictimStatus.CARRIED]
        for victim in down:
            self.status[victim] = VictimStatus.WAITING
            self.victims_xy[victim] = xy
        return down

    def supply(self, robot_xy: np.ndarray, victim: int, resources_left: int) -> RuleResult:
        """Eq. 15: a supplier within reach gives one unit of resource to a waiting victim that needs it."""
        if not 0 <= victim < len(self.status):
            return RuleResult(False, f"no victim {victim}")
        if self.status[victim] != VictimStatus.WAITING:
            return RuleResult(False, "victim is not waiting")
        if not self.needs_supply[victim] or self.supplied[victim]:
            return RuleResult(False, "victim needs no resource")
        if resources_left <= 0:
            return RuleResult(False, "supplier has no resource left")
        if not self._near(robot_xy, victim):
            return RuleResult(False, "victim out of reach")
        self.supplied[victim] = True
        self.supplies += 1
        return RuleResult(True)

    def in_place(self, place: Place, robot_xy: np.ndarray) -> bool:
        return float(np.hypot(robot_xy[0] - place.x_m, robot_xy[1] - place.y_m)) <= place.radius_m

    def drop_off(self, robot_xy: np.ndarray, victims: list[int]) -> RuleResult:
        """Victims carried into the shelter are rescued; each rescue counts once."""
        if not victims:
            return RuleResult(False, "nothing to drop off")
        if not self.in_place(self.spec.shelter, robot_xy):
            return RuleResult(False, "not at the shelter")
        delivered = 0
        for victim in victims:
            if self.status[victim] == VictimStatus.CARRIED:
                self.status[victim] = VictimStatus.RESCUED
                delivered += 1
        self.rescued += delivered
        return RuleResult(True, count=delivered)

    def restock(self, robot_xy: np.ndarray) -> RuleResult:
        """A supplier at the shelter takes a full load of resources again."""
        if not self.in_place(self.spec.shelter, robot_xy):
            return RuleResult(False, "not at the shelter")
        return RuleResult(True)

    def may_recharge(self, robot_xy: np.ndarray) -> RuleResult:
        if not self.in_place(self.spec.charger, robot_xy):
            return RuleResult(False, "not at the charging place")
        self.recharges += 1
        return RuleResult(True)

    # -- movement costs ------------------------------------------------------------------------------------

    def energy_factor(self, xy: np.ndarray) -> np.ndarray:
        """Per robot, how many times the normal energy a moving step costs here (hazards)."""
        factor = np.ones(len(xy))
        for hazard in self.spec.hazards:
            inside = (xy[:, 0] - hazard.x_m) ** 2 + (xy[:, 1] - hazard.y_m) ** 2 <= hazard.radius_m**2
            factor = np.where(inside, np.maximum(factor, hazard.energy_factor), factor)
        return factor

    def obstacle_rate_per_m(self, sensing_range_m: np.ndarray) -> np.ndarray:
        """Expected obstacle encounters per metre travelled (Eq. 11 spread over the distance of a trip)."""
        obstacles = self.spec.obstacles
        return obstacles.coefficient * obstacles.count / np.maximum(sensing_range_m, 1e-9)
