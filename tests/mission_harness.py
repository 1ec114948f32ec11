"""Live missions as real processes for the whole-stack tests: the launcher, or the nodes one by one."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WAIT_S = 60.0  # a bound on waits that normally take seconds; only a broken mission reaches it


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def hrt(*args: str) -> list[str]:
    return [sys.executable, "-m", "hrt.cli", *args]


def env() -> dict:
    return dict(os.environ, JSBSIM_DEBUG="0", PYTHONUNBUFFERED="1")


def start(argv: list[str], log: Path) -> subprocess.Popen:
    out = open(log, "wb")
    return subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env(),
                            cwd=ROOT, start_new_session=True)


@contextmanager
def launched(argv: list[str], log: Path, mission: str) -> Iterator[subprocess.Popen]:
    """``argv`` (an ``hrt mission`` of ``mission``) started; however the block ends, the launcher and every
    process of the mission are gone after it."""
    launcher = start(argv, log)
    try:
        yield launcher
    finally:
        if launcher.poll() is None:
            launcher.kill()
        kill_all(mission)


def processes_of(mission: str) -> list[int]:
    """Pids of every process whose command line names this mission (none once a mission has ended)."""
    found = subprocess.run(["pgrep", "-f", "--", f"--mission {mission}( |$)"], capture_output=True, text=True)
    assert found.returncode in (0, 1), found.stderr  # 1: none found; anything else: pgrep did not understand
    return [int(p) for p in found.stdout.split()]


def pid_of(mission: str, robot_id: str) -> int:
    found = subprocess.run(["pgrep", "-f", "--", f"robot --id {robot_id} .*--mission {mission}( |$)"],
                           capture_output=True, text=True)
    pids = [int(p) for p in found.stdout.split()]
    assert len(pids) == 1, f"one process of {robot_id} expected, found {pids}"
    return pids[0]


def wait_for(predicate, what: str, timeout_s: float = WAIT_S, every_s: float = 0.1):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(every_s)
    raise AssertionError(f"timed out waiting for {what}")


def kill_all(mission: str) -> None:
    for pid in processes_of(mission):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def read_json(path: Path) -> dict:
    return json.loads(path.read_text())


def wait_for_start(out: Path) -> None:
    """Until the mission in ``out`` has started (its log holds mission_start)."""
    log = out / "mission.log"
    wait_for(lambda: log.exists() and "mission_start" in log.read_text(), "the mission to start")
