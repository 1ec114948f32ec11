"""The vehicle's parameters: names, types, defaults, ranges and meaning, and the rules for setting them.

This is the table the MAVLink parameter protocol serves (PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET
-> PARAM_VALUE). Integer parameters travel C-cast into the float ``param_value`` field
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST), as ArduPilot does. A set with the wrong MAV_PARAM_TYPE, a value
outside the range, a non-integer value for an integer parameter, or an unknown name is refused: the value
stays as it was and the caller gets the reason to show.

Aliases are the names an emulated autopilot's tools look for (PX4's MIS_TAKEOFF_ALT for TKOFF_ALT_M, as MAVSDK
sets it): listed after the own parameters, in the same units and range, reading and writing the same value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from types import MappingProxyType


class ParamType(IntEnum):
    """The MAV_PARAM_TYPE values used here."""

    INT32 = 6  # MAV_PARAM_TYPE_INT32
    REAL32 = 9  # MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True, slots=True)
class ParamSpec:
    name: str  # at most 16 characters (MAVLink param_id)
    type: ParamType
    default: float
    min: float
    max: float
    description: str


# The failsafe times and thresholds are documented here and in docs/uav_endpoint.md.
PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("TKOFF_ALT_M", ParamType.REAL32, 10.0, 1.0, 120.0, "takeoff altitude above home when none is given"),
    ParamSpec("RTL_ALT_M", ParamType.REAL32, 30.0, 5.0, 120.0, "return-to-launch altitude above home (at least)"),
    ParamSpec("CRUISE_SPD_M_S", ParamType.REAL32, 8.0, 0.5, 15.0, "speed of missions and repositions"),
    ParamSpec("NAV_ACC_RAD_M", ParamType.REAL32, 2.0, 0.2, 20.0, "a waypoint is reached within this radius"),
    ParamSpec("FS_LINK_ENABLE", ParamType.INT32, 1, 0, 1, "1: act on loss of the controlling link"),
    ParamSpec("FS_LINK_HOLD_S", ParamType.REAL32, 5.0, 1.0, 120.0, "no GCS/companion heartbeat this long: hold"),
    ParamSpec("FS_LINK_RTL_S", ParamType.REAL32, 10.0, 0.0, 600.0, "then, still no heartbeat this much longer: return"),
    ParamSpec("FS_BATT_ENABLE", ParamType.INT32, 1, 0, 1, "1: act on low battery"),
    ParamSpec("FS_BATT_LOW_PCT", ParamType.REAL32, 25.0, 5.0, 80.0, "battery below this: return to launch"),
    ParamSpec("FS_BATT_CRIT_PCT", ParamType.REAL32, 10.0, 1.0, 50.0, "battery below this: land where it is"),
    ParamSpec("FENCE_ENABLE", ParamType.INT32, 1, 0, 1, "1: cylindrical geofence around home is active"),
    ParamSpec("FENCE_RADIUS_M", ParamType.REAL32, 500.0, 10.0, 10000.0, "fence radius around home"),
    ParamSpec("FENCE_ALT_MAX_M", ParamType.REAL32, 120.0, 5.0, 1000.0, "fence ceiling above home"),
)


class ParamError(ValueError):
    """A refused parameter operation; the message is what a ground station shows."""


class ParameterTable:
    """Current values of :data:`PARAM_SPECS`, in a stable order (the index of PARAM_VALUE)."""

    def __init__(self, overrides: dict[str, float] | None = None, aliases: dict[str, str] | None = None) -> None:
        self._specs = {spec.name: spec for spec in PARAM_SPECS}
        self._names = [spec.name for spec in PARAM_SPECS]
        self._values = {spec.name: float(spec.default) for spec in PARAM_SPECS}
        self.values = MappingProxyType(self._values)  # read-only live view: a C-level lookup for hot paths
        self._alias_of: dict[str, str] = {}
        for alias, name in (aliases or {}).items():
            if name not in self._specs or alias in self._specs or len(alias) > 16:
                raise ValueError(f"parameter alias {alias!r} -> {name!r} is not valid")
            self._alias_of[alias] = name
            self._names.append(alias)
        for name, value in (overrides or {}).items():
            spec = self.spec(name)
            self.set(name, float(value), spec.type)

    def __len__(self) -> int:
        return len(self._names)

    def __getitem__(self, name: str) -> float:
        return self._values[self._alias_of.get(name, name)]

    def names(self) -> list[str]:
        return list(self._names)

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._names):
            raise ParamError(f"no parameter at index {index} (there are {len(self._names)})")
        return self._names[index]

    def spec(self, name: str) -> ParamSpec:
        """The spec of ``name`` (an alias gets its parameter's spec, renamed)."""
        try:
            return self._specs[name]
        except KeyError:
            pass
        own = self._alias_of.get(name)
        if own is None:
            raise ParamError(f"unknown parameter {name!r}")
        spec = self._specs[own]
        return ParamSpec(name, spec.type, spec.default, spec.min, spec.max, f"{spec.description} (as {own})")

    def set(self, name: str, value: float, param_type: int) -> float:
        """Set ``name`` to ``value`` sent as ``param_type``; returns the new value or raises ParamError."""
        spec = self.spec(name)
        if param_type != spec.type:
            raise ParamError(f"{name}: wrong type {param_type}, expected {spec.type.name} ({int(spec.type)})")
        if not math.isfinite(value):
            raise ParamError(f"{name}: value {value} is not a finite number")
        if spec.type is ParamType.INT32 and value != int(value):
            raise ParamError(f"{name}: {value} is not an integer")
        if not spec.min <= value <= spec.max:
            raise ParamError(f"{name}: {value:g} out of range [{spec.min:g}, {spec.max:g}]")
        own = self._alias_of.get(name, name)
        self._values[own] = float(value)
        return self._values[own]
