"""Reporting an experiment: the published results beside ours, ratios, orderings, the CSV and the figure.

The published numbers are the authors' ten trials per scenario (shipped as
``hrt/data/reference/paper_results.toml``, with its source). matplotlib is imported inside
:func:`write_figure` only, so the core stays light.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import msgspec

from hrt.experiment import ExperimentResult
from hrt.metrics import Summary, TrialResult, summarise
from hrt.scenario import Scenario, load_scenario, packaged_names

METRICS = {"rescued": "rescued", "energy_per_rescued": "energy per rescued (% of a battery)"}

# The paper's orderings (Section V, Fig. 5), as chains from greatest to smallest.
ORDERINGS = {
    "rescued": ("3C3O-C", "6O", "3C3O-NC", "6C"),
    "energy_per_rescued": ("6O", "3C3O-NC", "6C", "3C3O-C"),
}


def published() -> dict:
    text = (resources.files("hrt") / "data" / "reference" / "paper_results.toml").read_text()
    return tomllib.loads(text)


def published_summary(name: str, metric: str, scenario: Scenario | None = None) -> Summary | None:
    """The authors' trials of the paper scenario ``name``; with ``scenario``, only when it is that scenario
    (:func:`is_published`), so that a file that borrows a paper name is not shown beside the paper's numbers."""
    trials = published()["scenarios"].get(name)
    if trials is None or (scenario is not None and not is_published(scenario)):
        return None
    return summarise([float(v) for v in trials[metric]])


def is_published(scenario: Scenario) -> bool:
    """Whether ``scenario`` is the packaged paper scenario of its name, in everything but its labels and its
    duration (a shorter run of the paper's scenario is still compared with the paper, with a note)."""
    if scenario.name not in published()["scenarios"] or scenario.name not in packaged_names("scenarios"):
        return False
    paper = load_scenario(scenario.name)

    def essence(s: Scenario) -> Scenario:
        return dataclasses.replace(s, description="", map_name="", robots_name="",
                                   simulation=msgspec.structs.replace(s.simulation, duration_s=1.0))

    return essence(scenario) == essence(paper)


@dataclass(frozen=True)
class Ordering:
    metric: str
    chain: tuple[str, ...]
    ours: tuple[float, ...]
    holds: bool

    def __str__(self) -> str:
        sign = " > "
        parts = sign.join(f"{n} ({v:.1f})" for n, v in zip(self.chain, self.ours))
        return f"{METRICS[self.metric]}: {parts}: {'holds' if self.holds else 'does NOT hold'}"


def orderings(experiment: ExperimentResult) -> list[Ordering]:
    names = {s.name for s in experiment.scenarios}
    found = []
    for metric, chain in ORDERINGS.items():
        if not set(chain) <= names:
            continue
        means = tuple(experiment.summary(n, metric).mean for n in chain)
        holds = all(a > b for a, b in zip(means, means[1:]))
        found.append(Ordering(metric, chain, means, holds))
    return found


def least_spread(experiment: ExperimentResult, metric: str) -> list[str]:
    """The scenarios whose trials spread least (relative standard deviation), all of them when several share
    the smallest (a tie at zero spread, as whole rounds make on some maps); none with fewer than two trials
    (no spread to compare)."""
    if experiment.trials < 2:
        return []
    spreads = {s.name: experiment.summary(s.name, metric).cv for s in experiment.scenarios}
    finite = {n: v for n, v in spreads.items() if math.isfinite(v)}
    least = min(finite.values(), default=math.nan)
    return [n for n, v in finite.items() if v == least]


def smallest_spread(experiment: ExperimentResult, metric: str) -> str | None:
    """The one scenario whose trials spread least; None when no one scenario does (see :func:`least_spread`: a
    tie names no steadiest team, as the sweep's spread claim counts it)."""
    least = least_spread(experiment, metric)
    return least[0] if len(least) == 1 else None


