"""A robot's blackboard: what it believes about itself, its team and the victims, and what it intends.

The behaviours of the needs tree read and write this one object. It is a plain dataclass rather than
py_trees' global Blackboard: a trial runs many robots in one process, each with its own beliefs, and the
blackboard's activity stream would halve the tick rate (measured in ``STACK.md``). The behaviours still
declare what they read and write in their docstrings.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hrt.capabilities import RobotKind
from hrt.messages import ConflictGroup


@dataclass
class RobotBeliefs:
    robot_id: str
    kind: RobotKind
    team: str
    capacity: int
    resources_max: int
    speed_m_s: float  # cruise speed in this scenario (after any cooperation factor)
    sensing_range_m: float
    energy_per_m: float
    max_yield_ticks: int
    berth_xy: np.ndarray  # where it parks at the shelter
    charger_xy: np.ndarray  # its berth at the charging place
    com_range_m: float = 0.0  # how far its reports reach
    now_s: float = 0.0
    xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    energy_fraction: float = 1.0
    recharging: bool = False  # committed to recharging until the battery is full (the hysteresis)
    # What it knows of the victims, indexed by victim id (0 .. victim_count - 1): only what it sensed or
    # was told. Positions and needs are meaningful where ``known`` is or was true.
    known: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # per victim: believed waiting
    victim_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # where each victim lies
    needs_supply: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # needs a resource first
    known_shared: bool = False  # the three arrays above are the world's snapshot (it sees the whole area): read-only
    new_sightings: list[int] = field(default_factory=list)  # sensed this tick (or changed), not yet shared
    taken: np.ndarray | None = None  # per victim: owned by a teammate for this robot's task (from the market)
    load: list[int] = field(default_factory=list)  # victims on board
    resources_left: int = 0
    award: int | None = None  # the victim this robot won
    round_plan: tuple[int, ...] = ()  # victims the market reserves for the round it planned (a carrier)
    bid_pending: bool = False
    candidates: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=int))  # feasible, best first
    candidate_cost_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    energy_needed_fraction: float = 0.0
    conflict: ConflictGroup | None = None
    yield_ticks: int = 0
    # counters for the metrics
    rounds: int = 0
    yields: int = 0
    person_yields: int = 0  # ticks it held because a person was in its way

    @property
    def task_kind(self) -> str:
        return "carry" if self.capacity > 0 else "supply"

    def must_give_way(self) -> bool:
        """The collision rule: in a conflict the robot with the least energy goes first, ties by id."""
        if self.conflict is None:
            return False
        return self.conflict.goes_first() != self.robot_id

