"""Flight modes as each flavour's ground stations read and ask for them (vehicles/uav/flavour.py).

The expected numbers are the autopilots' own (PX4's px4_custom_mode.h: main mode << 16 | sub mode << 24;
ArduCopter's mode numbers; MAVLink's MAV_STANDARD_MODE), written here, not read from the code under test.
A pymavlink ground station (development dialect, which has the standard-modes messages) in lockstep time.
"""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from uav_harness import HOME, GroundStation
from vehicles.uav.point_mass import PointMassVehicle

CUSTOM = 1  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
ACCEPTED, TEMPORARILY_REJECTED, DENIED = 0, 1, 2
DO_SET_MODE, DO_SET_STANDARD_MODE, REQUEST_MESSAGE = 176, 262, 512
AVAILABLE_MODES = 435


def px4(main: int, sub: int = 0) -> int:
    return sub << 24 | main << 16


# (name as listed, custom_mode, MAV_STANDARD_MODE) for every mode each flavour lists in AVAILABLE_MODES
LISTED = {
    "px4": [("Takeoff", px4(4, 2), 8), ("Hold", px4(4, 3), 1), ("Mission", px4(4, 4), 6), ("Return", px4(4, 5), 5),
            ("Land", px4(4, 6), 7)],
    "ardupilot": [("AUTO", 3, 6), ("GUIDED", 4, 0), ("LOITER", 5, 1), ("RTL", 6, 5), ("LAND", 9, 7), ("BRAKE", 17, 0)],
    "generic": [("STANDBY", 10, 0), ("HOLD", 11, 1), ("GUIDED", 12, 0), ("MISSION", 13, 6), ("TAKEOFF", 14, 8),
                ("LAND", 15, 7), ("RTL", 16, 5)],
}
AUTOPILOT = {"px4": 12, "ardupilot": 3, "generic": 0}
ON_THE_GROUND = {"px4": px4(4, 3), "ardupilot": 4, "generic": 10}  # Hold, GUIDED, STANDBY


def station(flavour: str, **kwargs) -> GroundStation:
    return GroundStation(PointMassVehicle(), flavour=flavour, dialect="development", **kwargs)


def take_off(g: GroundStation, alt_m: float = 15.0) -> None:
    assert g.command(400, 1) == ACCEPTED
    assert g.command(22, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + alt_m) == ACCEPTED
    assert g.wait_state(lambda s: abs(s.rel_alt_m - alt_m) < 0.3, 20.0)


def set_mode(g: GroundStation, flavour: str, custom_mode: int) -> int | None:
    if flavour == "px4":  # DO_SET_MODE: param2 main mode, param3 sub mode (as MAVSDK and pymavlink send it)
        return g.command(DO_SET_MODE, CUSTOM, custom_mode >> 16 & 0xFF, custom_mode >> 24 & 0xFF)
    return g.command(DO_SET_MODE, CUSTOM, custom_mode)


def last_heartbeat(g: GroundStation):
    return [m for m in g.received if m.get_type() == "HEARTBEAT"][-1]


@pytest.mark.parametrize("flavour", sorted(LISTED))
def test_available_modes_list_exactly_the_modes_the_vehicle_has(flavour):
    g = station(flavour)
    try:
        hb = g.wait_type("HEARTBEAT", 2.0)
        assert hb.autopilot == AUTOPILOT[flavour] and hb.custom_mode == ON_THE_GROUND[flavour]
        assert g.wait_type("AVAILABLE_MODES_MONITOR", 6.0) is not None  # tells a GCS the protocol is there
        mark = g.mark()
        assert g.command(REQUEST_MESSAGE, AVAILABLE_MODES, 0) == ACCEPTED
        g.fly(0.2)
        modes = [m for m in g.received[mark:] if m.get_type() == "AVAILABLE_MODES"]
        assert [(m.mode_name, m.custom_mode, m.standard_mode) for m in modes] == LISTED[flavour]
        assert [m.mode_index for m in modes] == list(range(1, len(modes) + 1))
        assert all(m.number_modes == len(LISTED[flavour]) for m in modes)
        mark = g.mark()
        assert g.command(REQUEST_MESSAGE, AVAILABLE_MODES, 2) == ACCEPTED  # one mode, by its index
        g.fly(0.2)
        assert [m.mode_name for m in g.received[mark:] if m.get_type() == "AVAILABLE_MODES"] == [LISTED[flavour][1][0]]
        assert g.command(REQUEST_MESSAGE, AVAILABLE_MODES, 99) == DENIED
        # on the ground too, CURRENT_MODE pairs the custom mode shown with the standard mode the list gives it
        mark = g.mark()
        assert g.command(REQUEST_MESSAGE, 436, 0) == ACCEPTED  # CURRENT_MODE
        current = g.wait_type("CURRENT_MODE", 2.0, since=mark)
        paired = {custom: standard for _, custom, standard in LISTED[flavour]}
        assert current.standard_mode == paired.get(current.custom_mode, 0)
    finally:
        g.close()


