"""Lockstep over a bus: the lockstep runner, with every brain in a process of its own.

The world service in lockstep mode runs the lockstep runner (:class:`hrt.runner.Trial`) itself -- the world,
the batched kinematic fleet with its safety reflex and obstacle draws, the collision monitor, the markets --
but each robot's brain is a :class:`RemoteBrain`: at every decision tick it sends the robot's node
(``robot/<id>/step``, a query) exactly what the in-process brain would have had (the awards and commands
delivered since its last tick, its sensing, its teammates' reports, its conflict, its body's state) and
applies what comes back (its body's new state, the reports, releases and bids it published, its acks). The
node (:class:`LockstepRobot`) runs the same brain as everywhere (:func:`hrt.crew.brain_for`) on a shadow
of its body, and reaches the world's rules through the bus (:class:`hrt.world_client.BusWorld`), which the
world service answers while it waits for the node.

The robots are stepped one after the other in the runner's order, so rules are applied in the same order as
in one process: a mission of kinematic bodies over a real bus gives exactly the result of
:func:`hrt.runner.run_trial` on the same scenario and seed (tested over Zenoh). That costs one round trip per
robot per decision tick: lockstep is for proof and for reproducible runs, not for speed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrt import keys
from hrt.brain import Inbox, Sensed, SeenAll, report_arrays
from hrt.bus import Bus
from hrt.clock import LockstepClock
from hrt.crew import beliefs_for, brain_for, roster_index
from hrt.kinematics import FleetBody, KinematicFleet
from hrt.messages import (
    Ack, Awards, BodyRow, Bid, Command, Release, ReportBatch, Sighting, StepInput, StepOutput, TeamAssignment,
    VictimReport,
)
from hrt.operator import OperatorOrders
from hrt.scenario import Scenario
from hrt.team_formation import sees_whole_area
from hrt.world_port import WorldPort


class NodeDidNotAnswer(RuntimeError):
    pass


def row_of(fleet: KinematicFleet, i: int) -> BodyRow:
    return BodyRow(
        x_m=float(fleet.xy[i, 0]), y_m=float(fleet.xy[i, 1]), goal_x_m=float(fleet.goal[i, 0]),
        goal_y_m=float(fleet.goal[i, 1]), speed_m_s=float(fleet.speed[i]), mode=int(fleet.mode[i]),
        energy_fraction=float(fleet.energy[i]), busy_until_s=float(fleet.busy_until_s[i]),
        charge_until_s=float(fleet.charge_until_s[i]))


def set_row(fleet: KinematicFleet, i: int, row: BodyRow, commands_only: bool = False) -> None:
    """Write ``row`` into the fleet; with ``commands_only``, only what a command can change (goal, speed,
    mode, busy and charging times), not where the robot is or its energy."""
    if not commands_only:
        fleet.xy[i] = (row.x_m, row.y_m)
        fleet.energy[i] = row.energy_fraction
    fleet.goal[i] = (row.goal_x_m, row.goal_y_m)
    fleet.speed[i] = row.speed_m_s
    fleet.mode[i] = row.mode
    fleet.busy_until_s[i] = row.busy_until_s
    fleet.charge_until_s[i] = row.charge_until_s


class _Beliefs:
    """The part of a robot's beliefs the runner reads from a brain (for routing and the trial's result)."""

    def __init__(self, scenario: Scenario, index: int, team: str) -> None:
        b = beliefs_for(scenario, index)
        self.robot_id, self.kind, self.team = b.robot_id, b.kind, team
        self.rounds = 0
        self.yields = 0


class RemoteBrain:
    """A brain in another process, as the lockstep runner sees one (world side)."""

    def __init__(self, bus: Bus, scenario: Scenario, index: int, body: FleetBody, world: WorldPort,
                 assignment: TeamAssignment, trial_bus: Bus, timeout_s: float = 10.0) -> None:
        self.bus = bus  # where its node is (Zenoh in a live lockstep mission)
        self.bus_in_trial = trial_bus  # the runner's own bus: what the node published goes on here, in order
        self.fleet, self.index = body.fleet, body.index
        self.world = world
        member = assignment.member(body.robot_id)
        self.beliefs = _Beliefs(scenario, index, member.team if member else body.robot_id)
        self.orders = OperatorOrders(body.robot_id)
        self.inbox = Inbox()
        self.timeout_s = timeout_s
        spec = scenario.robots.kind(self.beliefs.kind)
        self.sees_whole_area = sees_whole_area(spec.sensing_range_m, float(self.fleet.xy[self.index, 0]),
                                               float(self.fleet.xy[self.index, 1]), scenario.world.rescue_area)
        self._awards: list[Awards] = []
        self._commands: list[Command] = []
        self._step = 0

    def on_awards(self, awards: Awards) -> None:
        self._awards.append(awards)

    def on_command(self, command: Command) -> bool:
        self._commands.append(command)
        return True

    def decide(self, charging: bool, now_s: float) -> None:
        """One decision tick of the remote brain: ask its node, apply the answer."""
        inbox, self.inbox = self.inbox, Inbox()
        request = StepInput(
            robot_id=self.beliefs.robot_id, step=self._step, now_s=now_s, charging=charging,
            body=row_of(self.fleet, self.index), awards=tuple(self._awards), commands=tuple(self._commands),
            sensed=None if inbox.sensed is None else Sighting(
                waiting_ids=tuple(inbox.sensed.waiting.tolist()),
                waiting_xy_m=tuple(map(tuple, inbox.sensed.xy.tolist())),
                needs_supply=tuple(inbox.sensed.needs_supply.tolist()), gone_ids=tuple(inbox.sensed.gone.tolist())),
            seen_all_waiting=None if inbox.seen_all is None else tuple(np.flatnonzero(inbox.seen_all.waiting).tolist()),
            seen_all_xy_m=() if inbox.seen_all is None else tuple(map(tuple, inbox.seen_all.xy.tolist())),
            seen_all_needing=() if inbox.seen_all is None else tuple(np.flatnonzero(inbox.seen_all.needs_supply).tolist()),
            reports=tuple(ReportBatch(tuple(ids.tolist()), tuple(map(tuple, xy.tolist())), tuple(needs.tolist()))
                          for ids, xy, needs in inbox.reports),
            conflict=inbox.conflict,
        )
        self._awards, self._commands = [], []
        reply = self.bus.request(keys.robot_step(self.beliefs.robot_id), request, self.timeout_s)
        if not isinstance(reply, StepOutput) or reply.step != self._step:
            raise NodeDidNotAnswer(f"robot {self.beliefs.robot_id} did not answer step {self._step} "
                                   f"within {self.timeout_s:g} s")
        self._step += 1
        set_row(self.fleet, self.index, reply.body, commands_only=True)
        for report in reply.reports:
            self.bus_in_trial.publish(keys.team_victims(self.beliefs.team, self.beliefs.robot_id), report)
        for release in reply.releases:
            self.bus_in_trial.publish(keys.team_release(self.beliefs.team), release)
        for bid in reply.bids:
            self.bus_in_trial.publish(keys.team_bid(self.beliefs.team), bid)
        self.orders.outbox.extend(reply.acks)
        self.orders.mode = reply.operator_mode
        self.beliefs.rounds, self.beliefs.yields = reply.rounds, reply.yields
        self.sees_whole_area = reply.sees_whole_area


class _CaptureBus:
    """The bus a lockstep robot's brain publishes on during a tick: what it says is returned to the world."""

    def __init__(self) -> None:
        self.reports: list[VictimReport] = []
        self.releases: list[Release] = []
        self.bids: list[Bid] = []

    def publish(self, key: str, payload: Any) -> None:
        {VictimReport: self.reports, Release: self.releases, Bid: self.bids}[type(payload)].append(payload)

    def subscribe(self, key_expr: str, callback, with_envelope: bool = False):
        raise RuntimeError("a lockstep robot's brain is fed by the world's step, not by subscriptions")

    def take(self) -> tuple[tuple, tuple, tuple]:
        out = (tuple(self.reports), tuple(self.releases), tuple(self.bids))
        self.reports, self.releases, self.bids = [], [], []
        return out


