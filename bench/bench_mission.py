"""Live mission benchmarks: how fast the default mission runs as processes, and how fast robots answer.

1. The default mission (``hrt mission``: 3 JSBSim F450 drones behind MAVLink, 3 carriers, 1 supplier, the world
   service, an embedded Zenoh router: 12 processes) for 300 simulated seconds at 20x and 40x real time. A
   speed is kept up when every robot made its decisions on time: the figure is the share of the decision ticks
   (2 Hz of mission time) that each robot published, the worst robot's; and the rescued count beside the
   lockstep runner's for the same scenario and seed.
2. Command-to-ack latency at 10 and 50 robots (kinematic, real time, the secured router, robots grouped in
   processes as ``hrt mission`` does by default): ``pause all`` then ``resume all``, 20 times each a second
   apart, sent by a Zenoh client logged in as the operator; for every targeted robot, the time from the send to
   its ``accepted`` ack (median, p99), split at the ack's own stamp into the robot's side and the way back, and to
   its ``done`` ack of the pause (it stands still); and the CPU each role of the mission used meanwhile.

Run: ``python bench/bench_mission.py`` (about 5 minutes on 2 cores), or ``python bench/bench_mission.py acks
[N[:PER_PROCESS] ...]`` for the latency alone (``50:1``: fifty robot processes). Prints the figures and the load
average; asserts nothing.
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

from comms.live_node import codec, settle_heap  # noqa: E402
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
        # its credentials in the run's own folder (not the user's state dir, one mission name per port)
        done = subprocess.run(hrt("mission", "--headless", "--speed", str(speed), "--out", out,
                                  "--listen", f"tcp/127.0.0.1:{port}", "--mission", f"bench{port}"),
                              capture_output=True, text=True, cwd=ROOT,
                              env=dict(os.environ, HRT_STATE_DIR=str(Path(out) / "state")))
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
    charger_y_m = -(2 * rows + 6)  # below the shelter's rows of berths
    lowest_m = charger_y_m - 2 * (rows - 1)  # its last row of berths (2 m apart, downwards)
    path = folder / f"bench{n}.toml"
    # the default map's area (y from -10 m), reaching down past the charger's rows where they go lower (a charger
    # or berths outside the area are refused since 17 Dec; from 20 robots on they were outside)
    path.write_text(f'''name = "bench{n}"
robots = "paper"
cooperative = true
[map]
base = "default"
[map.world.area]
y_min_m = {-10 if lowest_m >= -10 else lowest_m - 2}
[map.world.shelter]
rows = {rows}
radius_m = 16.0
[map.world.charger]
rows = {rows}
radius_m = 16.0
y_m = {charger_y_m}
[team]
carrier = {n - n // 5}
observer = {n // 5}
''')
    return path


class LiveMission:
    """A live mission of ``n`` kinematic robots at real time (``hrt mission``, secured router), and a Zenoh client
    logged in as its operator: ``bus`` (a ZenohBus), ``clock`` (mission time, once it started). For the benches
    that command real robot processes (this one's ``acks``, bench_console.py)."""

    def __init__(self, n: int, per_process: int | None = None, speed: float = 1.0, scenario: str | None = None,
                 duration_s: float = 3000.0) -> None:
        """``n`` robots of bench_mission's scenario for ``n``, or of ``scenario`` (a name or file: ``n`` its team)."""
        self.n, self.per_process, self.speed = n, per_process, speed
        self.scenario, self.duration_s = scenario, duration_s
        self.bus = self.clock = self.launcher = None

    def __enter__(self) -> "LiveMission":
        from comms.zenoh_auth import apply_settings, client_auth_settings, load_credentials
        from hrt.messages import ConstantsRequest, MissionStart

        self._tmp = tempfile.TemporaryDirectory()
        folder = Path(self._tmp.name)
        scenario = self.scenario or robots_scenario(self.n, folder)
        port = free_port()
        self.mission = mission = f"acks{port}"
        state = folder / "state"  # the mission's credentials: the bench logs in as its operator
        grouping = [] if self.per_process is None else ["--robots-per-process", str(self.per_process)]
        self.launcher = subprocess.Popen(
            hrt("mission", "--headless", "--scenario", str(scenario), "--uav-model", "kinematic",
                "--speed", repr(self.speed), "--duration", repr(self.duration_s), "--out", str(folder / "out"),
                "--listen", f"tcp/127.0.0.1:{port}", "--mission", mission, *grouping),
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT, env=dict(os.environ, HRT_STATE_DIR=str(state)))
        self.out = folder / "out"
        real = WallClock(1.0)
        try:
            while self.bus is None:  # the launcher's router comes up a moment after it starts
                if self.launcher.poll() is not None:
                    raise RuntimeError(f"the mission did not start (exit code {self.launcher.returncode})")
                try:
                    config = client_config([f"tcp/127.0.0.1:{port}"])
                    apply_settings(config, client_auth_settings(load_credentials(state / mission / "credentials.json"),
                                                                "operator"))
                    self.bus = ZenohBus.open(config, mission, codec(), "bench", real)
                except Exception:
                    time.sleep(0.2)
            self.states: dict[str, object] = {}
            self.history: list[object] = []  # every state heard, in order
            self.bus.subscribe(keys.ALL_STATES, lambda key, s: (self.states.__setitem__(s.robot_id, s),
                                                                self.history.append(s)))
            deadline = real.now_s() + 240
            while len(self.states) < self.n and real.now_s() < deadline:
                self.bus.pump(timeout_s=0.2)
            if len(self.states) < self.n:
                raise RuntimeError(f"only {len(self.states)} of {self.n} robots came up within 240 s")
            start = None
            while start is None:
                start = self.bus.request(keys.WORLD_START, ConstantsRequest("bench"), 1.0)
                start = start if isinstance(start, MissionStart) else None
            self.clock = WallClock(start.speed, start.epoch_unix_s)
            self.bus.pump(timeout_s=2.0)
            settle_heap()  # as the console does once it is up
        except BaseException:
            self.__exit__()
            raise
        return self

    def robot_pids(self) -> list[int]:
        return pids(f"robot --id .*--mission {self.mission}( |$)")

    def cpu_s(self) -> dict[str, float]:
        """CPU seconds used so far by the mission's processes, by role (to see where a round's time goes)."""
        roles = {"robots": self.robot_pids(), "world": pids(f"world .*--mission {self.mission}( |$)"),
                 "router": pids(f"comms.router --listen tcp/127.0.0.1:{self.mission[4:]}( |$)"),
                 "launcher": [self.launcher.pid]}
        used = {role: sum(cpu_of(p) for p in found) for role, found in roles.items()}
        used["bench"] = sum(os.times()[:2])
        return used

    def __exit__(self, *_exc) -> None:
        if self.bus is not None:
            self.bus.close()
            self.bus = None
        if self.launcher is not None and self.launcher.poll() is None:
            self.launcher.send_signal(signal.SIGINT)
            try:
                self.launcher.wait(timeout=90)
            except subprocess.TimeoutExpired:
                self.launcher.kill()
        self._tmp.cleanup()


SETTLE_S = 1.0  # between commands: an operator's interrupts are seconds apart, not a stream


def pids(pattern: str) -> list[int]:
    found = subprocess.run(["pgrep", "-f", "--", pattern], capture_output=True, text=True)
    return [int(p) for p in found.stdout.split()]


def cpu_of(pid: int) -> float:
    """utime + stime of a process, in seconds (0 if it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def ack_latency(n: int, rounds: int = 20, per_process: int | None = None) -> dict:
    """``pause all`` / ``resume all`` ``rounds`` times; per robot, send -> accepted, and the split of it: send ->
    the ack's own stamp (the robot's side: delivery, its queue, its handling) and stamp -> arrival (the way back)."""
    with LiveMission(n, per_process) as live:
        bus, clock = live.bus, live.clock
        acks: list[tuple[float, str, str, str, float]] = []
        done_count: dict[str, int] = {}  # per command id: kept as they come, so waiting for them costs nothing

        def on_ack(key: str, e) -> None:
            acks.append((clock.now_s(), e.data.command_id, e.data.robot_id, e.data.status, e.stamp_s))
            if e.data.status == "done":
                done_count[e.data.command_id] = done_count.get(e.data.command_id, 0) + 1
        bus.subscribe(keys.ALL_ACKS, on_ack, with_envelope=True)
        processes = len(live.robot_pids())
        accepted, robot_side, way_back, done = [], [], [], []
        cpu0, wall0 = live.cpu_s(), time.perf_counter()
        for k in range(rounds):
            for verb in ("pause", "resume"):
                cid = f"{verb}-{k}"
                sent = clock.now_s()
                bus.publish(keys.robot_cmd("all"), Command(command_id=cid, verb=verb, target="all", operator="bench"))
                end = sent + 5.0
                while clock.now_s() < end:
                    bus.pump(timeout_s=0.05)
                    if done_count.get(cid, 0) >= n:
                        break
                got = [a for a in acks if a[1] == cid]
                accepted += [t - sent for t, _, _, s, _ in got if s == "accepted"]
                robot_side += [stamp - sent for _, _, _, s, stamp in got if s == "accepted"]
                way_back += [t - stamp for t, _, _, s, stamp in got if s == "accepted"]
                if verb == "pause":
                    done += [t - sent for t, _, _, s, _ in got if s == "done"]
                settle = clock.now_s() + SETTLE_S  # let the round settle: the world logs every ack (2 per robot)
                while clock.now_s() < settle:
                    bus.pump(timeout_s=0.05)
        wall = time.perf_counter() - wall0
        cpu = {role: (used - cpu0[role]) / wall for role, used in live.cpu_s().items()}
    expected = 2 * rounds * n
    print(f"  {n} robots in {processes} processes: {len(accepted)} of {expected} accepted acks; send -> accepted "
          f"median {ms(statistics.median(accepted))}, p99 {ms(quantile(accepted, 0.99))}, max {ms(max(accepted))} "
          f"(robot side median {ms(statistics.median(robot_side))}, p99 {ms(quantile(robot_side, 0.99))}; way back "
          f"median {ms(statistics.median(way_back))}, p99 {ms(quantile(way_back, 0.99))}); pause -> holding (done) "
          f"median {ms(statistics.median(done))}, p99 {ms(quantile(done, 0.99))}", flush=True)
    print("    CPU while measuring, in cores: " + ", ".join(f"{role} {share:.2f}" for role, share in cpu.items()),
          flush=True)
    return {"accepted": accepted, "done": done}


def ms(seconds: float) -> str:
    return f"{1000 * seconds:.1f} ms"


def quantile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def main() -> None:
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    if sys.argv[1:2] == ["acks"]:
        # acks [N[:PER_PROCESS] ...]: robot counts and, optionally, robots per process (default: hrt mission's)
        for spec in sys.argv[2:] or ["10", "50"]:
            n, _, per = spec.partition(":")
            print(f"uptime: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (load average, 1 and 5 min)", flush=True)
            ack_latency(int(n), per_process=int(per) if per else None)
        return
    print("default mission as processes (12 processes: router, world, 3 drones, 7 robot nodes):")
    for speed in (20.0, 40.0):
        run_default_mission(speed)
    print("command -> ack latency, real time, kinematic robots, pause all / resume all x 20:")
    for n in (10, 50):
        ack_latency(n)


if __name__ == "__main__":
    main()
