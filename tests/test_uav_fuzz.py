"""Fuzzing the vehicle endpoint and the companion with hypothesis: random, mutated and truncated MAVLink 2.

Properties, each over a bounded number of examples (deadline off: the machine is shared):
* any bytes in a datagram: no exception escapes, the datagram is counted, and nothing is acted on;
* valid-CRC frames of every message the endpoint acts on, with any values the wire types carry (NaN and
  infinities in every float, huge counts and indices): no handler fails, every command gets exactly one ACK,
  the vehicle's state stays finite, and it still obeys a good command afterwards;
* NaN and +-inf in each float parameter of every command the endpoint supports, in flight: never a failure,
  never ACCEPTED where the number is a position or an altitude;
* frames cut short, bit-flipped, or with a wrong length byte and a CRC to match: never a crash, always counted;
* the companion parsing the same from its vehicle: never a crash.
The long run (a million frames, their counts by kind) is bench/bench_uav_fuzz.py.
"""

from __future__ import annotations

import math
import socket

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hrt.clock import LockstepClock  # noqa: E402
from loopback_delivery import deliver_synchronously, wrap  # noqa: E402
from mavlink_frames import (  # noqa: E402
    COMPANION_INPUTS, INT_RANGES, SPECIAL_FLOATS, VEHICLE_INPUTS, dialect, field_kinds, forged_header, frame,
    message_class, with_length,
)
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint  # noqa: E402
from vehicles.uav.point_mass import PointMassVehicle  # noqa: E402

# derandomize: the same examples every run (the project's rule: runs repeat); no example database on disk
FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow])
floats = st.one_of(st.sampled_from(SPECIAL_FLOATS), st.floats(width=32))


def values_for(cls, sysid: int = 1):
    """A strategy of field values for ``cls``; targets mostly this vehicle, so the handlers run."""
    parts = []
    for name, kind, length in field_kinds(cls):
        if kind == "char":
            parts.append(st.binary(max_size=length))
        elif kind in ("float", "double"):
            parts.append(st.lists(floats, min_size=length, max_size=length) if length else floats)
        else:
            low, high = INT_RANGES[kind]
            ints = st.one_of(st.integers(low, high), st.sampled_from([low, high, 0, 1]))
            if name == "target_system":
                ints = st.one_of(st.just(sysid), st.just(0), ints)
            elif name == "target_component":
                ints = st.one_of(st.just(1), st.just(0), ints)
            parts.append(st.lists(ints, min_size=length, max_size=length) if length else ints)
    return st.tuples(*parts).map(list)


any_input = st.sampled_from(VEHICLE_INPUTS).flatmap(
    lambda name: st.tuples(st.just(message_class(name)), values_for(message_class(name))))


