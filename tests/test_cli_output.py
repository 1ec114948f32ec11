"""What the commands write: an ``--out`` folder that cannot be made is refused before anything runs; an error is
exactly one line on stderr (no empty line before it), and a successful run writes nothing there."""

import pytest

from hrt.cli import main


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.endswith("\n") and err.strip(), repr(err)
    assert "Traceback" not in err
    return err.strip()


def must_not_run(*args, **kwargs):
    raise AssertionError("the command ran although its --out folder cannot be made")


@pytest.fixture
def nothing_runs(monkeypatch):
    import hrt.experiment
    import hrt.runner
    import hrt.sweep

    monkeypatch.setattr(hrt.experiment, "run_experiment", must_not_run)
    monkeypatch.setattr(hrt.sweep, "run_sweep", must_not_run)
    monkeypatch.setattr(hrt.runner, "Trial", must_not_run)


@pytest.mark.parametrize("command", [
    ["experiment", "--scenario", "6C", "--trials", "1", "--workers", "1"],
    ["sweep", "--maps", "1", "--trials", "1", "--workers", "1"],
    ["run-mission", "examples/missions/medic.toml"],
])
def test_an_out_folder_under_a_plain_file_is_one_line_before_the_run(command, tmp_path, capsys, nothing_runs):
    plain = tmp_path / "afile"
    plain.write_text("not a folder\n")
    for out, what in ((plain / "sub", f"{str(plain)!r} is a file"), (plain, "exists and is not a directory")):
        assert main([*command, "--out", str(out)]) == 2
        err = one_error_line(capsys)
        assert f"--out {str(out)!r}" in err and what in err
    assert plain.read_text() == "not a folder\n"


@pytest.mark.parametrize("command, written", [
    (["experiment", "--scenario", "6C", "--trials", "1", "--workers", "1"], "results.json"),
    (["experiment", "--scenario", "6C", "--trials", "1", "--workers", "1"], "figure.png"),
    (["sweep", "--maps", "1", "--trials", "1", "--workers", "1"], "sweep.png"),
    (["run-mission", "examples/missions/medic.toml"], "log.jsonl"),
])
def test_a_folder_where_the_run_writes_a_file_is_one_line_before_the_run(command, written, tmp_path, capsys,
                                                                          nothing_runs):
    (tmp_path / written).mkdir()
    (tmp_path / "kept.csv").write_text("an earlier run's\n")
    assert main([*command, "--out", str(tmp_path)]) == 2
    err = one_error_line(capsys)
    assert f"--out {str(tmp_path)!r}: {written} there is not a file" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([written, "kept.csv"])  # nothing written


def test_an_earlier_runs_figure_left_by_no_figure_is_named_and_kept(tmp_path):
    from hrt.output import stale_figure_note

    (tmp_path / "figure.png").write_bytes(b"an earlier run's figure")
    assert "keeps the figure.png of an earlier run" in stale_figure_note(tmp_path, "figure.png", no_figure=True)
    assert stale_figure_note(tmp_path, "figure.png", no_figure=False) == ""  # it is written anew
    assert stale_figure_note(tmp_path, "sweep.png", no_figure=True) == ""
    assert stale_figure_note(None, "figure.png", no_figure=True) == ""
    assert (tmp_path / "figure.png").read_bytes() == b"an earlier run's figure"


def test_an_out_folder_the_system_will_not_make_is_one_line(tmp_path, capsys, nothing_runs):
    # /proc refuses new folders even to root (ENOENT); elsewhere a read-only folder stands in for it
    import os

    target = "/proc/hrt-no-such-folder/out"
    if not os.path.isdir("/proc"):
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        target = str(locked / "out")
        if os.access(locked, os.W_OK):
            pytest.skip("running with rights that write into a read-only folder, and without /proc")
    assert main(["experiment", "--scenario", "6C", "--trials", "1", "--out", target]) == 2
    err = one_error_line(capsys)
    assert f"--out {target!r}: cannot make the folder" in err


