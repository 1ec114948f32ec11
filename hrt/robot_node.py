"""One robot as a node of a live mission: its brain on the bus and its body (the loop that ticks it is
:class:`hrt.robot_group.RobotGroup`, for one robot or several).

A :class:`RobotNode` is what ``hrt robot`` runs: the same brain as the lockstep runner
(:func:`hrt.crew.brain_for`), plugged into the mission's bus, the World port over that bus
(:class:`hrt.world_client.BusWorld`), the mission Clock, and a body (a kinematic UGV of its own, or a UAV behind
MAVLink). What the runner does for every robot at once, the node does for its one robot:

* at the decision rate it asks the world what its sensors see, ticks the needs tree, and publishes its state
  (``robot/<id>/state``) and, when the running branch changed, its tree (``robot/<id>/tree``);
* between ticks it advances its body (``advance_body``) and pumps the bus: teammates' victim reports (kept only
  from senders within their radio range, the runner's rule), the team's awards, conflict groups, the team
  assignment, and operator commands on ``robot/<id>/cmd``, ``robot/<kind>/cmd`` and ``robot/all/cmd``, each
  handled on receipt and acknowledged at once on ``robot/<id>/ack``.

People (a scenario with any): the node owes them the scenario's :class:`hrt.humans.HumanSafetyRule` as the
lockstep runner's brains do (:meth:`hrt.brain.RobotBrain.keep_people_safe`): each sensing reply names the people
near the robot (and the one its task is for), which become the brain's ``inbox.people``, so it slows and gives way
near them and an escort keeps out of hazards; supplies are handed over by the world's ``hand_over`` rule. Task
orders from the needs arbiter (``robot/<id>/task``) go to :meth:`hrt.brain.RobotBrain.on_task`, and what the
brain says of its task (served, failed) goes out on ``human/<id>/reply``. A scripted fault on
``robot/<id>/fault`` (:class:`hrt.messages.RobotFault`) is carried out here: ``fail`` stops the body for good
and the tree is no longer ticked; ``drain`` leaves a kinematic body's battery at the fraction; ``link`` cuts the
robot off the team's radio for the duration (nothing it publishes but its state goes out, nothing that arrives
is heard; its state is the simulation's ground truth and still reaches the world).

When the world service is gone (its liveliness token went, or a request got no answer) the node holds its body
and stops ticking the tree -- a robot does not drive on blind -- says so once on the log, and goes on when the
world answers again.
"""

from __future__ import annotations

import logging
import math
from typing import Callable

import numpy as np
import py_trees

from hrt import keys
from hrt.body import Body, BodyMode
from hrt.brain import Sensed, report_arrays
from hrt.bus import Bus, typed
from hrt.clock import Clock
from hrt.crew import brain_for, roster_index
from hrt.kinematics import FAULT
from hrt.messages import (
    Ack, Awards, Command, Conflicts, MissionEvent, RobotFault, RobotState, TaskOrder, TeamAssignment, TreeSnapshot,
    VictimReport,
)
from hrt.needs import needs_levels
from hrt.negotiation import awards_valid, conflict_group_valid
from hrt.scenario import Scenario
from hrt.team_session import LinkBus
from hrt.world_port import WorldPort

log = logging.getLogger("hrt.robot")
TREE_REFRESH_S = 10.0  # mission seconds between tree snapshots of an unchanged branch (for consoles that join late)


class Refusals(dict):
    """Well-formed messages dropped all the same (of another type, naming victims it cannot have), counted per
    (key, reason); the first of each is logged, with ``who`` in front, so that a flood makes one line."""

    def __init__(self, who: str = "") -> None:
        super().__init__()
        self.who = who

    def add(self, key: str, why: str) -> None:
        count = self[(key, why)] = self.get((key, why), 0) + 1
        if count == 1:
            log.warning("%sdropped a message on %s: %s", self.who, key, why)

    def mismatch(self, kind: type) -> Callable[[str, object], None]:
        """A callback for :func:`hrt.bus.typed`: a payload of another type where a ``kind`` belongs."""
        def mismatch(key: str, payload: object) -> None:
            self.add(key, f"a {type(payload).__name__} where a {kind.__name__} belongs")
        return mismatch


