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

Two computations of that chain give the same numbers (tests/test_battery_rounds.py: within 1e-9 of each other
and of a brute-force recursion):

* :func:`_by_cycle_starts`, the original, follows each cycle start on its own. Its work grows as (cycle starts)
  x (rounds on a charge) x (obstacles before) x (obstacles on a charge) x (a round's obstacles): with short
  rounds (``l_m`` of 20 m, 1 m, or 0: hundreds to thousands of rounds in t_n and on a charge) it took a minute,
  or never ended, and gigabytes.
* :func:`_by_convolution` takes all the starts of one charge at once. What a start leads to depends on its
  (rounds before, obstacles before) only through the horizon, which bounds the round's own (n, S): so a charge's
  rounds, and the next charge's starts, are 2-D convolutions over (n, S) of its starts with Poisson kernels
  (by FFT), cut by the horizon afterwards. Its cost is that of FFTs over (rounds) x (obstacles) per charge.

:func:`plan` bounds the work of each from the inputs alone. :func:`expected_battery_rounds` keeps the original
where that is below :data:`CYCLE_WORK_LIMIT` (the default profile, whose numbers are unchanged to the bit), takes
the convolution otherwise, and raises :class:`TooCostly` before anything heavy runs where even that would exceed
:data:`WORK_LIMIT` (about 20 s) or :data:`MEMORY_LIMIT`.

Sums are over Poisson probabilities truncated where their tails fall below :data:`TAIL`; the original drops
cycle starts less likely than 1e-15, the convolution starts below 1e-16 of its largest term (about an FFT's
rounding) and charges of fewer than :attr:`Plan.a_low` rounds (less likely than TAIL). What is left out is at
most that probability times the rounds that fit in t_n, far below any Monte Carlo's resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.fft import irfft2, next_fast_len, rfft2
from scipy.special import gammaln, pdtr, pdtrc, xlogy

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


# --- which computation, and what it costs --------------------------------------------------------------------

CYCLE_WORK_LIMIT = 2e8  # the original recursion (_by_cycle_starts) runs where plan() bounds its work below this
CYCLE_MEMORY_LIMIT = 2.5e8  # and its arrays below this many bytes
WORK_LIMIT = 2e10  # the convolution (_by_convolution) runs where its work is below this; else refused (TooCostly)
MEMORY_LIMIT = 1e9  # and where its arrays stay below this many bytes


@dataclass(frozen=True, slots=True)
class Plan:
    """The sizes of the computation and the work of each method, from the inputs alone (nothing heavy runs).

    Work is in about nanoseconds of the project's 2-core machine (bench/bench_battery_rounds.py prints both). The
    original's is an estimate (measured: 0.5 to 3 times its time); the convolution's is a bound from above,
    computed on boxes of cycle starts that it keeps to, which are wider than the starts it meets (measured: 2 to
    20 times its time)."""

    fixed_s: float
    t_n_s: float
    n_max: int  # rounds that fit in t_n with no obstacle and no recharge
    s_max: int  # most obstacles (per leg, summed over the mission) that can matter: by t_n, or the Poisson tail
    b_1: int  # most obstacles one round may meet on a full pack (-1: none is possible)
    a_max: int  # most rounds on one charge (with no obstacle), at most n_max
    may_run_out: bool  # whether a charge can run out before t_n at all
    charges: int  # most charges that can each finish a round by t_n (1: no recharge ever)
    x_top: int  # a round's obstacles are left out above this (Poisson tail < TAIL)
    v_top: int  # obstacles one charge can meet, min(b_1, s_max)
    a_top: int  # rounds of a charge are left out above this (reached with probability < TAIL / n_max)
    a_low: int  # a charge that ends (for a recharge) has at least this many rounds, but with probability < TAIL
    v_low: int  # and meets at least this many obstacles
    boxes: tuple[tuple[int, int, int, int], ...]  # charge r starts after n0 rounds, S0 obstacles: (n0, n0', S0, S0')
    cycle_work: float  # of the original recursion
    cycle_bytes: float  # its largest arrays
    convolution_work: float  # of the convolution
    convolution_bytes: float  # its largest arrays

    @property
    def method(self) -> str:
        """"none" (no round can be done), "cycles", "convolution", or "refused"."""
        if self.n_max < 1 or self.b_1 < 0:
            return "none"
        if self.cycle_work <= CYCLE_WORK_LIMIT and self.cycle_bytes <= CYCLE_MEMORY_LIMIT:
            return "cycles"
        if self.convolution_work <= WORK_LIMIT and self.convolution_bytes <= MEMORY_LIMIT:
            return "convolution"
        return "refused"


class TooCostly(ValueError):
    """The expectation would take too long (or too much memory) to compute, as :func:`plan` finds up front."""

    def __init__(self, p: Plan):
        self.plan = p
        super().__init__(
            f"the exact expectation would take about {p.convolution_work / 1e9:.3g} s and "
            f"{p.convolution_bytes / 1e6:.0f} MB (up to {p.n_max} rounds of {p.fixed_s:.3g} s or more in "
            f"{p.t_n_s:g} s, {p.charges} charges); the limits are {WORK_LIMIT / 1e9:g} s and {MEMORY_LIMIT / 1e6:.0f} MB")


def _cap(j: int, packs_j: Sequence[float], travel_j: Sequence[float], e_c_j: float) -> int:
    """``b_j`` of :func:`obstacle_caps` for one j, without the array."""
    left = min(p - float(j) * t for p, t in zip(packs_j, travel_j))
    if e_c_j > 0:
        return max(int(math.floor(left / (2 * e_c_j) + _EPS)), -1)
    return int(np.iinfo(np.int32).max) if left >= -_EPS * max(packs_j) else -1


def _last(lo: int, hi: int, holds) -> int:
    """The largest j in [lo, hi] for which ``holds(j)``, true at j = lo and false from some j on."""
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if holds(mid):
            lo = mid
        else:
            hi = mid - 1
    return lo


def _fft_len(n: int) -> int:
    return next_fast_len(max(int(n), 1), real=True)


def _fit(t_n_s: float, fixed_s: float, n_max: int, spent_s: float) -> int:
    """The most rounds that end by t_n after ``spent_s`` of recharges and obstacles (1 of slack for rounding)."""
    return min(n_max, int(math.floor((t_n_s - spent_s) / fixed_s + _EPS)) + 1)


def plan(
    fixed_s: float,
    step_s: float,
    lam: float,
    t_n_s: float,
    recharge_s: float,
    packs_j: Sequence[float],
    travel_j: Sequence[float],
    e_c_j: float,
    full: bool = False,
) -> Plan:
    """What :func:`expected_battery_rounds` would compute and what it would cost, in O(charges + log n) steps.

    The convolution's part (from ``x_top`` on) is left at zero where the original recursion is cheap, unless
    ``full``."""
    if not fixed_s > 0:
        raise ValueError(f"a round must take time, got fixed_s = {fixed_s}")
    n_max = int(math.floor(t_n_s / fixed_s + _EPS))
    b_1 = _cap(1, packs_j, travel_j, e_c_j)
    tail_total = poisson_top(n_max * lam)
    s_max = tail_total if step_s <= 0 else min(tail_total, max(0, int(math.floor((t_n_s - fixed_s) / step_s + _EPS))))
    if n_max < 1 or b_1 < 0:
        return Plan(fixed_s, t_n_s, n_max, s_max, b_1, 0, False, 0, 0, 0, 0, 0, 0, (), 0.0, 0.0, 0.0, 0.0)
    per_charge = _last(1, n_max + 1, lambda j: _cap(j, packs_j, travel_j, e_c_j) >= 0)
    a_max = min(per_charge, n_max)
    x_max = min(s_max, b_1, poisson_top(lam))  # the original recursion's
    may_run_out = _cap(a_max + 1, packs_j, travel_j, e_c_j) < s_max + x_max
    # the r-th recharge leaves a round to finish only if r (recharge_s + fixed_s) + fixed_s <= t_n
    charges = 1 if not may_run_out else 1 + max(0, int(math.floor((t_n_s - fixed_s) / (recharge_s + fixed_s) + _EPS)))

    # the original recursion, in about nanoseconds: each cycle start gathers its rounds over (rounds a charge) x
    # (obstacles before) x (first round), about 20 ns an element, and, if a charge may run out, an einsum and a
    # product over that x (obstacles on the charge), about 0.5 ns an element; there are at most
    # min(n_max, r a_max) starts after the r-th recharge. Its arrays are about six of the first size, three of h.
    s1, x1 = s_max + 1, x_max + 1
    below = min(charges - 1, n_max // a_max)  # the r with r a_max < n_max
    starts = 1 + a_max * below * (below + 1) / 2 + n_max * (charges - 1 - below)
    cells = float(a_max * s1 * x1)
    cycle_work = starts * cells * (20.0 + (0.5 * s1 if may_run_out else 0.0))
    cycle_bytes = 8.0 * (6 * cells + (3.0 * a_max * s1 * s1 + 2 * cells if may_run_out else 0.0))
    if not full and cycle_work <= CYCLE_WORK_LIMIT and cycle_bytes <= CYCLE_MEMORY_LIMIT:
        return Plan(fixed_s, t_n_s, n_max, s_max, b_1, a_max, may_run_out, charges, 0, 0, 0, 0, 0, (),
                    cycle_work, cycle_bytes, 0.0, 0.0)

    x_top = min(b_1, s_max, _last(0, poisson_top(lam), lambda k: k == 0 or pdtrc(k - 1, lam) > TAIL))
    v_top = min(b_1, s_max)
    cut = TAIL / n_max
    a_top = a_max if lam <= 0 else _last(1, a_max, lambda j: pdtr(v_top, (j - 1) * lam) >= cut)

    def ends_at(a: int) -> bool:  # may a charge end after round a? it needs s_a + w > b_{a+1}, x and w <= x_top
        need = _cap(a + 1, packs_j, travel_j, e_c_j) + 1 - 2 * x_top
        return need <= 0 or (lam > 0 and pdtrc(need - 1, (a - 1) * lam) > cut)

    a_low = 1 if ends_at(1) or not ends_at(a_top) else 1 + _last(1, a_top, lambda a: not ends_at(a))
    v_low = max(0, _cap(a_top + 1, packs_j, travel_j, e_c_j) - x_top + 1)
    # a charge that ends after a rounds has met at least b_{a+1} + 1 - x_top obstacles, so it took at least
    # a fixed_s + that step_s (with a kind's travel, few rounds mean many obstacles and few obstacles many rounds)
    step = max(step_s, 0.0)
    if may_run_out and a_top - a_low < 10**6:
        a = np.arange(a_low, a_top + 1)
        met = np.maximum(obstacle_caps(packs_j, travel_j, e_c_j, a_top)[a + 1] + 1 - x_top, v_low)
        least_s = float(np.min(a * fixed_s + met * step))
    else:
        least_s = a_low * fixed_s + v_low * step

    # the convolution: charge r starts in a box of (rounds before, obstacles before) that the computation keeps to;
    # its cost is the FFTs of that box and of the kernels, about 1 ns per point and log2 of the points, as much
    # for their products and the arrays of the box, and about 20 us of Python per FFT
    boxes: list[tuple[int, int, int, int]] = []
    work = held = 0.0
    r = 0
    while work <= 10 * WORK_LIMIT:
        if r == 0:
            n_lo = n_hi = s_lo = s_hi = 0
        else:
            if not may_run_out or r * (least_s + recharge_s) + fixed_s > t_n_s * (1 + _EPS) or r > n_max:
                break
            n_lo, s_lo = r * a_low, r * v_low
            n_hi = min(r * a_top, n_max - 1, _fit(t_n_s, fixed_s, n_max, r * recharge_s + step * s_lo) - 1)
            s_hi = min(r * v_top, s_max, s_max if step <= 0 else
                       int(math.floor((t_n_s - r * recharge_s - (n_lo + 1) * fixed_s) / step + _EPS)) + 1)
            if n_hi < n_lo or s_hi < s_lo:
                break
        a_r = min(a_top, _fit(t_n_s, fixed_s, n_max, r * recharge_s + step * s_lo) - n_lo)
        v_r = min(v_top, s_max - s_lo)
        if a_r < 1 or v_r < 0:
            break
        boxes.append((n_lo, n_hi, s_lo, s_hi))
        rows, cols = (n_hi - n_lo + 1) + a_r - 1, (s_hi - s_lo + 1) + v_r
        shape = (_fft_len(rows), _fft_len(cols))
        points = float(shape[0] * shape[1])
        ffts = 2 * x_top + 5 + min(2 * x_top, v_r) + x_top + 2  # with the next charge's (an overestimate at the last)
        products = 2 * (x_top + 1) + (x_top + 1) ** 2
        work += ffts * (points * math.log2(points + 1) + 2e4) + products * points + 10.0 * rows * cols * (x_top + 3)
        spectra = (2 * x_top + 6) * shape[0] * (shape[1] // 2 + 1) * 16.0
        held = max(held, spectra + 4 * rows * cols * (x_top + 1) * 8.0)
        r += 1
    return Plan(fixed_s, t_n_s, n_max, s_max, b_1, a_max, may_run_out, len(boxes), x_top, v_top, a_top, a_low, v_low,
                tuple(boxes), cycle_work, cycle_bytes, work, held)


def expected_battery_rounds(
    fixed_s: float,
    step_s: float,
    lam: float,
    t_n_s: float,
    recharge_s: float,
    packs_j: Sequence[float],
    travel_j: Sequence[float],
    e_c_j: float,
    method: str = "auto",
) -> BatteryRounds:
    """E[rounds], E[recharges] and E[obstacles] of the process described in the module docstring.

    ``packs_j`` and ``travel_j`` are per kind in the team: a full pack and one robot's travel energy a round.
    ``method`` "auto" takes :attr:`Plan.method`: the original recursion where it is cheap, else the convolution,
    else :class:`TooCostly` is raised before anything heavy runs; "cycles" or "convolution" force one (tests).
    """
    p = plan(fixed_s, step_s, lam, t_n_s, recharge_s, packs_j, travel_j, e_c_j, full=method == "convolution")
    if p.method == "none":
        return BatteryRounds(0.0, 0.0, 0.0)
    chosen = p.method if method == "auto" else method
    if chosen == "refused":
        raise TooCostly(p)
    if chosen == "cycles":
        return _by_cycle_starts(fixed_s, step_s, lam, t_n_s, recharge_s, packs_j, travel_j, e_c_j)
    if chosen == "convolution":
        return _by_convolution(fixed_s, step_s, lam, t_n_s, recharge_s, packs_j, travel_j, e_c_j, p)
    raise ValueError(f"unknown method {method!r}")


def _by_cycle_starts(
    fixed_s: float,
    step_s: float,
    lam: float,
    t_n_s: float,
    recharge_s: float,
    packs_j: Sequence[float],
    travel_j: Sequence[float],
    e_c_j: float,
) -> BatteryRounds:
    """The original recursion: each cycle start (rounds before, obstacles before, first round's x) on its own.

    Exact, but its work grows as (cycle starts) x (rounds a charge) x (obstacles)^2 x (a round's obstacles): it runs
    only where :func:`plan` bounds that below :data:`CYCLE_WORK_LIMIT` (:func:`expected_battery_rounds`).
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


_NOISE = 1e-16  # cycle starts below this times the largest term are dropped: about an FFT's rounding of it


def _by_convolution(
    fixed_s: float,
    step_s: float,
    lam: float,
    t_n_s: float,
    recharge_s: float,
    packs_j: Sequence[float],
    travel_j: Sequence[float],
    e_c_j: float,
    p: Plan,
) -> BatteryRounds:
    """The same Markov chain over charges, all the cycle starts of one charge at once, by 2-D convolutions (FFT).

    ``G[n0, S0, x]`` is the probability that a charge starts after round n0, with S0 obstacles met before it and x
    in its first round. What a start leads to depends on (n0, S0) only through the horizon, which is a bound on
    the round's own (n, S) = (n0 + j, S0 + s_j): so, with ``E_x[j, c] = P(s_j = c, round j reached on it | x)``
    (a Poisson weight, zero where c > b_j), ``Z = sum_x G_x * E_x`` (``*`` the convolution over (n, S)) is the
    probability that round n is reached on a charge with S obstacles so far, and round n counts where
    ``S <= room(n)``. The obstacles are the same with ``E[X_j; s_j = c] = lam P(s_j - x = c - x - 1)`` for j >= 2.
    The next charge starts after round n' = n0 + a with S' = S0 + v when round a was reached and round a + 1, with w
    obstacles, does not fit: ``p(w) (Z - sum_z G^(w)_{z} * F_z)`` where ``F_z[a, y] = P(s_a - x = y - z; y <=
    b_{a+1})`` and ``G^(w)_z[n0, S0 - w] = G[n0, S0, z - w]`` (y = v + w, z = x + w: whether round a + 1 fits
    depends on v + w alone), kept where that round still ends by t_n after the recharge.
    """
    n_max, s_max, big_a, big_v, big_x = p.n_max, p.s_max, p.a_top, p.v_top, p.x_top
    caps = obstacle_caps(packs_j, travel_j, e_c_j, big_a)  # b_j, j = 0..big_a + 1
    k = np.arange(big_v + 1)
    mean = np.arange(big_a)[:, None] * lam
    pmf = np.exp(xlogy(k[None, :], mean) - mean - gammaln(k[None, :] + 1))  # pmf[j - 1, c] = P(Poisson((j-1) lam) = c)
    x = np.arange(big_x + 1)
    p_x = np.exp(xlogy(x, lam) - lam - gammaln(x + 1.0))

    def room(n: np.ndarray, r: int) -> np.ndarray:
        """The most obstacles rounds 1..n may meet for round n to end by t_n after r recharges (-1: none)."""
        spare = t_n_s - n * fixed_s - r * recharge_s
        fits = (spare >= -_EPS * t_n_s) & (n <= n_max)
        if step_s <= 0:
            return np.where(fits, s_max, -1)
        return np.where(fits, np.minimum(s_max, np.floor(spare / step_s + _EPS)), -1).astype(np.int64)

    def kernel(first: int, rows: int, cols: int, shift: int) -> np.ndarray:
        """[j - 1, c] -> P(Poisson((j-1) lam) = c - first) where first <= c <= b_{j + shift}, j = 1..rows, c < cols."""
        out = np.zeros((rows, cols))
        if first < cols:
            out[:, first:] = pmf[:rows, : cols - first]
            out[np.arange(cols)[None, :] > caps[1 + shift : rows + 1 + shift][:, None]] = 0.0
        return out

    rounds = recharges = obstacles = 0.0
    g = p_x[None, None, :].copy()  # the first charge: after round 0, no obstacle before
    n_lo = s_lo = 0
    for r in range(len(p.boxes)):
        if not g.size or g.sum() <= _DROP:
            break
        if r > 0:
            recharges += float(g.sum())
        n_box, s_box = g.shape[:2]
        n_fit = n_lo + int(np.max(np.nonzero(room(np.arange(n_lo, n_max + 1), r) >= s_lo)[0], initial=-1))
        a_r = min(big_a, n_fit - n_lo)  # rounds of this charge that can still end by t_n
        v_r = min(big_v, s_max - s_lo)
        if a_r < 1 or v_r < 0:
            break
        rows, cols = n_box + a_r - 1, s_box + v_r
        shape = (_fft_len(rows), _fft_len(cols))
        spectra = [rfft2(g[:, :, i], shape) for i in range(big_x + 1)]
        z_hat = np.zeros_like(spectra[0])
        z1_hat = np.zeros_like(spectra[0])
        for i in range(min(big_x + 1, v_r) + 1):  # E_i serves Z (with G_i) and the obstacles (with G_{i-1})
            e_hat = rfft2(kernel(i, a_r, v_r + 1, 0), shape)
            if i <= big_x:
                z_hat += spectra[i] * e_hat
            if i >= 1:
                z1_hat += spectra[i - 1] * e_hat
        z = irfft2(z_hat, shape)[:rows, :cols]
        z1 = lam * irfft2(z1_hat, shape)[:rows, :cols]
        for i in range(min(big_x, v_r) + 1):  # the first round (j = 1) meets x itself, not lam in expectation
            z1[:n_box, i : i + s_box] += i * g[:, :, i]
            if i + 1 <= min(caps[1], v_r):
                z1[:n_box, i + 1 : i + 1 + s_box] -= lam * g[:, :, i]
        n_at = n_lo + 1 + np.arange(rows)
        s_at = s_lo + np.arange(cols)
        counts = s_at[None, :] <= room(n_at, r)[:, None]
        rounds += float(z[counts].sum())
        obstacles += float(z1[counts].sum())
        if r + 1 >= len(p.boxes):
            break
        # the next charge: Z - (round a + 1 fits with w) = p(w) (Z - sum_z G^(w)_z * F_z)
        after = room(n_at + 1, r + 1)  # the next round, after a recharge, with w more obstacles
        fits_hat = [np.zeros_like(spectra[0]) for _ in range(big_x + 1)]
        for zz in range(min(2 * big_x, v_r) + 1):
            f_hat = rfft2(kernel(zz, a_r, v_r + 1, 1), shape)
            for w in range(max(0, zz - big_x), min(big_x, zz) + 1):
                fits_hat[w] += spectra[zz - w] * f_hat
        freq = np.arange(shape[1] // 2 + 1) / shape[1]  # G^(w) is G moved w down the obstacles: a phase
        nxt = np.empty((rows, cols, big_x + 1))
        for w in range(big_x + 1):
            fits = irfft2(fits_hat[w] * np.exp(2j * np.pi * w * freq)[None, :], shape)[:rows, :cols]
            nxt[:, :, w] = np.where(s_at[None, :] + w <= after[:, None], p_x[w] * (z - fits), 0.0)
        del spectra, fits_hat
        nxt = np.maximum(nxt, 0.0)
        nxt[nxt < _NOISE * max(float(z.max()), 0.0)] = 0.0
        box_n, _, box_s, _ = p.boxes[r + 1]  # starts below the box have a probability < TAIL (Plan.a_low, v_low)
        nxt[n_at < box_n] = 0.0
        nxt[:, s_at < box_s] = 0.0
        live_n = np.nonzero(nxt.any(axis=(1, 2)))[0]
        live_s = np.nonzero(nxt.any(axis=(0, 2)))[0]
        if not live_n.size:
            break
        g = nxt[live_n[0] : live_n[-1] + 1, live_s[0] : live_s[-1] + 1]
        n_lo, s_lo = int(n_at[live_n[0]]), int(s_at[live_s[0]])
    return BatteryRounds(rounds, recharges, obstacles)