@pytest.mark.parametrize("flavour", sorted(LISTED))
def test_every_listed_mode_can_be_asked_for_in_flight_and_is_shown(flavour):
    """Each mode by DO_SET_MODE in its flavour's encoding: ACCEPTED, then HEARTBEAT and CURRENT_MODE show it."""
    g = station(flavour)
    try:
        take_off(g)
        # the modes to try in flight (RTL and LAND last: they end the flight); take-off is asked for on the ground
        order = [entry for entry in LISTED[flavour] if entry[0].upper() not in ("TAKEOFF", "STANDBY", "AUTO", "MISSION")]
        order.sort(key=lambda entry: entry[2] in (5, 7))
        for name, custom_mode, standard_mode in order:
            if standard_mode == 7 and any(e[2] == 5 for e in order):
                continue  # landing after the return: asked for by its standard mode below
            mark = g.mark()
            assert set_mode(g, flavour, custom_mode) == ACCEPTED, name
            current = g.wait_type("CURRENT_MODE", 2.0, since=mark)
            assert current is not None and current.custom_mode == custom_mode or name == "BRAKE", name
            # and the standard mode AVAILABLE_MODES pairs with the custom mode shown (one number for one mode)
            paired = {c: std for _, c, std in LISTED[flavour]}
            assert current.standard_mode == paired[current.custom_mode], name
            g.fly(1.1)
            shown = last_heartbeat(g).custom_mode
            # ArduCopter's BRAKE holds like LOITER and is shown as LOITER, the mode it holds in
            assert shown == (5 if name == "BRAKE" else custom_mode), name
        mark = g.mark()
        assert g.command(DO_SET_STANDARD_MODE, 7) == ACCEPTED  # MAV_STANDARD_MODE_LAND
        assert g.wait_type("CURRENT_MODE", 2.0, since=mark).standard_mode == 7
        assert g.wait_state(lambda s: s.landed and not s.armed, 60.0)
    finally:
        g.close()


REFUSED = [
    ("px4", px4(1), "MANUAL", "pilot"), ("px4", px4(6), "OFFBOARD", "offboard"), ("px4", px4(2), "ALTCTL", "pilot"),
    ("px4", px4(4, 8), "FOLLOWME", "follow"), ("px4", px4(9), "9.0", "unknown"),
    ("ardupilot", 0, "STABILIZE", "pilot"), ("ardupilot", 14, "FLIP", "pilot"), ("ardupilot", 7, "CIRCLE", "circle"),
    ("ardupilot", 21, "SMART_RTL", "RTL"), ("ardupilot", 99, "99", "unknown"),
    ("generic", 4, "4", "unknown"),
]


@pytest.mark.parametrize("flavour, custom_mode, label, why", REFUSED)
def test_a_mode_the_vehicle_lacks_is_denied_with_a_reason_naming_it(flavour, custom_mode, label, why):
    g = station(flavour)
    try:
        take_off(g)
        before = last_heartbeat(g).custom_mode
        mark = len(g.texts())
        assert set_mode(g, flavour, custom_mode) == DENIED
        g.fly(0.2)
        reasons = g.texts()[mark:]
        assert len(reasons) == 1 and label in reasons[0] and why in reasons[0], reasons
        g.fly(1.1)
        assert last_heartbeat(g).custom_mode == before  # nothing changed
    finally:
        g.close()


