"""How fast the bus is: envelope encode/decode per message, and round trips over Zenoh between two processes.

Run: .venv/bin/python bench/bench_bus.py [--n N]   (numbers vary with the machine; nothing is asserted)

A child process runs an echo node (a service on ``bench/echo`` and a subscriber on ``bench/ping`` that publishes
back on ``bench/pong``), its node loop pumping with a timeout; this process measures request->reply and
publish->pump->publish->pump round trips over loopback TCP, through a listening peer and a client.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import ClassVar

import msgspec

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from comms.zenoh_bus import ZenohBus  # noqa: E402
from comms.zenoh_config import build_config, client_config, open_session  # noqa: E402
from hrt.clock import WallClock  # noqa: E402
from hrt.envelope import EnvelopeCodec  # noqa: E402


class RobotState(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A message of the size a robot publishes a few times a second."""

    SCHEMA: ClassVar[str] = "hrt.bench_state/1"
    robot_id: str
    x_m: float
    y_m: float
    vx_m_s: float
    vy_m_s: float
    energy_j: float
    needs: dict[str, float]
    mode: str
    task: str | None = None


CODEC = EnvelopeCodec([RobotState])
STATE = RobotState("c000", 12.5, -3.25, 0.4, -0.1, 51234.5, {"safety": 1.0, "basic": 0.62, "capability": 1.0},
                   "moving", "victim/17")


def echo_node(endpoint: str) -> None:
    with ZenohBus.open(client_config([endpoint]), "bench", CODEC, "echo", WallClock()) as bus:
        bus.serve("bench/echo", lambda key, request: request)
        bus.subscribe("bench/ping", lambda key, state: bus.publish("bench/pong", state))
        bus.subscribe("bench/stop", lambda key, state: sys.exit(0))
        print("ready", flush=True)
        while True:
            bus.pump(timeout_s=0.1)


def free_endpoint() -> str:
    """A free loopback endpoint for the bench's peer (the kernel picks the port)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{probe.getsockname()[1]}"


def per_message_us(function, n: int) -> float:
    start = time.perf_counter()
    for i in range(n):
        function(i)
    return (time.perf_counter() - start) / n * 1e6


def summary(samples_s: list[float]) -> str:
    ordered = sorted(samples_s)
    median = statistics.median(ordered) * 1e3
    p99 = ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))] * 1e3
    return f"median {median:.3f} ms, p99 {p99:.3f} ms ({len(ordered)} round trips)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="round trips per measurement (default 2000)")
    parser.add_argument("--echo", metavar="EP", help=argparse.SUPPRESS)  # the child's role
    args = parser.parse_args()
    if args.echo:
        echo_node(args.echo)
        return

    data = CODEC.encode(STATE, "c000", 1.0, 0)
    print(f"envelope of a robot state: {len(data)} bytes")
    print(f"  encode (with its round-trip check): {per_message_us(lambda i: CODEC.encode(STATE, 'c000', 1.0, i), 50000):.2f} us")
    print(f"  decode and validate:                {per_message_us(lambda i: CODEC.decode(data), 50000):.2f} us")

    endpoint = free_endpoint()
    with open_session(build_config(mode="peer", listen=[endpoint])) as session:
        child = subprocess.Popen([sys.executable, __file__, "--echo", endpoint], stdout=subprocess.PIPE, text=True)
        try:
            assert child.stdout.readline().strip() == "ready"
            with ZenohBus(session, "bench", CODEC, "bench", WallClock()) as bus:
                pongs = []
                bus.subscribe("bench/pong", lambda key, state: pongs.append(state))
                while bus.request("bench/echo", STATE, timeout_s=1.0) is None:  # until the child's service is seen
                    pass
                while not pongs:  # until the child's subscriber is seen, and ours by it
                    bus.publish("bench/ping", STATE)
                    bus.pump(timeout_s=0.05)
                bus.pump(timeout_s=0.2)
                pongs.clear()

                requests = []
                for _ in range(args.n):
                    start = time.perf_counter()
                    if bus.request("bench/echo", STATE, timeout_s=1.0) is None:
                        raise SystemExit("a request went unanswered")
                    requests.append(time.perf_counter() - start)
                print(f"request -> reply, two processes:       {summary(requests)}")

                trips = []
                for i in range(args.n):
                    start = time.perf_counter()
                    bus.publish("bench/ping", STATE)
                    while len(pongs) <= i:
                        bus.pump(timeout_s=1.0)
                    trips.append(time.perf_counter() - start)
                print(f"publish -> pump -> publish -> pump:    {summary(trips)}")
                bus.publish("bench/stop", STATE)
        finally:
            try:
                child.wait(5)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()
            child.stdout.close()


if __name__ == "__main__":
    main()