class RobotNode:
    def __init__(self, bus: Bus, scenario: Scenario, robot_id: str, body: Body, clock: Clock, world: WorldPort,
                 assignment: TeamAssignment, advance_body: Callable[[float], None] | None = None,
                 own_commands: bool = True) -> None:
        """``own_commands=False``: the node does not subscribe to commands itself; whoever runs it hands them to
        :meth:`receive_command` (a :class:`hrt.robot_group.GroupCommands`: one subscription for a whole group)."""
        self.bus = bus
        self.scenario = scenario
        self.robot_id = robot_id
        self.index, self.kind = roster_index(scenario, robot_id)
        self.body = body
        self.clock = clock
        self.world = world
        self.advance_body = advance_body
        self.brain = brain_for(scenario, self.index, body, clock, world, bus, assignment)
        self.failed = False  # a scripted fault failed it: it stands still for good
        self._link_until = -math.inf  # its team radio is down until then (mission time)
        self.radio = LinkBus(bus, self.link_up)
        self.brain.bus = self.radio
        self.unheard = 0  # messages for it that arrived while its link was down
        if scenario.uses_arbiter:
            walker = max((h.speed_m_s for h in scenario.humans), default=0.0)
            self.brain.keep_people_safe(scenario.human_safety, walker, scenario.simulation.decision_dt_s,
                                        people_port=_WorldPeople(world, robot_id), hazards=scenario.world.hazards)
        self.world_alive = True
        self._holding_blind = False
        self._last_tip = ""
        self._last_tree_s = -math.inf  # mission time of the last tree snapshot sent
        self.decisions = 0
        self.reports_out_of_range = 0
        self._team_subscriptions: list = []
        self.refused = Refusals(f"{robot_id}: ")
        self._subscriptions = [
            bus.subscribe(keys.CONFLICTS, self._typed(Conflicts, self._on_conflicts)),
            bus.subscribe(keys.ASSIGNMENT, self._typed(TeamAssignment, self._on_assignment)),
            bus.subscribe(keys.robot_task(robot_id), self._typed(TaskOrder, self._on_task)),
            bus.subscribe(keys.robot_fault(robot_id), self._typed(RobotFault, self._on_fault, radio=False)),
        ]
        if own_commands:
            # one subscription to every robot's commands, not three to its own keys: the node picks its own (so a
            # secured router's log of refused puts is never muddled by the subscriptions robots declare)
            self._subscriptions.append(
                bus.subscribe(keys.ALL_COMMANDS, typed(Command, self.receive_command, self.refused.mismatch(Command)),
                              urgent=True))
        self._subscribe_team()

    # -- what arrives -------------------------------------------------------------------------------------

    def _typed(self, kind: type, callback, radio: bool = True):
        """``callback`` for payloads of ``kind`` (others refused and counted); with ``radio``, heard only while
        its link is up."""
        mismatch = self.refused.mismatch(kind)

        def heard(key: str, payload) -> None:
            if radio and not self.link_up():
                self.unheard += 1
                return
            callback(key, payload)
        return typed(kind, heard, mismatch)

    def link_up(self) -> bool:
        return self.clock.now_s() >= self._link_until

    def _on_task(self, key: str, order: TaskOrder) -> None:
        if order.robot_id != self.robot_id:
            self.refused.add(key, f"a task order for {order.robot_id!r} on another robot's key")
            return
        if order.victim is not None and not 0 <= order.victim < self.brain.constants.victim_count:
            self.refused.add(key, "a task order naming a victim the mission does not have")
            return
        if self.failed:
            return
        self.brain.on_task(order)

    def _on_fault(self, key: str, fault: RobotFault) -> None:
        if fault.robot_id != self.robot_id:
            self.refused.add(key, f"a fault for {fault.robot_id!r} on another robot's key")
            return
        now = self.clock.now_s()
        if fault.kind == "fail":
            self.failed = True
            self.brain.task = None
            self.brain.beliefs.load = []  # the world put its victims down where it stopped
            fleet = getattr(self.body, "fleet", None)
            if fleet is not None:
                i = self.body.index
                fleet.mode[i] = FAULT
                fleet.goal[i] = fleet.xy[i]
            else:
                self.body.hold()
            text = f"{self.robot_id}: failed (scripted fault): it stands still for good"
        elif fault.kind == "drain":
            fleet = getattr(self.body, "fleet", None)
            if fleet is None:
                self.refused.add(key, "a drain fault for a body whose battery is not simulated here")
                return
            fraction = min(max(fault.energy_fraction, 0.0), 1.0) if math.isfinite(fault.energy_fraction) else 0.0
            fleet.energy[self.body.index] = min(float(fleet.energy[self.body.index]), fraction)
            text = f"{self.robot_id}: battery drained to {fraction:.2f} (scripted fault)"
        else:
            d = fault.duration_s
            self._link_until = now + d if math.isfinite(d) and d > 0 else math.inf
            text = f"{self.robot_id}: team radio down" + (f" for {d:g} s" if math.isfinite(d) and d > 0 else "")
        log.warning(text)

    def _subscribe_team(self) -> None:
        for s in self._team_subscriptions:
            s.close()
        team = self.brain.beliefs.team
        self._team_subscriptions = [
            self.bus.subscribe(f"team/{team}/victims/*", self._typed(VictimReport, self._on_report)),
            self.bus.subscribe(keys.team_awards(team), self._typed(Awards, self._on_awards)),
        ]

    def _on_report(self, key: str, report: VictimReport) -> None:
        if report.robot_id == self.robot_id:
            return
        n = self.brain.constants.victim_count
        if not (len(report.xy_m) == len(report.needs_supply) == len(report.victim_ids)
                and all(0 <= v < n for v in report.victim_ids)):
            self.refused.add(key, "a victim report whose ids are out of range or whose lists do not line up")
            return
        xy = self.body.xy
        if math.hypot(report.sender_xy_m[0] - xy[0], report.sender_xy_m[1] - xy[1]) > report.com_range_m:
            self.reports_out_of_range += 1
            return
        self.brain.inbox.reports.append(report_arrays(report))

    def _on_awards(self, key: str, awards: Awards) -> None:
        if not awards_valid(awards, self.brain.constants.victim_count):
            self.refused.add(key, "awards naming victims the mission does not have")
            return
        self.brain.on_awards(awards)

    def _on_conflicts(self, key: str, conflicts: Conflicts) -> None:
        for group in conflicts.groups:
            if self.robot_id in group.members:
                if not conflict_group_valid(group):
                    self.refused.add(key, "a conflict group whose lists do not line up")
                    continue
                self.brain.inbox.conflict = group

    def _on_assignment(self, key: str, assignment: TeamAssignment) -> None:
        me = assignment.member(self.robot_id)
        if me is not None and not (0 <= me.strip_index < me.strip_count and me.team and "/" not in me.team
                                   and "*" not in me.team):
            self.refused.add(key, "a team assignment with a bad strip or team name")
            return
        team = self.brain.beliefs.team
        self.brain.on_assignment(assignment)
        if self.brain.beliefs.team != team:
            self._subscribe_team()

    def receive_command(self, key: str, command: Command, flush: bool = True) -> None:
        """A command heard on ``key`` (``robot/<target>/cmd``): handled and acknowledged at once if it is for
        this robot (its id, its kind or ``all``) and travels on its own target's key; unheard while its team
        radio is down. ``flush=False`` leaves the acks in the brain's outbox for the caller to publish
        (:class:`hrt.robot_group.GroupCommands` sends every robot's answer before anyone's ``done``)."""
        target = key.split("/")[1]
        if target not in (self.robot_id, self.kind.value, "all"):
            return  # another robot's
        if not self.link_up():
            self.unheard += 1
            return
        if target != command.target:
            self.refused.add(key, f"a command for {command.target!r} on the key of {target!r}")
            return  # a command travels on its target's key
        self.brain.on_command(command)
        if flush:
            self.flush_acks()

    def flush_acks(self) -> None:
        for ack in self.brain.orders.drain():
            self.publish_ack(ack)

    def publish_ack(self, ack: Ack) -> None:
        self.radio.publish(keys.robot_ack(self.robot_id), ack)

    def flush_task_status(self) -> None:
        """What the brain said of its task (served, failed), to the person and the arbiter."""
        for key, status in self.brain.task_status:
            self.radio.publish(key, status)
        self.brain.task_status = []

    # -- presence of the world ------------------------------------------------------------------------------

    def world_present(self, alive: bool) -> None:
        self.world_alive = alive

    def _hold_blind(self) -> None:
        if not self._holding_blind:
            self._holding_blind = True
            self.body.hold()
            # gone (its liveliness token went) or there but not answering in time (a loaded machine): the robot
            # holds either way, and says which
            text = (f"{self.robot_id}: world service gone, holding until it is back" if not self.world_alive else
                    f"{self.robot_id}: world service not answering (its sensing timed out), holding until it answers")
            log.warning(text)
            self.bus.publish(keys.LOG, MissionEvent(event="world_lost", stamp_s=self.clock.now_s(),
                                                    robot_id=self.robot_id, detail=text))

    def _tell_body_notes(self) -> None:
        """What happened to the body that is news for the mission (a drone's body: another station or its failsafe
        took the vehicle over) goes on the log as ``taken_over``."""
        take = getattr(self.body, "take_notes", None)
        for note in take() if take is not None else ():
            log.warning(note)
            self.bus.publish(keys.LOG, MissionEvent(event="taken_over", stamp_s=self.clock.now_s(),
                                                    robot_id=self.robot_id, detail=note))

    # -- the decision tick --------------------------------------------------------------------------------

    def decide(self) -> None:
        """One decision: sense through the world, tick the tree, publish acks, state and tree."""
        self._tell_body_notes()
        xy = self.body.xy
        if not (math.isfinite(xy[0]) and math.isfinite(xy[1])):
            self.publish_state()  # a body that lost its position holds until it has one again
            self.body.hold()
            return
        if self.failed:
            self.publish_state()
            return
        if self.world_alive:
            sighting = self.world.sense(self.robot_id, xy, self.brain.beliefs.sensing_range_m)
        else:
            sighting = None
        if sighting is None:
            self._hold_blind()
        else:
            if self._holding_blind:
                self._holding_blind = False
                self.bus.publish(keys.LOG, MissionEvent(event="world_back", stamp_s=self.clock.now_s(),
                                                        robot_id=self.robot_id))
            if hasattr(self.body, "set_neighbours"):  # a kinematic body's reflex keeps clear of them
                self.body.set_neighbours(sighting.robots_xy_m, sighting.robots_v_m_s, sighting.robots_age_s)
            self.brain.inbox.sensed = Sensed.of(sighting)
            if self.brain.safety_rule is not None:
                self.brain.inbox.people = (tuple(sighting.people_ids),
                                           np.array(sighting.people_xy_m, dtype=float).reshape(-1, 2))
                if hasattr(self.body, "keep_clear_of_people"):  # and the body between decisions
                    rule = self.brain.safety_rule
                    self.body.keep_clear_of_people(sighting.people_xy_m, rule.caution_m, rule.speed_limit_m_s,
                                                   self.brain.walker_speed_m_s)
            self.brain.tick()
            self.decisions += 1
            self.flush_task_status()
        self.flush_acks()
        self.publish_state()
        self._publish_tree_if_changed()

    def state(self) -> RobotState:
        brain, b = self.brain, self.brain.beliefs
        s = self.body.state()
        x, y, z = s.position_m
        vx, vy, _ = s.velocity_m_s
        need = "world lost" if self._holding_blind else brain.active_need()
        tip = brain.tree.tip()
        return RobotState(
            robot_id=self.robot_id, kind=self.kind.value, team=b.team, stamp_s=self.clock.now_s(),
            x_m=x, y_m=y, z_m=z, vx_m_s=vx, vy_m_s=vy, energy_fraction=s.energy_fraction,
            body_mode=s.mode.value, operator_mode=brain.orders.mode, need=need,
            task=tip.name if tip is not None else "", load=len(b.load), award=b.award, rounds=b.rounds,
            needs={k: float(v) for k, v in needs_levels(brain.needs_beliefs(), brain.thresholds).items()
                   if math.isfinite(v)},
            resources_left=int(b.resources_left),
        )

    def publish_state(self) -> None:
        state = self.state()
        if not (math.isfinite(state.x_m) and math.isfinite(state.y_m)):
            return  # the body does not know where it is (a drone before its first position): nothing to say
        self.bus.publish(keys.robot_state(self.robot_id), state)

    def tree_snapshot(self) -> TreeSnapshot:
        root = self.brain.tree
        tip = root.tip()
        path = []
        node = tip
        while node is not None:
            path.append(node.name)
            node = node.parent
        return TreeSnapshot(robot_id=self.robot_id, stamp_s=self.clock.now_s(),
                            tip=tip.name if tip is not None else "", active_path=tuple(reversed(path)),
                            drawing=py_trees.display.unicode_tree(root, show_status=True))

    def _publish_tree_if_changed(self) -> None:
        tip = self.brain.tree.tip()
        name = tip.name if tip is not None else ""
        now_s = self.clock.now_s()
        # on a change of the running branch, and again every TREE_REFRESH_S: a console that joins later has one
        if name != self._last_tip or now_s - self._last_tree_s >= TREE_REFRESH_S:
            self._last_tip, self._last_tree_s = name, now_s
            self.bus.publish(keys.robot_tree(self.robot_id), self.tree_snapshot())

    def stop_safely(self) -> None:
        """The mission is over or the node is told to end: the body holds (a UAV hovers)."""
        if self.body.mode not in (BodyMode.STOPPED, BodyMode.CHARGING):
            self.body.hold()
        self.flush_acks()
        self.publish_state()

    def close(self) -> None:
        for s in self._subscriptions + self._team_subscriptions:
            s.close()


class _WorldPeople:
    """The people's side of the world as a brain asks it (hand-overs), over the World port's bus."""

    def __init__(self, world: WorldPort, robot_id: str) -> None:
        self.world = world
        self.robot_id = robot_id

    def hand_over(self, robot_xy, human_id: str, units: int) -> tuple[bool, str]:
        hand_over = getattr(self.world, "hand_over", None)
        if hand_over is None:
            return False, "no person to hand over to"
        result = hand_over(self.robot_id, robot_xy, human_id, units)
        return result.ok, result.reason
