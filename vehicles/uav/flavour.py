"""How the vehicle names and numbers its flight modes on the wire: one *flavour* per ground-station family.

A ground station decodes HEARTBEAT.custom_mode by the table of the autopilot the heartbeat names: QGroundControl,
MAVSDK and pymavlink/MAVProxy read PX4's main/sub modes when ``autopilot`` is MAV_AUTOPILOT_PX4 and ArduCopter's
mode numbers when it is MAV_AUTOPILOT_ARDUPILOTMEGA; for any other autopilot MAVProxy still applies ArduCopter's
table and MAVSDK sends PX4's encoding. So the endpoint speaks one of:

* ``px4`` (the default): MAV_AUTOPILOT_PX4, custom_mode = sub_mode << 24 | main_mode << 16 (PX4's
  ``px4_custom_mode.h``), DO_SET_MODE param2 = main mode, param3 = sub mode. Only AUTO sub-modes exist here.
* ``ardupilot``: MAV_AUTOPILOT_ARDUPILOTMEGA, ArduCopter's mode numbers (GUIDED 4, LOITER 5, RTL 6, AUTO 3,
  LAND 9, BRAKE 17), DO_SET_MODE param2 = that number.
* ``generic``: MAV_AUTOPILOT_GENERIC with this project's own numbers (10-16), for tools that read the standard
  modes (AVAILABLE_MODES) and nothing else.

Each is a partial emulation: the modes it has, every other mode of that autopilot refused with the reason
(docs/uav_endpoint.md has the tables). Every flavour also maps its modes to MAVLink's standard modes
(MAV_STANDARD_MODE), which AVAILABLE_MODES, CURRENT_MODE and MAV_CMD_DO_SET_STANDARD_MODE use.
Protocol-free: numbers in, :class:`~vehicles.uav.flight_mode.FlightMode` or a refusal out.
"""

from __future__ import annotations

from dataclasses import dataclass

from vehicles.uav.flight_mode import FlightMode

# MAV_AUTOPILOT values
AUTOPILOT_GENERIC, AUTOPILOT_ARDUPILOTMEGA, AUTOPILOT_PX4 = 0, 3, 12
# MAV_STANDARD_MODE values (common.xml)
STD_NON_STANDARD, STD_POSITION_HOLD, STD_SAFE_RECOVERY, STD_MISSION, STD_LAND, STD_TAKEOFF = 0, 1, 5, 6, 7, 8
# MAV_MODE_PROPERTY flags
PROPERTY_NOT_USER_SELECTABLE = 2

NO_STICKS = "needs a pilot's sticks (no RC input in this simulation)"


@dataclass(frozen=True, slots=True)
class ModeEntry:
    """One mode as AVAILABLE_MODES lists it."""

    name: str  # as the autopilot's own ground stations name it
    mode: FlightMode
    custom_mode: int  # the HEARTBEAT encoding
    standard_mode: int  # MAV_STANDARD_MODE
    user_selectable: bool = True


@dataclass(frozen=True, slots=True)
class ModeRefusal:
    """A mode request the vehicle does not have: the reason a ground station shows."""

    reason: str


@dataclass(frozen=True)
class Flavour:
    name: str
    autopilot: int
    entries: tuple[ModeEntry, ...]  # the modes the vehicle has, listed in AVAILABLE_MODES
    shown_as: dict[FlightMode, int]  # HEARTBEAT custom_mode of every internal mode (several may share one)
    requests: dict[int, FlightMode]  # custom_mode (packed as in HEARTBEAT) a request may name -> mode
    refused: dict[int, str]  # custom_mode of the autopilot's other modes -> why they are refused
    names: dict[int, str]  # custom_mode -> name, for messages
    param_aliases: dict[str, str]  # the autopilot's parameter names for ours (same units)

    def custom_mode(self, mode: FlightMode) -> int:
        return self.shown_as[mode]

    def standard_mode(self, mode: FlightMode) -> int:
        return _STANDARD.get(mode, STD_NON_STANDARD)

    def shown_standard_mode(self, mode: FlightMode) -> int:
        """The standard mode CURRENT_MODE reports in ``mode``: the one AVAILABLE_MODES gives the custom mode the
        vehicle shows (several internal modes may show one custom mode, PX4's Hold on the ground, in guided flight
        and holding; a ground station pairs the two numbers by that list)."""
        shown = self.shown_as[mode]
        for entry in self.entries:
            if entry.custom_mode == shown:
                return entry.standard_mode
        return STD_NON_STANDARD

    def pack(self, param2: float, param3: float) -> int | None:
        """DO_SET_MODE's custom mode params as a HEARTBEAT-style custom_mode; None if not whole numbers."""
        main, sub = _whole(param2), _whole(param3)
        if main is None:
            return None
        if self.autopilot == AUTOPILOT_PX4:
            if sub is None:
                sub = 0
            if not (0 <= main <= 255 and 0 <= sub <= 255):
                return None
            return sub << 24 | main << 16
        return main if 0 <= main <= 0xFFFFFFFF else None

    def decode(self, custom_mode: int | None) -> FlightMode | ModeRefusal:
        """The mode a request for ``custom_mode`` (HEARTBEAT encoding) asks for, or why it is refused."""
        if custom_mode is None:
            return ModeRefusal("Set mode: custom mode is not a whole number")
        mode = self.requests.get(custom_mode)
        if mode is not None:
            return mode
        label = self.describe(custom_mode)
        reason = self.refused.get(custom_mode)
        if reason is not None:
            return ModeRefusal(f"Mode {label} refused: {reason}")
        return ModeRefusal(f"Mode {label} unknown to this {self.name} vehicle")

    def decode_standard(self, standard_mode: int | None) -> FlightMode | ModeRefusal:
        for entry in self.entries:
            if entry.standard_mode == standard_mode and entry.standard_mode != STD_NON_STANDARD:
                return entry.mode
        return ModeRefusal(f"Standard mode {standard_mode} not available")

    def describe(self, custom_mode: int) -> str:
        name = self.names.get(custom_mode)
        if self.autopilot == AUTOPILOT_PX4:
            number = f"{custom_mode >> 16 & 0xFF}.{custom_mode >> 24 & 0xFF}"
        else:
            number = str(custom_mode)
        return f"{name} ({number})" if name else number


