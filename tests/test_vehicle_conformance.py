"""Every SimulatedVehicle keeps the same observable contract (vehicles/uav/vehicle_api.py).

One scripted sequence, run against each implementation: the JSBSim F450 and the point mass. What is checked is
only what the MAVLink endpoint relies on -- modes, arrival, landing and disarm, refusals, a draining battery --
with tolerances loose enough for any honest flight model (arrival within 1 m, altitude within 0.5 m).
"""

from __future__ import annotations

import math

import pytest

from vehicles.uav.vehicle_api import GuidanceMode, SimulatedVehicle, VehicleState


def make_jsbsim():
    from vehicles.uav.jsbsim_vehicle import JSBSimF450

    return JSBSimF450()


def make_point_mass():
    from vehicles.uav.point_mass import PointMassVehicle  # a broken import must fail, not skip

    return PointMassVehicle()


@pytest.fixture(params=[make_jsbsim, make_point_mass], ids=["jsbsim_f450", "point_mass"])
def vehicle(request) -> SimulatedVehicle:
    return request.param()


def fly_until(vehicle: SimulatedVehicle, done, max_s: float, dt_s: float = 0.05, track=None) -> float | None:
    start = vehicle.state().time_s
    while vehicle.state().time_s - start < max_s:
        vehicle.step(dt_s)
        state = vehicle.state()
        if track is not None:
            track.append(state)
        if done(state):
            return state.time_s - start
    return None


def horizontal_m(state: VehicleState, north_m: float, east_m: float) -> float:
    return math.hypot(state.north_m - north_m, state.east_m - east_m)


def test_it_implements_the_protocol_and_starts_disarmed_on_the_ground(vehicle):
    assert isinstance(vehicle, SimulatedVehicle)
    state = vehicle.state()
    assert state.mode == GuidanceMode.ON_GROUND and state.landed and not state.armed and state.healthy
    assert 0.0 < state.battery_remaining <= 1.0 and state.battery_voltage_v > 0.0
    assert abs(state.rel_alt_m) < 0.1


def test_commands_that_need_flight_are_refused_on_the_ground(vehicle):
    assert not vehicle.takeoff(10.0)  # not armed
    assert not vehicle.goto(10.0, 0.0, 10.0, 5.0)
    assert not vehicle.hold() and not vehicle.land() and not vehicle.return_to_launch(20.0)
    assert vehicle.state().mode == GuidanceMode.ON_GROUND and not vehicle.state().armed
    assert vehicle.arm() and vehicle.state().armed
    assert not vehicle.goto(10.0, 0.0, 10.0, 5.0) and not vehicle.land()
    assert not vehicle.takeoff(0.0) and not vehicle.takeoff(-1.0) and not vehicle.takeoff(math.nan)
    assert vehicle.state().mode == GuidanceMode.ON_GROUND
    assert vehicle.disarm() and not vehicle.state().armed


def test_the_scripted_flight(vehicle):
    start = vehicle.state()
    assert vehicle.arm()
    assert vehicle.takeoff(15.0) and vehicle.state().mode == GuidanceMode.TAKEOFF
    assert fly_until(vehicle, lambda s: s.mode == GuidanceMode.HOLD, 20.0) is not None
    assert vehicle.state().rel_alt_m == pytest.approx(15.0, abs=0.5)
    assert not vehicle.disarm() and vehicle.state().armed  # no disarming in the air

    # go to a point 58.3 m away at 8 m/s
    assert vehicle.goto(50.0, 30.0, 15.0, 8.0) and vehicle.state().mode == GuidanceMode.GOTO
    took_s = fly_until(vehicle, lambda s: s.mode == GuidanceMode.HOLD, 30.0)
    assert took_s is not None and took_s >= math.hypot(50.0, 30.0) / 8.0
    assert horizontal_m(vehicle.state(), 50.0, 30.0) < 1.0
    assert vehicle.state().rel_alt_m == pytest.approx(15.0, abs=0.5)

    # bad numbers change nothing
    assert not vehicle.goto(0.0, 0.0, 15.0, 0.0) and not vehicle.goto(0.0, 0.0, 15.0, -3.0)
    assert not vehicle.goto(0.0, 0.0, -5.0, 5.0)
    assert vehicle.state().mode == GuidanceMode.HOLD

    # hold stays put
    assert vehicle.hold() and vehicle.state().mode == GuidanceMode.HOLD
    fly_until(vehicle, lambda s: False, 3.0)
    assert horizontal_m(vehicle.state(), 50.0, 30.0) < 1.0

    flown = vehicle.state()
    assert flown.battery_remaining < start.battery_remaining
    assert flown.energy_used_j > start.energy_used_j
    assert flown.time_s > start.time_s

    # return to launch: climbs to 20 m, flies home, lands, disarms
    assert vehicle.return_to_launch(20.0) and vehicle.state().mode == GuidanceMode.RTL
    track: list[VehicleState] = []
    assert fly_until(vehicle, lambda s: not s.armed, 90.0, track=track) is not None
    assert {s.mode for s in track} <= {GuidanceMode.RTL, GuidanceMode.LAND, GuidanceMode.ON_GROUND}
    assert max(s.rel_alt_m for s in track) > 19.5
    home = vehicle.state()
    assert home.mode == GuidanceMode.ON_GROUND and home.landed and home.healthy
    assert horizontal_m(home, 0.0, 0.0) < 1.0 and abs(home.rel_alt_m) < 0.1
    assert home.battery_remaining < flown.battery_remaining


