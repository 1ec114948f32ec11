"""The loop of several robots in one process: each decides at its own phase of the decision period."""

from __future__ import annotations

import os

import pytest

from hrt.clock import LockstepClock
from hrt.robot_group import RobotGroup, decision_phase_s, next_tick_s


def test_phases_spread_the_team_evenly_over_the_decision_period():
    phases = [decision_phase_s(i, 4, 0.5) for i in range(4)]
    assert phases == [0.0, 0.125, 0.25, 0.375]
    assert decision_phase_s(0, 1, 0.5) == 0.0
    assert next_tick_s(0.3, 0.125, 0.5) == 0.625
    assert next_tick_s(0.625, 0.125, 0.5) == 0.625  # a tick due now is due now
    assert next_tick_s(0.0, 0.25, 0.5) == 0.25


class FakeNode:
    def __init__(self, clock, name):
        self.clock, self.robot_id = clock, name
        self.decided, self.advanced = [], []
        self.advance_body = self.advanced.append

    def decide(self):
        self.decided.append(round(self.clock.now_s(), 9))


class SteppingBus:
    """A bus whose wait moves lockstep time on by the timeout (nothing ever arrives)."""

    def __init__(self, clock):
        self.clock, self.waits = clock, 0

    def pump(self, max_items=None, timeout_s=0.0):
        if timeout_s > 0:
            self.waits += 1
            self.clock.advance(timeout_s)
        return 0


def test_every_robot_decides_on_its_own_grid_and_every_body_is_advanced_between():
    clock = LockstepClock(start_s=0.1)
    nodes = [FakeNode(clock, f"c{i}") for i in range(3)]
    phases = [decision_phase_s(i, 3, 0.5) for i in range(3)]
    RobotGroup(nodes, SteppingBus(clock), clock, decision_dt_s=0.5, physics_dt_s=0.1, phases_s=phases).run(until_s=1.6)
    assert [n.decided for n in nodes] == [[0.5, 1.0, 1.5], [pytest.approx(1 / 6), pytest.approx(2 / 3),
                                                             pytest.approx(7 / 6)],
                                          [pytest.approx(1 / 3), pytest.approx(5 / 6), pytest.approx(4 / 3)]]
    gaps = [b - a for a, b in zip(nodes[0].advanced, nodes[0].advanced[1:])]
    assert max(gaps) <= 0.1 + 1e-9  # the bodies move at least every physics step, whoever decides


def test_a_group_needs_robots_and_a_phase_each():
    clock = LockstepClock()
    with pytest.raises(ValueError, match="at least one robot"):
        RobotGroup([], SteppingBus(clock), clock, 0.5, 0.1)
    with pytest.raises(ValueError, match="one phase per robot"):
        RobotGroup([FakeNode(clock, "a")], SteppingBus(clock), clock, 0.5, 0.1, phases_s=[0.0, 0.1])


def grouped_mission():
    from live_harness import LiveInProcess

    from hrt.scenario import load_scenario

    # two groups and one robot on its own subscription, as a mission of mixed processes would have them
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0,
                         groups=[["c000", "c001", "o000"], ["c002", "o001"]])
    acks = []
    live.bus.subscribe("robot/*/ack", lambda key, a: acks.append((key, a)))
    live.run(1.0)
    return live, acks


def command(live, target, command_id, verb="pause"):
    from hrt import keys
    from hrt.messages import Command

    live.bus.publish(keys.robot_cmd(target), Command(command_id=command_id, verb=verb, target=target, operator="op"))
    live.bus.pump()
    live.bus.pump()


def accepted_by(acks, command_id):
    return sorted(a.robot_id for key, a in acks if a.command_id == command_id and a.status == "accepted")


def test_a_group_subscription_gives_a_command_to_exactly_the_robots_it_names_each_acking_once_as_itself():
    live, acks = grouped_mission()
    command(live, "c001", "one")
    assert live.nodes["c001"].brain.orders.mode == "paused" and live.nodes["c000"].brain.orders.mode != "paused"
    command(live, "observer", "kind")
    command(live, "all", "everyone", verb="estop")
    assert accepted_by(acks, "one") == ["c001"]
    assert accepted_by(acks, "kind") == ["o000", "o001", "o002"]
    assert accepted_by(acks, "everyone") == ["c000", "c001", "c002", "o000", "o001", "o002"]  # once each
    assert all(key == f"robot/{a.robot_id}/ack" for key, a in acks)
    assert all(node.brain.orders.mode == "estop" for node in live.nodes.values())
    assert all(not g.refused for g in live.groups)


def test_a_command_for_no_robot_of_the_mission_or_of_the_wrong_type_is_dropped_and_counted_by_every_group():
    from hrt.messages import Command, MissionEvent

    live, acks = grouped_mission()
    before = len(acks)
    command(live, "zz9", "nobody")
    live.bus.publish("robot/c000/cmd", MissionEvent(event="ack", stamp_s=0.0))
    live.bus.publish("robot/c001/cmd", Command(command_id="astray", verb="pause", target="c002", operator="op"))
    live.bus.pump()
    assert len(acks) == before  # nobody answered
    for group in live.groups:
        assert sum(n for (key, why), n in group.refused.items() if key == "robot/zz9/cmd") == 1
        assert sum(n for (key, why), n in group.refused.items() if key == "robot/c000/cmd") == 1
        assert group.refused[("robot/c001/cmd", "a command for 'c002' on the key of 'c001'")] == 1
    solo = live.nodes["o002"]  # takes its commands itself: counts the one on its kind's key for another
    live.bus.publish("robot/observer/cmd", Command(command_id="astray2", verb="pause", target="o002", operator="op"))
    live.bus.pump()
    assert solo.refused[("robot/observer/cmd", "a command for 'o002' on the key of 'observer'")] == 1
    assert len(acks) == before
    command(live, "c002", "still")  # and the groups go on
    assert accepted_by(acks, "still") == ["c002"]


def test_a_group_sends_every_robots_answer_before_anyones_done_each_robot_in_its_own_order():
    live, acks = grouped_mission()
    command(live, "all", "stop")
    for group in (["c000", "c001", "o000"], ["c002", "o001"]):
        statuses = [a.status for _, a in acks if a.command_id == "stop" and a.robot_id in group]
        assert statuses == ["accepted"] * len(group) + ["done"] * len(group)  # a pause of a UGV or UAV is done at once
    alone = [a.status for _, a in acks if a.command_id == "stop" and a.robot_id == "o002"]
    assert alone == ["accepted", "done"]


def test_a_big_mission_gets_one_robot_process_per_core_a_small_one_a_process_per_robot_unless_asked():
    from hrt.commands.mission import GROUP_ABOVE, GROUP_PROCESSES, robots_per_process

    assert GROUP_PROCESSES >= 2
    if hasattr(os, "sched_getaffinity"):  # the cores this process may use (a container's, a taskset's), not the machine's
        assert GROUP_PROCESSES == max(2, len(os.sched_getaffinity(0)))
    assert all(robots_per_process(n, None) == 1 for n in range(1, GROUP_ABOVE + 1))
    for n in (GROUP_ABOVE + 1, 50, 51, 1000):
        per = robots_per_process(n, None)
        processes = -(-n // per)
        assert processes <= GROUP_PROCESSES and per * GROUP_PROCESSES >= n  # at most one a core, nobody left out
        if per > 1:  # and no more robots a process than that: one fewer would need more processes than cores
            assert -(-n // (per - 1)) > GROUP_PROCESSES
    assert robots_per_process(50, 3) == 3  # what the user asked
