"""Bad input to the UAV endpoint: refused with the MAVLink result or STATUSTEXT a ground station shows, never a
crash. (Bad flags and key files of ``hrt uav``: tests/test_uav_command.py.)"""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from uav_harness import HOME, GroundStation, latlon_to_local, local_to_latlon
from vehicles.uav.point_mass import PointMassVehicle

L = mavutil.mavlink
REL = L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


@pytest.fixture
def g():
    station = GroundStation(PointMassVehicle())
    yield station
    station.close()


def mission_ack(g: GroundStation, items):
    return g.upload_mission(items).type


def test_mission_items_out_of_the_fence_or_in_unknown_frames_are_refused(g):
    good = (REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 0), 20.0)
    assert mission_ack(g, [good, good]) == L.MAV_MISSION_ACCEPTED
    cases = [
        ((REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(600, 0), 20.0), L.MAV_MISSION_INVALID_PARAM5_X, "fence"),
        ((REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 0), 300.0), L.MAV_MISSION_INVALID_PARAM7, "ceiling"),
        ((REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 0), -5.0), L.MAV_MISSION_INVALID_PARAM7, "above home"),
        ((L.MAV_FRAME_LOCAL_ENU, L.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 20.0), L.MAV_MISSION_UNSUPPORTED_FRAME, "frame"),
        ((77, L.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 20.0), L.MAV_MISSION_UNSUPPORTED_FRAME, "frame"),
        ((REL, L.MAV_CMD_NAV_LOITER_TURNS, *local_to_latlon(50, 0), 20.0), L.MAV_MISSION_UNSUPPORTED, "not supported"),
        ((REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 0), math.nan), L.MAV_MISSION_INVALID_PARAM7, "not a number"),
    ]
    for bad, result, words in cases:
        assert mission_ack(g, [good, bad, good]) == result, bad
        assert words in g.texts()[-1]
    # the stored mission is still the good one
    g.mav.mission_request_list_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    assert g.wait_type("MISSION_COUNT", 1.0).count == 2
    # fence and rally transfers are not kept here
    g.mav.mission_count_send(1, 1, 3, L.MAV_MISSION_TYPE_FENCE)
    assert g.wait_type("MISSION_ACK", 1.0).type == L.MAV_MISSION_UNSUPPORTED
    # a count beyond the storage
    g.mav.mission_count_send(1, 1, 60000, L.MAV_MISSION_TYPE_MISSION)
    assert g.wait_type("MISSION_ACK", 1.0).type == L.MAV_MISSION_NO_SPACE
    # download of an item that does not exist
    g.mav.mission_request_int_send(1, 1, 9, L.MAV_MISSION_TYPE_MISSION)
    assert g.wait_type("MISSION_ACK", 1.0).type == L.MAV_MISSION_INVALID_SEQUENCE


def test_an_abandoned_upload_times_out_and_keeps_the_old_mission(g):
    good = (REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 0), 20.0)
    assert mission_ack(g, [good]) == L.MAV_MISSION_ACCEPTED
    g.mav.mission_count_send(1, 1, 3, L.MAV_MISSION_TYPE_MISSION)  # ...and never send an item
    ack = g.wait_type("MISSION_ACK", 20.0)
    assert ack.type == L.MAV_MISSION_OPERATION_CANCELLED
    requests = [m for m in g.received if m.get_type() == "MISSION_REQUEST_INT" and m.seq == 0]
    assert len(requests) >= 3  # it asked again before giving up
    g.mav.mission_request_list_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    assert g.wait_type("MISSION_COUNT", 1.0).count == 1


