"""Basic needs (BN): energy.

``EnergyLow`` is the condition "basic need unmet" (:func:`hrt.needs.basic_met`): energy left after the next
task would be below the recharge threshold (30 %, Section V), or the robot has committed to recharging and is
not full yet. It asks :func:`hrt.needs.energy_sufficient` with the three beliefs the basic need depends on,
not ``basic_met`` with the brain's whole ``needs_beliefs()``: that also measures the nearest robot of its
conflict group, which the basic need never reads, and in a crowd of a thousand robots at the charger one
group has hundreds of members (every member measuring every other was a quarter of the large run). ``Recharge`` delivers what it carries on the way (the shelter is next to the charging place),
goes to its berth at the charging place, asks the world to let it charge, and waits ``recharge_time_s``.
Preempted, it stops the body; the commitment stays until the battery is full.
"""

from __future__ import annotations

import py_trees

from hrt.behaviours.base import BrainBehaviour
from hrt.body import BodyMode
from hrt.needs import energy_sufficient

Status = py_trees.common.Status


class EnergyLow(BrainBehaviour):
    def __init__(self, name: str = "Energy low?") -> None:
        super().__init__(name)

    def update(self) -> Status:
        b = self.beliefs
        met = energy_sufficient(b.energy_fraction, b.energy_needed_fraction, b.recharging, self.brain.thresholds)
        return Status.FAILURE if met else Status.SUCCESS


class Recharge(BrainBehaviour):
    def __init__(self, name: str = "Recharge") -> None:
        super().__init__(name)
        self.phase = "idle"

    def initialise(self) -> None:
        b = self.beliefs
        b.recharging = True
        self.brain.release_award()
        self.brain.end_round()
        if self.brain.body.mode == BodyMode.CHARGING:  # resumed after a preemption while charging
            self.phase = "charging"
            return
        self.phase = "to_shelter" if b.load else "to_charger"
        self.brain.goto(b.berth_xy if b.load else b.charger_xy, self)

    def update(self) -> Status:
        brain, b = self.brain, self.beliefs
        if brain.handling():
            return Status.RUNNING
        if self.phase == "to_shelter":
            if brain.arrived(b.berth_xy):
                brain.drop_off()
                self.phase = "to_charger"
            else:
                brain.goto_if_stalled(b.berth_xy, self)
            return Status.RUNNING
        if self.phase == "to_charger":
            if brain.arrived(b.charger_xy):
                if brain.start_charging():
                    self.phase = "charging"
            else:
                brain.goto_if_stalled(b.charger_xy, self)
            return Status.RUNNING
        if self.phase == "charging":
            if brain.body.mode == BodyMode.CHARGING:
                return Status.RUNNING
            b.recharging = False
            self.phase = "idle"
            return Status.SUCCESS
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.phase != "charging":
            self.brain.cancel(self)
