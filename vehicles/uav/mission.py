"""Waypoint missions: the items the vehicle accepts, their checks, and flying them.

Supported items (MAV_CMD): NAV_WAYPOINT (param1 hold time s, param2 acceptance radius m when > 0), NAV_TAKEOFF
(z = altitude), NAV_LAND (lands at x/y, or where it is when x = y = 0), NAV_RETURN_TO_LAUNCH, and DO_CHANGE_SPEED
(param2 m/s for the items after it, -1 no change; any frame: MAVSDK sends it for a waypoint's speed). Supported frames: GLOBAL / GLOBAL_INT (z above mean
sea level) and GLOBAL_RELATIVE_ALT / GLOBAL_RELATIVE_ALT_INT (z above home). Anything else is refused with the
MAV_MISSION_RESULT a ground station shows (UNSUPPORTED_FRAME, UNSUPPORTED, INVALID_PARAM5_X for a point outside
the fence radius, INVALID_PARAM7 for an altitude above the ceiling or below home).

:class:`MissionRunner` flies a validated mission through the SimulatedVehicle API and reports each reached item.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicles.uav.failsafe import fence_violation
from vehicles.uav.geo import LocalFrame
from vehicles.uav.params import ParameterTable
from vehicles.uav.vehicle_api import GuidanceMode, SimulatedVehicle, VehicleState

# MAV_CMD values
NAV_WAYPOINT = 16
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
SUPPORTED_COMMANDS = {NAV_WAYPOINT: "NAV_WAYPOINT", NAV_RETURN_TO_LAUNCH: "NAV_RETURN_TO_LAUNCH",
                      NAV_LAND: "NAV_LAND", NAV_TAKEOFF: "NAV_TAKEOFF", DO_CHANGE_SPEED: "DO_CHANGE_SPEED"}

# MAV_FRAME values
FRAME_GLOBAL = 0
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
ABSOLUTE_FRAMES = {FRAME_GLOBAL, FRAME_GLOBAL_INT}
RELATIVE_FRAMES = {FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT}

# MAV_MISSION_RESULT values
MISSION_ACCEPTED = 0
MISSION_ERROR = 1
MISSION_UNSUPPORTED_FRAME = 2
MISSION_UNSUPPORTED = 3
MISSION_NO_SPACE = 4
MISSION_INVALID_PARAM2 = 7
MISSION_INVALID_PARAM5_X = 10
MISSION_INVALID_PARAM7 = 12
MISSION_INVALID_SEQUENCE = 13
MISSION_DENIED = 14  # not accepting mission commands from this communication partner
MISSION_OPERATION_CANCELLED = 15

MAX_MISSION_ITEMS = 500


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One item as it travels in MISSION_ITEM_INT (x/y in degE7), kept so a download returns it unchanged."""

    seq: int
    frame: int
    command: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float


@dataclass(frozen=True, slots=True)
class ItemTarget:
    """Where an item sends the vehicle, in the local frame; None north/east means 'where it is'."""

    north_m: float | None
    east_m: float | None
    alt_m: float  # above home


class MissionItemError(ValueError):
    def __init__(self, result: int, reason: str) -> None:
        super().__init__(reason)
        self.result = result
        self.reason = reason


def item_target(item: MissionItem, frame: LocalFrame) -> ItemTarget:
    if item.command == NAV_RETURN_TO_LAUNCH:
        return ItemTarget(0.0, 0.0, 0.0)
    alt_m = item.z - frame.home.alt_m if item.frame in ABSOLUTE_FRAMES else item.z
    if item.x == 0 and item.y == 0 and item.command in (NAV_TAKEOFF, NAV_LAND):
        return ItemTarget(None, None, alt_m)
    north_m, east_m, _ = frame.to_local(item.x / 1e7, item.y / 1e7, frame.home.alt_m)
    return ItemTarget(north_m, east_m, alt_m)


