"""The companion side of a UAV: the MAVLink 2 client a robot brain uses to fly its drone.

It plays the companion computer of the MAVLink spec: it shares the vehicle's system id, uses component id 191
(MAV_COMP_ID_ONBOARD_COMPUTER) and sends a HEARTBEAT of type MAV_TYPE_ONBOARD_CONTROLLER at 1 Hz, which is
also what keeps the vehicle's link-loss failsafe quiet. It uses only standard command and telemetry messages
of the ``common`` dialect, plus ArduPilot's MAV_CMD_BATTERY_RESET for the simulated recharge (tested against
this project's endpoint; PX4 or ArduPilot should understand the same messages, but that is not tested here),
over ``udpout:`` (send to the vehicle's port; replies come back on the same socket) or ``udpin:`` (wait for
the vehicle to send first).

Nothing blocks unless asked to. A command (:meth:`MavlinkCompanion.arm`, ``takeoff``, ``goto``, ``hold``,
``land``, ``return_to_launch``, ``reset_battery`` ...) is sent at once and returns a :class:`PendingCommand`;
:meth:`poll` reads what has arrived, matches COMMAND_ACKs, resends unanswered commands (the MAVLink command protocol: same
command, ``confirmation`` + 1, up to ``max_attempts``) and keeps the heartbeat going. Results are a
:class:`CommandResult` enum; :meth:`PendingCommand.raise_for_result` or :meth:`MavlinkCompanion.wait` turn
a failure into a :class:`CompanionError` that carries that enum (as MAVSDK's ``ActionError`` does).
The state of the vehicle is a stream of :class:`UavTelemetry` snapshots: read :attr:`telemetry`, or
:meth:`subscribe` a callback that gets each new snapshot.

Time comes from a Clock port (timeouts, heartbeat period); with a lockstep clock, pass ``pump`` to
:meth:`wait` to advance whatever runs the vehicle (an in-process endpoint) while waiting.
Units: degrees for latitude/longitude, metres (AMSL or relative, as named), m/s, radians.
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import IntEnum, StrEnum

os.environ["MAVLINK20"] = "1"  # before pymavlink is imported, or mavutil speaks MAVLink 1

from pymavlink import mavutil  # noqa: E402

from hrt.clock import Clock  # noqa: E402
from hrt.errors import UserInputError  # noqa: E402
from vehicles.uav.signing import signing_timestamp  # noqa: E402

mavutil.set_dialect("common")
mavlink = mavutil.mavlink

COMPANION_COMPONENT_ID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191
# From ArduPilot's dialect (ardupilotmega.xml), not in ``common``: param1 bitmask of batteries, param2 percentage.
MAV_CMD_BATTERY_RESET = 42651
HEARTBEAT_INTERVAL_S = 1.0
# commands by which another station (a ground station, an SDK) takes the vehicle over when the vehicle accepts them
TAKING_COMMANDS = {
    mavlink.MAV_CMD_DO_SET_MODE: "a mode change", mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: "a return to launch",
    mavlink.MAV_CMD_NAV_LAND: "a landing", mavlink.MAV_CMD_NAV_TAKEOFF: "a take-off",
    mavlink.MAV_CMD_DO_PAUSE_CONTINUE: "a pause or continue", mavlink.MAV_CMD_DO_REPOSITION: "a reposition",
    mavlink.MAV_CMD_MISSION_START: "a mission start", mavlink.MAV_CMD_COMPONENT_ARM_DISARM: "an arm or disarm",
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: "a loiter", 262: "a standard mode change",  # MAV_CMD_DO_SET_STANDARD_MODE
}


class CommandResult(StrEnum):
    """How a command ended (MAV_RESULT values, plus what the client itself can conclude)."""

    SUCCESS = "success"
    TEMPORARILY_REJECTED = "temporarily_rejected"  # busy; may work if repeated later
    DENIED = "denied"  # refused in the vehicle's current state (read its STATUSTEXT for why)
    UNSUPPORTED = "unsupported"
    FAILED = "failed"
    IN_PROGRESS = "in_progress"  # accepted, still running (not final)
    CANCELLED = "cancelled"
    TIMEOUT = "timeout"  # no answer after every attempt
    NO_VEHICLE = "no_vehicle"  # nothing heard from the vehicle (yet), or it lacks what the command needs
    INVALID_ARGUMENT = "invalid_argument"  # refused by the client before sending


_MAV_RESULTS = {
    0: CommandResult.SUCCESS,
    1: CommandResult.TEMPORARILY_REJECTED,
    2: CommandResult.DENIED,
    3: CommandResult.UNSUPPORTED,
    4: CommandResult.FAILED,
    5: CommandResult.IN_PROGRESS,
    6: CommandResult.CANCELLED,
    7: CommandResult.UNSUPPORTED,  # COMMAND_LONG_ONLY
    8: CommandResult.UNSUPPORTED,  # COMMAND_INT_ONLY
    9: CommandResult.UNSUPPORTED,  # COMMAND_UNSUPPORTED_MAV_FRAME
}


class CompanionError(Exception):
    """A command that did not succeed: ``result`` says how, ``command`` which one, ``detail`` why if known."""

    def __init__(self, command: str, result: CommandResult, detail: str = "") -> None:
        self.command = command
        self.result = result
        self.detail = detail
        super().__init__(f"{command}: {result.value}" + (f" ({detail})" if detail else ""))


class LandedState(IntEnum):
    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


@dataclass(frozen=True, slots=True)
class GeoPosition:
    lat_deg: float
    lon_deg: float
    alt_m: float  # above mean sea level


@dataclass(frozen=True, slots=True)
class UavTelemetry:
    """What the companion last heard from its vehicle. ``None`` where nothing has arrived yet."""

    stamp_s: float  # companion clock when this snapshot was made
    heartbeat_s: float | None  # companion clock at the vehicle's last HEARTBEAT
    armed: bool
    base_mode: int
    custom_mode: int
    system_status: int
    landed_state: LandedState
    position: GeoPosition | None
    rel_alt_m: float | None
    vn_m_s: float
    ve_m_s: float
    vd_m_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    battery_remaining: float | None  # 0..1
    battery_voltage_v: float | None
    battery_current_a: float | None
    home: GeoPosition | None


@dataclass(slots=True)
class PendingCommand:
    """One command in flight. ``result`` is None until the vehicle answers (or every attempt timed out)."""

    name: str
    command: int
    params: tuple[float, ...]  # param1..param7 (x, y as degrees for COMMAND_INT)
    use_int: bool = False
    frame: int = 0
    result: CommandResult | None = None
    progress: int | None = None  # percentage while IN_PROGRESS, if the vehicle says
    detail: str = ""
    attempts: int = 0
    sent_s: float = 0.0

    @property
    def done(self) -> bool:
        return self.result is not None and self.result != CommandResult.IN_PROGRESS

    def raise_for_result(self) -> None:
        """Raise :class:`CompanionError` unless the command succeeded (also while it is still pending)."""
        if self.result != CommandResult.SUCCESS:
            raise CompanionError(self.name, self.result or CommandResult.TIMEOUT, self.detail or "no answer yet")


def _finished(name: str, result: CommandResult, detail: str) -> PendingCommand:
    return PendingCommand(name, 0, (), result=result, detail=detail)


class MavlinkCompanion:
    """A MAVLink 2 link to one vehicle (``target_system``/``target_component``) from its companion computer."""

    def __init__(
        self,
        url: str,
        clock: Clock,
        *,
        target_system: int = 1,
        target_component: int = mavlink.MAV_COMP_ID_AUTOPILOT1,
        source_system: int | None = None,
        source_component: int = COMPANION_COMPONENT_ID,
        signing_key: bytes | None = None,
        ack_timeout_s: float = 1.0,
        max_attempts: int = 3,
        in_progress_timeout_s: float = 30.0,
        link_timeout_s: float = 3.0,
    ) -> None:
        scheme, _, address = url.partition(":")
        host, _, port = address.rpartition(":")
        if scheme not in ("udpin", "udpout") or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise UserInputError(f"MAVLink address must be udpin:HOST:PORT or udpout:HOST:PORT, got {url!r}")
        if not 1 <= target_system <= 255:
            raise UserInputError(f"target system id must be within 1..255, got {target_system}")
        if signing_key is not None and len(signing_key) != 32:
            raise UserInputError(f"a MAVLink 2 signing key is 32 bytes, got {len(signing_key)}")
        self.url = url
        self.clock = clock
        self.target_system = target_system
        self.target_component = target_component
        self.ack_timeout_s = ack_timeout_s
        self.max_attempts = max_attempts
        self.in_progress_timeout_s = in_progress_timeout_s
        self.link_timeout_s = link_timeout_s
        try:
            self.conn = mavutil.mavlink_connection(
                url,
                source_system=source_system or target_system,
                source_component=source_component,
                dialect="common",
            )
        except OSError as exc:
            raise UserInputError(f"cannot open {url}: {exc.strerror or exc}") from None
        self._signing = signing_key is not None
        if self._signing:
            # Signing time from the Clock port, as the endpoint does: mission time under a lockstep clock,
            # UTC under a wall clock. pymavlink would take the system clock, which a lockstep peer rejects.
            self.conn.setup_signing(signing_key, sign_outgoing=True, initial_timestamp=signing_timestamp(clock))
        self._pending: dict[int, PendingCommand] = {}
        self._subscribers: list[Callable[[UavTelemetry], None]] = []
        self._next_heartbeat_s: float | None = None
        self._home_requested = False
        self._awaiting_reason: PendingCommand | None = None
        self._statustext_parts: dict[int, dict[int, str]] = {}  # id -> chunk_seq -> text
        self.statustexts: deque[tuple[int, str]] = deque(maxlen=32)  # (severity, text), newest last
        # what another station, or the vehicle's failsafe, did to the vehicle: one line each, newest last, for the
        # owner to take (MavlinkBody yields the vehicle to them)
        self.taken_over: deque[str] = deque(maxlen=32)
        self.bad_frames = 0
        now = clock.now_s()
        self._telemetry = UavTelemetry(
            stamp_s=now, heartbeat_s=None, armed=False, base_mode=0, custom_mode=0, system_status=0,
            landed_state=LandedState.UNDEFINED, position=None, rel_alt_m=None, vn_m_s=0.0, ve_m_s=0.0, vd_m_s=0.0,
            roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0, battery_remaining=None, battery_voltage_v=None,
            battery_current_a=None, home=None,
        )

    # -- lifetime ---------------------------------------------------------------------------------------
    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> MavlinkCompanion:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- state ------------------------------------------------------------------------------------------
    @property
    def telemetry(self) -> UavTelemetry:
        return self._telemetry

    @property
    def local_address(self) -> tuple[str, int]:
        """The (host, port) this client's socket is bound to (``udpin:HOST:0`` picks a free port)."""
        host, port = self.conn.port.getsockname()[:2]
        return host, port

    @property
    def vehicle_alive(self) -> bool:
        """A HEARTBEAT from the vehicle arrived within ``link_timeout_s``."""
        hb = self._telemetry.heartbeat_s
        return hb is not None and self.clock.now_s() - hb <= self.link_timeout_s

    def subscribe(self, callback: Callable[[UavTelemetry], None]) -> Callable[[], None]:
        """Call ``callback`` with every new snapshot (once per :meth:`poll` that changed something).
        Returns the function that unsubscribes it."""
        self._subscribers.append(callback)
        return lambda: self._subscribers.remove(callback) if callback in self._subscribers else None

    # -- the loop ---------------------------------------------------------------------------------------
    def poll(self) -> int:
        """Handle every message waiting on the socket, resend overdue commands, keep the heartbeat going.
        Never blocks. Returns the number of messages handled."""
        now = self.clock.now_s()
        if self._signing:
            signing = self.conn.mav.signing
            signing.timestamp = max(signing.timestamp, signing_timestamp(self.clock))
        if self._next_heartbeat_s is None or now >= self._next_heartbeat_s:
            self.conn.mav.heartbeat_send(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
            self._next_heartbeat_s = now + HEARTBEAT_INTERVAL_S
        handled = 0
        changed = False
        while True:
            msg = self.conn.recv_match(blocking=False)
            if msg is None:
                break
            handled += 1
            changed |= self._handle(msg, now)
        if not self._home_requested and self._telemetry.heartbeat_s is not None:
            self._home_requested = True
            self.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
        self._resend_overdue(now)
        if changed:
            self._telemetry = replace(self._telemetry, stamp_s=now)
            for callback in list(self._subscribers):
                callback(self._telemetry)
        return handled

    def wait(self, pending: PendingCommand, timeout_s: float = 10.0, pump: Callable[[], None] | None = None) -> None:
        """Poll until ``pending`` is done; raise :class:`CompanionError` unless it succeeded.
        ``pump`` runs between polls (e.g. steps an in-process vehicle); without it the clock sleeps a little."""
        self.wait_for(lambda _t: pending.done, timeout_s, pump, what=pending.name)
        pending.raise_for_result()

    def wait_for(
        self,
        condition: Callable[[UavTelemetry], bool],
        timeout_s: float,
        pump: Callable[[], None] | None = None,
        what: str = "condition",
    ) -> UavTelemetry:
        """Poll until ``condition(telemetry)`` holds; :class:`CompanionError` (TIMEOUT) after ``timeout_s``."""
        deadline_s = self.clock.now_s() + timeout_s
        while True:
            self.poll()
            if condition(self._telemetry):
                return self._telemetry
            if self.clock.now_s() >= deadline_s:
                raise CompanionError(what, CommandResult.TIMEOUT, f"not within {timeout_s:g} s")
            if pump is not None:
                pump()
            else:
                self.clock.sleep_until(self.clock.now_s() + 0.01)

    # -- actions ----------------------------------------------------------------------------------------
    def arm(self) -> PendingCommand:
        return self.command_long("arm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def disarm(self) -> PendingCommand:
        return self.command_long("disarm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)

    def takeoff(self, rel_alt_m: float) -> PendingCommand:
        """Climb to ``rel_alt_m`` above home (sent as AMSL in param7, as MAV_CMD_NAV_TAKEOFF wants)."""
        if not (math.isfinite(rel_alt_m) and rel_alt_m > 0):
            return _finished("takeoff", CommandResult.INVALID_ARGUMENT, f"altitude must be > 0 m, got {rel_alt_m}")
        home_alt_m = self.home_alt_m()
        if home_alt_m is None:
            return _finished("takeoff", CommandResult.NO_VEHICLE, "home altitude not known yet")
        nan = math.nan
        return self.command_long(
            "takeoff", mavlink.MAV_CMD_NAV_TAKEOFF, nan, 0.0, 0.0, nan, nan, nan, home_alt_m + rel_alt_m
        )

    def goto(self, lat_deg: float, lon_deg: float, rel_alt_m: float, speed_m_s: float | None = None) -> PendingCommand:
        """Fly to a global point at ``rel_alt_m`` above home (MAV_CMD_DO_REPOSITION, switching to guided)."""
        problem = _check_position(lat_deg, lon_deg, rel_alt_m)
        if problem is None and speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0):
            problem = f"speed must be > 0 m/s, got {speed_m_s}"
        if problem:
            return _finished("goto", CommandResult.INVALID_ARGUMENT, problem)
        return self.command_int(
            "goto",
            mavlink.MAV_CMD_DO_REPOSITION,
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            -1.0 if speed_m_s is None else speed_m_s,
            float(mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE),
            0.0,
            math.nan,
            lat_deg,
            lon_deg,
            rel_alt_m,
        )

    def set_position_target(self, lat_deg: float, lon_deg: float, rel_alt_m: float) -> bool:
        """Stream a guided setpoint (SET_POSITION_TARGET_GLOBAL_INT, position only; no acknowledgement).
        False, and nothing sent, if the numbers are not a position."""
        if _check_position(lat_deg, lon_deg, rel_alt_m):
            return False
        ignore_all_but_position = (
            mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
            | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
            | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        )
        self.conn.mav.set_position_target_global_int_send(
            0, self.target_system, self.target_component, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ignore_all_but_position, round(lat_deg * 1e7), round(lon_deg * 1e7), rel_alt_m,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        )
        return True

    def hold(self) -> PendingCommand:
        """Stop and hover where it is (MAV_CMD_DO_PAUSE_CONTINUE 0)."""
        return self.command_long("hold", mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 0.0)

    def resume(self) -> PendingCommand:
        return self.command_long("resume", mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 1.0)

    def land(self) -> PendingCommand:
        nan = math.nan
        return self.command_long("land", mavlink.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0, nan, nan, nan, nan)

    def return_to_launch(self) -> PendingCommand:
        return self.command_long("return_to_launch", mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def reset_battery(self, percent: float = 100.0, battery_mask: int = 1) -> PendingCommand:
        """Set the vehicle's battery to ``percent`` remaining (MAV_CMD_BATTERY_RESET): the pack swapped or recharged
        at a charging place. Vehicles accept it only landed and disarmed (TEMPORARILY_REJECTED otherwise).
        ``battery_mask``: which batteries, bit 0 the first."""
        if not (math.isfinite(percent) and 0.0 <= percent <= 100.0):
            return _finished("reset_battery", CommandResult.INVALID_ARGUMENT, f"percent must be within 0..100, got {percent}")
        if isinstance(battery_mask, bool) or not isinstance(battery_mask, int) or not 1 <= battery_mask <= 0xFFFF:
            return _finished("reset_battery", CommandResult.INVALID_ARGUMENT,
                             f"battery mask must be a bitmask within 1..65535, got {battery_mask!r}")
        return self.command_long("reset_battery", MAV_CMD_BATTERY_RESET, float(battery_mask), float(percent))

    def set_message_interval(self, message_id: int, rate_hz: float) -> PendingCommand:
        """Ask for ``message_id`` at ``rate_hz`` (0 stops it)."""
        if not (math.isfinite(rate_hz) and rate_hz >= 0):
            return _finished("set_message_interval", CommandResult.INVALID_ARGUMENT, f"rate must be >= 0 Hz, got {rate_hz}")
        interval_us = -1.0 if rate_hz == 0 else 1e6 / rate_hz
        return self.command_long("set_message_interval", mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(message_id), interval_us)

    def request_message(self, message_id: int) -> PendingCommand:
        return self.command_long("request_message", mavlink.MAV_CMD_REQUEST_MESSAGE, float(message_id))

    def home_alt_m(self) -> float | None:
        """Home altitude AMSL: from HOME_POSITION, else from GLOBAL_POSITION_INT (alt - relative_alt)."""
        t = self._telemetry
        if t.home is not None:
            return t.home.alt_m
        if t.position is not None and t.rel_alt_m is not None:
            return t.position.alt_m - t.rel_alt_m
        return None

    # -- the command protocol ---------------------------------------------------------------------------
    def command_long(self, name: str, command: int, *params: float) -> PendingCommand:
        """Send any COMMAND_LONG (params 1..7, missing ones 0) and track its acknowledgement."""
        padded = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        return self._start(PendingCommand(name, command, padded))

    def command_int(self, name: str, command: int, frame: int, *params: float) -> PendingCommand:
        """Send any COMMAND_INT (params 1..4, then x, y in degrees, z) and track its acknowledgement."""
        padded = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        return self._start(PendingCommand(name, command, padded, use_int=True, frame=frame))

    def _start(self, pending: PendingCommand) -> PendingCommand:
        previous = self._pending.get(pending.command)
        if previous is not None and not previous.done:
            # MAVLink acknowledges by command id only: a newer command of the same id supersedes the old one.
            previous.result, previous.detail = CommandResult.CANCELLED, "superseded by a newer command"
        self._pending[pending.command] = pending
        self._send(pending, self.clock.now_s())
        return pending

    def _send(self, pending: PendingCommand, now: float) -> None:
        p = pending.params
        if pending.use_int:
            x = round(p[4] * 1e7) if math.isfinite(p[4]) else 0
            y = round(p[5] * 1e7) if math.isfinite(p[5]) else 0
            self.conn.mav.command_int_send(
                self.target_system, self.target_component, pending.frame, pending.command, 0, 0,
                p[0], p[1], p[2], p[3], x, y, p[6],
            )
        else:
            self.conn.mav.command_long_send(
                self.target_system, self.target_component, pending.command, min(pending.attempts, 255), *p
            )
        pending.attempts += 1
        pending.sent_s = now

    def _resend_overdue(self, now: float) -> None:
        for command, pending in list(self._pending.items()):
            if pending.done:
                del self._pending[command]
                continue
            if pending.result == CommandResult.IN_PROGRESS:
                if now - pending.sent_s > self.in_progress_timeout_s:
                    pending.result, pending.detail = CommandResult.TIMEOUT, "stayed in progress"
                continue
            if now - pending.sent_s < self.ack_timeout_s:
                continue
            if pending.attempts >= self.max_attempts:
                pending.result = CommandResult.TIMEOUT
                pending.detail = f"no COMMAND_ACK after {pending.attempts} attempts"
                continue
            self._send(pending, now)

    # -- incoming ---------------------------------------------------------------------------------------
    def _handle(self, msg, now: float) -> bool:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self.bad_frames += 1
            return False
        if msg.get_srcSystem() != self.target_system:
            return False
        t = self._telemetry
        if kind == "HEARTBEAT":
            if msg.get_srcComponent() != self.target_component:
                return False
            self._telemetry = replace(
                t, heartbeat_s=now, armed=bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
                base_mode=msg.base_mode, custom_mode=msg.custom_mode, system_status=msg.system_status,
            )
        elif kind == "GLOBAL_POSITION_INT":
            self._telemetry = replace(
                t, position=GeoPosition(msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0),
                rel_alt_m=msg.relative_alt / 1000.0,
                vn_m_s=msg.vx / 100.0, ve_m_s=msg.vy / 100.0, vd_m_s=msg.vz / 100.0,
            )
        elif kind == "ATTITUDE":
            self._telemetry = replace(t, roll_rad=msg.roll, pitch_rad=msg.pitch, yaw_rad=msg.yaw)
        elif kind == "SYS_STATUS":
            remaining = None if msg.battery_remaining < 0 else msg.battery_remaining / 100.0
            voltage = None if msg.voltage_battery == 0xFFFF else msg.voltage_battery / 1000.0
            current = None if msg.current_battery < 0 else msg.current_battery / 100.0
            self._telemetry = replace(t, battery_remaining=remaining, battery_voltage_v=voltage, battery_current_a=current)
        elif kind == "EXTENDED_SYS_STATE":
            try:
                landed_state = LandedState(msg.landed_state)
            except ValueError:
                landed_state = LandedState.UNDEFINED
            self._telemetry = replace(t, landed_state=landed_state)
        elif kind == "HOME_POSITION":
            self._telemetry = replace(t, home=GeoPosition(msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0))
        elif kind == "STATUSTEXT":
            text = self._statustext(msg)
            if text is None:
                return False  # a chunk of a longer text; the rest is still to come
            self.statustexts.append((msg.severity, text))
            if msg.severity <= mavlink.MAV_SEVERITY_CRITICAL:  # the vehicle's own failsafe acting (hrt uav's)
                self.taken_over.append(f"the vehicle's failsafe: {text}")
            # A vehicle explains a refusal in the STATUSTEXT that follows its COMMAND_ACK.
            if self._awaiting_reason is not None:
                if not self._awaiting_reason.detail:
                    self._awaiting_reason.detail = text
                self._awaiting_reason = None
            return False
        elif kind == "COMMAND_ACK":
            self._on_ack(msg)
            return False
        else:
            return False
        return True

    def _statustext(self, msg) -> str | None:
        """The text of a STATUSTEXT, reassembling MAVLink 2's chunks (same ``id``, ``chunk_seq`` from 0; the
        chunk shorter than 50 bytes is the last). None while a text is incomplete."""
        text = msg.text.decode("utf-8", "replace") if isinstance(msg.text, bytes) else msg.text
        text = text.split("\x00", 1)[0]
        text_id = getattr(msg, "id", 0)
        if not text_id:
            return text
        parts = self._statustext_parts.setdefault(text_id, {})
        parts[getattr(msg, "chunk_seq", 0)] = text
        if len(text.encode("utf-8")) >= 50:
            while len(self._statustext_parts) > 8:  # chunks whose end never came
                del self._statustext_parts[next(iter(self._statustext_parts))]
            return None
        del self._statustext_parts[text_id]
        return "".join(parts[seq] for seq in sorted(parts))

    def _on_ack(self, msg) -> None:
        target_system = getattr(msg, "target_system", 0)
        target_component = getattr(msg, "target_component", 0)
        ours = (target_system in (0, self.conn.mav.srcSystem) and target_component in (0, self.conn.mav.srcComponent))
        if not ours:
            # the vehicle answers every peer's command to all its peers: one it accepted from another station
            # that flies it (a mode, a return, a landing, a pause, a mission) means that station took it
            if msg.result == mavlink.MAV_RESULT_ACCEPTED and msg.command in TAKING_COMMANDS:
                self.taken_over.append(f"{TAKING_COMMANDS[msg.command]} accepted from system {target_system} "
                                       f"component {target_component}")
            return
        pending = self._pending.get(msg.command)
        if pending is None or pending.done:
            return
        pending.result = _MAV_RESULTS.get(msg.result, CommandResult.FAILED)
        if pending.result == CommandResult.IN_PROGRESS:
            pending.progress = msg.progress if msg.progress <= 100 else None
            pending.sent_s = self.clock.now_s()
        elif pending.result != CommandResult.SUCCESS:
            self._awaiting_reason = pending


def _check_position(lat_deg: float, lon_deg: float, rel_alt_m: float) -> str | None:
    if not (math.isfinite(lat_deg) and -90.0 <= lat_deg <= 90.0):
        return f"latitude must be within -90..90 degrees, got {lat_deg}"
    if not (math.isfinite(lon_deg) and -180.0 <= lon_deg <= 180.0):
        return f"longitude must be within -180..180 degrees, got {lon_deg}"
    if not math.isfinite(rel_alt_m):
        return f"altitude must be finite, got {rel_alt_m}"
    return None
