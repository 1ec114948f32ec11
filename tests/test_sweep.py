"""The map family, the claims' verdicts and margins, the sweep's statistics, and the Dask executor."""

from __future__ import annotations

import math

import msgspec
import numpy as np
import pytest

from hrt import claims, report as experiment_report
from hrt.capabilities import RobotKind
from hrt.experiment import ExperimentResult, run_experiment
from hrt.mapfamily import PAPER_FAMILY, draw_map, scenarios_on
from hrt.metrics import TrialResult
from hrt.scenario import PAPER_SCENARIOS, load_scenario
from hrt.sweep import run_sweep, spearman


def test_a_map_is_drawn_within_the_familys_ranges_and_repeats_from_its_seed():
    shelter = load_scenario("6C").world.shelter
    area = load_scenario("6C").world.rescue_area
    draws = [draw_map(PAPER_FAMILY, k, seed=4) for k in range(20)]
    for d in draws:
        assert PAPER_FAMILY.buildings[0] <= len(d.sites) <= PAPER_FAMILY.buildings[1]
        for x, y in d.sites:
            assert 37.0 - 0.1 <= math.hypot(x - shelter.x_m, y - shelter.y_m) <= 58.0 + 0.1
            assert area.contains(x, y)
        assert 1.0 <= d.carrier_sensing_m <= 3.0 and 0.8 <= d.carrier_speed_m_s <= 1.2
        assert 8.0 <= d.observer_speed_m_s <= 12.0 and 0 <= d.obstacles <= 10
    assert draw_map(PAPER_FAMILY, 3, seed=4) == draws[3]
    assert draw_map(PAPER_FAMILY, 3, seed=5) != draws[3]
    assert len({d.sites for d in draws}) == 20
    # the draws spread over the ranges rather than sitting in one corner of them
    assert np.ptp([d.carrier_sensing_m for d in draws]) > 1.0
    assert len({len(d.sites) for d in draws}) >= 3


def test_the_four_scenarios_of_a_map_share_it_and_keep_their_teams():
    draw = draw_map(PAPER_FAMILY, 0, seed=1)
    laid = scenarios_on(draw, PAPER_FAMILY)
    assert [s.name for s in laid] == list(PAPER_SCENARIOS)
    for s, original in zip(laid, (load_scenario(n) for n in PAPER_SCENARIOS)):
        assert s.world == laid[0].world and s.robots == laid[0].robots
        assert s.team == original.team and s.cooperative == original.cooperative
        assert s.world.victim_sites == draw.sites
        assert s.robots.kind(RobotKind.CARRIER).sensing_range_m == draw.carrier_sensing_m
        assert s.robots.kind(RobotKind.OBSERVER).speed_m_s == draw.observer_speed_m_s
    # cooperation still doubles the drawn carrier speed
    assert laid[3].speed_m_s(RobotKind.CARRIER) == pytest.approx(2 * draw.carrier_speed_m_s)


def fake(rescued: dict[str, list[int]], energy: dict[str, list[float]]) -> ExperimentResult:
    scenarios = [load_scenario(n) for n in PAPER_SCENARIOS]
    results = []
    for s in scenarios:
        for t, (r, e) in enumerate(zip(rescued[s.name], energy[s.name])):
            results.append(TrialResult(s.name, t, t, r, e * r, e, 0, 0, 0, 0, 0, 0, 0, 2.0, 300.0))
    return ExperimentResult(scenarios, len(rescued["6C"]), 0, results)


def test_verdicts_and_margins_on_made_up_trials():
    # about the paper's means: every claim holds; the closest rescued pair is 3C3O-NC / 6C (62 / 53)
    exp = fake({"3C3O-C": [108, 108], "6O": [77, 80], "3C3O-NC": [60, 64], "6C": [52, 54]},
               {"3C3O-C": [10.5, 10.5], "6O": [20.8, 20.8], "3C3O-NC": [18.2, 18.2], "6C": [13.9, 13.9]})
    v = claims.verdicts(exp)
    assert all(x.holds for x in v.values())
    assert v["rescued"].margin == pytest.approx(min(math.log(108 / 78.5), math.log(78.5 / 62), math.log(62 / 53)))
    assert v["energy"].margin == pytest.approx(math.log(20.8 / 18.2))
    assert v["spread"].margin == math.inf  # the cooperative team did not vary at all
    # six carriers rescuing more than three and three: the rescued claim fails, by the log of the inverted pair
    worse = fake({"3C3O-C": [108, 107], "6O": [77, 80], "3C3O-NC": [60, 64], "6C": [70, 70]},
                 {"3C3O-C": [10.5, 10.5], "6O": [20.8, 20.8], "3C3O-NC": [18.2, 18.2], "6C": [13.9, 13.9]})
    w = claims.verdicts(worse)
    assert not w["rescued"].holds and w["rescued"].margin == pytest.approx(math.log(62 / 70))
    # and six carriers that never vary are steadier than the cooperative team that does
    assert not w["spread"].holds and w["spread"].margin == -math.inf