_STANDARD = {
    FlightMode.HOLD: STD_POSITION_HOLD,
    FlightMode.RTL: STD_SAFE_RECOVERY,
    FlightMode.MISSION: STD_MISSION,
    FlightMode.LAND: STD_LAND,
    FlightMode.TAKEOFF: STD_TAKEOFF,
}


def _whole(value: float) -> int | None:
    if value != value or value in (float("inf"), float("-inf")) or value != int(value):
        return None
    return int(value)


def _px4(main: int, sub: int = 0) -> int:
    return sub << 24 | main << 16


# PX4 (px4_custom_mode.h): main modes MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4, ACRO 5, OFFBOARD 6, STABILIZED 7,
# RATTITUDE 8; AUTO sub-modes READY 1, TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6, RTGS 7, FOLLOW_TARGET 8,
# PRECLAND 9. PX4 flies a DO_REPOSITION in Hold (AUTO.LOITER), so GUIDED shows as Hold, as does standing by.
PX4_HOLD, PX4_TAKEOFF, PX4_MISSION, PX4_RTL, PX4_LAND = _px4(4, 3), _px4(4, 2), _px4(4, 4), _px4(4, 5), _px4(4, 6)
PX4 = Flavour(
    name="px4",
    autopilot=AUTOPILOT_PX4,
    entries=(
        ModeEntry("Takeoff", FlightMode.TAKEOFF, PX4_TAKEOFF, STD_TAKEOFF),
        ModeEntry("Hold", FlightMode.HOLD, PX4_HOLD, STD_POSITION_HOLD),
        ModeEntry("Mission", FlightMode.MISSION, PX4_MISSION, STD_MISSION),
        ModeEntry("Return", FlightMode.RTL, PX4_RTL, STD_SAFE_RECOVERY),
        ModeEntry("Land", FlightMode.LAND, PX4_LAND, STD_LAND),
    ),
    shown_as={FlightMode.STANDBY: PX4_HOLD, FlightMode.HOLD: PX4_HOLD, FlightMode.GUIDED: PX4_HOLD,
              FlightMode.TAKEOFF: PX4_TAKEOFF, FlightMode.MISSION: PX4_MISSION, FlightMode.RTL: PX4_RTL,
              FlightMode.LAND: PX4_LAND},
    requests={PX4_HOLD: FlightMode.HOLD, PX4_TAKEOFF: FlightMode.TAKEOFF, PX4_MISSION: FlightMode.MISSION,
              PX4_RTL: FlightMode.RTL, PX4_LAND: FlightMode.LAND},
    refused={
        _px4(1): NO_STICKS, _px4(2): NO_STICKS, _px4(3): NO_STICKS, _px4(5): NO_STICKS, _px4(7): NO_STICKS,
        _px4(8): NO_STICKS,
        _px4(6): ("offboard is not emulated: stream position setpoints in Guided or the hold after take-off (a "
                  "selected Hold ignores them until continue), or send DO_REPOSITION"),
        _px4(4, 1): "Ready is not a mode one can ask for",
        _px4(4, 7): "no GPS-less return in this simulation", _px4(4, 8): "follow-me is not emulated",
        _px4(4, 9): "precision landing is not emulated",
    },
    names={_px4(1): "MANUAL", _px4(2): "ALTCTL", _px4(3): "POSCTL", _px4(5): "ACRO", _px4(6): "OFFBOARD",
           _px4(7): "STABILIZED", _px4(8): "RATTITUDE", _px4(4, 1): "READY", PX4_TAKEOFF: "TAKEOFF",
           PX4_HOLD: "LOITER", PX4_MISSION: "MISSION", PX4_RTL: "RTL", PX4_LAND: "LAND", _px4(4, 7): "RTGS",
           _px4(4, 8): "FOLLOWME", _px4(4, 9): "PRECLAND"},
    param_aliases={"MIS_TAKEOFF_ALT": "TKOFF_ALT_M", "RTL_RETURN_ALT": "RTL_ALT_M", "MPC_XY_CRUISE": "CRUISE_SPD_M_S",
                   "NAV_ACC_RAD": "NAV_ACC_RAD_M"},
)

