"""Live mission benchmarks: how fast the default mission runs as processes, and how fast robots answer.

1. The default mission (``hrt mission``: 3 JSBSim F450 drones behind MAVLink, 3 carriers, 1 supplier, the world
   service, an embedded Zenoh router: 12 processes) for 300 simulated seconds at 20x and 40x real time. A
   speed is kept up when every robot made its decisions on time: the figure is the share of the decision ticks
   (2 Hz of mission time) that each robot published, the worst robot's; and the rescued count beside the
   lockstep runner's for the same scenario and seed.
2. Command-to-ack latency at 10 and 50 robots (kinematic, real time): ``pause all`` then ``resume all``,
   20 times each, sent by a Zenoh client; for every targeted robot, the time from the send to its ``accepted``
   ack (median, p99), and to its ``done`` ack of the pause (it stands still).

Run: ``python bench/bench_mission.py`` (about 3 minutes on 2 cores). Prints the figures; asserts nothing.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from comms.live_node import codec  # noqa: E402
from comms.zenoh_bus import ZenohBus  # noqa: E402
from comms.zenoh_config import client_config  # noqa: E402
from hrt import keys  # noqa: E402
from hrt.clock import WallClock  # noqa: E402
from hrt.messages import Command  # noqa: E402


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def hrt(*args: str) -> list[str]:
    return [sys.executable, "-m", "hrt.cli", *args]


def run_default_mission(speed: float) -> None:
    from hrt.runner import run_trial
    from hrt.scenario import load_scenario

    with tempfile.TemporaryDirectory() as out:
        port = free_port()
        start = time.perf_counter()
        done = subprocess.run(hrt("mission", "--headless", "--speed", str(speed), "--out", out,
                                  "--listen", f"tcp/127.0.0.1:{port}", "--mission", f"bench{port}"),
                              capture_output=True, text=True, cwd=ROOT)
        wall_s = time.perf_counter() - start
        if done.returncode != 0:
            print(f"  {speed:g}x: failed: {done.stderr.strip().splitlines()[-1:]}")
            return
        results = json.loads((Path(out) / "results.json").read_text())
        from hrt.mission_log import read_log

        log = read_log(Path(out) / "mission.log")
        lockstep = run_trial(load_scenario("mission"), 0)
        duration = results["duration_s"]
        expected = duration / 0.5
        shares = {robot: r["states_heard"] / expected for robot, r in results["robots"].items()}
        worst = min(shares.values()) if shares else float("nan")
        print(f"  {speed:g}x: {duration:g} s of mission in {wall_s:.1f} s wall (with start-up and shut-down); "
              f"decision ticks published: worst robot {100 * worst:.0f} %; rescued {results['rescued']} "
              f"(lockstep runner, same seed: {lockstep.rescued}); {len(log.events)} log events")


def robots_scenario(n: int, folder: Path) -> Path:
    rows = (n + 9) // 10
    path = folder / f"bench{n}.toml"
    path.write_text(f'''name = "bench{n}"
robots = "paper"
cooperative = true
[map]
base = "default"
[map.world.shelter]
rows = {rows}
radius_m = 16.0
[map.world.charger]
rows = {rows}
radius_m = 16.0
y_m = {-(2 * rows + 6)}
[team]
carrier = {n - n // 5}
observer = {n // 5}
''')
    return path


def ack_latency(n: int, rounds: int = 20) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = robots_scenario(n, folder)
        port = free_port()
        mission = f"acks{port}"
        state = folder / "state"  # the mission's credentials: the bench logs in as its operator
        launcher = subprocess.Popen(hrt("mission", "--headless", "--scenario", str(scenario), "--uav-model", "kinematic",
                                        "--speed", "1", "--duration", "3000", "--out", str(folder / "out"),
                                        "--listen", f"tcp/127.0.0.1:{port}", "--mission", mission),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT,
                                    env=dict(os.environ, HRT_STATE_DIR=str(state)))
        real = WallClock(1.0)
        try:
            bus = None
            while bus is None:  # the launcher's router comes up a moment after it starts
                if launcher.poll() is not None:
                    print(f"  {n} robots: the mission did not start (exit code {launcher.returncode})")
                    return
                try:
                    from comms.zenoh_auth import apply_settings, client_auth_settings, load_credentials

                    config = client_config([f"tcp/127.0.0.1:{port}"])
                    apply_settings(config, client_auth_settings(load_credentials(state / mission / "credentials.json"),
                                                                "operator"))
                    bus = ZenohBus.open(config, mission, codec(), "bench", real)
                except Exception:
                    time.sleep(0.2)
            heard: dict[str, float] = {}
            acks: list[tuple[float, str, str, str]] = []
            bus.subscribe(keys.ALL_STATES, lambda key, s: heard.__setitem__(s.robot_id, real.now_s()))
            bus.subscribe(keys.ALL_ACKS, lambda key, a: acks.append((real.now_s(), a.command_id, a.robot_id, a.status)))
            deadline = real.now_s() + 180
            while len(heard) < n and real.now_s() < deadline:
                bus.pump(timeout_s=0.2)
            if len(heard) < n:
                print(f"  {n} robots: only {len(heard)} came up within 180 s")
                return
            bus.pump(timeout_s=2.0)
            accepted, done = [], []
            for k in range(rounds):
                for verb in ("pause", "resume"):
                    cid = f"{verb}-{k}"
                    sent = real.now_s()
                    bus.publish(keys.robot_cmd("all"), Command(command_id=cid, verb=verb, target="all", operator="bench"))
                    end = sent + 5.0
                    while real.now_s() < end:
                        bus.pump(timeout_s=0.05)
                        got = [a for a in acks if a[1] == cid]
                        if verb == "resume" and sum(1 for a in got if a[3] == "done") >= n:
                            break
                        if verb == "pause" and sum(1 for a in got if a[3] == "done") >= n:
                            break
                    got = [a for a in acks if a[1] == cid]
                    accepted += [t - sent for t, _, _, s in got if s == "accepted"]
                    if verb == "pause":
                        done += [t - sent for t, _, _, s in got if s == "done"]
            bus.close()
        finally:
            launcher.send_signal(signal.SIGINT)
            try:
                launcher.wait(timeout=60)
            except subprocess.TimeoutExpired:
                launcher.kill()
        expected = 2 * rounds * n
        print(f"  {n} robots: {len(accepted)} of {expected} accepted acks; send -> accepted median "
              f"{1000 * statistics.median(accepted):.1f} ms, p99 {1000 * quantile(accepted, 0.99):.1f} ms; "
              f"pause -> holding (done) median {1000 * statistics.median(done):.0f} ms, "
              f"p99 {1000 * quantile(done, 0.99):.0f} ms")


def quantile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def main() -> None:
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    if sys.argv[1:] == ["acks"]:
        for n in (10, 50):
            ack_latency(n)
        return
    print("default mission as processes (12 processes: router, world, 3 drones, 7 robot nodes):")
    for speed in (20.0, 40.0):
        run_default_mission(speed)
    print("command -> ack latency, real time, kinematic robots, pause all / resume all x 20:")
    for n in (10, 50):
        ack_latency(n)


if __name__ == "__main__":
    main()
