"""Experiments: many seeded trials of several scenarios, run in parallel over the machine's cores.

Trial ``k`` of every scenario uses the seed ``seed + k``, so the scenarios of one experiment meet the same
victim layouts (common random numbers: the differences between scenarios are the teams', not the luck of
the draw). A trial runs in a worker process and returns a :class:`hrt.metrics.TrialResult`; results come
back in scenario and trial order whatever the order in which they finished.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from hrt.errors import UserInputError
from hrt.executors import Executor, LocalPool, default_workers  # noqa: F401  (default_workers: kept for callers)
from hrt.metrics import Summary, TrialResult, summarise
from hrt.runner import run_trial
from hrt.scenario import Scenario

# A paper trial costs about 0.2 s of one core: ten thousand trials of a scenario are hours of work already.
MAX_TRIALS = 10_000


@dataclass(frozen=True)
class ExperimentResult:
    scenarios: list[Scenario]
    trials: int
    seed: int
    results: list[TrialResult]

    def of(self, name: str) -> list[TrialResult]:
        return [r for r in self.results if r.scenario == name]

    def summary(self, name: str, metric: str) -> Summary:
        return summarise([getattr(r, metric) for r in self.of(name)])

    def pooled_energy_per_rescued(self, name: str) -> float:
        """Total energy over total rescued of a scenario's trials: no trial is left out (inf if none rescued)."""
        trials = self.of(name)
        rescued = sum(r.rescued for r in trials)
        return sum(r.energy_percent for r in trials) / rescued if rescued else float("inf")


def _run_job(job: tuple[int, Scenario, int, int]) -> tuple[int, TrialResult]:
    order, scenario, seed, trial = job
    return order, run_trial(scenario, seed, trial)


def run_experiment(
    scenarios: list[Scenario],
    trials: int,
    seed: int = 0,
    workers: int | None = None,
    on_trial_done: Callable[[TrialResult], None] | None = None,
    executor: Executor | None = None,
) -> ExperimentResult:
    """``trials`` trials of each scenario, trial ``k`` with seed ``seed + k``, on ``executor`` (default: a local
    pool of ``workers`` processes); the results are in scenario and trial order whatever ran them."""
    check_trials(trials, seed)
    if not scenarios:
        raise UserInputError("no scenario to run")
    names = [s.name for s in scenarios]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise UserInputError(f"scenario {duplicates[0]!r} given twice")
    jobs = (
        (order, scenario, seed + trial, trial)
        for order, (scenario, trial) in enumerate((s, t) for s in scenarios for t in range(trials))
    )
    results = run_jobs(jobs, len(scenarios) * trials, executor or LocalPool(workers), on_trial_done)
    return ExperimentResult(scenarios, trials, seed, results)


def check_trials(trials: int, seed: int) -> None:
    if trials < 1:
        raise UserInputError(f"--trials must be at least 1, got {trials}")
    if trials > MAX_TRIALS:
        raise UserInputError(f"--trials must be at most {MAX_TRIALS}, got {trials}")
    if seed < 0:
        raise UserInputError(f"--seed must be >= 0 (numpy seeds are non-negative), got {seed}")


def run_jobs(
    jobs: Iterable[tuple[int, Scenario, int, int]],
    count: int,
    executor: Executor,
    on_trial_done: Callable[[TrialResult], None] | None = None,
) -> list[TrialResult]:
    """Run ``count`` jobs ``(order, scenario, seed, trial)``; the results come back in ``order``."""
    slots: list[TrialResult | None] = [None] * count
    for order, result in executor.map_unordered(_run_job, jobs, count):
        slots[order] = result
        if on_trial_done:
            on_trial_done(result)
    return [r for r in slots if r is not None]
