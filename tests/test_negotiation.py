"""Negotiation and agreement: right of way, the task auction, conflict detection, and both in whole trials."""

import numpy as np
import pytest
from sim_harness import scenario

from hrt.bus import InMemoryBus
from hrt.negotiation import Bid, CollisionMonitor, Release, TaskMarket, right_of_way
from hrt.runner import Trial
from hrt.scenario import PAPER_SCENARIOS, load_scenario


def test_the_robot_with_the_least_energy_goes_first_ties_by_id():
    assert right_of_way(["a", "b", "c"], [0.9, 0.4, 0.7]) == "b"
    assert right_of_way(["c", "a", "b"], [0.5, 0.5, 0.9]) == "a"
    with pytest.raises(ValueError):
        right_of_way([], [])


def market(n_victims: int = 10) -> tuple[InMemoryBus, TaskMarket, list]:
    bus = InMemoryBus()
    m = TaskMarket(bus, "t", n_victims)
    seen = []
    bus.subscribe("team/t/awards", lambda key, awards: seen.append(awards))
    return bus, m, seen


def test_two_bidders_for_one_victim_the_cheaper_wins_the_other_gets_its_next_choice():
    bus, m, seen = market()
    bus.publish("team/t/bid", Bid("r1", "carry", (3, 4), (10.0, 12.0)))
    bus.publish("team/t/bid", Bid("r2", "carry", (3, 5), (8.0, 30.0)))
    bus.pump()
    m.resolve()
    bus.pump()
    assert seen[-1].won == {"r1": 4, "r2": 3}
    assert seen[-1].owned["carry"] == (3, 4)


