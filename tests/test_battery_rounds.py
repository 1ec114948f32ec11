"""The exact expectation of the round model with batteries (hrt.battery_rounds) against what it must equal:
hand counts where rounds are deterministic, a brute-force recursion written out here on small cases, and the
Monte Carlo (hrt.montecarlo.simulate_with_recharges, drawn round by round) on cases that differ in obstacles,
packs, kinds and recharging. The cases and the properties expected of them are written here.

Both computations (the original recursion over cycle starts, and the convolution that short rounds need) are
held to the same checks, to each other where both run, and the convolution to the Monte Carlo where only it
runs; past the limit the expectation is refused before either runs."""

import functools
import math

import numpy as np
import pytest

from hrt import battery_rounds, montecarlo, theory
from hrt.battery_rounds import TooCostly, expected_battery_rounds, plan
from hrt.capabilities import Capability, RobotKind
from hrt.montecarlo import RoundModel

# With 23 interval checks below, 95 % intervals would reject a correct expectation about once; 3.29 standard
# errors (99.9 %) make that a 2 % chance. The seeds are fixed, so the outcome does not change from run to run.
Z = 3.29
SAMPLES = 6000
METHODS = ("cycles", "convolution")


def within(values, expected):
    """The expectation is within Z standard errors of the sample mean. Where every sample is alike (a count that
    varies only with a rare event), the rule of three stands in: an event not seen in n draws has a probability
    below 3/n (95 %), so a count that moves by 1 with it has a mean within 3/n of the samples'."""
    values = np.asarray(values, dtype=float)
    half = max(Z * values.std(ddof=1) / math.sqrt(values.size), 3 / values.size)
    return abs(values.mean() - expected) <= half


@pytest.mark.parametrize("t_n, rounds, recharges", [
    (100.0, 9, 2),  # 3 rounds (0-30), recharge, 3 (35-65), recharge, 3 (70-100)
    (45.0, 4, 1),  # 3 rounds, recharge 30-35, one round 35-45
    (44.0, 3, 0),  # the round after the recharge is not finished: nor is the recharge counted
    (25.0, 2, 0),  # never needs the charger
])
def test_without_obstacles_the_expectation_is_the_hand_count(t_n, rounds, recharges):
    # rounds of 10 s, 2 kJ each from a 6.5 kJ pack: 3 rounds a charge, 5 s to recharge
    got = expected_battery_rounds(10.0, 4.0, 0.0, t_n, 5.0, [6500.0], [2000.0], 100.0)
    assert (got.rounds, got.recharges, got.obstacles) == pytest.approx((rounds, recharges, 0.0), abs=1e-12)


def test_a_round_longer_than_a_full_pack_is_never_done():
    got = expected_battery_rounds(10.0, 4.0, 0.0, 100.0, 5.0, [1500.0], [2000.0], 100.0)
    assert (got.rounds, got.recharges) == (0.0, 0.0)


def brute_force(fixed, step, lam, t_n, recharge, packs, travel, e_c, x_top=14):
    """E[rounds], E[recharges], E[obstacles] by recursion over every obstacle count of every round (up to x_top,
    whose tail is below 1e-12 for the lambdas used), straight from the rules of the model."""
    p = [math.exp(-lam) * lam**x / math.factorial(x) for x in range(x_top + 1)]

    @functools.lru_cache(maxsize=None)
    def go(elapsed, left):
        total = [0.0, 0.0, 0.0]
        for x, px in enumerate(p):
            need = [t + 2 * x * e_c for t in travel]
            if any(n > pk for n, pk in zip(need, packs)):
                continue  # never started, and the mission ends
            short = any(n > lf for n, lf in zip(need, left))
            finish = elapsed + (recharge if short else 0.0) + fixed + step * x
            if finish > t_n:
                continue
            start = packs if short else left
            after = go(finish, tuple(round(s - n, 6) for s, n in zip(start, need)))
            total[0] += px * (1 + after[0])
            total[1] += px * (short + after[1])
            total[2] += px * (x + after[2])
        return tuple(total)

    return go(0.0, tuple(packs))


