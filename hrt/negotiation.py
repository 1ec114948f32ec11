"""Negotiation and agreement between robots: who goes first through the same space, who takes which victim.

Two mechanisms, both carried over the Bus port so that the lockstep experiment and a live mission on Zenoh
use the same messages:

* **Collision yielding.** The :class:`CollisionMonitor` finds groups of robots that would pass closer than
  a conflict distance within a short horizon, and publishes each group on ``team/conflicts`` with every member's energy. Each member then
  applies the same rule, :func:`right_of_way` (the robot with the least energy goes first, ties by id, as in
  the authors' scene), so all agree without a second round of messages; the others give way.
* **Task auction.** Victims are announced on ``team/<team>/victims``; a robot that wants a task publishes a
  :class:`Bid` on ``team/<team>/bid`` (its best few victims with the expected time each would take it); the
  team's :class:`TaskMarket` awards each victim to at most one robot and each robot at most one victim per
  round (lowest expected time first, ties by robot id), publishes the result on ``team/<team>/awards``, and
  keeps a victim owned until its winner releases it on ``team/<team>/release`` (given back, it can be awarded
again; served, never). No victim is awarded to two robots. A carrier that knows the map may bid with a
  *round plan* for each victim (the rest of the load it means to collect around it): winning the first victim
  reserves the rest of its plan for it, so no teammate is sent into the round it has planned; a
  :class:`Release` with ``round_over`` gives the reservations back.
"""

from __future__ import annotations

import math

import numpy as np

from hrt import keys
from hrt.bus import Bus
from hrt.messages import Awards, Bid, ConflictGroup, Conflicts, Release

__all__ = ["Awards", "Bid", "CollisionMonitor", "ConflictGroup", "Release", "TaskMarket", "right_of_way"]


def conflict_group_valid(group: ConflictGroup) -> bool:
    """Its lists line up (one energy, position and heading per member): what the brain may index."""
    n = len(group.members)
    return n > 0 and len(group.energy) == len(group.xy) == len(group.heading) == n and (
        not group.first or group.first in group.members)


def awards_valid(awards: Awards, victim_count: int) -> bool:
    """Every victim it names is one of the mission's (0 .. victim_count - 1)."""
    ids = [v for v in awards.won.values() if v is not None]
    ids += [v for owned in awards.owned.values() for v in owned]
    ids += [v for plan in awards.reserved.values() for v in plan]
    return all(0 <= v < victim_count for v in ids) and set(awards.owned) <= {"carry", "supply"}


def right_of_way(members: tuple[str, ...] | list[str], energy: tuple[float, ...] | list[float]) -> str:
    """Who goes first in a conflict: least energy, ties broken by the smaller id (the authors' rule)."""
    if not members:
        raise ValueError("a conflict needs at least one member")
    return min(zip(energy, members))[1]


CONFLICTS_KEY = keys.CONFLICTS
FEW_PAIRS = 32  # up to this many candidate pairs, the monitor measures them on Python floats (numpy's per-call
# cost was most of the work for the paper's six robots)


