"""The MAVLink endpoint flown by a pymavlink ground station on loopback UDP, in lockstep simulated time.

Checked from what the ground station receives (telemetry and ACKs), with positions converted by the test's
own geodesy. Tolerances:
* take off to 20 m: relative altitude reported within 0.5 m of 20 m within 20 s, then held within 0.5 m for 10 s;
* reposition to a point 100 m north: within 2 m of it within 30 s (the cruise is 8 m/s: 12.5 s at best);
* a 4-waypoint mission (a 60 m square at 20 m): MISSION_ITEM_REACHED for every item, in order, within 120 s;
* return to launch: disarmed on the ground within 3 m of home within 90 s.
Run against the point mass, and the same sequence against the JSBSim F450.
"""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from uav_harness import HOME, GroundStation, latlon_to_local, local_to_latlon
from vehicles.uav.point_mass import PointMassVehicle

L = mavutil.mavlink


def make_jsbsim():
    from vehicles.uav.jsbsim_vehicle import JSBSimF450  # a broken import must fail, not skip

    return JSBSimF450()


@pytest.fixture(params=[PointMassVehicle, make_jsbsim], ids=["point_mass", "jsbsim_f450"])
def gcs(request):
    station = GroundStation(request.param())
    yield station
    station.close()


@pytest.fixture
def pm_gcs():
    station = GroundStation(PointMassVehicle())
    yield station
    station.close()


def last_position(gcs: GroundStation):
    msg = [m for m in gcs.received if m.get_type() == "GLOBAL_POSITION_INT"][-1]
    north, east = latlon_to_local(msg.lat / 1e7, msg.lon / 1e7)
    return north, east, msg.relative_alt / 1000.0


def take_off_to_20(gcs: GroundStation) -> None:
    assert gcs.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert gcs.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + 20.0) == L.MAV_RESULT_ACCEPTED
    reached = gcs.wait_for(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and abs(m.relative_alt / 1000 - 20) < 0.5, 20.0)
    assert reached is not None, "did not reach 20 m within 20 s"


def test_heartbeat_is_a_quadrotor_of_the_default_px4_flavour_standing_by_in_hold(pm_gcs):
    hb = pm_gcs.wait_type("HEARTBEAT", 2.0)
    assert hb is not None
    assert hb.type == L.MAV_TYPE_QUADROTOR and hb.autopilot == L.MAV_AUTOPILOT_PX4
    assert hb.custom_mode == (3 << 24 | 4 << 16)  # PX4's AUTO (main 4), sub-mode LOITER (3): "Hold"
    assert hb.base_mode & L.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not hb.base_mode & L.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb._header is not None and pm_gcs.conn.mavlink20()
    # 1 Hz: count heartbeats over 10 simulated seconds
    start = len(pm_gcs.received)
    pm_gcs.fly(10.0)
    count = sum(1 for m in pm_gcs.received[start:] if m.get_type() == "HEARTBEAT")
    assert 9 <= count <= 11


def test_parameters_are_listed_and_read(pm_gcs):
    pm_gcs.mav.param_request_list_send(1, 1)
    pm_gcs.fly(0.2)
    values = {m.param_id: m for m in pm_gcs.received if m.get_type() == "PARAM_VALUE"}
    assert {"FS_LINK_HOLD_S", "FS_LINK_RTL_S", "FS_BATT_LOW_PCT", "FENCE_RADIUS_M", "RTL_ALT_M"} <= set(values)
    count = next(iter(values.values())).param_count
    assert len(values) == count and sorted(m.param_index for m in values.values()) == list(range(count))
    pm_gcs.mav.param_request_read_send(1, 1, b"RTL_ALT_M", -1)
    msg = pm_gcs.wait_type("PARAM_VALUE", 1.0, param_id="RTL_ALT_M")
    assert msg is not None and msg.param_value == 30.0
    pm_gcs.mav.param_set_send(1, 1, b"RTL_ALT_M", 42.0, L.MAV_PARAM_TYPE_REAL32)
    msg = pm_gcs.wait_type("PARAM_VALUE", 1.0, param_id="RTL_ALT_M")
    assert msg is not None and msg.param_value == 42.0