def test_parameter_sets_with_wrong_type_or_out_of_range_are_refused_and_echo_the_unchanged_value(g):
    cases = [
        (b"RTL_ALT_M", 40.0, L.MAV_PARAM_TYPE_INT32, "wrong type"),
        (b"RTL_ALT_M", 4000.0, L.MAV_PARAM_TYPE_REAL32, "out of range"),
        (b"RTL_ALT_M", math.nan, L.MAV_PARAM_TYPE_REAL32, "not a finite"),
        (b"FENCE_ENABLE", 0.5, L.MAV_PARAM_TYPE_INT32, "not an integer"),
        (b"FENCE_ENABLE", 0.0, L.MAV_PARAM_TYPE_REAL32, "wrong type"),
    ]
    for name, value, ptype, words in cases:
        before = g.endpoint.params[name.decode()]
        g.mav.param_set_send(1, 1, name, value, ptype)
        echo = g.wait_type("PARAM_VALUE", 1.0, param_id=name.decode())
        assert echo is not None and echo.param_value == before
        assert g.endpoint.params[name.decode()] == before
        assert words in g.texts()[-1]
    g.mav.param_set_send(1, 1, b"NO_SUCH_PARAM", 1.0, L.MAV_PARAM_TYPE_REAL32)
    g.fly(0.2)
    assert "unknown parameter" in g.texts()[-1]
    g.mav.param_request_read_send(1, 1, b"", 999)
    g.fly(0.2)
    assert "no parameter at index 999" in g.texts()[-1]


