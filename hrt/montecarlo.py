"""A seeded Monte Carlo of the paper's stochastic round model, to check its closed forms.

A team does rounds back to back from time 0: each round is a trip ``T = 2l/v + 2 t_c X`` with
``X ~ Poisson(c n / sen)`` obstacles met (the paper's label ``time``), then the rescue, which takes one unit
of time (:data:`hrt.theory.TACKLING_TIME_S`). Only rounds finished by the horizon ``t_n`` count. Each mission
sample is independent; all samples are drawn in numpy blocks (10-25 million rounds a second on one core).

Next to the estimate it reports two closed forms for the expected number of rounds:

* the paper's ``t_n (1 - e^-lam) / lam`` with ``lam = E[T]`` (label ``time3``), which is ``t_n E[1/(T+1)]``
  when ``T`` itself is ``Poisson(lam)``;
* the renewal estimate ``t_n / E[T+1]`` (elementary renewal theorem). It is exact up to an end effect of less
  than one round: by Wald's identity ``E[N] >= t_n/mu - 1`` and by Lorden's inequality
  ``E[N] <= t_n/mu + Var(T)/mu^2``, with ``mu = E[T+1]``. Those two bounds are reported too, and the Monte
  Carlo agrees with the renewal estimate when its confidence interval meets them.

The paper's form overestimates the rounds by the factor ``(1+lam)(1-e^-lam)/lam`` over renewal: nothing at
lam -> 0, about 30 % near lam = 2, and ``~1/lam`` for long rounds (lam is in seconds, so for robots that need
minutes per round the two agree within a percent). :func:`sweep` shows it for a range of lam with ``T``
exactly Poisson(lam), the case the paper's derivation assumes.

Energy is accounted per round here (every finished round costs ``e_t + 2 X e_c`` plus ``e_r`` per victim),
whereas the paper's formula counts ``e_t`` and the obstacle term once per mission; the comparison shows the gap.
The same missions are also charged the paper's way (``paper_accounting_j``), which must meet its closed form
wherever the rounds do. :func:`simulate_with_recharges` adds the batteries: rounds lost to recharging, and each
robot charged for its own kind's travel (:func:`hrt.theory.with_endurance` is its closed form).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt.theory import TACKLING_TIME_S, Mission, expected_rounds

Z_95 = 1.959963984540054  # two-sided 95 % normal quantile
MAX_BLOCK_ELEMENTS = 2_000_000  # cap on samples x rounds drawn at once (about 16 MB of int64)


@dataclass(frozen=True, slots=True)
class RoundModel:
    """The random round of one team: T = travel_s + 2 t_c X, X ~ Poisson(encounters_per_leg)."""

    travel_s: float  # 2l/v
    t_c_s: float
    encounters_per_leg: float  # c n / sen
    t_n_s: float

    @property
    def lam_s(self) -> float:
        """The paper's lambda: E[T]."""
        return self.travel_s + 2 * self.t_c_s * self.encounters_per_leg

    @property
    def mean_round_s(self) -> float:
        """mu = E[T + 1]."""
        return self.lam_s + TACKLING_TIME_S

    @property
    def round_variance_s2(self) -> float:
        """Var(T + 1) = (2 t_c)^2 Var(X) = 4 t_c^2 lambda_X."""
        return 4 * self.t_c_s**2 * self.encounters_per_leg


@dataclass(frozen=True, slots=True)
class Estimate:
    mean: float
    ci_low: float  # 95 % confidence interval of the mean (normal approximation)
    ci_high: float

    @classmethod
    def of(cls, values: np.ndarray) -> "Estimate":
        mean = float(values.mean())
        half = Z_95 * float(values.std(ddof=1)) / math.sqrt(values.size) if values.size > 1 else math.inf
        return cls(mean, mean - half, mean + half)


@dataclass(frozen=True, slots=True)
class RoundsCheck:
    """The Monte Carlo count of rounds beside the two closed forms."""

    lam_s: float
    mc: Estimate
    paper: float  # t_n (1 - e^-lam) / lam
    renewal: float  # t_n / E[T + 1]
    renewal_low: float  # Wald: E[N] >= t_n/mu - 1
    renewal_high: float  # Lorden: E[N] <= t_n/mu + Var/mu^2

    @property
    def agrees_with_renewal(self) -> bool:
        return self.mc.ci_low <= self.renewal_high and self.mc.ci_high >= self.renewal_low

    @property
    def agrees_with_paper(self) -> bool:
        return self.mc.ci_low <= self.paper <= self.mc.ci_high

    @property
    def paper_error(self) -> float:
        """(paper - Monte Carlo) / Monte Carlo; inf when the Monte Carlo finished no round."""
        return (self.paper - self.mc.mean) / self.mc.mean if self.mc.mean > 0 else math.inf


