"""One robot's brain: its beliefs, its needs tree, and the few verbs the behaviours use.

The brain is plugged into ports only: a body (:class:`hrt.body.Body`: the kinematic fleet's
:class:`hrt.kinematics.FleetBody` in the experiment, a UAV over MAVLink in a live mission), a clock
(:class:`hrt.clock.Clock`), the World port (:mod:`hrt.world_port`: the mission constants, sensing, and the
rules that confirm pick-ups, supplies, drop-offs and charging) and the team's bus. It knows of the victims
only what its sensors saw and its teammates reported (ids, positions, whether each needs a resource). Its
owner (the lockstep runner, or a robot node) feeds its inbox (sensing, teammates' reports, awards,
conflicts), hands it the team assignment, and ticks its tree at the decision rate.

People: when the scenario has any, the owner also tells it where they are (``inbox.people``) and the rule it
owes them (:class:`hrt.humans.HumanSafetyRule`, given by :meth:`RobotBrain.keep_people_safe`): every command to
the body is capped at the rule's speed while a person is near, and a robot about to come closer than the rule's
clearance to a person holds instead (a reflex on every body command, re-checked every tick, whatever branch of
the tree gave the command: the Safety need towards people, like the fleet's own collision reflex). A task for a person from the
needs arbiter (:class:`hrt.messages.TaskOrder`) arrives through :meth:`RobotBrain.on_task`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import py_trees

from hrt.beliefs import RobotBeliefs
from hrt.body import Body, BodyMode
from hrt.bus import Bus
from hrt.clock import Clock
from hrt import keys
from hrt.messages import (Awards, Bid, Command, ConflictGroup, Release, ReportBatch, RequestStatus, Sighting,
                          TaskOrder, TeamAssignment, VictimReport)
from hrt.needs import Beliefs, NeedThresholds
from hrt.operator import ESTOP, OperatorOrders, targets
from hrt.tick_engine import TickEngine
from hrt.world_port import WorldPort

CLUSTER_RADIUS_M = 5.0  # victims this close to one another count as one spot for a round of a carrier
CANDIDATES_KEPT = 8  # best victims a robot keeps in view (it bids for the first few)
NEIGHBOURHOOD_KEPT = 64  # on a large map, the nearest candidates whose neighbours a carrier counts
_NO_IDS = np.empty(0, dtype=int)
_NO_COSTS = np.empty(0)


def _hypot(dx: float, dy: float) -> float:
    """``np.hypot`` of two Python floats, to the bit, without numpy's per-call cost: both are the C library's
    ``hypot`` (``math.hypot`` is not: it rounds differently in about one case in two hundred)."""
    return abs(complex(dx, dy))


def _neighbour_counts(xy: np.ndarray, radius_m: float, near: np.ndarray) -> np.ndarray:
    """For each point, how many of the others lie within ``radius_m``.

    With many points, only the ``NEIGHBOURHOOD_KEPT`` nearest to the robot (smallest ``near``) are counted;
    the others count 0 (they are too far to be its first pick anyway)."""
    r2 = radius_m * radius_m
    x, y = xy[:, 0], xy[:, 1]
    if len(xy) <= 400:
        dx, dy = x[:, None] - x[None, :], y[:, None] - y[None, :]
        return np.count_nonzero(dx * dx + dy * dy <= r2, axis=1) - 1
    counts = np.zeros(len(xy), dtype=int)
    some = np.argpartition(near, NEIGHBOURHOOD_KEPT)[:NEIGHBOURHOOD_KEPT]
    sx, sy = x[some], y[some]
    # only points that can be within reach of those
    around = (x >= sx.min() - radius_m) & (x <= sx.max() + radius_m) & (y >= sy.min() - radius_m) & (y <= sy.max() + radius_m)
    ax, ay = x[around], y[around]
    dx, dy = sx[:, None] - ax[None, :], sy[:, None] - ay[None, :]
    counts[some] = np.count_nonzero(dx * dx + dy * dy <= r2, axis=1) - 1
    return counts


_owned_cache: tuple[object, int, dict[str, np.ndarray]] | None = None


def owned_masks(awards: Awards, victim_count: int) -> dict[str, np.ndarray]:
    """The awards' owned victims as one bool mask per task (read-only; shared by every brain that got the
    same message in this process, so a thousand teammates build it once)."""
    global _owned_cache
    if _owned_cache is not None and _owned_cache[0] is awards and _owned_cache[1] == victim_count:
        return _owned_cache[2]
    masks = {}
    for task, ids in awards.owned.items():
        mask = np.zeros(victim_count, dtype=bool)
        mask[list(ids)] = True
        masks[task] = mask
    _owned_cache = (awards, victim_count, masks)
    return masks


@dataclass
class Sensed:
    """One tick of the robot's own sensing, as arrays: waiting victims in range (ids, positions, whether each
    needs a resource now) and the ids in range that are gone."""

    waiting: np.ndarray
    xy: np.ndarray
    needs_supply: np.ndarray
    gone: np.ndarray

    @classmethod
    def of(cls, sighting: Sighting) -> "Sensed":
        """The arrays of a :class:`hrt.messages.Sighting` (what the world service answered)."""
        return cls(np.array(sighting.waiting_ids, dtype=int), np.array(sighting.waiting_xy_m, dtype=float).reshape(-1, 2),
                   np.array(sighting.needs_supply, dtype=bool), np.array(sighting.gone_ids, dtype=int))


_arrays_cache: tuple[tuple, tuple, tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None


def report_arrays(report: VictimReport | ReportBatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A teammates' report as the inbox keeps it: (ids, positions, needs a resource); read-only.

    Reports made of the very same tuples (teammates that saw the same victims in one process, see
    :func:`_report_fields`) share one conversion: a thousand observers' first reports cost one, not a thousand."""
    global _arrays_cache
    ids, xy, needs = report.victim_ids, report.xy_m, report.needs_supply
    cached = _arrays_cache
    if cached is not None and cached[0] is ids and cached[1] is xy and cached[2] is needs:
        return cached[3]
    arrays = (np.array(ids, dtype=int), np.array(xy, dtype=float).reshape(-1, 2), np.array(needs, dtype=bool))
    _arrays_cache = (ids, xy, needs, arrays)  # it holds the tuples, so their ids cannot be reused meanwhile
    return arrays


