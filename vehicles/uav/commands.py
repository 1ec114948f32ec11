"""MAVLink commands (COMMAND_LONG and COMMAND_INT) turned into Autopilot requests, with the MAV_RESULT to ACK.

:class:`CommandRequest` is both forms made one: for COMMAND_LONG, ``x``/``y`` are param5/param6 in degrees
and ``z`` is param7 (an altitude above mean sea level for positional commands, ``frame`` None); for
COMMAND_INT, ``x``/``y`` are converted from degE7 and ``z`` is read in ``frame``. :class:`CommandHandlers`
answers each supported MAV_CMD with an :class:`~vehicles.uav.autopilot.Outcome` and, for the requests that
ask for a message, the id of the message to send right after the ACK. Unknown commands are UNSUPPORTED; the
meaning of each result is in ``vehicles.uav.autopilot`` and docs/uav_endpoint.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from vehicles.uav import telemetry
from vehicles.uav.autopilot import ACCEPTED, DENIED, TEMPORARILY_REJECTED, UNSUPPORTED, Autopilot, Outcome
from vehicles.uav.flavour import Flavour, ModeRefusal
from vehicles.uav.flight_mode import FlightMode
from vehicles.uav.geo import LocalFrame
from vehicles.uav.params import ParamError, ParameterTable

# MAV_CMD values
ARM_DISARM = 400
NAV_TAKEOFF = 22
NAV_LAND = 21
NAV_RETURN_TO_LAUNCH = 20
DO_SET_MODE = 176
DO_SET_STANDARD_MODE = 262
DO_REPOSITION = 192
DO_PAUSE_CONTINUE = 193
DO_CHANGE_SPEED = 178
MISSION_START = 300
DO_SET_MISSION_CURRENT = 224
SET_MESSAGE_INTERVAL = 511
GET_MESSAGE_INTERVAL = 510
REQUEST_MESSAGE = 512
REQUEST_AUTOPILOT_CAPABILITIES = 520
GET_HOME_POSITION = 410
BATTERY_RESET = 42651  # ArduPilot's dialect (ardupilotmega.xml): p1 battery bitmask, p2 percentage remaining

# MAV_FRAME values a positional command may use
FRAME_GLOBAL, FRAME_GLOBAL_INT = 0, 5
FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT = 3, 6
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
KILL_MAGIC = 21196  # COMPONENT_ARM_DISARM param2: disarm even in flight (MAVLink common.xml)


@dataclass(frozen=True, slots=True)
class CommandRequest:
    command: int
    params: tuple[float, float, float, float]  # param1..param4
    x: float  # latitude, degrees
    y: float  # longitude, degrees
    z: float
    frame: int | None  # None for COMMAND_LONG
    src: tuple[int, int]  # (system, component) of the sender, for the ACK


def whole(value: float) -> int | None:
    """``value`` as an int if it is a finite whole number (command params travel as floats), else None."""
    if not math.isfinite(value) or value != int(value):
        return None
    return int(value)


class CommandHandlers:
    def __init__(self, autopilot: Autopilot, frame: LocalFrame, params: ParameterTable,
                 streams: telemetry.StreamSchedule, send_message_interval: Callable[[int], None],
                 flavour: Flavour, send_available_modes: Callable[[int], bool]) -> None:
        self.autopilot = autopilot
        self.flavour = flavour
        self._send_available_modes = send_available_modes
        self.frame = frame
        self.params = params
        self.streams = streams
        self._send_message_interval = send_message_interval
        self._table: dict[int, Callable[[CommandRequest], tuple[Outcome, int | None]]] = {
            ARM_DISARM: self._arm_disarm,
            NAV_TAKEOFF: self._takeoff,
            NAV_LAND: lambda c: (self.autopilot.land(), None),
            NAV_RETURN_TO_LAUNCH: lambda c: (self.autopilot.return_to_launch(), None),
            DO_SET_MODE: self._set_mode,
            DO_SET_STANDARD_MODE: self._set_standard_mode,
            DO_REPOSITION: self._reposition,
            DO_PAUSE_CONTINUE: self._pause_continue,
            DO_CHANGE_SPEED: self._change_speed,
            MISSION_START: self._mission_start,
            DO_SET_MISSION_CURRENT: self._set_mission_current,
            SET_MESSAGE_INTERVAL: self._set_message_interval,
            GET_MESSAGE_INTERVAL: self._get_message_interval,
            REQUEST_MESSAGE: self._request_message,
            REQUEST_AUTOPILOT_CAPABILITIES: lambda c: (Outcome(ACCEPTED), telemetry.AUTOPILOT_VERSION),
            GET_HOME_POSITION: lambda c: (Outcome(ACCEPTED), telemetry.HOME_POSITION),
            BATTERY_RESET: self._battery_reset,
        }

    def handle(self, cmd: CommandRequest) -> tuple[Outcome, int | None]:
        """The outcome to ACK, and a message id to send after the ACK (or None)."""
        handler = self._table.get(cmd.command)
        if handler is None:
            return Outcome(UNSUPPORTED), None
        return handler(cmd)

    def altitude_above_home(self, z: float, frame: int | None) -> float | None:
        """Relative altitude of a command's z: AMSL for COMMAND_LONG and GLOBAL frames; None if unsupported."""
        if frame is None or frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
            return z - self.frame.home.alt_m
        if frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT):
            return z
        return None

    def _arm_disarm(self, cmd: CommandRequest):
        if cmd.params[0] == 1:
            return self.autopilot.arm(), None
        if cmd.params[0] == 0:
            if cmd.params[1] == KILL_MAGIC and self.autopilot.flying():
                # The flight models have no free fall to simulate: a kill in the air is refused, and says so.
                return Outcome(TEMPORARILY_REJECTED, "Kill refused in the air: free fall is not simulated; land first"), None
            return self.autopilot.disarm(), None
        return Outcome(DENIED, f"Arm/disarm: param1 must be 0 or 1, got {cmd.params[0]}"), None

    def _takeoff(self, cmd: CommandRequest):
        if math.isnan(cmd.z):
            return self.autopilot.takeoff(None), None
        if cmd.frame is None and cmd.z < self.frame.home.alt_m:
            # COMMAND_LONG param7 is AMSL (MAVLink, PX4); a value below home cannot be, and is what MAVSDK (for a
            # generic autopilot) and ArduPilot-style tools send: metres above home. Say which reading was taken.
            outcome = self.autopilot.takeoff(cmd.z)
            if outcome.result == ACCEPTED:
                outcome = Outcome(ACCEPTED, f"Takeoff to {cmd.z:g} m above home (param7 below home altitude)")
            return outcome, None
        alt_m = self.altitude_above_home(cmd.z, cmd.frame)
        if alt_m is None:
            return Outcome(DENIED, f"Takeoff: frame {cmd.frame} unsupported"), None
        return self.autopilot.takeoff(alt_m), None

    def _set_mode(self, cmd: CommandRequest):
        """DO_SET_MODE: param2 (and for PX4 param3, the sub-mode) in the flavour's encoding."""
        base = whole(cmd.params[0])
        if base is None or not base & MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Outcome(DENIED, "Set mode: only custom modes (base_mode flag CUSTOM_MODE_ENABLED)"), None
        return self.enter_mode(self.flavour.decode(self.flavour.pack(cmd.params[1], cmd.params[2]))), None

    def _set_standard_mode(self, cmd: CommandRequest):
        return self.enter_mode(self.flavour.decode_standard(whole(cmd.params[0]))), None

    def enter_mode(self, wanted: FlightMode | ModeRefusal) -> Outcome:
        if isinstance(wanted, ModeRefusal):
            return Outcome(DENIED, wanted.reason)
        autopilot = self.autopilot
        if (autopilot.mode is FlightMode.STANDBY and autopilot.state.landed
                and self.flavour.custom_mode(wanted) == self.flavour.custom_mode(FlightMode.STANDBY)):
            # What the vehicle already shows on the ground (ArduCopter's GUIDED, PX4's Hold): nothing to change.
            return Outcome(ACCEPTED)
        return autopilot.set_mode(wanted)

    def _reposition(self, cmd: CommandRequest):
        state = self.autopilot.state
        if cmd.frame is not None and self.altitude_above_home(0.0, cmd.frame) is None:
            return Outcome(DENIED, f"Reposition: frame {cmd.frame} unsupported"), None
        keep_position = math.isnan(cmd.x) or math.isnan(cmd.y) or (cmd.frame is not None and cmd.x == 0 and cmd.y == 0)
        if keep_position:
            north_m, east_m = state.north_m, state.east_m
        else:
            north_m, east_m, _ = self.frame.to_local(cmd.x, cmd.y, self.frame.home.alt_m)
        alt_m = state.rel_alt_m if math.isnan(cmd.z) else self.altitude_above_home(cmd.z, cmd.frame)
        speed = cmd.params[0] if cmd.params[0] > 0 else None
        return self.autopilot.reposition(north_m, east_m, alt_m, speed), None

    def _pause_continue(self, cmd: CommandRequest):
        if cmd.params[0] == 0:
            return self.autopilot.pause(), None
        if cmd.params[0] == 1:
            return self.autopilot.resume(), None
        return Outcome(DENIED, f"Pause/continue: param1 must be 0 or 1, got {cmd.params[0]}"), None

    def _change_speed(self, cmd: CommandRequest):
        try:
            self.params.set("CRUISE_SPD_M_S", float(cmd.params[1]), int(self.params.spec("CRUISE_SPD_M_S").type))
        except ParamError as exc:
            return Outcome(DENIED, f"Change speed: {exc}"), None
        return Outcome(ACCEPTED), None

    def _mission_start(self, cmd: CommandRequest):
        first = whole(cmd.params[0])
        return self.autopilot.start_mission(first if first is not None and first > 0 else None), None

    def _set_mission_current(self, cmd: CommandRequest):
        seq = whole(cmd.params[0])
        if seq is None:
            return Outcome(DENIED, f"Set mission current: {cmd.params[0]} is not an item number"), None
        outcome = self.autopilot.set_mission_current(seq)
        return outcome, telemetry.MISSION_CURRENT if outcome.result == ACCEPTED else None

    def _set_message_interval(self, cmd: CommandRequest):
        msg_id, interval_us = whole(cmd.params[0]), cmd.params[1]
        if msg_id is None:
            return Outcome(DENIED, f"Message interval: {cmd.params[0]} is not a message id"), None
        try:
            self.streams.set_interval_us(msg_id, interval_us)
        except ValueError as exc:
            return Outcome(DENIED, f"Message interval: {exc}"), None
        return Outcome(ACCEPTED), None

    def _get_message_interval(self, cmd: CommandRequest):
        msg_id = whole(cmd.params[0])
        if msg_id is None or not 0 <= msg_id <= 65535:
            return Outcome(DENIED, f"Message interval: {cmd.params[0]} is not a message id"), None
        self._send_message_interval(msg_id)
        return Outcome(ACCEPTED), None

    def _request_message(self, cmd: CommandRequest):
        msg_id = whole(cmd.params[0])
        if msg_id == telemetry.AVAILABLE_MODES:
            index = whole(cmd.params[1]) if cmd.params[1] == cmd.params[1] else 0  # param2: mode index, 0 all
            if index is None or not self._send_available_modes(index):
                return Outcome(DENIED, f"Request message: no mode number {cmd.params[1]:g}"), None
            return Outcome(ACCEPTED), None
        if msg_id is not None and (msg_id == telemetry.AUTOPILOT_VERSION or self.streams.supports(msg_id)):
            return Outcome(ACCEPTED), msg_id
        return Outcome(DENIED, f"Request message: {cmd.params[0]:g} is not available"), None

    def _battery_reset(self, cmd: CommandRequest):
        # The simulated pack swap / recharge at a charging place. One battery: bit 0 must be in the mask; bits
        # of batteries the vehicle does not have are ignored (ArduPilot resets those of the mask it has).
        mask, percent = whole(cmd.params[0]), cmd.params[1]
        if mask is None or not 0 <= mask <= 0xFFFF:
            return Outcome(DENIED, f"Battery reset: {cmd.params[0]:g} is not a battery bitmask"), None
        if not mask & 1:
            return Outcome(DENIED, f"Battery reset: bitmask {mask:#x} does not include battery 0"), None
        if not 0.0 <= percent <= 100.0:  # NaN fails too
            return Outcome(DENIED, f"Battery reset: {percent:g}% is not within 0..100"), None
        return self.autopilot.reset_battery(percent / 100.0), None
