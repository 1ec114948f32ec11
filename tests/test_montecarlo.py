"""The Monte Carlo of the round model: reproducible, exact where the model is deterministic, and in agreement
with the renewal estimate (not with the paper's E[1/(T+1)] where lambda is small)."""

import math

import numpy as np
import pytest

from hrt import montecarlo
from hrt.montecarlo import RoundModel
from hrt.theory import Mission

SAMPLES = 1500


def test_one_seed_repeats_a_run_and_another_seed_does_not():
    model = RoundModel(travel_s=3.0, t_c_s=0.5, encounters_per_leg=2.0, t_n_s=500.0)
    a = montecarlo.simulate(model, 400, montecarlo.stream(7, "t", 0))
    b = montecarlo.simulate(model, 400, montecarlo.stream(7, "t", 0))
    c = montecarlo.simulate(model, 400, montecarlo.stream(8, "t", 0))
    assert np.array_equal(a.rounds, b.rounds) and np.array_equal(a.encounters, b.encounters)
    assert not np.array_equal(a.rounds, c.rounds)
    assert not np.array_equal(
        montecarlo.simulate(model, 400, montecarlo.stream(7, "t", 1)).rounds, a.rounds
    ), "streams of different index must differ"


def test_without_obstacles_every_mission_finishes_floor_of_t_n_over_the_round():
    # Each round takes 2l/v + 1 s = 9 + 1 s: in 95 s exactly 9 rounds are finished.
    model = RoundModel(travel_s=9.0, t_c_s=5.0, encounters_per_leg=0.0, t_n_s=95.0)
    drawn = montecarlo.simulate(model, 50, montecarlo.stream(1, "t", 0))
    assert (drawn.rounds == 9).all() and (drawn.encounters == 0).all()


def test_many_blocks_count_the_same_as_one(monkeypatch):
    # With a cap of 16 draws per block and 8 samples, each block covers only 2 rounds; 1000 / 10 = 100 rounds.
    monkeypatch.setattr(montecarlo, "MAX_BLOCK_ELEMENTS", 16)
    model = RoundModel(travel_s=9.0, t_c_s=5.0, encounters_per_leg=0.0, t_n_s=1000.0)
    assert (montecarlo.simulate(model, 8, montecarlo.stream(1, "t", 0)).rounds == 100).all()


def test_a_round_longer_than_the_horizon_is_never_finished():
    model = RoundModel(travel_s=100.0, t_c_s=1.0, encounters_per_leg=1.0, t_n_s=50.0)
    assert (montecarlo.simulate(model, 20, montecarlo.stream(1, "t", 0)).rounds == 0).all()


def test_encounters_per_round_average_to_lambda():
    model = RoundModel(travel_s=2.0, t_c_s=0.25, encounters_per_leg=3.0, t_n_s=2000.0)
    drawn = montecarlo.simulate(model, 200, montecarlo.stream(3, "t", 0))
    per_round = drawn.encounters.sum() / drawn.rounds.sum()
    # about 2e5 rounds: the standard error of the mean of Poisson(3) is 0.004; allow 5 of them
    assert per_round == pytest.approx(3.0, abs=0.02)


def test_the_closed_forms_beside_the_estimate():
    model = RoundModel(travel_s=4.0, t_c_s=1.5, encounters_per_leg=2.0, t_n_s=1000.0)
    check, _ = montecarlo.check_rounds(model, 100, montecarlo.stream(1, "t", 0))
    lam = 4.0 + 2 * 1.5 * 2.0  # E[T] = 10
    mu = lam + 1
    var = (2 * 1.5) ** 2 * 2.0  # Var(2 t_c X)
    assert check.lam_s == pytest.approx(lam)
    assert check.paper == pytest.approx(1000 * (1 - math.exp(-lam)) / lam)
    assert check.renewal == pytest.approx(1000 / mu)
    assert check.renewal_low == pytest.approx(1000 / mu - 1)
    assert check.renewal_high == pytest.approx(1000 / mu + var / mu**2)