_fields_cache: tuple | None = None


def _report_fields(b: RobotBeliefs, ids: np.ndarray) -> tuple[tuple, tuple, tuple]:
    """The (victim ids, positions, needs) tuples of a report of ``ids``.

    A robot that sees the whole area holds the world's snapshot of this tick (read-only, shared by every such
    robot): all of them report the same victims with the same arrays, so the tuples are built once per tick
    and shared (the arrays are kept, so their identity stands for their contents)."""
    global _fields_cache
    if b.known_shared:
        cached = _fields_cache
        if (cached is not None and cached[0] == b.now_s and cached[1] is b.victim_xy and cached[2] is b.needs_supply
                and np.array_equal(cached[3], ids)):
            return cached[4]
    fields = (tuple(ids.tolist()), tuple(map(tuple, b.victim_xy[ids].tolist())), tuple(b.needs_supply[ids].tolist()))
    if b.known_shared:
        _fields_cache = (b.now_s, b.victim_xy, b.needs_supply, ids, fields)
    return fields


_open_cache: dict[str, tuple] = {}


def _shared_open(b: RobotBeliefs, carry: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The victims open to a robot that holds the world's snapshot (``known_shared``) and has room for one
    more (no round plan to keep to): (ids, positions, x, y), read-only.

    What is open then depends only on the snapshot (``known``, ``victim_xy``, ``needs_supply``), the market's
    ``taken`` for its task, and the task: every robot with the same four objects in the same tick gets the
    same arrays, built once (five hundred observers of the large scenario built them five hundred times). The
    tick is part of the key, so positions changed in place between ticks (victims moved when a robot failed)
    are read again; the cache holds the objects, so their ids cannot be reused meanwhile."""
    task = b.task_kind
    cached = _open_cache.get(task)
    if (cached is not None and cached[0] == b.now_s and cached[1] is b.known and cached[2] is b.taken
            and cached[3] is b.needs_supply and cached[4] is b.victim_xy):
        return cached[5]
    mask = b.known & ~b.taken if b.taken is not None else b.known.copy()
    if carry:
        mask &= ~b.needs_supply
    else:
        mask &= b.needs_supply
    ids = np.flatnonzero(mask)
    vxy = b.victim_xy[ids]
    opened = (ids, vxy, vxy[:, 0], vxy[:, 1])
    for a in opened:
        a.flags.writeable = False
    _open_cache[task] = (b.now_s, b.known, b.taken, b.needs_supply, b.victim_xy, opened)
    return opened


NEAR_LOOKS = (24, 96, 512)  # how many of the victims nearest its berth a robot of capacity 1 looks at, in turn
BERTH_NEAREST_KEPT = NEAR_LOOKS[-1]  # victims nearest its berth it keeps in order (beyond, the full path runs)


def _berth_nearest(victim_xy: np.ndarray, bx: float, by: float) -> tuple:
    """The victims nearest a berth, in order of distance: (their ids in that order, their distances in that
    order, the distance of the nearest one not kept; inf when all are kept)."""
    back_m = np.hypot(victim_xy[:, 0] - bx, victim_xy[:, 1] - by)
    if len(back_m) > BERTH_NEAREST_KEPT:
        part = np.argpartition(back_m, BERTH_NEAREST_KEPT)
        beyond_m = float(back_m[part[BERTH_NEAREST_KEPT]])
        kept = part[:BERTH_NEAREST_KEPT]
    else:
        beyond_m, kept = math.inf, np.arange(len(back_m))
    order = kept[np.argsort(back_m[kept], kind="stable")]
    return order, back_m[order], beyond_m


_versions: tuple | None = None  # (positions array, tick last checked, a copy of its contents, version)


def _positions_version(xy: np.ndarray, now_s: float) -> int:
    """A number that changes whenever the contents of the shared positions array ``xy`` (the world's, held by
    every robot that sees the whole area) change: checked against a copy once per tick (victims are put down
    elsewhere between ticks, never during the robots' ticks)."""
    global _versions
    cached = _versions
    if cached is not None and cached[0] is xy:
        if cached[1] == now_s:
            return cached[3]
        if np.array_equal(cached[2], xy):
            _versions = (xy, now_s, cached[2], cached[3])
            return cached[3]
        version = cached[3] + 1
    else:
        version = 0 if cached is None else cached[3] + 1
    _versions = (xy, now_s, xy.copy(), version)
    return version


_mask_cache: tuple | None = None


def _open_mask(ids: np.ndarray, victim_count: int) -> np.ndarray:
    """``ids`` as a bool mask over the victims; built once for the shared open ids of a tick (read-only)."""
    global _mask_cache
    cached = _mask_cache
    if cached is not None and cached[0] is ids and len(cached[1]) == victim_count:
        return cached[1]
    mask = np.zeros(victim_count, dtype=bool)
    mask[ids] = True
    mask.flags.writeable = False
    _mask_cache = (ids, mask)
    return mask


@dataclass
class SeenAll:
    """What a robot whose sensing covers the whole area sees: every victim (shared, read-only arrays)."""

    waiting: np.ndarray  # bool mask over victim ids
    xy: np.ndarray  # (victim_count, 2)
    needs_supply: np.ndarray  # bool mask: victims that need a resource now (the same object while none changes)


@dataclass
class Inbox:
    """What arrived for the robot since its last tick."""

    sensed: Sensed | None = None
    seen_all: SeenAll | None = None
    reports: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)  # (ids, xy, needs)
    conflict: ConflictGroup | None = None
    people: tuple[tuple[str, ...], np.ndarray] | None = None  # (ids, (H, 2) positions) of the people, when told


class RobotBrain:
    def __init__(
        self,
        beliefs: RobotBeliefs,
        body: Body,
        clock: Clock,
        world: WorldPort,
        bus: Bus,
        tree: py_trees.behaviour.Behaviour,
        thresholds: NeedThresholds,
        safety_distance_m: float,
        assignment: TeamAssignment,
    ) -> None:
        self.beliefs = beliefs
        self.body = body
        self.clock = clock
        self.world = world
        self.bus = bus
        self.tree = tree
        self.thresholds = thresholds
        self.safety_distance_m = safety_distance_m
        self.constants = world.constants
        self.team_size = 1
        self.search_strip = (0, 1)  # (k, n): it sweeps strip k of n of the rescue area
        self.inbox = Inbox()
        self.orders = OperatorOrders(beliefs.robot_id)
        # how close counts as "there" for this body: exact for a kinematic model, a hover's wander for a UAV
        self.arrival_tolerance_m = float(getattr(body, "arrival_tolerance_m", 0.0))
        self.goal_xy = beliefs.berth_xy.copy()
        self.goal_owner: object = None
        self._open_ids = _NO_IDS  # the victims it could take, last time it looked (for planning a round)
        self._berth_nearest: tuple | None = None  # the victims nearest its berth (_berth_nearest)
        area = self.constants.rescue_area
        corners = np.array(
            [[area.x_min_m, area.y_min_m], [area.x_min_m, area.y_max_m], [area.x_max_m, area.y_min_m],
             [area.x_max_m, area.y_max_m]]
        )
        self._area_corners_list = [(float(cx), float(cy)) for cx, cy in corners]
        half_diagonal = math.hypot(area.x_max_m - area.x_min_m, area.y_max_m - area.y_min_m) / 2
        self._never_sees_whole_area = beliefs.sensing_range_m < half_diagonal
        self.sees_whole_area = False
        # A teammate whose sensing covers the whole area shares what it sees (an observer in a cooperating
        # team): then there is nothing left to search for either. Told by the team assignment.
        self.teammate_sees_whole_area = False
        self._update_sees_whole_area()
        n = self.constants.victim_count
        beliefs.known = np.zeros(n, dtype=bool)
        beliefs.victim_xy = np.zeros((n, 2))
        beliefs.needs_supply = np.zeros(n, dtype=bool)
        beliefs.resources_left = beliefs.resources_max
        self.on_assignment(assignment)
        # people: where they are (as last told), the rule owed them, the cap it puts on the speed now
        self.people_ids: tuple[str, ...] = ()
        self.people_xy = np.empty((0, 2))
        self.safety_rule = None  # hrt.humans.HumanSafetyRule, when the mission has people
        self.walker_speed_m_s = 0.0
        self.look_ahead_s = 0.0
        self.speed_cap = math.inf
        self.nearest_person_m = math.inf
        self.people_port = None  # the people's side of the world (hand-overs), when the mission has people
        self._body_goal = self.goal_xy  # what the body was last sent to (the goal, or a way around a person)
        self.hazards: tuple = ()  # the map's hazards (hrt.world.Hazard), when the mission has people
        self.task: TaskOrder | None = None  # a task for a person from the needs arbiter
        self.task_status: list[tuple[str, RequestStatus]] = []  # (key, status) to publish
        # the way from its shelter berth to its charging berth, in energy
        self._berth_to_charger_m = float(np.hypot(*(beliefs.berth_xy - beliefs.charger_xy)))
        for node in tree.iterate():
            node.setup(brain=self)

    # -- ticking -------------------------------------------------------------------------------------------

    def decide(self, charging: bool, now_s: float) -> None:
        """The runner's decision tick. A charging robot has nothing to decide until its battery is full (its
        tree would only return RUNNING from Recharge), so its tree is not ticked meanwhile -- same behaviour,
        fewer ticks -- unless an operator's order is in force, which must be carried out and acknowledged."""
        if not charging or self.orders.mode:
            self.tick()

    def tick(self) -> py_trees.common.Status:
        """One tick of its needs tree, by :class:`hrt.tick_engine.TickEngine` (py_trees' decisions, leaner)."""
        engine = self.__dict__.get("_tick_engine")
        if engine is None or engine.root is not self.tree:  # built on first use, after setup; again if replaced
            engine = self._tick_engine = TickEngine(self.tree)
        return engine.tick()

    # -- inbox (called by the runner's router or the node loop) ---------------------------------------------

    def on_assignment(self, assignment: TeamAssignment) -> None:
        """Join the team the assignment names for this robot (alone, if it names none)."""
        b = self.beliefs
        me = assignment.member(b.robot_id)
        if me is None:
            b.team, self.team_size, self.search_strip = b.robot_id, 1, (0, 1)
            self.teammate_sees_whole_area = False
            return
        mates = assignment.team_of(me.team)
        b.team = me.team
        self.team_size = len(mates)
        self.search_strip = (me.strip_index, me.strip_count)
        self.teammate_sees_whole_area = any(m.sees_whole_area for m in mates)

    def keep_people_safe(self, rule, walker_speed_m_s: float, look_ahead_s: float, people_port=None,
                         hazards: tuple = ()) -> None:
        """Owe people ``rule`` (:class:`hrt.humans.HumanSafetyRule`); ``look_ahead_s`` is the time to its next
        decision, ``walker_speed_m_s`` the fastest a person walks; ``hazards`` the map's (an escort keeps out)."""
        self.safety_rule = rule
        self.hazards = tuple(hazards)
        self.walker_speed_m_s = float(walker_speed_m_s)
        self.look_ahead_s = float(look_ahead_s)
        self.people_port = people_port

    def on_task(self, order: TaskOrder) -> None:
        """A task from the needs arbiter; kind ``none`` withdraws the order it names."""
        if order.robot_id != self.beliefs.robot_id:
            return
        if order.kind == "none":
            if self.task is not None and self.task.order_id == order.order_id:
                self.task = None
            return
        self.task = order

    def report_task(self, status: str, reason: str = "") -> None:
        """Tell the person (and the arbiter) what became of its task: ``served`` or ``failed``."""
        task = self.task
        if task is None:
            return
        self.task_status.append((keys.human_reply(task.human_id), RequestStatus(
            request_id=task.order_id, human_id=task.human_id, status=status, reason=reason,  # type: ignore[arg-type]
            robots=(self.beliefs.robot_id,), stamp_s=self.clock.now_s())))

    def on_command(self, command: Command) -> bool:
        """An operator command: accepted or rejected at once (acks in ``orders.outbox``); the ones that act on
        receipt act here (estop latches the body now, release lets it go, abort gives the task back), the
        others are carried out by the tree's Operator branch. True when accepted."""
        b = self.beliefs
        if not targets(command, b.robot_id, b.kind.value):
            self.orders.ack(command, "rejected", f"target {command.target!r} is not {b.robot_id}", self.clock.now_s())
            return False
        if command.verb == "release" and getattr(self.body, "taken_over", "") and self.orders.mode != ESTOP:
            # a drone another station (or its failsafe) took over: release hands it back to this robot
            now = self.clock.now_s()
            self.body.release()
            self.orders.ack(command, "accepted", stamp_s=now)
            self.orders.obeyed += 1
            self.orders.ack(command, "done", stamp_s=now)
            return True
        if not self.orders.take(command, self.constants, self.clock.now_s()):
            return False
        if command.verb == "estop":
            self.body.stop()
            self.goal_owner = None
        elif command.verb == "pause":
            # hold at once, not at the next tick (a person pressing pause expects it now); done when it stands
            self.hold(None)
            if self.body.mode != BodyMode.MOVING:
                self.orders.finish(self.clock.now_s())
        elif command.verb == "release":
            self.body.release()
        elif command.verb == "abort":
            self.release_award()
            self.end_round()
        return True

    def active_need(self) -> str:
        """The branch of the needs selector that ran last tick (``operator``, ``safety``, ``basic needs``,
        ``capability``), or ``""`` before the first tick."""
        needs = self.tree.children[1] if len(self.tree.children) > 1 else None
        child = getattr(needs, "current_child", None)
        return child.name.lower() if child is not None else ""

    def on_awards(self, awards: Awards) -> None:
        b = self.beliefs
        b.taken = owned_masks(awards, self.constants.victim_count).get(b.task_kind)
        b.round_plan = awards.reserved.get(b.robot_id, ())
        if b.round_plan:  # its own reservations are not taken, for it
            b.taken = b.taken.copy()
            b.taken[list(b.round_plan)] = False
        if b.robot_id in awards.won:
            b.bid_pending = False
            victim = awards.won[b.robot_id]
            if victim is not None:
                b.award = victim

    # -- perception ----------------------------------------------------------------------------------------

    def _update_sees_whole_area(self) -> None:
        if self._never_sees_whole_area:
            self.sees_whole_area = False
            return
        x, y = self.body.xy.tolist()
        (ax, ay), (bx, by), (cx, cy), (dx, dy) = self._area_corners_list
        d = max(math.hypot(ax - x, ay - y), math.hypot(bx - x, by - y), math.hypot(cx - x, cy - y),
                math.hypot(dx - x, dy - y))
        self.sees_whole_area = d <= self.beliefs.sensing_range_m

    @property
    def map_known(self) -> bool:
        """It knows every victim there is: it sees the whole area, or a teammate that does tells it."""
        return self.sees_whole_area or self.teammate_sees_whole_area

    def perceive(self) -> None:
        b, inbox = self.beliefs, self.inbox
        b.now_s = self.clock.now_s()
        b.xy = self.body.xy.copy()
        b.energy_fraction = self.body.energy_fraction
        if b.recharging and b.energy_fraction >= self.thresholds.recharge_until and self.body.mode != BodyMode.CHARGING:
            b.recharging = False  # full again: the commitment ends even if Recharge was preempted at the end
        b.new_sightings = []
        seen, sensed = inbox.seen_all, inbox.sensed
        if seen is not None:
            # it sees the whole area: its knowledge is the world's snapshot of this tick (shared, read-only)
            if not b.known_shared:
                fresh = seen.waiting & ~b.known
                changed = seen.waiting & b.known & (seen.needs_supply != b.needs_supply)
                b.new_sightings = np.flatnonzero(fresh | changed).tolist()
            elif seen.needs_supply is not b.needs_supply:
                # its teammates learn from it when a victim's need of a resource changed (it was supplied)
                b.new_sightings = np.flatnonzero(seen.waiting & (seen.needs_supply != b.needs_supply)).tolist()
            b.known, b.victim_xy, b.needs_supply = seen.waiting, seen.xy, seen.needs_supply
            b.known_shared = True
        elif sensed is not None:
            if b.known_shared:
                b.known, b.victim_xy, b.needs_supply = b.known.copy(), b.victim_xy.copy(), b.needs_supply.copy()
                b.known_shared = False
            ids = sensed.waiting
            was_known = b.known[ids]
            new = ~was_known | (b.needs_supply[ids] != sensed.needs_supply)
            b.known[ids] = True
            b.victim_xy[ids] = sensed.xy
            b.needs_supply[ids] = sensed.needs_supply
            b.new_sightings = ids[new].tolist()
            b.known[sensed.gone] = False
        if not b.known_shared:
            for ids, xy, needs in inbox.reports:
                b.known[ids] = True
                b.victim_xy[ids] = xy
                b.needs_supply[ids] = needs
        b.conflict = inbox.conflict
        if b.conflict is None or not b.must_give_way():
            b.yield_ticks = 0
        if inbox.people is not None:
            self.people_ids, self.people_xy = inbox.people
        if self.safety_rule is not None:
            self._keep_people_safe()
        self.inbox = Inbox()
        if b.new_sightings and self.team_size > 1:
            self.report(b.new_sightings)
        self._update_sees_whole_area()
        self._plan_candidates()

    def _keep_people_safe(self) -> None:
        """The speed rule near people (:class:`hrt.humans.HumanSafetyRule`): cap the body's speed when a person
        could be within the caution distance before the next decision, and lift the cap when none can."""
        if len(self.people_xy):
            d = np.hypot(self.people_xy[:, 0] - self.body.xy[0], self.people_xy[:, 1] - self.body.xy[1])
            self.nearest_person_m = float(d.min())
        else:
            self.nearest_person_m = math.inf
        cap = self.safety_rule.speed_cap(self.nearest_person_m, self.beliefs.speed_m_s, self.walker_speed_m_s,
                                         self.look_ahead_s)
        if cap != self.speed_cap:
            self.speed_cap = cap
            if self.body.mode == BodyMode.MOVING:
                self.body.goto(float(self._body_goal[0]), float(self._body_goal[1]), self._speed())
        if self.body.mode == BodyMode.MOVING and self._person_blocks(self._body_goal):
            self._give_way_to_person(self.goal_xy)

    def _give_way_to_person(self, goal: np.ndarray) -> None:
        """A person is in the way to ``goal``: step around them (the way turned 45, 90 or 135 degrees either side,
        for one decision period), or hold if every way is blocked. Its goal stays, so it carries on after."""
        self.beliefs.person_yields += 1
        here = self.body.xy
        heading = goal - here
        dist = float(np.hypot(*heading))
        if dist > 1e-9:
            step = max(self.safety_rule.clearance_m, self._speed() * max(self.look_ahead_s, 1e-3))
            unit = heading / dist
            for angle in (np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, 3 * np.pi / 4, -3 * np.pi / 4):
                c, s_ = math.cos(angle), math.sin(angle)
                detour = here + step * np.array([c * unit[0] - s_ * unit[1], s_ * unit[0] + c * unit[1]])
                if not self._person_blocks(detour):
                    self._body_goal = detour
                    self.body.goto(float(detour[0]), float(detour[1]), self._speed())
                    return
        self._body_goal = here.copy()
        self.body.hold()

    def _speed(self) -> float:
        return min(self.beliefs.speed_m_s, self.speed_cap)

    def _person_blocks(self, target: np.ndarray) -> bool:
        """Heading for ``target`` would bring the robot closer than the rule's clearance to a person (and closer
        than it is) before its next decision: the reflex holds it instead."""
        if self.safety_rule is None or not len(self.people_xy):
            return False
        here = self.body.xy
        heading = np.asarray(target, dtype=float) - here
        dist = float(np.hypot(*heading))
        if dist <= 1e-9:
            return False
        ahead = heading / dist * min(dist, self._speed() * max(self.look_ahead_s, 1e-3))
        reach = float(ahead @ ahead)
        if reach <= 0.0:
            return False  # capped at 0 m/s (a speed limit of 0 near people): it comes no closer to anyone
        rel = self.people_xy - here
        t = np.clip((rel @ ahead) / reach, 0.0, 1.0)
        closest = np.hypot(*(rel - t[:, None] * ahead[None, :]).T)
        now = np.hypot(rel[:, 0], rel[:, 1])
        return bool(((closest < self.safety_rule.clearance_m) & (closest < now - 1e-9)).any())

    def report(self, victims: list[int]) -> None:
        """Tell the team what it knows of these victims (where they are, whether they need a resource)."""
        b = self.beliefs
        victim_ids, xy_m, needs_supply = _report_fields(b, np.asarray(victims, dtype=int))
        self.bus.publish(keys.team_victims(b.team, b.robot_id), VictimReport(
            robot_id=b.robot_id,
            victim_ids=victim_ids,
            xy_m=xy_m,
            needs_supply=needs_supply,
            sender_xy_m=(float(self.body.xy[0]), float(self.body.xy[1])),
            com_range_m=b.com_range_m,
        ))

    def _plan_candidates(self) -> None:
        """Feasible victims, best first, and the energy the next task needs (for the basic need)."""
        b = self.beliefs
        epm = b.energy_per_m
        if b.award is not None or b.recharging:
            # nothing to choose now: only the energy of what it is doing matters
            b.candidates = _NO_IDS
            b.candidate_cost_s = _NO_COSTS
            if b.award is not None:
                v = b.victim_xy[b.award]
                x, y = float(b.xy[0]), float(b.xy[1])
                needed_m = (math.hypot(v[0] - x, v[1] - y) + math.hypot(v[0] - b.berth_xy[0], v[1] - b.berth_xy[1])
                            + self._berth_to_charger_m)
                b.energy_needed_fraction = needed_m * epm
            return
        if b.bid_pending:
            return  # its bid stands until the market answers (in this same decision round)
        if b.task_kind == "carry" and len(b.load) >= b.capacity:
            b.candidates, b.candidate_cost_s = _NO_IDS, _NO_COSTS
            b.energy_needed_fraction = (math.hypot(*(b.xy - b.berth_xy)) + self._berth_to_charger_m) * epm
            return
        carry = b.task_kind == "carry"
        if b.known_shared and (b.capacity > len(b.load) and not (b.load and b.round_plan) if carry
                               else b.resources_left > 0):
            ids, vxy, vx, vy = _shared_open(b, carry)  # the world's snapshot: the same for all who share it
        else:
            mask = b.known & ~b.taken if b.taken is not None else b.known.copy()
            if carry:
                mask &= ~b.needs_supply
                room = b.capacity - len(b.load)
                if room <= 0:
                    mask[:] = False
                if b.load and b.round_plan:  # it keeps to the round it planned while any of it is left
                    planned = np.zeros_like(mask)
                    planned[list(b.round_plan)] = True
                    if (mask & planned).any():
                        mask &= planned
            else:
                mask &= b.needs_supply
                if b.resources_left <= 0:
                    mask[:] = False
            ids = np.flatnonzero(mask)
            if len(ids):
                vxy = b.victim_xy[ids]
                vx, vy = vxy[:, 0], vxy[:, 1]
        x, y = b.xy.tolist()
        bx, by = b.berth_xy.tolist()
        home_m = _hypot(x - bx, y - by) + self._berth_to_charger_m
        self._open_ids = ids
        if (carry and b.capacity == 1 and b.known_shared and not b.load and len(ids) > CANDIDATES_KEPT + 1
                and self._plan_single_nearby(ids, x, y, bx, by)):
            return
        if len(ids):
            to_m = np.hypot(vx - x, vy - y)
            back_m = np.hypot(vx - bx, vy - by)
            share = max(1, b.capacity if b.task_kind == "carry" else b.resources_max)
            if b.task_kind == "carry" and share > 1 and not b.load:
                # starting a round: the way home is shared by the victims it can expect to load there, so a
                # spot with others around it is worth more than a lone victim (which suits a robot of capacity 1)
                share = np.minimum(share, 1 + _neighbour_counts(vxy, CLUSTER_RADIUS_M, near=to_m))
            cost_s = (to_m + back_m / share) / b.speed_m_s
            trip_energy = (to_m + back_m + self._berth_to_charger_m) * epm
            feasible = b.energy_fraction - trip_energy >= self.thresholds.recharge_below
            ids, cost_s = ids[feasible], cost_s[feasible]
            if len(ids) > CANDIDATES_KEPT:  # only the best few are ever bid for
                best = np.argpartition(cost_s, CANDIDATES_KEPT)[:CANDIDATES_KEPT]
                ids, cost_s = ids[best], cost_s[best]
            order = np.lexsort((ids, cost_s))
            b.candidates = ids[order]
            b.candidate_cost_s = cost_s[order]
        else:
            trip_energy = np.empty(0)
            b.candidates = ids
            b.candidate_cost_s = np.empty(0)
        if b.load or (b.task_kind == "supply" and b.resources_left < b.resources_max):
            b.energy_needed_fraction = home_m * epm
        elif len(b.candidates):
            b.energy_needed_fraction = 0.0
        elif len(trip_energy):
            b.energy_needed_fraction = float(trip_energy.min())  # something to do, not the energy for it
        elif not self.map_known:
            b.energy_needed_fraction = home_m * epm  # it will search: keep the way home
        else:
            b.energy_needed_fraction = 0.0

    def _plan_single_nearby(self, ids: np.ndarray, x: float, y: float, bx: float, by: float) -> bool:
        """:meth:`_plan_candidates` for a robot of capacity 1 holding the world's snapshot, from the few open
        victims nearest its berth instead of all of them; False (nothing set) when those few cannot prove
        the answer, and the full computation runs.

        With a share of 1, a victim's cost and its trip energy both grow with ``s = to_m + back_m`` alone, so
        feasibility keeps a prefix of the victims in order of ``s``, and the chosen ones are the 8 smallest.
        Every victim has ``s >= 2 * back_m - home`` (``home``: the robot's distance from its berth), and the
        victims are scanned in order of ``back_m`` (fixed per robot while the snapshot's positions stay the same:
        :func:`_positions_version`), so once 9 open victims are found with ``s`` below
        that bound for all the others, they are the 9 smallest of all. Their values are computed by the same
        formulas as the full path (the same floats); a tie between the 8th and 9th cost, which the full path
        settles by ``argpartition``'s own order, falls back to it."""
        b = self.beliefs
        version = _positions_version(b.victim_xy, b.now_s)
        near = self._berth_nearest
        if near is None or near[0] is not b.victim_xy or near[1] != version or near[2] != (bx, by):
            near = self._berth_nearest = (b.victim_xy, version, (bx, by)) + _berth_nearest(b.victim_xy, bx, by)
        _, _, _, order, back_sorted, beyond_m = near
        open_mask = _open_mask(ids, len(b.victim_xy))
        home = _hypot(x - bx, y - by)
        kept = len(order)
        nine = None
        for k in NEAR_LOOKS:
            k = min(k, kept)
            look = order[:k]
            is_open = open_mask[look]
            found = look[is_open]
            if len(found) > CANDIDATES_KEPT:
                vxy = b.victim_xy[found]
                to_m = np.hypot(vxy[:, 0] - x, vxy[:, 1] - y)
                back_m = back_sorted[:k][is_open]
                s_m = to_m + back_m
                nine = np.argpartition(s_m, CANDIDATES_KEPT)[:CANDIDATES_KEPT + 1]
                nine = nine[np.argsort(s_m[nine], kind="stable")]  # the 9 smallest s of those looked at, in order
                bound_m = 2.0 * (back_sorted[k] if k < kept else beyond_m) - home  # s of any victim not looked at
                if s_m[nine[-1]] < bound_m * (1.0 - 1e-9) - 1e-9:
                    break
                nine = None
            if k == kept:
                break
        if nine is None:
            return False
        found, to_m, back_m = found[nine], to_m[nine], back_m[nine]
        cost_s = (to_m + back_m / 1) / b.speed_m_s
        trip_energy = (to_m + back_m + self._berth_to_charger_m) * b.energy_per_m
        feasible = b.energy_fraction - trip_energy >= self.thresholds.recharge_below
        if feasible.all():  # more than 8 feasible: the 8 cheapest
            if cost_s[CANDIDATES_KEPT - 1] == cost_s[CANDIDATES_KEPT]:
                return False  # a tie at the cut: the full path's argpartition decides which
            found, cost_s = found[:CANDIDATES_KEPT], cost_s[:CANDIDATES_KEPT]
        else:  # a prefix of the nine, and no other victim, is feasible
            found, cost_s = found[feasible], cost_s[feasible]
        by_cost = np.lexsort((found, cost_s))
        b.candidates = found[by_cost]
        b.candidate_cost_s = cost_s[by_cost]
        b.energy_needed_fraction = 0.0 if len(b.candidates) else float(trip_energy.min())
        return True

    def nearest_agent_m(self) -> float:
        """How far the closest other robot it knows of is: the members of the conflict group it is in (the only
        other robots a brain is told about); infinity when it is in none."""
        group = self.beliefs.conflict
        if group is None:
            return math.inf
        x, y = float(self.body.xy[0]), float(self.body.xy[1])
        return min((math.hypot(ox - x, oy - y) for member, (ox, oy) in zip(group.members, group.xy)
                    if member != self.beliefs.robot_id), default=math.inf)

    def needs_beliefs(self) -> Beliefs:
        """The beliefs the needs of :mod:`hrt.needs` are judged on. The tree decides safety by negotiation
        (``CollisionConflict``) and basic needs by ``basic_met``; the full picture (``needs_levels``, with the
        nearest robot from its conflict group) is what a live robot publishes in its state."""
        b = self.beliefs
        return Beliefs(
            nearest_agent_m=self.nearest_agent_m() if b.conflict is not None else math.inf,
            energy_fraction=b.energy_fraction,
            charging=b.recharging,
            has_task=b.award is not None or bool(b.load),
            in_team=self.team_size > 1,
            energy_needed_fraction=b.energy_needed_fraction,
        )

    # -- verbs for the behaviours --------------------------------------------------------------------------

    def goto(self, xy: np.ndarray, owner: object = None) -> None:
        """Send the body to ``xy``; ``owner`` is the behaviour that gave the command."""
        self.goal_xy = np.array(xy, dtype=float)
        self.goal_owner = owner
        self._body_goal = self.goal_xy
        if self.safety_rule is not None and self._person_blocks(self.goal_xy):
            self._give_way_to_person(self.goal_xy)
            return
        self.body.goto(float(xy[0]), float(xy[1]), self._speed())

    def hold(self, owner: object = None) -> None:
        self.goal_xy = self.body.xy.copy()
        self._body_goal = self.goal_xy
        self.goal_owner = owner
        self.body.hold()

    def cancel(self, owner: object) -> None:
        """Stop the body if its last command came from ``owner`` (``terminate`` of a preempted behaviour).

        py_trees stops the preempted branch after the branch that replaced it has ticked, so a behaviour
        must not cancel a command the new branch has already given."""
        if self.goal_owner is owner:
            self.hold(None)

    def goto_if_stalled(self, xy: np.ndarray, owner: object = None) -> None:
        """Send the body to ``xy`` unless it is already moving there on ``owner``'s command."""
        if not self.moving_to(xy, owner):
            self.goto(xy, owner)

    def moving_to(self, xy: np.ndarray, owner: object = None) -> bool:
        """The body is moving, to exactly ``xy``, on ``owner``'s command."""
        if self.goal_owner is not owner:
            return False
        gx, gy = self.goal_xy.tolist()
        return gx == xy[0] and gy == xy[1] and self.body.mode == BodyMode.MOVING

    def arrived(self, xy: np.ndarray, tolerance_m: float = 0.01) -> bool:
        x, y = self.body.xy.tolist()
        # _hypot inlined: this runs several times per robot per tick
        return abs(complex(x - float(xy[0]), y - float(xy[1]))) <= max(tolerance_m, self.arrival_tolerance_m)

    def handling(self) -> bool:
        return self.body.is_busy()

    def victim_xy(self, victim: int) -> np.ndarray:
        return self.beliefs.victim_xy[victim]

    def believes_waiting(self, victim: int) -> bool:
        return bool(self.beliefs.known[victim])

    def bid(self, victims: np.ndarray, cost_s: np.ndarray) -> None:
        b = self.beliefs
        if len(victims) == 0:
            return
        plans = self._round_plans(victims) if self._plans_rounds() else ()
        self.bus.publish(
            keys.team_bid(b.team),
            Bid(b.robot_id, b.task_kind, tuple(int(v) for v in victims), tuple(float(c) for c in cost_s), plans),
        )
        b.bid_pending = True

    def _plans_rounds(self) -> bool:
        """A carrier starting a round plans the whole round when it knows the map (the observers' help)."""
        b = self.beliefs
        return b.task_kind == "carry" and b.capacity > 1 and not b.load and self.map_known

    def _round_plans(self, victims: np.ndarray) -> tuple[tuple[int, ...], ...]:
        """For each first victim: the rest of a full load, each the nearest open victim to the one before."""
        b, open_ids = self.beliefs, self._open_ids
        victims_xy = b.victim_xy
        plans = []
        for first in victims:
            rest = open_ids[open_ids != first]
            if len(rest) > NEIGHBOURHOOD_KEPT:  # the round stays near its first victim: only the nearest count
                d = np.hypot(*(victims_xy[rest] - victims_xy[first]).T)
                rest = rest[np.argpartition(d, NEIGHBOURHOOD_KEPT)[:NEIGHBOURHOOD_KEPT]]
            xy = victims_xy[rest]
            free = np.ones(len(rest), dtype=bool)
            at = victims_xy[first]
            plan = [int(first)]
            while len(plan) < b.capacity and free.any():
                d = np.where(free, np.hypot(xy[:, 0] - at[0], xy[:, 1] - at[1]), np.inf)
                k = int(np.argmin(d))
                free[k] = False
                plan.append(int(rest[k]))
                at = xy[k]
            plans.append(tuple(plan))
        return tuple(plans)

    def end_round(self) -> None:
        """Its round is over (delivered, or it goes to recharge): what it had reserved is free again."""
        b = self.beliefs
        if b.round_plan:
            self.bus.publish(keys.team_release(b.team), Release(b.robot_id, b.task_kind, -1, round_over=True))
            b.round_plan = ()

    def release_award(self, done: bool = False) -> None:
        b = self.beliefs
        if b.award is not None:
            self.bus.publish(keys.team_release(b.team), Release(b.robot_id, b.task_kind, b.award, done))
            b.award = None
        b.bid_pending = False

    def serve(self, victim: int) -> bool:
        """Pick up (or supply) the awarded victim; the world decides."""
        b, constants = self.beliefs, self.constants
        if b.task_kind == "carry":
            result = self.world.pick_up(b.robot_id, self.body.xy, victim, len(b.load), b.capacity)
            if result.ok:
                b.load.append(victim)
                self._forget(victim)
                self.body.busy(constants.pick_up_time_s)
        else:
            result = self.world.supply(b.robot_id, self.body.xy, victim, b.resources_left)
            if result.ok:
                b.resources_left -= 1
                self.body.busy(constants.supply_time_s)
                if not b.known_shared:
                    b.needs_supply[victim] = False
                if self.team_size > 1:
                    self.report([victim])  # the carriers may take it now
        if result.ok:
            self.release_award(done=True)
        else:
            self._forget(victim)
        return result.ok

    def _forget(self, victim: int) -> None:
        b = self.beliefs
        if not b.known_shared:  # a shared snapshot is the world's; the next one will not list it
            b.known[victim] = False

    def pick_up_for_task(self, victim: int) -> bool:
        """Pick up a victim a person asked to be carried (the world decides), outside the team's market."""
        b = self.beliefs
        result = self.world.pick_up(b.robot_id, self.body.xy, victim, len(b.load), b.capacity)
        if result.ok:
            b.load.append(victim)
            self._forget(victim)
            self.body.busy(self.constants.pick_up_time_s)
        return result.ok

    def hand_over(self, human_id: str, units: int) -> tuple[bool, str]:
        """Hand ``units`` of resource to a person within reach (the people's side of the world decides)."""
        b = self.beliefs
        if b.resources_left < units:
            return False, f"only {b.resources_left} unit(s) left"
        if self.people_port is None:
            return False, "no person to hand over to"
        ok, reason = self.people_port.hand_over(self.body.xy, human_id, units)
        if ok:
            b.resources_left -= units
            self.body.busy(self.constants.supply_time_s)
        return ok, reason

    def person_xy(self, human_id: str) -> np.ndarray | None:
        for k, pid in enumerate(self.people_ids):
            if pid == human_id:
                return self.people_xy[k]
        return None

    def drop_off(self) -> int:
        b = self.beliefs
        if not b.load:
            return 0
        result = self.world.drop_off(b.robot_id, self.body.xy, b.load)
        if result.ok:
            b.load = []
            b.rounds += 1
            self.end_round()
            self.body.busy(self.constants.drop_off_time_s)
        return result.count

    def restock(self) -> None:
        b = self.beliefs
        if self.world.restock(b.robot_id, self.body.xy).ok:
            b.resources_left = b.resources_max
            b.rounds += 1
            self.body.busy(self.constants.drop_off_time_s)

    def start_charging(self) -> bool:
        if self.body.mode == BodyMode.CHARGING:
            return True
        if self.world.may_recharge(self.beliefs.robot_id, self.body.xy).ok:
            self.body.charge(self.constants.recharge_time_s)
            return True
        return False
