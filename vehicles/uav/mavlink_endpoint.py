"""The MAVLink 2 vehicle endpoint: one simulated drone as a ground station, an SDK or a companion sees it.

It owns one UDP socket and speaks MAVLink 2 only (pymavlink's generated ``development`` dialect classes: ``common``
plus the standard-modes messages AVAILABLE_MODES, CURRENT_MODE, AVAILABLE_MODES_MONITOR): it sends
HEARTBEAT and the telemetry streams (``vehicles.uav.telemetry``), answers the parameter protocol
(``vehicles.uav.params``), COMMAND_LONG/COMMAND_INT with COMMAND_ACK (``vehicles.uav.commands``), the mission protocol
(``vehicles.uav.mission_transfer``) and guided setpoints, and hands every decision to the
:class:`~vehicles.uav.autopilot.Autopilot` (modes, latched stop, missions, failsafes). Which autopilot it names in HEARTBEAT and how it numbers its modes
is its flavour (``vehicles.uav.flavour``: px4 by default, ardupilot, generic).

Addressing: it listens on ``listen`` (default 127.0.0.1:18570+sysid-1; port 0 picks a free one, read it back
from :attr:`local_address`) and sends to the configured ground station (default 127.0.0.1:14550, as PX4 SITL
does) and to every peer that has sent it a valid (and, with signing, authenticated) frame, so a companion
client gets telemetry on its own socket. The controlling link is alive while HEARTBEATs of type GCS or
ONBOARD_CONTROLLER arrive (link-loss failsafe).

Time comes only from the Clock port. :meth:`step` does one tick (read pending datagrams, advance the flight
model, failsafes and mission, send due telemetry), so a test drives it in lockstep; :func:`run_endpoints`
drives several endpoints in one real-time (or scaled-time) loop.

Robustness: every datagram is parsed on its own; garbage, corrupted (CRC), truncated, MAVLink 1 and unknown
frames are counted in :attr:`counters` and dropped; an exception in a handler is counted, logged and answered
with MAV_RESULT_FAILED, never propagated.
"""

from __future__ import annotations

import logging
import math
import os
import select
import socket
from dataclasses import dataclass, field

os.environ["MAVLINK20"] = "1"  # before pymavlink: the dialect classes speak MAVLink 2
from pymavlink.dialects.v20 import development as mavlink  # noqa: E402

from hrt.clock import Clock  # noqa: E402
from vehicles.uav import telemetry  # noqa: E402
from vehicles.uav.frame_packer import packers_for, send_frames  # noqa: E402
from vehicles.uav.autopilot import ACCEPTED, FAILED, Autopilot, Outcome  # noqa: E402
from vehicles.uav.commands import CommandHandlers, CommandRequest  # noqa: E402
from vehicles.uav.flavour import AUTOPILOT_PX4, DEFAULT_FLAVOUR, PROPERTY_NOT_USER_SELECTABLE, Flavour, flavour_named  # noqa: E402
from vehicles.uav.flight_mode import FlightMode  # noqa: E402
from vehicles.uav.geo import GeoPoint, LocalFrame  # noqa: E402
from vehicles.uav.mission_transfer import MissionTransfer  # noqa: E402
from vehicles.uav.params import ParamError, ParameterTable  # noqa: E402
from vehicles.uav.signing import SignatureGate, Verdict, signing_timestamp  # noqa: E402
from vehicles.uav.vehicle_api import SimulatedVehicle  # noqa: E402

log = logging.getLogger(__name__)

DEFAULT_GCS = ("127.0.0.1", 14550)
DEFAULT_HOME = GeoPoint(47.397742, 8.545594, 488.0)  # the PX4 SITL default home (Zurich), familiar to GCS users
MAX_PEERS = 8
MAX_DATAGRAMS_PER_POLL = 1000
INT32_MAX = 2**31 - 1  # an integer parameter of COMMAND_INT left unset
CONTROLLER_TYPES = {mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER}
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)
POSITION_IGNORE_MASK = 0b111  # type_mask bits 0-2: x, y, z ignored


def default_listen_port(sysid: int) -> int:
    """PX4 SITL's convention: instance i listens on 18570 + i."""
    return 18570 + sysid - 1