def test_set_mode_message_takes_px4s_packed_custom_mode():
    g = station("px4")
    try:
        take_off(g)
        g.mav.set_mode_send(1, CUSTOM, px4(4, 5))  # AUTO.RTL, packed as HEARTBEAT carries it
        assert g.wait_type("COMMAND_ACK", 2.0, command=DO_SET_MODE, result=ACCEPTED) is not None
        assert g.wait_state(lambda s: s.landed and math.hypot(s.north_m, s.east_m) < 3.0, 90.0)
    finally:
        g.close()


def test_ardupilot_flow_guided_on_the_ground_arm_takeoff_then_rtl_by_number():
    """What MAVProxy and MAVSDK send an ArduCopter: mode GUIDED, arm, take off (param7 relative), RTL (6)."""
    g = station("ardupilot")
    try:
        assert g.command(DO_SET_MODE, CUSTOM, 4) == ACCEPTED  # GUIDED while standing by: it is what it shows
        assert g.command(400, 1) == ACCEPTED
        assert g.command(22, 0, 0, 0, 0, 0, 0, 12.0) == ACCEPTED
        assert g.wait_state(lambda s: abs(s.rel_alt_m - 12.0) < 0.3, 20.0)
        assert g.command(DO_SET_MODE, CUSTOM, 6) == ACCEPTED
        g.fly(1.1)
        assert last_heartbeat(g).custom_mode == 6
        assert g.wait_state(lambda s: s.landed and not s.armed, 90.0)
        g.fly(1.1)
        assert last_heartbeat(g).custom_mode == 4  # standing by again, shown as GUIDED
        assert g.command(DO_SET_MODE, CUSTOM, 5) == TEMPORARILY_REJECTED  # LOITER: not on the ground
    finally:
        g.close()


def test_standard_mode_requests_and_their_refusals():
    g = station("px4")
    try:
        assert g.command(DO_SET_STANDARD_MODE, 5) == TEMPORARILY_REJECTED  # SAFE_RECOVERY on the ground
        take_off(g)
        mark = len(g.texts())
        assert g.command(DO_SET_STANDARD_MODE, 2) == DENIED  # ORBIT: not available
        g.fly(0.1)
        assert any("Standard mode 2" in t for t in g.texts()[mark:])
        assert g.command(DO_SET_STANDARD_MODE, 1) == ACCEPTED  # POSITION_HOLD
        assert g.command(DO_SET_STANDARD_MODE, 5) == ACCEPTED
        g.fly(1.1)
        assert last_heartbeat(g).custom_mode == px4(4, 5)
    finally:
        g.close()


def test_px4_parameter_names_read_and_write_the_vehicles_own():
    g = station("px4")
    try:
        g.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 17.0, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        echo = g.wait_type("PARAM_VALUE", 1.0)
        assert echo.param_id == "MIS_TAKEOFF_ALT" and echo.param_value == 17.0
        g.mav.param_request_read_send(1, 1, b"TKOFF_ALT_M", -1)
        assert g.wait_type("PARAM_VALUE", 1.0, param_id="TKOFF_ALT_M").param_value == 17.0
        g.mav.param_set_send(1, 1, b"RTL_RETURN_ALT", 500.0, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)  # out of range
        assert g.wait_type("PARAM_VALUE", 1.0, param_id="RTL_RETURN_ALT").param_value == 30.0
        assert g.command(400, 1) == ACCEPTED
        assert g.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan) == ACCEPTED  # NaN: MIS_TAKEOFF_ALT
        assert g.wait_state(lambda s: abs(s.rel_alt_m - 17.0) < 0.3, 20.0)
    finally:
        g.close()


def test_kill_disarms_on_the_ground_and_is_refused_in_the_air_with_a_reason():
    g = station("px4")
    try:
        take_off(g)
        mark = len(g.texts())
        assert g.command(400, 0, 21196) == TEMPORARILY_REJECTED
        g.fly(0.1)
        assert any("Kill refused" in t for t in g.texts()[mark:])
        assert g.state.armed
        assert g.command(21) == ACCEPTED
        assert g.wait_state(lambda s: s.landed, 60.0)
        assert g.command(400, 1) == ACCEPTED  # armed again on the ground, then killed
        assert g.command(400, 0, 21196) == ACCEPTED and not g.state.armed
    finally:
        g.close()
