"""A kinematic fleet: every ground carrier, supplier and (kinematic) observer of a trial, stepped as one batch.

Positions, goals, speeds and batteries live in numpy arrays, so one step of a thousand robots costs a few
array operations instead of a thousand Python calls (crazyswarm2's lesson). Each robot is also seen through
:class:`FleetBody`, a view that satisfies the :class:`hrt.body.Body` port, so the brain drives a fleet robot
exactly as it would drive a UGV process or a UAV behind MAVLink.

The motion model is first order: a moving robot heads straight for its goal at its commanded speed and stops
on it. The energy model is the paper's (Section V): each *moving step* costs a fixed share of a full battery
that depends on the robot's kind (0.045 % for a carrier, 0.015 % for an observer). A moving step is a fixed
distance, ``step_m`` (one unit of the authors' Unity scene, read as 0.1 m); see ``docs/simulation.md`` for
why distance and not time. Holding, charging and being busy cost nothing (the paper counts no idle or
communication energy).

Safety reflex: a move that would bring two robots closer than ``safety_distance_m`` at any moment of the step
is not made; the robot with the right of way (least energy, ties by index -- the authors' rule) keeps its
move, and the other first tries to steer around (its step turned up to 135 degrees either way) before it
stops. So two robots are never closer than the safety distance once they start apart, even between steps.
"""

from __future__ import annotations

import math
from typing import Annotated

import msgspec
import numpy as np

from hrt.body import BodyMode, BodyState
from hrt.capabilities import RobotKind

# Finite only: the upper bound refuses inf, and the comparisons refuse nan.
Positive = Annotated[float, msgspec.Meta(gt=0, le=1e12)]
NonNegative = Annotated[float, msgspec.Meta(ge=0, le=1e12)]

# Up to this many robots, a step, a pair search and the closest distance run on Python floats: numpy's cost
# per call is then most of the work (a step of the paper's six robots took 130 us in numpy, most of it in
# calls on arrays of six). The same formulas, in the same order: the same floats (tests/test_speed_identity.py).
SMALL_FLEET = 16
# Up to this many pairs, a pass of the safety reflex (KinematicFleet._refuse_unsafe) runs on Python floats.
FEW_PAIRS = 48

MODE_CODES = {mode: code for code, mode in enumerate(BodyMode)}
MODES = list(BodyMode)
IDLE, MOVING, HOLDING, CHARGING, STOPPED, FAULT = (MODE_CODES[m] for m in BodyMode)


class KindSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The parameters of one robot kind, the same in every scenario that uses it."""

    speed_m_s: Positive  # speed when working alone or in a team of its own kind
    sensing_range_m: Positive
    capacity: Annotated[int, msgspec.Meta(ge=0)]  # victims carried per round
    resources: Annotated[int, msgspec.Meta(ge=0)] = 0  # resource units per round (suppliers)
    energy_per_step_percent: Positive = 0.045  # share of a full battery per moving step
    cooperative_speed_factor: Positive = 1.0  # speed multiplier in a cooperating heterogeneous team
    com_range_m: Positive = 50.0
    max_yield_ticks: Annotated[int, msgspec.Meta(ge=0)] = 3  # decision ticks it gives way before it insists


class KinematicFleet:
    """All kinematic robots of a trial, as arrays indexed by robot number."""

    def __init__(
        self,
        robot_ids: list[str],
        kinds: list[RobotKind],
        xy: np.ndarray,
        energy_per_m: np.ndarray,
        safety_distance_m: float,
        rng: np.random.Generator,
        obstacle_rate_per_m: np.ndarray | None = None,
        obstacle_time_s: float = 0.0,
        obstacle_energy: float = 0.0,
    ) -> None:
        n = len(robot_ids)
        self.robot_ids = list(robot_ids)
        self.kinds = list(kinds)
        self.xy = np.array(xy, dtype=float).reshape(n, 2)
        self.goal = self.xy.copy()
        self.speed = np.zeros(n)
        self.velocity = np.zeros((n, 2))
        self.mode = np.full(n, IDLE, dtype=np.int8)
        self.energy = np.ones(n)  # fraction of a full battery
        self.energy_used = np.zeros(n)  # fractions of a full battery, summed over the trial
        self.energy_per_m = np.asarray(energy_per_m, dtype=float)
        self.distance_m = np.zeros(n)
        self.busy_until_s = np.zeros(n)  # picking up, dropping off, tackling an obstacle
        self.charge_until_s = np.zeros(n)
        self.safety_distance_m = float(safety_distance_m)
        self.rng = rng
        self.obstacle_rate_per_m = np.zeros(n) if obstacle_rate_per_m is None else np.asarray(obstacle_rate_per_m)
        self.obstacle_time_s = float(obstacle_time_s)
        self.obstacle_energy = float(obstacle_energy)
        self.encounters = np.zeros(n, dtype=int)
        self.blocked_moves = 0  # moves the safety reflex refused
        self.now_s = 0.0

    def __len__(self) -> int:
        return len(self.robot_ids)

    # -- commands (through FleetBody) ----------------------------------------------------------------------

    # The commands and accessors below run several times per robot per decision: they read single elements
    # with .item() (a Python number) rather than indexing (a numpy scalar, several times slower to compare).

    def goto(self, i: int, x_m: float, y_m: float, speed_m_s: float) -> None:
        if self.mode.item(i) in (STOPPED, FAULT, CHARGING):
            return
        self.goal[i, 0] = x_m
        self.goal[i, 1] = y_m
        self.speed[i] = max(0.0, speed_m_s)
        self.mode[i] = MOVING

    def hold(self, i: int) -> None:
        if self.mode.item(i) in (STOPPED, FAULT, CHARGING):
            return
        self.goal[i] = self.xy[i]
        self.mode[i] = HOLDING

    def stop(self, i: int) -> None:
        self.goal[i] = self.xy[i]
        self.mode[i] = STOPPED

    def release(self, i: int) -> None:
        if self.mode.item(i) == STOPPED:
            self.mode[i] = HOLDING

    def busy(self, i: int, duration_s: float) -> None:
        """Stay in place for ``duration_s`` (handling a victim); the body reports HOLDING meanwhile."""
        self.hold(i)
        self.busy_until_s[i] = max(self.busy_until_s.item(i), self.now_s + duration_s)

    def is_busy(self, i: int) -> bool:
        """A busy period, an obstacle being tackled or a charge keeps robot ``i`` in place."""
        return self.now_s < self.busy_until_s.item(i) or self.mode.item(i) == CHARGING

    def charge(self, i: int, duration_s: float) -> None:
        """Charge in place for ``duration_s``, then full and HOLDING. A latched stop or a fault wins."""
        if self.mode.item(i) in (STOPPED, FAULT):
            return
        self.goal[i] = self.xy[i]
        self.mode[i] = CHARGING
        self.charge_until_s[i] = self.now_s + duration_s

    # -- physics -------------------------------------------------------------------------------------------

    def movers(self) -> tuple[np.ndarray, np.ndarray]:
        """The robots under way now (moving, not busy, not at their goal) and their unit headings, (M, 2).

        Up to ``SMALL_FLEET`` robots, on Python floats: the same division of the same floats, the distance by
        the C library's hypot (as ``np.hypot``)."""
        if len(self) <= SMALL_FLEET:
            now_s, found, heading = self.now_s, [], []
            for i, (mode, busy_until_s, (gx, gy), (x, y)) in enumerate(zip(
                    self.mode.tolist(), self.busy_until_s.tolist(), self.goal.tolist(), self.xy.tolist())):
                if mode == MOVING and now_s >= busy_until_s:
                    dx, dy = gx - x, gy - y
                    dist = abs(complex(dx, dy))
                    if dist > 0:
                        found.append(i)
                        heading.append((dx / dist, dy / dist))
            return np.array(found, dtype=np.intp), np.array(heading, dtype=float).reshape(-1, 2)
        moving = (self.mode == MOVING) & (self.now_s >= self.busy_until_s)
        delta = self.goal - self.xy
        dist = np.hypot(delta[:, 0], delta[:, 1])
        movers = np.flatnonzero(moving & (dist > 0))
        return movers, delta[movers] / dist[movers][:, None]

    def step(self, dt_s: float, energy_factor: np.ndarray | None = None) -> None:
        """Advance every robot by ``dt_s``."""
        if len(self) <= SMALL_FLEET:
            self._step_small(dt_s, energy_factor)
            return
        start_s = self.now_s
        self.now_s += dt_s
        mode = self.mode
        charging = mode == CHARGING
        if charging.any():
            done = charging & (self.now_s >= self.charge_until_s - 1e-9)
            self.energy[done] = 1.0
            mode[done] = HOLDING
        self.velocity.fill(0.0)
        moving = np.flatnonzero((mode == MOVING) & (start_s >= self.busy_until_s - 1e-9) & (self.energy > 0))
        if not len(moving):
            return
        xy = self.xy[moving]
        delta = self.goal[moving] - xy
        dist = np.sqrt(delta[:, 0] * delta[:, 0] + delta[:, 1] * delta[:, 1])
        epm = self.energy_per_m[moving]
        energy = self.energy[moving]
        # no further than the commanded speed, the goal, or the battery allow
        step_len = np.minimum(np.minimum(self.speed[moving] * dt_s, dist), np.where(epm > 0, energy / np.where(epm > 0, epm, 1.0), np.inf))
        scale = np.where(dist > 0, step_len / np.where(dist > 0, dist, 1.0), 0.0)
        proposed = self.xy.copy()
        proposed[moving] = xy + delta * scale[:, None]
        if self.safety_distance_m > 0 and len(self) > 1:
            proposed = self._safety_filter(proposed, moving)
        step_xy = proposed[moving] - xy
        moved = np.sqrt(step_xy[:, 0] * step_xy[:, 0] + step_xy[:, 1] * step_xy[:, 1])
        cost = moved * epm
        if energy_factor is not None:
            cost = cost * energy_factor[moving]
        if self.obstacle_time_s > 0 or self.obstacle_energy > 0:
            hits = self.rng.poisson(self.obstacle_rate_per_m[moving] * moved)
            if hits.any():
                self.encounters[moving] += hits
                hit = moving[hits > 0]
                self.busy_until_s[hit] = self.now_s + hits[hits > 0] * self.obstacle_time_s
                cost = cost + hits * self.obstacle_energy
        cost = np.minimum(cost, energy)
        self.energy[moving] = energy - cost
        self.energy_used[moving] += cost
        self.distance_m[moving] += moved
        self.velocity[moving] = step_xy / dt_s
        self.xy = proposed
        left = self.goal[moving] - proposed[moving]
        arrived = moving[(np.abs(left[:, 0]) <= 1e-9) & (np.abs(left[:, 1]) <= 1e-9)]
        mode[arrived] = HOLDING

    def _step_small(self, dt_s: float, energy_factor: np.ndarray | None) -> None:
        """:meth:`step` for a few robots, on Python floats, to the bit (the safety reflex, when two robots are
        close enough to need it, is :meth:`_safety_filter_small`)."""
        start_s = self.now_s
        self.now_s += dt_s
        now_s = self.now_s
        n = len(self)
        mode = self.mode
        modes = mode.tolist()
        if CHARGING in modes:
            until = self.charge_until_s.tolist()
            for i in range(n):
                if modes[i] == CHARGING and now_s >= until[i] - 1e-9:
                    self.energy[i] = 1.0
                    mode[i] = modes[i] = HOLDING
        self.velocity.fill(0.0)
        busy, energy = self.busy_until_s.tolist(), self.energy.tolist()
        moving = [i for i in range(n) if modes[i] == MOVING and start_s >= busy[i] - 1e-9 and energy[i] > 0]
        if not moving:
            return
        xy, goal, speed, epm = self.xy.tolist(), self.goal.tolist(), self.speed.tolist(), self.energy_per_m.tolist()
        proposed = list(xy)  # its rows are replaced, never changed in place
        step_m = [0.0] * n
        steps = []  # (sx, sy) of each mover's proposed step
        for i in moving:
            x, y = xy[i]
            dx, dy = goal[i][0] - x, goal[i][1] - y
            dist = math.sqrt(dx * dx + dy * dy)
            # no further than the commanded speed, the goal, or the battery allow
            # (as min(min(a, b), c), which keeps the earlier of equal values)
            step_len = speed[i] * dt_s
            if dist < step_len:
                step_len = dist
            if epm[i] > 0:
                reach = energy[i] / epm[i]
                if reach < step_len:
                    step_len = reach
            scale = step_len / dist if dist > 0 else 0.0
            px, py = x + dx * scale, y + dy * scale
            proposed[i] = [px, py]
            sx, sy = px - x, py - y
            steps.append((sx, sy))
            step_m[i] = math.sqrt(sx * sx + sy * sy)
        factor = None if energy_factor is None else energy_factor.tolist()
        obstacles = self.obstacle_time_s > 0 or self.obstacle_energy > 0
        if self.safety_distance_m > 0 and n > 1 and self._may_meet(xy, step_m):
            proposed = self._safety_filter_small(xy, proposed, step_m)
            steps = []
            for i in moving:
                steps.append((proposed[i][0] - xy[i][0], proposed[i][1] - xy[i][1]))
            moved_m = [math.sqrt(sx * sx + sy * sy) for sx, sy in steps]
        else:  # every move stands as proposed: the steps and their lengths are those just computed
            moved_m = [step_m[i] for i in moving]
        if factor is None:
            costs = [moved * epm[i] for i, moved in zip(moving, moved_m)]
        else:
            costs = [moved * epm[i] * factor[i] for i, moved in zip(moving, moved_m)]
        if obstacles:
            rates = self.obstacle_rate_per_m.tolist()
            hits = self.rng.poisson(np.array([rates[i] * m for i, m in zip(moving, moved_m)])).tolist()
            if any(hits):
                for k, (i, h) in enumerate(zip(moving, hits)):
                    if h:
                        self.encounters[i] += h
                        self.busy_until_s[i] = now_s + h * self.obstacle_time_s
                    costs[k] = costs[k] + h * self.obstacle_energy
        energy_used, distance, velocity = self.energy_used, self.distance_m, self.velocity
        battery = self.energy
        for i, moved, cost, (sx, sy) in zip(moving, moved_m, costs, steps):
            e = energy[i]
            cost = min(cost, e)
            battery[i] = e - cost
            energy_used[i] += cost
            distance[i] += moved
            velocity[i, 0] = sx / dt_s
            velocity[i, 1] = sy / dt_s
            px, py = proposed[i]
            gx, gy = goal[i]
            if abs(gx - px) <= 1e-9 and abs(gy - py) <= 1e-9:
                mode[i] = HOLDING
        self.xy = np.array(proposed)

    def _may_meet(self, xy: list[list[float]], step_m: list[float]) -> bool:
        """Whether any pair of robots passes the first cuts of :meth:`_safety_filter` (within its search radius,
        and within reach of the safety distance with the steps they propose): if none does, it changes nothing."""
        radius = self.safety_distance_m + 2.0 * max(step_m) + 1e-9
        r2, limit = radius * radius, self.safety_distance_m + 1e-6
        n = len(xy)
        for i in range(n - 1):
            xi, yi = xy[i]
            si = step_m[i]
            for j in range(i + 1, n):
                dx, dy = xi - xy[j][0], yi - xy[j][1]
                d2 = dx * dx + dy * dy
                if d2 < r2:
                    reach = si + step_m[j]
                    if reach > 0 and math.sqrt(d2) - reach < limit:
                        return True
        return False

    def _safety_filter_small(self, xy: list[list[float]], proposed: list[list[float]],
                             step_m: list[float]) -> list[list[float]]:
        """:meth:`_safety_filter` for a few robots, on Python floats, to the bit: the same pairs, the same
        formulas in the same order, the same passes (each pass judges every pair on the moves as they stood at
        its start). ``xy``: the positions now; ``proposed``: the moves (not changed); ``step_m``: each robot's
        proposed step length (0 for one that does not move). Returns the moves it lets stand."""
        sd = self.safety_distance_m
        pairs = close_pairs_small(xy, sd + 2.0 * max(step_m) + 1e-9)
        limit = sd + 1e-6
        kept = []
        for a, b in pairs:
            reach = step_m[a] + step_m[b]
            dx, dy = xy[a][0] - xy[b][0], xy[a][1] - xy[b][1]
            if reach > 0 and math.sqrt(dx * dx + dy * dy) - reach < limit:
                kept.append((a, b))
        if not kept:
            return proposed
        result = [list(p) for p in proposed]
        energy = self.energy.tolist()
        refused = self._refuse_unsafe_small(xy, energy, result, kept, None)
        if not refused:
            return result
        wanted = {i: (proposed[i][0] - xy[i][0], proposed[i][1] - xy[i][1]) for i in refused}
        kept = [(a, b) for a, b in kept if a in wanted or b in wanted]  # the tries below only look at these
        still = refused
        for c, s_ in _TURNS:
            if not still:
                break
            trial = [list(p) for p in result]
            for i in still:
                tx, ty = wanted[i]
                trial[i] = [xy[i][0] + (c * tx - s_ * ty), xy[i][1] + (s_ * tx + c * ty)]
            back = self._refuse_unsafe_small(xy, energy, trial, kept, set(still))
            for i in still:
                if i not in back:
                    result[i] = trial[i]
            still = back
        self.blocked_moves += len(still)
        return result

    def _refuse_unsafe_small(self, xy: list[list[float]], energy: list[float], result: list[list[float]],
                             pairs: list[tuple[int, int]], only: set[int] | None) -> list[int]:
        """:meth:`_refuse_unsafe` on Python floats: reverts in ``result`` in place, returns the sorted indices
        reverted."""
        if only is not None:
            pairs = [(a, b) for a, b in pairs if a in only or b in only]
        sd = self.safety_distance_m
        judged = []  # (a, b, d0x, d0y, limit) per pair
        for a, b in pairs:
            d0x, d0y = xy[a][0] - xy[b][0], xy[a][1] - xy[b][1]
            judged.append((a, b, d0x, d0y, min(math.sqrt(d0x * d0x + d0y * d0y), sd) - 1e-9))
        looked = judged
        reverted: set[int] = set()
        for _ in range(len(xy)):  # each pass reverts at least one robot, so this ends
            revert = set()
            for a, b, d0x, d0y, plimit in looked:
                ra, rb, pa, pb = result[a], result[b], xy[a], xy[b]
                dx = (ra[0] - pa[0]) - (rb[0] - pb[0])
                dy = (ra[1] - pa[1]) - (rb[1] - pb[1])
                dd2 = dx * dx + dy * dy
                if not dd2 > 0:
                    continue
                t = -(d0x * dx + d0y * dy) / dd2
                t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
                cx, cy = d0x + dx * t, d0y + dy * t  # closest approach during the step
                if not math.sqrt(cx * cx + cy * cy) < plimit:
                    continue
                ea, eb = energy[a], energy[b]
                if ea < eb or (ea == eb and a < b):
                    loser, winner = b, a
                else:
                    loser, winner = a, b
                rl, pl = result[loser], xy[loser]
                r = loser if (rl[0] != pl[0] or rl[1] != pl[1]) else winner
                if only is not None and r not in only:
                    # a robot whose move is already accepted keeps it; the one still being tried gives way
                    r = winner if r == loser else loser
                revert.add(r)
            if not revert:
                break
            for i in revert:
                result[i] = list(xy[i])
            reverted |= revert
            # only the pairs of a robot just reverted need looking at again
            looked = [p for p in judged if p[0] in revert or p[1] in revert]
        return sorted(reverted)

    def _safety_filter(self, proposed: np.ndarray, moving: np.ndarray) -> np.ndarray:
        """Refuse the moves that would bring two robots inside the safety distance (and closer than they were).

        The robot without the right of way gives up its move first; a refused robot then tries to steer
        around (its step turned by 45, 90 and 135 degrees either side) before it stops for this step.
        ``moving``: indices of the robots that propose a move.
        """
        n = len(self)
        step = proposed[moving] - self.xy[moving]
        step_m = np.zeros(n)
        step_m[moving] = np.sqrt(step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1])
        # every pair that could meet during this step: within reach of each other, at least one moving
        pairs = close_pairs(self.xy, self.safety_distance_m + 2.0 * float(step_m.max(initial=0.0)) + 1e-9)
        if len(pairs) == 0:
            return proposed
        a, b = pairs[:, 0], pairs[:, 1]
        # Keep only the pairs that can come inside the safety distance with the steps they propose (which
        # drops the pairs where neither moves): every try below moves a robot at most its proposed step
        # (turned steps are as long), so a pair further apart than both steps and the safety distance can
        # never be refused (a margin covers rounding). Most pairs of a crowd are parked neighbours.
        apart = self.xy[a] - self.xy[b]
        apart_m = np.sqrt(apart[:, 0] * apart[:, 0] + apart[:, 1] * apart[:, 1])
        reach_m = step_m[a] + step_m[b]
        pairs = pairs[(reach_m > 0) & (apart_m - reach_m < self.safety_distance_m + 1e-6)]
        if len(pairs) == 0:
            return proposed
        result = proposed.copy()
        refused = self._refuse_unsafe(result, pairs)
        if not refused.size:
            return result
        wanted = proposed[refused] - self.xy[refused]
        still = refused
        tried = np.zeros(n, dtype=bool)
        tried[refused] = True
        pairs = pairs[tried[pairs[:, 0]] | tried[pairs[:, 1]]]  # the tries below only look at these
        for angle in (np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, 3 * np.pi / 4, -3 * np.pi / 4):
            if not still.size:
                break
            c, s_ = np.cos(angle), np.sin(angle)
            turn = wanted[np.searchsorted(refused, still)]
            turned = np.column_stack([c * turn[:, 0] - s_ * turn[:, 1], s_ * turn[:, 0] + c * turn[:, 1]])
            trial = result.copy()
            trial[still] = self.xy[still] + turned
            back = self._refuse_unsafe(trial, pairs, only=still)
            refused_again = np.zeros(n, dtype=bool)
            refused_again[back] = True
            accepted = still[~refused_again[still]]
            result[accepted] = trial[accepted]
            still = back
        self.blocked_moves += len(still)
        return result

    def _refuse_unsafe(self, result: np.ndarray, pairs: np.ndarray, only: np.ndarray | None = None) -> np.ndarray:
        """Revert unsafe moves in ``result`` in place; return the sorted indices reverted.

        A move is unsafe when, during the step (both robots moving in straight lines), two robots pass
        closer than the safety distance and closer than they were: checking the whole sweep, not only the
        end points, means two robots can never pass through each other between two steps. ``pairs`` are the
        candidate pairs. With ``only``, only those robots may be reverted (the others' moves are accepted).
        """
        n, xy, energy = len(self), self.xy, self.energy
        a, b = pairs[:, 0], pairs[:, 1]
        if only is not None:  # pairs without a robot being tried were settled already
            tried = np.zeros(n, dtype=bool)
            tried[only] = True
            keep = tried[a] | tried[b]
            a, b = a[keep], b[keep]
        # by columns: the same differences as of the rows, gathered faster; a robot's step is result - xy, the
        # same floats as the differences of the rows, and exactly 0 once reverted
        x, y = xy[:, 0], xy[:, 1]
        sx, sy = result[:, 0] - x, result[:, 1] - y
        d0x, d0y = x.take(a) - x.take(b), y.take(a) - y.take(b)
        # closer than they are now, and than the safety distance
        limit = np.minimum(np.sqrt(d0x * d0x + d0y * d0y), self.safety_distance_m) - 1e-9
        pa, pb, p0x, p0y, plimit = a, b, d0x, d0y, limit  # the pairs this pass looks at
        reverted = np.zeros(n, dtype=bool)
        # robots whose move in ``result`` is none (or reverted): a pair of two such robots can never be worse
        # (its relative step is zero), and a robot at rest stays so, so such pairs are not looked at again
        rest = (sx == 0) & (sy == 0)
        first = pair_of = None  # the pairs of each robot, once a second pass is needed
        for _ in range(n):  # each pass reverts at least one robot, so this ends
            if len(pa) <= FEW_PAIRS:
                revert = self._pass_few(result, pa, pb, p0x, p0y, plimit, None if only is None else tried)
                if revert is None:
                    break
            else:
                dx = sx.take(pa) - sx.take(pb)
                dy = sy.take(pa) - sy.take(pb)
                dd2 = dx * dx + dy * dy
                t = np.clip(-(p0x * dx + p0y * dy) / np.where(dd2 > 0, dd2, 1.0), 0.0, 1.0)
                cx, cy = p0x + dx * t, p0y + dy * t  # closest approach during the step
                worse = (np.sqrt(cx * cx + cy * cy) < plimit) & (dd2 > 0)
                if not worse.any():
                    break
                wa, wb = pa[worse], pb[worse]
                ea, eb = energy.take(wa), energy.take(wb)
                a_first = (ea < eb) | ((ea == eb) & (wa < wb))
                loser = np.where(a_first, wb, wa)
                winner = np.where(a_first, wa, wb)
                revert = np.where(rest.take(loser), winner, loser)  # the loser gives way, if it still moves
                if only is not None:
                    # a robot whose move is already accepted keeps it; the one still being tried gives way
                    keep = tried[revert]
                    other = np.where(revert == loser, winner, loser)
                    revert = np.where(keep, revert, other)
            just = np.zeros(n, dtype=bool)
            just[revert] = True
            revert = np.flatnonzero(just)
            result[revert] = xy[revert]
            sx[revert] = 0.0
            sy[revert] = 0.0
            reverted |= just
            rest |= just
            # Every pair found worse lost a move; a pair that was not worse and kept both moves is still not
            # worse. So only the pairs of a robot just reverted need looking at again (a pair of two reverted
            # robots comes twice, which changes nothing: a pass reverts a set).
            if first is None:  # each robot's pairs (in any order), to find those of the robots just reverted
                ends = np.concatenate([a, b])
                pair_of = np.argsort(ends)
                first = np.searchsorted(ends[pair_of], np.arange(n + 1))
                pair_of %= len(a)
            lo, counts = first[revert], first[revert + 1] - first[revert]
            upto = np.cumsum(counts)
            again = pair_of[np.arange(upto[-1]) + np.repeat(lo - (upto - counts), counts)]
            again = again[~(rest.take(a.take(again)) & rest.take(b.take(again)))]
            pa, pb, p0x, p0y, plimit = a[again], b[again], d0x[again], d0y[again], limit[again]
        return np.flatnonzero(reverted)

    def _pass_few(self, result: np.ndarray, pa: np.ndarray, pb: np.ndarray, p0x: np.ndarray, p0y: np.ndarray,
                  plimit: np.ndarray, tried: np.ndarray | None) -> list[int] | None:
        """One pass of :meth:`_refuse_unsafe` over a few pairs, on Python floats: the robots it reverts (None
        when no pair is worse). The same formulas in the same order as the array pass, so the same floats and
        the same robots (numpy's cost per call was most of a pass over a handful of pairs, and a crowd at the
        berths takes dozens of passes)."""
        ia, ib = pa.tolist(), pb.tolist()
        ra, rb, xa, xb = result[pa].tolist(), result[pb].tolist(), self.xy[pa].tolist(), self.xy[pb].tolist()
        ea, eb = self.energy[pa].tolist(), self.energy[pb].tolist()
        revert = []
        for k, (p0x, p0y, lim) in enumerate(zip(p0x.tolist(), p0y.tolist(), plimit.tolist())):
            (rax, ray), (rbx, rby), (xax, xay), (xbx, xby) = ra[k], rb[k], xa[k], xb[k]
            dx = (rax - xax) - (rbx - xbx)
            dy = (ray - xay) - (rby - xby)
            dd2 = dx * dx + dy * dy
            if not dd2 > 0:
                continue
            t = min(max(-(p0x * dx + p0y * dy) / dd2, 0.0), 1.0)
            cx, cy = p0x + dx * t, p0y + dy * t
            if not math.sqrt(cx * cx + cy * cy) < lim:
                continue
            i, j = ia[k], ib[k]
            if ea[k] < eb[k] or (ea[k] == eb[k] and i < j):  # i goes first
                loser, winner, loser_moved = j, i, rbx != xbx or rby != xby
            else:
                loser, winner, loser_moved = i, j, rax != xax or ray != xay
            r = loser if loser_moved else winner
            if tried is not None and not tried[r]:
                r = winner if r == loser else loser
            revert.append(r)
        return revert or None

    # -- views ---------------------------------------------------------------------------------------------

    def state(self, i: int) -> BodyState:
        return BodyState(
            robot_id=self.robot_ids[i],
            stamp_s=self.now_s,
            position_m=(float(self.xy[i, 0]), float(self.xy[i, 1]), 0.0),
            velocity_m_s=(float(self.velocity[i, 0]), float(self.velocity[i, 1]), 0.0),
            energy_fraction=float(self.energy[i]),
            mode=MODES[self.mode[i]],
        )

    def body(self, i: int) -> "FleetBody":
        return FleetBody(self, i)


