"""The human side of a mission's team: the people, their requests, and what the needs arbiter is asked and answers.

One :class:`HumanSide` serves both modes: the lockstep :class:`hrt.team_session.TeamSession` and the live
:class:`hrt.live_team.LiveTeam` (hosted by the world service). What it owns, whoever hosts it:

* the people (a :class:`hrt.humans.HumanCrew` over the mission's :class:`hrt.world.World`), the scenario's walks
  and scripted requests as they fall due, each person's own policy, and who is in danger;
* requests (``human/<id>/request``, from anyone): each is refused with a reason on ``human/<id>/reply`` or
  accepted and kept open (a victim asked for is set aside in the teams' markets, so no market sends a robot
  after it) until a robot says it was served or failed;
* the arbiter's needs (:meth:`tasks`: people in danger, then open requests in the order they were made), the
  triggers gathered since its last decision, and :meth:`arbitrate`: the arbiter decides, and its task orders
  (``robot/<id>/task``), ``assigned`` replies, team assignment (``team/assignment``) and records
  (``team/arbiter``) go out on the bus.

What differs between the modes stays with the host: the robots as the arbiter sees them (a
:class:`hrt.arbiter.RobotTable` from the fleet and brains, or from published states and liveliness), faults,
where mission events go (``emit``), and what else an assignment changes (``on_assignment``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import msgspec
import numpy as np

from hrt import keys
from hrt.arbiter import (HUMAN_REQUEST, HUMAN_SAFETY, Arbiter, Decision, MissionModel, RobotTable, Task,
                         capabilities_of)
from hrt.bus import Bus
from hrt.clock import Clock
from hrt.humans import HumanCrew
from hrt.messages import (
    REQUEST_FIELD_KIND, ArbiterRecord, HumanRequest, MissionEvent, RequestStatus, TaskOrder, TeamAssignment,
)
from hrt.mission_script import Close, RequestTimes, option_refusal
from hrt.scenario import Scenario, request_refusal
from hrt.team_formation import Candidate
from hrt.world import VictimStatus, World

_REQUEST_DEFAULTS = {f.name: f.default for f in msgspec.structs.fields(HumanRequest)}


def _option_of_another_kind(request: HumanRequest) -> str:
    """Why ``request`` carries an option of another kind of request ("" when it does not), as a scenario file and
    the console are told. A decoded message cannot tell a field left out from one given its default, so only an
    option that differs from its default counts (a default one asks for nothing)."""
    for name, owner in REQUEST_FIELD_KIND.items():
        if owner != request.kind and getattr(request, name) != _REQUEST_DEFAULTS[name]:
            return option_refusal(name, request.kind, REQUEST_FIELD_KIND)
    return ""


def arbiter_for(scenario: Scenario, recharge_below: float) -> Arbiter:
    """The needs arbiter of a scenario: the paper's model of its map, every robot of its roster from its berth."""
    from hrt.crew import berths

    world_spec = scenario.world
    obstacles = world_spec.obstacles
    shelter, _ = berths(scenario)
    candidates = [Candidate(rid, kind, scenario.robots.kind(kind).sensing_range_m, float(shelter[i, 0]),
                            float(shelter[i, 1])) for i, (rid, kind) in enumerate(scenario.roster())]
    return Arbiter(
        MissionModel(n_obstacles=obstacles.count, c_m=obstacles.coefficient, t_c_s=obstacles.tackle_time_s,
                     e_c_fraction=obstacles.tackle_energy_percent / 100.0,
                     charger_xy=(world_spec.charger.x_m, world_spec.charger.y_m),
                     shelter_xy=(world_spec.shelter.x_m, world_spec.shelter.y_m),
                     rescue_area=world_spec.rescue_area, duration_s=scenario.simulation.duration_s,
                     cooperative=scenario.cooperative),
        candidates, capabilities_of(scenario), recharge_below=recharge_below)


@dataclass
class OpenRequest:
    request: HumanRequest
    victim: int | None
    times: RequestTimes
    failures: int = 0  # times a robot said it failed and another team was formed (``retry_failed``)


MAX_RETRIES = 3  # a request a robot failed is given to another team at most this many times (``retry_failed``)


