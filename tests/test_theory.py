"""Section IV of the paper: each function against the equation written out here with plain math.

The numbers are chosen so most expectations can be followed by hand. Robots (v, sen, cap, res):
carrier (2 m/s, 10 m, 8, 2), supplier (2.5 m/s, 12 m, 2, 8), observer (10 m/s, 100 m, 1, 1).
Mission: l = 100 m, n = 10, c = 2 m, t_c = 3 s, e_c = 50 J, e_t = 1000 J, t_n = 600 s, e_r = 2 J.
"""

import dataclasses
import math

import pytest

from hrt import theory
from hrt.capabilities import Capability, RobotKind

MISSION = theory.Mission(l_m=100.0, n_obstacles=10, c_m=2.0, t_c_s=3.0, e_c_j=50.0, e_t_j=1000.0, t_n_s=600.0, e_r_j=2.0)
CARRIER = Capability(speed_m_s=2.0, com_range_m=50.0, sensing_range_m=10.0, energy_j=1e6, resources=2.0, capacity=8.0)
SUPPLIER = Capability(speed_m_s=2.5, com_range_m=50.0, sensing_range_m=12.0, energy_j=8e5, resources=8.0, capacity=2.0)
OBSERVER = Capability(speed_m_s=10.0, com_range_m=500.0, sensing_range_m=100.0, energy_j=2e5, resources=1.0, capacity=1.0)
ROBOTS = {RobotKind.CARRIER: CARRIER, RobotKind.SUPPLIER: SUPPLIER, RobotKind.OBSERVER: OBSERVER}


def R(lam):
    """(1 - e^-lam) / lam, written out independently of the module."""
    return (1 - math.exp(-lam)) / lam


# --- encounter model: labels normal, lam, times, time -------------------------------------------------------


@pytest.mark.parametrize("k, lam", [(0, 2.0), (1, 2.0), (3, 2.0), (7, 0.5), (0, 0.0), (2, 0.0), (12, 10.0)])
def test_normal_is_the_poisson_pmf(k, lam):
    expected = lam**k * math.exp(-lam) / math.factorial(k)
    assert theory.encounter_pmf(k, lam) == pytest.approx(expected, rel=1e-12, abs=1e-300)


def test_normal_of_a_negative_count_is_zero():
    assert theory.encounter_pmf(-1, 2.0) == 0.0


def test_lam_is_c_n_over_sen():
    assert theory.encounter_rate(2.0, 10, 10.0) == pytest.approx(2.0)
    assert theory.encounter_rate(5.0, 30, 120.0) == pytest.approx(1.25)


def test_times_is_the_mean_of_the_poisson_distribution():
    # E[X] = sum_i i P(X = i), summed here from the pmf written out, equals c n / sen.
    lam = 2.0 * 10 / 10.0
    mean = sum(i * lam**i * math.exp(-lam) / math.factorial(i) for i in range(80))
    assert theory.expected_encounters(2.0, 10, 10.0) == pytest.approx(mean, rel=1e-12)


def test_time_is_travel_plus_tackling_the_expected_obstacles():
    # 2 l / v + 2 t_c c n / sen = 200/2 + 2*3*2*10/10 = 100 + 12
    assert theory.expected_round_time(MISSION, 2.0, 10.0) == pytest.approx(112.0)


# --- homogeneous groups: num, time1, time2, time3, res_cso, eng_cso ----------------------------------------


def test_num_is_three_m_and_refuses_an_empty_group():
    assert theory.homogeneous_size(2) == 6
    with pytest.raises(ValueError):
        theory.homogeneous_size(0)


def test_time1_shares_the_sensing_among_3m_robots():
    # m = 1: 200/2 + 2*3*2*10 / (3 * 10) = 100 + 4
    assert theory.homogeneous_lambda(MISSION, CARRIER, 1) == pytest.approx(104.0)
    # m = 2, observers: 200/10 + 120 / (6 * 100) = 20 + 0.2
    assert theory.homogeneous_lambda(MISSION, OBSERVER, 2) == pytest.approx(20.2)