@pytest.mark.parametrize("lam", [0.5, 2.0, 10.0, 50.0])
def test_the_monte_carlo_agrees_with_the_renewal_estimate(lam):
    # T exactly Poisson(lam): E[N] lies between t_n/mu - 1 (Wald) and t_n/mu + Var/mu^2 (Lorden).
    [check] = montecarlo.sweep((lam,), 1200.0, SAMPLES, seed=11)
    mu = lam + 1
    low, high = 1200 / mu - 1, 1200 / mu + lam / mu**2
    assert check.mc.ci_low <= high and check.mc.ci_high >= low
    assert check.agrees_with_renewal


def exact_renewal_function(lam, t_n):
    """E[N(t_n)] for rounds of 1 + X s, X ~ Poisson(lam), from the renewal equation on the integer lattice:
    m(t) = sum_k P(D = k) (1 + m(t - k)), k = 1..t."""
    p = [0.0] + [math.exp((k - 1) * math.log(lam) - lam - math.lgamma(k)) for k in range(1, t_n + 1)]  # P(D = k)
    m = [0.0] * (t_n + 1)
    for t in range(1, t_n + 1):
        m[t] = sum(p[k] * (1 + m[t - k]) for k in range(1, min(t, int(lam + 12 * math.sqrt(lam) + 30)) + 1))
    return m[t_n]


@pytest.mark.parametrize("lam", [0.5, 2.0, 10.0])
def test_the_monte_carlo_interval_contains_the_exact_expected_rounds(lam):
    exact = exact_renewal_function(lam, 1200)
    [check] = montecarlo.sweep((lam,), 1200.0, SAMPLES, seed=11)
    assert check.mc.ci_low <= exact <= check.mc.ci_high
    assert check.renewal_low <= exact <= check.renewal_high  # Wald and Lorden hold for the exact value too


@pytest.mark.parametrize("lam", [1.0, 2.0, 5.0])
def test_the_papers_rounds_are_outside_the_confidence_interval_for_short_rounds(lam):
    [check] = montecarlo.sweep((lam,), 1200.0, SAMPLES, seed=11)
    paper = 1200 * (1 - math.exp(-lam)) / lam
    assert paper > check.mc.ci_high
    assert not check.agrees_with_paper
    # the overestimate is the factor (1 + lam)(1 - e^-lam)/lam of the formulas, up to the end effect
    assert check.paper_error == pytest.approx((1 + lam) * (1 - math.exp(-lam)) / lam - 1, abs=0.01)


def test_team_check_accounts_energy_per_round():
    # No obstacles: 8 rounds of 12 s in 100 s, rescuing 3 a round.
    mission = Mission(l_m=11.0, n_obstacles=0, c_m=1.0, t_c_s=2.0, e_c_j=7.0, e_t_j=50.0, t_n_s=100.0, e_r_j=4.0)
    model = RoundModel(travel_s=11.0, t_c_s=2.0, encounters_per_leg=0.0, t_n_s=100.0)
    team = montecarlo.check_team(mission, model, 3.0, 30, montecarlo.stream(1, "t", 0))
    assert team.rounds.mc.mean == 8
    assert team.utility.mean == 24
    assert team.energy_j.mean == pytest.approx(8 * 50 + 24 * 4)
    paper_rounds = 100 * (1 - math.exp(-11)) / 11
    assert team.paper_utility == pytest.approx(paper_rounds * 3)
    assert team.paper_energy_j == pytest.approx(50 + 0 + paper_rounds * 3 * 4)


def test_obstacle_energy_is_charged_twice_per_leg_encounter():
    # X ~ Poisson(1.5) obstacles on each leg, 10 J each: a round trip costs 2 x 1.5 x 10 = 30 J on average. Over
    # about 500 rounds a mission the end effect (the unfinished last round) is below 0.2 %, the sampling error
    # of 40 x 500 rounds about 0.6 %; counted once per round trip it would be 15 J.
    mission = Mission(l_m=1.0, n_obstacles=1, c_m=1.0, t_c_s=1.0, e_c_j=10.0, e_t_j=0.0, t_n_s=3000.0, e_r_j=0.0)
    model = RoundModel(travel_s=2.0, t_c_s=1.0, encounters_per_leg=1.5, t_n_s=3000.0)
    rng_a, rng_b = montecarlo.stream(5, "t", 0), montecarlo.stream(5, "t", 0)
    team = montecarlo.check_team(mission, model, 1.0, 40, rng_a)
    rounds = montecarlo.simulate(model, 40, rng_b).rounds
    assert team.energy_j.mean / rounds.mean() == pytest.approx(30.0, rel=0.03)