@pytest.mark.parametrize("case", [
    # fixed, step, lam, t_n, recharge, packs, travel, e_c
    (10.0, 3.0, 0.7, 75.0, 12.0, (5000.0,), (1000.0,), 400.0),  # recharges that depend on the obstacles
    (8.0, 5.0, 1.2, 60.0, 6.0, (4000.0, 2500.0), (900.0, 400.0), 300.0),  # two kinds: either may run short first
    (12.0, 2.0, 2.0, 70.0, 20.0, (3000.0,), (1000.0,), 500.0),  # a round with 3 obstacles needs more than a pack
])
@pytest.mark.parametrize("method", METHODS)
def test_the_expectation_is_the_brute_force_recursion(case, method):
    got = expected_battery_rounds(*case, method=method)
    want = brute_force(*case)
    assert (got.rounds, got.recharges, got.obstacles) == pytest.approx(want, rel=1e-9, abs=1e-9)
    assert want[1] > 0.1  # recharging matters in each case


# fixed (2l/v + 1), step (2 t_c), lam, t_n, recharge, [(count, pack, travel)], e_c
CASES = {
    # six suppliers of the default profile: no recharge in the hour, only the end of the mission; the mean round
    # (359.3 s) fits 10 times in 3600 s, but 10 rounds take longer than that in about half the missions
    "end of mission": (334.33 + 1, 20.0, 1.25, 3600.0, 3600.0, [(6, 1.4e6, 48000.0)], 3000.0),
    # six observers of the default profile: one 30-minute recharge after about 34 rounds
    "one recharge": (41.0, 20.0, 0.125, 3600.0, 1800.0, [(6, 2.7e5, 7000.0)], 3000.0),
    # short charges: 4 rounds of about 2.1 kJ on 9 kJ, then 50 s on the charger, several times
    "many recharges": (21.0, 6.0, 1.0, 600.0, 50.0, [(3, 9000.0, 2000.0)], 50.0),
    # two kinds with different packs; the one that runs short first depends on the obstacles met
    "two kinds": (15.0, 4.0, 0.8, 500.0, 40.0, [(2, 9000.0, 2000.0), (3, 5000.0, 800.0)], 100.0),
    # rounds that may need more than a full pack (X >= 4): such a round ends the mission
    "round beyond a pack": (12.0, 2.0, 1.5, 400.0, 30.0, [(1, 3600.0, 1000.0)], 400.0),
    # no obstacles at all (lam = 0): deterministic, 28 rounds with 6 recharges
    "no obstacles": (10.0, 4.0, 0.0, 400.0, 20.0, [(2, 4500.0, 1000.0)], 100.0),
}


def simulate(case, index):
    fixed, step, lam, t_n, recharge, robots, e_c = case
    model = RoundModel(travel_s=fixed - 1.0, t_c_s=step / 2, encounters_per_leg=lam, t_n_s=t_n)
    return montecarlo.simulate_with_recharges(model, robots, e_c, recharge, 1.0, 0.0, 0.0, SAMPLES,
                                              montecarlo.stream(index, "battery", 0))


def arguments(case):
    fixed, step, lam, t_n, recharge, robots, e_c = case
    return fixed, step, lam, t_n, recharge, [p for _, p, _ in robots], [t for _, _, t in robots], e_c


def expected(case, method="auto"):
    return expected_battery_rounds(*arguments(case), method=method)


def assert_within_the_monte_carlo(case, drawn, got):
    robots, e_c = case[5], case[6]
    travel = sum(n * t for n, _, t in robots)
    obstacles = (drawn.energy_j - drawn.rounds * travel) / (2 * e_c * sum(n for n, _, _ in robots))
    assert within(drawn.rounds, got.rounds)
    assert within(drawn.recharges, got.recharges)
    assert within(obstacles, got.obstacles)


