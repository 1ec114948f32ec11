"""The console in a real terminal: tmux runs `hrt console` against the fake mission; the test types and reads the pane."""

from __future__ import annotations

import shutil
import subprocess
import sys
import uuid

import pytest
from console_harness import FakeMission
from zenoh_harness import eventually, free_tcp_endpoint

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (make test installs it)")


class Pane:
    def __init__(self, command: list[str]) -> None:
        self.tmux = ["tmux", "-L", f"hrt-test-{uuid.uuid4().hex[:8]}"]  # a server of its own
        subprocess.run([*self.tmux, "new-session", "-d", "-s", "console", "-x", "150", "-y", "40", *command], check=True)

    def text(self) -> str:
        done = subprocess.run([*self.tmux, "capture-pane", "-p", "-t", "console"], capture_output=True, text=True)
        return done.stdout

    def keys(self, *keys: str) -> None:
        subprocess.run([*self.tmux, "send-keys", "-t", "console", *keys], check=True)

    def alive(self) -> bool:
        return subprocess.run([*self.tmux, "has-session", "-t", "console"], capture_output=True).returncode == 0

    def wait_for(self, text: str) -> str:
        eventually(lambda: text in self.text(), wait_s=15.0)
        return self.text()

    def close(self) -> None:
        subprocess.run([*self.tmux, "kill-server"], capture_output=True)


def row(screen: str, robot_id: str) -> str:
    return next(line for line in screen.splitlines() if line.startswith(f"│ {robot_id} "))


def test_the_operator_pauses_completes_stops_all_with_one_key_and_quits():
    endpoint = free_tcp_endpoint()
    with FakeMission({"c1": "carrier", "o1": "observer"}, listen=endpoint):
        pane = Pane([sys.executable, "-m", "hrt.cli", "console", "--connect", endpoint, "--operator", "alice"])
        try:
            screen = pane.wait_for("│ o1 ")
            assert "Ctrl-X: ESTOP ALL" in screen and "moving" in row(screen, "c1")
            pane.keys("pause c")
            pane.wait_for("carrier")  # the completion menu: c1, carrier
            pane.keys("Tab")  # takes the first candidate
            pane.wait_for("alice> pause c1")
            pane.keys("Enter")
            screen = pane.wait_for("c1: pause c1: done")
            eventually(lambda: "paused" in row(pane.text(), "c1"), wait_s=15.0)
            assert "pause done" in row(pane.text(), "c1") and "moving" in row(pane.text(), "o1")
            pane.keys("frobnicate", "Enter")
            pane.wait_for("unknown command 'frobnicate'")
            pane.keys("C-x")  # stop everything, one key
            pane.wait_for("o1: estop all: done")
            eventually(lambda: all("estop" in row(pane.text(), r) for r in ("c1", "o1")), wait_s=15.0)
            pane.keys("quit", "Enter")
            eventually(lambda: not pane.alive(), wait_s=15.0)
        finally:
            pane.close()


def test_a_huge_paste_is_refused_at_once_and_fast_typed_orders_leave_their_acks_in_view():
    endpoint = free_tcp_endpoint()
    with FakeMission({"c1": "carrier", "o1": "observer"}, listen=endpoint):
        pane = Pane([sys.executable, "-m", "hrt.cli", "console", "--connect", endpoint, "--operator", "alice"])
        try:
            pane.wait_for("│ o1 ")
            pane.keys("-l", "pause c1 " + "x" * 5000)  # literally, as one paste
            pane.keys("Enter")
            pane.wait_for("(at most 500): nothing done")  # cut at 501 as it came in, refused at Enter
            pane.keys("-l", "pause o1")
            pane.keys("Enter")  # typed faster than a completion could be shown
            pane.wait_for("o1: pause o1: done")
            screen = pane.text()
            assert "o1: pause o1: accepted" in screen and "resume" not in screen  # no completion menu over the acks
            pane.keys("quit", "Enter")
            eventually(lambda: not pane.alive(), wait_s=15.0)
        finally:
            pane.close()
