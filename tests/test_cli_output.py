"""What the commands write: an ``--out`` folder that cannot be made is refused before anything runs."""

import pytest

from hrt.cli import main


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err, repr(err)
    return err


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