@pytest.mark.parametrize("name", list(CASES))
def test_the_expectation_is_within_the_monte_carlos_interval(name):
    case = CASES[name]
    drawn = simulate(case, list(CASES).index(name))
    for method in METHODS:
        assert_within_the_monte_carlo(case, drawn, expected(case, method))


def test_the_mean_round_is_outside_the_interval_where_the_end_of_the_mission_cuts():
    # the old closed form took floor(3600 / 359.33) = 10 rounds: the Monte Carlo excludes it, the expectation not
    drawn = simulate(CASES["end of mission"], 0)
    assert not within(drawn.rounds, 10.0)
    assert 9.3 < expected(CASES["end of mission"]).rounds < 9.8
    assert (drawn.recharges == 0).all()


def test_cases_differ_in_what_they_exercise():
    got = {name: expected(case) for name, case in CASES.items()}
    assert got["end of mission"].recharges == 0
    assert 0.9 < got["one recharge"].recharges <= 1.0
    assert got["many recharges"].recharges > 3
    assert got["no obstacles"].rounds == pytest.approx(28) and got["no obstacles"].recharges == pytest.approx(6)
    # a round needing more than a pack ends missions early: far fewer rounds than the 400 / 15 s of time
    assert got["round beyond a pack"].rounds < 400 / (12.0 + 2.0 * 1.5) / 2


def test_with_endurance_energies_are_within_the_monte_carlos_interval():
    # two carriers and a supplier: carriers 1.2 m/s is the team speed; l = 30 m, so 2l/v = 50 s, plus 1 s rescue
    mission = theory.Mission(l_m=30.0, n_obstacles=12, c_m=3.0, t_c_s=4.0, e_c_j=150.0, e_t_j=2500.0, t_n_s=900.0,
                             e_r_j=20.0)
    carrier = Capability(speed_m_s=1.2, com_range_m=50.0, sensing_range_m=12.0, energy_j=20000.0, resources=1.0,
                         capacity=4.0)
    supplier = Capability(speed_m_s=1.5, com_range_m=50.0, sensing_range_m=12.0, energy_j=12000.0, resources=5.0,
                          capacity=1.0)
    robots = {RobotKind.CARRIER: carrier, RobotKind.SUPPLIER: supplier}
    endurance = {RobotKind.CARRIER: theory.Endurance(60.0, 120.0), RobotKind.SUPPLIER: theory.Endurance(45.0, 90.0)}
    counts = {RobotKind.CARRIER: 2, RobotKind.SUPPLIER: 1}
    team = theory.with_endurance(mission, robots, endurance, counts)
    # by hand: lam_X = 3 * 12 / 36 = 1 obstacle a leg; travel 3600 J (carrier) and 2700 J (supplier) a round;
    # rescued per round min(4+4+1, 1+1+5) = 7; the team recharges for the carriers' 120 s
    assert team.rescued_per_round == 7 and team.recharge_s == 120.0 and team.recharges > 1
    model = RoundModel(travel_s=50.0, t_c_s=4.0, encounters_per_leg=1.0, t_n_s=900.0)
    drawn = montecarlo.simulate_with_recharges(model, [(2, 20000.0, 3600.0), (1, 12000.0, 2700.0)], 150.0, 120.0, 7.0,
                                               2500.0, 20.0, SAMPLES, montecarlo.stream(3, "battery", 1))
    assert within(drawn.rounds, team.rounds)
    assert within(drawn.rounds * 7.0, team.utility)
    assert within(drawn.energy_j, team.energy_j)  # per round, per robot, per kind
    assert within(drawn.paper_energy_j, team.paper_energy_j)  # the paper's: e_t and the obstacles once
    assert team.paper_energy_j == pytest.approx(2500 + 2 * 1.0 * 150 + team.utility * 20)