@pytest.mark.parametrize("lam", [1e-9, 0.1, 1.0, 2.0, 7.5, 104.0])
def test_time2_matches_the_papers_series(lam):
    # The first line of the paper's derivation: sum_k 1/(k+1) * lam^k e^-lam / k!
    series = sum(1 / (k + 1) * math.exp(k * math.log(lam) - lam - math.lgamma(k + 1)) for k in range(400))
    assert theory.expected_inverse_round_time(lam) == pytest.approx(series, rel=1e-9)


def test_time2_tends_to_one_at_zero_and_refuses_negative_lambda():
    assert theory.expected_inverse_round_time(0.0) == 1.0
    assert theory.expected_inverse_round_time(1e-12) == pytest.approx(1 - 0.5e-12, rel=1e-15)
    with pytest.raises(ValueError):
        theory.expected_inverse_round_time(-1.0)


def test_time3_is_t_n_times_time2():
    assert theory.expected_rounds(600.0, 2.0) == pytest.approx(600 * (1 - math.exp(-2)) / 2)


def test_res_cso_and_eng_cso_for_each_kind():
    # carrier, m = 1: lambda = 104, rescued per round 3 * min(8, 2) = 6
    u_c = 600 * R(104.0) * 6
    assert theory.homogeneous_utility(MISSION, CARRIER, 1) == pytest.approx(u_c)
    assert theory.homogeneous_energy(MISSION, CARRIER, 1) == pytest.approx(1000 + 2 * 20 / 30 * 50 + u_c * 2)
    # supplier: lambda = 200/2.5 + 120/36, per round 3 * min(2, 8) = 6
    lam_s = 80 + 120 / 36
    u_s = 600 * R(lam_s) * 6
    assert theory.homogeneous_utility(MISSION, SUPPLIER, 1) == pytest.approx(u_s)
    assert theory.homogeneous_energy(MISSION, SUPPLIER, 1) == pytest.approx(1000 + 2 * 20 / 36 * 50 + u_s * 2)
    # observer: lambda = 20 + 120/300, per round 3 * min(1, 1) = 3
    lam_o = 20 + 0.4
    u_o = 600 * R(lam_o) * 3
    assert theory.homogeneous_utility(MISSION, OBSERVER, 1) == pytest.approx(u_o)
    assert theory.homogeneous_energy(MISSION, OBSERVER, 1) == pytest.approx(1000 + 2 * 20 / 300 * 50 + u_o * 2)


def test_res_cso_picks_the_scarcer_of_space_and_supplies():
    # The paper writes 3m res_c for carriers and 3m cap_s for suppliers: the scarcer of the two, whichever it is.
    rounds = 600 * R(104.0)  # three carriers, m = 1: lambda = 100 + 120/30
    assert theory.homogeneous(MISSION, CARRIER, 1).utility == pytest.approx(rounds * 3 * 2)  # res 2 < cap 8
    swapped = dataclasses.replace(CARRIER, resources=8.0, capacity=2.0)
    assert theory.homogeneous(MISSION, swapped, 1).utility == pytest.approx(rounds * 3 * 2)  # cap 2 < res 8
    roomy = dataclasses.replace(CARRIER, resources=5.0)
    assert theory.homogeneous(MISSION, roomy, 1).utility == pytest.approx(rounds * 3 * 5)  # res 5 < cap 8


# --- heterogeneous combinations: re1..re4, ee1..ee4 ---------------------------------------------------------


def test_re1_ee1_carriers_and_suppliers():
    # x = 2, y = 1: sensing 3m sen_c = 30 (the paper's), lambda = 100 + 120/30 = 104
    # cap 2*8 + 2 = 18, res 2*2 + 8 = 12 -> 12 a round
    team = theory.e1(MISSION, CARRIER, SUPPLIER, 2, 1)
    assert team.lam_s == pytest.approx(104.0)
    assert team.utility == pytest.approx(600 * R(104.0) * 12)
    assert team.energy_j == pytest.approx(1000 + 2 * 20 / 30 * 50 + 600 * R(104.0) * 12 * 2)