def test_a_victim_stays_owned_until_released_and_is_never_awarded_again_once_served():
    bus, m, seen = market()
    bus.publish("team/t/bid", Bid("r1", "carry", (3,), (1.0,)))
    bus.pump(); m.resolve(); bus.pump()
    bus.publish("team/t/bid", Bid("r2", "carry", (3,), (0.5,)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"r2": None}  # owned by r1
    bus.publish("team/t/release", Release("r1", "carry", 3))  # given back
    bus.publish("team/t/bid", Bid("r2", "carry", (3,), (0.5,)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"r2": 3}
    bus.publish("team/t/release", Release("r2", "carry", 3, done=True))  # served
    bus.publish("team/t/bid", Bid("r1", "carry", (3,), (0.1,)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"r1": None}
    assert 3 in seen[-1].owned["carry"]


def test_a_release_from_a_robot_that_does_not_own_the_victim_changes_nothing():
    bus, m, seen = market()
    bus.publish("team/t/bid", Bid("r1", "carry", (2,), (1.0,)))
    bus.pump(); m.resolve(); bus.pump()
    bus.publish("team/t/release", Release("r9", "carry", 2))
    bus.pump()
    assert m.owner == {("carry", 2): "r1"}


def test_carry_and_supply_of_one_victim_are_separate_tasks():
    bus, m, seen = market()
    bus.publish("team/t/bid", Bid("c", "carry", (1,), (1.0,)))
    bus.publish("team/t/bid", Bid("s", "supply", (1,), (1.0,)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"c": 1, "s": 1}


def test_random_auctions_never_award_a_victim_to_two_robots():
    rng = np.random.default_rng(4)
    bus, m, seen = market(30)
    holding: dict[str, int] = {}
    served: set[int] = set()
    for _ in range(300):
        for robot in (f"r{k}" for k in range(8)):
            if robot in holding:
                if rng.random() < 0.3:
                    victim = holding.pop(robot)
                    done = bool(rng.random() < 0.5)
                    if done:
                        served.add(victim)
                    bus.publish("team/t/release", Release(robot, "carry", victim, done))
            else:
                victims = tuple(int(v) for v in rng.choice(30, 3, replace=False))
                bus.publish("team/t/bid", Bid(robot, "carry", victims, tuple(rng.random(3))))
        bus.pump()
        awards = m.resolve()
        bus.pump()
        if awards is None:
            continue
        for robot, victim in awards.won.items():
            if victim is not None:
                assert victim not in holding.values() and victim not in served
                holding[robot] = victim
    assert len(served) > 10


def test_the_monitor_finds_robots_heading_into_each_other_only():
    monitor = CollisionMonitor(InMemoryBus(), conflict_distance_m=2.5, horizon_s=1.0)
    ids = ["a", "b", "c", "d", "e", "f"]
    xy = np.array([[0, 0], [4, 0], [20, 0], [20, 3], [40, 0], [41, 0]], float)
    heading = np.array([[1, 0], [-1, 0], [1, 0], [1, 0], [1, 0], [0, 0]], float)
    speed = np.array([2.0, 2.0, 2.0, 2.0, 2.0, 0.0])
    groups = monitor.detect(ids, xy, heading, speed, np.ones(6))
    # a and b meet head-on; c and d go side by side; f stands (the safety reflex handles e behind it)
    assert [g.members for g in groups] == [("a", "b")]


def pairwise_owner_check(trial: Trial) -> list[str]:
    """Follow every award and release on the bus: a victim is never held by two robots, nor awarded once served."""
    problems: list[str] = []
    holder: dict[tuple[str, str, int], str] = {}
    served: set[tuple[str, str, int]] = set()

    def on_awards(key, awards):
        team = key.split("/")[1]
        for robot, victim in awards.won.items():
            if victim is None:
                continue
            task = trial.by_id[robot].beliefs.task_kind
            k = (team, task, victim)
            if k in holder or k in served:
                problems.append(f"{k} awarded to {robot} while held by {holder.get(k)} or served")
            holder[k] = robot

    def on_release(key, release):
        k = (key.split("/")[1], release.task, release.victim)
        if holder.get(k) == release.robot_id:
            del holder[k]
            if release.done:
                served.add(k)

    trial.bus.subscribe("team/*/awards", on_awards)
    trial.bus.subscribe("team/*/release", on_release)
    return problems


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_in_the_paper_scenarios_no_victim_is_awarded_twice_and_robots_keep_their_distance(name):
    trial = Trial(load_scenario(name).with_duration(120.0), seed=3)
    problems = pairwise_owner_check(trial)
    result = trial.run()
    assert problems == []
    assert result.rescued > 0
    assert result.min_separation_m >= trial.scenario.simulation.safety_distance_m - 1e-9
    # every rescue is counted once
    assert result.rescued == int((trial.world.status == 2).sum())


def test_a_crowded_team_negotiates_and_still_keeps_its_distance():
    trial = Trial(scenario(team="carrier = 4\nobserver = 4", victims=30, cooperative=True,
                           victim_box=(-3.0, 3.0, 15.0, 20.0), duration_s=120.0), seed=1)
    result = trial.run()
    assert result.collisions_avoided > 0
    assert result.min_separation_m >= 1.5 - 1e-9
    assert result.rescued > 10


def test_winning_the_first_victim_of_a_round_plan_reserves_the_rest_for_the_planner():
    bus, m, seen = market()
    bus.publish("team/t/bid", Bid("o", "carry", (6,), (1.0,)))  # an observer owns 6 before the carrier plans
    bus.pump(); m.resolve(); bus.pump()
    bus.publish("team/t/bid", Bid("c", "carry", (1, 7), (5.0, 9.0), ((1, 2, 3, 6), (7, 8))))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"c": 1}
    assert seen[-1].reserved == {"c": (2, 3)}  # 6 was owned already: not the carrier's to reserve
    assert seen[-1].owned["carry"] == (1, 2, 3, 6)
    bus.publish("team/t/release", Release("c", "carry", 1, done=True))
    bus.publish("team/t/bid", Bid("o", "carry", (2, 3, 4), (0.1, 0.2, 0.3)))  # cheaper, but 2 and 3 are reserved
    bus.publish("team/t/bid", Bid("c", "carry", (3,), (1.0,)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"o": None, "c": 3}  # o still holds 6: one task at a time
    bus.publish("team/t/release", Release("o", "carry", 6, done=True))
    bus.publish("team/t/bid", Bid("o", "carry", (2, 4), (0.1, 0.2)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"o": 4}
    assert seen[-1].reserved == {"c": (2,)}
    bus.publish("team/t/release", Release("c", "carry", -1, round_over=True))  # delivered: 2 is free again
    bus.publish("team/t/release", Release("o", "carry", 4, done=True))
    bus.publish("team/t/bid", Bid("o", "carry", (2,), (0.1,)))
    bus.pump(); m.resolve(); bus.pump()
    assert seen[-1].won == {"o": 2}
    assert seen[-1].reserved == {}


def test_in_the_cooperative_team_carriers_keep_to_their_planned_rounds_and_come_home_full():
    trial = Trial(load_scenario("3C3O-C"), seed=106)
    problems: list[str] = []
    reserved: dict[str, tuple[int, ...]] = {}
    deliveries: list[tuple[str, int]] = []

    def on_awards(key, awards):
        for robot, victim in awards.won.items():
            others = [r for r, plan in reserved.items() if r != robot and victim in plan]
            if victim is not None and others:
                problems.append(f"{victim} awarded to {robot} while reserved for {others}")
        reserved.clear()
        reserved.update(awards.reserved)

    trial.bus.subscribe("team/*/awards", on_awards)
    drop_off = trial.world.drop_off

    def counting_drop_off(robot_xy, victims):
        result = drop_off(robot_xy, victims)
        if result.ok:
            deliveries.append((trial.brains[int(np.argmin(np.hypot(*(trial.fleet.xy - robot_xy).T)))].beliefs.robot_id,
                               result.count))
        return result

    trial.world.drop_off = counting_drop_off
    trial.run()
    assert problems == []
    carried = [count for robot, count in deliveries if robot.startswith("c")]
    assert len(carried) >= 6  # at least two rounds each
    assert set(carried) == {8}  # every round a full load: none cut short by a cluster emptied under it
