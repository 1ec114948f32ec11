"""A sweep: the paper's experiment on many maps of a family, and how firm each of its claims is.

Map ``k`` of a sweep is :func:`hrt.mapfamily.draw_map` ``(family, k, seed)``; on it the family's scenarios run
``trials`` trials each, trial ``t`` with seed ``seed + k * trials + t`` (the scenarios of one map meet the same
victim layouts, as in one experiment; different maps meet different ones). Every trial of every map goes to one
executor, so a local pool or a Dask cluster is kept busy across maps, and the results do not depend on which.

For each claim (:mod:`hrt.claims`) the sweep reports the fraction of maps where it holds, with its 95 % interval,
and how its margin goes with each drawn parameter: Spearman's rank correlation over the maps (the ranks are
computed here, ties averaged), which says which way a parameter pushes a claim, not how surely.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hrt.claims import CLAIMS, Fraction, Verdict, fraction, verdicts
from hrt.errors import UserInputError
from hrt.executors import Executor, LocalPool
from hrt.experiment import ExperimentResult, check_trials, run_jobs
from hrt.mapfamily import PARAMETERS, MapDraw, MapFamily, draw_map, scenarios_on
from hrt.metrics import TrialResult

MAX_MAPS = 1000


@dataclass(frozen=True)
class MapResult:
    draw: MapDraw
    experiment: ExperimentResult
    verdicts: dict[str, Verdict]


@dataclass(frozen=True)
class SweepResult:
    family: MapFamily
    maps: list[MapResult]
    trials: int
    seed: int
    duration_s: float

    def holds(self, claim: str) -> Fraction:
        return fraction(sum(m.verdicts[claim].holds for m in self.maps), len(self.maps))

    def all_hold(self) -> Fraction:
        return fraction(sum(all(v.holds for v in m.verdicts.values()) for m in self.maps), len(self.maps))

    def dependence(self, claim: str, parameter: str) -> float:
        """Spearman's rank correlation of a claim's margin with a drawn parameter over the maps (nan if constant)."""
        margins = [m.verdicts[claim].margin for m in self.maps]
        values = [m.draw.parameters()[parameter] for m in self.maps]
        keep = [i for i, v in enumerate(margins) if not math.isnan(v)]
        return spearman([values[i] for i in keep], [margins[i] for i in keep])


def _ranks(values: list[float]) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    order = np.argsort(a, kind="stable")
    ranks = np.empty(len(a))
    ranks[order] = np.arange(len(a), dtype=float)
    for value in np.unique(a):  # ties share their mean rank
        tied = a == value
        ranks[tied] = ranks[tied].mean()
    return ranks


def spearman(x: list[float], y: list[float]) -> float:
    if len(x) < 3:
        return math.nan
    rx, ry = _ranks(x), _ranks(np.clip(y, -1e300, 1e300).tolist())
    if rx.std() == 0 or ry.std() == 0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


def run_sweep(
    family: MapFamily,
    maps: int,
    trials: int,
    seed: int = 0,
    duration_s: float | None = None,
    executor: Executor | None = None,
    on_trial_done: Callable[[TrialResult], None] | None = None,
) -> SweepResult:
    check_trials(trials, seed)
    if not 1 <= maps <= MAX_MAPS:
        raise UserInputError(f"--maps must be between 1 and {MAX_MAPS}, got {maps}")
    draws = [draw_map(family, k, seed) for k in range(maps)]
    laid = [scenarios_on(draw, family, duration_s) for draw in draws]
    per_map = len(family.scenarios) * trials
    jobs = (
        (k * per_map + j * trials + t, scenario, seed + k * trials + t, t)
        for k, scenarios in enumerate(laid)
        for j, scenario in enumerate(scenarios)
        for t in range(trials)
    )
    results = run_jobs(jobs, maps * per_map, executor or LocalPool(), on_trial_done)
    out = []
    for k, (draw, scenarios) in enumerate(zip(draws, laid)):
        experiment = ExperimentResult(scenarios, trials, seed + k * trials, results[k * per_map:(k + 1) * per_map])
        out.append(MapResult(draw, experiment, verdicts(experiment)))
    return SweepResult(family, out, trials, seed, laid[0][0].simulation.duration_s)


# --- outputs ---------------------------------------------------------------------------------------------------


def document(sweep: SweepResult) -> dict:
    """The sweep as plain JSON-ready data: per claim the fraction and dependences, per map its draw and verdicts."""
    def finite(value: float) -> float | None:
        return value if math.isfinite(value) else None

    return {
        "family": sweep.family.name,
        "maps": len(sweep.maps),
        "trials": sweep.trials,
        "seed": sweep.seed,
        "duration_s": sweep.duration_s,
        "claims": {
            claim: {"holds": sweep.holds(claim).k, "of": len(sweep.maps), "fraction": sweep.holds(claim).value,
                    "ci95": [sweep.holds(claim).low, sweep.holds(claim).high],
                    "spearman": {p: finite(sweep.dependence(claim, p)) for p in PARAMETERS}}
            for claim in CLAIMS
        } | {"all": {"holds": sweep.all_hold().k, "of": len(sweep.maps), "fraction": sweep.all_hold().value,
                     "ci95": [sweep.all_hold().low, sweep.all_hold().high]}},
        "per_map": [
            {"map": m.draw.name, "sites": [list(s) for s in m.draw.sites], "parameters": m.draw.parameters(),
             "verdicts": {c: {"holds": v.holds, "margin": finite(v.margin)} for c, v in m.verdicts.items()},
             "means": {s.name: {"rescued": m.experiment.summary(s.name, "rescued").mean,
                                "energy_per_rescued": finite(m.experiment.summary(s.name, "energy_per_rescued").mean),
                                "rescued_cv": finite(m.experiment.summary(s.name, "rescued").cv)}
                       for s in m.experiment.scenarios}}
            for m in sweep.maps
        ],
    }


def write_csv(sweep: SweepResult, path) -> None:
    """One row per map: its parameters, each claim's verdict and margin."""
    import csv

    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["map", *PARAMETERS, *(f"{c}_{x}" for c in CLAIMS for x in ("holds", "margin"))])
        for m in sweep.maps:
            p = m.draw.parameters()
            writer.writerow([m.draw.name, *(p[name] for name in PARAMETERS),
                             *(x for c in CLAIMS for x in (m.verdicts[c].holds, round(m.verdicts[c].margin, 6)))])


