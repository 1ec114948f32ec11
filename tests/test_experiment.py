"""Experiments: determinism, parallel = serial, the paper's claims on the one map (golden values of seed 0), outputs,
and bad input."""

import csv
import json
import statistics
import tomllib
from importlib import resources

import msgspec
import pytest

from hrt import report
from hrt.cli import main
from hrt.experiment import run_experiment
from hrt.runner import run_trial
from hrt.scenario import PAPER_SCENARIOS, load_scenario


def short(name: str, seconds: float = 60.0):
    return load_scenario(name).with_duration(seconds)


def test_one_seed_makes_one_trial_bit_for_bit():
    a = run_trial(short("3C3O-C"), seed=11)
    b = run_trial(short("3C3O-C"), seed=11)
    c = run_trial(short("3C3O-C"), seed=12)
    assert msgspec.to_builtins(a) == msgspec.to_builtins(b)
    assert msgspec.to_builtins(a) != msgspec.to_builtins(c)


def test_parallel_trials_give_the_results_of_serial_ones_in_order():
    scenarios = [short("6O", 40.0), short("6C", 40.0)]
    serial = run_experiment(scenarios, trials=3, seed=5, workers=1)
    parallel = run_experiment(scenarios, trials=3, seed=5, workers=2)
    assert [msgspec.to_builtins(r) for r in serial.results] == [msgspec.to_builtins(r) for r in parallel.results]
    assert [(r.scenario, r.trial, r.seed) for r in serial.results] == [
        ("6O", 0, 5), ("6O", 1, 6), ("6O", 2, 7), ("6C", 0, 5), ("6C", 1, 6), ("6C", 2, 7)]


def test_the_four_paper_scenarios_share_one_map_and_one_set_of_robot_parameters():
    scenarios = [load_scenario(n) for n in PAPER_SCENARIOS]
    first = scenarios[0]
    for s in scenarios[1:]:
        assert s.world == first.world and s.robots == first.robots and s.simulation == first.simulation
    assert {(tuple(sorted((k.value, v) for k, v in s.team.items())), s.cooperative) for s in scenarios} == {
        ((("carrier", 6),), False), ((("observer", 6),), False),
        ((("carrier", 3), ("observer", 3)), False), ((("carrier", 3), ("observer", 3)), True)}


def test_cooperation_doubles_the_carriers_speed_and_halves_the_observers():
    from hrt.capabilities import RobotKind

    nc, c = load_scenario("3C3O-NC"), load_scenario("3C3O-C")
    assert c.speed_m_s(RobotKind.CARRIER) == 2 * nc.speed_m_s(RobotKind.CARRIER)
    assert c.speed_m_s(RobotKind.OBSERVER) == nc.speed_m_s(RobotKind.OBSERVER) / 2
    assert nc.speed_m_s(RobotKind.CARRIER) == nc.speed_m_s(RobotKind.OBSERVER) / 10


@pytest.fixture(scope="module")
def paper_experiment():
    scenarios = [load_scenario(n) for n in PAPER_SCENARIOS]
    return run_experiment(scenarios, trials=10, seed=0, workers=2)


# Golden values of one run (seed 0, the shipped map): they pin this run, they do not show the claims are robust.
# How often the claims hold across seeds and maps is tested as a distribution in tests/test_sweep.py.


def test_golden_seed_0_the_papers_orderings_emerge(paper_experiment):
    mean = {n: paper_experiment.summary(n, "rescued").mean for n in PAPER_SCENARIOS}
    energy = {n: paper_experiment.summary(n, "energy_per_rescued").mean for n in PAPER_SCENARIOS}
    assert mean["3C3O-C"] > mean["6O"] > mean["3C3O-NC"] > mean["6C"]
    assert energy["3C3O-C"] < energy["6C"] < energy["3C3O-NC"] < energy["6O"]
    assert all(o.holds for o in report.orderings(paper_experiment))


def test_golden_seed_0_the_cooperative_team_has_the_smallest_spread_between_trials(paper_experiment):
    cv = {n: paper_experiment.summary(n, "rescued").cv for n in PAPER_SCENARIOS}
    assert min(cv, key=cv.get) == "3C3O-C"
    assert report.smallest_spread(paper_experiment, "rescued") == "3C3O-C"
    # the teams that must search spread the most: their rescues depend on the luck of finding the buildings
    assert max(cv["3C3O-NC"], cv["6C"]) > 3 * cv["3C3O-C"]


