"""Failsafes through the MAVLink endpoint (point mass, lockstep time), as the ground station sees them.

Documented behaviour (vehicles/uav/failsafe.py, docs/uav_endpoint.md): no heartbeat for FS_LINK_HOLD_S -> HOLD,
FS_LINK_RTL_S later -> RTL; battery below FS_BATT_LOW_PCT -> RTL, below FS_BATT_CRIT_PCT -> LAND; outside
FENCE_RADIUS_M or above FENCE_ALT_MAX_M -> RTL. Every failsafe latches: only an explicit command resumes.
"""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from uav_harness import HOME, GroundStation, latlon_to_local, local_to_latlon
from vehicles.uav.point_mass import PointMassVehicle

L = mavutil.mavlink
# The generic flavour's custom modes (docs/uav_endpoint.md): unlike PX4's, HOLD and GUIDED look different on the wire
HOLD, GUIDED, RTL, LAND = 11, 12, 16, 15
GENERIC = "generic"
STEP_S = 0.05


def fly_out(g: GroundStation, north_m: float = 100.0, alt_m: float = 20.0) -> None:
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + alt_m) == 0
    assert g.wait_state(lambda s: abs(s.rel_alt_m - alt_m) < 0.3, 20.0)
    lat, lon = local_to_latlon(north_m, 0.0)
    assert g.command(L.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, lon, HOME.alt_m + alt_m) == 0
    assert g.wait_state(lambda s: math.hypot(s.north_m - north_m, s.east_m) < 1.0, 40.0)


def mode_change(g: GroundStation, custom_mode: int, timeout_s: float):
    return g.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == custom_mode, timeout_s)


def reported_position(g: GroundStation):
    msg = [m for m in g.received if m.get_type() == "GLOBAL_POSITION_INT"][-1]
    return (*latlon_to_local(msg.lat / 1e7, msg.lon / 1e7), msg.relative_alt / 1000)


def test_link_loss_holds_then_returns_at_the_documented_times():
    g = GroundStation(PointMassVehicle(), flavour=GENERIC, params={"FS_LINK_HOLD_S": 3.0, "FS_LINK_RTL_S": 4.0})
    try:
        fly_out(g)
        g.heartbeats = False
        silent_from = g.last_heartbeat_s
        where = (g.state.north_m, g.state.east_m)
        hold = mode_change(g, HOLD, 10.0)
        assert hold is not None
        # HOLD after 3 s of silence (heartbeats report at 1 Hz, so it is seen within 1 s + a step)
        assert 3.0 - STEP_S <= hold._sim_time_s - silent_from <= 3.0 + 1.0 + STEP_S
        rtl = mode_change(g, RTL, 10.0)
        assert rtl is not None
        assert 7.0 - STEP_S <= rtl._sim_time_s - silent_from <= 7.0 + 1.0 + STEP_S
        # it held where it was until then
        north, east, _ = reported_position(g)
        assert math.dist((north, east), where) < 2.0
        assert any("no link" in t for t in g.texts())
        # the link comes back: still returning (latched), then it lands at home and disarms
        g.heartbeats = True
        g.fly(3.0)
        assert g.endpoint.mode.name == "RTL"
        assert g.wait_state(lambda s: s.landed and not s.armed, 90.0)
        north, east, alt = reported_position(g)
        assert math.hypot(north, east) < 3.0
    finally:
        g.close()


def test_low_battery_returns_and_critical_battery_lands():
    # 27 % at start: the point mass drains 175 W from 266 kJ, about 0.066 %/s, so 25 % comes after ~30 s of flight
    g = GroundStation(PointMassVehicle(initial_charge=0.27), flavour=GENERIC)
    try:
        fly_out(g, north_m=80.0)
        rtl = mode_change(g, RTL, 60.0)
        assert rtl is not None
        battery = [m for m in g.received if m.get_type() == "SYS_STATUS"][-1].battery_remaining
        assert 23 <= battery <= 25
        assert any("battery low" in t for t in g.texts())
        # latched: a guided setpoint does not take it back out
        g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_LOCAL_NED, 0b110111111000, 80, 0, -20,
                                                 0, 0, 0, 0, 0, 0, 0, 0)
        g.fly(1.0)
        assert g.endpoint.mode.name == "RTL"
        assert g.wait_state(lambda s: s.landed and not s.armed, 90.0)
        assert math.hypot(g.state.north_m, g.state.east_m) < 3.0
    finally:
        g.close()

    g = GroundStation(PointMassVehicle(initial_charge=0.12), flavour=GENERIC, params={"FS_BATT_LOW_PCT": 5.0})
    try:
        fly_out(g, north_m=60.0)
        land = mode_change(g, LAND, 60.0)
        assert land is not None
        where = (g.state.north_m, g.state.east_m)
        assert math.hypot(*where) > 50.0  # it lands where it is, not at home
        assert g.wait_state(lambda s: s.landed and not s.armed, 60.0)
        assert math.dist((g.state.north_m, g.state.east_m), where) < 2.0
    finally:
        g.close()


@pytest.mark.parametrize("param, value, outside", [("FENCE_RADIUS_M", 90.0, (200.0, 10.0)),
                                                   ("FENCE_ALT_MAX_M", 15.0, (50.0, 30.0))])
def test_fence_breach_returns(param, value, outside):
    g = GroundStation(PointMassVehicle(), flavour=GENERIC)
    try:
        fly_out(g, north_m=120.0)
        # the fence shrinks under the vehicle (as a gust or drift would push it out): it must come back
        g.mav.param_set_send(1, 1, param.encode(), value, L.MAV_PARAM_TYPE_REAL32)
        rtl = mode_change(g, RTL, 2.0)
        assert rtl is not None
        assert any("fence" in t for t in g.texts())
        # an explicit command inside the fence is still obeyed (the latch yields to the operator)...
        lat, lon = local_to_latlon(50.0, 0.0)
        assert g.command(L.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, lon, HOME.alt_m + 10.0) == 0
        assert g.endpoint.mode.name == "GUIDED"
        # ...and one outside it is refused
        lat, lon = local_to_latlon(outside[0], 0.0)
        assert g.command(L.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, lon, HOME.alt_m + outside[1]) == L.MAV_RESULT_DENIED
    finally:
        g.close()


def test_operator_pause_is_latched_until_continue():
    g = GroundStation(PointMassVehicle(), flavour=GENERIC)
    try:
        fly_out(g, north_m=30.0)
        corners = [(60.0, 0.0), (60.0, 60.0)]
        items = [(L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(n, e), 20.0) for n, e in corners]
        assert g.upload_mission(items).type == L.MAV_MISSION_ACCEPTED
        assert g.command(L.MAV_CMD_MISSION_START) == 0
        g.fly(2.0)
        assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 0) == 0
        g.fly(1.0)
        where = (g.state.north_m, g.state.east_m)
        g.fly(20.0)  # the mission does not resume on its own
        assert math.dist((g.state.north_m, g.state.east_m), where) < 0.5
        assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 1) == 0
        assert g.wait_type("MISSION_ITEM_REACHED", 60.0, seq=1) is not None
    finally:
        g.close()
