"""MAVSDK (the C++ SDK through its 4.x ctypes binding, in the test extras) flies the endpoint: an independent stack.

Its Action plugin (arm, set/get take-off altitude, takeoff, goto_location, hold, set_current_speed, set/get
return altitude, return_to_launch, land, kill, disarm) and Mission plugin (upload, download, start, pause,
progress, is_mission_finished, clear) against the default px4 flavour and the ardupilot flavour, on the point
mass at 20x real time in a thread. MAVSDK waits in wall time, so each wait is bounded by a wall-clock timeout;
its 1 Hz heartbeat arrives every 20 s of mission time at 20x, hence FS_LINK_HOLD_S = 60.
(MAVSDK 4.x's Action has no set_maximum_speed any more; set_current_speed sends DO_CHANGE_SPEED.)
"""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest

mavsdk = pytest.importorskip("mavsdk")

from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action, ActionError  # noqa: E402
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry  # noqa: E402

from hrt.clock import WallClock  # noqa: E402
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint, run_endpoints  # noqa: E402
from vehicles.uav.point_mass import PointMassVehicle  # noqa: E402

SPEED = 20.0
M_PER_DEG_LAT = 111_200.0  # near 47 N; only used to place targets a few tens of metres away


def wait_until(predicate, timeout_s: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


class Flight:
    """An endpoint stepped in a thread at SPEED x real time, and a MAVSDK ground station connected to it."""

    def __init__(self, flavour: str) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:  # a free port for MAVSDK to listen on
            probe.bind(("127.0.0.1", 0))
            gcs_port = probe.getsockname()[1]
        self.clock = WallClock(speed=SPEED)
        self.endpoint = MavlinkVehicleEndpoint(PointMassVehicle(), self.clock, listen=("127.0.0.1", 0),
                                               gcs=("127.0.0.1", gcs_port), flavour=flavour,
                                               params={"FS_LINK_HOLD_S": 60.0})
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.sdk.add_any_connection(f"udpin://127.0.0.1:{gcs_port}")
        system = self.sdk.first_autopilot(20.0)
        assert system is not None
        self.action, self.telemetry = Action(system), Telemetry(system)
        self.mission, self.param = Mission(system), Param(system)
        assert wait_until(lambda: self.telemetry.position().absolute_altitude_m > 487.0)
        self.home = self.telemetry.position()

    def _loop(self) -> None:
        while not self._stop.is_set():
            run_endpoints([self.endpoint], self.clock, dt_s=0.2, until_s=self.clock.now_s() + 2.0)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.sdk.destroy()
        self.endpoint.close()

    @property
    def state(self):
        return self.endpoint.autopilot.state

    def take_off(self, alt_m: float) -> None:
        self.action.arm()
        self.action.set_takeoff_altitude(alt_m)
        assert self.action.get_takeoff_altitude() == pytest.approx(alt_m)
        self.action.takeoff()
        assert wait_until(lambda: abs(self.telemetry.position().relative_altitude_m - alt_m) < 0.5)

    def point(self, north_m: float, east_m: float) -> tuple[float, float]:
        lat = self.home.latitude_deg + north_m / M_PER_DEG_LAT
        lon = self.home.longitude_deg + east_m / (M_PER_DEG_LAT * math.cos(math.radians(self.home.latitude_deg)))
        return lat, lon


@pytest.fixture(params=["px4", "ardupilot"])
def flight(request):
    f = Flight(request.param)
    yield f
    f.close()
    assert f.endpoint.counters.handler_errors == 0


def test_action_flight_arm_takeoff_goto_hold_rtl_land_kill(flight):
    f = flight
    assert f.param.get_param_float("RTL_ALT_M") == 30.0
    f.take_off(12.0)
    lat, lon = f.point(40.0, 0.0)
    f.action.set_current_speed(6.0)
    f.action.goto_location(lat, lon, f.home.absolute_altitude_m + 12.0, 0.0)
    assert wait_until(lambda: abs(f.state.north_m - 40.0) < 1.0 and abs(f.state.east_m) < 1.0)
    f.action.hold()
    assert wait_until(lambda: f.telemetry.flight_mode() == FlightMode.HOLD)
    held = (f.state.north_m, f.state.east_m)
    time.sleep(0.5)  # 10 s of mission time: it stays
    assert math.dist(held, (f.state.north_m, f.state.east_m)) < 0.5
    f.action.set_return_to_launch_altitude(20.0)
    assert f.action.get_return_to_launch_altitude() == pytest.approx(20.0)
    f.action.return_to_launch()
    assert wait_until(lambda: f.telemetry.flight_mode() == FlightMode.RETURN_TO_LAUNCH)
    assert wait_until(lambda: f.state.rel_alt_m > 19.5)  # climbs to the return altitude first
    assert wait_until(lambda: f.telemetry.landed_state() == LandedState.ON_GROUND and not f.telemetry.armed())
    assert math.hypot(f.state.north_m, f.state.east_m) < 3.0
    # land in the air, then kill on the ground (in the air a kill is refused: free fall is not simulated)
    f.take_off(8.0)
    with pytest.raises(ActionError):
        f.action.kill()
    f.action.land()
    assert wait_until(lambda: f.telemetry.landed_state() == LandedState.ON_GROUND and not f.telemetry.armed())
    f.action.arm()
    f.action.kill()
    assert wait_until(lambda: not f.telemetry.armed())
    f.action.arm()
    f.action.disarm()
    assert wait_until(lambda: not f.telemetry.armed())


def test_mission_upload_download_start_pause_progress_to_the_end_and_land(flight):
    f = flight
    corners = [(30.0, 0.0), (30.0, 30.0), (0.0, 30.0)]
    items = [MissionItem(*f.point(n, e), 15.0, 8.0, True, acceptance_radius_m=1.0) for n, e in corners]
    items[-1].vehicle_action = MissionItem.VehicleAction.LAND
    f.mission.upload_mission(MissionPlan(items))
    downloaded = f.mission.download_mission().mission_items
    assert [(round(i.latitude_deg, 6), round(i.longitude_deg, 6)) for i in downloaded] == [
        (round(i.latitude_deg, 6), round(i.longitude_deg, 6)) for i in items]
    progress = []
    f.mission.subscribe_mission_progress(lambda p, _: progress.append((p.current, p.total)))
    f.take_off(15.0)
    f.mission.start_mission()
    assert wait_until(lambda: progress and progress[-1][0] >= 1)  # the first corner reached, on to the second
    f.mission.pause_mission()
    assert wait_until(lambda: f.telemetry.flight_mode() == FlightMode.HOLD)
    # in HOLD it brakes from 8 m/s: measure where it holds once it has stopped (a loaded machine may report the
    # mode before the braking is over)
    assert wait_until(lambda: math.hypot(f.state.vn_m_s, f.state.ve_m_s) < 0.2)
    held = (f.state.north_m, f.state.east_m)
    time.sleep(0.5)
    assert math.dist(held, (f.state.north_m, f.state.east_m)) < 1.0  # paused: the mission does not go on
    f.mission.start_mission()
    assert wait_until(lambda: f.mission.is_mission_finished(), 40.0)
    assert wait_until(lambda: f.telemetry.landed_state() == LandedState.ON_GROUND)
    assert math.dist((f.state.north_m, f.state.east_m), corners[-1]) < 2.0  # landed at the last corner
    assert progress and progress[-1] == (3, 3)
    currents = [c for c, _ in progress]
    assert currents == sorted(currents)  # progress only goes forward
    f.mission.clear_mission()
    assert f.mission.download_mission().mission_items == []
