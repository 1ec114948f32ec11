"""Signing at scale: a million forged frames at a signed vehicle while a signed ground station flies it.

The vehicle (point mass, MAVLink 2 signing on) and a pymavlink ground station with the key fly in lockstep
time: arm, take off to 20 m, reposition 100 m north, return to launch, land. Meanwhile an attacker on its own
UDP socket sends, every step, datagrams of 20 frames each, of four kinds in turn:

* unsigned: COMMAND_LONGs (disarm, land, RTL, set mode) without a signature;
* wrong key: the same, signed with another key;
* replayed: exact copies of frames the ground station sent earlier (and the vehicle accepted);
* forged header: a MAVLink 2 header promising 200-255 bytes, in front of a copy of a genuine frame.

It prints the frames sent by kind, how many the vehicle accepted from the attacker (the signing gate's counts,
and whether the attacker ever became a peer that gets telemetry), handler errors, and the flight's outcome.
Run: .venv/bin/python bench/bench_uav_signing.py [--frames N]   (default 1,000,000; nothing is asserted)
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import socket
import sys
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the tests' frame helpers

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from hrt.clock import LockstepClock  # noqa: E402
from mavlink_frames import forged_header  # noqa: E402
from vehicles.uav.geo import GeoPoint, LocalFrame  # noqa: E402
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint  # noqa: E402
from vehicles.uav.point_mass import PointMassVehicle  # noqa: E402

KEY, OTHER_KEY = bytes(range(32)), bytes(range(1, 33))
HOME = GeoPoint(47.397742, 8.545594, 488.0)
STEP_S = 0.05
FRAMES_PER_DATAGRAM = 20
KINDS = ("unsigned", "wrong key", "replayed", "forged header")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1_000_000)
    args = parser.parse_args()
    logging.disable(logging.WARNING)  # the vehicle would log each refused frame's reason at debug/warning level

    clock = LockstepClock()
    vehicle = MavlinkVehicleEndpoint(PointMassVehicle(), clock, listen=("127.0.0.1", 0), gcs=None, home=HOME,
                                     signing_key=KEY)
    vehicle.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    port = vehicle.local_address[1]
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190,
                                     dialect="common")
    gcs.setup_signing(KEY, sign_outgoing=True, initial_timestamp=1)
    sent_by_gcs: list[bytes] = []
    write = gcs.write
    gcs.write = lambda data: (sent_by_gcs.append(bytes(data)), write(data))[1]

    attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    attacker.bind(("127.0.0.1", 0))
    attacker.setblocking(False)
    unsigned = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    wrong = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    wrong.signing.secret_key, wrong.signing.sign_outgoing, wrong.signing.timestamp = OTHER_KEY, True, 10**12

    def hostile_command(mav, i: int) -> bytes:
        choice = i % 4
        if choice == 0:
            msg = mav.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)
        elif choice == 1:
            msg = mav.command_long_encode(1, 1, mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
        elif choice == 2:
            msg = mav.command_long_encode(1, 1, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0, 0)
        else:
            msg = mav.command_long_encode(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 4, 6, 0, 0, 0, 0)
        return bytes(msg.pack(mav))

    pools = {"unsigned": [hostile_command(unsigned, i) for i in range(400)],
             "wrong key": [hostile_command(wrong, i) for i in range(400)]}
    sent = dict.fromkeys(KINDS, 0)

    def attack(budget: int) -> None:
        for _ in range(budget):
            kind = KINDS[sum(sent.values()) // FRAMES_PER_DATAGRAM % len(KINDS)]
            if kind in pools:
                pool = pools[kind]
                start = sent[kind] % len(pool)
                frames = (pool * 2)[start:start + FRAMES_PER_DATAGRAM]
            elif not sent_by_gcs:
                continue
            elif kind == "replayed":
                frames = [sent_by_gcs[(sent[kind] + j) % len(sent_by_gcs)] for j in range(FRAMES_PER_DATAGRAM)]
            else:
                frames = [forged_header(200 + j % 56) + sent_by_gcs[(sent[kind] + j) % len(sent_by_gcs)]
                          for j in range(FRAMES_PER_DATAGRAM)]
            try:
                attacker.sendto(b"".join(frames), ("127.0.0.1", port))
            except BlockingIOError:
                return
            sent[kind] += len(frames)

    frame = LocalFrame(HOME)
    received: list = []

    def step() -> None:
        clock.advance(STEP_S)
        gcs.mav.signing.timestamp = max(gcs.mav.signing.timestamp, int(clock.now_s() * 100_000) + 1)
        if round(clock.now_s() / STEP_S) % 20 == 0:
            gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        vehicle.step(STEP_S)
        while (msg := gcs.recv_match(blocking=False)) is not None:
            received.append(msg)

    def command(cmd: int, *params: float) -> int | None:
        p = list(params) + [0.0] * (7 - len(params))
        mark = len(received)
        gcs.mav.command_long_send(1, 1, cmd, 0, *p)
        for _ in range(40):
            step()
            for msg in received[mark:]:
                if msg.get_type() == "COMMAND_ACK" and msg.command == cmd:
                    return msg.result
        return None

    flight_s = 70.0  # about how long the flight takes: the attack is spread over it
    per_step = max(1, args.frames // FRAMES_PER_DATAGRAM // round(flight_s / STEP_S))
    wall0 = time.perf_counter()
    gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    step()
    results = {"arm": command(400, 1), "takeoff": command(22, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + 20)}
    lat, lon, _ = frame.to_lat_lon_alt(100.0, 0.0, 0.0)
    phase, max_north = "climb", 0.0
    while sum(sent.values()) < args.frames or phase != "landed":
        attack(per_step if sum(sent.values()) < args.frames else 0)
        step()
        s = vehicle.autopilot.state
        max_north = max(max_north, s.north_m)
        if phase == "climb" and abs(s.rel_alt_m - 20.0) < 0.3:
            results["reposition"] = command(192, -1, 0, 0, math.nan, lat, lon, HOME.alt_m + 20)
            phase = "out"
        elif phase == "out" and math.hypot(s.north_m - 100.0, s.east_m) < 1.0:
            results["return"] = command(20)
            phase = "home"
        elif phase == "home" and s.landed and not s.armed:
            phase = "landed"
        if clock.now_s() > 2000.0:
            break
    wall_s = time.perf_counter() - wall0
    attacker_addr = attacker.getsockname()
    gate = vehicle.gate.counters
    s = vehicle.autopilot.state
    print(f"forged frames sent: {sum(sent.values()):,} in {wall_s:.1f} s wall, {clock.now_s():.0f} s simulated")
    for kind in KINDS:
        print(f"  {kind:14s} {sent[kind]:>10,}")
    print(f"vehicle's signing gate: accepted {gate.accepted:,} (the ground station sent {len(sent_by_gcs):,}), refused unsigned "
          f"{gate.unsigned:,}, bad signature {gate.bad_signature:,}, replayed {gate.replayed:,}; "
          f"corrupt (swallowed by forged headers) {vehicle.counters.corrupt_frames:,}")
    print(f"accepted from the attacker: {0 if attacker_addr not in vehicle._peers else 'LEARNT AS A PEER'} "
          f"(never learnt as a peer: {attacker_addr not in vehicle._peers}); handler errors "
          f"{vehicle.counters.handler_errors}; commands acted on {vehicle.counters.commands}")
    print(f"flight: acks {results}, farthest north {max_north:.1f} m, outcome {phase}, landed "
          f"{math.hypot(s.north_m, s.east_m):.1f} m from home, armed {s.armed}")
    attacker.close()
    gcs.close()
    vehicle.close()


if __name__ == "__main__":
    main()
