"""How soon a robot that dies is seen gone: ``kill -9`` of a robot process in a live mission, then

* the liveliness DELETE of its token (``alive/<id>``) at another node (this bench's own Zenoh session), and
* the world service's ``robot_left`` event: its stamp (when the world acted, mission time = real time at 1x) and
  its arrival here on the ``log`` key;

each from the kill, over several kills of single-robot processes, one kill of a group process (all its robots),
and one hung robot (SIGSTOP: its link is silent, so only Zenoh's lease can tell; comms.zenoh_config sets 1 s).

Run: ``python bench/bench_presence.py [KILLS]`` (about a minute). Prints the figures; asserts nothing. Issue 7 asks
for the token gone within 1 s.
"""

from __future__ import annotations

import os
import signal
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_mission import LiveMission, pids  # noqa: E402

from comms.presence import Presence  # noqa: E402
from hrt import keys  # noqa: E402
from hrt.bus import typed  # noqa: E402
from hrt.messages import MissionEvent  # noqa: E402


def watch_deaths(live: LiveMission):
    """(gone, left): robot id -> mission time its token went (seen here), and -> (robot_left stamp, arrival)."""
    gone: dict[str, float] = {}
    left: dict[str, tuple[float, float]] = {}
    presence = Presence(live.bus.session, live.mission, bus=live.bus)
    presence.watch(lambda node, alive: None if alive else gone.setdefault(node, live.clock.now_s()))
    live.bus.subscribe(keys.LOG, typed(MissionEvent, lambda key, e: left.setdefault(
        e.robot_id, (e.stamp_s, live.clock.now_s())) if e.event == "robot_left" else None))
    live.bus.pump(timeout_s=1.0)
    return presence, gone, left


def wait_for(live: LiveMission, ids, gone, left, timeout_s: float = 10.0) -> None:
    end = time.perf_counter() + timeout_s
    while time.perf_counter() < end and not all(r in gone and r in left for r in ids):
        live.bus.pump(timeout_s=0.01)


def kill(pid: int, live: LiveMission, sig: int = signal.SIGKILL) -> float:
    at = live.clock.now_s()
    os.kill(pid, sig)
    return at


def ms(values: list[float]) -> str:
    if not values:
        return "none seen"
    return f"median {1000 * statistics.median(values):.0f} ms, max {1000 * max(values):.0f} ms (n={len(values)})"


def main() -> None:
    kills = int(sys.argv[1]) if len(sys.argv) > 1 else 6
    print(f"uptime: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (load average, 1 and 5 min)")
    token, acted, heard = [], [], []
    with LiveMission(kills + 2, per_process=1) as live:
        presence, gone, left = watch_deaths(live)
        for k in range(kills):
            robot = sorted(live.states)[k]
            [pid] = pids(f"robot --id {robot} .*--mission {live.mission}( |$)")
            at = kill(pid, live)
            wait_for(live, [robot], gone, left)
            token += [gone[robot] - at] if robot in gone else []
            acted += [left[robot][0] - at] if robot in left else []
            heard += [left[robot][1] - at] if robot in left else []
            live.bus.pump(timeout_s=0.5)
        stopped = sorted(live.states)[kills]
        [pid] = pids(f"robot --id {stopped} .*--mission {live.mission}( |$)")
        at = kill(pid, live, signal.SIGSTOP)
        wait_for(live, [stopped], gone, left, timeout_s=15.0)
        hung = (gone.get(stopped, float("nan")) - at, left.get(stopped, (float("nan"),))[0] - at)
        os.kill(pid, signal.SIGKILL)
        presence.close()
    print(f"kill -9 of a robot process, {kills} kills, 1x real time:")
    print(f"  its token's DELETE at another node: {ms(token)}")
    print(f"  the world's robot_left (its stamp): {ms(acted)}")
    print(f"  robot_left heard by another node:   {ms(heard)}")
    print(f"a hung robot (SIGSTOP), Zenoh's lease: token gone after {1000 * hung[0]:.0f} ms, robot_left after "
          f"{1000 * hung[1]:.0f} ms")
    with LiveMission(10, per_process=5) as live:
        presence, gone, left = watch_deaths(live)
        group = pids(f"robot --id c000,.*--mission {live.mission}( |$)")
        ids = [r for r in sorted(live.states) if r.startswith("c")][:5]
        at = kill(group[0], live)
        wait_for(live, ids, gone, left)
        presence.close()
    print(f"kill -9 of a group process of 5 robots: tokens gone after {ms([gone[r] - at for r in ids if r in gone])}; "
          f"robot_left for {sum(r in left for r in ids)} of 5, the last stamped after "
          f"{1000 * max(left[r][0] - at for r in ids if r in left):.0f} ms")


if __name__ == "__main__":
    main()