def write_figure(sweep: SweepResult, path) -> None:
    """Each claim's margin against each drawn parameter, one dot per map (above the line: the claim holds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(CLAIMS), len(PARAMETERS), figsize=(2.6 * len(PARAMETERS), 2.3 * len(CLAIMS)),
                             sharey="row", squeeze=False)
    for row, claim in enumerate(CLAIMS):
        margins = np.array([m.verdicts[claim].margin for m in sweep.maps])
        shown = np.clip(margins, -2, 2)
        colours = np.where(margins > 0, "tab:green", "tab:red")
        for col, parameter in enumerate(PARAMETERS):
            ax = axes[row][col]
            values = [m.draw.parameters()[parameter] for m in sweep.maps]
            ax.axhline(0.0, color="grey", lw=0.8)
            ax.scatter(values, shown, c=colours, s=14)
            rho = sweep.dependence(claim, parameter)
            ax.set_title(f"ρ = {rho:+.2f}" if math.isfinite(rho) else "ρ = n/a", fontsize=8)
            if row == len(CLAIMS) - 1:
                ax.set_xlabel(parameter, fontsize=8)
            if col == 0:
                ax.set_ylabel(f"{claim}: margin\n(holds {sweep.holds(claim).k}/{len(sweep.maps)})", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(f"family {sweep.family.name}: {len(sweep.maps)} maps x {sweep.trials} trials x "
                 f"{sweep.duration_s:g} s, seed {sweep.seed}; margin = log ratio of the closest pair", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