# ArduCopter's mode numbers (ArduCopter/mode.h). Standing by and taking off show as GUIDED, as an ArduCopter
# does when a ground station takes off with "mode guided; arm throttle; takeoff 10".
AC_AUTO, AC_GUIDED, AC_LOITER, AC_RTL, AC_LAND, AC_BRAKE = 3, 4, 5, 6, 9, 17
ARDUPILOT = Flavour(
    name="ardupilot",
    autopilot=AUTOPILOT_ARDUPILOTMEGA,
    entries=(
        ModeEntry("AUTO", FlightMode.MISSION, AC_AUTO, STD_MISSION),
        ModeEntry("GUIDED", FlightMode.GUIDED, AC_GUIDED, STD_NON_STANDARD),
        ModeEntry("LOITER", FlightMode.HOLD, AC_LOITER, STD_POSITION_HOLD),
        ModeEntry("RTL", FlightMode.RTL, AC_RTL, STD_SAFE_RECOVERY),
        ModeEntry("LAND", FlightMode.LAND, AC_LAND, STD_LAND),
        ModeEntry("BRAKE", FlightMode.HOLD, AC_BRAKE, STD_NON_STANDARD),
    ),
    shown_as={FlightMode.STANDBY: AC_GUIDED, FlightMode.TAKEOFF: AC_GUIDED, FlightMode.GUIDED: AC_GUIDED,
              FlightMode.HOLD: AC_LOITER, FlightMode.MISSION: AC_AUTO, FlightMode.RTL: AC_RTL,
              FlightMode.LAND: AC_LAND},
    requests={AC_AUTO: FlightMode.MISSION, AC_GUIDED: FlightMode.GUIDED, AC_LOITER: FlightMode.HOLD,
              AC_BRAKE: FlightMode.HOLD, AC_RTL: FlightMode.RTL, AC_LAND: FlightMode.LAND},
    refused={
        0: NO_STICKS, 1: NO_STICKS, 2: NO_STICKS, 11: NO_STICKS, 13: NO_STICKS, 14: NO_STICKS, 16: NO_STICKS,
        20: NO_STICKS, 22: NO_STICKS, 28: NO_STICKS,
        7: "circle is not emulated", 15: "autotune is not emulated", 18: "throw launch is not emulated",
        19: "ADS-B avoidance is not emulated", 21: "no SmartRTL path is kept; use RTL",
        23: "follow is not emulated", 24: "ZigZag is not emulated", 25: "system identification is not emulated",
        26: "autorotation is not emulated", 27: "use RTL",
    },
    names={0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 7: "CIRCLE",
           9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE", 16: "POSHOLD", 17: "BRAKE", 18: "THROW",
           19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL", 22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG",
           25: "SYSTEMID", 26: "AUTOROTATE", 27: "AUTO_RTL", 28: "TURTLE"},
    param_aliases={},
)

GENERIC = Flavour(
    name="generic",
    autopilot=AUTOPILOT_GENERIC,
    entries=tuple(ModeEntry(mode.name, mode, int(mode), _STANDARD.get(mode, STD_NON_STANDARD),
                            user_selectable=mode is not FlightMode.STANDBY) for mode in FlightMode),
    shown_as={mode: int(mode) for mode in FlightMode},
    requests={int(mode): mode for mode in FlightMode},
    refused={},
    names={int(mode): mode.name for mode in FlightMode},
    param_aliases={},
)

FLAVOURS: dict[str, Flavour] = {flavour.name: flavour for flavour in (PX4, ARDUPILOT, GENERIC)}
DEFAULT_FLAVOUR = "px4"


def flavour_named(name: str) -> Flavour:
    """The flavour called ``name``; ValueError naming the choices otherwise."""
    try:
        return FLAVOURS[name]
    except KeyError:
        raise ValueError(f"unknown flavour {name!r}: choose one of {', '.join(FLAVOURS)}") from None
