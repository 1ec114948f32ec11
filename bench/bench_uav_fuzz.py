"""A longer fuzz run than the test suite's: seeded random hostile MAVLink 2 at one endpoint, counted by kind.

Kinds: random bytes; valid-CRC frames of every message the endpoint acts on with random field values (NaN,
infinities and extremes in floats, any integer its wire type holds: huge mission counts, parameter indices);
the same frames truncated, bit-flipped, re-lengthed with a matching CRC, or behind a forged header. The vehicle
is flying (point mass, lockstep) during the run. It prints the frames tried by kind, handler errors (crashes),
and whether the vehicle still obeys a good take-off afterwards.
Run: .venv/bin/python bench/bench_uav_fuzz.py [--frames N] [--seed S]   (default 200,000, seed 0; nothing asserted)
"""

from __future__ import annotations

import argparse
import logging
import math
import random
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the tests' frame helpers

from hrt.clock import LockstepClock  # noqa: E402
from mavlink_frames import (  # noqa: E402
    INT_RANGES, SPECIAL_FLOATS, VEHICLE_INPUTS, field_kinds, forged_header, frame, message_class, with_length,
)
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint  # noqa: E402
from vehicles.uav.point_mass import PointMassVehicle  # noqa: E402

KINDS = ("random bytes", "valid CRC, random fields", "truncated", "bit-flipped", "wrong length", "forged header")


def random_values(rng: random.Random, cls) -> list:
    def one(kind: str, name: str):
        if kind in ("float", "double"):
            return rng.choice(SPECIAL_FLOATS) if rng.random() < 0.3 else rng.uniform(-1e6, 1e6)
        if kind == "char":
            return bytes(rng.randrange(256) for _ in range(rng.randrange(17)))
        low, high = INT_RANGES[kind]
        if name == "target_system":
            return rng.choice([1, 0, rng.randint(low, high)])
        return rng.choice([low, high, 0, 1, rng.randint(low, high)])

    out = []
    for name, kind, length in field_kinds(cls):
        if kind == "char":
            out.append(one(kind, name)[:length])
        else:
            out.append([one(kind, name) for _ in range(length)] if length else one(kind, name))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.disable(logging.CRITICAL)
    rng = random.Random(args.seed)
    clock = LockstepClock()
    endpoint = MavlinkVehicleEndpoint(PointMassVehicle(), clock, listen=("127.0.0.1", 0), gcs=None,
                                      params={"FS_LINK_ENABLE": 0})
    endpoint.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    dest = endpoint.local_address
    classes = [message_class(name) for name in VEHICLE_INPUTS]
    tried = dict.fromkeys(KINDS, 0)

    def send(data: bytes) -> None:
        sock.sendto(data, dest)

    def drain() -> None:
        while True:
            try:
                sock.recv(65535)
            except BlockingIOError:
                return

    def step(dt_s: float = 0.05) -> None:
        clock.advance(dt_s)
        endpoint.step(dt_s)
        drain()

    cmd = message_class("COMMAND_LONG")
    send(frame(cmd, [1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0]))
    send(frame(cmd, [1, 1, 22, 0, 0, 0, 0, math.nan, math.nan, math.nan, 508.0]))
    for _ in range(200):
        step()
    wall0 = time.perf_counter()
    while sum(tried.values()) < args.frames:
        for _ in range(50):
            kind = rng.choice(KINDS)
            if kind == "random bytes":
                data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 280)))
            else:
                cls = rng.choice(classes)
                data = frame(cls, random_values(rng, cls), seq=rng.randrange(256))
                if kind == "truncated":
                    data = data[:rng.randrange(len(data))]
                elif kind == "bit-flipped":
                    bit = rng.randrange(8 * len(data))
                    data = data[:bit // 8] + bytes([data[bit // 8] ^ (1 << bit % 8)]) + data[bit // 8 + 1:]
                elif kind == "wrong length":
                    data = with_length(data, rng.randrange(256))
                elif kind == "forged header":
                    data = forged_header(rng.randrange(256)) + data
            try:
                send(data)
            except BlockingIOError:
                break
            tried[kind] += 1
        step()
        if not endpoint.autopilot.flying():  # the fuzz landed or disarmed it (valid frames may say so): up again
            send(frame(cmd, [1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0]))
            send(frame(cmd, [1, 1, 22, 0, 0, 0, 0, math.nan, math.nan, math.nan, 508.0]))
    wall_s = time.perf_counter() - wall0
    c = endpoint.counters
    print(f"frames tried: {sum(tried.values()):,} in {wall_s:.1f} s wall ({clock.now_s():.0f} s simulated), seed {args.seed}")
    for kind in KINDS:
        print(f"  {kind:26s} {tried[kind]:>9,}")
    print(f"endpoint counted: datagrams {c.datagrams:,}, decoded frames {c.frames:,}, corrupt {c.corrupt_frames:,}, "
          f"MAVLink 1 {c.mavlink1_frames:,}, unknown ids {c.unknown_messages:,}, not for us {c.not_for_us:,}")
    print(f"crashes (handler errors): {c.handler_errors}; commands answered {sum(c.commands.values()):,}")
    state = endpoint.autopilot.state
    finite = all(math.isfinite(v) for v in (state.north_m, state.east_m, state.down_m))
    send(frame(cmd, [1, 1, 21, 0, 0, 0, 0, 0, 0, 0, 0]))
    for _ in range(6000):  # up to 300 s to come down (the fuzz may have sent it high)
        step()
        if endpoint.autopilot.state.landed and not endpoint.autopilot.state.armed:
            break
    send(frame(cmd, [1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0]))
    send(frame(cmd, [1, 1, 22, 0, 0, 0, 0, math.nan, math.nan, math.nan, 508.0]))
    for _ in range(400):
        step()
    print(f"afterwards: state finite {finite}; landed, armed and took off to {state.rel_alt_m:.1f} m -> "
          f"{endpoint.autopilot.state.rel_alt_m:.1f} m above home (asked 20)")
    sock.close()
    endpoint.close()


if __name__ == "__main__":
    main()
