"""Time for the needs arbiter to form teams again after a robot fails: 50 robots and 10 people (target <= 20 ms),
and 1000 robots and 100 people.

Every person has an open request (carry, supplies, escort, scout in turn); the arbiter first forms every team,
then a robot that serves a request fails and the arbiter decides again (the request's team formed anew, the
utility teams formed without the robot). The figure is the median of several repeats of that second decision.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hrt.arbiter import HUMAN_REQUEST, Arbiter, MissionModel, RobotTable, Task  # noqa: E402
from hrt.capabilities import Capability, RobotKind  # noqa: E402
from hrt.team_formation import Candidate  # noqa: E402
from hrt.world import Rect  # noqa: E402

KINDS = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)
SPEC = {RobotKind.CARRIER: (2.0, 8, 0, 1.5, 0.0045), RobotKind.SUPPLIER: (2.0, 0, 4, 2.0, 0.003),
        RobotKind.OBSERVER: (5.0, 1, 0, 500.0, 0.0015)}  # speed, room, resources, sensing, energy per m


def setup(robots: int, people: int, rng: np.random.Generator):
    kinds = [KINDS[i % 3] for i in range(robots)]
    ids = [f"{k.value[0]}{i:04d}" for i, k in enumerate(kinds)]
    xy = np.column_stack([rng.uniform(-40, 40, robots), rng.uniform(-10, 80, robots)])
    table = RobotTable(ids=ids, kinds=kinds, xy=xy, energy=rng.uniform(0.3, 1.0, robots),
                       speed_m_s=np.array([SPEC[k][0] for k in kinds]), room=np.array([SPEC[k][1] for k in kinds], float),
                       resources=np.array([SPEC[k][2] for k in kinds], float),
                       sensing_m=np.array([SPEC[k][3] for k in kinds]), energy_per_m=np.array([SPEC[k][4] for k in kinds]),
                       alive=np.ones(robots, bool), linked=np.ones(robots, bool), free=np.ones(robots, bool))
    area = Rect(-25, 25, 30, 70)
    tasks = []
    for h in range(people):
        site = (float(rng.uniform(-25, 25)), float(rng.uniform(30, 70)))
        kind = ("carry", "supplies", "escort", "scout")[h % 4]
        requirement = {"carry": {"capacity": 1}, "supplies": {"resources": 1}, "escort": {"speed_m_s": 1.2}, "scout": {}}[kind]
        tasks.append(Task(f"r{h}", HUMAN_REQUEST, kind, f"h{h}", site, requirement, victim=h if kind == "carry" else None,
                          zone=Rect(site[0] - 5, site[0] + 5, site[1] - 5, site[1] + 5) if kind == "scout" else None))
    model = MissionModel(n_obstacles=10, c_m=1.0, t_c_s=2.0, e_c_fraction=0.001, charger_xy=(0.0, -6.0),
                         shelter_xy=(0.0, 0.0), rescue_area=area, duration_s=300.0, cooperative=True)
    caps = {k: Capability(SPEC[k][0], 50.0, SPEC[k][3], 1.0, SPEC[k][2], SPEC[k][1]) for k in KINDS}
    candidates = [Candidate(r, k, SPEC[k][3], float(p[0]), float(p[1])) for r, k, p in zip(ids, kinds, xy)]
    return table, tasks, model, caps, candidates


def reform_ms(robots: int, people: int, repeats: int) -> tuple[float, float, int]:
    times, first = [], []
    for k in range(repeats):
        table, tasks, model, caps, candidates = setup(robots, people, np.random.default_rng(k))
        arbiter = Arbiter(model, candidates, caps)
        start = time.perf_counter()
        arbiter.decide(0.0, table, tasks, "start")
        first.append(time.perf_counter() - start)
        victim = next(team[0] for team in arbiter.teams.values())
        table.alive = table.alive.copy()
        table.alive[table.index[victim]] = False
        start = time.perf_counter()
        decision = arbiter.decide(10.0, table, tasks, "failure")
        times.append(time.perf_counter() - start)
    served = len(arbiter.teams)
    return statistics.median(times) * 1000, statistics.median(first) * 1000, served


def main() -> None:
    for robots, people, repeats, target in ((50, 10, 21, 20.0), (1000, 100, 5, None)):
        ms, first_ms, served = reform_ms(robots, people, repeats)
        goal = f" (target <= {target:g} ms: {'met' if ms <= target else 'NOT met'})" if target else ""
        print(f"{robots} robots, {people} people: re-forming after a failure {ms:.1f} ms median of {repeats}{goal}; "
              f"first forming {first_ms:.1f} ms; {served} of {people} requests with a team")


if __name__ == "__main__":
    main()
