"""The paper's three claims about its experiment (Section V, Fig. 5), each as a verdict with a margin.

* ``rescued``: 3C3O-C > 6O > 3C3O-NC > 6C in mean rescued victims;
* ``energy``: 3C3O-C < 6C < 3C3O-NC < 6O in mean energy per rescued victim;
* ``spread``: the cooperative team 3C3O-C has the smallest relative spread (std / mean) of the rescued count.

A claim's margin is the log ratio of its closest pair: for an ordering the smallest ``log(a / b)`` over the
consecutive scenarios of the chain (greatest first), for the spread ``log(cv of the next steadiest / cv of
3C3O-C)``. It is positive exactly when the claim holds, and says by how much (0.1 is about 10 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hrt.experiment import ExperimentResult
from hrt.report import ORDERINGS

CLAIMS = ("rescued", "energy", "spread")
STEADIEST = "3C3O-C"
CHAINS = {"rescued": ORDERINGS["rescued"], "energy": ORDERINGS["energy_per_rescued"]}
METRIC = {"rescued": "rescued", "energy": "energy_per_rescued"}


@dataclass(frozen=True)
class Verdict:
    claim: str
    holds: bool
    margin: float  # log ratio of the closest pair; nan when a scenario has no finite value

    def __str__(self) -> str:
        return f"{self.claim}: {'holds' if self.holds else 'does NOT hold'} (margin {self.margin:+.3f})"


def _log_ratio(a: float, b: float) -> float:
    """``log(a / b)`` of two means (>= 0, possibly infinite: an energy per rescued victim when none was): +inf
    or -inf when only one of them is 0 or infinite (18 rescued against 0 is an order, by as far as it goes),
    nan for a tie there (0 and 0, or both infinite) and for a value that is no mean at all."""
    if math.isnan(a) or math.isnan(b) or a < 0 or b < 0:
        return math.nan
    if 0 < a < math.inf and 0 < b < math.inf:
        return math.log(a / b)
    return math.nan if a == b else (math.inf if a > b else -math.inf)


def verdicts(experiment: ExperimentResult) -> dict[str, Verdict]:
    """The three claims on one experiment (it must hold the four paper scenarios, by name)."""
    names = {s.name for s in experiment.scenarios}
    missing = set(CHAINS["rescued"]) - names
    if missing:
        raise ValueError(f"the claims need the four paper scenarios; missing {sorted(missing)}")
    out = {}
    for claim, chain in CHAINS.items():
        means = [experiment.summary(n, METRIC[claim]).mean for n in chain]
        margin = min((_log_ratio(a, b) for a, b in zip(means, means[1:])), key=lambda m: (not math.isnan(m), m))
        out[claim] = Verdict(claim, bool(margin > 0), margin)
    cv = {n: experiment.summary(n, "rescued").cv for n in names}
    others = min(v for n, v in cv.items() if n != STEADIEST)
    if cv[STEADIEST] == 0:  # the cooperative team never varied
        margin = math.inf if others > 0 else math.nan
    else:
        margin = -math.inf if others == 0 else _log_ratio(others, cv[STEADIEST])
    out["spread"] = Verdict("spread", bool(margin > 0), margin)
    return out


@dataclass(frozen=True)
class Fraction:
    """k of n maps, with its Wilson 95 % score interval (it stays inside [0, 1] and is sane at k = 0 or n)."""

    k: int
    n: int
    low: float
    high: float

    @property
    def value(self) -> float:
        return self.k / self.n if self.n else math.nan

    def __str__(self) -> str:
        return f"{self.k}/{self.n} ({100 * self.value:.0f} %, 95 % CI {100 * self.low:.0f}-{100 * self.high:.0f} %)"


def fraction(k: int, n: int, z: float = 1.959963984540054) -> Fraction:
    if n == 0:
        return Fraction(0, 0, 0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return Fraction(k, n, max(0.0, centre - half), min(1.0, centre + half))
