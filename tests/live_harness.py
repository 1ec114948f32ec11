"""A live mission's parts (world service, robot nodes) on one in-process bus with the envelope codec, stepped
in lockstep by the test: every message crosses a (virtual) wire, and a run repeats exactly."""

from __future__ import annotations

import numpy as np

from hrt.bus import InMemoryBus
from hrt.clock import LockstepClock
from hrt.crew import beliefs_for
from hrt.envelope import EnvelopeCodec
from hrt.messages import MESSAGE_TYPES
from hrt.robot_group import GroupCommands
from hrt.robot_node import RobotNode
from hrt.scenario import Scenario
from hrt.world_client import BusWorld
from hrt.world_service import WorldService
from vehicles.ugv.kinematic import KinematicBody


class LiveInProcess:
    """``groups``: lists of robot ids that take their commands as a group (one
    :class:`hrt.robot_group.GroupCommands` each, as ``hrt robot --id a,b,...`` does); other robots subscribe
    to commands themselves."""

    def __init__(self, scenario: Scenario, seed: int = 0, groups: list[list[str]] = ()) -> None:
        self.scenario = scenario
        self._grouped = {robot_id for group in groups for robot_id in group}
        self.clock = LockstepClock()
        self.bus = InMemoryBus(EnvelopeCodec(MESSAGE_TYPES), sender="test", clock=self.clock)
        self.service = WorldService(self.bus.endpoint("world"), scenario, seed, "test", self.clock)
        self.service.begin(0.0, 1.0)
        self.nodes: dict[str, RobotNode] = {}
        for index, (robot_id, kind) in enumerate(scenario.roster()):
            self.add(robot_id, index, kind, seed)
        roster = [robot_id for robot_id, _ in scenario.roster()]
        self.groups = [GroupCommands(self.bus.endpoint(f"group{k}"), [self.nodes[r] for r in group], roster)
                       for k, group in enumerate(groups)]
        self.bus.pump()

    def add(self, robot_id: str, index: int, kind, seed: int) -> RobotNode:
        b = beliefs_for(self.scenario, index)
        body = KinematicBody(robot_id, kind, float(b.berth_xy[0]), float(b.berth_xy[1]), b.energy_per_m, self.clock,
                             self.scenario.simulation.physics_dt_s, world=self.scenario.world,
                             sensing_range_m=b.sensing_range_m, rng=np.random.default_rng([seed, index]),
                             safety_distance_m=self.scenario.simulation.safety_distance_m)
        endpoint = self.bus.endpoint(robot_id)
        node = RobotNode(endpoint, self.scenario, robot_id, body, self.clock, BusWorld(endpoint, robot_id),
                         self.service.assignment, advance_body=body.advance_to,
                         own_commands=robot_id not in self._grouped)
        self.nodes[robot_id] = node
        self.service.robot_present(robot_id, True)
        return node

    def run(self, seconds: float) -> None:
        sim = self.scenario.simulation
        decide_every = sim.steps_per_decision
        for step in range(int(round(seconds / sim.physics_dt_s))):
            if step % decide_every == 0:
                self.service.step()
                self.bus.pump()
                for node in self.nodes.values():
                    node.decide()
                self.bus.pump()
                self.service.step()  # the markets answer the bids of this round
                self.bus.pump()
            self.clock.advance(sim.physics_dt_s)
            for node in self.nodes.values():
                node.advance_body(self.clock.now_s())

    def events(self, kind: str):
        return [e for e in self.logged if e.event == kind]
