"""The expected rounds of a team with batteries, exactly: the closed form of :func:`hrt.theory.with_endurance`.

The round model of Section IV with each member's battery (``docs/theory.md``, "Endurance"): round ``i`` meets
``X_i ~ Poisson(lam)`` obstacles on each leg, lasts ``fixed_s + step_s X_i`` seconds (``fixed_s = 2l/v + 1``,
``step_s = 2 t_c``) and costs a robot of kind K ``travel_K + 2 e_c X_i`` joules. Before a round (its obstacles
known) a team whose member could not finish it on what it has left recharges first, all of it, ``recharge_s``;
a round that needs more than a full pack is never started, and neither is any round after it. Only rounds
finished by ``t_n`` count. This is what :func:`hrt.montecarlo.simulate_with_recharges` draws.

Taking every round at its mean (``floor(t_n / E[T+1])`` rounds, ``floor(pack / E[need])`` on a charge) is
not the expectation of that process: the count of finished rounds is a floor of random sums, and its mean is
not the floor of the mean (six suppliers of the default profile: 10 rounds at the mean round, 9.52 expected).
The expectation is computed here instead, by these facts:

* a cycle is the rounds on one charge. With ``s_j`` the obstacles of the first ``j`` rounds of a cycle, the
  team can do its ``j``-th round on that charge iff ``s_j <= b_j = min_K floor((pack_K - j travel_K) / 2e_c)``.
  As ``b_j`` decreases in ``j`` and ``s_j`` increases, reaching round ``j`` of a cycle depends on ``s_j``
  alone, and ``s_j - x ~ Poisson((j-1) lam)`` given the cycle's first round ``x``;
* round ``n`` of a mission with ``r`` recharges so far and ``S_n`` obstacles ends at
  ``n fixed_s + step_s S_n + r recharge_s``, which grows with ``n``: it counts iff that is ``<= t_n``;
* a cycle starts with the round that did not fit in the last one (its ``x`` is known, and large), so the
  state at a cycle's start is (rounds before, obstacles before, ``x``), a Markov chain over cycles with
  Poisson transition weights. Cycles that cannot finish a round by ``t_n`` are dropped.

Sums are over Poisson probabilities truncated where their tails fall below :data:`TAIL`, and cycle starts less
likely than 1e-15 are dropped: what is left out is at most that probability times the rounds that fit in t_n,
far below any Monte Carlo's resolution (tests/test_battery_rounds.py: a brute-force recursion agrees to 1e-9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.special import gammaln, xlogy

TAIL = 1e-16  # Poisson tail left out of the sums
_EPS = 1e-9  # tolerance on the floors (equality counts as fitting, as in the Monte Carlo)
_DROP = 1e-15  # cycle starts less likely than this are dropped (each could add at most n_max rounds)


@dataclass(frozen=True, slots=True)
class BatteryRounds:
    rounds: float  # E[N]: rounds finished by t_n
    recharges: float  # E[recharges followed by a finished round]
    obstacles: float  # E[X_1 + ... + X_N]: obstacles met on one leg, summed over the finished rounds


def poisson_top(mean: float) -> int:
    """A count a Poisson(mean) variable exceeds with probability below :data:`TAIL`, by Bernstein's inequality:
    its cumulant generating function is at most that of a sub-gamma variable of variance ``mean`` and scale 1/3, so
    P(X > mean + t) <= exp(-t^2 / (2 (mean + t/3))) (Boucheron, Lugosi, Massart, "Concentration Inequalities",
    2013, sec. 2.4), and t solves t^2 = 2 L (mean + t/3) with L = ln(1/TAIL)."""
    if mean <= 0:
        return 0
    log_tail = -math.log(TAIL)
    return int(math.ceil(mean + log_tail / 3 + math.sqrt(log_tail**2 / 9 + 2 * log_tail * mean)))


def obstacle_caps(packs_j: Sequence[float], travel_j: Sequence[float], e_c_j: float, rounds: int) -> np.ndarray:
    """``b_j`` for j = 0..rounds+1: the most obstacles (per leg, summed) the first j rounds of a charge may meet so
    that every member still finishes them; -1 where even none would be too many."""
    j = np.arange(rounds + 2, dtype=float)
    left = np.min([p - j * t for p, t in zip(packs_j, travel_j)], axis=0)  # the scarcest member after j rounds
    if e_c_j > 0:
        caps = np.floor(left / (2 * e_c_j) + _EPS)
    else:
        caps = np.where(left >= -_EPS * max(packs_j), np.iinfo(np.int32).max, -1)
    return np.maximum(caps, -1).astype(np.int64)


def expected_battery_rounds(
    fixed_s: float,
    step_s: float,
    lam: float,
    t_n_s: float,
    recharge_s: float,
    packs_j: Sequence[float],
    travel_j: Sequence[float],
    e_c_j: float,
) -> BatteryRounds:
    """E[rounds], E[recharges] and E[obstacles] of the process described in the module docstring.

    ``packs_j`` and ``travel_j`` are per kind in the team: a full pack and one robot's travel energy a round.
    """
    if not fixed_s > 0:
        raise ValueError(f"a round must take time, got fixed_s = {fixed_s}")
    n_max = int(math.floor(t_n_s / fixed_s + _EPS))  # rounds that fit with no obstacle and no recharge
    caps = obstacle_caps(packs_j, travel_j, e_c_j, n_max)
    if n_max < 1 or caps[1] < 0:
        return BatteryRounds(0.0, 0.0, 0.0)
    per_charge = int(np.max(np.nonzero(caps >= 0)[0]))  # most rounds on one charge (with no obstacle)
    a_max = min(per_charge, n_max)

    # the obstacles: all the rounds together meet at most s_max (by the horizon, or the Poisson tail)
    tail_total = poisson_top(n_max * lam)
    s_max = tail_total if step_s <= 0 else min(tail_total, max(0, int(math.floor((t_n_s - fixed_s) / step_s + _EPS))))
    x_max = min(s_max, int(caps[1]), poisson_top(lam))
    k = np.arange(s_max + 1)
    mean = np.arange(a_max + 1)[:, None] * lam
    pmf = np.exp(xlogy(k[None, :], mean) - mean - gammaln(k[None, :] + 1))  # pmf[i, v] = P(Poisson(i lam) = v)
    cdf = np.concatenate([np.zeros((a_max + 1, 1)), np.cumsum(pmf, axis=1)], axis=1)  # cdf[i, v+1] = P(<= v)
    x = np.arange(x_max + 1)
    p_x = pmf[1, : x_max + 1]
    s0 = np.arange(s_max + 1)

    # what does not depend on where a cycle starts: for a cycle of a rounds that began with x obstacles,
    # to_v[a-1, x, v] = P(the a rounds meet v, and v still fits in one charge), and
    # over[a-1, v, w] = P(the next round meets w and does not fit after them)
    a_all = np.arange(1, a_max + 1)
    may_run_out = bool((caps[a_all + 1] < s_max + x_max).any())  # else no charge runs out before t_n
    if may_run_out:
        diff = k[None, None, :] - x[None, :, None]
        to_v = np.where((diff >= 0) & (k[None, None, :] <= caps[a_all][:, None, None]),
                        pmf[(a_all - 1)[:, None, None], np.clip(diff, 0, s_max)], 0.0)
        over = p_x[None, None, :] * (k[None, :, None] + x[None, None, :] > caps[a_all + 1][:, None, None])
        shift = s0[:, None] - k[None, :]  # a start of s0 + v obstacles before, from s0 and v

    def time_caps(n0: int, r: int) -> np.ndarray:
        """For j = 1..a_max: the most obstacles the rounds up to n0 + j may meet, r recharges made (-1: none)."""
        spare = t_n_s - (n0 + a_all) * fixed_s - r * recharge_s
        fits = (spare >= -_EPS * t_n_s) & (n0 + a_all <= n_max)
        if step_s <= 0:
            return np.where(fits, s_max, -1)
        return np.where(fits, np.minimum(s_max, np.floor(spare / step_s + _EPS)), -1).astype(np.int64)

    rounds = recharges = obstacles = 0.0
    # the cycle starts: {rounds before: g[obstacles before, first round's x]}; the first charge starts fresh
    start = np.zeros((s_max + 1, x_max + 1))
    start[0] = p_x
    cycles = {0: start}
    r = 0
    while cycles:
        following: dict[int, np.ndarray] = {}
        for n0, g in cycles.items():
            last = time_caps(n0, r)
            g = np.where(s0[:, None] + x[None, :] <= last[0], g, 0.0)  # the cycle's first round ends by t_n
            if not g.any():
                continue
            if r > 0:
                recharges += float(g.sum())
            # rounds n0 + j of this cycle: reached on the charge and ended by t_n iff s_j <= min(b_j, last - s0)
            live = np.nonzero(last >= 0)[0]
            cap = np.minimum(caps[live + 1][:, None], last[live][:, None] - s0[None, :])[:, :, None] - x[None, None, :]
            rows = live[:, None, None]  # Poisson((j-1) lam) for the j-1 rounds after the first
            rounds += float((g[None] * cdf[rows, np.clip(cap + 1, 0, s_max + 1)]).sum())
            obstacles += float((g * x[None, :] * (cap[0] >= 0)).sum())  # the first round's own x
            if live.size > 1:  # E[X_j; round reached] by exchangeability: lam P(Poisson((j-1) lam) <= cap - 1)
                obstacles += lam * float((g[None] * cdf[rows[1:], np.clip(cap[1:], 0, s_max + 1)]).sum())
            # the cycle ends after a rounds (the a-th ended by t_n) with v obstacles, and the next round's w
            # does not fit: a new cycle starts at n0 + a with s0 + v before and w first
            if not may_run_out:
                continue
            ends = live[n0 + live + 1 < n_max]  # a next round could still start
            ends = ends[caps[ends + 2] < s_max + x_max]  # and a charge could run out before it (else none ends)
            if not ends.size:
                continue
            h = np.einsum("sx,axv->asv", g, to_v[ends])
            h = np.where(s0[None, :, None] + k[None, None, :] <= last[ends][:, None, None], h, 0.0)
            mass = (h.sum(axis=1) * over[ends].sum(axis=2)).sum(axis=1)  # of each new cycle start
            keep = mass > _DROP
            if not keep.any():
                continue
            ends, h = ends[keep], h[keep]
            skewed = np.where(shift[None] >= 0, h[:, np.clip(shift, 0, s_max), k[None, :]], 0.0)
            nxt = skewed @ over[ends]  # [a, s0 + v, w]
            for i, a in enumerate(ends + 1):
                if nxt[i].any():
                    following.setdefault(n0 + int(a), np.zeros_like(g))[:] += nxt[i]
        cycles = {n0: g for n0, g in following.items() if g.sum() > _DROP}
        r += 1
    return BatteryRounds(rounds, recharges, obstacles)
