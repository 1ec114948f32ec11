"""Operator commands as one robot sees them: what an order means, whether it is accepted, and its acks.

A :class:`hrt.messages.Command` names one robot, a kind or ``all``. Each robot that a command targets answers
on ``robot/<id>/ack``: ``accepted`` or ``rejected`` (with the reason) at once, then ``done`` when the order is
carried out. The order itself is carried out by the Operator branch at the top of the needs tree
(:mod:`hrt.behaviours.operator`), above the robot's own needs; the body's collision reflex and a UAV's own
failsafes still act below it.

=========  ==============================================================  ====================================
verb       what the robot does                                              done when
=========  ==============================================================  ====================================
pause      holds where it is (a UGV stops, a UAV hovers); keeps its task    it stands still
resume     leaves a pause, goto or return: back to the task it left        at once (the tree resumes next tick)
           (renegotiated if that task is gone)
abort      drops its task (award and round given back to the team);        at once
           an operator order other than estop ends too
goto x y   goes to (x, y) in the mission area, then holds there            it arrives
return     goes to its berth at the shelter (delivers what it carries)     it arrives (and has unloaded)
           or at the charger (``place``), then holds there
estop      latched emergency stop of the body, applied on receipt          at once
release    ends an estop; it goes back to its task                         at once
=========  ==============================================================  ====================================

Rejected: resume or release with nothing to leave, any order but abort and release while estopped, a goto
without both coordinates, not finite, or outside the mission area, a command whose target is not this robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hrt.messages import Ack, Command, MissionConstants

# operator modes (RobotState.operator_mode)
NONE, PAUSED, GOTO, RETURN, ESTOP = "", "paused", "goto", "return", "estop"


def targets(command: Command, robot_id: str, kind: str) -> bool:
    """The command is meant for this robot: its id, its kind, or ``all``."""
    return command.target in (robot_id, kind, "all")


def goto_refusal(x_m: float | None, y_m: float | None, area) -> str:
    """Why a goto to (``x_m``, ``y_m``) cannot be obeyed in the mission ``area`` (a :class:`hrt.world.Rect`), ""
    when it can: what a robot answers a live goto, and what a scenario's ``[[commands]]`` goto is refused with."""
    if x_m is None or y_m is None:
        return "goto needs x_m and y_m"
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        return f"goto target ({x_m}, {y_m}) is not finite"
    if not area.contains(x_m, y_m):
        return (f"goto target ({x_m:g}, {y_m:g}) is outside the mission area "
                f"x {area.x_min_m:g}..{area.x_max_m:g}, y {area.y_min_m:g}..{area.y_max_m:g}")
    return ""


@dataclass
class OperatorOrders:
    """One robot's current operator order and the acks it owes."""

    robot_id: str
    mode: str = NONE
    goal_xy: tuple[float, float] | None = None  # goto
    place: str = "shelter"  # return
    arrived: bool = False  # a goto or return reached its goal (and holds there)
    due: Command | None = None  # the command whose "done" is owed
    outbox: list[Ack] = field(default_factory=list)
    obeyed: int = 0  # commands accepted

    def ack(self, command: Command, status: str, reason: str = "", stamp_s: float = 0.0) -> Ack:
        ack = Ack(command_id=command.command_id, robot_id=self.robot_id, verb=command.verb, status=status,
                  reason=reason, operator=command.operator, stamp_s=stamp_s)
        self.outbox.append(ack)
        return ack

    def take(self, command: Command, constants: MissionConstants, stamp_s: float) -> bool:
        """Accept or reject ``command`` (an ack either way); True when accepted. ``done`` acks come later from
        :meth:`finish`, or at once for the verbs that complete on receipt (the caller applies estop/release/
        abort to the body and the task)."""
        verb = command.verb
        reason = self._refusal(command, constants)
        if reason:
            self.ack(command, "rejected", reason, stamp_s)
            return False
        self.ack(command, "accepted", stamp_s=stamp_s)
        self.obeyed += 1
        if self.due is not None and verb not in ("abort",):
            self.due = None  # a newer order replaces the one under way (its done will never come)
        if verb == "pause":
            self.mode, self.arrived, self.due = PAUSED, False, command
        elif verb == "goto":
            self.mode, self.goal_xy, self.arrived, self.due = GOTO, (float(command.x_m), float(command.y_m)), False, command
        elif verb == "return":
            self.mode, self.place, self.arrived, self.due = RETURN, command.place, False, command
        elif verb == "estop":
            self.mode, self.due = ESTOP, None
            self.ack(command, "done", stamp_s=stamp_s)
        elif verb in ("resume", "release"):
            self.mode, self.goal_xy, self.arrived, self.due = NONE, None, False, None
            self.ack(command, "done", stamp_s=stamp_s)
        elif verb == "abort":
            if self.mode != ESTOP:
                self.mode, self.goal_xy, self.arrived, self.due = NONE, None, False, None
            self.ack(command, "done", stamp_s=stamp_s)
        return True

    def _refusal(self, command: Command, constants: MissionConstants) -> str:
        verb = command.verb
        if self.mode == ESTOP and verb not in ("release", "abort", "estop"):
            return "estopped: only release resumes"
        if verb == "resume" and self.mode == NONE:
            return "nothing to resume: no pause, goto or return under way"
        if verb == "release" and self.mode != ESTOP:
            return "not estopped: nothing to release"
        if verb == "goto":
            return goto_refusal(command.x_m, command.y_m, constants.area)
        return ""

    def finish(self, stamp_s: float) -> None:
        """The order under way is carried out: its ``done`` ack."""
        if self.due is not None:
            self.ack(self.due, "done", stamp_s=stamp_s)
            self.due = None

    def drain(self) -> list[Ack]:
        out, self.outbox = self.outbox, []
        return out