@dataclass(frozen=True, slots=True)
class MissionSamples:
    rounds: np.ndarray  # finished rounds per mission sample
    encounters: np.ndarray  # obstacles met over the finished rounds (X counted once per leg: 2X a round)


def simulate(model: RoundModel, samples: int, rng: np.random.Generator) -> MissionSamples:
    """Draw ``samples`` independent missions of back-to-back rounds up to the horizon ``t_n``."""
    if samples < 2:
        raise ValueError(f"samples must be >= 2, got {samples}")
    fixed_s = model.travel_s + TACKLING_TIME_S  # > 0, so every round takes time and the loop ends
    rounds = np.zeros(samples, dtype=np.int64)
    encounters = np.zeros(samples, dtype=np.int64)
    elapsed = np.zeros(samples)
    active = np.arange(samples)
    expected = model.t_n_s / model.mean_round_s
    block = int(min(max(8, math.ceil(1.2 * expected + 4 * math.sqrt(expected) + 8)), max(8, MAX_BLOCK_ELEMENTS // samples)))
    while active.size:
        x = rng.poisson(model.encounters_per_leg, size=(active.size, block))
        finish = elapsed[active, None] + np.cumsum(fixed_s + 2 * model.t_c_s * x, axis=1)
        done = finish <= model.t_n_s  # a prefix of each row, because finish times increase
        rounds[active] += done.sum(axis=1)
        encounters[active] += np.where(done, x, 0).sum(axis=1)
        elapsed[active] = finish[:, -1]
        active = active[finish[:, -1] <= model.t_n_s]
    return MissionSamples(rounds, encounters)


def check_rounds(model: RoundModel, samples: int, rng: np.random.Generator) -> tuple[RoundsCheck, MissionSamples]:
    drawn = simulate(model, samples, rng)
    mu = model.mean_round_s
    renewal = model.t_n_s / mu
    check = RoundsCheck(
        lam_s=model.lam_s,
        mc=Estimate.of(drawn.rounds.astype(float)),
        paper=expected_rounds(model.t_n_s, model.lam_s),
        renewal=renewal,
        renewal_low=max(0.0, renewal - 1),
        renewal_high=renewal + model.round_variance_s2 / mu**2,
    )
    return check, drawn


@dataclass(frozen=True, slots=True)
class TeamCheck:
    """Monte Carlo of one team: rounds, rescued victims and energy, with the paper's closed forms beside."""

    rounds: RoundsCheck
    utility: Estimate  # rescued victims = finished rounds x rescued per round
    energy_j: Estimate  # per-round accounting: rounds x e_t + 2 X e_c per round + victims x e_r
    paper_utility: float
    paper_energy_j: float  # e_t + 2 lambda_X e_c + E[U] e_r, counted once as the paper does
    paper_accounting_j: Estimate  # the same missions charged as the paper does: e_t + 2 X e_c once, e_r per victim


def check_team(mission: Mission, model: RoundModel, rescued_per_round: float, samples: int, rng: np.random.Generator) -> TeamCheck:
    rounds, drawn = check_rounds(model, samples, rng)
    utility = drawn.rounds * rescued_per_round
    energy = drawn.rounds * mission.e_t_j + 2 * drawn.encounters * mission.e_c_j + utility * mission.e_r_j
    paper_utility = rounds.paper * rescued_per_round
    paper_energy = mission.e_t_j + 2 * model.encounters_per_leg * mission.e_c_j + paper_utility * mission.e_r_j
    leg = rng.poisson(model.encounters_per_leg, size=samples)  # the obstacles of one leg, counted once (label eng_cso)
    accounting = mission.e_t_j + 2 * leg * mission.e_c_j + utility * mission.e_r_j
    return TeamCheck(rounds, Estimate.of(utility.astype(float)), Estimate.of(energy.astype(float)), paper_utility,
                     paper_energy, Estimate.of(accounting.astype(float)))


SWEEP_LAMBDAS_S = (0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 50.0)
# The sweep's horizon is the mission's, capped here so its cost (rounds drawn) does not grow with a long mission.
# The paper's relative error does not depend on the horizon, only the end effect of under one round does.
SWEEP_MAX_HORIZON_S = 3600.0


def sweep_horizon(t_n_s: float) -> float:
    return min(t_n_s, SWEEP_MAX_HORIZON_S)


def sweep(lambdas_s: tuple[float, ...], t_n_s: float, samples: int, seed: int) -> list[RoundsCheck]:
    """Rounds for T exactly Poisson(lam) (no travel, 2 t_c = 1 s): the paper's assumption made true.

    What is left between the paper's form and the Monte Carlo is then only E[t_n/(T+1)] versus the renewal
    count of rounds. Each lam gets its own random stream, so adding one does not change the others.
    """
    checks = []
    for index, lam in enumerate(lambdas_s):
        model = RoundModel(travel_s=0.0, t_c_s=0.5, encounters_per_leg=lam, t_n_s=t_n_s)
        check, _ = check_rounds(model, samples, stream(seed, "sweep", index))
        checks.append(check)
    return checks


def stream(seed: int, purpose: str, index: int) -> np.random.Generator:
    """An independent, reproducible random stream for one (purpose, index) of a run seeded with ``seed``."""
    tag = sum(ord(ch) << (8 * i) for i, ch in enumerate(purpose[:8]))
    return np.random.default_rng([seed, tag, index])


# --- endurance: rounds lost to recharging, and the two energy accountings ---------------------------------------


@dataclass(frozen=True, slots=True)
class EnduranceSamples:
    rounds: np.ndarray  # finished rounds per mission sample
    recharges: np.ndarray  # recharges followed by a finished round
    energy_j: np.ndarray  # per round, per robot, per kind, plus e_r per rescued victim
    paper_energy_j: np.ndarray  # the paper's accounting: e_t + 2 X e_c once per mission, plus e_r per rescued victim


def simulate_with_recharges(
    model: RoundModel,
    robots: list[tuple[int, float, float]],  # per kind in the team: (count, pack J, travel J per round trip)
    e_c_j: float,
    recharge_s: float,
    rescued_per_round: float,
    e_t_j: float,
    e_r_j: float,
    samples: int,
    rng: np.random.Generator,
) -> EnduranceSamples:
    """Missions of rounds with batteries: before each round (its obstacles X drawn), a team whose member could not
    finish it on what it has left recharges first (all of it, ``recharge_s``); a round that needs more than a
    full pack is never started. Each robot of a kind spends its travel plus ``2 X e_c`` a round.

    Beside it, the same missions under the paper's accounting (label ``eng_cso``): ``e_t`` and the obstacle term
    once per mission (``2 X e_c`` with X the obstacles of one leg), plus ``e_r`` per rescued victim."""
    if samples < 2:
        raise ValueError(f"samples must be >= 2, got {samples}")
    counts = np.array([c for c, _, _ in robots], dtype=float)
    pack = np.array([p for _, p, _ in robots], dtype=float)
    travel = np.array([t for _, _, t in robots], dtype=float)
    left = np.tile(pack, (samples, 1))
    elapsed = np.zeros(samples)
    rounds = np.zeros(samples, dtype=np.int64)
    recharges = np.zeros(samples, dtype=np.int64)
    energy = np.zeros(samples)
    active = np.ones(samples, dtype=bool)
    fixed_s = model.travel_s + TACKLING_TIME_S
    while active.any():
        x = rng.poisson(model.encounters_per_leg, size=samples)
        need = travel[None, :] + 2 * x[:, None] * e_c_j  # per robot of each kind
        possible = (need <= pack[None, :]).all(axis=1)
        short = (need > left).any(axis=1)
        finish = elapsed + np.where(short, recharge_s, 0.0) + fixed_s + 2 * model.t_c_s * x
        done = active & possible & (finish <= model.t_n_s)
        left = np.where((done & short)[:, None], pack[None, :], left)
        left = np.where(done[:, None], left - need, left)
        rounds += done
        recharges += done & short
        energy += np.where(done, need @ counts, 0.0)
        elapsed = np.where(done, finish, elapsed)
        active = done
    utility = rounds * rescued_per_round
    leg = rng.poisson(model.encounters_per_leg, size=samples)
    return EnduranceSamples(rounds, recharges, energy + utility * e_r_j, e_t_j + 2 * leg * e_c_j + utility * e_r_j)