def test_takeoff_goto_mission_return_and_land(gcs):
    take_off_to_20(gcs)
    # held within 0.5 m for 10 s
    start = len(gcs.received)
    gcs.fly(10.0)
    alts = [m.relative_alt / 1000 for m in gcs.received[start:] if m.get_type() == "GLOBAL_POSITION_INT"]
    assert len(alts) >= 40 and max(abs(a - 20.0) for a in alts) < 0.5

    # fly to a point 100 m north
    lat, lon = local_to_latlon(100.0, 0.0)
    t0 = gcs.clock.now_s()
    assert gcs.command(L.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, lon, HOME.alt_m + 20.0) == L.MAV_RESULT_ACCEPTED
    arrived = gcs.wait_for(lambda m: m.get_type() == "GLOBAL_POSITION_INT"
                           and math.dist(latlon_to_local(m.lat / 1e7, m.lon / 1e7), (100.0, 0.0)) < 2.0, 30.0)
    assert arrived is not None, "did not arrive within 2 m in 30 s"
    assert gcs.clock.now_s() - t0 >= 100.0 / 8.0 - 0.5  # cannot beat the cruise speed

    # a 4-waypoint mission: a 60 m square at 20 m above home
    corners = [(100.0, 60.0), (160.0, 60.0), (160.0, 0.0), (100.0, 0.0)]
    items = [(L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(n, e), 20.0) for n, e in corners]
    ack = gcs.upload_mission(items)
    assert ack is not None and ack.type == L.MAV_MISSION_ACCEPTED
    start = len(gcs.received)
    assert gcs.command(L.MAV_CMD_MISSION_START, 0, 0) == L.MAV_RESULT_ACCEPTED
    done = gcs.wait_for(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 3, 120.0)
    assert done is not None, "mission not completed in 120 s"
    reached = [m.seq for m in gcs.received[start:] if m.get_type() == "MISSION_ITEM_REACHED"]
    assert reached == [0, 1, 2, 3]
    # at each report, the last position the ground station had seen was within 3 m of that corner
    position = None
    for msg in gcs.received[start:]:
        if msg.get_type() == "GLOBAL_POSITION_INT":
            position = latlon_to_local(msg.lat / 1e7, msg.lon / 1e7)
        elif msg.get_type() == "MISSION_ITEM_REACHED":
            assert math.dist(position, corners[msg.seq]) < 3.0
    north, east, alt = last_position(gcs)
    assert math.dist((north, east), corners[3]) < 3.0 and abs(alt - 20.0) < 2.0

    # return and land
    assert gcs.command(L.MAV_CMD_NAV_RETURN_TO_LAUNCH) == L.MAV_RESULT_ACCEPTED
    landed = gcs.wait_for(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & L.MAV_MODE_FLAG_SAFETY_ARMED, 90.0)
    assert landed is not None, "not back on the ground within 90 s"
    ext = gcs.wait_type("EXTENDED_SYS_STATE", 2.0)
    assert ext.landed_state == L.MAV_LANDED_STATE_ON_GROUND
    gcs.fly(0.3)
    north, east, alt = last_position(gcs)
    assert math.hypot(north, east) < 3.0 and abs(alt) < 0.5
    assert gcs.endpoint.counters.handler_errors == 0


def test_mission_download_returns_what_was_uploaded(pm_gcs):
    items = [(L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 15.0),
             (L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 20), 15.0),
             (L.MAV_FRAME_GLOBAL_INT, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(-30, 40), HOME.alt_m + 25.0),
             (L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0)]
    items[0] = (items[0][0], items[0][1], 0.0, 0.0, 15.0)
    ack = pm_gcs.upload_mission(items)
    assert ack.type == L.MAV_MISSION_ACCEPTED
    pm_gcs.mav.mission_request_list_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    count = pm_gcs.wait_type("MISSION_COUNT", 1.0)
    assert count.count == 4
    for seq, (frame, command, lat, lon, z) in enumerate(items):
        pm_gcs.mav.mission_request_int_send(1, 1, seq, L.MAV_MISSION_TYPE_MISSION)
        item = pm_gcs.wait_type("MISSION_ITEM_INT", 1.0, seq=seq)
        assert (item.frame, item.command, item.x, item.y) == (frame, command, round(lat * 1e7), round(lon * 1e7))
        assert item.z == pytest.approx(z, abs=1e-3)
    # the full flight of this mission: takeoff, two waypoints, return and land
    assert pm_gcs.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    start = len(pm_gcs.received)
    assert pm_gcs.command(L.MAV_CMD_MISSION_START, 0, 0) == L.MAV_RESULT_ACCEPTED
    assert pm_gcs.wait_for(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 3, 150.0) is not None
    assert [m.seq for m in pm_gcs.received[start:] if m.get_type() == "MISSION_ITEM_REACHED"] == [0, 1, 2, 3]
    assert not pm_gcs.state.armed and pm_gcs.state.landed
    pm_gcs.mav.mission_clear_all_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    assert pm_gcs.wait_type("MISSION_ACK", 1.0).type == L.MAV_MISSION_ACCEPTED
    pm_gcs.mav.mission_request_list_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    assert pm_gcs.wait_type("MISSION_COUNT", 1.0).count == 0


