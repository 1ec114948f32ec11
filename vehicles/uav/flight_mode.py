"""The autopilot's flight modes, inside the vehicle. On the wire each flavour (``vehicles.uav.flavour``) names
and numbers them as its autopilot does; these values are the ``generic`` flavour's HEARTBEAT.custom_mode.

base_mode always carries CUSTOM_MODE_ENABLED, STABILIZE_ENABLED and GUIDED_ENABLED, AUTO_ENABLED in
MISSION/RTL/LAND/TAKEOFF, and SAFETY_ARMED while armed.
"""

from __future__ import annotations

from enum import IntEnum


class FlightMode(IntEnum):
    # Numbered from 10 so that a client assuming PX4's encoding (main modes 1-7 in DO_SET_MODE param2, as
    # MAVSDK does for a generic autopilot) of a generic-flavour vehicle gets DENIED instead of a different mode.
    STANDBY = 10  # on the ground, waiting
    HOLD = 11  # hover where it is (pause, arrival, failsafe hold)
    GUIDED = 12  # following DO_REPOSITION / SET_POSITION_TARGET_* setpoints
    MISSION = 13  # flying the uploaded mission
    TAKEOFF = 14
    LAND = 15
    RTL = 16

    @property
    def is_auto(self) -> bool:
        return self in (FlightMode.MISSION, FlightMode.RTL, FlightMode.LAND, FlightMode.TAKEOFF)