def _components(a: np.ndarray, b: np.ndarray) -> tuple[list[list[int]]]:
    """The connected components of the graph of edges (a[k], b[k]), as the monitor's union-find gives them:
    each its nodes ascending, the components in order of their smallest node (scipy's search, for many
    edges)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nodes, index = np.unique(np.concatenate([a, b]), return_inverse=True)
    m, k = len(nodes), len(a)
    graph = coo_matrix((np.ones(k, dtype=np.int8), (index[:k], index[k:])), shape=(m, m))
    _, labels = connected_components(graph, directed=False)
    by_label = np.argsort(labels, kind="stable")  # nodes of each component together, ascending within
    cuts = np.flatnonzero(np.diff(labels[by_label])) + 1
    components = [nodes[part].tolist() for part in np.split(by_label, cuts)]
    components.sort(key=lambda c: c[0])
    return (components,)


class CollisionMonitor:
    """Finds conflict groups in a fleet (every decision tick) and announces them on the bus.

    Two moving robots are in conflict when, moving as they do now, they would pass closer than
    ``conflict_distance_m`` within the next ``horizon_s`` (closest point of approach).
    """

    def __init__(self, bus: Bus, conflict_distance_m: float, horizon_s: float) -> None:
        self.bus = bus
        self.conflict_distance_m = float(conflict_distance_m)
        self.horizon_s = float(horizon_s)

    def detect(self, robot_ids: list[str], xy: np.ndarray, heading: np.ndarray, speed: np.ndarray,
               energy: np.ndarray) -> list[ConflictGroup]:
        from hrt.kinematics import close_pairs  # the grid search lives with the fleet

        velocity = heading * speed[:, None]
        reach_m = self.conflict_distance_m + 2.0 * float(speed.max(initial=0.0)) * self.horizon_s
        pairs = close_pairs(xy, reach_m)
        if len(pairs) == 0:
            return []
        if len(pairs) <= FEW_PAIRS:
            a, b = self._closing_few(pairs, xy, velocity, heading, speed)
        else:
            a, b = pairs[:, 0], pairs[:, 1]
            # only two moving robots have a way to settle; one standing still is avoided by the safety reflex
            moving = (speed > 0) & ((heading[:, 0] != 0) | (heading[:, 1] != 0))
            keep = moving[a] & moving[b]
            a, b = a[keep], b[keep]
            # closing in first (cheap), then the closest approach of those only: the same formulas, on fewer
            # pairs (a sum over the two columns is the two products added, as numpy's sum of two)
            dpx, dpy = xy[a, 0] - xy[b, 0], xy[a, 1] - xy[b, 1]
            dvx, dvy = velocity[a, 0] - velocity[b, 0], velocity[a, 1] - velocity[b, 1]
            dot = dpx * dvx + dpy * dvy
            keep = dot < 0
            a, b, dpx, dpy, dvx, dvy, dot = a[keep], b[keep], dpx[keep], dpy[keep], dvx[keep], dvy[keep], dot[keep]
            dv2 = dvx * dvx + dvy * dvy
            t_cpa = np.clip(-dot / np.maximum(dv2, 1e-12), 0.0, self.horizon_s)
            closest = np.hypot(dpx + dvx * t_cpa, dpy + dvy * t_cpa)
            closing = closest < self.conflict_distance_m
            a, b = a[closing], b[closing]
        if len(a) == 0:
            return []
        if len(a) > FEW_PAIRS:
            return self._groups(*_components(a, b), robot_ids, xy, heading, energy)
        parent = {int(i): int(i) for i in np.concatenate([a, b])}

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i, j in zip(a.tolist(), b.tolist()):
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        groups: dict[int, list[int]] = {}
        for i in sorted(parent):
            groups.setdefault(find(i), []).append(i)
        return self._groups([members for _, members in sorted(groups.items())], robot_ids, xy, heading, energy)

    @staticmethod
    def _groups(components: list[list[int]], robot_ids: list[str], xy: np.ndarray, heading: np.ndarray,
                energy: np.ndarray) -> list[ConflictGroup]:
        """The conflict groups of ``components`` (each its robots' indices, ascending; the components by their
        smallest index)."""
        xy_l, heading_l, energy_l = xy.tolist(), heading.tolist(), energy.tolist()
        found = []
        for members in components:
            ids = tuple(robot_ids[i] for i in members)
            energies = tuple(energy_l[i] for i in members)
            found.append(ConflictGroup(
                members=ids,
                energy=energies,
                xy=tuple(tuple(xy_l[i]) for i in members),
                heading=tuple(tuple(heading_l[i]) for i in members),
                first=right_of_way(ids, energies),
            ))
        return found

    def _closing_few(self, pairs: np.ndarray, xy: np.ndarray, velocity: np.ndarray, heading: np.ndarray,
                     speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pairs that close in on each other, as :meth:`detect`'s arrays find them, on Python floats (the
        same formulas in the same order; the distance by the C library's hypot, as ``np.hypot``)."""
        p, v, h, s = xy.tolist(), velocity.tolist(), heading.tolist(), speed.tolist()
        a, b = [], []
        for i, j in pairs.tolist():
            dpx, dpy = p[i][0] - p[j][0], p[i][1] - p[j][1]
            dvx, dvy = v[i][0] - v[j][0], v[i][1] - v[j][1]
            dot = dpx * dvx + dpy * dvy
            t = min(max(-dot / max(dvx * dvx + dvy * dvy, 1e-12), 0.0), self.horizon_s)
            closest = abs(complex(dpx + dvx * t, dpy + dvy * t))
            both_moving = s[i] > 0 and s[j] > 0 and (h[i][0] or h[i][1]) and (h[j][0] or h[j][1])
            if both_moving and dot < 0 and closest < self.conflict_distance_m:
                a.append(i)
                b.append(j)
        return np.array(a, dtype=int), np.array(b, dtype=int)

    def announce(self, groups: list[ConflictGroup]) -> None:
        if groups:
            self.bus.publish(CONFLICTS_KEY, Conflicts(tuple(groups)))