def test_re2_ee2_carriers_and_observers():
    # x = 2, z = 1: sensing 20 + 100, lambda = 100 + 120/120 = 101; cap 17, res 5 -> 5
    team = theory.e2(MISSION, CARRIER, OBSERVER, 2, 1)
    assert team.lam_s == pytest.approx(101.0)
    assert team.utility == pytest.approx(600 * R(101.0) * 5)
    assert team.energy_j == pytest.approx(1000 + 2 * 20 / 120 * 50 + 600 * R(101.0) * 5 * 2)


def test_re3_ee3_suppliers_and_observers_move_at_supplier_speed():
    # y = 2, z = 1: speed v_s = 2.5 -> 80 s travel; sensing 24 + 100 = 124; cap 5, res 17 -> 5
    lam = 80 + 120 / 124
    team = theory.e3(MISSION, SUPPLIER, OBSERVER, 2, 1)
    assert team.travel_s == pytest.approx(80.0)
    assert team.lam_s == pytest.approx(lam)
    assert team.utility == pytest.approx(600 * R(lam) * 5)
    assert team.energy_j == pytest.approx(1000 + 2 * 20 / 124 * 50 + 600 * R(lam) * 5 * 2)


def test_re4_ee4_all_three_kinds():
    # 1 + 1 + 1: sensing 10 + 12 + 100 = 122; cap 8 + 2 + 1 = 11, res 2 + 8 + 1 = 11
    lam = 100 + 120 / 122
    team = theory.e4(MISSION, CARRIER, SUPPLIER, OBSERVER, 1, 1, 1)
    assert team.lam_s == pytest.approx(lam)
    assert team.rounds == pytest.approx(600 * R(lam))
    assert team.utility == pytest.approx(600 * R(lam) * 11)
    assert team.energy_j == pytest.approx(1000 + 2 * 20 / 122 * 50 + 600 * R(lam) * 11 * 2)


def test_the_energy_of_one_rescue_scales_only_the_rescue_term():
    cheap = theory.e4(MISSION, CARRIER, SUPPLIER, OBSERVER, 1, 1, 1)
    dear = theory.e4(dataclasses.replace(MISSION, e_r_j=12.0), CARRIER, SUPPLIER, OBSERVER, 1, 1, 1)
    assert dear.energy_j - cheap.energy_j == pytest.approx(cheap.utility * 10)


# --- comparisons --------------------------------------------------------------------------------------------


def test_hr_com():
    ratio = theory.hr_com(104.0, 20.4)
    assert ratio[:2] == (1.0, 1.0)
    assert ratio[2] == pytest.approx(104.0 * (1 - math.exp(-20.4)) / (20.4 * (1 - math.exp(-104.0))))


def test_he_cs_com_is_zero_when_carriers_and_suppliers_match():
    assert theory.he_cs_com(MISSION, 1, 2.0, 10.0, 10.0, 104.0, 104.0) == 0.0


def test_he_cs_com_otherwise():
    # 2cn e_c/(3m) (1/sen_c - 1/sen_s) + 3m k t_n e_r (R(l_c) - R(l_s)), m = 1, k = 2
    expected = 2 * 20 * 50 / 3 * (1 / 10 - 1 / 12) + 3 * 2 * 600 * 2 * (R(104.0) - R(83.333))
    assert theory.he_cs_com(MISSION, 1, 2.0, 10.0, 12.0, 104.0, 83.333) == pytest.approx(expected)


def test_he_cso_com_with_an_all_seeing_observer():
    # the paper's form: 2cn/(3m sen_c) e_c + 3m k t_n (R(l_hc) - R(l_ho)), times e_r on the rescue term
    expected = 2 * 20 / 30 * 50 + 3 * 2 * 600 * 2 * (R(104.0) - R(20.0))
    assert theory.he_cso_com(MISSION, 1, 2.0, 10.0, math.inf, 104.0, 20.0) == pytest.approx(expected)


