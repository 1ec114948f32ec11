"""How the exact battery rounds cost grows with short rounds (docs/theory.md, "Endurance": cost).

For the default profile with [mission] l_m = 200, 50, 20, 1 and 1e-6 m: the six observers' expectation by each
computation (the original recursion only where it ends within --cycles-up-to seconds of its plan's estimate),
the plan's estimates, what the search with batteries takes for every composition, and the whole `hrt theory --json`
in a subprocess (time and peak memory).

Run: .venv/bin/python bench/bench_battery_rounds.py [--cycles-up-to 30]   (numbers vary; nothing is asserted)
"""

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from hrt import theory
from hrt.battery_rounds import expected_battery_rounds, plan
from hrt.capabilities import RobotKind
from hrt.profile import parse_profile

LENGTHS_M = ("200.0", "50.0", "20.0", "1.0", "1e-6")
TEXT = (resources.files("hrt") / "data" / "profiles" / "default.toml").read_text(encoding="utf-8")


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cycles-up-to", type=float, default=30.0,
                        help="run the original recursion where its plan estimates at most this many seconds")
    args = parser.parse_args()
    kinds = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)
    for length in LENGTHS_M:
        text = TEXT.replace("l_m = 200.0 ", f"l_m = {length} ", 1)
        profile = parse_profile(text, f"l_m = {length}")
        m, robots, endurance = profile.mission, profile.robots, profile.endurance
        six = dict(zip(kinds, (0, 0, profile.team_size)))
        call = theory._battery_rounds_args(m, robots, endurance, six)
        both = plan(*call, full=True)
        print(f"l_m = {length} m: six observers, {both.n_max} rounds fit, {both.charges} charge(s), "
              f"chosen: {plan(*call).method}")
        print(f"  plan: original ~{both.cycle_work / 1e9:.3g} s {both.cycle_bytes / 1e6:.0f} MB, "
              f"convolution <= {both.convolution_work / 1e9:.3g} s {both.convolution_bytes / 1e6:.0f} MB")
        if both.cycle_work / 1e9 <= args.cycles_up_to:
            got, seconds = timed(lambda: expected_battery_rounds(*call, method="cycles"))
            print(f"  original:    {seconds * 1e3:9.1f} ms  rounds {got.rounds:.12g}")
        else:
            print("  original:    not run (estimate above --cycles-up-to)")
        got, seconds = timed(lambda: expected_battery_rounds(*call, method="convolution"))
        print(f"  convolution: {seconds * 1e3:9.1f} ms  rounds {got.rounds:.12g}")
        problem, seconds = timed(lambda: theory.rescue_mission_problem(
            m, robots, profile.team_size, profile.requirement, profile.requirement_per_round, endurance))
        print(f"  search with batteries, {len(problem.candidates)} compositions: {seconds:.2f} s")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "profile.toml"
            path.write_text(text, encoding="utf-8")
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            out, seconds = timed(lambda: subprocess.run(
                [sys.executable, "-m", "hrt.cli", "theory", "--profile", str(path), "--json"], capture_output=True))
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            print(f"  hrt theory --json: {seconds:.2f} s, exit {out.returncode}, peak "
                  f"{max(peak, before) / 1024:.0f} MB (the largest child so far)")


if __name__ == "__main__":
    main()
