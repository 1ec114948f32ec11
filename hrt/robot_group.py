"""Several robots of a live mission in one process: one loop over their :class:`~hrt.robot_node.RobotNode`\\ s.

``hrt robot --id c000,c001,...`` runs a group. Each robot is still itself: its own brain, body, World client,
liveliness token and keys (``robot/<id>/state``, ``.../ack``; its own sender in every envelope); what they share
is the process, its one Zenoh session and its one loop. On two cores, fifty robot processes spend more time
being woken and scheduled than deciding; a handful of groups answer a command to all of them sooner
(bench/bench_mission.py ``acks`` measures both).

The loop (:meth:`RobotGroup.run`, also for a group of one) does for every robot: advance its body
to now, decide when its tick is due, then pump the shared bus until the next thing is due. Decision ticks are
spread over the decision period by each robot's ``phase_s`` (:func:`decision_phase_s`), so that a group -- and a
mission of many single robots -- does not ask the world service for fifty sensings in the same millisecond, and
a command that arrives finds at most a robot or two in the middle of a decision. Commands are urgent on the bus:
one that comes while a robot waits for its sensing (before its tick) is handled and acknowledged then, so a busy
or distant world service does not hold a ``pause`` back by a sensing's round trip.

Commands reach a group through one subscription (:class:`GroupCommands`), not one per robot: a ``pause all``
is then one delivery, one decode and one wake-up of the process, after which every robot it names handles it and
acknowledges as itself (``robot/<id>/ack``), in one pass. The keys stay what outside tools use
(``robot/<id>/cmd``, ``robot/<kind>/cmd``, ``robot/all/cmd``).

What a group changes for faults: ``kill -9`` of a group's process ends every robot in it at once (their tokens
go together, and the world service gives back each one's tasks and victims as it does for one robot).
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from hrt import keys
from hrt.bus import typed
from hrt.capabilities import RobotKind
from hrt.clock import Clock
from hrt.messages import Command
from hrt.robot_node import Refusals, RobotNode

KINDS = frozenset(kind.value for kind in RobotKind)


def decision_phase_s(index: int, team_size: int, decision_dt_s: float) -> float:
    """Where in the decision period robot ``index`` of ``team_size`` decides: evenly spread, in [0, dt)."""
    if team_size <= 1:
        return 0.0
    return decision_dt_s * (index % team_size) / team_size


def next_tick_s(now_s: float, phase_s: float, decision_dt_s: float) -> float:
    """The first decision time at or after ``now_s`` on the grid ``phase_s + k * decision_dt_s``."""
    return phase_s + math.ceil((now_s - phase_s) / decision_dt_s - 1e-9) * decision_dt_s


class RobotGroup:
    """Robots sharing one process, one bus and one clock, each deciding at its own phase."""

    def __init__(self, nodes: Sequence[RobotNode], bus, clock: Clock, decision_dt_s: float, physics_dt_s: float,
                 phases_s: Sequence[float] | None = None) -> None:
        if not nodes:
            raise ValueError("a robot group needs at least one robot")
        self.nodes = list(nodes)
        self.bus = bus  # the shared bus whose pump delivers to every node
        self.clock = clock
        self.decision_dt_s = float(decision_dt_s)
        self.physics_dt_s = float(physics_dt_s)
        self.phases_s = list(phases_s) if phases_s is not None else [0.0] * len(self.nodes)
        if len(self.phases_s) != len(self.nodes):
            raise ValueError("one phase per robot")

    def run(self, until_s: float, should_stop: Callable[[], bool] = lambda: False,
            on_pump: Callable[[], None] | None = None) -> None:
        """Until ``until_s`` or ``should_stop()``: each robot decides every ``decision_dt_s`` at its phase, every
        body advances at least every ``physics_dt_s``, and between those the bus is pumped (waiting on it)."""
        dt = self.decision_dt_s
        speed = float(getattr(self.clock, "speed", 1.0))
        now = self.clock.now_s()
        due = [next_tick_s(now, phase, dt) for phase in self.phases_s]
        while not should_stop():
            now = self.clock.now_s()
            if now >= until_s:
                break
            for k, node in enumerate(self.nodes):
                if node.advance_body is not None:
                    node.advance_body(now)
                if now + 1e-9 >= due[k]:
                    node.decide()
                    due[k] += dt
                    if due[k] < now:  # fell behind (a slow machine): skip, do not bunch the ticks
                        due[k] = next_tick_s(now, self.phases_s[k], dt)
                    self.bus.pump()  # what came while it decided (a command to another robot) goes out now
            wake_s = min(min(due), now + self.physics_dt_s)
            self.bus.pump(timeout_s=max(0.0, (wake_s - self.clock.now_s()) / speed))
            if on_pump is not None:
                on_pump()

    def stop_safely(self) -> None:
        for node in self.nodes:
            node.stop_safely()

    def close(self) -> None:
        for node in self.nodes:
            node.close()


class GroupCommands:
    """The commands of a group's robots, from one subscription to ``robot/*/cmd`` on the group's shared bus.

    A command on ``robot/<target>/cmd`` goes to every robot of the group the target names -- its id, its kind, or
    ``all`` -- through :meth:`hrt.robot_node.RobotNode.receive_command` (the nodes are built with
    ``own_commands=False``). A target that is neither a robot of the mission (``roster_ids``), nor a kind, nor
    ``all`` names nobody: dropped and counted in :attr:`refused` (key, why), logged once per key; commands for
    robots of other groups are simply not this group's. A command whose own target is not its key's, and a payload
    of another type on a command key, are counted there too.
    """

    def __init__(self, bus, nodes: Sequence[RobotNode], roster_ids: Sequence[str]) -> None:
        self.nodes = list(nodes)
        self._by_target: dict[str, list[RobotNode]] = {"all": list(self.nodes)}
        for node in self.nodes:
            self._by_target.setdefault(node.robot_id, []).append(node)
            self._by_target.setdefault(node.kind.value, []).append(node)
        self._known = set(roster_ids) | KINDS
        self.refused = Refusals()
        # urgent: a command is handled while a robot of the group waits for its sensing, before its tick
        self._subscription = bus.subscribe(keys.ALL_COMMANDS, typed(Command, self._on_command,
                                                                    self.refused.mismatch(Command)), urgent=True)

    def _on_command(self, key: str, command: Command) -> None:
        target = key.split("/")[1]
        if command.target != target:
            self.refused.add(key, f"a command for {command.target!r} on the key of {target!r}")
            return  # a command travels on its own target's key
        named = self._by_target.get(target)
        if named is None:
            if target not in self._known:
                self.refused.add(key, f"a command for {target!r}, which is no robot, kind or 'all' of this mission")
            return
        for node in named:
            node.receive_command(key, command, flush=False)
        # Every robot's answer (accepted or rejected) first, then the rest (a pause's "done"), each robot's in its
        # own order: the answers a sender waits for are then not queued behind the others' "done" in this
        # process, on the router or at the sender.
        outboxes = [node.brain.orders.drain() for node in named]
        for rank in range(max(map(len, outboxes), default=0)):
            for node, outbox in zip(named, outboxes):
                if rank < len(outbox):
                    node.publish_ack(outbox[rank])

    def close(self) -> None:
        self._subscription.close()
