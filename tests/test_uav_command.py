"""``hrt uav``: bad flags, short or unreadable key files, a busy port (one line on stderr, exit code 2), and the
vehicle in its own process talking to, and flown by, a ground station (as PX4 SITL is)."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys

import pytest
from pymavlink import mavutil

L = mavutil.mavlink


def hrt(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hrt.cli", "uav", *args], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "JSBSIM_DEBUG": "0"})


@pytest.mark.parametrize("args, words", [
    (["--sysid", "0"], "--sysid"),
    (["--sysid", "abc"], "--sysid"),
    (["--gcs", "localhost"], "udp:HOST:PORT"),
    (["--gcs", "udp:127.0.0.1:99999"], "udp:HOST:PORT"),
    (["--gcs", "tcp:127.0.0.1:5760"], "over UDP only"),
    (["--gcs", "udp:no-such-host.invalid:14550", "--model", "point-mass", "--listen", "udp:127.0.0.1:0"],
     "cannot resolve"),
    (["--lat", "95"], "--lat"),
    (["--speed", "0"], "--speed"),
    (["--speed", "nan"], "--speed"),
    (["--model", "rascal"], "--model"),
    (["--signing-key", "/no/such/key/file"], "cannot read signing key"),
    (["--param", "NOPE=1", "--model", "point-mass", "--listen", "udp:127.0.0.1:0"], "unknown parameter"),
    (["--param", "RTL_ALT_M", "--model", "point-mass", "--listen", "udp:127.0.0.1:0"], "NAME=NUMBER"),
])
def test_bad_flags_give_one_line_and_exit_2(args, words):
    out = hrt(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_a_short_or_unreadable_key_file_gives_one_line_and_exit_2(tmp_path):
    short = tmp_path / "short.key"
    short.write_bytes(b"\x01" * 31)
    out = hrt("--signing-key", str(short))
    assert out.returncode == 2 and "holds 31 bytes" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    out = hrt("--signing-key", str(tmp_path))  # a directory
    assert out.returncode == 2 and "cannot read signing key" in out.stderr


def test_a_busy_port_gives_one_line_and_exit_2():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        out = hrt("--model", "point-mass", "--listen", f"udp:127.0.0.1:{port}")
    assert out.returncode == 2 and "cannot listen" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_hrt_uav_runs_and_talks_to_its_ground_station(tmp_path):
    key = tmp_path / "key"
    key.write_text("ab" * 32)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(30.0)
        port = gcs.getsockname()[1]
        proc = subprocess.Popen([sys.executable, "-m", "hrt.cli", "uav", "--model", "point-mass", "--sysid", "7",
                                 "--gcs", f"udp:127.0.0.1:{port}", "--listen", "udp:127.0.0.1:0", "--speed", "20",
                                 "--duration", "20", "--signing-key", str(key)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            parser = mavutil.mavlink.MAVLink(None)
            parser.signing.secret_key = bytes.fromhex("ab" * 32)
            heartbeat = None
            for _ in range(200):
                data = gcs.recv(65535)
                for msg in parser.parse_buffer(data) or []:
                    if msg.get_type() == "HEARTBEAT":
                        heartbeat = msg
                if heartbeat is not None:
                    break
            assert heartbeat is not None and heartbeat.get_srcSystem() == 7 and heartbeat._signed
        finally:
            stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0
    assert "sysid 7 (point-mass, px4 flavour)" in stdout and "signing on" in stdout


def test_hrt_uav_in_its_own_process_is_flown_by_a_ground_station_at_scaled_time():
    """As with PX4 SITL: the vehicle process sends to the GCS port; the GCS (mavutil udpin) answers and flies it."""
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190, dialect="common")
    port = gcs.port.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "hrt.cli", "uav", "--model", "point-mass", "--gcs",
                             f"udp:127.0.0.1:{port}", "--listen", "udp:127.0.0.1:0", "--speed", "50",
                             "--duration", "600"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert gcs.wait_heartbeat(timeout=30) is not None  # learns the vehicle's address from it
        gcs.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        gcs.mav.command_long_send(1, 1, L.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=30)
        assert ack is not None and ack.command == L.MAV_CMD_COMPONENT_ARM_DISARM and ack.result == 0
        gcs.mav.command_long_send(1, 1, L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan, math.nan, math.nan, 15.0)
        climbed = None
        for _ in range(2000):
            msg = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=30)
            if msg is None or msg.relative_alt > 14_500:
                climbed = msg
                break
        assert climbed is not None and climbed.relative_alt > 14_500
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
        gcs.close()


def test_a_speed_at_which_a_ground_stations_heartbeats_trip_the_link_failsafe_is_named_with_the_cure():
    from vehicles.uav.command import link_loss_note
    from vehicles.uav.params import ParameterTable

    defaults = ParameterTable()  # FS_LINK_HOLD_S 5 s of mission time
    assert link_loss_note(1.0, defaults) == "" and link_loss_note(4.0, defaults) == ""  # a heartbeat every 4 s: fine
    note = link_loss_note(10.0, defaults)
    assert "every 10 s of mission time" in note and "--param FS_LINK_HOLD_S=30 or --param FS_LINK_ENABLE=0" in note
    assert "FS_LINK_HOLD_S=" not in link_loss_note(100.0, defaults)  # 300 s is past its range: only switching it off
    assert link_loss_note(10.0, ParameterTable({"FS_LINK_HOLD_S": 30.0})) == ""
    assert link_loss_note(10.0, ParameterTable({"FS_LINK_ENABLE": 0})) == ""
    # and hrt uav says it on stderr when it starts
    proc = subprocess.Popen([sys.executable, "-m", "hrt.cli", "uav", "--model", "point-mass", "--listen",
                             "udp:127.0.0.1:0", "--gcs", "udp:127.0.0.1:9", "--speed", "10", "--duration", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={k: v for k, v in os.environ.items() if k != "HRT_LAUNCHER_PID"})
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0 and "FS_LINK_HOLD_S=30" in err
