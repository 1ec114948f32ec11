"""The live collision reflex, measured: how close ground robots come in a live mission, beside the lockstep runner.

In the lockstep runner every body's reflex sees every other robot where it is now. Live, a ground robot's body
keeps clear of the others at the positions the world service last heard from them (``world/sense``'s
``robots_xy_m``, up to one decision tick old, plus the bus's delays). This bench runs the same scenario and seed
both ways and prints, for ground robots only (carriers and suppliers; observers fly above them):

* the closest two of them came, and the share of the mission time some pair was closer than the safety distance;
* for the lockstep runner, both exactly (every physics step) and as the live figure is made: from positions
  sampled at the decision ticks and interpolated on a 0.1 s grid (a live robot publishes its state once a tick).

Run: ``python bench/bench_reflex.py [SPEED] [RUNS]`` (about 5 minutes at the default 4x and 2 live runs of each).
Prints; asserts nothing.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_mission import LiveMission, robots_scenario  # noqa: E402

from hrt.capabilities import RobotKind  # noqa: E402
from hrt.kinematics import min_separation_m  # noqa: E402
from hrt.runner import Trial  # noqa: E402
from hrt.scenario import load_scenario  # noqa: E402

GROUND = (RobotKind.CARRIER, RobotKind.SUPPLIER)
GRID_S = 0.1


class SampledTrial(Trial):
    """A lockstep trial that also keeps the ground robots' closest approach (every physics step) and their
    positions at each decision tick (as a live robot's states give them)."""

    def __init__(self, scenario, seed: int) -> None:
        super().__init__(scenario, seed)
        self.ground = np.array([k in GROUND for k in self.fleet.kinds])
        self.ground_min_m = float("inf")
        self.samples: dict[str, list[tuple[float, float, float]]] = {}

    def decide(self) -> None:
        super().decide()
        now = self.clock.now_s()
        for i in np.flatnonzero(self.ground):
            self.samples.setdefault(self.fleet.robot_ids[i], []).append((now, *self.fleet.xy[i]))

    def _track_separation(self) -> None:
        super()._track_separation()
        self.ground_min_m = min(self.ground_min_m, min_separation_m(self.fleet.xy[self.ground]))


def closest_from_samples(samples: dict[str, list[tuple[float, float, float]]], safety_m: float):
    """(closest distance, share of grid times with a pair closer than ``safety_m``, mission time of the closest)
    from per-robot (t, x, y) samples interpolated on a GRID_S grid (each robot only within the times it covers)."""
    tracks = {r: np.array(sorted(v)) for r, v in samples.items() if len(v) >= 2}
    start = min(t[0, 0] for t in tracks.values())
    end = max(t[-1, 0] for t in tracks.values())
    grid = np.arange(start, end, GRID_S)
    xs, ys, ok = [], [], []
    for t in tracks.values():
        xs.append(np.interp(grid, t[:, 0], t[:, 1]))
        ys.append(np.interp(grid, t[:, 0], t[:, 2]))
        ok.append((grid >= t[0, 0]) & (grid <= t[-1, 0]))
    xs, ys, ok = np.array(xs), np.array(ys), np.array(ok)
    closest, below, when = float("inf"), 0, float("nan")
    for k in range(len(grid)):
        here = ok[:, k]
        if here.sum() < 2:
            continue
        d = min_separation_m(np.stack([xs[here, k], ys[here, k]], axis=1))
        if d < closest:
            closest, when = d, float(grid[k])
        below += d < safety_m
    return closest, below / max(1, len(grid)), when


def live_samples(scenario_path: str, n: int, seed_note: str, speed: float, duration_s: float):
    with LiveMission(n, speed=speed, scenario=scenario_path, duration_s=duration_s) as live:
        end = time.perf_counter() + duration_s / speed + 60
        while live.launcher.poll() is None and time.perf_counter() < end:
            live.bus.pump(timeout_s=0.1)
        samples: dict[str, list[tuple[float, float, float]]] = {}
        for s in live.history:
            if s.kind in ("carrier", "supplier") and s.z_m <= 1.0:
                samples.setdefault(s.robot_id, []).append((s.stamp_s, s.x_m, s.y_m))
    return samples


def compare(name: str, path: str, speed: float, duration_s: float, runs: int) -> None:
    scenario = load_scenario(path).with_duration(duration_s)
    safety = scenario.simulation.safety_distance_m
    trial = SampledTrial(scenario, 0)
    trial.run()
    lock_closest, lock_below, _ = closest_from_samples(trial.samples, safety)
    print(f"{name}: {int(trial.ground.sum())} ground robots, {duration_s:g} s, seed 0, safety distance {safety:g} m",
          flush=True)
    print(f"  lockstep runner: closest {trial.ground_min_m:.2f} m (every physics step), {lock_closest:.2f} m from "
          f"the decision ticks; a pair under {safety:g} m {100 * lock_below:.1f} % of the time", flush=True)
    for run in range(runs):
        print(f"  uptime: {os.getloadavg()[0]:.2f}", flush=True)
        samples = live_samples(path, scenario.team_size, "0", speed, duration_s)
        live_closest, live_below, when = closest_from_samples(samples, safety)
        print(f"  live at {speed:g}x, run {run + 1}: closest {live_closest:.2f} m from the decision ticks (at "
              f"{when:.0f} s); a pair under {safety:g} m {100 * live_below:.1f} % of the time", flush=True)


def main() -> None:
    speed = float(sys.argv[1]) if len(sys.argv) > 1 else 4.0
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    with tempfile.TemporaryDirectory() as tmp:
        compare("6C (the paper's six carriers)", "6C", speed, 200.0, runs)
        compare("20 robots (16 carriers, 4 observers)", str(robots_scenario(20, Path(tmp))), speed, 200.0, runs)


if __name__ == "__main__":
    main()
