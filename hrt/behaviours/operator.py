"""Operator (Op): a person's order comes before the robot's own needs.

``OperatorOrder`` is the condition "an operator order is in force" (pause, goto, return or estop; see
:mod:`hrt.operator`). ``ObeyOperator`` carries it out: a pause holds the body where it is, a goto travels to
the operator's point and holds there, a return goes to the robot's berth at the shelter (delivering what it
carries) or at the charger (charging), then holds; under an estop the body is already latched and nothing
moves. Its ``done`` ack goes out when the order is carried out. The task the robot left keeps its state
(award, load, round plan) in the beliefs, so when the order ends the branch it preempted initialises again
and picks up where it left off; ``terminate`` only stops the body if this behaviour gave the last command.

Reads: ``brain.orders``, the body, the berths. Writes: body commands, acks (through ``brain.orders``).
"""

from __future__ import annotations

import numpy as np
import py_trees

from hrt.behaviours.base import BrainBehaviour
from hrt.body import BodyMode
from hrt.operator import ESTOP, GOTO, NONE, PAUSED, RETURN

Status = py_trees.common.Status


class OperatorOrder(BrainBehaviour):
    def __init__(self, name: str = "Operator order?") -> None:
        super().__init__(name)

    def update(self) -> Status:
        return Status.FAILURE if self.brain.orders.mode == NONE else Status.SUCCESS


class ObeyOperator(BrainBehaviour):
    def __init__(self, name: str = "Obey operator") -> None:
        super().__init__(name)
        self.unloading = False

    def initialise(self) -> None:
        self.unloading = False

    def update(self) -> Status:
        brain, orders = self.brain, self.brain.orders
        mode = orders.mode
        if mode == ESTOP:
            return Status.RUNNING
        if mode == PAUSED:
            if brain.body.mode == BodyMode.MOVING or brain.goal_owner is not self:
                brain.hold(self)
            elif orders.due is not None:
                orders.finish(brain.clock.now_s())
            return Status.RUNNING
        if mode in (GOTO, RETURN):
            self._travel(mode)
        return Status.RUNNING

    def _target(self, mode: str) -> np.ndarray:
        orders, b = self.brain.orders, self.beliefs
        if mode == GOTO:
            return np.array(orders.goal_xy, dtype=float)
        return b.charger_xy if orders.place == "charger" else b.berth_xy

    def _travel(self, mode: str) -> None:
        brain, orders, b = self.brain, self.brain.orders, self.beliefs
        if orders.arrived or brain.handling():
            return
        target = self._target(mode)
        if self.unloading:  # the drop-off's handling time is over
            self._arrive()
            return
        if not brain.arrived(target):
            brain.goto_if_stalled(target, self)
            return
        if mode == RETURN and orders.place == "shelter" and (b.load or b.resources_left < b.resources_max):
            if b.load:
                brain.drop_off()
            else:
                brain.restock()
            self.unloading = True
            return
        if mode == RETURN and orders.place == "charger" and b.energy_fraction < 1.0:
            brain.start_charging()
        self._arrive()

    def _arrive(self) -> None:
        brain, orders = self.brain, self.brain.orders
        self.unloading = False
        orders.arrived = True
        if brain.body.mode != BodyMode.CHARGING:
            brain.hold(self)
        orders.finish(brain.clock.now_s())

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.unloading = False
            self.brain.cancel(self)