class LockstepRobot:
    """A robot node's brain under lockstep (node side): answers the world's ``robot/<id>/step``."""

    def __init__(self, scenario: Scenario, robot_id: str, world: WorldPort, assignment: TeamAssignment) -> None:
        self.robot_id = robot_id
        index, kind = roster_index(scenario, robot_id)
        b = beliefs_for(scenario, index)
        self.clock = LockstepClock()
        # a shadow of its body: the world's fleet row, set before each tick and sent back after it
        self.fleet = KinematicFleet([robot_id], [kind], b.berth_xy.reshape(1, 2), np.array([b.energy_per_m]),
                                    safety_distance_m=0.0, rng=np.random.default_rng(0))
        self.capture = _CaptureBus()
        self.brain = brain_for(scenario, index, FleetBody(self.fleet, 0), self.clock, world, self.capture, assignment)
        self.steps = 0

    def step(self, key: str, request: StepInput) -> StepOutput | None:
        if request.robot_id != self.robot_id:
            return None
        brain = self.brain
        self.clock._now_s = request.now_s  # the world's mission time at this tick
        self.fleet.now_s = request.now_s
        set_row(self.fleet, 0, request.body)
        for awards in request.awards:
            brain.on_awards(awards)
        for command in request.commands:
            brain.on_command(command)
        if request.sensed is not None:
            brain.inbox.sensed = Sensed.of(request.sensed)
        if request.seen_all_waiting is not None:
            n = brain.constants.victim_count
            waiting = np.zeros(n, dtype=bool)
            waiting[list(request.seen_all_waiting)] = True
            needing = np.zeros(n, dtype=bool)
            needing[list(request.seen_all_needing)] = True
            brain.inbox.seen_all = SeenAll(waiting, np.array(request.seen_all_xy_m, dtype=float).reshape(-1, 2), needing)
        for r in request.reports:
            brain.inbox.reports.append(report_arrays(r))
        if request.conflict is not None:
            brain.inbox.conflict = request.conflict
        ticked = not request.charging or bool(brain.orders.mode)
        if ticked:
            brain.tick()
        reports, releases, bids = self.capture.take()
        acks: tuple[Ack, ...] = tuple(brain.orders.drain())
        self.steps += 1
        return StepOutput(robot_id=self.robot_id, step=request.step, ticked=ticked, body=row_of(self.fleet, 0),
                          reports=reports, releases=releases, bids=bids, acks=acks, rounds=brain.beliefs.rounds,
                          yields=brain.beliefs.yields, sees_whole_area=brain.sees_whole_area,
                          operator_mode=brain.orders.mode)


