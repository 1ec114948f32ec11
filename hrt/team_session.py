"""The human side of a lockstep trial: people, their requests, the needs arbiter, scripted faults and walks, and
the monitor of how close robots come to people.

What does not need a trial (the people, requests and replies, the arbiter's needs and triggers, publishing what
it decided) is :class:`hrt.human_side.HumanSide`, which the live world service hosts too; this session adds what
is the lockstep trial's own: the robot table from the fleet and the brains, faults played on the fleet, links,
brains told where people are, and the monitor stepped with the physics.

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
for ``duration_s`` (without it, for the rest of the mission). Every event and every arbiter record is kept in
:attr:`TeamSession.log` and :attr:`TeamSession.records`; the log holds what a live mission's log holds
(:mod:`hrt.world_service`): besides the people's and the arbiter's events, each rule the world applied
(``pick_up``, ``supply``, ``drop_off``, ``restock``, ``recharge``: :class:`LoggedRules`) and each robot's answer
to an operator command (``ack``, count 1 when accepted).
"""

from __future__ import annotations

import numpy as np

from hrt import keys
from hrt.arbiter import RobotTable
from hrt.bus import Bus, Callback, Subscription
from hrt.human_side import HumanSide, SafetyMonitor, arbiter_for
from hrt.kinematics import CHARGING, FAULT
from hrt.messages import MissionEvent, TaskOrder, TeamAssignment
from hrt.mission_log import ack_event
from hrt.mission_script import Outcome, check, largest_asserted_distance
from hrt.operator import NONE