class FleetBody:
    """One robot of a :class:`KinematicFleet`, seen through the Body port."""

    __slots__ = ("fleet", "index", "robot_id")

    def __init__(self, fleet: KinematicFleet, index: int) -> None:
        self.fleet = fleet
        self.index = index
        self.robot_id = fleet.robot_ids[index]

    def state(self) -> BodyState:
        return self.fleet.state(self.index)

    def goto(self, x_m: float, y_m: float, speed_m_s: float, alt_m: float | None = None) -> None:
        self.fleet.goto(self.index, x_m, y_m, speed_m_s)

    def hold(self) -> None:
        self.fleet.hold(self.index)

    def stop(self) -> None:
        self.fleet.stop(self.index)

    def release(self) -> None:
        self.fleet.release(self.index)

    # Cheap accessors the brain uses every tick (a BodyState per tick per robot would cost more than the tree).
    @property
    def xy(self) -> np.ndarray:
        return self.fleet.xy[self.index]

    @property
    def energy_fraction(self) -> float:
        return self.fleet.energy.item(self.index)

    @property
    def mode(self) -> BodyMode:
        return MODES[self.fleet.mode.item(self.index)]

    def busy(self, duration_s: float) -> None:
        self.fleet.busy(self.index, duration_s)

    def is_busy(self) -> bool:
        return self.fleet.is_busy(self.index)

    def charge(self, duration_s: float) -> None:
        self.fleet.charge(self.index, duration_s)


