"""The people and the needs arbiter of a live mission, hosted by the world service (``hrt world``).

People are part of the ground truth: a :class:`hrt.human_side.HumanSide` over the service's
:class:`hrt.world.World` walks them, runs their policies, takes requests on ``human/<id>/request`` from anyone
(the people's own policies, the console's ``request``, a scenario's script, any Zenoh tool), refuses a bad one with
the reason on ``human/<id>/reply`` and keeps the rest open, and publishes each person on ``human/<id>/state``.
:class:`LiveTeam` adds what the live mission has instead of a trial:

* **the robots as the arbiter sees them** only from what they publish (``robot/<id>/state``: pose, velocity,
  energy, load, resources, operator mode) and from liveliness: a robot whose token is gone, or that a scripted
  fault declared failed, is not alive; one whose link a scripted fault cut is not linked; one charging or under an
  operator's order is not free. Before a robot has said anything it stands at its berth with a full battery.
* **the triggers** of the lockstep :class:`hrt.team_session.TeamSession`: a request, a served or failed one, a
  fault, a robot gone (the liveliness token lost: a failure), a tasked robot below the arbiter's energy floor (a
  drain), a person in danger, an operator's order to a tasked robot (its operator mode changed) -- the arbiter
  decides at the next decision tick of the service after one of them, and its task orders, team assignment and
  records go out on the bus; each record also goes into the mission log (event ``arbiter``, the record as JSON
  in ``detail``: :func:`records_of` reads them back).
* **a request a robot failed** is given to another team (at most :data:`hrt.human_side.MAX_RETRIES` times)
  rather than closed: the arbiter sees robots as their last state says, up to a state period late.
* **the scenario's script** at its mission times: walks and requests (through the HumanSide), and faults, played
  by the service: ``fail`` declares the robot failed (it is tasked by no one, its victims are put down where it
  was last seen, its rule requests are refused) and tells it on ``robot/<id>/fault``, so its node stops its body
  for good; ``drain`` and ``link`` are told the same way and carried out by the node (its battery is left at the
  fraction; its team radio is down for the duration). Operator ``[[commands]]`` are not the world's to send
  (only operators may command): ``hrt mission --scenario`` plays them from the launcher's operator session.
* **the human-safety monitor** (:class:`hrt.human_side.SafetyMonitor`) over the robots' states against where the
  people are: sampled at every state a robot publishes (its decision rate), not at every physics step as in the
  lockstep runner.
* **no resumed world service**: the log holds the victims' state, not the people's, their requests or the
  arbiter's, so ``hrt world --resume`` refuses a mission with people, requests, faults or assertions
  (:func:`hrt.scenario.resume_refusal`; it had started them afresh and played the script again, a drain twice).
* **the outcome** the scenario's assertions are checked against at the end (:meth:`verdicts`), with the
  tolerance :data:`TOLERANCE_DECISIONS` decision periods for what a live mission cannot time exactly.
"""

from __future__ import annotations

import math

import msgspec
import numpy as np

from hrt import keys
from hrt.arbiter import RobotTable
from hrt.bus import typed
from hrt.crew import berths
from hrt.human_side import HumanSide, SafetyMonitor, arbiter_for
from hrt.messages import ArbiterRecord, HumanRequest, MissionEvent, RequestStatus, RobotFault, RobotState
from hrt.mission_script import Outcome, Verdict, check, largest_asserted_distance
from hrt.needs import NeedThresholds
from hrt.operator import NONE

PEOPLE_M = 30.0  # how far around a robot the world names the people (beyond its look-ahead at any speed here)
# a live assertion's times are good to this many decision periods: the robot acts on a command at its next
# decision and reports it with the state it publishes then; the bus and the service's own tick add the other
TOLERANCE_DECISIONS = 2.0


def arbiter_event(record: ArbiterRecord) -> MissionEvent:
    """An arbiter record as a line of the mission log (event ``arbiter``; the record as JSON in ``detail``)."""
    return MissionEvent(event="arbiter", stamp_s=record.stamp_s, robot_id="",
                        detail=msgspec.json.encode(record).decode(), count=record.revision)


