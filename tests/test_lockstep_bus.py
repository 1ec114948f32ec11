"""Lockstep over a bus: the lockstep runner with every brain behind the bus gives exactly run_trial's result."""

import pytest

from hrt.bus import InMemoryBus
from hrt.clock import LockstepClock
from hrt.envelope import EnvelopeCodec
from hrt.lockstep_bus import LockstepRobot, remote_brains, serve_rules
from hrt.messages import MESSAGE_TYPES
from hrt.runner import Trial, run_trial
from hrt.scenario import load_scenario
from hrt.world_client import BusWorld
from hrt import keys


@pytest.mark.parametrize("name, duration_s", [("3C3O-C", 80.0), ("6C", 200.0), ("default", 80.0)])
def test_brains_behind_an_encoding_bus_give_the_in_process_result(name, duration_s):
    scenario = load_scenario(name).with_duration(duration_s)
    bus = InMemoryBus(EnvelopeCodec(MESSAGE_TYPES), sender="world", clock=LockstepClock())
    trial = Trial(scenario, seed=4, brain_factory=remote_brains(bus))
    serve_rules(bus, trial.world_port, trial.assignment)
    robots = []
    for robot_id, _ in scenario.roster():
        endpoint = bus.endpoint(robot_id)
        robot = LockstepRobot(scenario, robot_id, BusWorld(endpoint, robot_id), trial.assignment)
        endpoint.serve(keys.robot_step(robot_id), robot.step)
        robots.append(robot)
    remote = trial.run()
    assert remote == run_trial(scenario, seed=4)
    assert remote.rescued > 0
    assert all(r.steps == duration_s / 0.5 for r in robots)  # one step per decision tick, for every robot