_UPPER_PAIRS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _upper_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    if n not in _UPPER_PAIRS:
        _UPPER_PAIRS[n] = np.triu_indices(n, k=1)
    return _UPPER_PAIRS[n]


def min_separation_m(xy: np.ndarray) -> float:
    """The smallest distance between two of the points (inf for fewer than two)."""
    n = len(xy)
    if n < 2:
        return float("inf")
    if n <= SMALL_FLEET:
        p = xy.tolist()
        best = math.inf
        for k in range(n - 1):
            xi, yi = p[k]
            for xj, yj in p[k + 1:]:
                d2 = (xi - xj) * (xi - xj) + (yi - yj) * (yi - yj)
                if d2 < best:
                    best = d2
        return math.sqrt(best)
    if n <= 64:
        i, j = _upper_pairs(n)
        d = xy[i] - xy[j]
        return float(np.sqrt((d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).min()))
    spacing = max(1e-6, float(np.ptp(xy, axis=0).max()) / np.sqrt(n))
    pairs = close_pairs(xy, spacing)
    while len(pairs) == 0:
        spacing *= 2
        pairs = close_pairs(xy, spacing)
    return float(np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T).min())


# the steering tries of the safety reflex: (cos, sin) of 45, -45, 90, -90, 135, -135 degrees, as numpy gives them
_TURNS = [(float(np.cos(a)), float(np.sin(a)))
          for a in (np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, 3 * np.pi / 4, -3 * np.pi / 4)]


