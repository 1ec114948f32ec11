"""MAVLink 2 signing and hostile bytes at the endpoint's UDP port.

With a key configured: thousands each of generated unsigned, wrong-key and replayed commands, and not one is
acted on (no ACK, no state change, every one counted by cause); a ground station with the right key flies.
Garbage, corrupted, truncated and MAVLink 1 frames never crash the endpoint and are counted.
"""

from __future__ import annotations

import os
import random
import socket

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from hrt.clock import LockstepClock  # noqa: E402
from loopback_delivery import deliver_synchronously, wrap  # noqa: E402
from uav_harness import GroundStation  # noqa: E402
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint  # noqa: E402
from vehicles.uav.point_mass import PointMassVehicle  # noqa: E402

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(101, 133))
N = 2000
BATCH = 100  # datagrams sent between two polls: stays well inside the socket's receive buffer


class Sender:
    """A raw MAVLink 2 encoder on its own UDP socket (the attacker, or a well-behaved GCS)."""

    def __init__(self, port: int, key: bytes | None = None, link_id: int = 0, timestamp: int = 1) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = timestamp
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.sock = wrap(self.sock)  # each frame has landed when sendto returns: counters are exact after a step
        self.dest = ("127.0.0.1", port)
        self.inbox: list[bytes] = []

    def frame(self, msg) -> bytes:
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return bytes(data)

    def command_frame(self, i: int) -> bytes:
        # arm, takeoff, set mode, reposition... varied, all of which would change something if accepted
        commands = (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_DO_SET_MODE,
                    mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL)
        command = commands[i % len(commands)]
        return self.frame(self.mav.command_long_encode(1, 1, command, 0, 1, i % 7, 0, 0, 0, 0, 500.0 + i % 50))

    def collect(self) -> None:
        while True:
            try:
                self.inbox.append(self.sock.recv(65535))
            except BlockingIOError:
                return

    def replies(self) -> list[bytes]:
        self.collect()
        out, self.inbox = self.inbox, []
        return out

    def close(self) -> None:
        self.sock.close()


def blast(endpoint: MavlinkVehicleEndpoint, clock: LockstepClock, sender: Sender, frames: list[bytes]) -> None:
    for start in range(0, len(frames), BATCH):
        for data in frames[start:start + BATCH]:
            sender.sock.sendto(data, sender.dest)
        clock.advance(0.01)
        endpoint.step(0.01)
        sender.collect()


def acks_in(sender: Sender) -> int:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    count = 0
    for data in sender.replies():
        for msg in parser.parse_buffer(data) or []:
            count += msg.get_type() == "COMMAND_ACK"
    return count


@pytest.fixture
def signed_vehicle():
    clock = LockstepClock()
    endpoint = MavlinkVehicleEndpoint(PointMassVehicle(), clock, listen=("127.0.0.1", 0), gcs=None, signing_key=KEY)
    deliver_synchronously(endpoint)
    yield endpoint, clock
    endpoint.close()


def test_unsigned_wrong_key_and_replayed_commands_are_all_refused(signed_vehicle):
    endpoint, clock = signed_vehicle
    port = endpoint.local_address[1]

    unsigned = Sender(port)
    blast(endpoint, clock, unsigned, [unsigned.command_frame(i) for i in range(N)])
    assert endpoint.gate.counters.unsigned == N

    wrong = Sender(port, key=OTHER_KEY, timestamp=int(clock.now_s() * 100_000) + 1)
    blast(endpoint, clock, wrong, [wrong.command_frame(i) for i in range(N)])
    assert endpoint.gate.counters.bad_signature == N

    # genuine signed commands: accepted once each (we see their ACKs)...
    genuine = Sender(port, key=KEY, link_id=3, timestamp=int(clock.now_s() * 100_000) + 1)
    recorded = [genuine.frame(genuine.mav.command_long_encode(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                                              mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, i))
                for i in range(N)]
    blast(endpoint, clock, genuine, recorded)
    assert endpoint.gate.counters.accepted == N
    assert acks_in(genuine) == N
    # ...and replayed, from the genuine sender's own socket and from another one, never again
    blast(endpoint, clock, genuine, recorded)
    attacker = Sender(port)
    blast(endpoint, clock, attacker, list(reversed(recorded)))
    assert endpoint.gate.counters.replayed == 2 * N
    assert acks_in(genuine) == 0 and acks_in(attacker) == 0 and acks_in(unsigned) == 0 and acks_in(wrong) == 0

    assert endpoint.gate.counters.accepted == N  # nothing but the genuine first copies
    assert endpoint.counters.commands == {mavlink.MAV_CMD_REQUEST_MESSAGE: N}
    state = endpoint.autopilot.state
    assert not state.armed and state.landed
    for sender in (unsigned, wrong, genuine, attacker):
        sender.close()


