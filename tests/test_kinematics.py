"""The batched kinematic fleet: motion, the paper's energy per moving step, charging, and the safety reflex."""

import numpy as np
import pytest

from hrt.body import Body, BodyMode
from hrt.capabilities import RobotKind
from hrt.kinematics import KinematicFleet, close_pairs, min_separation_m, neighbours

CARRIER_PER_M = 0.045 / 100 / 0.1  # 0.045 % of a battery per 0.1 m step


def fleet(xy, energy_per_m=CARRIER_PER_M, safety=1.5, **kwargs) -> KinematicFleet:
    n = len(xy)
    return KinematicFleet(
        [f"r{i}" for i in range(n)], [RobotKind.CARRIER] * n, np.array(xy, float),
        energy_per_m=np.full(n, energy_per_m), safety_distance_m=safety, rng=np.random.default_rng(0), **kwargs,
    )


def test_a_fleet_robot_is_a_body():
    assert isinstance(fleet([(0, 0)]).body(0), Body)


def test_goto_moves_at_the_commanded_speed_and_stops_on_the_goal():
    f = fleet([(0, 0)])
    body = f.body(0)
    body.goto(3.0, 4.0, speed_m_s=1.0)
    f.step(1.0)
    assert body.state().position_m[:2] == pytest.approx((0.6, 0.8))
    assert body.state().mode == BodyMode.MOVING
    for _ in range(10):
        f.step(1.0)
    assert body.state().position_m[:2] == (3.0, 4.0)
    assert body.state().mode == BodyMode.HOLDING


def test_energy_is_spent_per_moving_step_of_distance():
    f = fleet([(0, 0)])
    f.goto(0, 10.0, 0.0, 2.0)
    for _ in range(20):
        f.step(0.25)
    # 10 m is 100 moving steps of 0.1 m at 0.045 % each: 4.5 % of a battery
    assert f.energy[0] == pytest.approx(1 - 0.045)
    assert f.energy_used[0] == pytest.approx(0.045)
    assert f.distance_m[0] == pytest.approx(10.0)


def test_holding_costs_nothing_and_an_empty_battery_stops_the_robot():
    f = fleet([(0, 0)])
    f.hold(0)
    f.step(10.0)
    assert f.energy[0] == 1.0
    f.energy[0] = 0.009  # 2 m worth
    f.goto(0, 100.0, 0.0, 1.0)
    for _ in range(10):
        f.step(1.0)
    assert f.xy[0, 0] == pytest.approx(2.0) and f.energy[0] == pytest.approx(0.0)


def test_charging_fills_the_battery_after_its_duration_and_blocks_motion_meanwhile():
    f = fleet([(0, 0)])
    f.energy[0] = 0.2
    f.charge(0, 10.0)
    f.goto(0, 5.0, 0.0, 1.0)  # ignored while charging
    f.step(5.0)
    assert f.mode[0] == list(BodyMode).index(BodyMode.CHARGING) and f.energy[0] == 0.2
    f.step(5.0)
    assert f.energy[0] == 1.0 and f.body(0).mode == BodyMode.HOLDING


def test_a_busy_robot_stays_put_until_its_handling_time_is_over():
    f = fleet([(0, 0)])
    f.busy(0, 2.0)
    f.goto(0, 10.0, 0.0, 1.0)
    f.step(1.0)
    assert f.xy[0].tolist() == [0.0, 0.0]
    f.step(1.0)
    f.step(1.0)
    assert f.xy[0, 0] == pytest.approx(1.0)


def test_stop_latches_until_released():
    f = fleet([(0, 0)])
    f.stop(0)
    f.goto(0, 10.0, 0.0, 1.0)
    f.step(1.0)
    assert f.xy[0, 0] == 0.0 and f.body(0).mode == BodyMode.STOPPED
    f.release(0)
    f.goto(0, 10.0, 0.0, 1.0)
    f.step(1.0)
    assert f.xy[0, 0] == pytest.approx(1.0)


@pytest.mark.parametrize("speed, dt", [(1.0, 0.1), (10.0, 0.25), (10.0, 1.0)])
def test_two_robots_head_on_never_come_closer_than_the_safety_distance(speed, dt):
    f = fleet([(0, 0), (20, 0.2)])
    f.energy[1] = 0.9  # robot 1 has the right of way
    f.goto(0, 20.0, 0.0, speed)
    f.goto(1, 0.0, 0.2, speed)
    closest = np.inf
    for _ in range(int(60 / dt)):
        before = f.xy.copy()
        f.step(dt)
        # the sweep between the two samples, finely: no passing through each other between steps
        for t in np.linspace(0, 1, 21):
            p = before + (f.xy - before) * t
            closest = min(closest, float(np.hypot(*(p[0] - p[1]))))
    assert closest >= 1.5 - 1e-9
    assert f.xy[0, 0] > f.xy[1, 0]  # they got past each other (steering around), not stuck


def test_a_crowd_keeps_its_distance():
    rng = np.random.default_rng(5)
    start = np.array([(x * 3.0, y * 3.0) for x in range(5) for y in range(5)])
    f = fleet(start)
    goals = rng.permutation(start)
    for i, g in enumerate(goals):
        f.goto(i, g[0], g[1], 2.0)
    for _ in range(200):
        f.step(0.25)
        assert min_separation_m(f.xy) >= 1.5 - 1e-9


def test_close_pairs_by_the_tree_match_brute_force():
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 100, (400, 2))
    xy[0], xy[1] = (10.0, 10.0), (14.0, 10.0)  # exactly at the radius: not closer than it
    found = close_pairs(xy, 4.0)
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    expected = [(i, j) for i in range(400) for j in range(i + 1, 400) if d[i, j] < 4.0]
    assert sorted(map(tuple, found.tolist())) == expected and len(found) == len(expected)
    assert (0, 1) not in {tuple(p) for p in found.tolist()}
    assert min_separation_m(xy) == pytest.approx(d[np.triu_indices(400, 1)].min())


def test_neighbours_between_two_sets_match_brute_force():
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0, 50, (120, 2)), rng.uniform(0, 50, (300, 2))
    a[0], b[0] = (10.0, 10.0), (10.0, 12.5)  # exactly at the radius: not closer than it
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    expected = [[i, j] for i in range(120) for j in range(300) if d[i, j] < 2.5]
    assert neighbours(a, b, 2.5).tolist() == expected
    assert [0, 0] not in expected
    assert neighbours(a[:0], b, 2.5).shape == (0, 2)


def test_obstacle_encounters_cost_time_and_energy():
    f = fleet([(0, 0)], obstacle_rate_per_m=np.array([50.0]), obstacle_time_s=3.0, obstacle_energy=0.01)
    f.goto(0, 100.0, 0.0, 1.0)
    f.step(1.0)
    assert f.encounters[0] > 0
    assert f.energy_used[0] == pytest.approx(CARRIER_PER_M * 1.0 + 0.01 * f.encounters[0])
    f.step(1.0)
    assert f.xy[0, 0] == pytest.approx(1.0)  # held while it tackles the obstacles