def close_pairs_small(p: list[list[float]], radius_m: float) -> list[tuple[int, int]]:
    """:func:`close_pairs` of a few points given as Python floats: the same pairs, in the same order."""
    r2 = radius_m * radius_m
    return [(k, k + 1 + m) for k, (xi, yi) in enumerate(p) for m, (xj, yj) in enumerate(p[k + 1:])
            if (xi - xj) * (xi - xj) + (yi - yj) * (yi - yj) < r2]


def close_pairs(xy: np.ndarray, radius_m: float) -> np.ndarray:
    """Index pairs (i < j) of points closer than ``radius_m``, as an (M, 2) array.

    Brute force for small fleets; scipy's k-d tree for large ones, so that a thousand robots cost about as
    much as their neighbourhoods, not a million distances. The order of the pairs is the search's own (the
    same for the same points); every user here treats them as a set.
    """
    n = len(xy)
    if n < 2:
        return np.empty((0, 2), dtype=int)
    if n <= SMALL_FLEET:
        return np.array(close_pairs_small(xy.tolist(), radius_m), dtype=int).reshape(-1, 2)
    if n <= 64:
        i, j = _upper_pairs(n)
        d = xy[i] - xy[j]
        d2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
        keep = d2 < radius_m * radius_m
        return np.column_stack([i[keep], j[keep]])
    from scipy.spatial import cKDTree  # here, not at the top: importing it costs a small run 0.3 s

    pairs = cKDTree(xy).query_pairs(_tree_radius(radius_m), output_type="ndarray")
    return _exactly_within(pairs, xy, xy, radius_m)