def test_outputs_name_every_trial_and_the_published_numbers(paper_experiment, tmp_path):
    report.write_json(paper_experiment, tmp_path / "results.json")
    report.write_csv(paper_experiment, tmp_path / "results.csv")
    report.write_figure(paper_experiment, tmp_path / "figure.png")
    doc = json.loads((tmp_path / "results.json").read_text())
    assert len(doc["trial_results"]) == 40
    reference = tomllib.loads((resources.files("hrt") / "data" / "reference" / "paper_results.toml").read_text())
    for name in PAPER_SCENARIOS:  # the document carries the reference's numbers for every scenario and metric
        for metric in ("rescued", "energy_per_rescued"):
            published = doc["summaries"][name][metric]["published"]
            values = reference["scenarios"][name][metric]
            assert published["n"] == len(values) == 10
            assert published["mean"] == pytest.approx(statistics.fmean(values))
            assert (published["minimum"], published["maximum"]) == (min(values), max(values))
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    assert len(rows) == 40 and {r["scenario"] for r in rows} == set(PAPER_SCENARIOS)
    assert (tmp_path / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_command_writes_its_files_and_prints_the_comparison(tmp_path, capsys):
    code = main(["experiment", "--scenario", "6O", "6C", "--trials", "2", "--duration", "30",
                 "--out", str(tmp_path / "out"), "--no-figure", "--workers", "1"])
    assert code == 0
    out = capsys.readouterr().out
    assert "6O" in out and "published" in out and "6O / 6C" in out
    assert (tmp_path / "out" / "results.json").exists() and (tmp_path / "out" / "results.csv").exists()


def test_the_tree_command_prints_the_needs_tree(capsys):
    assert main(["tree"]) == 0
    out = capsys.readouterr().out
    for name in ("Perception", "Safety", "Basic needs", "Capability", "Utility", "Plan", "Negotiation",
                 "Agreement & Execution"):
        assert name in out


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


def test_unknown_scenario_name(capsys):
    assert main(["experiment", "--scenario", "7X"]) == 2
    assert "unknown scenario '7X'" in one_error_line(capsys)


def test_a_scenario_given_twice(capsys):
    assert main(["experiment", "--scenario", "6O", "--scenario", "6O", "--trials", "1"]) == 2
    assert "given twice" in one_error_line(capsys)


def test_zero_trials(capsys):
    assert main(["experiment", "--trials", "0"]) == 2
    assert "--trials must be at least 1" in one_error_line(capsys)


def test_malformed_scenario_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[team\ncarrier = 2\n')
    assert main(["experiment", "--scenario", str(bad)]) == 2
    err = one_error_line(capsys)
    assert "bad.toml" in err and "malformed TOML" in err


def test_a_scenario_file_with_a_wrong_field(tmp_path, capsys):
    bad = tmp_path / "wrong.toml"
    bad.write_text('name = "x"\n[team]\ncarrier = "two"\n')
    assert main(["experiment", "--scenario", str(bad)]) == 2
    assert "wrong.toml" in one_error_line(capsys)


def test_a_team_larger_than_the_map_can_place(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text('name = "big"\nmap = "paper"\nrobots = "paper"\n[team]\ncarrier = 15\nobserver = 15\n')
    assert main(["experiment", "--scenario", str(big), "--trials", "1"]) == 2
    err = one_error_line(capsys)
    assert "larger than the map can place" in err and "30 robots" in err


def test_an_unknown_robot_kind_and_a_missing_file(tmp_path, capsys):
    odd = tmp_path / "odd.toml"
    odd.write_text('name = "odd"\n[team]\ndragon = 1\n')
    assert main(["experiment", "--scenario", str(odd)]) == 2
    assert "unknown robot kind 'dragon'" in one_error_line(capsys)
    assert main(["experiment", "--scenario", str(tmp_path / "none.toml")]) == 2
    assert "not found" in one_error_line(capsys)


def test_the_help_lists_every_packaged_scenario_the_error_knows(capsys, monkeypatch):
    import re
    from pathlib import Path

    monkeypatch.setenv("COLUMNS", "400")  # argparse wraps at the width, and may break a name at its hyphen
    with pytest.raises(SystemExit):
        main(["experiment", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert main(["experiment", "--scenario", "7X"]) == 2
    known = re.search(r"known: (.*), or a path", one_error_line(capsys)).group(1).split(", ")
    files = sorted(p.stem for p in (Path(__file__).resolve().parent.parent / "hrt" / "data" / "scenarios").glob("*.toml"))
    assert sorted(known) == files and {"authors-6C", "humans-1", "mission"} <= set(files)
    listed = re.search(r"packaged scenarios \((.*?)\) or \.toml files", help_text).group(1).split(", ")
    assert sorted(listed) == files


def test_a_scenario_or_map_file_that_is_not_utf8_text_is_one_line(tmp_path, capsys):
    latin = tmp_path / "latin.toml"
    latin.write_bytes('name = "Zürich"\n[team]\ncarrier = 1\n'.encode("latin-1"))
    assert main(["experiment", "--scenario", str(latin)]) == 2
    assert one_error_line(capsys) == (f"hrt experiment: error: {latin}: cannot read scenario: not UTF-8 text "
                                      f"(byte 0xfc at offset 9); TOML files are UTF-8")
    uses = tmp_path / "uses.toml"
    uses.write_text('name = "uses"\nmap = "latin.toml"\n[team]\ncarrier = 1\n')
    assert main(["run-mission", str(uses)]) == 2
    assert "latin.toml: cannot read map file: not UTF-8 text" in one_error_line(capsys)


def test_an_experiment_run_from_a_folder_holding_a_folder_named_hrt_runs_its_workers(tmp_path):
    # the parent of a clone named hrt: the workers' interpreters took that folder for the package, died at their
    # first job, and the pool started new ones without end
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "hrt").mkdir()
    command = Path(sys.executable).parent / "hrt"  # the installed command, as a user runs it (not python -m)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSAFEPATH", "PYTHONPATH")}
    done = subprocess.run([str(command), "experiment", "--scenario", "6C", "--trials", "2", "--workers", "2",
                           "--duration", "20", "--no-figure", "--out", str(tmp_path / "out")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(json.loads((tmp_path / "out" / "results.json").read_text())["trial_results"]) == 2
