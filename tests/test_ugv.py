"""The UGV body: the experiment's kinematic model behind the Body port, advanced by its own clock."""

import math

import pytest

from hrt.body import Body, BodyMode
from hrt.capabilities import RobotKind
from hrt.clock import LockstepClock
from vehicles.ugv.kinematic import KinematicUGV


def test_a_ugv_is_a_body_that_moves_with_its_clock_and_spends_the_experiments_energy():
    clock = LockstepClock()
    ugv = KinematicUGV("c1", RobotKind.CARRIER, 0.0, 0.0, energy_per_m=0.0045, clock=clock)
    assert isinstance(ugv, Body)
    ugv.goto(0.0, 10.0, speed_m_s=1.0)
    clock.advance(4.0)
    ugv.advance_to()
    assert ugv.state().position_m[1] == pytest.approx(4.0)
    clock.advance(20.0)
    ugv.advance_to()
    state = ugv.state()
    assert state.position_m[:2] == (0.0, 10.0) and state.mode == BodyMode.HOLDING
    assert state.energy_fraction == pytest.approx(1 - 0.045)  # 10 m at 0.45 % per metre
    assert state.stamp_s == pytest.approx(24.0)


def test_stop_latches_and_charging_fills_the_battery():
    clock = LockstepClock()
    ugv = KinematicUGV("s1", RobotKind.SUPPLIER, 0.0, 0.0, energy_per_m=0.01, clock=clock)
    ugv.stop()
    ugv.goto(80.0, 0.0, 2.0)
    clock.advance(5.0)
    ugv.advance_to()
    assert ugv.state().position_m[0] == 0.0 and ugv.state().mode == BodyMode.STOPPED
    ugv.release()
    ugv.goto(80.0, 0.0, 2.0)
    clock.advance(40.0)
    ugv.advance_to()
    assert ugv.state().energy_fraction == pytest.approx(0.2)  # 80 m at 1 % per metre
    ugv.charge(10.0)
    clock.advance(5.0)
    ugv.advance_to()
    assert ugv.state().mode == BodyMode.CHARGING and ugv.state().energy_fraction == pytest.approx(0.2)
    clock.advance(5.0)
    ugv.advance_to()
    assert ugv.state().energy_fraction == 1.0 and ugv.state().mode == BodyMode.HOLDING


def test_an_observer_is_not_a_ugv():
    with pytest.raises(ValueError, match="carrier or a supplier"):
        KinematicUGV("o1", RobotKind.OBSERVER, 0, 0, 0.0015, LockstepClock())


def test_a_body_keeps_clear_of_the_robots_it_is_told_of_and_gets_past_them():
    import math

    from hrt.clock import LockstepClock
    from hrt.capabilities import RobotKind as Kind
    from vehicles.ugv.kinematic import KinematicBody

    clock = LockstepClock()
    body = KinematicBody("c000", Kind.CARRIER, 0.0, 0.0, 0.0, clock, physics_dt_s=0.25, safety_distance_m=1.5)
    body.set_neighbours([(0.0, 5.0), (50.0, 50.0)])  # one standing right on its way north
    body.goto(0.0, 10.0, 1.0)
    closest = math.inf
    for _ in range(200):
        clock.advance(0.25)
        body.advance_to()
        closest = min(closest, math.hypot(body.xy[0], body.xy[1] - 5.0))
    assert closest >= 1.5 - 1e-9  # never inside the safety distance of the robot in the way
    assert math.hypot(body.xy[0], body.xy[1] - 10.0) < 1e-6  # and it got round it to its goal
    body.set_neighbours([])  # told of nobody: the old ones no longer count
    body.goto(0.0, 0.0, 1.0)
    for _ in range(80):
        clock.advance(0.25)
        body.advance_to()
    assert math.hypot(body.xy[0], body.xy[1]) < 1e-6  # straight back through where the other stood