def test_er_com_with_equal_counts_is_the_papers_form():
    # e1 (2, 1), e2 (2, 1), e3 (2, 1), e4 (2, 1, 0): x cap_c ∩ y res_s = min(16, 8) = 8
    lam_e1, lam_e0 = 104.0, 100.0
    ratio = theory.er_com(lam_e1, lam_e0, CARRIER, SUPPLIER, OBSERVER, (2, 1), (2, 1), (2, 1), (2, 1, 0))
    assert ratio[0] == pytest.approx(lam_e0 * (1 - math.exp(-lam_e1)) / (lam_e1 * (1 - math.exp(-lam_e0))))
    assert ratio[1] == pytest.approx((2 * 2 + 1 * 1) / 8)  # (x res_c + z res_o) / 8
    assert ratio[2] == pytest.approx((2 * 2 + 1 * 1) / 8)  # (y cap_s + z cap_o) / 8
    assert ratio[3] == 1.0


def test_er_com_with_different_counts_scales_the_first_term():
    # e1 (3, 3): min(24, 24) = 24; e4 (1, 1, 1): min(8, 8) = 8 -> first term times 3
    ratio = theory.er_com(104.0, 100.0, CARRIER, SUPPLIER, OBSERVER, (3, 3), (3, 3), (3, 3), (1, 1, 1))
    assert ratio[0] == pytest.approx(R(104.0) / R(100.0) * 3)
    assert ratio[1] == pytest.approx((3 * 2 + 3 * 1) / 8)
    assert ratio[2] == pytest.approx((3 * 2 + 3 * 1) / 8)


def test_ratio_of_a_team_that_rescues_nobody():
    assert theory.ratio(3.0, 4.0) == 0.75
    assert theory.ratio(3.0, 0.0) == math.inf
    assert theory.ratio(-3.0, 0.0) == -math.inf
    assert math.isnan(theory.ratio(0.0, 0.0))
    assert theory.ehr_com(2, 0.0, 24.0) == math.inf


def test_lambda_e0_and_pair_min():
    assert theory.lambda_e0(MISSION, CARRIER) == pytest.approx(100.0)
    assert theory.pair_min(CARRIER, SUPPLIER, 2, 1) == 8.0  # min(2*8, 1*8)
    assert theory.pair_min(CARRIER, SUPPLIER, 1, 3) == 8.0  # min(8, 24)


def test_ee_12_com():
    # 2cn/(3m sen_c) e_c + t_n e_r (pair R(l_e1) - 3mk R(l_e0)), m = 1, k = 2, pair = 8
    expected = 2 * 20 / 30 * 50 + 600 * 2 * (8 * R(104.0) - 3 * 2 * R(100.0))
    assert theory.ee_12_com(MISSION, 1, 2.0, 10.0, 104.0, 100.0, 8.0) == pytest.approx(expected)


def test_ee_23_com_is_zero_for_teams_of_the_same_size_and_not_otherwise():
    assert theory.ee_23_com(MISSION, 2.0, 100.0, (2, 1), (1, 2)) == 0.0
    assert theory.ee_23_com(MISSION, 2.0, 100.0, (2, 2), (1, 2)) == pytest.approx(600 * 2 * R(100.0) * 2 * 1)


def test_ee_24_com():
    expected = 600 * 2 * R(100.0) * (3 * 2 - 8)
    assert theory.ee_24_com(MISSION, 1, 2.0, 100.0, 8.0) == pytest.approx(expected)


def test_ehr_com_and_ehe_com():
    assert theory.ehr_com(2, 2.0, 24.0) == pytest.approx(24 / 12)
    assert theory.ehe_com(MISSION, 2, 2.0, 104.0, 24.0) == pytest.approx(600 * 2 * R(104.0) * (24 - 12))