class LiveTeam:
    def __init__(self, service) -> None:
        self.service = service
        scenario = service.scenario
        self.scenario = scenario
        self.bus = service.bus
        self.clock = service.clock
        sim = scenario.simulation
        self.arbiter = arbiter_for(scenario, NeedThresholds(safety_distance_m=sim.safety_distance_m).recharge_below)
        self.side = HumanSide(scenario, service.world, self.bus, self.clock, self.arbiter, service.markets, self._emit,
                              retry_failed=True)
        self.crew = self.side.crew
        self.roster = scenario.roster()
        self.ids = [rid for rid, _ in self.roster]
        self.kinds = [kind for _, kind in self.roster]
        specs = [scenario.robots.kind(k) for k in self.kinds]
        self.berth_xy, _ = berths(scenario)
        self.speed = np.array([scenario.speed_m_s(k) for k in self.kinds])
        self.capacity = np.array([s.capacity for s in specs], dtype=float)
        self.resources_max = np.array([s.resources for s in specs], dtype=float)
        self.sensing = np.array([s.sensing_range_m for s in specs], dtype=float)
        self.energy_per_m = np.array([scenario.energy_per_m(k) for k in self.kinds])
        self.failed: set[str] = set()
        self.unlinked: dict[str, float] = {}  # robot -> mission time its link comes back (inf: never)
        self.modes: dict[str, list[tuple[float, str]]] = {}
        self._last_mode: dict[str, str] = {}
        self._faults = sorted(scenario.faults, key=lambda f: f.at_s)
        self.monitor = SafetyMonitor(self.side.rule, largest_asserted_distance(scenario.assertions,
                                                                              self.side.rule.caution_m))
        self._stepped_s = self.clock.now_s()
        self.logged = 0  # arbiter records written to the mission log
        self._subscriptions = [
            self.bus.subscribe(keys.ALL_HUMAN_REQUESTS, self._on_request),
            self.bus.subscribe(keys.ALL_HUMAN_REPLIES, typed(RequestStatus, self.side.on_reply)),
        ]

    # -- what arrives ----------------------------------------------------------------------------------------

    def _on_request(self, key: str, request) -> None:
        if not isinstance(request, HumanRequest):
            self.service.count_dropped(key, f"a {type(request).__name__} where a HumanRequest belongs")
            return
        self.side.on_request(key, request)

    def on_state(self, state: RobotState) -> None:
        """A robot's state (already checked by the service): its operator mode, a drain, the safety monitor."""
        rid = state.robot_id
        mode = state.operator_mode
        tasked = any(rid in team for team in self.arbiter.teams.values())
        if self._last_mode.get(rid, NONE) != mode:
            self.modes.setdefault(rid, []).append((state.stamp_s, mode))
            self._last_mode[rid] = mode
            if tasked or mode == NONE:
                self.side.triggers.append("operator")
        if tasked and state.energy_fraction < self.arbiter.floor:
            self.side.triggers.append("drain")
        if len(self.crew) and math.isfinite(state.x_m) and math.isfinite(state.y_m):
            self.monitor.observe(state.stamp_s, [rid], np.array([[state.x_m, state.y_m]]),
                                 np.array([math.hypot(state.vx_m_s, state.vy_m_s)]), np.array([True]),
                                 [h.human_id for h in self.crew.humans], self.crew.xy,
                                 height_m=np.array([state.z_m if math.isfinite(state.z_m) else 0.0]))

    def robot_gone(self, robot_id: str, dropped: list[int]) -> None:
        """Its liveliness token went (or a fault failed it): a failure the arbiter answers; victims a person
        asked for that it had on board stay set aside for the team formed again."""
        self.side.keep_set_aside(dropped)
        self.side.triggers.append("failure")

    # -- what the service asks ----------------------------------------------------------------------------

    def people_near(self, robot_id: str, x_m: float, y_m: float) -> tuple[tuple[str, ...], tuple[tuple[float, float], ...]]:
        """The people within :data:`PEOPLE_M` of (x, y), and whoever the robot's task is for, nearest first."""
        mine = {t.human_id for t in self.side.tasks() if robot_id in self.arbiter.teams.get(t.task_id, ())}
        near = []
        for h in self.crew.humans:
            d = math.hypot(float(h.xy[0]) - x_m, float(h.xy[1]) - y_m)
            if d <= PEOPLE_M or h.human_id in mine:
                near.append((d, h.human_id, (float(h.xy[0]), float(h.xy[1]))))
        near.sort()
        return tuple(n[1] for n in near), tuple(n[2] for n in near)

    def hand_over(self, x_m: float, y_m: float, human_id: str, units: int) -> tuple[bool, str]:
        return self.crew.hand_over(np.array([x_m, y_m]), human_id, units)

    def start_assignment(self):
        return self.side.start(self._table(initial=True))

    # -- the service's periodic work ---------------------------------------------------------------------

    def step(self, now: float) -> None:
        """People walk up to mission time ``now``, in the scenario's physics steps."""
        dt = self.scenario.simulation.physics_dt_s
        while self._stepped_s + dt <= now + 1e-9:
            self.crew.step(dt, self._stepped_s)
            self._stepped_s += dt

    def decide(self, now: float) -> None:
        """One decision tick: links back, faults, walks and requests due, people's policies, their states,
        then the arbiter if anything called for it."""
        side = self.side
        for rid, until in list(self.unlinked.items()):
            if until <= now + 1e-9:
                del self.unlinked[rid]
                side.event("link_up", rid, "its link is back")
                side.triggers.append("link")
        while self._faults and self._faults[0].at_s <= now + 1e-9:
            self._fault(self._faults.pop(0), now)
        side.walks_due(now)
        side.requests_due(now)
        table = self._table()
        side.people_decide(now, table.xy[table.alive])
        side.publish_states(now)
        side.arbitrate(now, self._table, self.service.set_assignment)
        self._log_records()

    def _log_records(self) -> None:
        for record in self.side.records[self.logged:]:
            self.service.log_event(arbiter_event(record))
        self.logged = len(self.side.records)

    def _fault(self, fault, now: float) -> None:
        rid = fault.robot
        if fault.kind == "fail":
            if rid in self.failed:
                return
            self.failed.add(rid)
            self.bus.publish(keys.robot_fault(rid), RobotFault(robot_id=rid, kind="fail", stamp_s=now))
            dropped = self.service.robot_failed(rid)
            self.side.event("fault", rid, "failed" + (f"; victims {dropped} left beside it" if dropped else ""),
                            victims=tuple(dropped))
            self.robot_gone(rid, dropped)
        elif fault.kind == "drain":
            self.bus.publish(keys.robot_fault(rid), RobotFault(robot_id=rid, kind="drain",
                                                               energy_fraction=fault.energy_fraction, stamp_s=now))
            self.side.event("fault", rid, f"battery drained to {fault.energy_fraction:.2f}")
            self.side.triggers.append("drain")
        else:
            self.unlinked[rid] = math.inf if fault.duration_s is None else now + fault.duration_s
            self.bus.publish(keys.robot_fault(rid), RobotFault(robot_id=rid, kind="link",
                                                               duration_s=fault.duration_s or 0.0, stamp_s=now))
            self.side.event("fault", rid, "link down" + (f" for {fault.duration_s:g} s" if fault.duration_s else ""))
            self.side.triggers.append("link")

    # -- the arbiter's view of the robots --------------------------------------------------------------------

    def _table(self, initial: bool = False) -> RobotTable:
        n = len(self.ids)
        xy = self.berth_xy.copy()
        energy = np.ones(n)
        room = self.capacity.copy()
        resources = self.resources_max.copy()
        alive = np.ones(n, dtype=bool)
        linked = np.ones(n, dtype=bool)
        free = np.ones(n, dtype=bool)
        if not initial:
            states = self.service.states
            for i, rid in enumerate(self.ids):
                s = states.get(rid)
                alive[i] = rid in self.service.alive and rid not in self.failed
                linked[i] = rid not in self.unlinked
                if s is None:
                    continue
                if math.isfinite(s.x_m) and math.isfinite(s.y_m):
                    xy[i] = (s.x_m, s.y_m)
                energy[i] = s.energy_fraction
                room[i] = self.capacity[i] - s.load
                resources[i] = s.resources_left
                free[i] = s.body_mode != "charging" and s.operator_mode == NONE
        return RobotTable(ids=list(self.ids), kinds=list(self.kinds), xy=xy, energy=energy, speed_m_s=self.speed.copy(),
                          room=room, resources=resources, sensing_m=self.sensing.copy(),
                          energy_per_m=self.energy_per_m.copy(), alive=alive, linked=linked, free=free)

    # -- the outcome ---------------------------------------------------------------------------------------

    def _emit(self, event: MissionEvent) -> None:
        self.service.log_event(event)

    def outcome(self) -> Outcome:
        return Outcome(duration_s=self.clock.now_s(), rescued=int(self.service.world.rescued), modes=self.modes,
                       close=self.monitor.close, requests=self.side.request_times)

    @property
    def tolerance_s(self) -> float:
        return TOLERANCE_DECISIONS * self.scenario.simulation.decision_dt_s

    def verdicts(self) -> list[Verdict]:
        outcome = self.outcome()
        return [check(a, outcome, self.tolerance_s) for a in self.scenario.assertions]

    def summary(self) -> dict:
        """What the world's results say of the people's side."""
        times = self.side.request_times
        return {
            "humans": len(self.crew), "requests": len(times),
            "requests_served": sum(1 for r in times if r.served_s is not None),
            "requests_refused": len(self.side.refused), "arbiter_records": len(self.side.records),
            "closest_human_m": None if not math.isfinite(self.monitor.closest_m) else round(self.monitor.closest_m, 3),
            "human_rule_breaches": self.monitor.breaches, "failed": sorted(self.failed),
            "tolerance_s": self.tolerance_s,
            "verdicts": [{"assertion": v.assertion, "passed": v.passed, "detail": v.detail} for v in self.verdicts()],
        }

    def close(self) -> None:
        for s in self._subscriptions:
            s.close()


def records_of(events: list[MissionEvent]) -> list[ArbiterRecord]:
    """The arbiter records in a mission log's events, in order."""
    return [msgspec.json.decode(e.detail, type=ArbiterRecord) for e in events if e.event == "arbiter"]