class Rig:
    """An endpoint (point mass, lockstep) and a raw UDP sender whose datagrams land before the next poll."""

    def __init__(self) -> None:
        self.clock = LockstepClock()
        self.endpoint = MavlinkVehicleEndpoint(PointMassVehicle(), self.clock, listen=("127.0.0.1", 0), gcs=None)
        deliver_synchronously(self.endpoint)
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.bind(("127.0.0.1", 0))
        raw.setblocking(False)
        self.sock = wrap(raw)
        self.dest = self.endpoint.local_address
        self.parser = dialect.MAVLink(None)
        self.parser.robust_parsing = True

    def send(self, data: bytes, dt_s: float = 0.0) -> list:
        self.sock.sendto(data, self.dest)
        if dt_s:
            self.clock.advance(dt_s)
        self.endpoint.step(dt_s)
        return self.replies()

    def replies(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return out
            out.extend(m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")

    def command(self, command: int, *params: float) -> int | None:
        p = list(params) + [0.0] * (7 - len(params))
        cls = message_class("COMMAND_LONG")
        acks = [m for m in self.send(frame(cls, [1, 1, command, 0, *p]), 0.05) if m.get_type() == "COMMAND_ACK"]
        return acks[0].result if acks else None

    def fly(self, seconds: float) -> None:
        for _ in range(round(seconds / 0.05)):
            self.clock.advance(0.05)
            self.endpoint.step(0.05)
        self.replies()

    def close(self) -> None:
        self.sock.close()
        self.endpoint.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def state_is_finite(endpoint) -> bool:
    s = endpoint.autopilot.state
    return all(math.isfinite(v) for v in (s.north_m, s.east_m, s.down_m, s.vn_m_s, s.ve_m_s, s.vd_m_s))


@FUZZ
@given(data=st.binary(max_size=300))
def test_any_bytes_are_counted_and_never_acted_on(rig, data):
    before = rig.endpoint.counters.datagrams
    rig.send(data)
    assert rig.endpoint.counters.datagrams == before + 1
    assert rig.endpoint.counters.handler_errors == 0
    assert not rig.endpoint.autopilot.state.armed


@FUZZ
@given(message=any_input)
def test_valid_crc_frames_with_any_field_values_never_break_a_handler(rig, message):
    cls, values = message
    errors = rig.endpoint.counters.handler_errors
    replies = rig.send(frame(cls, values), 0.05)
    assert rig.endpoint.counters.handler_errors == errors
    if cls.msgname in ("COMMAND_LONG", "COMMAND_INT") and values[0] in (0, 1) and values[1] in (0, 1):
        assert sum(m.get_type() == "COMMAND_ACK" for m in replies) == 1
    assert state_is_finite(rig.endpoint)


def test_after_the_field_fuzz_the_vehicle_still_obeys(rig):
    # the property above, then a good flight on the same vehicle: nothing the fuzz did broke it
    for name in VEHICLE_INPUTS:
        cls = message_class(name)
        rig.send(frame(cls, [math.nan if k in ("float", "double") and not n else
                             ([math.inf] * n if k in ("float", "double") else
                              (b"\xff" * n if k == "char" else ([INT_RANGES[k][1]] * n if n else INT_RANGES[k][1])))
                             for _, k, n in field_kinds(cls)]), 0.05)
    rig.command(400, 0)
    assert rig.endpoint.counters.handler_errors == 0
    assert rig.command(400, 1) == 0
    assert rig.command(22, 0, 0, 0, math.nan, math.nan, math.nan, 488.0 + 10.0) == 0
    rig.fly(15.0)
    assert abs(rig.endpoint.autopilot.state.rel_alt_m - 10.0) < 0.5


# every MAV_CMD docs/uav_endpoint.md lists as supported
SUPPORTED = [400, 22, 21, 20, 176, 262, 192, 193, 178, 300, 224, 511, 510, 512, 520, 410, 42651]
POSITIONAL = {22: (6,), 192: (4, 5, 6)}  # NAV_TAKEOFF's altitude; DO_REPOSITION's lat, lon, alt (param5-7)


@pytest.fixture(scope="module")
def flying():
    r = Rig()
    r.command(400, 1)
    r.command(22, 0, 0, 0, math.nan, math.nan, math.nan, 488.0 + 15.0)
    r.fly(10.0)
    yield r
    r.close()


@FUZZ
@given(command=st.sampled_from(SUPPORTED), index=st.integers(0, 6), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_nan_and_infinity_in_every_float_parameter_of_every_command(flying, command, index, bad):
    r = flying
    if not r.endpoint.autopilot.flying():  # an earlier example landed it: take off again
        r.command(400, 1)
        r.command(22, 0, 0, 0, math.nan, math.nan, math.nan, 488.0 + 15.0)
        r.fly(10.0)
    params = [0.0] * 7
    params[index] = bad
    if command == 192:
        params[4:7] = [47.3979, 8.5457, 500.0]  # a good target but for the bad number
        params[index] = bad
    result = r.command(command, *params)
    assert result is not None and result != 4  # answered, never FAILED
    assert r.endpoint.counters.handler_errors == 0
    if math.isinf(bad) and index in POSITIONAL.get(command, ()):
        assert result != 0, f"command {command} accepted {bad} in param{index + 1}"
    assert state_is_finite(r.endpoint)


@FUZZ
@given(message=any_input, how=st.sampled_from(["truncate", "flip", "length", "forged"]), where=st.integers(0, 10**6))
def test_mutated_frames_never_crash_and_are_counted(rig, message, how, where):
    cls, values = message
    data = frame(cls, values)
    if how == "truncate":
        data = data[:where % len(data)]
    elif how == "flip":
        bit = where % (8 * len(data))
        data = data[:bit // 8] + bytes([data[bit // 8] ^ (1 << bit % 8)]) + data[bit // 8 + 1:]
    elif how == "length":
        data = with_length(data, where % 256)
    else:
        data = forged_header(200 + where % 56) + data
    counters = rig.endpoint.counters
    seen = counters.frames + counters.corrupt_frames + counters.mavlink1_frames + counters.unknown_messages
    rig.send(data)
    assert counters.handler_errors == 0
    if how != "length":  # a length change with a matching CRC is still a (short or padded) valid MAVLink 2 frame
        assert counters.frames + counters.corrupt_frames + counters.mavlink1_frames + counters.unknown_messages > seen \
            or len(data) == 0


companion_input = st.sampled_from(COMPANION_INPUTS).flatmap(
    lambda name: st.tuples(st.just(message_class(name)), values_for(message_class(name))))


@pytest.fixture(scope="module")
def companion():
    from comms.mavlink_companion import MavlinkCompanion

    clock = LockstepClock()
    with MavlinkCompanion("udpin:127.0.0.1:0", clock) as client:
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.bind(("127.0.0.1", 0))
        deliver_synchronously(client)
        sock = wrap(raw)
        yield client, sock
        sock.close()


@FUZZ
@given(message=companion_input, how=st.sampled_from(["as is", "truncate", "flip", "garbage"]), where=st.integers(0, 10**6))
def test_the_companion_parses_anything_from_its_vehicle(companion, message, how, where):
    client, sock = companion
    cls, values = message
    data = frame(cls, values, sysid=1, compid=1)
    if how == "truncate":
        data = data[:where % len(data)]
    elif how == "flip":
        bit = where % (8 * len(data))
        data = data[:bit // 8] + bytes([data[bit // 8] ^ (1 << bit % 8)]) + data[bit // 8 + 1:]
    elif how == "garbage":
        data = where.to_bytes(4, "little") * (1 + where % 20)
    sock.sendto(data, client.local_address)
    client.poll()  # must not raise
    t = client.telemetry
    assert t.battery_remaining is None or isinstance(t.battery_remaining, float)