def test_the_papers_energy_claim_contradicts_its_utility_claim():
    # ehr_com > 1 means the pair minimum exceeds 3mk; then ehe_com's formula is positive, not the claimed < 0.
    pair = 24.0
    assert theory.ehr_com(2, 2.0, pair) > 1
    assert theory.ehe_com(MISSION, 2, 2.0, 104.0, pair) > 0


# --- the team-composition problem ---------------------------------------------------------------------------


def _hand_composition(x, y, z):
    kinds = [(n, r) for n, r in ((x, CARRIER), (y, SUPPLIER), (z, OBSERVER)) if n]
    speed = min(r.speed_m_s for _, r in kinds)
    sensing = sum(n * r.sensing_range_m for n, r in kinds)
    lam = 2 * 100 / speed + 2 * 3 * 2 * 10 / sensing
    rounds = 600 * (1 - math.exp(-lam)) / lam
    per_round = min(sum(n * r.capacity for n, r in kinds), sum(n * r.resources for n, r in kinds))
    return rounds, rounds * per_round


def test_rescue_mission_problem_enumerates_every_composition_and_picks_the_most_utility():
    result = theory.rescue_mission_problem(MISSION, ROBOTS, 2, {})
    seen = {(c.carriers, c.suppliers, c.observers): c for c in result.candidates}
    assert set(seen) == {(2, 0, 0), (1, 1, 0), (1, 0, 1), (0, 2, 0), (0, 1, 1), (0, 0, 2)}
    for counts, candidate in seen.items():
        assert candidate.expectation.utility == pytest.approx(_hand_composition(*counts)[1])
    by_hand = max(seen, key=lambda counts: _hand_composition(*counts)[1])
    assert (result.best.carriers, result.best.suppliers, result.best.observers) == by_hand
    assert all(c.feasible for c in result.candidates)


def test_rescue_mission_problem_respects_the_requirement():
    # TC capacity: rounds * total capacity. Ask for more than two observers could ever carry, but not too much
    # for a carrier pair: only compositions with a carrier in them remain.
    rounds_oo, _ = _hand_composition(0, 0, 2)
    need = rounds_oo * 2 * 1 + 1
    result = theory.rescue_mission_problem(MISSION, ROBOTS, 2, {"capacity": need})
    feasible = {(c.carriers, c.suppliers, c.observers) for c in result.candidates if c.feasible}
    expected = {counts for counts in [(2, 0, 0), (1, 1, 0), (1, 0, 1), (0, 2, 0), (0, 1, 1), (0, 0, 2)]
                if _hand_composition(*counts)[0] * (8 * counts[0] + 2 * counts[1] + 1 * counts[2]) >= need}
    assert feasible == expected and (0, 0, 2) not in feasible
    best = result.best
    assert (best.carriers, best.suppliers, best.observers) == max(expected, key=lambda counts: _hand_composition(*counts)[1])
    assert best.delivered["capacity"] >= need


def test_rescue_mission_problem_with_an_impossible_requirement_has_no_best():
    result = theory.rescue_mission_problem(MISSION, ROBOTS, 3, {"resources": 1e9})
    assert result.best is None
    assert len(result.candidates) == 10  # compositions of 3 robots into 3 kinds


def test_rescue_mission_problem_refuses_bad_arguments():
    with pytest.raises(ValueError):
        theory.rescue_mission_problem(MISSION, ROBOTS, 0, {})
    with pytest.raises(ValueError):
        theory.rescue_mission_problem(MISSION, ROBOTS, 2, {"victims": 3})


def test_every_labelled_result_of_section_iv_has_a_function():
    labels = {
        "normal", "lam", "times", "time", "num", "time1", "time2", "time3", "res_cso", "eng_cso",
        "re1", "ee1", "re2", "ee2", "re3", "ee3", "re4", "ee4", "hr_com", "he_cs_com", "he_cso_com",
        "er_com", "ee_12_com", "ee_23_com", "ee_24_com", "ehr_com", "ehe_com", "rescue_mission_problem",
    }
    assert set(theory.EQUATIONS) == labels
    assert all(callable(f) for f in theory.EQUATIONS.values())


