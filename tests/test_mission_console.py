"""`hrt mission` in a real terminal (tmux): the operator console beside a live mission, keys in, screen out."""

from __future__ import annotations

import os
import shutil
import sys

import pytest
from mission_harness import ROOT, free_port, kill_all, processes_of, read_json, wait_for
from test_console_terminal import Pane, row

pytestmark = [pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (make test installs it)"),
              pytest.mark.timeout(240)]


def test_the_operator_pauses_resumes_views_stops_all_and_quits_a_live_mission(tmp_path):
    mission = f"tmux{os.getpid()}"
    pane = Pane(["env", f"PYTHONPATH={ROOT}", sys.executable, "-m", "hrt.cli", "mission", "--scenario", "3C3O-C",
                 "--uav-model", "kinematic", "--speed", "2", "--duration", "3000", "--out", str(tmp_path),
                 "--listen", f"tcp/127.0.0.1:{free_port()}", "--mission", mission, "--operator", "alice"])
    try:
        # start-up: every robot in the table (each shows up with its first state, in no particular order)
        wait_for(lambda: all(f"│ {r} " in pane.text() for r in ("c000", "c001", "c002", "o000", "o001", "o002")),
                 "the mission's robots in the console", timeout_s=60)
        assert "Ctrl-X: ESTOP ALL" in pane.text()
        wait_for(lambda: "moving" in row(pane.text(), "c000"), "c000 moving", timeout_s=30)
        pane.keys("pause c000", "Enter")
        pane.wait_for("c000: pause c000: done")
        wait_for(lambda: "paused" in row(pane.text(), "c000"), "c000 shown paused", timeout_s=15)
        pane.keys("resume c000", "Enter")
        pane.wait_for("c000: resume c000: done")
        wait_for(lambda: "moving" in row(pane.text(), "c000") and "paused" not in row(pane.text(), "c000"),
                 "c000 moving again", timeout_s=30)
        pane.keys("tree c000", "Enter")
        pane.wait_for("Needs")
        pane.keys("map", "Enter")
        pane.wait_for("shelter")
        pane.keys("C-x")
        robots = ("c000", "c001", "c002", "o000", "o001", "o002")
        wait_for(lambda: all("estop done" in row(pane.text(), r) for r in robots), "every robot latched",
                 timeout_s=20)
        pane.keys("resume c001", "Enter")
        pane.wait_for("estopped: only release resumes")
        pane.keys("quit", "Enter")
        wait_for(lambda: not pane.alive(), "the mission to end", timeout_s=60)
    finally:
        pane.close()
        kill_all(mission)
    wait_for(lambda: processes_of(mission) == [], "every process gone", timeout_s=10)
    results = read_json(tmp_path / "results.json")
    assert results["interrupted"] is True
    assert results["robots"]["c000"]["commands_obeyed"] >= 3  # pause, resume, estop


def test_a_scenarios_scripted_commands_go_out_while_its_console_is_open(tmp_path):
    mission = f"tmuxs{os.getpid()}"
    pane = Pane(["env", f"PYTHONPATH={ROOT}", sys.executable, "-m", "hrt.cli", "mission", "--scenario",
                 str(ROOT / "examples" / "missions" / "operator-and-faults.toml"), "--uav-model", "kinematic",
                 "--speed", "10", "--duration", "60", "--out", str(tmp_path), "--listen",
                 f"tcp/127.0.0.1:{free_port()}", "--mission", mission])
    try:
        wait_for(lambda: "│ c000 " in pane.text(), "the console", timeout_s=60)
        pane.keys("help quit", "Enter")  # in hrt mission, leaving the console ends the mission
        pane.wait_for("quit: end the mission and leave")
        wait_for(lambda: not pane.alive(), "the mission to end by itself", timeout_s=120)  # nothing typed
    finally:
        pane.close()
        kill_all(mission)
    results = read_json(tmp_path / "results.json")
    assert results["interrupted"] is False
    assert results["robots"]["c000"]["commands_obeyed"] == 2  # the file's pause at 30 s and resume at 50 s