def test_malformed_and_odd_commands_do_not_crash_the_vehicle(g):
    nan, inf = math.nan, math.inf
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, -5.0) == L.MAV_RESULT_DENIED
    assert "not above home" in g.texts()[-1]
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, HOME.alt_m + 5000) == L.MAV_RESULT_DENIED
    assert g.command_int(L.MAV_CMD_NAV_TAKEOFF, L.MAV_FRAME_BODY_FRD, z=10.0) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, nan) == 0  # NaN: the TKOFF_ALT_M default
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 10.0) < 0.3, 20.0)
    for params in ([inf, 0, 0, nan, nan, nan, nan], [nan] * 7, [1e30] * 7):
        assert g.command(L.MAV_CMD_DO_REPOSITION, *params) in (L.MAV_RESULT_ACCEPTED, L.MAV_RESULT_DENIED)
    assert g.command(L.MAV_CMD_DO_REPOSITION, -1, 0, 0, nan, inf, 8.5, HOME.alt_m + 10) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_DO_SET_MODE, 0, 2) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_DO_SET_MODE, 1, nan) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_DO_SET_MODE, nan, 12) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, nan) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, nan, 1000) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, L.MAVLINK_MSG_ID_ATTITUDE, -7) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_REQUEST_MESSAGE, inf) == L.MAV_RESULT_DENIED
    assert g.command(L.MAV_CMD_MISSION_START, nan, nan) == L.MAV_RESULT_TEMPORARILY_REJECTED
    g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_BODY_NED, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0)
    g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_LOCAL_NED, 0b111111000111, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0)
    g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_LOCAL_NED, 0, nan, inf, -10, 0, 0, 0, 0, 0, 0, 0, 0)
    g.mav.set_position_target_global_int_send(0, 1, 1, L.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 0, 0, 0, 10, 0, 0, 0,
                                              0, 0, 0, 0, 0)
    g.mav.set_position_target_global_int_send(0, 1, 1, L.MAV_FRAME_GLOBAL_INT, 0, 2**31 - 1, -2**31, nan, 0, 0, 0,
                                              0, 0, 0, 0, 0)
    g.mav.set_mode_send(1, 1, 4)
    g.mav.mission_set_current_send(1, 1, 42)
    g.fly(1.0)
    assert g.endpoint.counters.handler_errors == 0
    # commands for another system are not ours to answer
    g.mav.command_long_send(7, 1, L.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    assert g.wait_type("COMMAND_ACK", 0.5) is None
    assert g.endpoint.counters.not_for_us == 1
    # it is still flying and obeys
    assert g.command(L.MAV_CMD_NAV_LAND) == 0
    assert g.wait_state(lambda s: s.landed and not s.armed, 30.0)


def second_station(g: GroundStation, sysid: int = 254):
    """Another ground station on the same vehicle (a second GCS, or a companion): its own system id."""
    from loopback_delivery import deliver_synchronously

    other = mavutil.mavlink_connection(f"udpout:127.0.0.1:{g.endpoint.local_address[1]}", source_system=sysid,
                                       source_component=190)
    deliver_synchronously(g.endpoint, other)
    other.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    g.tick()
    return other


def received_by(conn, kinds: str | tuple[str, ...]) -> list:
    """What ``conn`` has received so far of ``kinds`` (the rest is read and dropped)."""
    kinds = (kinds,) if isinstance(kinds, str) else kinds
    found = []
    while (msg := conn.recv_match(blocking=False)) is not None:
        if msg.get_type() in kinds:
            found.append(msg)
    return found


def stored_mission(g: GroundStation) -> list[float]:
    """The stored mission's waypoints as metres north of home (downloaded)."""
    g.mav.mission_request_list_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    count = g.wait_type("MISSION_COUNT", 1.0).count
    north = []
    for seq in range(count):
        g.mav.mission_request_int_send(1, 1, seq, L.MAV_MISSION_TYPE_MISSION)
        item = g.wait_type("MISSION_ITEM_INT", 1.0, seq=seq)
        north.append(round(latlon_to_local(item.x / 1e7, item.y / 1e7)[0], 1))
    return north


def test_an_upload_is_the_uploaders_alone_while_it_is_in_flight(g):
    other = second_station(g)
    waypoint = {n: local_to_latlon(n, 0) for n in (10, 20, 300)}

    def item(conn, seq, north):
        lat, lon = waypoint[north]
        conn.mav.mission_item_int_send(1, 1, seq, REL, L.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                                       round(lat * 1e7), round(lon * 1e7), 20.0, L.MAV_MISSION_TYPE_MISSION)

    g.mav.mission_count_send(1, 1, 2, L.MAV_MISSION_TYPE_MISSION)
    assert g.wait_type("MISSION_REQUEST_INT", 1.0, seq=0) is not None
    item(g.conn, 0, 10)
    assert g.wait_type("MISSION_REQUEST_INT", 1.0, seq=1) is not None
    # meanwhile the other station: a stray item, an upload of its own, a clear; each refused, none stored
    item(other, 1, 300)
    other.mav.mission_count_send(1, 1, 1, L.MAV_MISSION_TYPE_MISSION)
    other.mav.mission_clear_all_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    g.fly(0.2)
    assert [a.type for a in received_by(other, "MISSION_ACK")] == [L.MAV_MISSION_DENIED] * 3
    assert any("an upload from 255/190 is in progress" in t for t in g.texts())
    item(g.conn, 1, 20)
    assert g.wait_type("MISSION_ACK", 1.0).type == L.MAV_MISSION_ACCEPTED
    assert stored_mission(g) == [10.0, 20.0]  # the uploader's mission, nothing of the other's
    other.close()


def test_another_station_may_download_while_an_upload_is_in_flight(g):
    good = (REL, L.MAV_CMD_NAV_WAYPOINT, *local_to_latlon(50, 0), 20.0)
    assert mission_ack(g, [good]) == L.MAV_MISSION_ACCEPTED
    other = second_station(g)
    g.mav.mission_count_send(1, 1, 3, L.MAV_MISSION_TYPE_MISSION)  # an upload starts...
    g.tick()
    other.mav.mission_request_list_send(1, 1, L.MAV_MISSION_TYPE_MISSION)
    other.mav.mission_request_int_send(1, 1, 0, L.MAV_MISSION_TYPE_MISSION)
    g.fly(0.2)
    got = received_by(other, ("MISSION_COUNT", "MISSION_ITEM_INT"))
    assert [m.count for m in got if m.get_type() == "MISSION_COUNT"] == [1]
    items = [m for m in got if m.get_type() == "MISSION_ITEM_INT"]
    assert [round(latlon_to_local(i.x / 1e7, i.y / 1e7)[0], 1) for i in items] == [50.0]  # the stored one
    other.close()


def test_a_command_int_reposition_with_its_position_unset_changes_only_the_altitude(g):
    # common.xml, COMMAND_INT: INT32_MAX in x or y means "not set" (use the current position), as NaN does in
    # COMMAND_LONG; a ground station changes only the altitude so
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + 20.0) == 0
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 20.0) < 0.3, 20.0)
    lat, lon = local_to_latlon(30.0, -10.0)
    assert g.command(L.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, lon, HOME.alt_m + 20.0) == 0
    assert g.wait_state(lambda s: math.hypot(s.north_m - 30.0, s.east_m + 10.0) < 0.5, 40.0)
    unset = 2**31 - 1
    assert g.command_int(L.MAV_CMD_DO_REPOSITION, REL, (-1, 0, 0, math.nan), x=unset, y=unset,
                         z=35.0) == L.MAV_RESULT_ACCEPTED
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 35.0) < 0.3, 30.0)
    assert math.hypot(g.state.north_m - 30.0, g.state.east_m + 10.0) < 0.5  # it stayed where it was