class LoggedRules:
    """The trial's World port with each rule it applies put in the session's log, as the world service logs it
    live: the same events with the same fields (``pick_up`` and ``supply`` with the victim, ``drop_off`` with
    the victims and how many were rescued, ``restock``, ``recharge``)."""

    def __init__(self, port, emit, clock) -> None:
        self._port, self._emit, self._clock = port, emit, clock
        self.constants = port.constants

    def _event(self, event: str, robot_id: str, victims: tuple[int, ...] = (), count: int = 0) -> None:
        self._emit(MissionEvent(event=event, stamp_s=self._clock.now_s(), robot_id=robot_id, victims=victims,
                                count=count))

    def sense(self, robot_id: str, xy, range_m: float):
        return self._port.sense(robot_id, xy, range_m)

    def pick_up(self, robot_id: str, xy, victim: int, load: int, capacity: int):
        result = self._port.pick_up(robot_id, xy, victim, load, capacity)
        if result.ok:
            self._event("pick_up", robot_id, (int(victim),))
        return result

    def supply(self, robot_id: str, xy, victim: int, resources_left: int):
        result = self._port.supply(robot_id, xy, victim, resources_left)
        if result.ok:
            self._event("supply", robot_id, (int(victim),))
        return result

    def drop_off(self, robot_id: str, xy, victims: list[int]):
        result = self._port.drop_off(robot_id, xy, victims)
        if result.ok:
            self._event("drop_off", robot_id, tuple(int(v) for v in victims), result.count)
        return result

    def restock(self, robot_id: str, xy):
        result = self._port.restock(robot_id, xy)
        if result.ok:
            self._event("restock", robot_id)
        return result

    def may_recharge(self, robot_id: str, xy):
        result = self._port.may_recharge(robot_id, xy)
        if result.ok:
            self._event("recharge", robot_id)
        return result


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
        n = len(self.fleet)
        self.alive = np.ones(n, dtype=bool)
        self.linked = np.ones(n, dtype=bool)
        self._link_until: dict[int, float] = {}
        self.log: list[MissionEvent] = []
        self.modes: dict[str, list[tuple[float, str]]] = {}
        self._last_mode: dict[str, str] = {}
        self._faults = sorted(scenario.faults, key=lambda f: f.at_s)
        # the monitor: how close robots come to people, and how fast they go there
        self.monitor = SafetyMonitor(self.rule, largest_asserted_distance(scenario.assertions, self.rule.caution_m))
        self.arbiter = arbiter_for(scenario, trial.thresholds.recharge_below)
        self.side = HumanSide(scenario, world, self.bus, self.clock, self.arbiter, {}, self._emit)  # markets: attach
        self.crew = self.side.crew

    # what the people's side keeps (the runner's metrics and `hrt run-mission` read them here)
    records = property(lambda self: self.side.records)
    requests = property(lambda self: self.side.requests)
    request_times = property(lambda self: self.side.request_times)
    refused = property(lambda self: self.side.refused)
    close = property(lambda self: self.monitor.close)
    closest_m = property(lambda self: self.monitor.closest_m)
    speed_at_closest = property(lambda self: self.monitor.speed_at_closest)
    breaches = property(lambda self: self.monitor.breaches)  # physics steps with a robot too fast near a person

    # -- start ---------------------------------------------------------------------------------------------

    def start_assignment(self) -> TeamAssignment:
        """The teams at mission time zero (before any brain exists)."""
        return self.side.start(self._robot_table(initial=True))

    def attach(self) -> None:
        """Plug the brains in: the rule they owe people, their radio, the routes of tasks, requests and replies."""
        trial = self.trial
        look_ahead = trial.scenario.simulation.decision_dt_s
        for i, brain in enumerate(trial.brains):
            brain.keep_people_safe(self.rule, self.crew.max_speed_m_s, look_ahead, people_port=self.crew,
                                   hazards=self.scenario.world.hazards)
            brain.bus = LinkBus(self.bus, lambda i=i: bool(self.linked[i]))
        self.side.markets = trial.markets
        self.bus.subscribe(keys.ALL_TASKS, self._route_task)
        self.bus.subscribe(keys.ALL_HUMAN_REQUESTS, self.side.on_request)
        self.bus.subscribe(keys.ALL_HUMAN_REPLIES, self.side.on_reply)
        self.bus.subscribe(keys.ALL_ACKS, self._on_ack)

    def logged_rules(self, port) -> LoggedRules:
        """``port`` (the trial's World port) with each applied rule in this session's log."""
        return LoggedRules(port, self.log.append, self.clock)  # the log only: nothing in a trial listens on `log`

    def _on_ack(self, key: str, ack) -> None:
        # into the log only, as the world service does live (the ack itself is on the bus already)
        self.log.append(ack_event(ack, self.clock.now_s()))

    def reaches(self, index: int) -> bool:
        """The robot's radio is up (what reaches the bus reaches it)."""
        return bool(self.linked[index])

    def ticks(self, index: int) -> bool:
        return bool(self.alive[index])

    # -- one decision tick ---------------------------------------------------------------------------------

    def before_decide(self) -> None:
        now = self.clock.now_s()
        side = self.side
        for i, until in list(self._link_until.items()):
            if until <= now + 1e-9:
                del self._link_until[i]
                self.linked[i] = True
                self._event("link_up", self.fleet.robot_ids[i], "its link is back")
                side.triggers.append("link")
        while self._faults and self._faults[0].at_s <= now + 1e-9:
            self._fault(self._faults.pop(0), now)
        side.walks_due(now)
        side.requests_due(now)
        side.people_decide(now, self.fleet.xy[self.alive])
        people = side.people
        for i, brain in enumerate(self.trial.brains):
            if self.alive[i]:
                brain.inbox.people = people
        side.publish_states(now)

    def after_decide(self) -> None:
        """Take in what the robots said of their tasks, note operator orders, and let the arbiter answer."""
        now = self.clock.now_s()
        triggers = self.side.triggers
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
                    triggers.append("operator")
            if any(rid in team for team in self.arbiter.teams.values()) and self.fleet.energy[i] < self.arbiter.floor:
                triggers.append("drain")
        self.bus.pump()
        if self.side.arbitrate(now, self._robot_table, self._assigned) is not None:
            self.bus.pump()

    def _assigned(self, assignment: TeamAssignment) -> None:
        self.trial.assignment = assignment
        for i, brain in enumerate(self.trial.brains):
            if self.linked[i]:
                brain.on_assignment(assignment)

    def step(self, dt_s: float) -> None:
        """After a physics step of the fleet: people walk, and the monitor measures how close robots came."""
        now = self.clock.now_s()
        self.crew.step(dt_s, now)
        if not len(self.crew):
            return
        speed = np.hypot(self.fleet.velocity[:, 0], self.fleet.velocity[:, 1])
        self.monitor.observe(now + dt_s, self.fleet.robot_ids, self.fleet.xy, speed, self.alive,
                             [h.human_id for h in self.crew.humans], self.crew.xy)

    # -- routes --------------------------------------------------------------------------------------------

    def _route_task(self, key: str, order: TaskOrder) -> None:
        brain = self.trial.by_id.get(order.robot_id)
        if brain is None or key.split("/")[1] != order.robot_id:
            return
        i = self.trial.fleet_index[order.robot_id]
        if self.linked[i] and self.alive[i]:
            brain.on_task(order)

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
            beside = self.world.beside_stopped_robot(
                self.fleet.xy[i], self.scenario.simulation.safety_distance_m + self.scenario.world.reach_m)
            down = self.world.put_down(list(brain.beliefs.load), beside)
            brain.beliefs.load = []
            brain.task = None
            for market in self.trial.markets.values():
                market.forget(fault.robot)
                if down:
                    market.reopen("carry", down)
            # a carry request for a victim it had on board is served by another robot now: keep it set aside
            self.side.keep_set_aside(down)
            self._event("fault", fault.robot, "failed" + (f"; victims {down} left beside it" if down else ""),
                        victims=tuple(down))
            self.side.triggers.append("failure")
        elif fault.kind == "drain":
            self.fleet.energy[i] = min(float(self.fleet.energy[i]), fault.energy_fraction)
            self._event("fault", fault.robot, f"battery drained to {fault.energy_fraction:.2f}")
            self.side.triggers.append("drain")
        else:
            self.linked[i] = False
            if fault.duration_s is not None:
                self._link_until[i] = now + fault.duration_s
            self._event("fault", fault.robot, "link down" + (f" for {fault.duration_s:g} s" if fault.duration_s else ""))
            self.side.triggers.append("link")

    # -- the log -------------------------------------------------------------------------------------------

    def _event(self, event: str, who: str, detail: str, victims: tuple[int, ...] = ()) -> None:
        self.side.event(event, who, detail, victims)

    def _emit(self, entry: MissionEvent) -> None:
        self.log.append(entry)
        self.bus.publish(keys.LOG, entry)

    # -- the outcome ---------------------------------------------------------------------------------------

    def outcome(self) -> Outcome:
        return Outcome(duration_s=self.clock.now_s(), rescued=int(self.world.rescued), modes=self.modes,
                       close=self.close, requests=self.request_times)

    def verdicts(self):
        outcome = self.outcome()
        return [check(a, outcome) for a in self.scenario.assertions]