def test_a_forged_future_timestamp_does_not_lock_out_the_genuine_sender(signed_vehicle):
    endpoint, clock = signed_vehicle
    port = endpoint.local_address[1]
    genuine = Sender(port, key=KEY, link_id=0, timestamp=1000)
    forger = Sender(port, key=OTHER_KEY, link_id=0, timestamp=2**47)  # same stream id, far future, wrong key
    blast(endpoint, clock, forger, [forger.command_frame(0)])
    blast(endpoint, clock, genuine, [genuine.frame(genuine.mav.command_long_encode(
        1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))])
    assert endpoint.autopilot.state.armed


def test_a_new_stream_older_than_a_minute_is_refused(signed_vehicle):
    endpoint, clock = signed_vehicle
    clock.advance(300.0)
    stale = Sender(endpoint.local_address[1], key=KEY, timestamp=100 * 100_000)  # 200 s behind the vehicle
    blast(endpoint, clock, stale, [stale.command_frame(0)])
    assert endpoint.gate.counters.replayed == 1 and endpoint.gate.counters.accepted == 0


def test_a_ground_station_with_the_key_flies_and_the_vehicle_signs_its_frames():
    g = GroundStation(PointMassVehicle(), signing_key=KEY, gcs_key=KEY)
    try:
        assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
        hb = g.wait_type("HEARTBEAT", 2.0)
        assert hb._signed  # verified by pymavlink with the same key
        assert any("signing on" in t for t in g.texts())
    finally:
        g.close()


def test_without_a_key_the_vehicle_says_it_is_unsigned(caplog):
    caplog.set_level("WARNING", logger="vehicles.uav.mavlink_endpoint")
    g = GroundStation(PointMassVehicle())
    try:
        g.fly(0.2)
        assert any("UNSIGNED" in t for t in g.texts())
        assert any("unsigned" in r.getMessage() and r.levelname == "WARNING" for r in caplog.records)
    finally:
        g.close()


def test_garbage_and_corrupted_frames_never_crash_and_are_counted(signed_vehicle):
    endpoint, clock = signed_vehicle
    port = endpoint.local_address[1]
    rng = random.Random(20261212)
    sender = Sender(port, key=KEY, timestamp=1)

    garbage = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))) for _ in range(N)]
    before = endpoint.counters.corrupt_frames
    blast(endpoint, clock, sender, garbage)
    assert endpoint.counters.corrupt_frames - before >= N

    good = sender.command_frame(0)
    corrupted = []
    for i in range(N):
        frame = bytearray(sender.command_frame(i))
        position = rng.randrange(10, len(frame) - 15)  # a payload byte, before CRC and signature
        frame[position] ^= 1 << rng.randrange(8)
        corrupted.append(bytes(frame))
    before = endpoint.counters.corrupt_frames
    blast(endpoint, clock, sender, corrupted)
    assert endpoint.counters.corrupt_frames - before == N

    truncated = [sender.command_frame(i)[: rng.randrange(1, 40)] for i in range(N)]
    before = endpoint.counters.corrupt_frames
    blast(endpoint, clock, sender, truncated)
    assert endpoint.counters.corrupt_frames - before >= N

    # a forged header in front of a valid frame in one datagram: the rest of the datagram is lost, not the next one
    tricky = [b"\xfd\xff\x00\x00" + sender.command_frame(i) for i in range(BATCH)]
    before, accepted = endpoint.counters.corrupt_frames, endpoint.gate.counters.accepted
    blast(endpoint, clock, sender, tricky)
    assert endpoint.counters.corrupt_frames - before >= BATCH  # each datagram's forged header counted
    assert endpoint.gate.counters.accepted == accepted  # and the frame it swallowed was not obeyed

    v1 = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    mavlink1 = [bytes(v1.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(v1, force_mavlink1=True))
                for _ in range(BATCH)]
    blast(endpoint, clock, sender, mavlink1)
    assert endpoint.counters.mavlink1_frames == BATCH

    assert endpoint.counters.handler_errors == 0
    assert not endpoint.autopilot.state.armed
    sender.replies()
    # still alive and obeying a genuine command
    arm = sender.frame(sender.mav.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    blast(endpoint, clock, sender, [arm])
    assert endpoint.autopilot.state.armed
    # the uncorrupted frame was valid (signature and all): corruption, not the generator, made the others bad
    checker = mavlink.MAVLink(None)
    checker.signing.secret_key = KEY
    assert [m.get_type() for m in checker.parse_buffer(good)] == ["COMMAND_LONG"]