def neighbours(a_xy: np.ndarray, b_xy: np.ndarray, radius_m: float) -> np.ndarray:
    """Pairs (i, j) with point ``a_xy[i]`` closer than ``radius_m`` to ``b_xy[j]``, sorted by (i, j)."""
    if len(a_xy) == 0 or len(b_xy) == 0:
        return np.empty((0, 2), dtype=int)
    from scipy.spatial import cKDTree  # here, not at the top: importing it costs a small run 0.3 s

    radius_m = max(float(radius_m), 1e-9)
    found = cKDTree(a_xy).sparse_distance_matrix(cKDTree(b_xy), _tree_radius(radius_m), output_type="ndarray")
    pairs = _exactly_within(np.column_stack([found["i"], found["j"]]), a_xy, b_xy, radius_m)
    return pairs[np.argsort(pairs[:, 0] * len(b_xy) + pairs[:, 1])]


def _tree_radius(radius_m: float) -> float:
    # the tree measures distances its own way: ask a little wider, then keep exactly what d2 < r^2 keeps
    return float(radius_m) * (1.0 + 1e-9) + 1e-12


def _exactly_within(pairs: np.ndarray, a_xy: np.ndarray, b_xy: np.ndarray, radius_m: float) -> np.ndarray:
    """The candidate ``pairs`` whose points are closer than ``radius_m`` by one fixed formula."""
    pairs = pairs.reshape(-1, 2).astype(np.intp, copy=False)
    i, j = pairs[:, 0], pairs[:, 1]
    # by columns (the same differences as of the rows, gathered faster)
    dx = a_xy[:, 0].take(i) - b_xy[:, 0].take(j)
    dy = a_xy[:, 1].take(i) - b_xy[:, 1].take(j)
    keep = dx * dx + dy * dy < radius_m * radius_m
    return pairs[keep]