@dataclass
class EndpointCounters:
    datagrams: int = 0
    frames: int = 0  # decoded MAVLink 2 frames of known messages
    corrupt_frames: int = 0  # bad prefix, CRC, length, truncated
    mavlink1_frames: int = 0
    unknown_messages: int = 0
    not_for_us: int = 0
    handler_errors: int = 0
    refused_unauthenticated: int = 0
    commands: dict[int, int] = field(default_factory=dict)


class _Fanout:
    """The file pymavlink writes packed frames to: one sendto per destination."""

    def __init__(self, endpoint: "MavlinkVehicleEndpoint") -> None:
        self.endpoint = endpoint
        self.write = endpoint._send_bytes  # write(data): the endpoint's own method, no extra call per frame


class MavlinkVehicleEndpoint:
    def __init__(
        self,
        vehicle: SimulatedVehicle,
        clock: Clock,
        *,
        sysid: int = 1,
        compid: int = mavlink.MAV_COMP_ID_AUTOPILOT1,
        listen: tuple[str, int] | None = None,
        gcs: tuple[str, int] | None = DEFAULT_GCS,
        home: GeoPoint = DEFAULT_HOME,
        params: dict[str, float] | None = None,
        signing_key: bytes | None = None,
        name: str = "hrt-uav",
        flavour: str | Flavour = DEFAULT_FLAVOUR,
    ) -> None:
        if not 1 <= sysid <= 255:
            raise ValueError(f"system id must be within 1..255, got {sysid}")
        self.flavour = flavour_named(flavour) if isinstance(flavour, str) else flavour
        self.clock = clock
        self.sysid = sysid
        self.compid = compid
        self.name = name
        self.frame = LocalFrame(home)
        self.params = ParameterTable(params, aliases=self.flavour.param_aliases)
        self.autopilot = Autopilot(vehicle, self.frame, self.params)
        self.gate = SignatureGate(signing_key)
        self.counters = EndpointCounters()
        self.streams = telemetry.StreamSchedule()
        self._gcs = gcs
        self._peers: dict[tuple[str, int], float] = {}
        self._destination_list = self._destinations()
        self._boot_s = clock.now_s()
        self._statustext_id = 0
        self._setpoint_complaint: str | None = None
        self._shown_mode = self.flavour.custom_mode(FlightMode.STANDBY)

        listen = listen or ("127.0.0.1", default_listen_port(sysid))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        try:
            self.sock.bind(listen)
        except OSError as exc:
            self.sock.close()
            raise OSError(f"cannot listen on udp:{listen[0]}:{listen[1]}: {exc.strerror or exc}") from None
        self._readable = select.poll()
        self._readable.register(self.sock.fileno(), select.POLLIN)

        self._tx = mavlink.MAVLink(_Fanout(self), srcSystem=sysid, srcComponent=compid)
        self._telemetry_packers = packers_for(mavlink, telemetry.FIELDS)  # the streams' hot path
        self._rx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._rx.robust_parsing = True
        if signing_key is not None:
            self._tx.signing.secret_key = signing_key
            self._tx.signing.sign_outgoing = True
            self._tx.signing.link_id = 0

        self.mission = MissionTransfer(
            self._tx, self.frame, self.params,
            get_items=lambda: self.autopilot.mission_items,
            set_items=self.autopilot.set_mission,
            upload_refusal=self.autopilot.upload_refusal,
            statustext=self.statustext,
        )
        self._handlers = {
            "HEARTBEAT": self._on_heartbeat,
            "PARAM_REQUEST_LIST": self._on_param_request_list,
            "PARAM_REQUEST_READ": self._on_param_request_read,
            "PARAM_SET": self._on_param_set,
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "SET_MODE": self._on_set_mode,
            "MISSION_SET_CURRENT": self._on_mission_set_current,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_position_target_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_position_target_global,
        }
        self.command_handlers = CommandHandlers(self.autopilot, self.frame, self.params, self.streams,
                                                self._send_message_interval, self.flavour,
                                                self._send_available_modes)
        if self.gate.enabled:
            log.info("%s sysid %d: MAVLink 2 signing on, unsigned commands are refused", name, sysid)
        else:
            log.warning("%s sysid %d: no signing key, the link is unsigned and commands are not authenticated",
                        name, sysid)
        self._catch_up_signing_time()
        self._announce_signing()

    # -- public -----------------------------------------------------------------------------------------------

    @property
    def local_address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    @property
    def mode(self) -> FlightMode:
        return self.autopilot.mode

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> "MavlinkVehicleEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def poll(self) -> int:
        """Handle every datagram waiting on the socket; returns how many."""
        if not self._readable.poll(0):  # the usual tick: nothing came (cheaper than a refused recvfrom)
            return 0
        handled = 0
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:  # e.g. ICMP errors reported on the socket: not fatal
                log.debug("recvfrom: %s", exc)
                continue
            handled += 1
            self._handle_datagram(data, addr)
        return handled

    def step(self, dt_s: float) -> None:
        """One lockstep tick: inputs, ``dt_s`` of flight, failsafes and mission, due telemetry."""
        if self.gate.key is not None:
            self._catch_up_signing_time()
        self.poll()
        now_s = self.clock.now_s()
        autopilot = self.autopilot
        if dt_s > 0:
            autopilot.step(dt_s, now_s)
        self.mission.tick(now_s)
        if autopilot.has_news:
            for notice in autopilot.take_notices():
                self.statustext(notice.severity, notice.text)
            for seq in autopilot.take_reached():
                self._tx.send(self._tx.mission_item_reached_encode(seq))
                self._send_now(telemetry.MISSION_CURRENT)
        self._report_mode_change()
        due = self.streams.due(now_s)
        if due:
            context = self._context()  # one snapshot for every message of this tick
            packers, fields = self._telemetry_packers, telemetry.FIELDS
            # the tick's burst in one datagram per destination (frames back to back, each unchanged)
            send_frames(self._tx, [(packers[msg_id], fields[msg_id](context)) for msg_id in due], one_datagram=True)

    def statustext(self, severity: int, text: str) -> None:
        """Send ``text`` as STATUSTEXT, in 50-byte chunks (with an id) when longer."""
        log.log(logging.WARNING if severity <= 4 else logging.INFO, "%s %d: %s", self.name, self.sysid, text)
        data = text.encode("utf-8", "replace")
        if len(data) <= 50:
            self._tx.send(self._tx.statustext_encode(severity, data))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [data[i:i + 50] for i in range(0, len(data), 50)]
        if len(chunks[-1]) == 50:
            chunks.append(b"")  # a full last chunk carries no terminator: an empty one ends the text
        for seq, chunk in enumerate(chunks):
            self._tx.send(self._tx.statustext_encode(severity, chunk, self._statustext_id, seq))

    # -- receiving ----------------------------------------------------------------------------------------------

    def _handle_datagram(self, data: bytes, addr: tuple[str, int]) -> None:
        self.counters.datagrams += 1
        rx = self._rx
        rx.buf = bytearray()  # each datagram stands alone: garbage in one cannot swallow the next
        rx.buf_index = 0
        rx.expected_length = mavlink.HEADER_LEN_V1 + 2
        try:
            messages = rx.parse_buffer(data) or []
            while rx.buf_len() > 0 and len(messages) < 1000:  # the first call may have stopped at a bad prefix
                more = rx.parse_char(b"")
                if more is None:
                    break
                messages.append(more)
        except Exception as exc:  # a parser failure on hostile bytes must not end the vehicle
            log.debug("parser error: %s", exc)
            self.counters.corrupt_frames += 1
            return
        if rx.buf_len() > 0:
            self.counters.corrupt_frames += 1  # a truncated frame at the end of the datagram
        now_ts = self._signing_now()
        for msg in messages:
            kind = msg.get_type()
            if kind == "BAD_DATA":
                self.counters.corrupt_frames += 1
                continue
            if kind.startswith("UNKNOWN"):
                self.counters.unknown_messages += 1
                continue
            frame_bytes = getattr(msg, "_msgbuf", b"")
            if frame_bytes[:1] == b"\xfe":
                self.counters.mavlink1_frames += 1
                continue
            self.counters.frames += 1
            if self.gate.check(msg, now_ts) is not Verdict.ACCEPTED:
                self.counters.refused_unauthenticated += 1
                continue
            self._catch_up_signing_time()
            self._learn_peer(addr)
            self._dispatch(msg, kind)

    def _dispatch(self, msg, kind: str) -> None:
        handler = self._handlers.get(kind)
        mission_handler = self.mission.handlers.get(kind)
        if handler is None and mission_handler is None:
            return
        target_system = getattr(msg, "target_system", None)
        if target_system not in (None, 0, self.sysid):
            self.counters.not_for_us += 1
            return
        target_component = getattr(msg, "target_component", None)
        if target_component not in (None, 0, self.compid) and kind != "HEARTBEAT":
            self.counters.not_for_us += 1
            return
        try:
            if handler is not None:
                handler(msg)
            else:
                mission_handler(msg, self.clock.now_s())
        except Exception:
            self.counters.handler_errors += 1
            log.exception("%s %d: error handling %s", self.name, self.sysid, kind)
            if kind in ("COMMAND_LONG", "COMMAND_INT"):
                self._ack(msg.command, FAILED, (msg.get_srcSystem(), msg.get_srcComponent()))

    def _learn_peer(self, addr: tuple[str, int]) -> None:
        new = addr not in self._peers
        if new and len(self._peers) >= MAX_PEERS:
            oldest = min(self._peers, key=self._peers.get)
            del self._peers[oldest]
        self._peers[addr] = self.clock.now_s()
        if new:
            self._destination_list = self._destinations()
            self._announce_signing()  # every newcomer learns whether its commands are authenticated

    def _announce_signing(self) -> None:
        if self.gate.enabled:
            self._tx.send(self._tx.statustext_encode(6, b"MAVLink 2 signing on: unsigned commands refused"))
        else:
            self._tx.send(self._tx.statustext_encode(4, b"UNSIGNED link: commands are not authenticated"))

    # -- sending ------------------------------------------------------------------------------------------------

    def _destinations(self) -> list[tuple[str, int]]:
        """The ground station, then every peer (in the order they came), each once."""
        out = [] if self._gcs is None else [self._gcs]
        out.extend(addr for addr in self._peers if addr != self._gcs)
        return out

    def _catch_up_signing_time(self) -> None:
        # pymavlink stamps outgoing frames from tx.signing.timestamp (+1 per frame); keep it at our time
        if self.gate.enabled:
            self._tx.signing.timestamp = max(self._tx.signing.timestamp, self._signing_now())

    def _signing_now(self) -> int:
        return max(signing_timestamp(self.clock), self.gate.highest_timestamp)

    def _send_bytes(self, data: bytes) -> None:
        sendto = self.sock.sendto
        for addr in self._destination_list:  # kept in step with _peers by _learn_peer
            try:
                sendto(data, addr)
            except OSError as exc:  # a full buffer or an unreachable peer costs a frame, not the vehicle
                log.debug("sendto %s: %s", addr, exc)

    def _context(self) -> telemetry.TelemetryContext:
        ap = self.autopilot
        state = ap.state
        if not state.healthy:
            system_status = telemetry.MAV_STATE_EMERGENCY
        elif ap.failsafe_active:
            system_status = telemetry.MAV_STATE_CRITICAL
        elif state.armed:
            system_status = telemetry.MAV_STATE_ACTIVE
        else:
            system_status = telemetry.MAV_STATE_STANDBY
        total = len(ap.mission_items)
        if total == 0:
            mission_state = mavlink.MISSION_STATE_NO_MISSION
        elif ap.mission_complete:
            mission_state = mavlink.MISSION_STATE_COMPLETE
        elif ap.mode is FlightMode.MISSION:
            mission_state = mavlink.MISSION_STATE_ACTIVE
        elif ap.runner is not None and (ap.runner.current > 0 or ap.latched):
            mission_state = mavlink.MISSION_STATE_PAUSED
        else:
            mission_state = mavlink.MISSION_STATE_NOT_STARTED
        flavour = self.flavour
        return telemetry.TelemetryContext(
            time_boot_ms=max(0, round((self.clock.now_s() - self._boot_s) * 1000)),
            state=state, frame=self.frame, mode=ap.mode, autopilot=flavour.autopilot,
            custom_mode=flavour.shown_as[ap.mode], standard_mode=flavour.shown_standard_mode(ap.mode),
            system_status=system_status,
            mission_seq=ap.mission_seq(), mission_total=total, mission_state=mission_state,
            comm_errors=self.counters.corrupt_frames,
        )

    def _report_mode_change(self) -> None:
        """CURRENT_MODE at once when the mode a ground station sees changes (the standard-modes protocol)."""
        shown = self.flavour.shown_as[self.autopilot.mode]
        if shown != self._shown_mode:
            self._shown_mode = shown
            self._send_now(telemetry.CURRENT_MODE)

    def _send_available_modes(self, index: int) -> bool:
        """AVAILABLE_MODES for mode ``index`` (1-based), or every mode for 0; False if there is no such mode."""
        entries = self.flavour.entries
        if not 0 <= index <= len(entries):
            return False
        for number, entry in enumerate(entries, start=1):
            if index in (0, number):
                properties = 0 if entry.user_selectable else PROPERTY_NOT_USER_SELECTABLE
                self._tx.send(self._tx.available_modes_encode(len(entries), number, entry.standard_mode,
                                                              entry.custom_mode, properties,
                                                              entry.name.encode("ascii")))
        return True

    def _send_now(self, msg_id: int) -> Outcome:
        if msg_id == telemetry.AUTOPILOT_VERSION:
            uid = self.sysid
            self._tx.send(self._tx.autopilot_version_encode(
                CAPABILITIES, (0 << 24) | (1 << 16) | (0 << 8) | mavlink.FIRMWARE_VERSION_TYPE_DEV, 0, 0, 0,
                [0] * 8, [0] * 8, [0] * 8, 0, 0, uid))
            return Outcome(ACCEPTED)
        self._send_telemetry(msg_id, self._context())
        return Outcome(ACCEPTED)

    def _send_telemetry(self, msg_id: int, context: telemetry.TelemetryContext) -> None:
        self._telemetry_packers[msg_id].send(self._tx, telemetry.FIELDS[msg_id](context))

    def _send_message_interval(self, msg_id: int) -> None:
        self._tx.send(self._tx.message_interval_encode(msg_id, self.streams.interval_us(msg_id)))

    def _ack(self, command: int, result: int, src: tuple[int, int]) -> None:
        self._tx.send(self._tx.command_ack_encode(command, result, 0, 0, src[0], src[1]))

    # -- handlers: link and parameters --------------------------------------------------------------------------

    def _on_heartbeat(self, msg) -> None:
        if msg.type in CONTROLLER_TYPES and (msg.get_srcSystem(), msg.get_srcComponent()) != (self.sysid, self.compid):
            self.autopilot.link_heartbeat(self.clock.now_s())

    def _param_value(self, name: str) -> None:
        spec = self.params.spec(name)
        self._tx.send(self._tx.param_value_encode(name.encode("ascii"), self.params[name], int(spec.type),
                                                  len(self.params), self.params.index(name)))

    def _on_param_request_list(self, msg) -> None:
        for name in self.params.names():
            self._param_value(name)

    def _on_param_request_read(self, msg) -> None:
        try:
            name = self.params.name_at(msg.param_index) if msg.param_index >= 0 else self.params.spec(_param_id(msg)).name
        except ParamError as exc:
            self.statustext(4, f"Param read: {exc}")
            return
        self._param_value(name)

    def _on_param_set(self, msg) -> None:
        name = _param_id(msg)
        try:
            self.params.set(name, float(msg.param_value), msg.param_type)
        except ParamError as exc:
            self.statustext(4, f"Param refused: {exc}")
            if name in self.params.names():
                self._param_value(name)  # the unchanged value, so the ground station shows the truth
            return
        self._param_value(name)

    # -- handlers: commands -----------------------------------------------------------------------------------

    def _on_command_long(self, msg) -> None:
        self._run_command(CommandRequest(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4),
                                   msg.param5, msg.param6, msg.param7, None,
                                   (msg.get_srcSystem(), msg.get_srcComponent())))

    def _on_command_int(self, msg) -> None:
        # COMMAND_INT's integer x/y of INT32_MAX means "not set" (common.xml, COMMAND_INT), as NaN does in a float
        # parameter: handed on as NaN, so each command reads both the same way (DO_REPOSITION then stays put)
        x = math.nan if msg.x == INT32_MAX else msg.x / 1e7
        y = math.nan if msg.y == INT32_MAX else msg.y / 1e7
        self._run_command(CommandRequest(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4),
                                   x, y, msg.z, msg.frame, (msg.get_srcSystem(), msg.get_srcComponent())))

    def _run_command(self, cmd: CommandRequest) -> None:
        self.counters.commands[cmd.command] = self.counters.commands.get(cmd.command, 0) + 1
        outcome, then_send = self.command_handlers.handle(cmd)
        self._ack(cmd.command, outcome.result, cmd.src)
        if outcome.reason:
            self.statustext(4 if outcome.result != ACCEPTED else 6, outcome.reason)
        for notice in self.autopilot.take_notices():
            self.statustext(notice.severity, notice.text)
        if then_send is not None:
            self._send_now(then_send)
        self._report_mode_change()

    # -- handlers: modes, mission current, guided setpoints -------------------------------------------------------

    def _on_set_mode(self, msg) -> None:
        # SET_MODE carries custom_mode packed as in HEARTBEAT; DO_SET_MODE has PX4's main and sub mode apart
        custom = msg.custom_mode
        main, sub = (custom >> 16 & 0xFF, custom >> 24 & 0xFF) if self.flavour.autopilot == AUTOPILOT_PX4 else (custom, 0)
        cmd = CommandRequest(mavlink.MAV_CMD_DO_SET_MODE, (msg.base_mode, main, sub, 0.0), 0.0, 0.0, 0.0, None,
                             (msg.get_srcSystem(), msg.get_srcComponent()))
        self._run_command(cmd)

    def _on_mission_set_current(self, msg) -> None:
        outcome = self.autopilot.set_mission_current(msg.seq)
        if outcome.reason:
            self.statustext(4, outcome.reason)
        self._send_now(telemetry.MISSION_CURRENT)

    def _on_position_target_local(self, msg) -> None:
        if msg.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:
            self._complain_setpoint(f"Setpoint frame {msg.coordinate_frame} unsupported (LOCAL_NED only)")
            return
        if msg.type_mask & POSITION_IGNORE_MASK:
            self._complain_setpoint("Setpoint ignored: only position targets are supported")
            return
        self._follow_setpoint(msg.x, msg.y, -msg.z)

    def _on_position_target_global(self, msg) -> None:
        if msg.type_mask & POSITION_IGNORE_MASK:
            self._complain_setpoint("Setpoint ignored: only position targets are supported")
            return
        alt_m = self.command_handlers.altitude_above_home(msg.alt, msg.coordinate_frame)
        if alt_m is None:
            self._complain_setpoint(f"Setpoint frame {msg.coordinate_frame} unsupported")
            return
        north_m, east_m, _ = self.frame.to_local(msg.lat_int / 1e7, msg.lon_int / 1e7, self.frame.home.alt_m)
        self._follow_setpoint(north_m, east_m, alt_m)

    def _follow_setpoint(self, north_m: float, east_m: float, alt_m: float) -> None:
        outcome = self.autopilot.guided_setpoint(north_m, east_m, alt_m)
        if outcome.result == ACCEPTED:
            self._setpoint_complaint = None
        else:
            self._complain_setpoint(outcome.reason)

    def _complain_setpoint(self, reason: str) -> None:
        # Setpoints stream at 10+ Hz: say why they are ignored once, not at the stream's rate.
        if reason != self._setpoint_complaint:
            self._setpoint_complaint = reason
            self.statustext(4, reason)