# --- endurance: the basic need in the round model ---------------------------------------------------------------


def test_with_endurance_charges_each_robot_its_own_travel_and_loses_rounds_to_recharging():
    # three observers with a 9 kJ pack, 10 J/m, 50 s to recharge, no obstacles (hrt.battery_rounds and
    # tests/test_battery_rounds.py have the random case). lambda = 200/10 = 20 s; each robot spends
    # 2*100*10 = 2000 J a round: 4 rounds a charge. Rounds of 21 s: 4 (by 84 s), then cycles of 50 + 84 s: 4 whole
    # ones by 620 s would pass 600, so 3 by 486 s, then 50 s of recharge and 3 more rounds by 599 s:
    # 4 + 12 + 3 = 19 rounds, 4 recharges, 19 * 3 = 57 victims.
    small = dataclasses.replace(OBSERVER, energy_j=9000.0)
    quiet = dataclasses.replace(MISSION, n_obstacles=0)
    endurance = {RobotKind.OBSERVER: theory.Endurance(energy_per_m_j=10.0, recharge_time_s=50.0)}
    team = theory.with_endurance(quiet, {RobotKind.OBSERVER: small}, endurance, {RobotKind.OBSERVER: 3})
    assert team.rounds_per_charge == 4 and team.recharge_s == 50.0
    assert (team.rounds, team.recharges) == pytest.approx((19.0, 4.0), abs=1e-12)
    assert team.utility == pytest.approx(57.0)
    assert team.energy_j == pytest.approx(19 * 3 * 2000 + 57 * 2.0)
    assert team.travel_energy_j == pytest.approx(19 * 3 * 2000)
    assert team.paper_energy_j == pytest.approx(1000 + 0 + 57 * 2.0)  # e_t once, no obstacles, e_r per victim
    # without the battery limit the paper's rounds: 600 R(20) = 30
    assert theory.homogeneous(quiet, OBSERVER, 1).rounds == pytest.approx(600 * R(20.0))


def test_with_endurance_a_mean_round_that_fits_is_not_a_round_that_is_finished():
    # three observers with obstacles: lambda_X = 2*10/300 per leg, rounds of 21 s + 6 s per obstacle met.
    # At the mean round (21.4 s) 28 rounds end by 600 s, 0.8 s before; so many missions that meet more
    # obstacles than average finish 27 or fewer: the expectation is below 28 (and above 27 - 1: a mission meets
    # about 1.9 obstacles, 11 s).
    endurance = {RobotKind.OBSERVER: theory.Endurance(energy_per_m_j=10.0, recharge_time_s=50.0)}
    team = theory.with_endurance(MISSION, {RobotKind.OBSERVER: OBSERVER}, endurance, {RobotKind.OBSERVER: 3})
    assert team.rounds_per_charge > 28 and team.recharges == 0
    assert 26.0 < team.rounds < 28.0


def test_a_per_round_requirement_changes_the_best_composition_of_the_default_profile():
    from hrt.profile import load_profile

    p = load_profile()
    free = theory.rescue_mission_problem(p.mission, p.robots, p.team_size, p.requirement)
    assert (free.best.carriers, free.best.suppliers, free.best.observers) == (0, 0, 6)
    # one round must carry the 8 injured of a collapsed building: six observers carry 6
    needed = theory.rescue_mission_problem(p.mission, p.robots, p.team_size, p.requirement, {"capacity": 8.0})
    best = needed.best
    assert (best.carriers, best.suppliers, best.observers) != (0, 0, 6)
    assert sum(n * getattr(p.robots[k], "capacity") for k, n in
               zip((RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER), (best.carriers, best.suppliers, best.observers))) >= 8
    ahead = needed.candidates[:needed.candidates.index(best)]
    assert ahead and not any(c.feasible for c in ahead)
    # no requirement over the mission could do it: six observers deliver more of every capability over the hour
    obs = [c.observers == 6 for c in free.candidates]
    for field in ("capacity", "resources", "sensing_range_m", "speed_m_s", "com_range_m", "energy_j"):
        per_mission = [c.expectation.rounds * sum(n * getattr(p.robots[k], field) for k, n in zip(
            (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER), (c.carriers, c.suppliers, c.observers)))
            for c in free.candidates]
        assert per_mission[obs.index(True)] == max(per_mission)


