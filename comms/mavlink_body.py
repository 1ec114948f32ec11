"""The Body port (:class:`hrt.body.Body`) of a UAV flown over MAVLink: what a robot brain holds in a live mission.

A :class:`MavlinkBody` wraps a :class:`~comms.mavlink_companion.MavlinkCompanion`. The brain speaks the Body
contract -- local ENU metres from the mission origin, ``goto``/``hold``/``stop`` that never block -- and this
adapter turns it into MAVLink: a ``goto`` on the ground arms, takes off to the goal's altitude (or
``cruise_alt_m``), waits to be up, then repositions; in the air it repositions at once. ``stop`` is latched:
the drone hovers where it is and ignores every ``goto`` until :meth:`release`.

The owner (the node loop) calls :meth:`update` every tick; :meth:`state` does too, so a brain that only reads
the state still moves the sequence along. The mission origin defaults to the vehicle's home.

``charge(duration_s)`` (the brain calls it at a charging place): land where it is (disarming on touchdown),
wait ``duration_s`` of the companion's clock from touchdown, then MAV_CMD_BATTERY_RESET to 100 % (the simulated
pack swap / recharge); the body reports CHARGING and ``is_busy()`` from the call until the vehicle reports the
full pack, and ignores ``goto``/``hold`` meanwhile, as the kinematic fleet does. The next ``goto`` takes off as
usual. ``stop`` still wins: it abandons the charge (hovering if still in the air). A refused step makes it FAULT.
A ``goto`` during a :meth:`busy` period is kept and started when the period ends (the body stays in place).

Another station flies the vehicle: when the vehicle accepts a mode change, a return, a landing, a pause, a
reposition or a mission from any other station (a ground station, an SDK; the vehicle sends its COMMAND_ACKs to
every peer), or its own failsafe acts (a STATUSTEXT of severity CRITICAL), the body yields: it latches STOPPED
without sending anything more (a hold or a reposition of its own would undo what they did), says so once through
:meth:`take_notes`, and flies again only after :meth:`release` (an operator's ``release``).

Mode of the body: FAULT while the vehicle is not heard (no HEARTBEAT within the companion's link timeout) or
after a refused step (``last_error`` says which); STOPPED while latched; CHARGING during a charge; MOVING
while a goto is being set up or the drone moves; HOLDING when it hovers still; IDLE on the ground, disarmed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from comms.mavlink_companion import (
    CommandResult,
    GeoPosition,
    LandedState,
    MavlinkCompanion,
    PendingCommand,
)
from hrt.body import BodyMode, BodyState
from vehicles.uav.geo import GeoPoint, LocalFrame

MOVING_SPEED_M_S = 0.5  # faster than this the drone counts as moving
LANDED_ARMED_GRACE_S = 2.0  # landed but still armed this long after a land: disarm it (autopilots usually do)
FULL_FRACTION = 0.995  # SYS_STATUS carries whole percent: 100 % reads as 1.0


@dataclass(slots=True)
class _Charge:
    """A charge under way: land (and disarm), wait ``duration_s`` from touchdown, reset the battery, see it full."""

    duration_s: float
    step: str = "landing"  # "landing", "waiting", "resetting", "confirming"
    pending: PendingCommand | None = None
    land_sent: bool = False
    disarm_sent: bool = False
    ground_armed_s: float | None = None  # first seen on the ground still armed
    since_s: float = 0.0  # waiting: touchdown; confirming: the reset's ACK


class MavlinkBody:
    def __init__(
        self,
        companion: MavlinkCompanion,
        robot_id: str,
        *,
        origin: GeoPosition | None = None,
        cruise_alt_m: float = 20.0,
        takeoff_tolerance_m: float = 1.0,
    ) -> None:
        if not (math.isfinite(cruise_alt_m) and cruise_alt_m > 0):
            raise ValueError(f"cruise_alt_m must be > 0, got {cruise_alt_m}")
        self.companion = companion
        self.robot_id = robot_id
        self.cruise_alt_m = cruise_alt_m
        self.takeoff_tolerance_m = takeoff_tolerance_m
        self._last_error = ""
        self._refusal: PendingCommand | None = None  # the refused command whose reason may still be on its way
        self._origin = origin
        self._frame: LocalFrame | None = None if origin is None else _frame_at(origin)
        self._goal: tuple[float, float, float, float] | None = None  # x_m, y_m, alt_m, speed_m_s
        self._phase: str | None = None  # None, "arming", "taking_off", "climbing", "repositioning"
        self._pending: PendingCommand | None = None
        self._accepted_goal: tuple[float, float, float, float] | None = None  # the vehicle is flying there
        self._refused_goal: tuple[float, float, float, float] | None = None
        self._stopped = False
        self._faulted = False
        self._busy_until_s = -math.inf
        self._deferred_goto: tuple[float, float, float, float | None] | None = None  # asked for while busy
        self._charge: _Charge | None = None
        self._taken_over = ""  # another station (or the vehicle's failsafe) flies it: what it did
        self._notes: list[str] = []  # what happened to the body that its owner should tell (take_notes)

    def take_notes(self) -> list[str]:
        """What happened to the body since the last call that is news for the mission (a ground station or a
        failsafe took the vehicle over), one line each; the node puts them on the mission log."""
        notes, self._notes = self._notes, []
        return notes

    @property
    def taken_over(self) -> str:
        """What took the vehicle from this body ("" while it is this body's to fly)."""
        return self._taken_over

    def _yield_vehicle(self, what: str) -> None:
        """Another station's command was accepted, or the vehicle's failsafe acted: the vehicle is theirs. The
        body latches STOPPED without sending anything (a hold or reposition of its own would undo what they did)
        and stays so until :meth:`release` (the mission operator's ``release``) hands the vehicle back."""
        if self._taken_over:
            return
        self._taken_over = what
        self._stopped = True
        self._charge = self._deferred_goto = None
        self._goal, self._accepted_goal, self._phase, self._pending = None, None, None, None
        self.last_error = f"taken over: {what}; release() hands it back"
        self._notes.append(f"{self.robot_id}: its drone was taken over ({what}): it no longer flies it until an "
                           f"operator's release")

    @property
    def last_error(self) -> str:
        """Why the last step was refused or ignored ("" if none). A vehicle explains a refusal in the STATUSTEXT
        after its COMMAND_ACK, which may arrive a poll later: the reason is added once it is there."""
        refusal = self._refusal
        if refusal is not None and refusal.detail:
            self._last_error += f" ({refusal.detail})"
            self._refusal = None
        return self._last_error

    @last_error.setter
    def last_error(self, text: str) -> None:
        self._last_error = text
        self._refusal = None

    # -- Body ---------------------------------------------------------------------------------------------
    def state(self) -> BodyState:
        self.update()
        t = self.companion.telemetry
        frame = self._frame
        if t.position is None or frame is None:
            position = velocity = (math.nan, math.nan, math.nan)
        else:
            north, east, down = frame.to_local(t.position.lat_deg, t.position.lon_deg, t.position.alt_m)
            position = (east, north, -down)
            velocity = (t.ve_m_s, t.vn_m_s, -t.vd_m_s)
        energy = t.battery_remaining if t.battery_remaining is not None else 0.0
        return BodyState(self.robot_id, t.stamp_s, position, velocity, energy, self._mode())

    def goto(self, x_m: float, y_m: float, speed_m_s: float, alt_m: float | None = None) -> None:
        if self._stopped:
            self.last_error = "goto ignored: the body is stopped (release() first)"
            return
        alt = self.cruise_alt_m if alt_m is None else alt_m
        if not all(math.isfinite(v) for v in (x_m, y_m, speed_m_s, alt)) or speed_m_s <= 0 or alt <= 0:
            self.last_error = f"goto ignored: bad target ({x_m}, {y_m}) alt {alt} at {speed_m_s} m/s"
            return
        if self._charge is not None:
            self.last_error = "goto ignored: charging"
            return
        if self.is_busy():
            self._deferred_goto = (x_m, y_m, speed_m_s, alt_m)  # started by update() once the busy period ends
            return
        goal = (x_m, y_m, alt, speed_m_s)
        if self._phase in ("arming", "taking_off", "climbing"):
            self._goal = goal  # brains re-issue goals every tick: the sequence under way takes the newest
            return
        if goal == self._goal and (self._phase == "repositioning" or goal == self._accepted_goal):
            return  # already on its way there
        if self._faulted and goal == self._refused_goal:
            return  # refused once: asking again every tick would only flood the link (a new goal retries)
        self._goal = goal
        self._faulted = False
        self.last_error = ""
        t = self.companion.telemetry
        if not t.armed:
            self._begin("arming", self.companion.arm())
        elif self._in_air():
            self._reposition()
        else:
            self._begin("taking_off", self.companion.takeoff(alt))

    def hold(self) -> None:
        if self._charge is not None or self._taken_over:
            return  # landing or on the ground to charge, or flown by another: nothing to hold
        self._deferred_goto = None
        self._goal = self._accepted_goal = None
        self._phase = None
        self._pending = None
        if self.companion.telemetry.armed and self._in_air():
            self.companion.hold()

    def stop(self) -> None:
        """Latched stop: hover in place (or stay on the ground); nothing but :meth:`release` lets a goto through
        again. A charge under way is abandoned (its battery reset, if already sent, may still land)."""
        self._stopped = True
        self._charge = None
        self.hold()

    # -- beyond the port ----------------------------------------------------------------------------------
    # The cheap accessors and the timed hold that hrt's brain also uses on a kinematic FleetBody.
    @property
    def xy(self) -> np.ndarray:
        """Latest ENU (x, y) in metres as a numpy pair, as FleetBody gives it, from the last telemetry (no poll)."""
        t, frame = self.companion.telemetry, self._frame
        if t.position is None or frame is None:
            return np.array([math.nan, math.nan])
        north, east, _ = frame.to_local(t.position.lat_deg, t.position.lon_deg, t.position.alt_m)
        return np.array([east, north])

    @property
    def energy_fraction(self) -> float:
        remaining = self.companion.telemetry.battery_remaining
        return 0.0 if remaining is None else remaining

    @property
    def mode(self) -> BodyMode:
        return self._mode()

    def busy(self, duration_s: float) -> None:
        """Hover where it is for ``duration_s`` of mission time (observing, handing over)."""
        self.hold()
        self._busy_until_s = max(self._busy_until_s, self.companion.clock.now_s() + max(0.0, duration_s))

    def is_busy(self) -> bool:
        """True during a :meth:`busy` period and while charging."""
        return self._charge is not None or self.companion.clock.now_s() < self._busy_until_s

    def charge(self, duration_s: float) -> None:
        """Land where it is, wait ``duration_s`` from touchdown, then have the battery reset to full (CHARGING)."""
        if self._stopped:
            self.last_error = "charge ignored: the body is stopped (release() first)"
            return
        if not (math.isfinite(duration_s) and duration_s >= 0):
            self.last_error = f"charge ignored: duration must be >= 0 s, got {duration_s}"
            return
        if self._charge is not None:
            return  # already charging
        self._goal, self._accepted_goal, self._phase, self._pending = None, None, None, None
        self._deferred_goto = None
        self._faulted = False
        self.last_error = ""
        self._charge = _Charge(duration_s)
        self._advance_charge()

    def release(self) -> None:
        """Undo the latched stop; a vehicle another station took over is this body's to fly again."""
        self._stopped = False
        if self._taken_over:
            self._taken_over = ""
            self.last_error = ""
            self.companion.taken_over.clear()  # what they did before the hand-back is not news any more

    def land(self) -> None:
        if self._taken_over:
            return
        self._goal, self._accepted_goal, self._phase, self._pending = None, None, None, None
        self._charge = self._deferred_goto = None
        self.companion.land()

    def return_home(self) -> None:
        if self._taken_over:
            return
        self._goal, self._accepted_goal, self._phase, self._pending = None, None, None, None
        self._charge = self._deferred_goto = None
        self.companion.return_to_launch()

    def update(self) -> None:
        """Read the link and move a goto along: arm -> take off -> climb -> reposition."""
        self.companion.poll()
        while self.companion.taken_over:
            self._yield_vehicle(self.companion.taken_over.popleft())
        if self._frame is None:
            home = self.companion.telemetry.home
            if home is not None:
                self._origin = home
                self._frame = _frame_at(home)
        if self._charge is not None:
            self._advance_charge()
            return
        if self._deferred_goto is not None and not self.is_busy():
            deferred, self._deferred_goto = self._deferred_goto, None
            self.goto(*deferred)
        phase, pending = self._phase, self._pending
        if phase is None or self._goal is None:
            return
        if pending is not None:
            if not pending.done:
                return
            if pending.result != CommandResult.SUCCESS:
                self._fail(pending)
                return
            self._pending = None
        alt = self._goal[2]
        if phase == "arming":
            self._begin("taking_off", self.companion.takeoff(alt))
        elif phase == "taking_off":
            self._phase = "climbing"
        elif phase == "climbing":
            rel_alt = self.companion.telemetry.rel_alt_m
            if rel_alt is not None and rel_alt >= alt - self.takeoff_tolerance_m:
                self._reposition()
        elif phase == "repositioning":
            self._phase = None
            self._accepted_goal = self._goal

    # -- internals ----------------------------------------------------------------------------------------
    def _advance_charge(self) -> None:
        charge = self._charge
        pending = charge.pending
        if pending is not None:
            if not pending.done:
                return
            charge.pending = None
            if pending.result != CommandResult.SUCCESS:
                self._fail(pending)
                return
        t = self.companion.telemetry
        now = self.companion.clock.now_s()
        if charge.step == "landing":
            if self._in_air():
                if not charge.land_sent:
                    charge.land_sent = True
                    charge.pending = self._sent(self.companion.land())
                return
            if t.armed:
                # Armed on the ground: disarm at once if it did not land here; after a landing give the vehicle's
                # own disarm-on-touchdown a moment first (the armed flag comes with the next heartbeat).
                if charge.ground_armed_s is None:
                    charge.ground_armed_s = now
                grace_s = LANDED_ARMED_GRACE_S if charge.land_sent else 0.0
                if not charge.disarm_sent and now - charge.ground_armed_s >= grace_s:
                    charge.disarm_sent = True
                    charge.pending = self._sent(self.companion.disarm())
                return
            charge.step, charge.since_s = "waiting", now  # touchdown: the charging time starts
        if charge.step == "waiting":
            if now - charge.since_s >= charge.duration_s:
                charge.step = "resetting"
                charge.pending = self._sent(self.companion.reset_battery(100.0))
            return
        if charge.step == "resetting":  # its ACK was a success (a refusal failed the charge above)
            charge.step, charge.since_s = "confirming", now
        if charge.step == "confirming":
            # SYS_STATUS brings the new level within a second or so; without it, the ACK has to do
            full = t.battery_remaining is not None and t.battery_remaining >= FULL_FRACTION
            if full or now - charge.since_s > self.companion.link_timeout_s:
                self._charge = None

    def _sent(self, pending: PendingCommand) -> PendingCommand | None:
        """``pending``, or None after failing the charge if the companion refused it outright."""
        if pending.done and pending.result != CommandResult.SUCCESS:
            self._fail(pending)
            return None
        return pending

    def _begin(self, phase: str, pending: PendingCommand) -> None:
        self._phase, self._pending = phase, pending
        if pending.done and pending.result != CommandResult.SUCCESS:
            self._fail(pending)

    def _reposition(self) -> None:
        if self._frame is None:
            self._phase = "climbing"  # wait for the home position to place the goal; update() retries
            return
        x, y, alt, speed = self._goal
        geo = self._frame.to_geo(y, x, 0.0)
        self._begin("repositioning", self.companion.goto(geo.lat_deg, geo.lon_deg, alt, speed))

    def _fail(self, refused: PendingCommand) -> None:
        self.last_error = f"{refused.name}: {refused.result.value}"
        self._refusal = refused  # its detail (the vehicle's reason) is added by last_error, now or once it arrives
        self._faulted = True
        # A refusal "for now" (a take-off while the vehicle still settles on its gear, say) may be asked again
        # by the next goto to the same goal; any other refusal is latched for that goal.
        self._refused_goal = None if refused.result == CommandResult.TEMPORARILY_REJECTED else self._goal
        self._phase, self._pending, self._goal, self._accepted_goal = None, None, None, None
        self._charge = self._deferred_goto = None

    def _in_air(self) -> bool:
        t = self.companion.telemetry
        if t.landed_state != LandedState.UNDEFINED:
            return t.landed_state != LandedState.ON_GROUND
        return t.rel_alt_m is not None and t.rel_alt_m > 0.5

    def _mode(self) -> BodyMode:
        t = self.companion.telemetry
        if not self.companion.vehicle_alive or self._faulted or t.position is None:
            return BodyMode.FAULT
        if self._stopped:
            return BodyMode.STOPPED
        if self._charge is not None:
            return BodyMode.CHARGING
        if self._phase is not None:
            return BodyMode.MOVING
        speed = math.sqrt(t.vn_m_s**2 + t.ve_m_s**2 + t.vd_m_s**2)
        if speed > MOVING_SPEED_M_S or t.landed_state in (LandedState.TAKEOFF, LandedState.LANDING):
            return BodyMode.MOVING
        if self._in_air():
            return BodyMode.HOLDING
        return BodyMode.IDLE


def _frame_at(origin: GeoPosition) -> LocalFrame:
    return LocalFrame(GeoPoint(origin.lat_deg, origin.lon_deg, origin.alt_m))
