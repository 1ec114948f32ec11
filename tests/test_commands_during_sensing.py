"""A robot takes an operator's command while it waits for the world's sensing reply, not after its decision.

Over real Zenoh sessions: a world service whose sensing answers only once the robot has acknowledged a ``pause``
sent meanwhile. A robot that took its commands only between decisions would never answer in time (the world waits
for the ack, the robot for the sighting), so this holds only if commands are delivered during the sensing wait.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
import zenoh

from comms.zenoh_bus import ZenohBus
from hrt import keys
from hrt.clock import LockstepClock
from hrt.crew import beliefs_for
from hrt.envelope import EnvelopeCodec
from hrt.messages import MESSAGE_TYPES, Command
from hrt.robot_group import GroupCommands
from hrt.robot_node import RobotNode
from hrt.scenario import load_scenario
from hrt.world_client import BusWorld
from hrt.world_service import WorldService
from vehicles.ugv.kinematic import KinematicBody
from zenoh_harness import eventually, peer_pair


@pytest.mark.parametrize("grouped", [False, True], ids=["one robot", "a group"])
def test_a_pause_is_acknowledged_while_the_robot_waits_for_a_slow_sensing(monkeypatch, grouped):
    scenario = load_scenario("3C3O-C").with_duration(60.0)
    clock = LockstepClock()
    acked: list[bytes] = []
    answered_after_ack: list[bool] = []
    original = WorldService._on_sense

    def slow_sense(service, key, request):
        if not answered_after_ack:  # the first sensing: a pause goes out, and the reply waits for its ack
            service.bus.publish(keys.robot_cmd("c000"), Command(command_id="p1", verb="pause", target="c000",
                                                                operator="op"))
            try:
                eventually(lambda: acked, wait_s=3.0)
                answered_after_ack.append(True)
            except AssertionError:
                answered_after_ack.append(False)
        return original(service, key, request)

    monkeypatch.setattr(WorldService, "_on_sense", slow_sense)
    with peer_pair() as (robot_session, world_session):
        world_bus = ZenohBus(world_session, "t", EnvelopeCodec(MESSAGE_TYPES), "world", clock)
        robot_bus = ZenohBus(robot_session, "t", EnvelopeCodec(MESSAGE_TYPES), "group", clock)
        service = WorldService(world_bus, scenario, 0, "t", clock)
        service.begin(0.0, 1.0)
        world_session.declare_subscriber("hrt/t/robot/c000/ack", zenoh.handlers.Callback(
            lambda sample: acked.append(sample.payload.to_bytes()), indirect=False))
        stop = threading.Event()
        pumping = threading.Thread(target=lambda: [world_bus.pump(timeout_s=0.01) for _ in iter(stop.is_set, True)])
        pumping.start()
        try:
            b = beliefs_for(scenario, 0)
            body = KinematicBody("c000", b.kind, float(b.berth_xy[0]), float(b.berth_xy[1]), b.energy_per_m, clock,
                                 scenario.simulation.physics_dt_s, world=scenario.world,
                                 sensing_range_m=b.sensing_range_m, rng=np.random.default_rng(0))
            endpoint = robot_bus.endpoint("c000")
            node = RobotNode(endpoint, scenario, "c000", body, clock, BusWorld(endpoint, "c000"), service.assignment,
                             advance_body=body.advance_to, own_commands=not grouped)
            commands = GroupCommands(robot_bus, [node], [rid for rid, _ in scenario.roster()]) if grouped else None
            eventually(lambda: robot_bus.pending() == 0 and world_bus.pending() == 0, robot_bus.pump, wait_s=1.0)
            node.decide()  # senses first: the pause comes while it waits
            assert answered_after_ack == [True]
            assert b'"command_id":"p1"' in acked[0] and b'"status":"accepted"' in acked[0]
            assert node.brain.orders.mode == "paused"
            if commands is not None:
                commands.close()
            node.close()
        finally:
            stop.set()
            pumping.join(5.0)
            service.close()
            robot_bus.close()
            world_bus.close()
