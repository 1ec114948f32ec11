"""A UGV as one process's body: the same kinematic model as the batched fleet, stepped by its own clock.

In the fast experiment every ground robot is a row of :class:`hrt.kinematics.KinematicFleet`; in a live
mission a UGV runs in its own process and owns its time. :class:`KinematicUGV` is that body: a fleet of one
(so the motion, the energy per moving step and the charging rules are exactly the experiment's), exposed
through the Body port, advanced by :meth:`advance_to` from whatever Clock the process uses
(``LockstepClock`` in tests, ``WallClock(speed)`` live).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hrt.body import BodyMode
from hrt.capabilities import RobotKind
from hrt.clock import Clock
from hrt.kinematics import FleetBody, KinematicFleet
from hrt.world import WorldSpec


GHOSTS = 8  # other robots a body keeps clear of (the nearest the world reports)
GHOST_HORIZON_S = 1.0  # how far past a sighting a neighbour is carried on at its velocity
_PARKED_M = 1e6  # where an unused ghost row stands: out of everyone's way


class KinematicBody(FleetBody):
    """One robot of any kind on the experiment's kinematic model: the fleet's own Body
    (:class:`hrt.kinematics.FleetBody`) over a fleet of its own. An observer on it is a drone flown as the
    experiment flies it (a point at its speed), for missions that do not want JSBSim.

    With ``world`` (the map), the map's obstacles are met as the experiment meets them (a Poisson process per
    metre, each costing time and energy; drawn from ``rng``) and its hazards cost their energy factor.

    With ``safety_distance_m``, the fleet's collision reflex keeps it clear of the other robots it is told of
    (:meth:`set_neighbours`: in a live mission, the nearest robots the world service saw, at their last
    published positions): they stand in its fleet as rows that the fleet never moves itself, so a step that would
    bring it closer than the safety distance (and closer than it was) is turned aside or not made, as in the
    experiment. A sighting is up to a decision tick old, and the body keeps it until the next (another tick), so
    a neighbour seen moving stands in the fleet twice: where it was seen, and where it would be had it gone on
    at its velocity (moved on each physics step), which covers a neighbour that stopped and one that did not.

    People (:meth:`keep_clear_of_people`) are kept at the body as well as by the brain: the brain caps its speed
    near a person once per decision, but a live node that is late to decide (a loaded machine, a fast mission
    clock) would drive on at full speed in between. So at every physics step the body moves no faster than the
    people's speed limit while it is within their caution distance of where a person was last seen, widened by how
    far that person could have walked since and by the body's own step."""

    def __init__(self, robot_id: str, kind: RobotKind, x_m: float, y_m: float, energy_per_m: float,
                 clock: Clock, physics_dt_s: float = 0.25, world: WorldSpec | None = None,
                 sensing_range_m: float = 1.0, rng: np.random.Generator | None = None,
                 safety_distance_m: float = 0.0) -> None:
        if not physics_dt_s > 0:
            raise ValueError(f"physics_dt_s must be > 0, got {physics_dt_s}")
        obstacles = world.obstacles if world is not None else None
        rate = (obstacles.coefficient * obstacles.count / max(sensing_range_m, 1e-9)) if obstacles else 0.0
        ghosts = GHOSTS if safety_distance_m > 0 else 0
        rows = 2 * ghosts  # each neighbour where it was, and where it would be going on
        xy = np.vstack([[x_m, y_m]] + [[_PARKED_M + 10.0 * k, _PARKED_M] for k in range(rows)])
        fleet = KinematicFleet([robot_id] + [f"{robot_id}-ghost{k}" for k in range(rows)], [kind] * (1 + rows),
                               xy, np.array([energy_per_m] + [0.0] * rows),
                               safety_distance_m=safety_distance_m,
                               rng=rng if rng is not None else np.random.default_rng(0),
                               obstacle_rate_per_m=np.array([rate] + [0.0] * rows),
                               obstacle_time_s=obstacles.tackle_time_s if obstacles else 0.0,
                               obstacle_energy=obstacles.tackle_energy_percent / 100.0 if obstacles else 0.0)
        fleet.now_s = clock.now_s()
        super().__init__(fleet, 0)
        self.clock = clock
        self.physics_dt_s = float(physics_dt_s)
        self.hazards = world.hazards if world is not None else ()
        self.ghosts = ghosts
        self._people_xy = np.zeros((0, 2))
        self._people_seen_s = 0.0
        self._people_rule: tuple[float, float, float] | None = None  # caution_m, speed limit, walker speed
        self._ghost_v = np.zeros((rows, 2))
        self._ghost_age = np.zeros(rows)
        self._ghost_xy = self.fleet.xy[1:].copy()
        self._ghost_t0 = self.fleet.now_s

    def keep_clear_of_people(self, xy_m, caution_m: float, speed_limit_m_s: float, walker_speed_m_s: float) -> None:
        """Where the people near the robot are now (as the world just said), and the rule the body owes them."""
        self._people_xy = np.array(xy_m, dtype=float).reshape(-1, 2)
        self._people_seen_s = self.fleet.now_s
        self._people_rule = (float(caution_m), float(speed_limit_m_s), float(walker_speed_m_s))

    def _people_cap(self) -> float:
        """The speed the body may move at in its next physics step (inf when no person could be close)."""
        if self._people_rule is None or not len(self._people_xy):
            return np.inf
        caution_m, limit, walker = self._people_rule
        x, y = self.fleet.xy[0]
        nearest = float(np.min(np.hypot(self._people_xy[:, 0] - x, self._people_xy[:, 1] - y)))
        reach = caution_m + walker * (self.fleet.now_s - self._people_seen_s + self.physics_dt_s) \
            + float(self.fleet.speed[0]) * self.physics_dt_s
        return limit if nearest <= reach else np.inf

    def set_neighbours(self, xy_m, v_m_s=(), age_s=()) -> None:
        """The other robots to keep clear of, nearest first (at most :data:`GHOSTS`), where they were last seen;
        with their velocities then (``v_m_s``) and how old each sighting is (``age_s``), also where each would be
        had it gone on at that velocity: until the next call that second place moves on every physics step (for
        at most :data:`GHOST_HORIZON_S` since the sighting). The reflex keeps clear of both, since a robot seen
        moving may have stopped or gone on since."""
        n = self.ghosts
        parked = np.stack([_PARKED_M + 10.0 * np.arange(2 * n), np.full(2 * n, _PARKED_M)], axis=1)
        self._ghost_xy, self._ghost_v, self._ghost_age = parked, np.zeros((2 * n, 2)), np.zeros(2 * n)
        self._ghost_t0 = self.fleet.now_s
        for k in range(min(n, len(xy_m))):
            self._ghost_xy[k] = xy_m[k]  # where it was
            if k < len(v_m_s) and (v_m_s[k][0] or v_m_s[k][1]):
                self._ghost_xy[n + k] = xy_m[k]  # where it would be, going on
                self._ghost_v[n + k] = v_m_s[k]
                self._ghost_age[n + k] = age_s[k] if k < len(age_s) else 0.0
        self._place_ghosts(self.fleet.now_s)

    def _place_ghosts(self, t_s: float) -> None:
        if self.ghosts:
            ahead = np.minimum(self._ghost_age + max(t_s - self._ghost_t0, 0.0), GHOST_HORIZON_S)
            self.fleet.xy[1:] = self._ghost_xy + self._ghost_v * ahead[:, None]
            self.fleet.goal[1:] = self.fleet.xy[1:]

    def state(self):
        """The fleet's state of this body, but a moving body's velocity is the one it is moving at now: toward its
        goal at its commanded speed (no faster than it reaches the goal in a physics step). The fleet's own is the
        last step's, so just after a decision (a new goal, a start from standstill) it is the old one, and the
        state a robot publishes then is what the others' reflexes carry it on by (:meth:`set_neighbours`)."""
        s = super().state()
        if s.mode != BodyMode.MOVING:
            return s
        fleet, i = self.fleet, self.index
        dx, dy = fleet.goal[i] - fleet.xy[i]
        distance = float(np.hypot(dx, dy))
        if distance <= 1e-9:
            return s
        speed = min(float(fleet.speed[i]), self._people_cap(), distance / self.physics_dt_s)
        return replace(s, velocity_m_s=(speed * float(dx) / distance, speed * float(dy) / distance, 0.0))

    def _energy_factor(self) -> np.ndarray | None:
        if not self.hazards:
            return None
        x, y = self.fleet.xy[0]
        factor = 1.0
        for h in self.hazards:
            if (x - h.x_m) ** 2 + (y - h.y_m) ** 2 <= h.radius_m ** 2:
                factor = max(factor, h.energy_factor)
        return np.array([factor] + [1.0] * (2 * self.ghosts))

    def advance_to(self, t_s: float | None = None) -> None:
        """Step the model up to mission time ``t_s`` (default: the clock's now), in physics steps."""
        target_s = self.clock.now_s() if t_s is None else t_s
        moving_ghosts = self.ghosts and self._ghost_v.any()
        while self.fleet.now_s + self.physics_dt_s <= target_s + 1e-9:
            if moving_ghosts:
                self._place_ghosts(self.fleet.now_s)
            commanded = float(self.fleet.speed[0])
            cap = self._people_cap()
            if cap < commanded:
                self.fleet.speed[0] = cap
            self.fleet.step(self.physics_dt_s, self._energy_factor())
            self.fleet.speed[0] = commanded  # the brain's command stands; only this step was slowed


class KinematicUGV(KinematicBody):
    """One ground robot (a carrier or a supplier) on the kinematic model."""

    def __init__(self, robot_id: str, kind: RobotKind, x_m: float, y_m: float, energy_per_m: float,
                 clock: Clock, physics_dt_s: float = 0.25) -> None:
        if kind not in (RobotKind.CARRIER, RobotKind.SUPPLIER):
            raise ValueError(f"a UGV is a carrier or a supplier, not a {kind.value}")
        super().__init__(robot_id, kind, x_m, y_m, energy_per_m, clock, physics_dt_s)