def serve_rules(bus: Bus, world: WorldPort, assignment: TeamAssignment) -> list:
    """What a lockstep node asks of the world besides its steps: the constants, the teams, the rules (applied
    to the runner's world, in the order the nodes ask, which is the runner's order)."""
    from hrt.bus import typed
    from hrt.messages import ConstantsRequest, RuleReply, RuleRequest
    from hrt.world_port import apply_rule, rule_key_refusal

    def rule(key: str, r: RuleRequest) -> RuleReply:
        wrong_key = rule_key_refusal(key, r)
        if wrong_key:
            return RuleReply(False, wrong_key)
        result = apply_rule(world, r)
        return RuleReply(result.ok, result.reason, result.count)

    return [bus.serve(keys.WORLD_CONSTANTS, typed(ConstantsRequest, lambda key, r: world.constants)),
            bus.serve(keys.ASSIGNMENT, typed(ConstantsRequest, lambda key, r: assignment)),
            bus.serve(keys.ALL_WORLD_RULES, typed(RuleRequest, rule))]


def remote_brains(bus: Bus, timeout_s: float = 10.0):
    """A ``brain_factory`` for :class:`hrt.runner.Trial` whose brains are robot nodes reached over ``bus``."""

    def factory(scenario, index, body, clock, world, trial_bus, assignment):
        return RemoteBrain(bus, scenario, index, body, world, assignment, trial_bus, timeout_s)

    return factory
