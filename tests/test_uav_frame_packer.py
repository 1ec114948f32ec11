"""The fast telemetry packer (vehicles.uav.frame_packer) against pymavlink's own ``pack``, byte for byte.

For every telemetry message of the endpoint, over many states (random but seeded, including zeros that MAVLink 2
trims off the payload's end, negative and saturated values, every flight mode, sequence numbers wrapping past
255), the frame from FramePacker must equal ``MAVLink.<msg>_encode(...).pack(mav)``, parse back with pymavlink
to the same fields, and leave the link (seq, counters) as ``MAVLink.send`` would. A signing link falls back to
pymavlink, so signed frames stay pymavlink's. A burst sent as one datagram is exactly the frames back to back.
"""

from __future__ import annotations

import math
import random

import pytest
from pymavlink.dialects.v20 import development as mavlink  # the endpoint's dialect: common + standard modes

from vehicles.uav import telemetry
from vehicles.uav.flight_mode import FlightMode
from vehicles.uav.frame_packer import FramePacker, packers_for, send_frames
from vehicles.uav.geo import GeoPoint, LocalFrame
from vehicles.uav.vehicle_api import GuidanceMode, VehicleState


class Sink:
    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.frames.append(bytes(data))


def random_context(rng: random.Random) -> telemetry.TelemetryContext:
    def f(scale: float) -> float:
        return rng.choice([0.0, 0.0, rng.uniform(-scale, scale), -scale * 10, scale * 10])

    state = VehicleState(
        rng.uniform(0, 1e4), f(500), f(500), f(100), f(15), f(15), f(5), f(1), f(1), rng.uniform(-math.pi, math.pi),
        f(1), f(1), f(1), rng.random() < 0.5, rng.random() < 0.5, rng.choice(list(GuidanceMode)),
        rng.choice([0.0, rng.uniform(12, 17), 70.0]), rng.choice([0.0, rng.uniform(0, 40), -5.0, 500.0]),
        rng.choice([0.0, rng.random(), 1.0]), rng.choice([0.0, rng.uniform(0, 3e5)]), rng.random() < 0.8,
    )
    return telemetry.TelemetryContext(
        time_boot_ms=rng.choice([0, rng.randrange(2**32 // 1000)]), state=state,
        frame=LocalFrame(GeoPoint(rng.uniform(-60, 60), rng.uniform(-179, 179), rng.uniform(-10, 3000))),
        mode=rng.choice(list(FlightMode)), autopilot=rng.choice([0, 3, 12]),
        custom_mode=rng.choice([0, 4, rng.randrange(2**32)]), standard_mode=rng.randrange(9), system_status=rng.randrange(9), mission_seq=rng.randrange(100),
        mission_total=rng.randrange(100), mission_state=rng.randrange(6), comm_errors=rng.choice([0, 70000, 12]),
    )


@pytest.mark.parametrize("msg_id", sorted(telemetry.FIELDS), ids=lambda i: mavlink.mavlink_map[i].msgname)
def test_every_telemetry_frame_is_pymavlinks_own_byte_for_byte(msg_id):
    rng = random.Random(msg_id)
    packer = FramePacker(mavlink.mavlink_map[msg_id])
    fast_sink, slow_sink = Sink(), Sink()
    fast = mavlink.MAVLink(fast_sink, srcSystem=7, srcComponent=1)
    slow = mavlink.MAVLink(slow_sink, srcSystem=7, srcComponent=1)
    parser = mavlink.MAVLink(None)
    for _ in range(300):  # more than 256 frames: the sequence number wraps
        ctx = random_context(rng)
        packer.send(fast, telemetry.fields(msg_id, ctx))
        slow.send(telemetry.build(slow, msg_id, ctx))
        assert fast_sink.frames[-1] == slow_sink.frames[-1]
        decoded = parser.parse_buffer(fast_sink.frames[-1])
        assert len(decoded) == 1 and decoded[0].get_msgId() == msg_id
    assert (fast.seq, fast.total_packets_sent, fast.total_bytes_sent) == (
        slow.seq, slow.total_packets_sent, slow.total_bytes_sent)
    assert fast.seq == 300 % 256


@pytest.mark.parametrize("msg_id", sorted(telemetry.FIELDS), ids=lambda i: mavlink.mavlink_map[i].msgname)
def test_trailing_zero_bytes_are_cut_as_mavlink_2_wants(msg_id):
    cls = mavlink.mavlink_map[msg_id]
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    zeros = tuple([0] * lengths[name] if lengths[name] else 0 for name in cls.fieldnames)
    frame = FramePacker(cls).frame(0, 1, 1, zeros)
    assert frame[1] == 1 and len(frame) == 10 + 1 + 2  # header, one payload byte kept, CRC
    assert frame == bytes(cls(*zeros).pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1)))


def test_a_signing_link_gets_pymavlinks_signed_frames():
    key = bytes(range(32))
    sinks = Sink(), Sink()
    links = [mavlink.MAVLink(sink, srcSystem=1, srcComponent=1) for sink in sinks]
    for link in links:
        link.signing.secret_key, link.signing.sign_outgoing, link.signing.timestamp = key, True, 1000
    ctx = random_context(random.Random(1))
    packers = packers_for(mavlink, [telemetry.ATTITUDE])
    packers[telemetry.ATTITUDE].send(links[0], telemetry.fields(telemetry.ATTITUDE, ctx))
    links[1].send(telemetry.build(links[1], telemetry.ATTITUDE, ctx))
    assert sinks[0].frames == sinks[1].frames
    assert sinks[0].frames[0][2] & mavlink.MAVLINK_IFLAG_SIGNED
    checker = mavlink.MAVLink(None)
    checker.signing.secret_key = key
    assert checker.parse_buffer(sinks[0].frames[0])[0]._signed


def test_a_message_with_text_fields_is_refused():
    with pytest.raises(ValueError):
        FramePacker(mavlink.MAVLink_statustext_message)


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_a_burst_in_one_datagram_is_the_same_frames_back_to_back(signed):
    ctx = random_context(random.Random(5))
    ids = sorted(telemetry.FIELDS)
    packers = packers_for(mavlink, ids)
    burst_sink, each_sink = Sink(), Sink()
    links = [mavlink.MAVLink(sink, srcSystem=3, srcComponent=1) for sink in (burst_sink, each_sink)]
    if signed:
        for link in links:
            link.signing.secret_key, link.signing.sign_outgoing, link.signing.timestamp = bytes(32), True, 77
    send_frames(links[0], [(packers[i], telemetry.fields(i, ctx)) for i in ids], one_datagram=True)
    for i in ids:
        links[1].send(telemetry.build(links[1], i, ctx))
    assert len(burst_sink.frames) == 1 and len(each_sink.frames) == len(ids)
    assert burst_sink.frames[0] == b"".join(each_sink.frames)
    assert (links[0].seq, links[0].total_packets_sent) == (links[1].seq, links[1].total_packets_sent)
    parser = mavlink.MAVLink(None)
    if signed:
        parser.signing.secret_key = bytes(32)
    assert [m.get_msgId() for m in parser.parse_buffer(burst_sink.frames[0])] == ids
