"""The world service of a live mission: ground truth, sensing, the rules, the team's markets, the score, the log.

One :class:`WorldService` per mission (``hrt world``). It holds the same :class:`hrt.world.World` as a lockstep
trial of the scenario and seed (same victims), and answers on the bus:

* ``world/constants`` -- the mission constants a robot is told once (:class:`hrt.messages.MissionConstants`);
* ``world/sense`` -- what a robot's sensors see from where it is (:class:`hrt.messages.Sighting`);
* ``world/rule/<id>`` -- pick up, supply, drop off, restock, recharge, each answered with the rule's result;
* ``team/assignment`` and ``world/start`` -- the teams, and when mission time began (also published).

When the scenario has people, requests or faults (:attr:`hrt.scenario.Scenario.uses_arbiter`) it also hosts the
people and the needs arbiter (:class:`hrt.live_team.LiveTeam`): ``human/<id>/state``, ``human/<id>/request`` and
``human/<id>/reply``, the task orders on ``robot/<id>/task``, the records on ``team/arbiter`` (and in the log),
the scenario's walks, requests and faults at their times, the human-safety monitor; a sensing reply then names
the people near the robot (``people_ids``, ``people_xy_m``), and the rule ``hand_over`` gives a person supplies.

It also hosts each team's auctioneer (:class:`hrt.negotiation.TaskMarket`), runs the collision monitor over
the robots' published states (``team/conflicts``), publishes the score on ``world/score`` when it changes, and
appends every event to the mission log (:mod:`hrt.mission_log`) before it answers the request that caused it;
each event also goes out on ``log``, except the robots' acks (event ``ack``: who answered which command how;
``count`` 1 for an accepted one, what ``results.json`` counts as obeyed), which are on the bus already and go into
the file only.

Rules about failures:

* A victim is rescued once, whatever fails: a drop-off counts only victims the world has as carried by that
  robot.
* A robot that goes away (its liveliness token is gone) gives its tasks back to its team (award and round
  reservations), and the victims it carried are put down where it was last seen: waiting again, to be picked
  up by another robot (event ``dropped``). They were not rescued, so nothing is counted twice. Given ``link_up``
  (whether this service reaches its router now), a token gone is judged only LINK_GRACE_REAL_S later, and not at
  all while the service itself is cut off: a router that restarts takes every token away at once, and the
  robots, which hold meanwhile, come back with their loads (they had been put down and the robots never told).
* :meth:`WorldService.resume` rebuilds the state from a log, so a restarted service goes on where the killed
  one stopped.

The service trusts the position a robot gives with its request (its body's reading).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable

import msgspec
import numpy as np

from hrt import keys
from hrt.bus import Bus, typed
from hrt.clock import Clock
from hrt.crew import initial_teams
from hrt.live_team import LiveTeam
from hrt.messages import (
    Ack, ConstantsRequest, HumanRequest, MissionEnd, MissionEvent, MissionStart, RequestStatus, RobotState, RuleReply,
    RuleRequest, Score, SenseRequest, Sighting, TeamAssignment,
)
from hrt.mission_log import MissionLog, ack_event
from hrt.negotiation import CollisionMonitor, TaskMarket
from hrt.scenario import Scenario
from hrt.world import RuleResult, VictimStatus, World
from hrt.world_port import apply_rule, constants_of, rule_key_refusal, sighting_of


_log = logging.getLogger("hrt.world")

NEIGHBOURS_M = 10.0  # how far around a robot the world names the others (for its collision reflex)
# A rule is asked where the robot's body is; it may have moved since its last state by at most this fast (the
# drones' guidance cap, vehicles.uav.guidance; the ground robots are slower) for the state's age and a second more
FASTEST_ROBOT_M_S = 15.0
# real seconds a robot's token may be gone before the robot counts as left, when the service knows its own link:
# the time to tell a robot that left from this service's own link to the router lost (Zenoh withdraws every
# token at once then, and has no router listed some 20 ms later)
LINK_GRACE_REAL_S = 0.25
NOTHING_IN_SIGHT = Sighting(waiting_ids=(), waiting_xy_m=(), needs_supply=(), gone_ids=())


def score_of(world: World, rescued_by: dict[str, int] | None = None) -> Score:
    """The score message of a world (and, when known, who rescued how many)."""
    return Score(rescued=int(world.rescued), victims=len(world.status), victims_found=int(world.discovered.sum()),
                 supplies=int(world.supplies), recharges=int(world.recharges),
                 rescued_by=dict(sorted((rescued_by or {}).items())))


def world_of(scenario: Scenario, seed: int) -> World:
    """The ground truth a lockstep trial of ``scenario`` with ``seed`` starts from (the same victims)."""
    world_seed, _ = np.random.SeedSequence(int(seed)).spawn(2)
    return World.generate(scenario.world, np.random.default_rng(world_seed))


class WorldService:
    def __init__(self, bus: Bus, scenario: Scenario, seed: int, mission: str, clock: Clock,
                 log: MissionLog | None = None, link_up: Callable[[], bool] | None = None) -> None:
        """``link_up``: whether this service reaches its router now (None: a robot's token gone is its leaving)."""
        self.bus = bus
        self.link_up = link_up
        self._unseen: dict[str, float] = {}  # robots whose token went, not judged yet: mission time to judge them
        self._cut_off = False
        self.scenario = scenario
        self.seed = int(seed)
        self.mission = mission
        self.clock = clock
        self.log = log
        self.world = world_of(scenario, seed)
        self.constants = constants_of(scenario.world, len(self.world.status))
        self.robot_ids = [rid for rid, _ in scenario.roster()]
        # how far each robot's sensors reach (its kind's): a sensing asked for farther is answered for this far
        self.sensing_range_m = {rid: scenario.robots.kind(kind).sensing_range_m for rid, kind in scenario.roster()}
        sim = scenario.simulation
        self.markets: dict[str, TaskMarket] = {}
        self.dropped: dict[tuple[str, str], int] = {}  # bad messages dropped, per key and why
        self.states: dict[str, RobotState] = {}
        self.alive: set[str] = set()
        self.ever_present: set[str] = set()  # every robot that took part, even for a while
        # people and the needs arbiter, when the scenario has them (its teams are the arbiter's then)
        self.team = LiveTeam(self) if scenario.uses_arbiter else None
        self.assignment: TeamAssignment = initial_teams(scenario) if self.team is None else self.team.start_assignment()
        self.set_assignment(self.assignment)
        self.monitor = CollisionMonitor(bus, sim.conflict_distance_m, horizon_s=2 * sim.decision_dt_s)
        self.carried_by: dict[int, str] = {}
        self.rescued_by: dict[str, int] = {}
        self._rules = _ServiceRules(self)
        self.start: MissionStart | None = None
        self.ended: MissionEnd | None = None
        self._next_decide_s = 0.0
        self._last_score: Score | None = None
        self._subscriptions = [
            bus.serve(keys.WORLD_CONSTANTS, typed(ConstantsRequest, self._on_constants)),
            bus.serve(keys.WORLD_SENSE, typed(SenseRequest, self._on_sense)),
            bus.serve(keys.ALL_WORLD_RULES, typed(RuleRequest, self._on_rule)),
            bus.serve(keys.ASSIGNMENT, typed(ConstantsRequest, lambda key, request: self.assignment)),
            bus.serve(keys.WORLD_START, typed(ConstantsRequest, lambda key, request: self.start)),
            bus.subscribe(keys.ALL_STATES, typed(RobotState, self._on_state)),
            bus.subscribe(keys.ALL_ACKS, typed(Ack, self._on_ack)),
            bus.subscribe(keys.LOG, self._on_others_event, with_envelope=True),
        ]
        if self.team is None:  # no people in this mission: a request for one still gets its answer
            self._subscriptions.append(bus.subscribe(keys.ALL_HUMAN_REQUESTS,
                                                     typed(HumanRequest, self._refuse_request)))

    def set_assignment(self, assignment: TeamAssignment) -> None:
        """The teams now (the arbiter may form new ones): each team has its market here."""
        self.assignment = assignment
        for team in sorted({m.team for m in assignment.members}):
            if team not in self.markets:
                self.markets[team] = TaskMarket(self.bus, team, len(self.world.status))

    def count_dropped(self, key: str, why: str, detail: str = "") -> None:
        """One bad message more on ``key`` for the reason ``why``; the first of each is logged, with ``detail``
        when given (``why`` is a reason of few values, so that messages forged by the thousand count, not grow)."""
        count = self.dropped[(key, why)] = self.dropped.get((key, why), 0) + 1
        if count == 1:
            _log.warning("world: dropped a message on %s: %s", key, detail or why)

    # -- the mission --------------------------------------------------------------------------------------

    def begin(self, epoch_unix_s: float, speed: float) -> MissionStart:
        """Mission time starts (once): published on ``world/start`` and answered there to late joiners."""
        if self.start is None:
            self.start = MissionStart(mission=self.mission, scenario=self.scenario.name, seed=self.seed,
                                      epoch_unix_s=float(epoch_unix_s), speed=float(speed),
                                      duration_s=self.scenario.simulation.duration_s)
            self._event("mission_start", detail=json.dumps(msgspec.to_builtins(self.start)))
        self.bus.publish(keys.WORLD_START, self.start)
        self.bus.publish(keys.ASSIGNMENT, self.assignment)
        return self.start

    def step(self) -> None:
        """The service's periodic work at mission time now: conflicts and auctions at the decision rate,
        the score when it changed, the log's fsync."""
        now = self.clock.now_s()
        self._judge_unseen(now)
        if self.team is not None and self.ended is None:
            self.team.step(now)
        if now + 1e-9 >= self._next_decide_s:
            self._next_decide_s = now + self.scenario.simulation.decision_dt_s
            if self.team is not None and self.ended is None:
                self.team.decide(now)
            self._announce_conflicts()
            for market in self.markets.values():
                market.resolve()
        score = self.score()
        if score != self._last_score:
            self._last_score = score
            self.bus.publish(keys.WORLD_SCORE, score)
        if self.log is not None:
            self.log.tick()

    def end(self, reason: str) -> MissionEnd:
        if self.ended is None:
            self.ended = MissionEnd(reason=reason, stamp_s=self.clock.now_s(), score=self.score())
            self._event("mission_end", detail=reason, count=self.world.rescued)
        self.bus.publish(keys.WORLD_END, self.ended)
        return self.ended

    def close(self) -> None:
        for s in self._subscriptions:
            s.close()
        if self.team is not None:
            self.team.close()
        if self.log is not None:
            self.log.close()

    def score(self) -> Score:
        return score_of(self.world, self.rescued_by)

    # -- presence -----------------------------------------------------------------------------------------

    def robot_present(self, robot_id: str, alive: bool) -> None:
        """A node's liveliness token came or went (ignored once the mission is over: robots leave then)."""
        if robot_id not in self.robot_ids or self.ended is not None:
            return
        if alive and self._unseen.pop(robot_id, None) is not None:
            return  # back before it was judged gone: it was the link, not the robot
        if alive and robot_id not in self.alive:
            self.alive.add(robot_id)
            self.ever_present.add(robot_id)
            self._event("robot_joined", robot_id=robot_id)
        elif not alive and robot_id in self.alive:
            if self.link_up is None:
                self.alive.discard(robot_id)
                self._robot_gone(robot_id)
            else:
                self._unseen.setdefault(robot_id, self.clock.now_s() + self._grace_s())

    def _grace_s(self) -> float:
        return LINK_GRACE_REAL_S * (self.start.speed if self.start is not None else 1.0)

    def _judge_unseen(self, now: float) -> None:
        """Robots whose token went LINK_GRACE_REAL_S ago and did not come back have left; while this service is
        cut off from its router, nobody is judged (their deadlines move on)."""
        if not self._unseen or self.ended is not None:
            return
        if not self.link_up():
            if not self._cut_off:
                self._cut_off = True
                _log.warning("world: cut off from the router: the robots whose tokens went are not taken for gone "
                             "until it is back")
            for robot_id in self._unseen:
                self._unseen[robot_id] = now + self._grace_s()
            return
        self._cut_off = False
        for robot_id, at_s in list(self._unseen.items()):
            if now >= at_s:
                del self._unseen[robot_id]
                self.alive.discard(robot_id)
                self._robot_gone(robot_id)

    def _robot_gone(self, robot_id: str) -> None:
        dropped = self._put_down(robot_id, "robot_left")
        self.states.pop(robot_id, None)
        if self.team is not None:
            self.team.robot_gone(robot_id, dropped)

    def robot_failed(self, robot_id: str) -> list[int]:
        """A scripted fault failed the robot: its tasks go back, its victims are put down where it was last seen
        (it stays where it stopped, so it is still a robot the others keep clear of); the victims put down."""
        return self._put_down(robot_id, "robot_failed", beside=True)

    def _put_down(self, robot_id: str, event: str, beside: bool = False) -> list[int]:
        """Its victims waiting again where it was last seen; ``beside``: a step towards the shelter from there
        (the safety distance and the reach: it still stands there, and another robot must not come closer), as
        the lockstep runner does for a robot that failed."""
        for market in self.markets.values():
            market.forget(robot_id)
        dropped = sorted(v for v, r in self.carried_by.items() if r == robot_id)
        state = self.states.get(robot_id)
        where = (state.x_m, state.y_m) if state is not None and math.isfinite(state.x_m) else None
        if where is not None and beside:
            step = self.scenario.simulation.safety_distance_m + self.scenario.world.reach_m
            x, y = self.world.beside_stopped_robot(where, step)
            where = (float(x), float(y))
        for v in dropped:
            del self.carried_by[v]
            self.world.status[v] = VictimStatus.WAITING
            if where is not None:
                self.world.victims_xy[v] = where
        if dropped:
            for market in self.markets.values():
                market.reopen("carry", dropped)
        self._event(event, robot_id=robot_id)
        if dropped:
            self._event("dropped", robot_id=robot_id, victims=tuple(dropped),
                        detail="" if where is None else f"{where[0]:.3f},{where[1]:.3f}")
        return dropped

    # -- requests -----------------------------------------------------------------------------------------

    def _on_constants(self, key: str, request: ConstantsRequest):
        return self.constants

    def _on_sense(self, key: str, request: SenseRequest):
        """What the robot's sensors see from where it is. Asked for no robot of the mission: dropped and counted,
        no answer. Asked with a range beyond the robot's kind's: answered for the kind's range (counted). Asked
        from farther than the robot could be from its last state: counted and answered with nothing in sight, so
        that no login learns of victims (or of robots) where the robot it names is not, while an honest robot
        whose state is late still gets an answer and goes on."""
        if not all(math.isfinite(v) for v in (request.x_m, request.y_m, request.range_m)) or request.range_m < 0:
            return None
        own_range_m = self.sensing_range_m.get(request.robot_id)
        if own_range_m is None:
            self.count_dropped(key, "a sensing for no robot of this mission",
                               f"a sensing for {request.robot_id!r}, which is no robot of this mission")
            return None
        range_m = request.range_m
        if range_m > own_range_m:
            self.count_dropped(key, f"a sensing range beyond {request.robot_id}'s {own_range_m:g} m",
                               f"a sensing range of {range_m:g} m for {request.robot_id}, whose sensors reach "
                               f"{own_range_m:g} m: answered for {own_range_m:g} m")
            range_m = own_range_m
        misplaced = self._not_where_it_is(request.robot_id, request.x_m, request.y_m, "sensing")
        if misplaced:
            self.count_dropped(key, f"a sensing for {request.robot_id} far from its last state",
                               misplaced + ": answered with nothing in sight")
            return NOTHING_IN_SIGHT
        [(waiting, gone)] = self.world.sense(np.array([[request.x_m, request.y_m]]), np.array([range_m]))
        xy, v, age = self._robots_near(request.robot_id, request.x_m, request.y_m)
        people_ids, people_xy = ((), ()) if self.team is None else self.team.people_near(
            request.robot_id, request.x_m, request.y_m)
        return msgspec.structs.replace(sighting_of(self.world, waiting, gone), robots_xy_m=xy, robots_v_m_s=v,
                                       robots_age_s=age, people_ids=people_ids, people_xy_m=people_xy)

    def _robots_near(self, robot_id: str, x_m: float, y_m: float):
        """The other ground robots within NEIGHBOURS_M of (x, y), nearest first: where they last said they were,
        their velocity then, and how old that is (what a robot's own collision reflex keeps clear of; flying
        robots are above the ground ones). A state is up to a decision tick old: the reflex keeps clear of both
        where the robot was and where it would be had it gone on (vehicles/ugv/kinematic.py)."""
        now = self.clock.now_s()
        near = []
        for other, s in self.states.items():
            if other == robot_id or s.z_m > 1.0:
                continue
            d = math.hypot(s.x_m - x_m, s.y_m - y_m)
            if d <= NEIGHBOURS_M:
                near.append((d, (s.x_m, s.y_m), (s.vx_m_s, s.vy_m_s), max(0.0, now - s.stamp_s)))
        near.sort(key=lambda n: n[0])
        return tuple(n[1] for n in near), tuple(n[2] for n in near), tuple(n[3] for n in near)

    def _on_rule(self, key: str, r: RuleRequest) -> RuleReply:
        if self.ended is not None:
            return RuleReply(False, "the mission is over")  # the score is final: nothing counts after the end
        wrong_key = rule_key_refusal(key, r)
        if wrong_key:
            self.count_dropped(key, "a rule asked on another robot's key", wrong_key)
            return RuleReply(False, wrong_key)
        if r.robot_id not in self.robot_ids:
            return RuleReply(False, f"unknown robot {r.robot_id!r}")
        if not (math.isfinite(r.x_m) and math.isfinite(r.y_m)):
            return RuleReply(False, "position is not finite")
        if self.team is not None and r.robot_id in self.team.failed:
            return RuleReply(False, f"{r.robot_id} has failed")
        misplaced = self._not_where_it_is(r.robot_id, r.x_m, r.y_m, r.rule)
        if misplaced:
            self.count_dropped(key, f"{r.rule} for {r.robot_id} far from its last state", misplaced)
            return RuleReply(False, misplaced)
        result = apply_rule(self._rules, r)
        return RuleReply(result.ok, result.reason, result.count)

    def _not_where_it_is(self, robot_id: str, x_m: float, y_m: float, what: str) -> str:
        """Why ``what`` (a rule, a sensing) asked for ``robot_id`` at (x, y) cannot be where that robot is ("" when
        it can): farther from its last state than it could have gone since. Its states come only from its own
        key, and under the mission's access rules only from its own process's login, so another login asking
        for it from elsewhere is refused; one asking from where it stands is not (the request names no login)."""
        state = self.states.get(robot_id)
        if state is None or not (math.isfinite(state.x_m) and math.isfinite(state.y_m)):
            return ""
        age_s = max(0.0, self.clock.now_s() - state.stamp_s)
        reach_m = self.scenario.world.reach_m + FASTEST_ROBOT_M_S * (age_s + 1.0)
        d_m = math.hypot(x_m - state.x_m, y_m - state.y_m)
        if d_m <= reach_m:
            return ""
        return (f"{what} at ({x_m:.1f}, {y_m:.1f}) is {d_m:.0f} m from where {robot_id}'s last state put it "
                f"({state.x_m:.1f}, {state.y_m:.1f}, {age_s:.1f} s ago)")

    # -- what the robots publish ----------------------------------------------------------------------------

    def _on_state(self, key: str, state: RobotState) -> None:
        if state.robot_id in self.robot_ids and key == keys.robot_state(state.robot_id):
            self.states[state.robot_id] = state
            if self.team is not None and self.ended is None:
                self.team.on_state(state)

    def _on_ack(self, key: str, ack: Ack) -> None:
        if ack.robot_id not in self.robot_ids or key != keys.robot_ack(ack.robot_id):
            # as for states: an ack counts only from its robot's own key, or one node could answer (and be
            # counted in results.json as obeying) for another
            why = ("which is no robot of this mission" if ack.robot_id not in self.robot_ids
                   else "which is not the robot of this key")
            self.count_dropped(key, f"an ack for a robot {why}", f"an ack for {ack.robot_id!r}, {why}")
            return
        # into the file only: the ack itself is on the bus already (robot/<id>/ack), and a command to fifty robots
        # would otherwise put a hundred more messages on the router while the acks are on their way to the operator
        self.log_event(ack_event(ack, self.clock.now_s()), publish=False)

    def _refuse_request(self, key: str, request: HumanRequest) -> None:
        """A request for a person in a mission that has none: refused on the reply key of the id it was asked
        on, so that whoever asked learns why instead of waiting (as the people's side does for a stranger)."""
        asked = key.split("/")[1]
        reason = f"this mission has no people (scenario {self.scenario.name} lists none in [[humans]])"
        self._event("request_refused", robot_id=request.human_id,
                    detail=f"{request.request_id} ({request.kind}): {reason}")
        self.bus.publish(keys.human_reply(asked), RequestStatus(request_id=request.request_id,
                                                                human_id=request.human_id, status="refused",
                                                                reason=reason, stamp_s=self.clock.now_s()))

    def _on_others_event(self, key: str, envelope) -> None:
        """What other nodes say on the log (the launcher's count of refused commands, a robot's word) goes into
        the mission log too; the service's own events are in it already."""
        if envelope.sender != "world" and isinstance(envelope.data, MissionEvent) and self.log is not None:
            self.log.append(envelope.data)

    def _announce_conflicts(self) -> None:
        movers = [s for s in self.states.values()
                  if s.body_mode == "moving" and math.hypot(s.vx_m_s, s.vy_m_s) > 0 and math.isfinite(s.x_m)]
        if len(movers) < 2:
            return
        speed = np.array([math.hypot(s.vx_m_s, s.vy_m_s) for s in movers])
        heading = np.array([(s.vx_m_s, s.vy_m_s) for s in movers]) / speed[:, None]
        groups = self.monitor.detect([s.robot_id for s in movers], np.array([(s.x_m, s.y_m) for s in movers]),
                                     heading, speed, np.array([s.energy_fraction for s in movers]))
        self.monitor.announce(groups)

    # -- the log ------------------------------------------------------------------------------------------

    def _event(self, event: str, **fields) -> None:
        self.log_event(MissionEvent(event=event, stamp_s=self.clock.now_s(), **fields))

    def log_event(self, record: MissionEvent, publish: bool = True) -> None:
        """Into the mission log, and (with ``publish``) out on ``log``."""
        if self.log is not None:
            self.log.append(record)
        if publish:
            self.bus.publish(keys.LOG, record)

    def resume(self, events: list[MissionEvent]) -> None:
        """Rebuild the state a killed service had from its log (its events, in order)."""
        w = self.world
        for e in events:
            if e.event == "pick_up":
                for v in e.victims:
                    w.status[v] = VictimStatus.CARRIED
                    w.discovered[v] = True
                    self.carried_by[v] = e.robot_id
            elif e.event == "supply":
                for v in e.victims:
                    w.supplied[v] = True
                    w.discovered[v] = True
                    w.supplies += 1
            elif e.event == "drop_off":
                for v in e.victims:
                    w.status[v] = VictimStatus.RESCUED
                    self.carried_by.pop(v, None)
                w.rescued += e.count
                if e.count:
                    self.rescued_by[e.robot_id] = self.rescued_by.get(e.robot_id, 0) + e.count
            elif e.event == "recharge":
                w.recharges += 1
            elif e.event == "dropped":
                for v in e.victims:
                    w.status[v] = VictimStatus.WAITING
                    self.carried_by.pop(v, None)
                    if e.detail:
                        x, y = (float(p) for p in e.detail.split(","))
                        w.victims_xy[v] = (x, y)
            elif e.event == "mission_start" and self.start is None:
                start = MissionStart(**json.loads(e.detail))
                self.start = start
        self._event("resumed", detail=f"{len(events)} events")


class _ServiceRules:
    """The rules as the world service applies them (a :class:`hrt.world_port.WorldPort` for
    :func:`hrt.world_port.apply_rule`): on its world, with its bookkeeping (who carries which victim, who
    rescued how many) and each applied rule's event in the mission log."""

    def __init__(self, service: WorldService) -> None:
        self.service = service
        self.world = service.world
        self.constants = service.constants

    def pick_up(self, robot_id: str, xy: np.ndarray, victim: int, load: int, capacity: int) -> RuleResult:
        result = self.world.pick_up(xy, victim, load, capacity)
        if result.ok:
            self.service.carried_by[victim] = robot_id
            self.service._event("pick_up", robot_id=robot_id, victims=(victim,))
        return result

    def supply(self, robot_id: str, xy: np.ndarray, victim: int, resources_left: int) -> RuleResult:
        result = self.world.supply(xy, victim, resources_left)
        if result.ok:
            self.service._event("supply", robot_id=robot_id, victims=(victim,))
        return result

    def drop_off(self, robot_id: str, xy: np.ndarray, victims: list[int]) -> RuleResult:
        # only victims the world has on board this robot count: one already delivered, or put down when the
        # world thought the robot gone, is not rescued twice
        service, w = self.service, self.world
        mine = [v for v in victims if service.carried_by.get(v) == robot_id]
        if not victims:
            return RuleResult(False, "nothing to drop off")
        if not w.in_place(w.spec.shelter, xy):
            return RuleResult(False, "not at the shelter")
        result = w.drop_off(xy, mine) if mine else RuleResult(True, count=0)
        if result.ok:
            for v in mine:
                service.carried_by.pop(v, None)
            if result.count:
                service.rescued_by[robot_id] = service.rescued_by.get(robot_id, 0) + result.count
            service._event("drop_off", robot_id=robot_id, victims=tuple(mine), count=result.count)
        return result

    def restock(self, robot_id: str, xy: np.ndarray) -> RuleResult:
        result = self.world.restock(xy)
        if result.ok:
            self.service._event("restock", robot_id=robot_id)
        return result

    def may_recharge(self, robot_id: str, xy: np.ndarray) -> RuleResult:
        result = self.world.may_recharge(xy)
        if result.ok:
            self.service._event("recharge", robot_id=robot_id)
        return result

    def hand_over(self, robot_id: str, xy: np.ndarray, human_id: str, units: int) -> RuleResult:
        team = self.service.team
        if team is None:
            return RuleResult(False, "no person in this mission")
        if not 1 <= units <= 1000:
            return RuleResult(False, f"hand_over needs 1..1000 units, got {units}")
        ok, reason = team.hand_over(float(xy[0]), float(xy[1]), human_id, units)
        if ok:
            self.service._event("hand_over", robot_id=robot_id, detail=f"{units} unit(s) to {human_id}", count=units)
        return RuleResult(ok, reason)
