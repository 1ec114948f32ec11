"""MAVProxy (ArduPilot's console ground station) flies `hrt uav`: opt-in, `make test-interop` installs MAVProxy.

MAVProxy reads commands piped on stdin only without ``--non-interactive``. For the ardupilot flavour: its mode
prompt names our modes by ArduCopter's table (GUIDED, RTL), ``mode RTL`` by name brings the drone home and lands
it, and a mode the vehicle lacks (``mode FLIP``) is refused with our reason, which MAVProxy prints. For the px4
flavour: the prompt shows PX4's names. Waits are wall-clock bounded (two real processes at 10x).
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time

import pytest

pytestmark = pytest.mark.interop


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Session:
    def __init__(self, flavour: str) -> None:
        mavproxy = shutil.which("mavproxy.py") or str(__import__("pathlib").Path(sys.executable).parent / "mavproxy.py")
        port = free_port()
        self.uav = subprocess.Popen(
            [sys.executable, "-m", "hrt.cli", "uav", "--model", "point-mass", "--speed", "10", "--flavour", flavour,
             "--gcs", f"udp:127.0.0.1:{port}", "--listen", "udp:127.0.0.1:0", "--duration", "600",
             "--param", "FS_LINK_HOLD_S=60"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # MAVProxy writes mav.parm and its telemetry logs into its working directory: a scratch one, not the repo
        self.scratch = tempfile.TemporaryDirectory(prefix="hrt-mavproxy-")
        self.gcs = subprocess.Popen([mavproxy, f"--master=udpin:127.0.0.1:{port}", "--nowait"],
                                    cwd=self.scratch.name, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.out: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.gcs.stdout:
            self.out.append(line)

    def send(self, command: str) -> None:
        self.gcs.stdin.write(command + "\n")
        self.gcs.stdin.flush()

    def wait_for(self, text: str, timeout_s: float = 60.0, since: int = 0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(text in line for line in self.out[since:]):
                return True
            time.sleep(0.1)
        return False

    def close(self) -> None:
        for proc in (self.gcs, self.uav):
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        self.scratch.cleanup()


@pytest.fixture
def ardupilot():
    s = Session("ardupilot")
    yield s
    s.close()


def test_mavproxy_names_modes_and_flies_rtl_by_name_on_the_ardupilot_flavour(ardupilot):
    s = ardupilot
    assert s.wait_for("GUIDED>"), "".join(s.out[-30:])  # standing by, shown as GUIDED
    mark = len(s.out)
    s.send("mode FLIP")
    assert s.wait_for("Mode FLIP (14) refused", 20.0, mark), "".join(s.out[mark:])
    s.send("arm throttle")
    assert s.wait_for("Armed", 20.0, mark)
    s.send("takeoff 10")
    time.sleep(3.0)  # 30 s of mission time: up at 10 m
    mark = len(s.out)
    s.send("mode RTL")
    assert s.wait_for("RTL>", 20.0, mark), "".join(s.out[mark:])
    assert s.wait_for("DISARMED", 60.0, mark), "".join(s.out[mark:])  # landed at home and disarmed


def test_mavproxy_shows_px4_mode_names_on_the_px4_flavour():
    s = Session("px4")
    try:
        assert s.wait_for("LOITER>"), "".join(s.out[-30:])  # PX4's Hold, as pymavlink names it
    finally:
        s.close()
