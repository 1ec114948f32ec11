"""Interrupt latency of the console against a live mission of real robot processes (``hrt mission``, secured
router, kinematic robots, real time): the console's engine (:class:`human_interface.session.OperatorSession`,
logged in as the mission's operator) sends ``pause all``, then ``resume all``, ``ROUNDS`` times at 10 and 50
robots; per pause, for every targeted robot:

* send -> its ``accepted`` ack at the console;
* send -> it holds: its ``done`` ack of the pause (the robot says it stands still), and the last robot of the round
  to do so (issue 8's target: all 50 holding within 1 s of mission time);
* send -> the first state it publishes showing it paused and still (states go out once per decision tick, so this
  one includes up to half a second of waiting for the next tick).

The mission is bench_mission.py's (:class:`bench_mission.LiveMission`: 80 % carriers, 20 % observers, robots
grouped in processes as ``hrt mission`` does by default).

    python bench/bench_console.py [ROUNDS] [N[:PER_PROCESS] ...]
"""

from __future__ import annotations

import math
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_mission import SETTLE_S, LiveMission, quantile  # noqa: E402

from hrt import keys  # noqa: E402
from hrt.messages import Ack, RobotState  # noqa: E402
from human_interface.commands import Order  # noqa: E402
from human_interface.session import OperatorSession  # noqa: E402


def measure(n: int, rounds: int, per_process: int | None) -> dict[str, list[float]]:
    figures: dict[str, list[float]] = {"accepted": [], "holding": [], "last holding": [], "state shows it": []}
    with LiveMission(n, per_process) as live:
        clock = live.clock
        session = OperatorSession(live.bus, "operator", emit=lambda _line: None, clock=clock)
        while len(session.snapshot.states) < n:
            session.poll(timeout_s=0.05)
        current = {"id": "", "sent": 0.0, "verb": ""}
        accepted: dict[str, float] = {}
        done: dict[str, float] = {}
        shown: dict[str, float] = {}

        def on_ack(_key: str, ack: object) -> None:
            if isinstance(ack, Ack) and ack.command_id == current["id"]:
                (accepted if ack.status == "accepted" else done).setdefault(ack.robot_id, clock.now_s())

        def on_state(_key: str, state: object) -> None:
            if (isinstance(state, RobotState) and current["verb"] == "pause" and state.stamp_s >= current["sent"]
                    and state.operator_mode == "paused" and math.hypot(state.vx_m_s, state.vy_m_s) == 0.0):
                shown.setdefault(state.robot_id, clock.now_s())

        live.bus.subscribe(keys.ALL_ACKS, on_ack)
        live.bus.subscribe(keys.ALL_STATES, on_state)
        for _ in range(rounds):
            for verb in ("pause", "resume"):
                accepted.clear(), done.clear(), shown.clear()
                current["sent"], current["verb"] = clock.now_s(), verb
                current["id"] = session.send(Order(verb, "all"))
                deadline = current["sent"] + 5.0
                while clock.now_s() < deadline and (len(done) < n or (verb == "pause" and len(shown) < n)):
                    session.poll(timeout_s=0.01)
                if verb == "pause":
                    sent = current["sent"]
                    figures["accepted"] += [accepted.get(r, math.inf) - sent for r in live.states]
                    figures["holding"] += [done.get(r, math.inf) - sent for r in live.states]
                    figures["last holding"].append(max(done.get(r, math.inf) for r in live.states) - sent)
                    figures["state shows it"] += [shown.get(r, math.inf) - sent for r in live.states]
                settle = clock.now_s() + SETTLE_S
                while clock.now_s() < settle:
                    session.poll(timeout_s=0.05)
        processes = len(live.robot_pids())
        session.close()
    figures["processes"] = [processes]
    return figures


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    specs = sys.argv[2:] or ["10", "50"]
    print(f"pause all from the console's engine -> every robot, {rounds} rounds, live robots at 1x real time")
    for spec in specs:
        n, _, per = spec.partition(":")
        print(f"uptime: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (load average, 1 and 5 min)", flush=True)
        f = measure(int(n), rounds, int(per) if per else None)
        line = ", ".join(f"{what} median {1000 * statistics.median(v):.1f} ms p99 {1000 * quantile(v, 0.99):.1f} ms"
                         for what, v in f.items() if what not in ("processes", "last holding"))
        print(f"{int(n):3d} robots in {f['processes'][0]} processes: {line}; all {n} holding after median "
              f"{1000 * statistics.median(f['last holding']):.0f} ms, max {1000 * max(f['last holding']):.0f} ms "
              f"of mission time", flush=True)


if __name__ == "__main__":
    main()
