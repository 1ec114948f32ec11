"""Interrupt latency of the console against the fake mission of the tests: from the console's send of ``pause all``
to each targeted robot's ``accepted`` ack arriving back at the console, at 10 and 50 fake robots, over real Zenoh
on loopback (the fake mission is one thread of this process with its own session, acting as the router).

Not the live mission: the fake robots answer from one Python thread, in the same process as the console (so they
share its interpreter lock). ``hrt mission``'s robots are separate processes; measure those once it lands.

    python bench/bench_console.py [ROUNDS]
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from console_harness import FakeMission  # noqa: E402
from zenoh_harness import free_tcp_endpoint  # noqa: E402

from comms.zenoh_bus import ZenohBus  # noqa: E402
from comms.zenoh_config import build_config  # noqa: E402
from hrt.clock import WallClock  # noqa: E402
from hrt.envelope import EnvelopeCodec  # noqa: E402
from hrt.messages import MESSAGE_TYPES, Ack  # noqa: E402
from human_interface.commands import Order  # noqa: E402
from human_interface.session import OperatorSession  # noqa: E402


def measure(robot_count: int, rounds: int) -> list[float]:
    endpoint = free_tcp_endpoint()
    clock = WallClock()
    robots = {f"r{i:02d}": ("carrier", "supplier", "observer")[i % 3] for i in range(robot_count)}
    latencies_ms: list[float] = []
    with FakeMission(robots, listen=endpoint):
        config = build_config(mode="client", connect=[endpoint])
        with ZenohBus.open(config, "default", EnvelopeCodec(MESSAGE_TYPES), sender="bench", clock=clock) as bus:
            session = OperatorSession(bus, "bench", emit=lambda _line: None, clock=clock)
            while len(session.snapshot.states) < robot_count:
                session.poll(timeout_s=0.05)
            arrived: dict[str, float] = {}
            sent_at = [0.0]
            current = [""]

            def on_ack(_key: str, ack: object) -> None:
                if isinstance(ack, Ack) and ack.command_id == current[0] and ack.status == "accepted":
                    arrived.setdefault(ack.robot_id, clock.now_s())

            bus.subscribe("robot/*/ack", on_ack)
            for _ in range(rounds):
                for verb in ("pause", "resume"):
                    arrived.clear()
                    sent_at[0] = clock.now_s()
                    current[0] = session.send(Order(verb, "all"))
                    deadline = sent_at[0] + 5.0
                    while len(arrived) < robot_count and clock.now_s() < deadline:
                        session.poll(timeout_s=0.01)
                    if verb == "pause":
                        latencies_ms += [1000 * (t - sent_at[0]) for t in arrived.values()]
                        latencies_ms += [float("inf")] * (robot_count - len(arrived))
            session.close()
    return latencies_ms


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 30
    print(f"pause all -> every robot's accepted ack at the console, {rounds} rounds, fake mission in-process")
    for robot_count in (10, 50):
        values = sorted(measure(robot_count, rounds))
        p99 = values[min(len(values) - 1, int(0.99 * len(values)))]
        print(f"{robot_count:3d} robots: median {statistics.median(values):6.2f} ms, p99 {p99:6.2f} ms, "
              f"max {values[-1]:6.2f} ms ({len(values)} acks)")


if __name__ == "__main__":
    main()