class HumanSide:
    def __init__(self, scenario: Scenario, world: World, bus: Bus, clock: Clock, arbiter: Arbiter,
                 markets: dict, emit: Callable[[MissionEvent], None], retry_failed: bool = False) -> None:
        self.scenario = scenario
        # a request a robot failed stays open for another team (up to MAX_RETRIES): live, the arbiter sees the
        # robots up to a state period late (one that just took a victim of its own is full when it gets there);
        # the lockstep runner sees them exactly and closes a failed request
        self.retry_failed = retry_failed
        self.world = world
        self.bus = bus
        self.clock = clock
        self.arbiter = arbiter
        self.markets = markets  # team -> hrt.negotiation.TaskMarket (the host's; it may add teams)
        self.emit = emit
        self.rule = scenario.human_safety
        self.crew = HumanCrew(scenario.humans, world, self.rule)
        self.records: list[ArbiterRecord] = []
        self.requests: dict[str, OpenRequest] = {}
        self.request_times: list[RequestTimes] = []
        self.refused: list[RequestStatus] = []
        self.triggers: list[str] = []
        self.danger: set[str] = set()
        self.zones = {z.name: z.rect for z in scenario.zones}
        self._walks = sorted(scenario.walks, key=lambda w: w.at_s)  # stable: walks at one time in file order
        self._scripted = sorted(enumerate(scenario.requests), key=lambda kr: kr[1].at_s)

    # -- what falls due, what people do ------------------------------------------------------------------

    def walks_due(self, now: float) -> None:
        while self._walks and self._walks[0].at_s <= now + 1e-9:
            walk = self._walks.pop(0)
            self.crew.walk_to(walk.human, walk.x_m, walk.y_m)
            self.event("walk", walk.human, f"walks to ({walk.x_m:g}, {walk.y_m:g})")

    def requests_due(self, now: float) -> None:
        """The scenario's scripted requests whose time has come, published as any request would be."""
        while self._scripted and self._scripted[0][1].at_s <= now + 1e-9:
            k, r = self._scripted.pop(0)
            self.bus.publish(keys.human_request(r.human), HumanRequest(
                request_id=f"script-{k}", human_id=r.human, kind=r.kind, victim=r.victim, zone=r.zone, units=r.units,
                duration_s=r.duration_s, stamp_s=now))

    def people_decide(self, now: float, robots_xy: np.ndarray) -> None:
        """Each person's policy (its requests go on the bus), and who is in danger now (a change triggers)."""
        pending = {(o.request.human_id, o.request.kind) for o in self.requests.values()}
        for request in self.crew.decide(now, robots_xy, pending):
            self.bus.publish(keys.human_request(request.human_id), request)
        danger = {h.human_id for h in self.crew.humans if h.in_danger}
        if danger != self.danger:
            for hid in sorted(danger - self.danger):
                self.event("danger", hid, "too close to a hazard: needs an escort")
            for hid in sorted(self.danger - danger):
                self.event("safe", hid, "out of the hazard's margin again")
            self.danger = danger
            self.triggers.append("safety")

    def publish_states(self, now: float) -> None:
        for human in self.crew.humans:
            self.bus.publish(keys.human_state(human.human_id), self.crew.state(human, now))

    @property
    def people(self) -> tuple[tuple[str, ...], np.ndarray]:
        """(ids, (H, 2) positions) of every person, in crew order."""
        return tuple(h.human_id for h in self.crew.humans), self.crew.xy

    # -- requests and replies ----------------------------------------------------------------------------

    def refuse(self, request: HumanRequest, reason: str, asked: str | None = None) -> None:
        """Refused with the reason, on the reply key of the person it was asked for (``asked``: the id in the key
        it came on; a person the mission does not have hears it there too, so whoever asked learns why)."""
        status = RequestStatus(request_id=request.request_id, human_id=request.human_id, status="refused",
                               reason=reason, stamp_s=self.clock.now_s())
        self.refused.append(status)
        self.event("request_refused", request.human_id, f"{request.request_id} ({request.kind}): {reason}")
        self.bus.publish(keys.human_reply(asked if asked is not None else request.human_id), status)

    def on_request(self, key: str, request: HumanRequest) -> None:
        """A request on ``human/<id>/request``: refused with the reason, or accepted and kept open."""
        if not isinstance(request, HumanRequest):
            return
        now = self.clock.now_s()
        asked = key.split("/")[1]
        if request.human_id not in self.crew.by_id or asked != request.human_id:
            self.refuse(request, f"unknown person {request.human_id!r}" if asked == request.human_id else
                        f"a request for {request.human_id!r} on {asked!r}'s key", asked)
            return
        if not request.request_id:
            self.refuse(request, "a request needs a request id (its replies are known by it)")
            return
        if request.request_id in self.requests or any(t.request_id == request.request_id for t in self.request_times):
            self.refuse(request, f"request id {request.request_id!r} already used")
            return
        reason = _option_of_another_kind(request) or request_refusal(self.scenario, request.kind, request.victim,
                                                                    request.zone)
        victim = request.victim
        if not reason and request.kind == "supplies" and request.units < 1:
            reason = f"units must be at least 1, got {request.units}"
        if not reason and request.kind == "escort" and not (math.isfinite(request.duration_s) and request.duration_s > 0):
            reason = f"duration_s must be a positive number of seconds, got {request.duration_s}"
        if not reason and request.kind == "carry":
            if victim is None:
                victim = self.nearest_waiting(request.human_id)
                if victim is None:
                    reason = "no waiting victim to carry"
            elif self.world.status[victim] != VictimStatus.WAITING:
                reason = f"victim {victim} is not waiting (already carried or rescued)"
            elif self.world.held[victim]:
                reason = f"victim {victim} needs a medic first"
        if reason:
            self.refuse(request, reason)
            return
        times = RequestTimes(request.request_id, request.human_id, request.kind, now)
        self.request_times.append(times)
        self.requests[request.request_id] = OpenRequest(request, victim, times)
        if victim is not None:
            for market in self.markets.values():
                market.set_aside("carry", victim, f"request:{request.request_id}")
            self.crew.step_back(request.human_id, self.world.victims_xy[victim])
        self.event("request", request.human_id, f"{request.request_id}: {request.kind}"
                   + (f" victim {victim}" if victim is not None else "") + (f" zone {request.zone}" if request.zone else ""))
        self.bus.publish(keys.human_reply(request.human_id), RequestStatus(
            request_id=request.request_id, human_id=request.human_id, status="accepted", stamp_s=now))
        self.triggers.append("request")

    def on_reply(self, key: str, status: RequestStatus) -> None:
        """A robot's word on a request it served (or failed): the request is closed."""
        if not isinstance(status, RequestStatus) or status.status not in ("served", "failed"):
            return
        open_request = self.requests.get(status.request_id)
        if open_request is None:
            return
        served = status.status == "served"
        if not served and open_request.victim is not None and self.world.status[open_request.victim] != VictimStatus.WAITING:
            served = True  # another robot carried it: what the person asked for is done
        if not served and self.retry_failed and open_request.failures < MAX_RETRIES:
            open_request.failures += 1
            self.event("request_retried", status.robots[0] if status.robots else "",
                       f"{status.request_id}: {status.reason or 'failed'}; another team is formed "
                       f"(try {open_request.failures + 1} of {MAX_RETRIES + 1})")
            for robot in self.arbiter.teams.pop(status.request_id, ()):
                self.bus.publish(keys.robot_task(robot), TaskOrder(order_id=status.request_id, robot_id=robot,
                                                                   kind="none", revision=self.arbiter.revision))
            open_request.times.robots = ()
            self.triggers.append("failed")
            return
        if served:
            open_request.times.served_s = status.stamp_s
            self.event("request_served", status.robots[0] if status.robots else "",
                       f"{status.request_id} ({open_request.request.kind} for {open_request.request.human_id})")
        else:
            self.event("request_failed", status.robots[0] if status.robots else "", f"{status.request_id}: {status.reason}")
        del self.requests[status.request_id]
        for market in self.markets.values():
            market.forget(f"request:{status.request_id}")
        self.triggers.append("served" if served else "failed")

    def keep_set_aside(self, victims: list[int]) -> None:
        """Victims put down again (a robot failed with them on board): those a person asked for stay set aside
        in the markets, for the team the arbiter forms again."""
        for rid, o in self.requests.items():
            if o.victim in victims:
                for market in self.markets.values():
                    market.set_aside("carry", o.victim, f"request:{rid}")

    def nearest_waiting(self, human_id: str) -> int | None:
        ids = np.flatnonzero(self.world.available())
        if not len(ids):
            return None
        d = np.hypot(*(self.world.victims_xy[ids] - self.crew.by_id[human_id].xy).T)
        return int(ids[np.lexsort((ids, d))[0]])

    # -- the arbiter ---------------------------------------------------------------------------------------

    def tasks(self) -> list[Task]:
        """The needs that ask for robots: people in danger, then the open requests in the order they were made."""
        tasks = []
        for human in self.crew.humans:
            if human.in_danger:
                tasks.append(Task(f"safety-{human.human_id}", HUMAN_SAFETY, "escort", human.human_id,
                                  (float(human.xy[0]), float(human.xy[1])), {"speed_m_s": human.spec.speed_m_s}))
        for rid, o in self.requests.items():
            r = o.request
            human = self.crew.by_id[r.human_id]
            here = (float(human.xy[0]), float(human.xy[1]))
            if r.kind == "supplies":
                tasks.append(Task(rid, HUMAN_REQUEST, "supplies", r.human_id, here, {"resources": r.units}, units=r.units))
            elif r.kind == "carry":
                v = self.world.victims_xy[o.victim]
                tasks.append(Task(rid, HUMAN_REQUEST, "carry", r.human_id, (float(v[0]), float(v[1])),
                                  {"capacity": 1}, victim=o.victim))
            elif r.kind == "scout":
                z = self.zones[r.zone]
                tasks.append(Task(rid, HUMAN_REQUEST, "scout", r.human_id,
                                  ((z.x_min_m + z.x_max_m) / 2, (z.y_min_m + z.y_max_m) / 2), {}, zone=z))
            else:
                tasks.append(Task(rid, HUMAN_REQUEST, "escort", r.human_id, here, {"speed_m_s": human.spec.speed_m_s},
                                  duration_s=r.duration_s))
        return tasks

    def start(self, table: RobotTable) -> TeamAssignment:
        """The teams at mission time zero."""
        decision = self.arbiter.decide(0.0, table, self.tasks(), "start")
        self.take(decision.records)
        return decision.assignment

    def arbitrate(self, now: float, table: Callable[[], RobotTable],
                  on_assignment: Callable[[TeamAssignment], None] = lambda a: None) -> Decision | None:
        """If anything happened that the teams must answer (or a need is still unserved), the arbiter decides
        and what it decided goes out on the bus; None when there was nothing to decide."""
        waiting = [t for t in list(self.requests) + [f"safety-{h}" for h in self.danger] if t not in self.arbiter.teams]
        if waiting and not self.triggers:
            self.triggers.append("retry")  # a need no team could serve yet is tried again at every decision
        if not self.triggers:
            return None
        trigger = "+".join(dict.fromkeys(self.triggers))
        self.triggers = []
        decision = self.arbiter.decide(now, table(), self.tasks(), trigger)
        for order in decision.orders:
            self.bus.publish(keys.robot_task(order.robot_id), order)
        for task_id, team in self.arbiter.teams.items():
            open_request = self.requests.get(task_id)
            if open_request is not None and open_request.times.robots != team:
                open_request.times.robots = team
                self.bus.publish(keys.human_reply(open_request.request.human_id), RequestStatus(
                    request_id=task_id, human_id=open_request.request.human_id, status="assigned",
                    robots=team, stamp_s=now))
        if decision.assignment is not None:
            self.bus.publish(keys.ASSIGNMENT, decision.assignment)
            on_assignment(decision.assignment)
        self.take(decision.records)
        return decision

    def take(self, records: list[ArbiterRecord]) -> None:
        for record in records:
            self.records.append(record)
            self.bus.publish(keys.ARBITER, record)

    # -- the log ---------------------------------------------------------------------------------------------

    def event(self, event: str, who: str, detail: str, victims: tuple[int, ...] = ()) -> None:
        self.emit(MissionEvent(event=event, stamp_s=self.clock.now_s(), robot_id=who, victims=victims, detail=detail))


