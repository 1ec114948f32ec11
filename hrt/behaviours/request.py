"""Human request (Hr): a task for a person, given by the needs arbiter, before the robot's own basic needs.

``TaskForPerson`` is the condition "a person's need has this robot" (:attr:`hrt.brain.RobotBrain.task`, a
:class:`hrt.messages.TaskOrder`). ``ServeTask`` carries it out; a robot that starts one gives back the victim it
had won (its load stays on board and is delivered with the next drop-off):

=========  ====================================================================  ==========================
kind       the lead                                                              served when
=========  ====================================================================  ==========================
supplies   goes to the person (wherever they walk) and hands over ``units``      handed over
carry      goes to the victim, picks it up, takes it to its shelter berth        delivered
scout      sweeps the zone in lanes one sensing diameter apart                   the sweep is done
escort     keeps ``ESCORT_M`` from the person, never stepping into a hazard      ``duration_s`` after it
           (nor crossing one), for ``duration_s`` after joining (0: until       joined them (0: never;
           the arbiter withdraws the order, as for a person in danger)          it is withdrawn)
=========  ====================================================================  ==========================

A ``support`` member goes to the site and stands by, ``ESCORT_M`` from the person, until the order is
withdrawn. When its task is done or fails the robot says so (``human/<id>/reply``) and drops the order; the
arbiter withdraws it too, or gives it to another team. Preempted (an operator's order, a conflict), it stops
the body; when it resumes, it picks up where it left off.

Reads: ``brain.task``, the people's positions, the hazards. Writes: body commands, the task's status.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees

from hrt.behaviours.base import BrainBehaviour
from hrt.humans import ESCORT_M, HANDOVER_M

Status = py_trees.common.Status
MAX_SWEEP_POINTS = 24  # a zone is swept with at most this many waypoints (lanes wider apart if need be)


class TaskForPerson(BrainBehaviour):
    def __init__(self, name: str = "Task for a person?") -> None:
        super().__init__(name)

    def update(self) -> Status:
        return Status.SUCCESS if self.brain.task is not None else Status.FAILURE


class ServeTask(BrainBehaviour):
    def __init__(self, name: str = "Serve the person") -> None:
        super().__init__(name)
        self.order = None
        self.phase = ""
        self.waypoints: list[np.ndarray] = []
        self.next = 0
        self.joined_s: float | None = None

    def _start(self) -> None:
        brain = self.brain
        order = brain.task
        self.order = order
        self.phase = "to_site"
        self.next = 0
        self.joined_s = None
        brain.release_award()
        brain.end_round()
        if order is not None and order.kind == "scout" and order.role == "lead":
            self.waypoints = self._lanes(order.zone)

    def initialise(self) -> None:
        if self.order is None or self.brain.task is None or self.brain.task.order_id != self.order.order_id \
                or self.brain.task.revision != self.order.revision:
            self._start()

    def update(self) -> Status:
        brain = self.brain
        order = brain.task
        if order is None:
            return Status.FAILURE
        if self.order is None or order.order_id != self.order.order_id or order.revision != self.order.revision:
            self._start()
        if brain.handling():
            return Status.RUNNING
        if order.role == "support":
            self._stand_by(order)
        elif order.kind == "supplies":
            self._supplies(order)
        elif order.kind == "carry":
            self._carry(order)
        elif order.kind == "scout":
            self._scout(order)
        elif order.kind == "escort":
            self._escort(order)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.brain.cancel(self)

    # -- the kinds -----------------------------------------------------------------------------------------

    def _done(self, status: str, reason: str = "") -> None:
        self.brain.report_task(status, reason)
        self.brain.task = None
        self.order = None
        self.brain.hold(self)

    def _near_person(self, order, keep_m: float) -> np.ndarray:
        """A point ``keep_m`` from the person, on the robot's side (the order's site if it cannot see them)."""
        brain = self.brain
        person = brain.person_xy(order.human_id) if order.human_id else None
        if person is None:
            return np.array([order.x_m, order.y_m], dtype=float)
        away = brain.body.xy - person
        dist = float(np.hypot(*away))
        if dist <= keep_m:
            return brain.body.xy.copy()
        return person + away / dist * keep_m

    def _stand_by(self, order) -> None:
        target = self._near_person(order, ESCORT_M) if order.human_id else np.array([order.x_m, order.y_m])
        if not self.brain.arrived(target, tolerance_m=0.5):
            self.brain.goto_if_stalled(target, self)

    def _supplies(self, order) -> None:
        brain = self.brain
        person = brain.person_xy(order.human_id)
        if person is not None and float(np.hypot(*(person - brain.body.xy))) <= HANDOVER_M * 0.95:
            ok, reason = brain.hand_over(order.human_id, order.units)
            self._done("served" if ok else "failed", reason)
            return
        brain.goto_if_stalled(self._near_person(order, HANDOVER_M * 0.8), self)

    def _carry(self, order) -> None:
        brain, b = self.brain, self.beliefs
        if self.phase == "to_site":
            target = np.array([order.x_m, order.y_m], dtype=float)
            if brain.arrived(target, tolerance_m=brain.constants.reach_m * 0.999):
                if brain.pick_up_for_task(int(order.victim)):
                    self.phase = "to_shelter"
                else:
                    self._done("failed", "the victim could not be picked up")
                return
            brain.goto_if_stalled(target, self)
            return
        if self.phase == "to_shelter":
            if brain.arrived(b.berth_xy):
                delivered = brain.drop_off()
                self._done("served" if delivered else "failed", "" if delivered else "nothing delivered")
                return
            brain.goto_if_stalled(b.berth_xy, self)

    def _lanes(self, zone: tuple[float, float, float, float]) -> list[np.ndarray]:
        x0, x1, y0, y1 = zone
        spacing = 2.0 * self.beliefs.sensing_range_m
        lanes = max(1, math.ceil((x1 - x0) / spacing))
        if 2 * lanes > MAX_SWEEP_POINTS:
            lanes = MAX_SWEEP_POINTS // 2
            spacing = (x1 - x0) / lanes
        if spacing >= max(x1 - x0, y1 - y0):  # its sensing covers the zone from the middle
            return [np.array([(x0 + x1) / 2, (y0 + y1) / 2])]
        points = []
        for lane in range(lanes):
            x = min(x1, x0 + spacing / 2 + lane * spacing)
            ends = (y0, y1) if lane % 2 == 0 else (y1, y0)
            points += [np.array([x, ends[0]]), np.array([x, ends[1]])]
        return points

    def _scout(self, order) -> None:
        brain = self.brain
        if self.next >= len(self.waypoints):
            self._done("served")
            return
        target = self.waypoints[self.next]
        if brain.arrived(target, tolerance_m=0.5):
            self.next += 1
            return
        brain.goto_if_stalled(target, self)

    def _escort(self, order) -> None:
        brain = self.brain
        now = brain.clock.now_s()
        person = brain.person_xy(order.human_id)
        if person is not None and self.joined_s is None and float(np.hypot(*(person - brain.body.xy))) <= ESCORT_M + 0.5:
            self.joined_s = now
        if self.joined_s is not None and order.duration_s > 0 and now - self.joined_s >= order.duration_s:
            # served once it has stayed the whole time: saying so on joining ended the request there, and the
            # arbiter withdrew the escort while the person still wanted it
            self._done("served")
            return
        target = self._out_of_hazards(self._near_person(order, ESCORT_M))
        if self._crosses_hazard(brain.body.xy, target):
            brain.hold(self)  # the way to the person crosses a hazard: it waits
            return
        if not brain.arrived(target, tolerance_m=0.3):
            brain.goto_if_stalled(target, self)

    def _out_of_hazards(self, xy: np.ndarray) -> np.ndarray:
        for z in self.brain.hazards:
            centre = np.array([z.x_m, z.y_m])
            d = float(np.hypot(*(xy - centre)))
            if d <= z.radius_m:
                out = (xy - centre) / d if d > 1e-9 else np.array([1.0, 0.0])
                xy = centre + out * (z.radius_m + 0.5)
        return xy

    def _crosses_hazard(self, a: np.ndarray, b: np.ndarray) -> bool:
        seg = b - a
        length2 = float(seg @ seg)
        for z in self.brain.hazards:
            centre = np.array([z.x_m, z.y_m])
            if float(np.hypot(*(a - centre))) <= z.radius_m:
                continue  # already inside (it was there when tasked): it may leave
            t = 0.0 if length2 == 0 else float(np.clip((centre - a) @ seg / length2, 0.0, 1.0))
            if float(np.hypot(*(a + t * seg - centre))) <= z.radius_m:
                return True
        return False
