"""Telemetry streams: which messages the vehicle sends on its own, how often, and how each is filled in.

Rates are per message id and set at run time with MAV_CMD_SET_MESSAGE_INTERVAL (interval in microseconds;
0 restores the default, -1 stops the stream). Defaults (Hz): HEARTBEAT 1, GLOBAL_POSITION_INT 5, ATTITUDE 10,
SYS_STATUS 1, BATTERY_STATUS 1, EXTENDED_SYS_STATE 1, MISSION_CURRENT 1, HOME_POSITION 0.2,
LOCAL_POSITION_NED off, CURRENT_MODE 1 (and on every change, sent by the endpoint), AVAILABLE_MODES_MONITOR 0.2
(MAVLink's standard-modes microservice: a ground station that sees it knows AVAILABLE_MODES can be requested).
Due times are in mission time (the Clock port), so a lockstep run is exact. HEARTBEAT's ``autopilot`` and
``custom_mode`` are the flavour's (``vehicles.uav.flavour``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from vehicles.uav.flight_mode import FlightMode
from vehicles.uav.geo import LocalFrame
from vehicles.uav.vehicle_api import VehicleState

HEARTBEAT = 0
MAX_HEARTBEAT_INTERVAL_US = 5e6  # slower and a ground station would count the vehicle lost
SYS_STATUS = 1
ATTITUDE = 30
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
MISSION_CURRENT = 42
BATTERY_STATUS = 147
AUTOPILOT_VERSION = 148
HOME_POSITION = 242
EXTENDED_SYS_STATE = 245
AVAILABLE_MODES = 435  # sent on request only (it carries a name: char[], which the fast packer leaves to pymavlink)
CURRENT_MODE = 436
AVAILABLE_MODES_MONITOR = 437

DEFAULT_RATES_HZ: dict[int, float] = {
    HEARTBEAT: 1.0,
    GLOBAL_POSITION_INT: 5.0,
    ATTITUDE: 10.0,
    SYS_STATUS: 1.0,
    BATTERY_STATUS: 1.0,
    EXTENDED_SYS_STATE: 1.0,
    MISSION_CURRENT: 1.0,
    HOME_POSITION: 0.2,
    LOCAL_POSITION_NED: 0.0,
    CURRENT_MODE: 1.0,
    AVAILABLE_MODES_MONITOR: 0.2,
}

# MAV_* constants used in the messages (values from the MAVLink common dialect)
MAV_TYPE_QUADROTOR = 2
MODE_FLAG_SAFETY_ARMED = 128
MODE_FLAG_STABILIZE_ENABLED = 16
MODE_FLAG_GUIDED_ENABLED = 8
MODE_FLAG_AUTO_ENABLED = 4
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL, MAV_STATE_EMERGENCY = 3, 4, 5, 6
SENSORS_PRESENT = (
    1 | 2 | 8 | 32  # gyro, accel, baro, GPS
    | 1024 | 2048 | 4096 | 8192 | 16384 | 32768  # rate, attitude, yaw, altitude, position control, motors
    | (1 << 20) | (1 << 25)  # geofence, battery
)
SENSOR_BATTERY = 1 << 25
UINT16_MAX = 65535
INT16_MAX = 32767


class StreamSchedule:
    """Interval and next due time of every periodic message."""

    def __init__(self) -> None:
        self._interval_s: dict[int, float | None] = {}
        self._next_s: dict[int, float] = {}
        for msg_id in DEFAULT_RATES_HZ:
            self._set_default(msg_id)

    def supports(self, msg_id: int) -> bool:
        return msg_id in DEFAULT_RATES_HZ

    def _set_default(self, msg_id: int) -> None:
        hz = DEFAULT_RATES_HZ[msg_id]
        self._interval_s[msg_id] = 1.0 / hz if hz > 0 else None

    def set_interval_us(self, msg_id: int, interval_us: float) -> None:
        """0: default rate, -1: off, > 0: that interval. ValueError for other values or unknown ids."""
        if not self.supports(msg_id):
            raise ValueError(f"message {msg_id} is not a telemetry stream of this vehicle")
        if msg_id == HEARTBEAT and (interval_us == -1 or interval_us > MAX_HEARTBEAT_INTERVAL_US):
            # ground stations take a vehicle silent for a few heartbeats for lost (MAVLink's heartbeat protocol)
            raise ValueError(f"the heartbeat cannot be turned off or sent less often than every "
                             f"{MAX_HEARTBEAT_INTERVAL_US / 1e6:g} s")
        if interval_us == 0:
            self._set_default(msg_id)
        elif interval_us == -1:
            self._interval_s[msg_id] = None
        elif interval_us > 0 and math.isfinite(interval_us):
            self._interval_s[msg_id] = interval_us / 1e6
        else:
            raise ValueError(f"interval {interval_us} us is neither -1, 0 nor positive")
        self._next_s.pop(msg_id, None)

    def interval_us(self, msg_id: int) -> int:
        """As MESSAGE_INTERVAL reports it: -1 off, 0 not available, else microseconds."""
        if not self.supports(msg_id):
            return 0
        interval_s = self._interval_s[msg_id]
        return -1 if interval_s is None else round(interval_s * 1e6)

    def due(self, now_s: float) -> list[int]:
        due = []
        next_by_id = self._next_s
        for msg_id, interval_s in self._interval_s.items():
            if interval_s is None:
                continue
            next_s = next_by_id.get(msg_id)
            if next_s is None:
                due.append(msg_id)
                next_by_id[msg_id] = now_s + interval_s
            elif now_s >= next_s - 1e-9:
                due.append(msg_id)
                # Keep the phase (no drift), but never queue a burst after a long step.
                next_by_id[msg_id] = (now_s if now_s - next_s > interval_s else next_s) + interval_s
        return due


class TelemetryContext(NamedTuple):
    """Everything the messages report, gathered once per step (a tuple: built at every telemetry tick)."""

    time_boot_ms: int
    state: VehicleState
    frame: LocalFrame
    mode: FlightMode
    autopilot: int  # MAV_AUTOPILOT of the flavour
    custom_mode: int  # the mode in the flavour's encoding
    standard_mode: int  # MAV_STANDARD_MODE
    system_status: int
    mission_seq: int
    mission_total: int
    mission_state: int
    comm_errors: int


def base_mode(mode: FlightMode, armed: bool) -> int:
    flags = MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAG_STABILIZE_ENABLED | MODE_FLAG_GUIDED_ENABLED
    if mode.is_auto:
        flags |= MODE_FLAG_AUTO_ENABLED
    if armed:
        flags |= MODE_FLAG_SAFETY_ARMED
    return flags


def landed_state(state: VehicleState, mode: FlightMode) -> int:
    if state.landed:
        return 1  # ON_GROUND
    if mode is FlightMode.TAKEOFF:
        return 3
    if mode is FlightMode.LAND:
        return 4
    return 2  # IN_AIR


# Each message's fields, in the order of pymavlink's ``<msg>_encode`` arguments (extension fields left out
# take the encoder's defaults). The endpoint packs them with vehicles.uav.frame_packer, or with pymavlink.

def _heartbeat(ctx: TelemetryContext) -> tuple:
    return (MAV_TYPE_QUADROTOR, ctx.autopilot, base_mode(ctx.mode, ctx.state.armed), ctx.custom_mode,
            ctx.system_status, 3)


def _global_position_int(ctx: TelemetryContext) -> tuple:
    s = ctx.state
    lat_deg, lon_deg, alt_m = ctx.frame.to_lat_lon_alt(s.north_m, s.east_m, s.down_m)
    hdg_cdeg = round(math.degrees(s.yaw_rad) * 100) % 36000
    return (ctx.time_boot_ms, round(lat_deg * 1e7), round(lon_deg * 1e7), round(alt_m * 1000),
            round(s.rel_alt_m * 1000), _i16(s.vn_m_s * 100), _i16(s.ve_m_s * 100), _i16(s.vd_m_s * 100), hdg_cdeg)


def _attitude(ctx: TelemetryContext) -> tuple:
    s = ctx.state
    return (ctx.time_boot_ms, s.roll_rad, s.pitch_rad, s.yaw_rad, s.rollspeed_rad_s, s.pitchspeed_rad_s,
            s.yawspeed_rad_s)


def _local_position_ned(ctx: TelemetryContext) -> tuple:
    s = ctx.state
    return (ctx.time_boot_ms, s.north_m, s.east_m, s.down_m, s.vn_m_s, s.ve_m_s, s.vd_m_s)


def _sys_status(ctx: TelemetryContext) -> tuple:
    s = ctx.state
    health = SENSORS_PRESENT if s.healthy else 0
    if s.battery_remaining <= 0.0:
        health &= ~SENSOR_BATTERY
    return (SENSORS_PRESENT, SENSORS_PRESENT, health, 0, _u16(s.battery_voltage_v * 1000),
            _i16(s.battery_current_a * 100), round(100 * s.battery_remaining), 0, min(ctx.comm_errors, UINT16_MAX),
            0, 0, 0, 0)


def _battery_status(ctx: TelemetryContext) -> tuple:
    s = ctx.state
    voltages = [_u16(s.battery_voltage_v * 1000)] + [UINT16_MAX] * 9
    consumed_mah = round(s.energy_used_j / max(s.battery_voltage_v, 1.0) / 3.6)
    return (0, 1, 1, INT16_MAX, voltages, _i16(s.battery_current_a * 100), consumed_mah,
            round(s.energy_used_j / 100), round(100 * s.battery_remaining))


def _home_position(ctx: TelemetryContext) -> tuple:
    home = ctx.frame.home
    return (round(home.lat_deg * 1e7), round(home.lon_deg * 1e7), round(home.alt_m * 1000), 0.0, 0.0, 0.0,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, ctx.time_boot_ms * 1000)


def _extended_sys_state(ctx: TelemetryContext) -> tuple:
    return (0, landed_state(ctx.state, ctx.mode))


def _mission_current(ctx: TelemetryContext) -> tuple:
    return (ctx.mission_seq, ctx.mission_total, ctx.mission_state, 1 if ctx.mode is FlightMode.MISSION else 0)


def _current_mode(ctx: TelemetryContext) -> tuple:
    return (ctx.standard_mode, ctx.custom_mode, ctx.custom_mode)


def _available_modes_monitor(ctx: TelemetryContext) -> tuple:
    return (0,)  # the set of modes never changes while the vehicle runs


FIELDS = {
    HEARTBEAT: _heartbeat,
    GLOBAL_POSITION_INT: _global_position_int,
    ATTITUDE: _attitude,
    LOCAL_POSITION_NED: _local_position_ned,
    SYS_STATUS: _sys_status,
    BATTERY_STATUS: _battery_status,
    HOME_POSITION: _home_position,
    EXTENDED_SYS_STATE: _extended_sys_state,
    MISSION_CURRENT: _mission_current,
    CURRENT_MODE: _current_mode,
    AVAILABLE_MODES_MONITOR: _available_modes_monitor,
}
_ENCODERS = {
    HEARTBEAT: "heartbeat_encode",
    GLOBAL_POSITION_INT: "global_position_int_encode",
    ATTITUDE: "attitude_encode",
    LOCAL_POSITION_NED: "local_position_ned_encode",
    SYS_STATUS: "sys_status_encode",
    BATTERY_STATUS: "battery_status_encode",
    HOME_POSITION: "home_position_encode",
    EXTENDED_SYS_STATE: "extended_sys_state_encode",
    MISSION_CURRENT: "mission_current_encode",
    CURRENT_MODE: "current_mode_encode",
    AVAILABLE_MODES_MONITOR: "available_modes_monitor_encode",
}


def fields(msg_id: int, ctx: TelemetryContext) -> tuple:
    """The field values of message ``msg_id`` from ``ctx``, in its encoder's argument order."""
    try:
        make = FIELDS[msg_id]
    except KeyError:
        raise ValueError(f"no builder for message {msg_id}") from None
    return make(ctx)


def build(mav, msg_id: int, ctx: TelemetryContext):
    """The message ``msg_id`` filled from ``ctx`` (encoded by ``mav``, not yet sent)."""
    values = fields(msg_id, ctx)
    return getattr(mav, _ENCODERS[msg_id])(*values)


def _i16(value: float) -> int:
    # max(-32768, min(32767, round(value))), written out: called several times per telemetry frame
    r = round(value)
    return -32768 if r < -32768 else 32767 if r > 32767 else r


def _u16(value: float) -> int:
    r = round(value)
    return 0 if r < 0 else UINT16_MAX - 1 if r > UINT16_MAX - 1 else r
