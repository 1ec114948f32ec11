"""Test harness: a pymavlink ground station on loopback UDP flying one endpoint in lockstep time.

The vehicle endpoint binds port 0 (so parallel runs never collide) and learns the ground station as a peer
from its first frame. Every wait is bounded in *simulated* seconds; nothing here reads the wall clock. Both
sockets deliver synchronously (``loopback_delivery``): what one side sent before a step, the other reads in it,
however busy the machine.
"""

from __future__ import annotations

import math
import os

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from hrt.clock import LockstepClock  # noqa: E402
from loopback_delivery import deliver_synchronously  # noqa: E402
from vehicles.uav.geo import GeoPoint  # noqa: E402
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint  # noqa: E402

HOME = GeoPoint(47.397742, 8.545594, 488.0)
# metres per degree at HOME, worked out here from the WGS-84 radii (not taken from the code under test)
_A, _E2 = 6378137.0, 6.69437999014e-3
_LAT = math.radians(HOME.lat_deg)
M_PER_DEG_LAT = math.radians(1) * (_A * (1 - _E2) / (1 - _E2 * math.sin(_LAT) ** 2) ** 1.5 + HOME.alt_m)
M_PER_DEG_LON = math.radians(1) * (_A / math.sqrt(1 - _E2 * math.sin(_LAT) ** 2) + HOME.alt_m) * math.cos(_LAT)


def local_to_latlon(north_m: float, east_m: float) -> tuple[float, float]:
    return HOME.lat_deg + north_m / M_PER_DEG_LAT, HOME.lon_deg + east_m / M_PER_DEG_LON


def latlon_to_local(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    return (lat_deg - HOME.lat_deg) * M_PER_DEG_LAT, (lon_deg - HOME.lon_deg) * M_PER_DEG_LON


class GroundStation:
    """Drives ``endpoint`` with a shared LockstepClock and plays a GCS over a mavutil connection."""

    def __init__(self, vehicle, *, params=None, signing_key=None, gcs_key=None, sysid=1, dt_s=0.05, flavour="px4",
                 dialect="common"):
        self.clock = LockstepClock()
        self.endpoint = MavlinkVehicleEndpoint(vehicle, self.clock, sysid=sysid, listen=("127.0.0.1", 0), gcs=None,
                                               home=HOME, params=params, signing_key=signing_key, flavour=flavour)
        port = self.endpoint.local_address[1]
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190,
                                               dialect=dialect)
        deliver_synchronously(self.endpoint, self.conn)  # a frame sent before a step is read in that step
        if gcs_key is not None:
            self.conn.setup_signing(gcs_key, sign_outgoing=True)
        self.sysid = sysid
        self.dt_s = dt_s
        self.heartbeats = True
        self._next_heartbeat_s = 0.0
        self.last_heartbeat_s = 0.0
        self.received: list = []  # every message the vehicle sent us, in order
        self.send_heartbeat()

    def close(self) -> None:
        self.conn.close()
        self.endpoint.close()

    @property
    def mav(self):
        return self.conn.mav

    @property
    def state(self):
        return self.endpoint.autopilot.state

    def send_heartbeat(self) -> None:
        self.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def tick(self) -> list:
        now = self.clock.now_s()
        if self.heartbeats and now >= self._next_heartbeat_s:
            self.send_heartbeat()
            self.last_heartbeat_s = now
            self._next_heartbeat_s = now + 1.0
        self.clock.advance(self.dt_s)
        self.endpoint.step(self.dt_s)
        new = []
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            msg._sim_time_s = self.clock.now_s()
            new.append(msg)
        self.received.extend(new)
        return new

    def fly(self, seconds: float) -> None:
        for _ in range(round(seconds / self.dt_s)):
            self.tick()

    def wait_for(self, predicate, timeout_s: float, since: int | None = None):
        """Step until a received message satisfies ``predicate``; the message, or None after ``timeout_s``.
        With ``since``, messages already received from that index on count too."""
        if since is not None:
            for msg in self.received[since:]:
                if predicate(msg):
                    return msg
        deadline = self.clock.now_s() + timeout_s
        while self.clock.now_s() < deadline:
            for msg in self.tick():
                if predicate(msg):
                    return msg
        return None

    def wait_state(self, predicate, timeout_s: float) -> bool:
        deadline = self.clock.now_s() + timeout_s
        while self.clock.now_s() < deadline:
            self.tick()
            if predicate(self.state):
                return True
        return False

    def wait_type(self, kind: str, timeout_s: float = 2.0, since: int | None = None, **fields):
        return self.wait_for(lambda m: m.get_type() == kind and all(getattr(m, k) == v for k, v in fields.items()),
                             timeout_s, since)

    def mark(self) -> int:
        return len(self.received)

    def command(self, command: int, *params: float, timeout_s: float = 2.0) -> int | None:
        """COMMAND_LONG; returns the ACK's MAV_RESULT (None if no ACK came)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(self.sysid, 1, command, 0, *p)
        ack = self.wait_type("COMMAND_ACK", timeout_s, command=command)
        return None if ack is None else ack.result

    def command_int(self, command: int, frame: int, params4=(0.0, 0.0, 0.0, 0.0), x=0, y=0, z=0.0,
                    timeout_s: float = 2.0) -> int | None:
        self.mav.command_int_send(self.sysid, 1, frame, command, 0, 0, *params4, x, y, z)
        ack = self.wait_type("COMMAND_ACK", timeout_s, command=command)
        return None if ack is None else ack.result

    def texts(self) -> list[str]:
        """STATUSTEXTs as a ground station shows them: chunks of one id (id != 0) joined."""
        texts: list[str] = []
        chunked: dict[int, int] = {}  # statustext id -> index in texts
        for m in self.received:
            if m.get_type() != "STATUSTEXT":
                continue
            if m.id and m.id in chunked and m.chunk_seq > 0:
                texts[chunked[m.id]] += m.text
                continue
            if m.id:
                chunked[m.id] = len(texts)
            texts.append(m.text)
        return texts

    def upload_mission(self, items: list[tuple[int, int, float, float, float]], timeout_s: float = 5.0):
        """items: (frame, command, lat_deg, lon_deg, z). Returns the final MISSION_ACK (or None)."""
        L = mavutil.mavlink
        self.mav.mission_count_send(self.sysid, 1, len(items), L.MAV_MISSION_TYPE_MISSION)
        deadline = self.clock.now_s() + timeout_s
        while self.clock.now_s() < deadline:
            for msg in self.tick():
                if msg.get_type() == "MISSION_REQUEST_INT":
                    frame, command, lat, lon, z = items[msg.seq]
                    self.mav.mission_item_int_send(self.sysid, 1, msg.seq, frame, command, int(msg.seq == 0), 1,
                                                   0, 0, 0, float("nan"), round(lat * 1e7), round(lon * 1e7), z,
                                                   L.MAV_MISSION_TYPE_MISSION)
                elif msg.get_type() == "MISSION_ACK":
                    return msg
        return None
