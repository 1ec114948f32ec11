"""The human side of a lockstep trial: people, their requests, the needs arbiter, scripted faults and walks, and
the monitor of how close robots come to people.

A :class:`hrt.runner.Trial` of a scenario that uses the arbiter (:attr:`hrt.scenario.Scenario.uses_arbiter`) owns
one :class:`TeamSession`; the paper's scenarios have none, so their trials run exactly as before. What it does
in one decision tick (the runner calls it at the start and at the end of :meth:`hrt.runner.Trial.decide`):

* start: links come back, scripted faults, walks and requests fall due, each person's policy decides (and may
  ask for help), and every robot is told where the people are;
* the bus delivers requests: each is refused with a reason (``human/<id>/reply``) or accepted and queued;
* end: what robots said of their tasks (served, failed) is taken in; if anything happened that the teams must
  answer (a request, a served one, a fault, a person in danger, an operator's order to a tasked robot), the
  needs arbiter decides, and its orders, team assignment and records go out on the bus.

Faults: ``fail`` stops the robot for good (its body in FAULT, its brain no longer ticks; victims on board are left
where it stopped, waiting again, and everything it owned in its team's market is freed); ``drain`` leaves its
battery at ``energy_fraction``; ``link`` cuts it off the bus (nothing it publishes goes out, nothing reaches it)
for ``duration_s``. Every event and every arbiter record is kept in :attr:`TeamSession.log` and
:attr:`TeamSession.records`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt import keys
from hrt.arbiter import (HUMAN_REQUEST, HUMAN_SAFETY, Arbiter, MissionModel, RobotTable, Task, capabilities_of)
from hrt.bus import Bus, Callback, Subscription
from hrt.humans import HumanCrew
from hrt.kinematics import CHARGING, FAULT
from hrt.messages import (ArbiterRecord, HumanRequest, MissionEvent, RequestStatus, TaskOrder, TeamAssignment)
from hrt.mission_script import Close, Outcome, RequestTimes, check, largest_asserted_distance
from hrt.operator import NONE
from hrt.scenario import request_refusal
from hrt.team_formation import Candidate
from hrt.world import VictimStatus


class LinkBus:
    """A robot's view of the bus through its radio: what it publishes is dropped while its link is down."""

    def __init__(self, bus: Bus, up) -> None:
        self._bus = bus
        self._up = up

    def publish(self, key: str, payload) -> None:
        if self._up():
            self._bus.publish(key, payload)

    def subscribe(self, key_expr: str, callback: Callback, with_envelope: bool = False) -> Subscription:
        return self._bus.subscribe(key_expr, callback, with_envelope)

    def __getattr__(self, name: str):
        return getattr(self._bus, name)


@dataclass
class OpenRequest:
    request: HumanRequest
    victim: int | None
    times: RequestTimes