def validate_item(item: MissionItem, frame: LocalFrame, params: ParameterTable) -> ItemTarget:
    """The item's target, or MissionItemError with the MAV_MISSION_RESULT and a reason to show."""
    where = f"item {item.seq}"
    if item.command not in SUPPORTED_COMMANDS:
        raise MissionItemError(MISSION_UNSUPPORTED, f"{where}: command {item.command} not supported")
    if item.command == NAV_RETURN_TO_LAUNCH:
        return item_target(item, frame)
    if item.command == DO_CHANGE_SPEED:
        spec = params.spec("CRUISE_SPD_M_S")
        if item.param2 != -1 and not spec.min <= item.param2 <= spec.max:  # NaN fails too
            raise MissionItemError(MISSION_INVALID_PARAM2, f"{where}: speed {item.param2:g} m/s out of range "
                                                           f"[{spec.min:g}, {spec.max:g}]")
        return ItemTarget(None, None, 0.0)
    if item.frame not in ABSOLUTE_FRAMES | RELATIVE_FRAMES:
        raise MissionItemError(MISSION_UNSUPPORTED_FRAME, f"{where}: frame {item.frame} not supported")
    if not math.isfinite(item.z):
        raise MissionItemError(MISSION_INVALID_PARAM7, f"{where}: altitude {item.z} is not a number")
    if not (-900_000_000 <= item.x <= 900_000_000 and -1_800_000_000 <= item.y <= 1_800_000_000):
        raise MissionItemError(MISSION_INVALID_PARAM5_X, f"{where}: lat/lon {item.x}, {item.y} out of range")
    target = item_target(item, frame)
    if item.command != NAV_LAND and target.alt_m <= 0.0:
        raise MissionItemError(MISSION_INVALID_PARAM7, f"{where}: altitude {target.alt_m:.1f} m is not above home")
    north_m = target.north_m or 0.0
    east_m = target.east_m or 0.0
    if math.hypot(north_m, east_m) > 0 or target.alt_m > 0:
        violation = fence_violation(params, north_m, east_m, target.alt_m)
        if violation is not None:
            result = MISSION_INVALID_PARAM7 if "ceiling" in violation else MISSION_INVALID_PARAM5_X
            raise MissionItemError(result, f"{where}: {violation}")
    return target


class MissionRunner:
    """Flies validated items one after the other; ``update`` returns the sequence numbers reached this step."""

    def __init__(self, items: list[MissionItem], frame: LocalFrame, params: ParameterTable) -> None:
        self.items = items
        self.frame = frame
        self.params = params
        self.current = 0
        self.finished = not items
        self._started_item: int | None = None
        self._hold_until_s: float | None = None
        self._land_phase = False
        self._speed_m_s: float | None = None  # set by a DO_CHANGE_SPEED item

    def set_current(self, seq: int) -> None:
        if not 0 <= seq < len(self.items):
            raise IndexError(f"mission has no item {seq} (it has {len(self.items)})")
        self.current = seq
        self.finished = False
        self._started_item = None
        self._hold_until_s = None

    def restart_current(self) -> None:
        """Re-issue the current item's command (after a pause)."""
        self._started_item = None
        self._hold_until_s = None

    def update(self, vehicle: SimulatedVehicle, state: VehicleState, now_s: float) -> list[int]:
        if self.finished:
            return []
        item = self.items[self.current]
        if item.command == DO_CHANGE_SPEED:
            if item.param2 != -1:
                self._speed_m_s = item.param2
            return self._advance()
        target = item_target(item, self.frame)
        if self._started_item != self.current:
            self._start(item, target, vehicle, state)
            self._started_item = self.current
            return []
        if item.command == NAV_LAND and not self._land_phase and state.mode == GuidanceMode.HOLD:
            vehicle.land()  # arrived over the landing point: descend
            self._land_phase = True
            return []
        if not self._reached(item, target, state, now_s):
            return []
        return self._advance()

    def _advance(self) -> list[int]:
        reached = self.current
        self.current += 1
        if self.current >= len(self.items):
            self.current = len(self.items) - 1
            self.finished = True
        self._started_item = None
        self._hold_until_s = None
        return [reached]

    def _start(self, item: MissionItem, target: ItemTarget, vehicle: SimulatedVehicle, state: VehicleState) -> None:
        speed = self.params["CRUISE_SPD_M_S"] if self._speed_m_s is None else self._speed_m_s
        self._land_phase = False
        if item.command == NAV_TAKEOFF:
            if state.landed:
                vehicle.takeoff(target.alt_m)
            else:
                vehicle.goto(state.north_m, state.east_m, target.alt_m, speed)
        elif item.command == NAV_WAYPOINT:
            vehicle.goto(target.north_m, target.east_m, target.alt_m, speed)
        elif item.command == NAV_LAND:
            if target.north_m is None or math.hypot(target.north_m - state.north_m, target.east_m - state.east_m) < 1.0:
                vehicle.land()
                self._land_phase = True
            else:
                vehicle.goto(target.north_m, target.east_m, max(state.rel_alt_m, 2.0), speed)
        elif item.command == NAV_RETURN_TO_LAUNCH:
            vehicle.return_to_launch(self.params["RTL_ALT_M"])

    def _reached(self, item: MissionItem, target: ItemTarget, state: VehicleState, now_s: float) -> bool:
        radius_m = self.params["NAV_ACC_RAD_M"]
        if item.command == NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 > 0:
            radius_m = item.param2
        if item.command == NAV_TAKEOFF:
            return abs(state.rel_alt_m - target.alt_m) < radius_m
        if item.command == NAV_WAYPOINT:
            distance_m = math.dist((state.north_m, state.east_m, state.rel_alt_m), (target.north_m, target.east_m, target.alt_m))
            if distance_m >= radius_m:
                return False
            if self._hold_until_s is None:
                self._hold_until_s = now_s + max(0.0, item.param1)
            return now_s >= self._hold_until_s
        if item.command == NAV_LAND:
            return self._land_phase and state.landed
        return state.landed  # NAV_RETURN_TO_LAUNCH