class SafetyMonitor:
    """How close robots come to people, and how fast they go there (what ``human_safe`` is checked against).

    :meth:`observe` takes one sample: the robots' positions and speeds, the people's positions. It keeps every
    robot-person pair within ``watch_m`` (:class:`hrt.mission_script.Close`), the closest pair ever and the
    robot's speed then, and counts the samples at which a robot was within the rule's ``caution_m`` of a person
    faster than its ``speed_limit_m_s`` (:attr:`breaches`).

    Distances are in three dimensions where the robots' heights are given (a live mission's drones): a drone
    cruising 10 m over a person is 10 m from her, one landing beside her is not. People stand on the ground; the
    lockstep runner's robots all move on it, so there the distance is the ground one."""

    def __init__(self, rule, watch_m: float) -> None:
        self.rule = rule
        self.watch_m = watch_m
        self.close: list[Close] = []
        self.closest_m = math.inf
        self.speed_at_closest = 0.0
        self.breaches = 0

    def observe(self, stamp_s: float, robot_ids, rxy: np.ndarray, speed: np.ndarray, alive: np.ndarray,
                human_ids, people: np.ndarray, height_m: np.ndarray | None = None) -> None:
        if not len(people) or not len(rxy):
            return
        d = np.hypot(rxy[:, None, 0] - people[None, :, 0], rxy[:, None, 1] - people[None, :, 1])
        if height_m is not None:
            d = np.hypot(d, np.maximum(height_m, 0.0)[:, None])
        d[~alive] = np.inf
        r, h = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[r, h] < self.closest_m:
            self.closest_m = float(d[r, h])
            self.speed_at_closest = float(speed[r])
        near_r, near_h = np.nonzero(d <= self.watch_m)
        for i, k in zip(near_r.tolist(), near_h.tolist()):
            self.close.append(Close(stamp_s, robot_ids[i], human_ids[k], float(d[i, k]), float(speed[i])))
        breach = (d <= self.rule.caution_m) & (speed[:, None] > self.rule.speed_limit_m_s + 1e-9)
        self.breaches += int(breach.any(axis=1).sum())