def test_estimate_interval():
    values = np.array([1.0, 2.0, 3.0, 4.0])
    est = montecarlo.Estimate.of(values)
    half = 1.959963984540054 * np.std(values, ddof=1) / 2
    assert (est.mean, est.ci_low, est.ci_high) == pytest.approx((2.5, 2.5 - half, 2.5 + half))


def test_too_few_samples_are_refused():
    with pytest.raises(ValueError):
        montecarlo.simulate(RoundModel(1.0, 1.0, 1.0, 10.0), 1, montecarlo.stream(1, "t", 0))


def test_the_monte_carlo_with_batteries_counts_by_hand_where_rounds_are_deterministic():
    # no obstacles: each round 20 + 1 s, 4 rounds to a charge of 9 kJ (2 kJ a round), 50 s to recharge:
    # rounds end at 21..84, (recharge) 155..218, 289..352, 423..486, 557, 578, 599: 19 rounds, 4 recharges
    model = RoundModel(travel_s=20.0, t_c_s=3.0, encounters_per_leg=0.0, t_n_s=600.0)
    drawn = montecarlo.simulate_with_recharges(model, [(3, 9000.0, 2000.0)], 50.0, 50.0, 3.0, 0.0, 2.0, 20,
                                               montecarlo.stream(1, "e", 0))
    rounds, recharges = 19, 4
    assert (drawn.rounds == rounds).all() and (drawn.recharges == recharges).all()
    assert drawn.energy_j == pytest.approx(np.full(20, rounds * 3 * 2000 + rounds * 3 * 2.0))


def test_obstacles_cost_a_team_with_batteries_rounds_and_recharges():
    # the same team meeting 1 obstacle per leg on average (3 s and 50 J each): rounds are longer and dearer
    quiet = RoundModel(travel_s=20.0, t_c_s=3.0, encounters_per_leg=0.0, t_n_s=600.0)
    rough = RoundModel(travel_s=20.0, t_c_s=3.0, encounters_per_leg=1.0, t_n_s=600.0)
    args = ([(3, 9000.0, 2000.0)], 50.0, 50.0, 3.0, 0.0, 2.0, 400)
    a = montecarlo.simulate_with_recharges(quiet, *args, montecarlo.stream(2, "e", 0))
    b = montecarlo.simulate_with_recharges(rough, *args, montecarlo.stream(2, "e", 0))
    assert b.rounds.mean() < a.rounds.mean() - 1
    assert (b.energy_j / np.maximum(b.rounds, 1)).mean() > (a.energy_j / a.rounds).mean()


def test_the_papers_energy_accounting_meets_its_closed_form_in_the_monte_carlo():
    # e_r = 0, so the rounds (where time3 errs) do not enter: e_t + 2 X e_c once must meet e_t + 2 lambda e_c
    mission = Mission(l_m=50.0, n_obstacles=10, c_m=2.0, t_c_s=3.0, e_c_j=40.0, e_t_j=500.0, t_n_s=600.0, e_r_j=0.0)
    model = RoundModel(travel_s=50.0, t_c_s=3.0, encounters_per_leg=1.5, t_n_s=600.0)
    team = montecarlo.check_team(mission, model, 2.0, 2000, montecarlo.stream(3, "t", 0))
    assert team.paper_accounting_j.ci_low <= team.paper_energy_j <= team.paper_accounting_j.ci_high
    assert team.paper_energy_j == pytest.approx(500 + 2 * 1.5 * 40)
    # and the per-round accounting is another quantity altogether: every round pays e_t and its obstacles
    assert team.energy_j.mean > 5 * team.paper_energy_j