def test_each_command_is_acked_with_the_right_result(pm_gcs):
    g = pm_gcs
    nan = math.nan
    # wrong state on the ground
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, HOME.alt_m + 10) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.command(L.MAV_CMD_NAV_LAND) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.command(L.MAV_CMD_NAV_RETURN_TO_LAUNCH) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 0) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.command(L.MAV_CMD_MISSION_START) == L.MAV_RESULT_TEMPORARILY_REJECTED  # no mission
    # invalid parameters
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 7) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_REQUEST_MESSAGE, 9999) == L.MAV_RESULT_DENIED
    # unsupported commands
    for command in (L.MAV_CMD_DO_SET_SERVO, L.MAV_CMD_PREFLIGHT_CALIBRATION, L.MAV_CMD_DO_FLIGHTTERMINATION, 31999):
        assert g.command(command, 1) == L.MAV_RESULT_UNSUPPORTED
    assert g.command_int(L.MAV_CMD_DO_SET_SERVO, L.MAV_FRAME_GLOBAL_INT) == L.MAV_RESULT_UNSUPPORTED
    # request message: AUTOPILOT_VERSION with capability bits, HOME_POSITION
    mark = g.mark()
    assert g.command(L.MAV_CMD_REQUEST_MESSAGE, L.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == L.MAV_RESULT_ACCEPTED
    version = g.wait_type("AUTOPILOT_VERSION", 1.0, since=mark)
    for bit in (L.MAV_PROTOCOL_CAPABILITY_MAVLINK2, L.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                L.MAV_PROTOCOL_CAPABILITY_COMMAND_INT, L.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert version.capabilities & bit
    mark = g.mark()
    assert g.command(L.MAV_CMD_REQUEST_MESSAGE, L.MAVLINK_MSG_ID_HOME_POSITION) == L.MAV_RESULT_ACCEPTED
    home = g.wait_type("HOME_POSITION", 1.0, since=mark)
    assert (home.latitude, home.longitude, home.altitude) == (round(HOME.lat_deg * 1e7), round(HOME.lon_deg * 1e7), 488000)
    # message interval: ATTITUDE to 2 Hz, then off
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, L.MAVLINK_MSG_ID_ATTITUDE, 500000) == L.MAV_RESULT_ACCEPTED
    start = len(g.received)
    g.fly(10.0)
    n = sum(1 for m in g.received[start:] if m.get_type() == "ATTITUDE")
    assert 19 <= n <= 21
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, L.MAVLINK_MSG_ID_ATTITUDE, -1) == L.MAV_RESULT_ACCEPTED
    start = len(g.received)
    g.fly(3.0)
    assert not any(m.get_type() == "ATTITUDE" for m in g.received[start:])
    # arm, disarm on the ground, arm again, take off by COMMAND_INT (relative frame)
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 0) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert g.command_int(L.MAV_CMD_NAV_TAKEOFF, L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, z=15.0) == L.MAV_RESULT_ACCEPTED
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 15.0) < 0.3, 20.0)
    # in the air: takeoff and disarm are the wrong state
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, HOME.alt_m + 10) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 0) == L.MAV_RESULT_TEMPORARILY_REJECTED
    # set mode Hold (PX4: main 4 AUTO, sub 3 LOITER), then follow a SET_POSITION_TARGET_LOCAL_NED
    assert g.command(L.MAV_CMD_DO_SET_MODE, L.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_DO_SET_MODE, L.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 12) == L.MAV_RESULT_DENIED  # no main mode 12
    g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 1)  # the operator's Hold is latched: continue, so setpoints are followed
    for _ in range(20):
        g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_LOCAL_NED, 0b110111111000, 30.0, -20.0, -15.0,
                                                 0, 0, 0, 0, 0, 0, 0, 0)
        g.fly(0.1)
    assert g.wait_state(lambda s: math.dist((s.north_m, s.east_m, s.rel_alt_m), (30.0, -20.0, 15.0)) < 1.0, 20.0)
    # SET_POSITION_TARGET_GLOBAL_INT
    lat, lon = local_to_latlon(-10.0, 10.0)
    g.mav.set_position_target_global_int_send(0, 1, 1, L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111111000,
                                              round(lat * 1e7), round(lon * 1e7), 12.0, 0, 0, 0, 0, 0, 0, 0, 0)
    assert g.wait_state(lambda s: math.dist((s.north_m, s.east_m, s.rel_alt_m), (-10.0, 10.0, 12.0)) < 1.0, 20.0)
    # pause latches: setpoints are ignored until continue
    assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 0) == L.MAV_RESULT_ACCEPTED
    hold_at = (g.state.north_m, g.state.east_m)
    for _ in range(30):
        g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_LOCAL_NED, 0b110111111000, 60.0, 0.0, -15.0,
                                                 0, 0, 0, 0, 0, 0, 0, 0)
        g.fly(0.2)
    assert math.dist((g.state.north_m, g.state.east_m), hold_at) < 1.0
    assert any("stopped" in t for t in g.texts())
    assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 1) == L.MAV_RESULT_ACCEPTED
    # continue resumes the guided target it was flying to before the pause
    assert g.wait_state(lambda s: math.dist((s.north_m, s.east_m), (-10.0, 10.0)) < 1.0, 20.0)
    assert g.command(L.MAV_CMD_DO_CHANGE_SPEED, 1, 5.0) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_DO_CHANGE_SPEED, 1, 500.0) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_NAV_LAND) == L.MAV_RESULT_ACCEPTED
    assert g.wait_state(lambda s: s.landed and not s.armed, 30.0)
    assert g.endpoint.counters.handler_errors == 0