def ratio_rows(experiment: ExperimentResult) -> list[tuple[str, str, float, float | None]]:
    """(metric, 'A / B', ours, published) for consecutive scenarios of each ordering."""
    rows = []
    by_name = {s.name: s for s in experiment.scenarios}
    for metric, chain in ORDERINGS.items():
        present = [n for n in chain if n in by_name]
        for a, b in zip(present, present[1:]):
            ours = _ratio(experiment.summary(a, metric).mean, experiment.summary(b, metric).mean)
            pa, pb = published_summary(a, metric, by_name[a]), published_summary(b, metric, by_name[b])
            theirs = _ratio(pa.mean, pb.mean) if pa and pb else None
            rows.append((metric, f"{a} / {b}", ours, theirs))
    return rows


def _ratio(a: float, b: float) -> float:
    return a / b if b and math.isfinite(a) and math.isfinite(b) else math.nan


def results_document(experiment: ExperimentResult) -> dict:
    """Everything the run produced, as plain JSON-ready data."""
    summaries = {}
    for scenario in experiment.scenarios:
        entry = {"team": {k.value: v for k, v in scenario.team.items()}, "cooperative": scenario.cooperative,
                 "map": scenario.map_name, "robots": scenario.robots_name}
        for metric in METRICS:
            ours = experiment.summary(scenario.name, metric)
            theirs = published_summary(scenario.name, metric, scenario)
            entry[metric] = {"ours": msgspec.to_builtins(ours) | {"cv": ours.cv},
                             "published": None if theirs is None else msgspec.to_builtins(theirs) | {"cv": theirs.cv}}
        summaries[scenario.name] = entry
    return {
        "trials": experiment.trials,
        "seed": experiment.seed,
        "duration_s": experiment.scenarios[0].simulation.duration_s,
        "summaries": summaries,
        "orderings": [{"metric": o.metric, "chain": list(o.chain), "means": list(o.ours), "holds": o.holds}
                      for o in orderings(experiment)],
        "smallest_spread": {m: smallest_spread(experiment, m) for m in METRICS},
        "ratios": [{"metric": m, "pair": p, "ours": o, "published": t} for m, p, o, t in ratio_rows(experiment)],
        "trial_results": [msgspec.to_builtins(r) for r in experiment.results],
    }


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def write_json(experiment: ExperimentResult, path: Path) -> None:
    path.write_text(json.dumps(_json_safe(results_document(experiment)), indent=2) + "\n")


def write_csv(experiment: ExperimentResult, path: Path) -> None:
    fields = list(TrialResult.__struct_fields__)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(fields)
        for result in experiment.results:
            writer.writerow([getattr(result, f) for f in fields])


def write_figure(experiment: ExperimentResult, path: Path) -> None:
    """Box plots like the paper's Fig. 5: for each scenario, our trials beside the published ones."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [s.name for s in experiment.scenarios]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, metric in zip(axes, METRICS):
        data, positions, colours = [], [], []
        for k, name in enumerate(names):
            ours = [getattr(r, metric) for r in experiment.of(name) if math.isfinite(getattr(r, metric))]
            data.append(ours)
            positions.append(3 * k)
            colours.append("tab:blue")
            theirs = published()["scenarios"].get(name, {}).get(metric)
            if theirs:
                data.append([float(v) for v in theirs])
                positions.append(3 * k + 1)
                colours.append("tab:orange")
        boxes = ax.boxplot(data, positions=positions, widths=0.8, patch_artist=True)
        for patch, colour in zip(boxes["boxes"], colours):
            patch.set_facecolor(colour)
            patch.set_alpha(0.6)
        ax.set_xticks([3 * k + 0.5 for k in range(len(names))], names)
        ax.set_title(METRICS[metric])
        ax.grid(axis="y", alpha=0.3)
    axes[0].plot([], [], "s", color="tab:blue", alpha=0.6, label=f"hrt ({experiment.trials} trials)")
    axes[0].plot([], [], "s", color="tab:orange", alpha=0.6, label="published (10 trials)")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"{experiment.scenarios[0].simulation.duration_s:g} s missions, seed {experiment.seed}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