def test_numbers_that_are_not_finite_are_refused_and_change_nothing(vehicle):
    nan, inf = math.nan, math.inf
    assert vehicle.arm()
    assert not vehicle.takeoff(inf) and not vehicle.takeoff(-inf) and not vehicle.takeoff(nan)
    assert vehicle.state().mode == GuidanceMode.ON_GROUND and vehicle.state().landed
    assert vehicle.takeoff(10.0)
    assert fly_until(vehicle, lambda s: s.mode == GuidanceMode.HOLD, 20.0) is not None
    held = vehicle.state()
    good = (5.0, 5.0, 10.0, 3.0)  # north, east, alt, speed
    for position in range(4):
        for bad in (nan, inf, -inf):
            args = list(good)
            args[position] = bad
            assert not vehicle.goto(*args), f"goto{tuple(args)} accepted"
    assert not vehicle.return_to_launch(nan) and not vehicle.return_to_launch(inf)
    assert vehicle.state().mode == GuidanceMode.HOLD
    fly_until(vehicle, lambda s: False, 2.0)
    still = vehicle.state()
    assert still.mode == GuidanceMode.HOLD and horizontal_m(still, held.north_m, held.east_m) < 0.5
    assert still.rel_alt_m == pytest.approx(10.0, abs=0.5)
    for bad_dt in (nan, inf):
        with pytest.raises(ValueError):
            vehicle.step(bad_dt)
    assert vehicle.state().time_s == still.time_s


def test_land_where_it_is(vehicle):
    assert vehicle.arm() and vehicle.takeoff(8.0)
    assert fly_until(vehicle, lambda s: s.mode == GuidanceMode.HOLD, 15.0) is not None
    above = vehicle.state()
    assert vehicle.land() and vehicle.state().mode == GuidanceMode.LAND
    assert fly_until(vehicle, lambda s: not s.armed, 30.0) is not None
    down = vehicle.state()
    assert down.mode == GuidanceMode.ON_GROUND and down.landed and abs(down.rel_alt_m) < 0.1
    assert horizontal_m(down, above.north_m, above.east_m) < 0.5
    assert vehicle.arm()  # ready to fly again


def test_time_advances_by_the_steps_and_a_negative_step_is_refused(vehicle):
    t0 = vehicle.state().time_s
    for _ in range(20):
        vehicle.step(0.05)
    assert vehicle.state().time_s - t0 == pytest.approx(1.0, abs=1.0 / 120.0)
    vehicle.step(0.0)
    with pytest.raises(ValueError):
        vehicle.step(-0.1)


def test_the_battery_is_set_only_disarmed_on_the_ground(vehicle):
    assert vehicle.arm() and vehicle.takeoff(6.0)
    assert fly_until(vehicle, lambda s: s.mode == GuidanceMode.HOLD, 15.0) is not None
    flying = vehicle.state()
    assert flying.battery_remaining < 1.0
    assert not vehicle.set_battery_remaining(1.0)  # no swap in the air
    assert vehicle.state().battery_remaining == flying.battery_remaining
    assert vehicle.land() and fly_until(vehicle, lambda s: not s.armed, 20.0) is not None
    assert vehicle.arm()
    assert not vehicle.set_battery_remaining(1.0)  # nor armed on the ground
    assert vehicle.disarm()
    down = vehicle.state()
    for bad in (-0.01, 1.01, math.nan, math.inf):
        assert not vehicle.set_battery_remaining(bad), bad
    assert vehicle.state().battery_remaining == down.battery_remaining

    assert vehicle.set_battery_remaining(0.4)
    assert vehicle.state().battery_remaining == pytest.approx(0.4, abs=1e-9)
    assert vehicle.state().energy_used_j == pytest.approx(down.energy_used_j)  # consumption is not undone
    assert vehicle.set_battery_remaining(1.0)
    full = vehicle.state()
    assert full.battery_remaining == pytest.approx(1.0, abs=1e-9) and full.battery_voltage_v > down.battery_voltage_v
    # and it drains again from full when flown
    assert vehicle.arm() and vehicle.takeoff(6.0)
    assert fly_until(vehicle, lambda s: s.mode == GuidanceMode.HOLD, 15.0) is not None
    again = vehicle.state()
    assert again.battery_remaining < 1.0 and again.energy_used_j > full.energy_used_j