def test_a_take_off_resent_while_it_is_under_way_is_what_it_is_doing_not_a_failure(g):
    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    takeoff = (0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + 20.0)
    g.mav.command_long_send(1, 1, L.MAV_CMD_NAV_TAKEOFF, 0, *takeoff)
    g.mav.command_long_send(1, 1, L.MAV_CMD_NAV_TAKEOFF, 1, *takeoff)  # resent at once (the ACK seemed lost)
    g.fly(0.3)
    g.mav.command_long_send(1, 1, L.MAV_CMD_NAV_TAKEOFF, 2, *takeoff)  # and again, climbing
    g.fly(0.3)
    acks = [m.result for m in g.received if m.get_type() == "COMMAND_ACK" and m.command == L.MAV_CMD_NAV_TAKEOFF]
    assert acks == [L.MAV_RESULT_ACCEPTED] * 3
    # another altitude while it climbs waits; once it is up, a take-off is refused as before
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, *takeoff[:6], HOME.alt_m + 30.0) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert "taking off to 20.0 m" in g.texts()[-1]
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 20.0) < 0.3, 20.0)
    g.fly(1.0)
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, *takeoff) == L.MAV_RESULT_TEMPORARILY_REJECTED
    assert "already flying" in g.texts()[-1]


def test_the_offboard_refusals_advice_works_as_it_says(g):
    assert g.command(L.MAV_CMD_DO_SET_MODE, 1, 6) == L.MAV_RESULT_DENIED  # PX4's OFFBOARD: not emulated
    advice = g.texts()[-1]
    assert "the hold after take-off" in advice and "until continue" in advice

    def stream_to(north_m: float, seconds: float) -> None:
        for _ in range(round(seconds / 0.25)):
            g.mav.set_position_target_local_ned_send(0, 1, 1, L.MAV_FRAME_LOCAL_NED, 0b110111111000, north_m, 0, -20,
                                                     0, 0, 0, 0, 0, 0, 0, 0)
            g.fly(0.25)

    assert g.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert g.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + 20.0) == 0
    assert g.wait_state(lambda s: abs(s.rel_alt_m - 20.0) < 0.3, 20.0)
    g.fly(1.0)
    stream_to(15.0, 8.0)  # in the hold after take-off: followed
    assert abs(g.state.north_m - 15.0) < 1.0
    assert g.command(L.MAV_CMD_DO_SET_MODE, 1, 4, 3) == L.MAV_RESULT_ACCEPTED  # Hold, selected: latched
    stream_to(30.0, 4.0)
    assert abs(g.state.north_m - 15.0) < 1.0 and "send continue" in g.texts()[-1]
    assert g.command(L.MAV_CMD_DO_PAUSE_CONTINUE, 1) == L.MAV_RESULT_ACCEPTED
    stream_to(30.0, 8.0)  # after continue: followed again
    assert abs(g.state.north_m - 30.0) < 1.0


def test_the_heartbeat_cannot_be_turned_off_or_slowed_until_ground_stations_count_the_vehicle_lost(g):
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, L.MAVLINK_MSG_ID_HEARTBEAT, -1) == L.MAV_RESULT_DENIED
    assert "heartbeat cannot be turned off" in g.texts()[-1]
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, L.MAVLINK_MSG_ID_HEARTBEAT, 10e6) == L.MAV_RESULT_DENIED
    mark = g.mark()
    g.fly(3.0)
    assert len([m for m in g.received[mark:] if m.get_type() == "HEARTBEAT"]) >= 2  # still 1 Hz
    assert g.command(L.MAV_CMD_SET_MESSAGE_INTERVAL, L.MAVLINK_MSG_ID_HEARTBEAT, 500000) == L.MAV_RESULT_ACCEPTED
