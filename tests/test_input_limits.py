"""Inputs that used to crash, hang or mislead (issue 10): each is refused in one line naming the field and the
value, with exit code 2 and no traceback; and energy per rescued no longer hides the trials that rescued nobody."""

from __future__ import annotations

import pytest

from hrt.cli import main
from hrt.experiment import ExperimentResult
from hrt.metrics import TrialResult
from hrt.scenario import load_scenario


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


@pytest.mark.parametrize("flags, fragment", [
    (["--seed", "-1"], "--seed must be >= 0, got -1"),
    (["--trials", "100000000"], "--trials must be at most 10000, got 100000000"),
    (["--duration", "1e300"], "--duration must be a number of seconds in (0, 86400], got 1e+300"),
    (["--duration", "nan"], "--duration must be a number of seconds"),
    (["--duration", "-5"], "--duration must be a number of seconds"),
])
def test_experiment_flags_out_of_range(capsys, flags, fragment):
    assert main(["experiment", "--scenario", "6O", *flags]) == 2
    assert fragment in one_error_line(capsys)


def test_the_library_refuses_a_negative_seed_too():
    from hrt.errors import UserInputError
    from hrt.experiment import run_experiment

    with pytest.raises(UserInputError, match="--seed must be >= 0"):
        run_experiment([load_scenario("6O").with_duration(1.0)], trials=1, seed=-1, workers=1)


SCENARIO = '''name = "odd"
[team]
carrier = 2
[robots]
base = "paper"
[robots.carrier]
{robots}
[map]
base = "paper"
{map}
'''


@pytest.mark.parametrize("robots, map_, fragment", [
    ("speed_m_s = inf", "", "speed_m_s"),
    ("speed_m_s = nan", "", "speed_m_s"),
    ("sensing_range_m = -inf", "", "sensing_range_m"),
    ("", "[map.world.shelter]\nx_m = nan", "shelter.x_m"),
    ("", "[map.world.charger]\ny_m = inf", "charger.y_m"),
    ("", "[map.world.rescue_area]\nx_min_m = 30.0\nx_max_m = -30.0", "world.rescue_area: x_min_m (30) must be below x_max_m (-30)"),
    ("", "[map.world.area]\ny_min_m = 5.0\ny_max_m = 5.0", "world.area: y_min_m (5) must be below y_max_m (5)"),
    ("", "[map.world]\npick_up_time_s = inf", "pick_up_time_s"),
    ("", "[map.simulation]\nphysics_dt_s = 1e-9", "physics steps"),
    ("", "[map.simulation]\nduration_s = 1e300", "duration_s"),
])
def test_a_scenario_file_with_a_non_finite_or_inverted_value(tmp_path, capsys, robots, map_, fragment):
    path = tmp_path / "odd.toml"
    path.write_text(SCENARIO.format(robots=robots, map=map_))
    assert main(["experiment", "--scenario", str(path), "--trials", "1"]) == 2
    err = one_error_line(capsys)
    assert "odd.toml" in err and fragment in err


def test_a_theory_profile_whose_composition_search_is_too_large(tmp_path):
    from importlib import resources

    from hrt.errors import UserInputError
    from hrt.profile import parse_profile

    text = (resources.files("hrt") / "data" / "profiles" / "default.toml").read_text()
    assert "m = 2 " in text
    with pytest.raises(UserInputError, match="teams.m: must be at most 100 .* got 3000"):
        parse_profile(text.replace("m = 2 ", "m = 3000 ", 1), "big.toml")


def test_the_composition_search_refuses_a_team_it_cannot_search():
    from hrt import theory
    from hrt.profile import load_profile

    profile = load_profile()
    with pytest.raises(ValueError, match="at most 300"):
        theory.rescue_mission_problem(profile.mission, profile.robots, 9000, {})


@pytest.mark.parametrize("gcs, fragment", [
    ("udp:127.0.0.1:0", "--gcs: port 0 cannot be sent to"),
    ("udp:255.255.255.255:14550", "--gcs: cannot send to udp:255.255.255.255:14550"),
])
def test_uav_refuses_a_ground_station_it_could_never_reach(capsys, gcs, fragment):
    assert main(["uav", "--model", "point-mass", "--gcs", gcs, "--listen", "udp:127.0.0.1:0", "--duration", "0"]) == 2
    assert fragment in one_error_line(capsys)


def _trial(trial: int, rescued: int, energy: float) -> TrialResult:
    return TrialResult("x", trial, trial, rescued, energy, energy / rescued if rescued else float("inf"), 0, 0, 0, 0,
                       0, 0, 0, 10.0, 100.0)


def test_energy_per_rescued_says_how_many_trials_it_rests_on_and_pools_them_all():
    scenario = load_scenario("6C")
    trials = [_trial(0, 0, 30.0), _trial(1, 4, 20.0), _trial(2, 0, 10.0), _trial(3, 6, 40.0)]
    experiment = ExperimentResult([scenario], 4, 0, [msgspec_replace(t, scenario="6C") for t in trials])
    summary = experiment.summary("6C", "energy_per_rescued")
    assert summary.n == 2  # the two trials that rescued nobody have no energy per rescued
    assert summary.mean == pytest.approx((20 / 4 + 40 / 6) / 2)
    # pooled: all the energy (100 %) over all the rescued (10), the trials that rescued nobody included
    assert experiment.pooled_energy_per_rescued("6C") == pytest.approx(10.0)


def test_the_table_counts_the_trials_behind_energy_per_rescued(capsys):
    # 6C in 10 s rescues nobody: no energy per rescued at all, and the table says so instead of a number
    assert main(["experiment", "--scenario", "6C", "--trials", "2", "--duration", "10", "--workers", "1"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("│ 6C"))
    cells = [c.strip() for c in row.strip("│").split("│")]
    assert cells[1].startswith("0.0") and cells[3] == "-" and cells[5] == "-"


def msgspec_replace(result: TrialResult, **changes) -> TrialResult:
    import msgspec

    return msgspec.structs.replace(result, **changes)
