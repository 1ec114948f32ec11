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