def test_a_team_that_rescues_none_is_last_of_the_ordering_and_a_tie_at_zero_is_no_order():
    # 30 > 18 > 9 > 0 (a hard map or a short mission): the order holds, as hrt experiment says, its closest
    # finite pair the margin; 0 and 0 at the bottom is a tie, not an order
    energy = {"3C3O-C": [5.0, 5.0], "6O": [9.0, 9.0], "3C3O-NC": [7.0, 7.0], "6C": [6.0, 6.0]}
    zero = fake({"3C3O-C": [30, 30], "6O": [18, 18], "3C3O-NC": [9, 9], "6C": [0, 0]}, energy)
    v = claims.verdicts(zero)["rescued"]
    assert v.holds and v.margin == pytest.approx(math.log(30 / 18))
    assert experiment_report.orderings(zero)[0].holds
    tie = fake({"3C3O-C": [30, 30], "6O": [18, 18], "3C3O-NC": [0, 0], "6C": [0, 0]}, energy)
    assert not claims.verdicts(tie)["rescued"].holds and math.isnan(claims.verdicts(tie)["rescued"].margin)
    inverted = fake({"3C3O-C": [30, 30], "6O": [0, 0], "3C3O-NC": [9, 9], "6C": [3, 3]}, energy)
    assert not claims.verdicts(inverted)["rescued"].holds and claims.verdicts(inverted)["rescued"].margin == -math.inf


def test_a_tie_at_the_smallest_spread_or_a_single_trial_names_no_steadiest_team():
    energy = {n: [5.0, 5.0] for n in PAPER_SCENARIOS}
    tie = fake({"3C3O-C": [30, 34], "6O": [18, 18], "3C3O-NC": [9, 9], "6C": [10, 14]}, energy)
    assert experiment_report.least_spread(tie, "rescued") == ["6O", "3C3O-NC"]
    assert experiment_report.smallest_spread(tie, "rescued") is None
    one = fake({"3C3O-C": [30], "6O": [18], "3C3O-NC": [9], "6C": [10]}, {n: [5.0] for n in PAPER_SCENARIOS})
    assert experiment_report.smallest_spread(one, "rescued") is None
    steady = fake({"3C3O-C": [30, 30], "6O": [18, 20], "3C3O-NC": [9, 12], "6C": [10, 14]}, energy)
    assert experiment_report.smallest_spread(steady, "rescued") == "3C3O-C"


def test_the_papers_numbers_are_shown_only_beside_the_papers_scenario():
    from hrt.scenario import parse_scenario

    paper = load_scenario("6C")
    assert experiment_report.published_summary("6C", "rescued", paper).mean == pytest.approx(52.8)
    assert experiment_report.published_summary("6C", "rescued", paper.with_duration(60.0)) is not None
    faster = parse_scenario('name = "6C"\n[team]\ncarrier = 6\n[map]\nbase = "paper"\n'
                            '[robots]\nbase = "paper"\n[robots.carrier]\nspeed_m_s = 2.0\n', "6C.toml")
    assert experiment_report.published_summary("6C", "rescued", faster) is None  # only the name is the paper's


