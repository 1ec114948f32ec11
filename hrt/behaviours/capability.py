"""Capability (Ca): what the robot's kind is built for, when no auctioned task is at hand.

``LoadReady`` is true when a carrier or observer should take its load home (full, or it sees the whole
area and there is no victim left that it could still fetch), or a supplier has run out of resource. ``Deliver`` goes to the robot's shelter berth and asks
the world to take the victims (or restocks a supplier). ``Search`` sweeps the robot's own strip of the
rescue area in lanes, so that a robot with a short sensing range finds victims; a robot that knows the whole area (its
own sensing covers it, or a teammate's does and shares it) has nothing to search and waits on its berth.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees

from hrt.behaviours.base import BrainBehaviour

Status = py_trees.common.Status


class LoadReady(BrainBehaviour):
    def __init__(self, name: str = "Load ready?") -> None:
        super().__init__(name)

    def update(self) -> Status:
        b = self.beliefs
        if b.task_kind == "supply":
            ready = b.resources_left < b.resources_max and (b.resources_left == 0 or len(b.candidates) == 0)
        else:
            # with room left, a robot that does not know the whole area keeps searching (its basic need brings
            # it home when its energy runs short); one that knows it all knows there is nothing more to fetch
            nothing_left = len(b.candidates) == 0 and self.brain.map_known
            ready = bool(b.load) and b.award is None and (len(b.load) >= b.capacity or nothing_left)
        return Status.SUCCESS if ready else Status.FAILURE


class Deliver(BrainBehaviour):
    def __init__(self, name: str = "Deliver") -> None:
        super().__init__(name)
        self.unloading = False

    def initialise(self) -> None:
        self.unloading = False
        self.brain.goto(self.beliefs.berth_xy, self)

    def update(self) -> Status:
        brain, b = self.brain, self.beliefs
        if brain.handling():
            return Status.RUNNING
        if self.unloading:
            return Status.SUCCESS
        if brain.arrived(b.berth_xy):
            if b.task_kind == "supply":
                brain.restock()
            else:
                brain.drop_off()
            self.unloading = True
            return Status.RUNNING
        brain.goto_if_stalled(b.berth_xy, self)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.brain.cancel(self)


class Search(BrainBehaviour):
    """Sweep the robot's own strip of the rescue area in lanes one sensing diameter apart (a lawnmower).

    The searchers of a team split the area into strips side by side (``brain.search_strip``), so they
    fan out instead of crowding; a robot that has swept its strip sweeps it again (victims it could not
    take may still be there, and it forgets those that others took when it sees they are gone).
    """

    def __init__(self, name: str = "Search") -> None:
        super().__init__(name)
        self.waypoints: list[np.ndarray] = []
        self.next = 0
        self._strip: tuple[int, int] | None = None  # the strip the waypoints were laid for

    def _lanes_for_strip(self) -> None:
        """Lay the lanes of the robot's strip (again, if a new team assignment gave it another strip)."""
        if self._strip != self.brain.search_strip:
            self._strip = self.brain.search_strip
            self.waypoints = self._lanes()
            self.next = 0

    def _lanes(self) -> list[np.ndarray]:
        area = self.brain.constants.rescue_area
        k, n = self.brain.search_strip
        width = (area.x_max_m - area.x_min_m) / max(1, n)
        x0, x1 = area.x_min_m + k * width, area.x_min_m + (k + 1) * width
        spacing = 2.0 * self.beliefs.sensing_range_m
        lanes = max(1, math.ceil((x1 - x0) / spacing))
        points = []
        for lane in range(lanes):
            x = min(x1, x0 + spacing / 2 + lane * spacing)
            ends = (area.y_min_m, area.y_max_m) if lane % 2 == 0 else (area.y_max_m, area.y_min_m)
            points += [np.array([x, ends[0]]), np.array([x, ends[1]])]
        return points

    def initialise(self) -> None:
        self._lanes_for_strip()
        if self.brain.map_known:
            self.brain.goto(self.beliefs.berth_xy, self)
        else:
            self.brain.goto(self.waypoints[self.next], self)

    def update(self) -> Status:
        brain, b = self.brain, self.beliefs
        if brain.map_known:
            if not brain.arrived(b.berth_xy):
                brain.goto_if_stalled(b.berth_xy, self)
            return Status.RUNNING
        self._lanes_for_strip()
        target = self.waypoints[self.next]
        if brain.arrived(target, tolerance_m=0.5):
            self.next = (self.next + 1) % len(self.waypoints)
            brain.goto(self.waypoints[self.next], self)
        else:
            brain.goto_if_stalled(target, self)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.brain.cancel(self)