def test_a_failed_run_leaves_no_out_folder_behind(tmp_path, capsys):
    out = tmp_path / "new" / "sub"
    assert main(["experiment", "--scenario", "6C", "6C", "--trials", "1", "--out", str(out)]) == 2
    assert "given twice" in one_error_line(capsys)
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("command, what", [
    (["experiment", "--scenario", "6C", "6C", "--trials", "1"], "given twice"),  # found once the run has begun
    (["sweep", "--maps", "1", "--trials", "0"], "--trials must be at least 1"),
])
def test_an_error_found_during_the_run_is_exactly_one_line(command, what, capsys):
    assert main(command) == 2
    assert what in one_error_line(capsys)


def test_a_successful_experiment_writes_nothing_on_stderr(capsys):
    assert main(["experiment", "--scenario", "6C", "--trials", "1", "--duration", "5", "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and "6C" in captured.out


@pytest.mark.parametrize("command", [["tree"], ["schema", "--all"], ["theory", "--samples", "10"]])
def test_a_closed_stdout_ends_any_command_quietly_with_141(command):
    # print (tree, schema) and rich (theory) alike: the reader has gone before the command writes a byte
    import os
    import subprocess
    import sys

    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        run = subprocess.run([sys.executable, "-m", "hrt.cli", *command], stdout=write_end, stderr=subprocess.PIPE,
                             text=True, timeout=120)
    finally:
        os.close(write_end)
    assert (run.returncode, run.stderr) == (141, "")


def test_the_experiment_table_in_a_narrow_file_cuts_no_number(tmp_path, monkeypatch, capsys):
    # a 40-column console that is not a terminal: rich alone would shrink the table to 40 and end cells in "…"
    import json
    import statistics
    import tomllib
    from importlib import resources

    monkeypatch.setenv("COLUMNS", "40")
    out = tmp_path / "out"
    assert main(["experiment", "--scenario", "6C", "3C3O-C", "--trials", "2", "--seed", "7", "--duration", "60",
                 "--workers", "1", "--no-figure", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "…" not in text
    published = tomllib.loads((resources.files("hrt") / "data" / "reference" / "paper_results.toml").read_text())
    trials = json.loads((out / "results.json").read_text())["trial_results"]
    expected = []
    for name in ("6C", "3C3O-C"):
        mine = [t for t in trials if t["scenario"] == name]
        rescued = [t["rescued"] for t in mine]
        expected.append(f"{statistics.mean(rescued):.1f}±{statistics.stdev(rescued):.1f}")
        per = [t["energy_per_rescued"] for t in mine if t["rescued"] > 0]
        if len(per) == len(mine):
            expected.append(f"{statistics.mean(per):.1f}±{statistics.stdev(per):.1f}")
        if sum(rescued):
            expected.append(f"{sum(t['energy_percent'] for t in mine) / sum(rescued):.1f}")
        expected.append(f"{statistics.mean(t['recharges'] for t in mine):.1f}")
        expected.append(f"{statistics.mean(t['collisions_avoided'] for t in mine):.1f}")
        for metric in ("rescued", "energy_per_rescued"):
            theirs = published["scenarios"][name][metric]
            expected.append(f"{statistics.mean(theirs):.1f}±{statistics.stdev(theirs):.1f}")
    rows = [line for line in text.splitlines() if line.startswith("│ 6C ") or line.startswith("│ 3C3O-C ")]
    assert len(rows) == 2  # each scenario's results on one line of the table
    cells = {cell.strip() for row in rows for cell in row.split("│")}
    assert set(expected) <= cells, sorted(set(expected) - cells)


def test_a_table_on_a_terminal_folds_a_cell_instead_of_cutting_it():
    import io

    from rich.console import Console
    from rich.table import Table

    from hrt.output import print_table

    table = Table()
    table.add_column("rescued", justify="right")
    table.add_row("101.25±13.75")
    screen = io.StringIO()
    print_table(Console(file=screen, width=12, force_terminal=True, color_system=None), table)
    text = screen.getvalue()
    assert "…" not in text
    assert "".join(line.strip("│ ") for line in text.splitlines() if line.startswith("│")) == "101.25±13.75"