def _pass_a_person(told: bool) -> list[tuple[float, float]]:
    """A carrier sent at 5 m/s along y = 0 past a person standing 2 m off its path at x = 20, told of her once at
    the start and never again (a node that does not decide in between): (distance to her, speed) per step."""
    clock = LockstepClock()
    ugv = KinematicUGV("c1", RobotKind.CARRIER, 0.0, 0.0, energy_per_m=0.0, clock=clock)
    if told:
        ugv.keep_clear_of_people([(20.0, 2.0)], caution_m=3.0, speed_limit_m_s=0.5, walker_speed_m_s=0.0)
    ugv.goto(40.0, 0.0, speed_m_s=5.0)
    trace, last_x = [], 0.0
    for _ in range(200):
        clock.advance(0.25)
        ugv.advance_to()
        x, y, _ = ugv.state().position_m
        trace.append((math.hypot(x - 20.0, y - 2.0), (x - last_x) / 0.25))
        last_x = x
    return trace


def test_a_body_slows_to_the_peoples_limit_near_a_person_between_decisions_and_speeds_up_after():
    trace = _pass_a_person(told=True)
    assert all(speed <= 0.5 + 1e-9 for d, speed in trace if d <= 3.0)
    assert trace[-1][0] == pytest.approx(math.hypot(20.0, 2.0))  # it got past her, to its goal
    assert max(speed for d, speed in trace if d > 6.0) == pytest.approx(5.0)  # full speed away from her
    untold = _pass_a_person(told=False)
    assert any(speed > 0.5 for d, speed in untold if d <= 3.0)  # the rule is the body's, not the path's


def test_the_margin_round_a_person_grows_with_how_long_ago_she_was_seen():
    def first_step_after(wait_s: float) -> float:
        clock = LockstepClock()
        ugv = KinematicUGV("c1", RobotKind.CARRIER, 0.0, 0.0, energy_per_m=0.0, clock=clock)
        # she walks at 1 m/s, seen 12 m away: 3 m of caution, plus wherever she may have walked since
        ugv.keep_clear_of_people([(12.0, 0.0)], caution_m=3.0, speed_limit_m_s=0.5, walker_speed_m_s=1.0)
        clock.advance(wait_s)
        ugv.advance_to()  # standing still meanwhile
        ugv.goto(-40.0, 0.0, speed_m_s=5.0)
        clock.advance(0.25)
        ugv.advance_to()
        return -ugv.state().position_m[0]

    assert first_step_after(0.0) == pytest.approx(1.25)  # just seen 12 m off: a full step
    assert first_step_after(10.0) == pytest.approx(0.125)  # 10 s ago: she may be within 3 m by now


def test_a_neighbour_seen_moving_is_kept_clear_of_where_it_was_and_where_it_would_be_going_on():
    from hrt.clock import LockstepClock
    from hrt.capabilities import RobotKind as Kind
    from vehicles.ugv.kinematic import GHOST_HORIZON_S, GHOSTS, KinematicBody

    clock = LockstepClock()
    body = KinematicBody("c000", Kind.CARRIER, 0.0, 0.0, 0.0, clock, physics_dt_s=0.1, safety_distance_m=1.5)
    # the first seen 0.2 s ago moving at -2 m/s; the second's velocity is not known
    body.set_neighbours([(10.0, 0.0), (0.0, 8.0)], [(-2.0, 0.0)], [0.2])
    going_on = 1 + GHOSTS  # the fleet's row of the first neighbour, going on
    assert body.fleet.xy[going_on].tolist() == pytest.approx([10.0 - 2.0 * 0.2, 0.0])
    clock.advance(0.5)
    body.advance_to()
    # placed before each step: after five steps of 0.1 s, where it would be 0.2 + 0.4 s after it was seen
    assert body.fleet.xy[going_on].tolist() == pytest.approx([10.0 - 2.0 * 0.6, 0.0])
    assert body.fleet.xy[1].tolist() == [10.0, 0.0]  # and where it was, in case it stopped
    assert body.fleet.xy[2].tolist() == [0.0, 8.0]  # no velocity: it stands where it was seen, once
    assert body.fleet.xy[going_on + 1][0] > 1e5  # parked: out of everyone's way
    clock.advance(5.0)
    body.advance_to()
    assert body.fleet.xy[going_on].tolist() == pytest.approx([10.0 - 2.0 * GHOST_HORIZON_S, 0.0])  # no further
    body.set_neighbours([(3.0, 3.0)], [(1.0, 1.0)], [0.0])  # news of it: from there, from now
    assert body.fleet.xy[1].tolist() == [3.0, 3.0] and body.fleet.xy[going_on].tolist() == [3.0, 3.0]