# Cases where both computations run (the original in under a second), each with several charges, so that the
# convolution's passage from one charge to the next is exercised, and each unlike the others in what limits them.
BOTH = {
    # fixed, step, lam, t_n, recharge, packs, travel, e_c
    "six observers, 100 m, 5-minute recharges": (21.0, 20.0, 0.125, 3600.0, 300.0, (2.7e5,), (3500.0,), 3000.0),
    "obstacles cost no energy": (10.0, 4.0, 0.8, 300.0, 15.0, (5000.0,), (900.0,), 0.0),
    "obstacles cost no time": (10.0, 0.0, 1.0, 200.0, 15.0, (4000.0,), (700.0,), 300.0),
    "two kinds, the travel empties the packs": (5.0, 3.0, 0.5, 300.0, 10.0, (3000.0, 4000.0), (700.0, 1100.0), 150.0),
    "many obstacles a round": (6.0, 1.0, 4.0, 200.0, 15.0, (12000.0,), (500.0,), 100.0),
}


@pytest.mark.parametrize("name", list(BOTH))
def test_the_convolution_is_the_original_recursion(name):
    want = expected_battery_rounds(*BOTH[name], method="cycles")
    got = expected_battery_rounds(*BOTH[name], method="convolution")
    assert (got.rounds, got.recharges, got.obstacles) == pytest.approx(
        (want.rounds, want.recharges, want.obstacles), rel=1e-9, abs=1e-12)
    assert want.recharges > 1


def test_short_rounds_take_the_convolution_and_it_is_within_the_monte_carlos_interval():
    # six observers of the default profile on a 1 m round: 2l/v + 1 = 1.2 s, so 3000 rounds fit in the hour and
    # about 300 on a charge; the original recursion did not end on it (docs/theory.md, "Endurance")
    case = (1.2, 20.0, 0.125, 3600.0, 1800.0, [(6, 2.7e5, 35.0)], 3000.0)
    assert plan(*arguments(case)).method == "convolution"
    got = expected(case)
    assert got.recharges > 0.9 and got.rounds > 300
    assert_within_the_monte_carlo(case, simulate(case, 7), got)


def test_the_convolution_keeps_to_the_work_its_plan_bounds(monkeypatch):
    # one-minute recharges: five charges; the plan bounds the FFTs the computation takes, counted here
    args = (1.2, 20.0, 0.125, 3600.0, 60.0, (2.7e5,), (35.0,), 3000.0)
    bound = plan(*args, full=True)
    assert bound.charges >= 4
    done = []

    def counted(fft):
        def call(a, s, *rest, **named):
            done.append(float(s[0] * s[1]))
            return fft(a, s, *rest, **named)
        return call

    monkeypatch.setattr(battery_rounds, "rfft2", counted(battery_rounds.rfft2))
    monkeypatch.setattr(battery_rounds, "irfft2", counted(battery_rounds.irfft2))
    got = expected_battery_rounds(*args, method="convolution")
    assert got.recharges > 2
    assert 0 < sum(n * math.log2(n + 1) for n in done) <= bound.convolution_work


def test_past_the_limit_it_is_refused_before_either_computation_runs(monkeypatch):
    # ten hours of 1 s rounds and 5-minute recharges: thousands of rounds on each of dozens of charges
    args = (1.0, 20.0, 0.125, 36000.0, 300.0, (2.7e5,), (3.5e-4,), 3000.0)

    def must_not_run(*_args, **_named):
        raise AssertionError("ran")

    monkeypatch.setattr(battery_rounds, "_by_cycle_starts", must_not_run)
    monkeypatch.setattr(battery_rounds, "_by_convolution", must_not_run)
    assert plan(*args).method == "refused"
    with pytest.raises(TooCostly, match="the limits are"):
        expected_battery_rounds(*args)
    # a tenth of the horizon is within the limit: the refusal is of the size, not of the kind of team
    assert plan(1.0, 20.0, 0.125, 3600.0, 300.0, (2.7e5,), (3.5e-4,), 3000.0).method == "convolution"