def _param_id(msg) -> str:
    value = msg.param_id
    if isinstance(value, bytes):
        value = value.decode("ascii", "replace")
    return value.rstrip("\x00")


def run_endpoints(endpoints: list[MavlinkVehicleEndpoint], clock: Clock, dt_s: float = 0.02,
                  until_s: float | None = None, max_step_s: float = 0.1, should_stop=None) -> None:
    """Step several endpoints in one loop, paced by ``clock`` (a WallClock runs at its speed; a lockstep clock
    runs as fast as the machine can). When the loop falls behind a WallClock, each vehicle is stepped by the
    time that actually passed, in pieces of at most ``max_step_s``. ``should_stop()`` ends the loop early."""
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    last_s = clock.now_s()
    next_s = last_s + dt_s
    warned = False
    while (until_s is None or last_s < until_s) and not (should_stop is not None and should_stop()):
        clock.sleep_until(next_s)
        now_s = clock.now_s()
        elapsed_s = now_s - last_s
        last_s = now_s
        next_s = max(next_s + dt_s, now_s)
        if not warned and elapsed_s > 1.0 + 10 * dt_s:
            warned = True
            log.warning("the simulation fell %.1f s of mission time behind the clock: the machine cannot keep up "
                        "with this speed for %d vehicle(s)", elapsed_s, len(endpoints))
        while elapsed_s > 1e-12:
            piece_s = min(elapsed_s, max_step_s)
            elapsed_s -= piece_s
            for endpoint in endpoints:
                endpoint.step(piece_s)