def test_mission_with_a_landing_point_and_set_current(pm_gcs):
    g = pm_gcs
    land_at = (-40.0, 30.0)
    items = [(L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 12.0),
             (L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(60, 0), 12.0),
             (L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(60, 60), 12.0),
             (L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, L.MAV_CMD_NAV_LAND, *local_to_latlon(*land_at), 0.0)]
    assert g.upload_mission(items).type == L.MAV_MISSION_ACCEPTED
    # skip the first waypoint: MISSION_SET_CURRENT is reported back at once
    mark = g.mark()
    g.mav.mission_set_current_send(1, 1, 2)
    current = g.wait_type("MISSION_CURRENT", 1.0, since=mark)
    assert current.seq == 2 and current.total == 4
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + 12.0) == 0
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 12.0) < 0.3, 20.0)
    start = g.mark()
    assert g.command(L.MAV_CMD_MISSION_START) == 0  # from the current item, 2
    assert g.wait_type("MISSION_ITEM_REACHED", 90.0, seq=3) is not None
    assert [m.seq for m in g.received[start:] if m.get_type() == "MISSION_ITEM_REACHED"] == [2, 3]
    assert g.state.landed and not g.state.armed
    assert math.dist((g.state.north_m, g.state.east_m), land_at) < 1.5
    # the battery was drawn on, and both battery messages agree
    g.fly(1.1)
    sys_status = [m for m in g.received if m.get_type() == "SYS_STATUS"][-1]
    battery = [m for m in g.received if m.get_type() == "BATTERY_STATUS"][-1]
    assert 90 < battery.battery_remaining < 100 and abs(battery.battery_remaining - sys_status.battery_remaining) <= 1
    assert battery.energy_consumed > 0 and battery.voltages[0] == sys_status.voltage_battery