class TeamSession:
    def __init__(self, trial) -> None:
        self.trial = trial
        scenario, world = trial.scenario, trial.world
        self.scenario = scenario
        self.world = world
        self.fleet = trial.fleet
        self.bus = trial.bus
        self.clock = trial.clock
        self.rule = scenario.human_safety
        self.crew = HumanCrew(scenario.humans, world, self.rule)
        n = len(self.fleet)
        self.alive = np.ones(n, dtype=bool)
        self.linked = np.ones(n, dtype=bool)
        self._link_until: dict[int, float] = {}
        self.log: list[MissionEvent] = []
        self.records: list[ArbiterRecord] = []
        self.requests: dict[str, OpenRequest] = {}
        self.request_times: list[RequestTimes] = []
        self.refused: list[RequestStatus] = []
        self.modes: dict[str, list[tuple[float, str]]] = {}
        self._last_mode: dict[str, str] = {}
        self._triggers: list[str] = []
        self._walks = list(scenario.walks)
        self._faults = sorted(scenario.faults, key=lambda f: f.at_s)
        self._scripted = sorted(enumerate(scenario.requests), key=lambda kr: kr[1].at_s)
        self._danger: set[str] = set()
        self.zones = {z.name: z.rect for z in scenario.zones}
        # the monitor: how close robots come to people, and how fast they go there
        self.watch_m = largest_asserted_distance(scenario.assertions, self.rule.caution_m)
        self.close: list[Close] = []
        self.closest_m = math.inf
        self.speed_at_closest = 0.0
        self.breaches = 0  # physics steps at which a robot was within caution_m of a person faster than the limit
        world_spec = scenario.world
        obstacles = world_spec.obstacles
        from hrt.crew import berths

        shelter, _ = berths(scenario)
        self.candidates = [Candidate(rid, kind, scenario.robots.kind(kind).sensing_range_m, float(shelter[i, 0]),
                                     float(shelter[i, 1])) for i, (rid, kind) in enumerate(scenario.roster())]
        self.arbiter = Arbiter(
            MissionModel(n_obstacles=obstacles.count, c_m=obstacles.coefficient, t_c_s=obstacles.tackle_time_s,
                         e_c_fraction=obstacles.tackle_energy_percent / 100.0,
                         charger_xy=(world_spec.charger.x_m, world_spec.charger.y_m),
                         shelter_xy=(world_spec.shelter.x_m, world_spec.shelter.y_m),
                         rescue_area=world_spec.rescue_area, duration_s=scenario.simulation.duration_s,
                         cooperative=scenario.cooperative),
            self.candidates, capabilities_of(scenario), recharge_below=trial.thresholds.recharge_below)

    # -- start ---------------------------------------------------------------------------------------------

    def start_assignment(self) -> TeamAssignment:
        """The teams at mission time zero (before any brain exists)."""
        decision = self.arbiter.decide(0.0, self._robot_table(initial=True), self._tasks(), "start")
        self._take(decision.records)
        return decision.assignment

    def attach(self) -> None:
        """Plug the brains in: the rule they owe people, their radio, the routes of tasks, requests and replies."""
        trial = self.trial
        look_ahead = trial.scenario.simulation.decision_dt_s
        for i, brain in enumerate(trial.brains):
            brain.keep_people_safe(self.rule, self.crew.max_speed_m_s, look_ahead, people_port=self.crew,
                                   hazards=self.scenario.world.hazards)
            brain.bus = LinkBus(self.bus, lambda i=i: bool(self.linked[i]))
        self.bus.subscribe(keys.ALL_TASKS, self._route_task)
        self.bus.subscribe(keys.ALL_HUMAN_REQUESTS, self._on_request)
        self.bus.subscribe(keys.ALL_HUMAN_REPLIES, self._on_reply)

    def reaches(self, index: int) -> bool:
        """The robot's radio is up (what reaches the bus reaches it)."""
        return bool(self.linked[index])

    def ticks(self, index: int) -> bool:
        return bool(self.alive[index])

    # -- one decision tick ---------------------------------------------------------------------------------

    def before_decide(self) -> None:
        now = self.clock.now_s()
        for i, until in list(self._link_until.items()):
            if until <= now + 1e-9:
                del self._link_until[i]
                self.linked[i] = True
                self._event("link_up", self.fleet.robot_ids[i], "its link is back")
                self._triggers.append("link")
        while self._faults and self._faults[0].at_s <= now + 1e-9:
            self._fault(self._faults.pop(0), now)
        while self._walks and self._walks[0].at_s <= now + 1e-9:
            walk = self._walks.pop(0)
            self.crew.walk_to(walk.human, walk.x_m, walk.y_m)
            self._event("walk", walk.human, f"walks to ({walk.x_m:g}, {walk.y_m:g})")
        while self._scripted and self._scripted[0][1].at_s <= now + 1e-9:
            k, r = self._scripted.pop(0)
            self.bus.publish(keys.human_request(r.human), HumanRequest(
                request_id=f"script-{k}", human_id=r.human, kind=r.kind, victim=r.victim, zone=r.zone, units=r.units,
                duration_s=r.duration_s, stamp_s=now))
        robots_xy = self.fleet.xy[self.alive]
        pending = {(o.request.human_id, o.request.kind) for o in self.requests.values()}
        for request in self.crew.decide(now, robots_xy, pending):
            self.bus.publish(keys.human_request(request.human_id), request)
        danger = {h.human_id for h in self.crew.humans if h.in_danger}
        if danger != self._danger:
            for hid in sorted(danger - self._danger):
                self._event("danger", hid, "too close to a hazard: needs an escort")
            for hid in sorted(self._danger - danger):
                self._event("safe", hid, "out of the hazard's margin again")
            self._danger = danger
            self._triggers.append("safety")
        people = (tuple(h.human_id for h in self.crew.humans), self.crew.xy)
        for i, brain in enumerate(self.trial.brains):
            if self.alive[i]:
                brain.inbox.people = people
        for human in self.crew.humans:
            self.bus.publish(keys.human_state(human.human_id), self.crew.state(human, now))

    def after_decide(self) -> None:
        """Take in what the robots said of their tasks, note operator orders, and let the arbiter answer."""
        now = self.clock.now_s()
        for i, brain in enumerate(self.trial.brains):
            if brain.task_status:
                for key, status in brain.task_status:
                    if self.linked[i]:
                        self.bus.publish(key, status)
                brain.task_status = []
            mode = brain.orders.mode
            rid = brain.beliefs.robot_id
            if self._last_mode.get(rid, NONE) != mode:
                self.modes.setdefault(rid, []).append((now, mode))
                self._last_mode[rid] = mode
                if any(rid in team for team in self.arbiter.teams.values()) or mode == NONE:
                    self._triggers.append("operator")
            if any(rid in team for team in self.arbiter.teams.values()) and self.fleet.energy[i] < self.arbiter.floor:
                self._triggers.append("drain")
        self.bus.pump()
        waiting = [t for t in list(self.requests) + [f"safety-{h}" for h in self._danger] if t not in self.arbiter.teams]
        if waiting and not self._triggers:
            self._triggers.append("retry")  # a need no team could serve yet is tried again at every decision
        if self._triggers:
            trigger = "+".join(dict.fromkeys(self._triggers))
            self._triggers = []
            decision = self.arbiter.decide(now, self._robot_table(), self._tasks(), trigger)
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
                self.trial.assignment = decision.assignment
                self.bus.publish(keys.ASSIGNMENT, decision.assignment)
                for i, brain in enumerate(self.trial.brains):
                    if self.linked[i]:
                        brain.on_assignment(decision.assignment)
            self._take(decision.records)
            self.bus.pump()

    def step(self, dt_s: float) -> None:
        """After a physics step of the fleet: people walk, and the monitor measures how close robots came."""
        now = self.clock.now_s()
        self.crew.step(dt_s, now)
        if not len(self.crew):
            return
        people = self.crew.xy
        rxy = self.fleet.xy
        d = np.hypot(rxy[:, None, 0] - people[None, :, 0], rxy[:, None, 1] - people[None, :, 1])
        d[~self.alive] = np.inf
        speed = np.hypot(self.fleet.velocity[:, 0], self.fleet.velocity[:, 1])
        r, h = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[r, h] < self.closest_m:
            self.closest_m = float(d[r, h])
            self.speed_at_closest = float(speed[r])
        near_r, near_h = np.nonzero(d <= self.watch_m)
        for i, k in zip(near_r.tolist(), near_h.tolist()):
            self.close.append(Close(now + dt_s, self.fleet.robot_ids[i], self.crew.humans[k].human_id,
                                    float(d[i, k]), float(speed[i])))
        breach = (d <= self.rule.caution_m) & (speed[:, None] > self.rule.speed_limit_m_s + 1e-9)
        self.breaches += int(breach.any(axis=1).sum())

    # -- routes --------------------------------------------------------------------------------------------

    def _route_task(self, key: str, order: TaskOrder) -> None:
        brain = self.trial.by_id.get(order.robot_id)
        if brain is None or key.split("/")[1] != order.robot_id:
            return
        i = self.trial.fleet_index[order.robot_id]
        if self.linked[i] and self.alive[i]:
            brain.on_task(order)

    def _refuse(self, request: HumanRequest, reason: str) -> None:
        status = RequestStatus(request_id=request.request_id, human_id=request.human_id, status="refused",
                               reason=reason, stamp_s=self.clock.now_s())
        self.refused.append(status)
        self._event("request_refused", request.human_id, f"{request.request_id} ({request.kind}): {reason}")
        if request.human_id in self.crew.by_id:
            self.bus.publish(keys.human_reply(request.human_id), status)

    def _on_request(self, key: str, request: HumanRequest) -> None:
        if not isinstance(request, HumanRequest):
            return
        now = self.clock.now_s()
        if request.human_id not in self.crew.by_id or key.split("/")[1] != request.human_id:
            self._refuse(request, f"unknown person {request.human_id!r}")
            return
        if request.request_id in self.requests or any(t.request_id == request.request_id for t in self.request_times):
            self._refuse(request, f"request id {request.request_id!r} already used")
            return
        reason = request_refusal(self.scenario, request.kind, request.victim, request.zone)
        victim = request.victim
        if not reason and request.kind == "supplies" and request.units < 1:
            reason = f"units must be at least 1, got {request.units}"
        if not reason and request.kind == "escort" and not (math.isfinite(request.duration_s) and request.duration_s > 0):
            reason = f"duration_s must be a positive number of seconds, got {request.duration_s}"
        if not reason and request.kind == "carry":
            if victim is None:
                victim = self._nearest_waiting(request.human_id)
                if victim is None:
                    reason = "no waiting victim to carry"
            elif self.world.status[victim] != VictimStatus.WAITING:
                reason = f"victim {victim} is not waiting (already carried or rescued)"
            elif self.world.held[victim]:
                reason = f"victim {victim} needs a medic first"
        if reason:
            self._refuse(request, reason)
            return
        times = RequestTimes(request.request_id, request.human_id, request.kind, now)
        self.request_times.append(times)
        self.requests[request.request_id] = OpenRequest(request, victim, times)
        if victim is not None:
            for market in self.trial.markets.values():
                market.set_aside("carry", victim, f"request:{request.request_id}")
            self.crew.step_back(request.human_id, self.world.victims_xy[victim])
        self._event("request", request.human_id, f"{request.request_id}: {request.kind}"
                    + (f" victim {victim}" if victim is not None else "") + (f" zone {request.zone}" if request.zone else ""))
        self.bus.publish(keys.human_reply(request.human_id), RequestStatus(
            request_id=request.request_id, human_id=request.human_id, status="accepted", stamp_s=now))
        self._triggers.append("request")

    def _on_reply(self, key: str, status: RequestStatus) -> None:
        if not isinstance(status, RequestStatus) or status.status not in ("served", "failed"):
            return
        open_request = self.requests.get(status.request_id)
        if open_request is None:
            return
        served = status.status == "served"
        if not served and open_request.victim is not None and self.world.status[open_request.victim] != VictimStatus.WAITING:
            served = True  # another robot carried it: what the person asked for is done
        if served:
            open_request.times.served_s = status.stamp_s
            self._event("request_served", status.robots[0] if status.robots else "",
                        f"{status.request_id} ({open_request.request.kind} for {open_request.request.human_id})")
        else:
            self._event("request_failed", status.robots[0] if status.robots else "", f"{status.request_id}: {status.reason}")
        del self.requests[status.request_id]
        for market in self.trial.markets.values():
            market.forget(f"request:{status.request_id}")
        self._triggers.append("served" if served else "failed")

    # -- the arbiter's inputs ------------------------------------------------------------------------------

    def _robot_table(self, initial: bool = False) -> RobotTable:
        fleet = self.fleet
        brains = getattr(self.trial, "brains", None)
        n = len(fleet)
        if initial or not brains:
            scenario = self.scenario
            specs = [scenario.robots.kind(k) for k in fleet.kinds]
            speed = np.array([scenario.speed_m_s(k) for k in fleet.kinds])
            room = np.array([s.capacity for s in specs], dtype=float)
            resources = np.array([s.resources for s in specs], dtype=float)
            free = np.ones(n, dtype=bool)
        else:
            speed = np.array([b.beliefs.speed_m_s for b in brains])
            room = np.array([b.beliefs.capacity - len(b.beliefs.load) for b in brains], dtype=float)
            resources = np.array([b.beliefs.resources_left for b in brains], dtype=float)
            free = (fleet.mode != CHARGING) & np.array([b.orders.mode == NONE for b in brains])
        return RobotTable(ids=list(fleet.robot_ids), kinds=list(fleet.kinds), xy=fleet.xy.copy(),
                          energy=fleet.energy.copy(), speed_m_s=speed, room=room, resources=resources,
                          sensing_m=self.trial.sensing_range_m.copy(), energy_per_m=fleet.energy_per_m.copy(),
                          alive=self.alive.copy(), linked=self.linked.copy(), free=free)

    def _tasks(self) -> list[Task]:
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

    def _nearest_waiting(self, human_id: str) -> int | None:
        ids = np.flatnonzero(self.world.available())
        if not len(ids):
            return None
        d = np.hypot(*(self.world.victims_xy[ids] - self.crew.by_id[human_id].xy).T)
        return int(ids[np.lexsort((ids, d))[0]])

    # -- faults --------------------------------------------------------------------------------------------

    def _fault(self, fault, now: float) -> None:
        i = self.trial.fleet_index[fault.robot]
        brain = self.trial.brains[i]
        if fault.kind == "fail":
            if not self.alive[i]:
                return
            self.alive[i] = False
            self.fleet.mode[i] = FAULT
            self.fleet.goal[i] = self.fleet.xy[i]
            # the victims it carried are left beside it (towards the shelter), where another robot can reach them
            # without coming inside the safety distance of the robot that stopped
            here = self.fleet.xy[i].copy()
            shelter = np.array([self.scenario.world.shelter.x_m, self.scenario.world.shelter.y_m])
            way = shelter - here
            norm = float(np.hypot(*way))
            way = way / norm if norm > 1e-9 else np.array([0.0, -1.0])
            beside = here + way * (self.scenario.simulation.safety_distance_m + self.scenario.world.reach_m)
            down = self.world.put_down(list(brain.beliefs.load), beside)
            brain.beliefs.load = []
            brain.task = None
            for market in self.trial.markets.values():
                market.forget(fault.robot)
                if down:
                    market.reopen("carry", down)
            # a carry request for a victim it had on board is served by another robot now: keep it set aside
            for rid, o in self.requests.items():
                if o.victim in down:
                    for market in self.trial.markets.values():
                        market.set_aside("carry", o.victim, f"request:{rid}")
            self._event("fault", fault.robot, "failed" + (f"; victims {down} left beside it" if down else ""),
                        victims=tuple(down))
            self._triggers.append("failure")
        elif fault.kind == "drain":
            self.fleet.energy[i] = min(float(self.fleet.energy[i]), fault.energy_fraction)
            self._event("fault", fault.robot, f"battery drained to {fault.energy_fraction:.2f}")
            self._triggers.append("drain")
        else:
            self.linked[i] = False
            if fault.duration_s is not None:
                self._link_until[i] = now + fault.duration_s
            self._event("fault", fault.robot, "link down" + (f" for {fault.duration_s:g} s" if fault.duration_s else ""))
            self._triggers.append("link")

    # -- the log -------------------------------------------------------------------------------------------

    def _event(self, event: str, who: str, detail: str, victims: tuple[int, ...] = ()) -> None:
        entry = MissionEvent(event=event, stamp_s=self.clock.now_s(), robot_id=who, victims=victims, detail=detail)
        self.log.append(entry)
        self.bus.publish(keys.LOG, entry)

    def _take(self, records: list[ArbiterRecord]) -> None:
        for record in records:
            self.records.append(record)
            self.bus.publish(keys.ARBITER, record)

    # -- the outcome ---------------------------------------------------------------------------------------

    def outcome(self) -> Outcome:
        return Outcome(duration_s=self.clock.now_s(), rescued=int(self.world.rescued), modes=self.modes,
                       close=self.close, requests=self.request_times)

    def verdicts(self):
        outcome = self.outcome()
        return [check(a, outcome) for a in self.scenario.assertions]
