"""Benchmark of the rescue simulation: prints wall times and rates (no thresholds; read the numbers).

1. The paper's experiment: 4 scenarios x 10 trials x 300 simulated s, in parallel over the cores, three
   times; the median is the figure (target on a 2-core machine: at most 3 s).
2. The scaling table: 6, 100, 300, 1000 and 3000 robots for 300 simulated s each, in one process: wall time,
   real-time factor and wall time per robot-step (one robot advanced by one physics step, its share of the
   decisions included). The 6-robot row is the paper's 3C3O-C on its map; the 1000-robot row is the packaged
   ``large`` scenario (target: at least 20x real time); 100, 300 and 3000 robots keep its mix of kinds (40 %
   carriers, 10 % suppliers, 50 % observers), its map and two victims per robot in one building per 25
   robots; 3000 robots get a shelter and a charging place with 3000 berths each, rows of 100 at 3.2 m
   (target: at least 5x real time).

Usage: python bench/bench_experiment.py [--quick] [--sizes 6,100,...] [--no-paper]
   --quick: 60 simulated s per row of the table instead of 300.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from hrt.experiment import default_workers, run_experiment
from hrt.runner import Trial
from hrt.scenario import PAPER_SCENARIOS, Scenario, load_scenario, parse_scenario

SIZES = (6, 100, 300, 1000, 3000)
MIX = (("carrier", 0.4), ("supplier", 0.1), ("observer", 0.5))  # the large scenario's team

# 3000 berths at the shelter and at the charging place: rows of 100, 3.2 m apart (still more than twice the
# safety distance), so that the charging place keeps the large map's position and every observer still
# sees the whole rescue area from its berths (then it needs no sensing of its own)
WIDE_BERTHS = """
[map.world.shelter]
berth_spacing_m = 3.2
berths_per_row = 100
rows = 30
radius_m = 190.0
[map.world.charger]
berth_spacing_m = 3.2
berths_per_row = 100
rows = 30
radius_m = 190.0
"""


def load() -> str:
    if not hasattr(os, "getloadavg"):
        return "load unknown"
    one, five, _ = os.getloadavg()
    return f"load average {one:.1f} (1 min) {five:.1f} (5 min) on {os.cpu_count()} cpu(s)"


def paper_experiment(runs: int = 3) -> None:
    scenarios = [load_scenario(n) for n in PAPER_SCENARIOS]
    workers = default_workers()
    walls = []
    for _ in range(runs):
        start = time.perf_counter()
        experiment = run_experiment(scenarios, trials=10, seed=0, workers=workers)
        walls.append(time.perf_counter() - start)
    wall_s = statistics.median(walls)
    simulated_s = sum(s.simulation.duration_s for s in scenarios) * 10
    print(f"paper experiment: 4 scenarios x 10 trials x 300 s on {workers} worker(s): median {wall_s:.2f} s wall "
          f"of {runs} runs ({', '.join(f'{w:.2f}' for w in walls)}); {simulated_s / wall_s:.0f}x faster than "
          f"real time; target <= 3 s")
    for name in PAPER_SCENARIOS:
        r = experiment.summary(name, "rescued")
        e = experiment.summary(name, "energy_per_rescued")
        print(f"  {name:8s} rescued {r.mean:6.1f} +- {r.std:4.1f}   energy/rescued {e.mean:5.2f} +- {e.std:4.2f}")


def scaled_scenario(robots: int, duration_s: float) -> Scenario:
    if robots == 1000:
        return load_scenario("large").with_duration(duration_s)
    if robots == 6:
        return load_scenario("3C3O-C").with_duration(duration_s)
    counts = {kind: max(1, round(robots * share)) for kind, share in MIX}
    counts["observer"] = robots - counts["carrier"] - counts["supplier"]
    team = "\n".join(f"{kind} = {count}" for kind, count in counts.items())
    text = f"""
name = "large-{robots}"
robots = "paper"
cooperative = true
[team]
{team}
[map]
base = "large"
[map.world]
victims = {2 * robots}
victim_clusters = {max(1, robots // 25)}
{WIDE_BERTHS if robots > 1000 else ""}
"""
    return parse_scenario(text, f"bench scenario of {robots} robots").with_duration(duration_s)


def scaling_row(robots: int, duration_s: float) -> None:
    scenario = scaled_scenario(robots, duration_s)
    start = time.perf_counter()
    trial = Trial(scenario, seed=0)
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    result = trial.run()
    run_s = time.perf_counter() - start
    sim = scenario.simulation
    robot_steps = len(trial.fleet) * round(sim.duration_s / sim.physics_dt_s)
    print(f"{len(trial.fleet):>7d} {run_s:>9.2f} {sim.duration_s / run_s:>9.1f}x {1e6 * run_s / robot_steps:>9.1f}"
          f" {build_s:>8.2f} {result.rescued:>8d} {result.min_separation_m:>8.2f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="60 simulated s per row of the table")
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)), help="robot counts of the table")
    parser.add_argument("--no-paper", action="store_true", help="skip the paper experiment")
    args = parser.parse_args()
    print(f"python {sys.version.split()[0]}, {load()}")
    if not args.no_paper:
        paper_experiment()
    duration_s = 60.0 if args.quick else 300.0
    print(f"scaling: one trial of {duration_s:g} simulated s per row, one process "
          f"(physics 4 Hz, decisions 2 Hz; targets: 1000 robots >= 20x, 3000 robots >= 5x real time)")
    print(f"{'robots':>7s} {'wall s':>9s} {'real time':>10s} {'us/step':>9s} {'build s':>8s} {'rescued':>8s} "
          f"{'closest':>8s}")
    for robots in (int(s) for s in args.sizes.split(",")):
        scaling_row(robots, duration_s)
    print(load())


if __name__ == "__main__":
    main()