def test_wilson_interval_matches_the_textbook_values():
    # Wilson score intervals at 95 % (e.g. Newcombe 1998, Table I): 0/10 -> 0-0.278, 5/10 -> 0.237-0.763
    assert (claims.fraction(0, 10).low, claims.fraction(0, 10).high) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert (claims.fraction(5, 10).low, claims.fraction(5, 10).high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert (claims.fraction(10, 10).low, claims.fraction(10, 10).high) == pytest.approx((0.7225, 1.0), abs=1e-4)


def test_spearman_ranks_with_ties():
    assert spearman([1, 2, 3, 4], [10, 20, 30, 45]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [9, 7, 5, 1]) == pytest.approx(-1.0)
    # x ranks 1, 2.5, 2.5, 4 against y ranks 1, 2, 3, 4: Pearson of the ranks = 4.5 / sqrt(4.5 * 5)
    assert spearman([1, 2, 2, 3], [1, 2, 3, 4]) == pytest.approx(4.5 / math.sqrt(4.5 * 5))
    assert math.isnan(spearman([1, 1, 1], [1, 2, 3]))


def test_a_dask_cluster_gives_the_results_of_the_local_pool():
    distributed = pytest.importorskip("distributed")  # the optional extra; the test extras install it
    from hrt.executors import DaskCluster

    scenarios = [load_scenario("6O").with_duration(20.0), load_scenario("3C3O-C").with_duration(20.0)]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            on_dask = run_experiment(scenarios, trials=2, seed=3, executor=DaskCluster(client))
            swept = run_sweep(PAPER_FAMILY, maps=2, trials=1, seed=2, duration_s=15.0, executor=DaskCluster(client))
    local = run_experiment(scenarios, trials=2, seed=3, workers=1)
    assert [msgspec.to_builtins(r) for r in on_dask.results] == [msgspec.to_builtins(r) for r in local.results]
    assert [(r.scenario, r.seed) for r in on_dask.results] == [("6O", 3), ("6O", 4), ("3C3O-C", 3), ("3C3O-C", 4)]
    local_sweep = run_sweep(PAPER_FAMILY, maps=2, trials=1, seed=2, duration_s=15.0)
    assert [msgspec.to_builtins(r) for m in swept.maps for r in m.experiment.results] == [
        msgspec.to_builtins(r) for m in local_sweep.maps for r in m.experiment.results]


@pytest.fixture(scope="module")
def small_sweep():
    # 4 maps x 2 trials x 300 s (32 trials, about 20 s on two cores), seed 7: maps other than the README's
    return run_sweep(PAPER_FAMILY, maps=4, trials=2, seed=7)


def test_the_cooperative_team_rescues_the_most_on_every_map(small_sweep):
    # In the README's sweep (12 maps x 10 trials) 3C3O-C rescued the most on 12 of 12 maps, its smallest lead 9.6 %
    # (98.3 against 6C's 89.7; 13 % and more on the other maps), beyond the spread of two trials. Required: all
    # maps here. The full rescued ordering held on only 7 of those 12 maps, so it is not required of any map.
    for m in small_sweep.maps:
        means = {s.name: m.experiment.summary(s.name, "rescued").mean for s in m.experiment.scenarios}
        assert max(means, key=means.get) == "3C3O-C", (m.draw.name, means)


def test_the_cooperative_team_spends_less_per_rescue_than_the_teams_with_observers_on_every_map(small_sweep):
    # README sweep: 3C3O-C below 6O and below 3C3O-NC on 12 of 12 maps, the smallest margin 10.7 % (but below 6C
    # on only 7: on each of the 5 others the carriers sense 2 m or more). Required: all maps here, against 6O and
    # 3C3O-NC only.
    for m in small_sweep.maps:
        energy = {s.name: m.experiment.summary(s.name, "energy_per_rescued").mean for s in m.experiment.scenarios}
        assert energy["3C3O-C"] < min(energy["6O"], energy["3C3O-NC"]), (m.draw.name, energy)


def test_the_sweep_reports_a_fraction_and_an_interval_for_every_claim(small_sweep):
    for claim in claims.CLAIMS:
        f = small_sweep.holds(claim)
        assert f.n == 4 and f.k == sum(m.verdicts[claim].holds for m in small_sweep.maps)
        assert f.low <= f.value <= f.high


def test_the_authors_scene_shares_one_map_and_has_the_authors_numbers():
    scenarios = [load_scenario(f"authors-{n}") for n in PAPER_SCENARIOS]
    assert all(s.world == scenarios[0].world and s.robots == scenarios[0].robots for s in scenarios)
    world, robots = scenarios[0].world, scenarios[0].robots
    # 700-730 Unity units from the safe zone, a unit read as 0.1 m: every building 66-76 m out
    assert all(66 <= math.hypot(x - world.shelter.x_m, y - world.shelter.y_m) <= 76 for x, y in world.victim_sites)
    assert robots.kind(RobotKind.CARRIER).capacity == 5 and robots.kind(RobotKind.OBSERVER).capacity == 1
    # 0.015 of a battery of 100 per unit moved, for both kinds: 0.15 % per metre
    assert scenarios[0].energy_per_m(RobotKind.CARRIER) == pytest.approx(0.0015)
    assert scenarios[0].energy_per_m(RobotKind.OBSERVER) == pytest.approx(0.0015)
    assert scenarios[1].speed_m_s(RobotKind.OBSERVER) == 10 * scenarios[0].speed_m_s(RobotKind.CARRIER)


def test_the_sweep_command_writes_its_files_and_refuses_bad_flags(tmp_path, capsys):
    from hrt.cli import main

    out = tmp_path / "sweep"
    assert main(["sweep", "--maps", "1", "--trials", "1", "--duration", "10", "--workers", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "on how many maps each claim of the paper holds" in printed and "Spearman" in printed
    assert {p.name for p in out.iterdir()} == {"sweep.json", "sweep.csv", "sweep.png"}
    for flags, fragment in ((["--maps", "0"], "--maps must be between 1 and 1000, got 0"),
                            (["--family", "moon"], "unknown map family 'moon'"),
                            (["--seed", "-2"], "--seed must be >= 0")):
        assert main(["sweep", *flags]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and fragment in err