def test_the_default_profiles_search_with_batteries_keeps_the_original_recursion_and_short_rounds_do_not():
    # the original recursion over cycle starts runs wherever it is cheap, so the default profile's numbers are the
    # ones it gave before the convolution existed; on a 1 m round (thousands of rounds) it would not end
    from hrt.profile import load_profile

    p = load_profile()
    kinds = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)
    compositions = [dict(zip(kinds, (x, y, p.team_size - x - y)))
                    for x in range(p.team_size + 1) for y in range(p.team_size + 1 - x)]
    assert {theory.endurance_plan(p.mission, p.robots, p.endurance, c).method for c in compositions} == {"cycles"}
    short = dataclasses.replace(p.mission, l_m=1.0)
    six_observers = dict(zip(kinds, (0, 0, p.team_size)))
    assert theory.endurance_plan(short, p.robots, p.endurance, six_observers).method == "convolution"
    cost = theory.endurance_search_cost(short, p.robots, p.endurance, p.team_size)
    assert not cost.refused and cost.convolution_work < theory.SEARCH_WORK_LIMIT and cost.convolutions >= 1
    assert cost.costliest == six_observers
    # with batteries six observers lose rounds to their recharge, on short rounds too
    lasting = theory.with_endurance(short, p.robots, p.endurance, six_observers)
    assert 0.9 < lasting.recharges <= 1.0 + 1e-9
    assert lasting.rounds < theory.composition_expectation(short, p.robots, six_observers).rounds


def test_a_search_with_batteries_past_the_limit_names_its_costliest_team_and_that_team_refuses():
    # ten hours of short rounds and 5-minute recharges for the observers: dozens of charges of thousands of rounds
    from hrt.battery_rounds import TooCostly
    from hrt.profile import load_profile

    p = load_profile()
    mission = dataclasses.replace(p.mission, l_m=1e-6, t_n_s=36000.0)
    endurance = {**p.endurance, RobotKind.OBSERVER: dataclasses.replace(p.endurance[RobotKind.OBSERVER], recharge_time_s=300.0)}
    cost = theory.endurance_search_cost(mission, p.robots, endurance, p.team_size)
    assert cost.refused and cost.costliest[RobotKind.OBSERVER] > 0
    with pytest.raises(TooCostly):
        theory.with_endurance(mission, p.robots, endurance, cost.costliest)
    with pytest.raises(ValueError):  # TooCostly is a ValueError, as the module's other refusals
        theory.rescue_mission_problem(mission, p.robots, p.team_size, p.requirement, endurance=endurance)


def test_a_search_with_batteries_whose_teams_are_each_within_the_limit_may_be_past_it_together():
    # ten hours of 1 s rounds, the default 30-minute recharges: every team is within hrt.battery_rounds' limit, but
    # all 28 by convolution are not within the search's
    from hrt.profile import load_profile

    p = load_profile()
    mission = dataclasses.replace(p.mission, l_m=1e-6, t_n_s=36000.0)
    cost = theory.endurance_search_cost(mission, p.robots, p.endurance, p.team_size)
    assert not cost.refused and cost.convolutions == 28
    assert cost.convolution_work > theory.SEARCH_WORK_LIMIT
    # an hour of them is within it
    hour = theory.endurance_search_cost(dataclasses.replace(mission, t_n_s=3600.0), p.robots, p.endurance, p.team_size)
    assert hour.convolution_work < theory.SEARCH_WORK_LIMIT
