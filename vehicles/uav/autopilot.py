"""The vehicle's decision layer above the flight model: flight modes, the latched stop, missions, failsafes.

Protocol-free: the MAVLink endpoint translates messages into these calls and the outcomes back into
COMMAND_ACK / STATUSTEXT. Each request returns an :class:`Outcome` whose ``result`` is a MAV_RESULT value:
ACCEPTED, TEMPORARILY_REJECTED (valid, but not in the current state: e.g. land while on the ground) or DENIED
(invalid arguments: e.g. a target outside the fence), with the reason a ground station shows.

The latched stop: a pause, an operator HOLD and every failsafe action leave the vehicle holding/returning/landing
with ``latched`` set. While latched, nothing automatic resumes the flight -- not the mission, not a stream of
guided setpoints, not the link coming back -- only an explicit command (continue, set mode, reposition, mission
start, takeoff) does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicles.uav.failsafe import FailsafeAction, FailsafeMonitor, fence_violation
from vehicles.uav.flight_mode import FlightMode
from vehicles.uav.geo import LocalFrame
from vehicles.uav.mission import MissionItem, MissionRunner
from vehicles.uav.params import ParameterTable
from vehicles.uav.vehicle_api import GuidanceMode, SimulatedVehicle, VehicleState

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4

# MAV_SEVERITY values for the notices
SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_NOTICE, SEVERITY_INFO = 2, 4, 5, 6


@dataclass(frozen=True, slots=True)
class Outcome:
    result: int
    reason: str = ""


@dataclass(frozen=True, slots=True)
class Notice:
    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class _Resume:
    mode: FlightMode
    target: tuple[float, float, float, float] | None  # north, east, alt, speed of a guided goto


OK = Outcome(ACCEPTED)


class Autopilot:
    def __init__(self, vehicle: SimulatedVehicle, frame: LocalFrame, params: ParameterTable) -> None:
        self.vehicle = vehicle
        self.frame = frame
        self.params = params
        self.failsafe = FailsafeMonitor(params)
        self.mode = FlightMode.STANDBY
        self.latched: str | None = None
        self.failsafe_active = False
        self.mission_items: list[MissionItem] = []
        self.runner: MissionRunner | None = None
        self.mission_complete = False
        self._takeoff_alt_m = math.nan  # the altitude of the take-off under way (in mode TAKEOFF)
        self._guided_target: tuple[float, float, float, float] | None = None
        self._resume: _Resume | None = None
        self._notices: list[Notice] = []
        self._reached: list[int] = []
        self._state = vehicle.state()

    # -- what the endpoint reads -----------------------------------------------------------------------------

    @property
    def state(self) -> VehicleState:
        return self._state

    def flying(self) -> bool:
        return self._state.armed and not self._state.landed

    @property
    def has_news(self) -> bool:
        """Notices or reached mission items waiting to be taken."""
        return bool(self._notices or self._reached)

    def take_notices(self) -> list[Notice]:
        notices, self._notices = self._notices, []
        return notices

    def take_reached(self) -> list[int]:
        reached, self._reached = self._reached, []
        return reached

    def mission_seq(self) -> int:
        return self.runner.current if self.runner is not None else 0

    # -- commands -----------------------------------------------------------------------------------------------

    def arm(self) -> Outcome:
        if self._state.armed:
            return OK
        if not self._state.healthy:
            return Outcome(TEMPORARILY_REJECTED, "Arming refused: vehicle unhealthy")
        if 100.0 * self._state.battery_remaining < self.params["FS_BATT_CRIT_PCT"]:
            return Outcome(TEMPORARILY_REJECTED, "Arming refused: battery critical")
        if not self.vehicle.arm():
            return Outcome(TEMPORARILY_REJECTED, "Arming refused by the flight model")
        self._refresh()
        self.mode = FlightMode.STANDBY
        self._notice(SEVERITY_INFO, "Armed")
        return OK

    def disarm(self) -> Outcome:
        if not self._state.armed:
            return OK
        if not self.vehicle.disarm():
            return Outcome(TEMPORARILY_REJECTED, "Disarm refused: in the air, land first")
        self._refresh()
        self.mode = FlightMode.STANDBY
        self._notice(SEVERITY_INFO, "Disarmed")
        return OK

    def takeoff(self, alt_m: float | None) -> Outcome:
        alt_m = self.params["TKOFF_ALT_M"] if alt_m is None or math.isnan(alt_m) else alt_m
        if not self._state.armed:
            return Outcome(TEMPORARILY_REJECTED, "Takeoff refused: not armed")
        if self.mode is FlightMode.TAKEOFF:
            # a take-off under way: the same command again (a ground station resending it because the ACK was
            # lost, confirmation > 0) is what it is doing already; a different altitude has to wait
            if alt_m == self._takeoff_alt_m:
                return Outcome(ACCEPTED, f"Takeoff to {alt_m:.1f} m already under way")
            return Outcome(TEMPORARILY_REJECTED, f"Takeoff refused: taking off to {self._takeoff_alt_m:.1f} m")
        if not self._state.landed:
            return Outcome(TEMPORARILY_REJECTED, "Takeoff refused: already flying")
        if not alt_m > 0:
            return Outcome(DENIED, f"Takeoff refused: altitude {alt_m:.1f} m is not above home")
        violation = fence_violation(self.params, self._state.north_m, self._state.east_m, alt_m)
        if violation:
            return Outcome(DENIED, f"Takeoff refused: {violation}")
        if not self.vehicle.takeoff(alt_m):
            return Outcome(FAILED, "Takeoff refused by the flight model")
        self._takeoff_alt_m = alt_m
        self._enter(FlightMode.TAKEOFF)
        return OK

    def reset_battery(self, fraction: float) -> Outcome:
        """The pack swapped or recharged at a charging place: only landed and disarmed (``fraction`` is checked
        by the caller, 0..1)."""
        if self._state.armed or not self._state.landed:
            return Outcome(TEMPORARILY_REJECTED, "Battery reset refused: land and disarm first")
        if not self.vehicle.set_battery_remaining(fraction):
            return Outcome(FAILED, "Battery reset refused by the flight model")
        self._refresh()
        self.failsafe.battery_replaced()
        return Outcome(ACCEPTED, f"Battery reset to {100.0 * fraction:g}%")

    def land(self) -> Outcome:
        if not self.flying():
            return Outcome(TEMPORARILY_REJECTED, "Land refused: not flying")
        self._remember_task()
        self.vehicle.land()
        self._enter(FlightMode.LAND)
        return OK

    def return_to_launch(self) -> Outcome:
        if not self.flying():
            return Outcome(TEMPORARILY_REJECTED, "RTL refused: not flying")
        self._remember_task()
        self.vehicle.return_to_launch(self.params["RTL_ALT_M"])
        self._enter(FlightMode.RTL)
        return OK

    def reposition(self, north_m: float, east_m: float, alt_m: float, speed_m_s: float | None) -> Outcome:
        if not self.flying():
            return Outcome(TEMPORARILY_REJECTED, "Reposition refused: not flying")
        checked = self._check_target(north_m, east_m, alt_m, "Reposition")
        if checked is not None:
            return checked
        speed = self.params["CRUISE_SPD_M_S"] if speed_m_s is None or not speed_m_s > 0 else speed_m_s
        self._guided_target = (north_m, east_m, alt_m, speed)
        self.vehicle.goto(north_m, east_m, alt_m, speed)
        self._enter(FlightMode.GUIDED)
        return OK

    def guided_setpoint(self, north_m: float, east_m: float, alt_m: float) -> Outcome:
        """A streamed position target: followed only in GUIDED (or an unlatched HOLD), never while latched."""
        if self.latched is not None:
            return Outcome(TEMPORARILY_REJECTED, f"Setpoint ignored: stopped ({self.latched}); send continue")
        if not self.flying() or self.mode not in (FlightMode.GUIDED, FlightMode.HOLD):
            return Outcome(TEMPORARILY_REJECTED, f"Setpoint ignored in {self.mode.name}")
        checked = self._check_target(north_m, east_m, alt_m, "Setpoint")
        if checked is not None:
            return checked
        speed = self.params["CRUISE_SPD_M_S"]
        self._guided_target = (north_m, east_m, alt_m, speed)
        self.vehicle.goto(north_m, east_m, alt_m, speed)
        self.mode = FlightMode.GUIDED
        return OK

    def pause(self) -> Outcome:
        if not self.flying():
            return Outcome(TEMPORARILY_REJECTED, "Pause refused: not flying")
        self._remember_task()
        self.vehicle.hold()
        self.mode = FlightMode.HOLD
        self.latched = "paused by operator"
        self._notice(SEVERITY_NOTICE, "Paused: holding until continue")
        return OK

    def resume(self) -> Outcome:
        if not self.flying():
            return Outcome(TEMPORARILY_REJECTED, "Continue refused: not flying")
        resume, self._resume = self._resume, None
        self.latched = None
        self.failsafe_active = False
        if resume is None:
            self.vehicle.hold()
            self.mode = FlightMode.HOLD
            return Outcome(ACCEPTED, "Continue: nothing to resume, holding")
        if resume.mode is FlightMode.MISSION and self.runner is not None:
            self.runner.restart_current()
            self.mode = FlightMode.MISSION
        elif resume.mode is FlightMode.GUIDED and resume.target is not None:
            self._guided_target = resume.target
            self.vehicle.goto(*resume.target)
            self.mode = FlightMode.GUIDED
        else:
            self.vehicle.hold()
            self.mode = FlightMode.HOLD
        self._notice(SEVERITY_NOTICE, f"Continuing in {self.mode.name}")
        return OK

    def set_mode(self, mode: FlightMode) -> Outcome:
        if mode is FlightMode.STANDBY:
            return OK if self._state.landed else Outcome(TEMPORARILY_REJECTED, "STANDBY only on the ground")
        if mode is FlightMode.TAKEOFF:
            return self.takeoff(None)
        if mode is FlightMode.LAND:
            return self.land()
        if mode is FlightMode.RTL:
            return self.return_to_launch()
        if mode is FlightMode.MISSION:
            return self.start_mission(None)
        if not self.flying():
            return Outcome(TEMPORARILY_REJECTED, f"{mode.name} refused: not flying")
        self._remember_task()
        self.vehicle.hold()
        self._guided_target = None
        self._enter(mode)
        if mode is FlightMode.HOLD:
            self.latched = "hold by operator"
        return OK

    def start_mission(self, first_seq: int | None) -> Outcome:
        if not self.mission_items:
            return Outcome(TEMPORARILY_REJECTED, "Mission start refused: no mission")
        if not self._state.armed:
            return Outcome(TEMPORARILY_REJECTED, "Mission start refused: not armed")
        if self.runner is None:
            self.runner = MissionRunner(self.mission_items, self.frame, self.params)
        if first_seq is not None:
            if not 0 <= first_seq < len(self.mission_items):
                return Outcome(DENIED, f"Mission start refused: no item {first_seq}")
            self.runner.set_current(first_seq)
        elif self.runner.finished:
            self.runner.set_current(0)
        else:
            self.runner.restart_current()
        self.mission_complete = False
        self._enter(FlightMode.MISSION)
        return OK

    def set_mission_current(self, seq: int) -> Outcome:
        if not 0 <= seq < len(self.mission_items):
            return Outcome(DENIED, f"No mission item {seq} (mission has {len(self.mission_items)})")
        if self.runner is None:
            self.runner = MissionRunner(self.mission_items, self.frame, self.params)
        self.runner.set_current(seq)
        return OK

    def upload_refusal(self) -> str | None:
        return "flying the mission; pause it first" if self.mode is FlightMode.MISSION else None

    def set_mission(self, items: list[MissionItem]) -> None:
        self.mission_items = list(items)
        self.runner = MissionRunner(self.mission_items, self.frame, self.params) if items else None
        self.mission_complete = False

    # -- time -----------------------------------------------------------------------------------------------

    def link_heartbeat(self, now_s: float) -> None:
        self.failsafe.link_heartbeat(now_s)

    def step(self, dt_s: float, now_s: float) -> None:
        self.vehicle.step(dt_s)
        self._refresh()
        state = self._state
        if self.mode is FlightMode.MISSION and self.runner is not None:
            self._step_mission(state, now_s)
        elif self.mode is FlightMode.TAKEOFF and state.mode == GuidanceMode.HOLD:
            self.mode = FlightMode.HOLD
        if self.mode is not FlightMode.STANDBY and state.landed and not state.armed:
            self._enter(FlightMode.STANDBY)
        if not state.healthy and self.mode is not FlightMode.STANDBY and not self.failsafe_active:
            self.failsafe_active = True
            self._notice(0, "Emergency: flight model diverged")
        for event in self.failsafe.update(now_s, state):
            self._apply_failsafe(event.action, event.reason)

    def _step_mission(self, state: VehicleState, now_s: float) -> None:
        reached = self.runner.update(self.vehicle, state, now_s)
        self._reached.extend(reached)
        if self.runner.finished:
            self.mission_complete = True
            self._notice(SEVERITY_INFO, "Mission complete")
            self._refresh()
            if self.flying():
                self.vehicle.hold()
                self.mode = FlightMode.HOLD
            else:
                self.mode = FlightMode.STANDBY

    def _apply_failsafe(self, action: FailsafeAction, reason: str) -> None:
        if self._protection_level() >= action:
            self._notice(SEVERITY_WARNING, reason + " (already doing so)")
            return
        self._remember_task()
        if action is FailsafeAction.HOLD:
            self.vehicle.hold()
            self.mode = FlightMode.HOLD
        elif action is FailsafeAction.RTL:
            self.vehicle.return_to_launch(self.params["RTL_ALT_M"])
            self.mode = FlightMode.RTL
        else:
            self.vehicle.land()
            self.mode = FlightMode.LAND
        self.latched = reason
        self.failsafe_active = True
        self._notice(SEVERITY_CRITICAL, reason)

    def _protection_level(self) -> int:
        if self.mode is FlightMode.LAND:
            return FailsafeAction.LAND
        if self.mode is FlightMode.RTL:
            return FailsafeAction.RTL
        if self.mode is FlightMode.HOLD and self.latched is not None:
            return FailsafeAction.HOLD
        return 0

    # -- helpers --------------------------------------------------------------------------------------------

    def _refresh(self) -> None:
        self._state = self.vehicle.state()

    def _enter(self, mode: FlightMode) -> None:
        """An explicit mode change: it releases the latched stop."""
        self.mode = mode
        self.latched = None
        self.failsafe_active = False

    def _remember_task(self) -> None:
        if self.mode is FlightMode.MISSION:
            self._resume = _Resume(FlightMode.MISSION, None)
        elif self.mode is FlightMode.GUIDED and self._guided_target is not None:
            self._resume = _Resume(FlightMode.GUIDED, self._guided_target)

    def _check_target(self, north_m: float, east_m: float, alt_m: float, what: str) -> Outcome | None:
        if not all(math.isfinite(v) for v in (north_m, east_m, alt_m)):
            return Outcome(DENIED, f"{what} refused: target is not a number")
        if not alt_m > 0:
            return Outcome(DENIED, f"{what} refused: altitude {alt_m:.1f} m is not above home")
        violation = fence_violation(self.params, north_m, east_m, alt_m)
        if violation:
            return Outcome(DENIED, f"{what} refused: target {violation}")
        return None

    def _notice(self, severity: int, text: str) -> None:
        self._notices.append(Notice(severity, text))
