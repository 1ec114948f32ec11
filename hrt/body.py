"""The Body port: what a robot's brain can ask of the body it is plugged into.

A body is anything that moves: the batched kinematic fleet of the fast experiment
(:class:`hrt.kinematics.FleetBody`), a UGV's kinematic model in its own process, or a UAV flown through
MAVLink (``comms.mavlink_body.MavlinkBody``). The brain (:mod:`hrt.brain`) sees only this contract, so the
same brain drives all of them; ``tests/test_body_conformance.py`` runs one script against every
implementation. Positions are local ENU metres from the mission origin (x east, y north, z up).

Commands never block; the body's owner (a runner or a node loop) advances it in time. Besides the full
:class:`BodyState`, a body offers cheap accessors (``xy``, ``energy_fraction``, ``mode``) because the brain
reads them every decision tick, where building a state record per robot would cost more than the tree.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol, runtime_checkable

import numpy as np


class BodyMode(StrEnum):
    """What the body is doing, as its controller reports it."""

    IDLE = "idle"  # on the ground / parked, ready
    MOVING = "moving"  # travelling to a commanded goal
    HOLDING = "holding"  # stationary on purpose (hold, pause, arrived)
    CHARGING = "charging"
    STOPPED = "stopped"  # latched emergency stop: only an explicit release resumes it
    FAULT = "fault"


@dataclass(frozen=True, slots=True)
class BodyState:
    robot_id: str
    stamp_s: float
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]
    energy_fraction: float  # 0 (empty) .. 1 (full)
    mode: BodyMode


@runtime_checkable
class Body(Protocol):
    robot_id: str

    def state(self) -> BodyState:
        """The latest known state of the body."""
        ...

    def goto(self, x_m: float, y_m: float, speed_m_s: float, alt_m: float | None = None) -> None:
        """Travel to (x, y) at up to ``speed_m_s``; flying bodies take off first and use ``alt_m`` if given."""
        ...

    def hold(self) -> None:
        """Stop where it is and stay there (safely: a UAV hovers)."""
        ...

    def stop(self) -> None:
        """Latched emergency stop; nothing but :meth:`release` resumes the body."""
        ...

    def release(self) -> None:
        """End a latched stop: the body holds where it is and takes commands again."""
        ...

    @property
    def xy(self) -> np.ndarray:
        """Horizontal position (x_m, y_m); read-only to the caller."""
        ...

    @property
    def energy_fraction(self) -> float:
        """Energy left, 0 (empty) .. 1 (full)."""
        ...

    @property
    def mode(self) -> BodyMode: ...

    def busy(self, duration_s: float) -> None:
        """Stay where it is for ``duration_s`` of mission time, doing a task there (pick-up, hand-over)."""
        ...

    def is_busy(self) -> bool:
        """True while a :meth:`busy` period, an obstacle being tackled or a :meth:`charge` keeps it in place."""
        ...

    def charge(self, duration_s: float) -> None:
        """Recharge where it stands (at a charging place) for ``duration_s``: mode CHARGING, then full.

        Gotos and holds are ignored meanwhile; a latched :meth:`stop` wins over a charge (none starts on a
        stopped body, and a stop ends one without restoring the energy)."""
        ...