class TaskMarket:
    """The auctioneer of one team: collects bids, awards, remembers who owns what."""

    def __init__(self, bus: Bus, team: str, victim_count: int) -> None:
        self.bus = bus
        self.team = team
        self._bids: list[Bid] = []
        self.owner: dict[tuple[str, int], str] = {}
        self.done: set[tuple[str, int]] = set()
        self.reserved: dict[tuple[str, int], str] = {}  # victims of a planned round -> the planner
        self._owned = {task: np.zeros(victim_count, dtype=bool) for task in ("carry", "supply")}
        self.awarded_total = 0
        self._freed = False  # a release freed a victim since the last published result
        self.refused = 0  # bids and releases that did not make sense (victims out of range, ...): dropped
        bus.subscribe(keys.team_bid(team), self._on_bid)
        bus.subscribe(keys.team_release(team), self._on_release)

    def _on_bid(self, key: str, bid: Bid) -> None:
        if not isinstance(bid, Bid) or not self._valid_bid(bid):
            self.refused += 1
            return
        self._bids.append(bid)

    def _valid_bid(self, bid: Bid) -> bool:
        n = len(self._owned["carry"])
        if len(bid.cost_s) != len(bid.victims) or (bid.round_plans and len(bid.round_plans) != len(bid.victims)):
            return False
        ids = list(bid.victims) + [v for plan in bid.round_plans for v in plan]
        return all(0 <= v < n for v in ids) and all(math.isfinite(c) for c in bid.cost_s)

    def _on_release(self, key: str, release: Release) -> None:
        if not isinstance(release, Release) or not -1 <= release.victim < len(self._owned["carry"]):
            self.refused += 1
            return
        if self.owner.get((release.task, release.victim)) == release.robot_id:
            del self.owner[(release.task, release.victim)]
            if release.done:
                self.done.add((release.task, release.victim))
            else:
                self._owned[release.task][release.victim] = False
                self._freed = True
        if release.round_over:
            self._drop_reservations(release.robot_id)

    def forget(self, robot: str) -> None:
        """A robot is gone: every victim it owned or reserved is free for the team again."""
        for (task, victim), owner in list(self.owner.items()):
            if owner == robot:
                del self.owner[(task, victim)]
                self._owned[task][victim] = False
                self._freed = True
        self._drop_reservations(robot)

    def reopen(self, task: str, victims: list[int]) -> None:
        """These victims need serving again (the robot that had taken them is gone): free them."""
        for victim in victims:
            self.done.discard((task, victim))
            self.owner.pop((task, victim), None)
            self.reserved.pop((task, victim), None)
            self._owned[task][victim] = False
            self._freed = True

    def set_aside(self, task: str, victim: int, holder: str) -> bool:
        """Keep a victim out of the auction for ``holder`` (a person's request serves it outside the market);
        False when a robot already owns it. :meth:`forget` of the holder gives it back."""
        key = (task, victim)
        if key in self.owner or key in self.done:
            return False
        self.reserved[key] = holder
        self._owned[task][victim] = True
        self._freed = True  # the next result tells the team it is taken
        return True

    def _drop_reservations(self, robot: str) -> None:
        for (task, victim), planner in list(self.reserved.items()):
            if planner == robot:
                del self.reserved[(task, victim)]
                if (task, victim) not in self.owner and (task, victim) not in self.done:
                    self._owned[task][victim] = False
                    self._freed = True

    def _free_for(self, robot: str, task: str, victim: int) -> bool:
        key = (task, victim)
        return key not in self.owner and key not in self.done and self.reserved.get(key, robot) == robot

    def resolve(self) -> Awards | None:
        """Award this round's bids and publish the result. With no bid, the result is published only if a
        release freed a victim since the last one (so that teammates who hold back from it learn it is free
        again); else None."""
        if not self._bids and not self._freed:
            return None
        bids, self._bids = self._bids, []
        self._freed = False
        holders = {robot for (_, _), robot in self.owner.items()}
        offers = sorted(
            (cost, bid.robot_id, victim, bid.task, plan)
            for bid in bids
            if bid.robot_id not in holders  # one task per robot at a time
            for victim, cost, plan in zip(bid.victims, bid.cost_s, bid.round_plans or ((),) * len(bid.victims))
        )
        won: dict[str, int | None] = {bid.robot_id: None for bid in bids}
        for cost, robot, victim, task, plan in offers:
            if won[robot] is not None or not self._free_for(robot, task, victim):
                continue
            if plan:  # a new round: its old reservations end, the new plan's free victims are its own
                self._drop_reservations(robot)
                for other in plan:
                    if other != victim and self._free_for(robot, task, other):
                        self.reserved[(task, other)] = robot
                        self._owned[task][other] = True
            self.reserved.pop((task, victim), None)
            self.owner[(task, victim)] = robot
            self._owned[task][victim] = True
            won[robot] = victim
            self.awarded_total += 1
        owned = {task: tuple(np.flatnonzero(mask).tolist()) for task, mask in self._owned.items()}
        reserved: dict[str, list[int]] = {}
        for (_, victim), planner in self.reserved.items():
            reserved.setdefault(planner, []).append(victim)
        awards = Awards(won=won, owned=owned, reserved={r: tuple(v) for r, v in reserved.items()})
        self.bus.publish(keys.team_awards(self.team), awards)
        return awards
