"""Human responders as team members: who they are, their needs, how they move, and how robots keep them safe.

A responder has a specialty (:class:`Specialty`: a medic, an engineer or a searcher), a position and a speed on
foot, and needs in the same hierarchy as a robot's (:mod:`hrt.needs`), most urgent first:

* **safety**: no robot within ``caution_m`` of them moving faster than ``speed_limit_m_s``, and kept out of
  hazards: a person never steps into a hazard, and one who stands within ``hazard_margin_m`` of one has an unmet
  safety need (the needs arbiter sends a robot to escort them; once it is beside them they walk back to where
  they last stood safe);
* **basic**: rest after effort: after ``effort_limit_s`` seconds of walking they rest for ``rest_s``;
* **capability**: what they can do for a victim. A medic stabilises a victim that needs care
  (:attr:`hrt.world.WorldSpec.needs_care_fraction`) with one of their care kits, after which robots may carry it.
  Engineers and searchers walk and ask; their craft is not modelled beyond that;
* **requests** to the robots (:class:`hrt.messages.HumanRequest`): bring supplies, carry a victim, scout a
  zone, escort me.

A person is moved by a policy of their own (``policy = "auto"``: a medic walks to the nearest victim that needs
care and no other medic has taken, stabilises it, steps back and asks for it to be carried, and asks for
supplies when their kits run out) or only by the scenario's script (``"scripted"``: walks and requests at given
times, :mod:`hrt.mission_script`). A medic is told where the victims that need care are (the observers' triage).

The robots' rule for people (:class:`HumanSafetyRule`, applied by every brain, :mod:`hrt.brain`): within
``caution_m`` of a person a robot moves at most ``speed_limit_m_s``; it slows down early enough that it is
already that slow when it gets there (it looks ahead by one decision period at its own and a walker's top
speed); and it holds rather than come closer than ``clearance_m`` to a person it is heading for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Annotated, Literal

import msgspec
import numpy as np

from hrt.messages import HumanRequest, HumanState
from hrt.world import World, VictimStatus

Positive = Annotated[float, msgspec.Meta(gt=0, le=1e12)]
NonNegative = Annotated[float, msgspec.Meta(ge=0, le=1e12)]
Coordinate = Annotated[float, msgspec.Meta(ge=-1e12, le=1e12)]

HANDOVER_M = 2.0  # a robot this close to a person can hand over supplies
ESCORT_M = 2.5  # an escort keeps this far from the person
STEP_BACK_M = 3.0  # a medic steps this far back from a victim they stabilised, so a carrier can come
ESCORTED_M = 4.0  # a person in danger starts back once a robot is this close


class Specialty(StrEnum):
    MEDIC = "medic"
    ENGINEER = "engineer"
    SEARCHER = "searcher"


class HumanSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One responder of a scenario (``[[humans]]``)."""

    id: str
    specialty: Specialty
    x_m: Coordinate
    y_m: Coordinate
    speed_m_s: Positive = 1.2  # walking over rubble
    policy: Literal["auto", "scripted"] = "auto"
    kit: Annotated[int, msgspec.Meta(ge=0)] = 2  # a medic's care kits; a supply unit refills one
    care_time_s: NonNegative = 5.0  # to stabilise one victim
    effort_limit_s: Positive = 120.0  # walking before they must rest
    rest_s: NonNegative = 30.0


class HumanSafetyRule(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """What robots owe people (``[human_safety]`` of a scenario), and when a person counts as in danger."""

    caution_m: NonNegative = 3.0  # within this distance of a person ...
    speed_limit_m_s: NonNegative = 0.5  # ... a robot moves no faster than this
    clearance_m: NonNegative = 1.0  # a robot heading for a person holds rather than come closer
    hazard_margin_m: NonNegative = 2.0  # a person this close to a hazard's edge is in danger

    def speed_cap(self, distance_m: float, robot_speed_m_s: float, walker_speed_m_s: float, look_ahead_s: float) -> float:
        """The fastest a robot may be commanded at ``distance_m`` from the nearest person until it decides again:
        slow if it could be inside ``caution_m`` before its next decision, at both top speeds."""
        if distance_m <= self.caution_m + (robot_speed_m_s + walker_speed_m_s) * look_ahead_s:
            return self.speed_limit_m_s
        return math.inf


@dataclass
class Human:
    """One responder during a trial: the spec, and what they are doing."""

    spec: HumanSpec
    xy: np.ndarray
    goal: np.ndarray
    kit: int
    activity: str = "idle"
    effort_s: float = 0.0
    rest_until_s: float = -math.inf
    busy_until_s: float = -math.inf
    caring_for: int | None = None  # the victim a medic is walking to, or stabilising
    last_safe_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    in_danger: bool = False
    waiting_supplies: bool = False
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    stabilised: int = 0

    @property
    def human_id(self) -> str:
        return self.spec.id


class HumanCrew:
    """Every responder of a trial, stepped with the fleet; their policies; the rules they ask of the world."""

    def __init__(self, specs: tuple[HumanSpec, ...], world: World, rule: HumanSafetyRule) -> None:
        self.world = world
        self.rule = rule
        self.humans = [Human(s, np.array([s.x_m, s.y_m], dtype=float), np.array([s.x_m, s.y_m], dtype=float),
                             s.kit, last_safe_xy=np.array([s.x_m, s.y_m], dtype=float)) for s in specs]
        self.by_id = {h.human_id: h for h in self.humans}
        self._count = 0  # requests made by the policies, for their ids
        self.max_speed_m_s = max((s.speed_m_s for s in specs), default=0.0)

    def __len__(self) -> int:
        return len(self.humans)

    @property
    def xy(self) -> np.ndarray:
        """(H, 2) positions, in crew order."""
        return np.array([h.xy for h in self.humans]).reshape(-1, 2)

    # -- needs ---------------------------------------------------------------------------------------------

    def hazard_danger(self, xy: np.ndarray) -> bool:
        return any(math.hypot(xy[0] - z.x_m, xy[1] - z.y_m) <= z.radius_m + self.rule.hazard_margin_m
                   for z in self.world.spec.hazards)

    def _inside_hazard(self, xy: np.ndarray) -> bool:
        return any(math.hypot(xy[0] - z.x_m, xy[1] - z.y_m) <= z.radius_m for z in self.world.spec.hazards)

    def need(self, human: Human, now_s: float) -> str:
        """The most urgent unmet need of a person: safety, basic, capability (a medic with work), or ""."""
        if human.in_danger:
            return "safety"
        if now_s < human.rest_until_s:
            return "basic"
        if human.caring_for is not None or human.waiting_supplies:
            return "capability"
        return ""

    # -- rules asked of the crew (a robot hands over supplies) -------------------------------------------------

    def hand_over(self, robot_xy: np.ndarray, human_id: str, units: int) -> tuple[bool, str]:
        human = self.by_id.get(human_id)
        if human is None:
            return False, f"no person {human_id!r}"
        if float(np.hypot(*(human.xy - robot_xy))) > HANDOVER_M + 1e-9:
            return False, "person out of reach"
        human.kit += units
        human.waiting_supplies = False
        return True, ""

    # -- moving --------------------------------------------------------------------------------------------

    def walk_to(self, human_id: str, x_m: float, y_m: float) -> None:
        human = self.by_id[human_id]
        human.goal = np.array([x_m, y_m], dtype=float)

    def step_back(self, human_id: str, xy: np.ndarray) -> None:
        """A person who asked for the victim at ``xy`` to be carried steps back from it, so a robot can come."""
        h = self.by_id[human_id]
        away = h.xy - xy
        norm = float(np.hypot(*away))
        if norm >= STEP_BACK_M:
            return
        away = away / norm if norm > 1e-9 else np.array([0.0, -1.0])
        h.goal = np.asarray(xy, dtype=float) + away * STEP_BACK_M

    def step(self, dt_s: float, now_s: float) -> None:
        """Walk every person towards their goal, except while resting, working or in danger; never into a hazard."""
        for h in self.humans:
            h.velocity = np.zeros(2)
            if now_s < h.rest_until_s or now_s < h.busy_until_s:
                continue
            delta = h.goal - h.xy
            dist = float(np.hypot(*delta))
            if dist <= 1e-9:
                if h.activity == "walking":
                    h.activity = "idle"
                continue
            step = min(dist, h.spec.speed_m_s * dt_s)
            nxt = h.xy + delta / dist * step
            if self._inside_hazard(nxt):
                h.goal = h.xy.copy()  # kept out: stops at the edge
                continue
            h.velocity = (nxt - h.xy) / dt_s
            h.xy = nxt
            if h.activity in ("idle", ""):
                h.activity = "walking"
            h.effort_s += dt_s
            if h.effort_s >= h.spec.effort_limit_s:  # basic need: rest after effort
                h.effort_s = 0.0
                h.rest_until_s = now_s + h.spec.rest_s
                h.activity = "resting"

    # -- policies ------------------------------------------------------------------------------------------

    def decide(self, now_s: float, robots_xy: np.ndarray, open_requests: set[tuple[str, str]]) -> list[HumanRequest]:
        """Each person's own policy for this decision tick; the requests they make.

        ``open_requests``: (human id, kind) of the requests not yet served, so nobody asks twice."""
        out: list[HumanRequest] = []
        claimed = {h.caring_for for h in self.humans if h.caring_for is not None}
        for h in self.humans:
            danger = self.hazard_danger(h.xy)
            if not danger:
                h.last_safe_xy = h.xy.copy()
            if danger and not h.in_danger:
                h.in_danger = True
                h.goal = h.xy.copy()
                h.activity = "waiting"
            if h.in_danger:
                if not danger:
                    h.in_danger = False
                    h.activity = "idle"
                elif len(robots_xy) and float(np.hypot(*(robots_xy - h.xy).T).min()) <= ESCORTED_M:
                    h.goal = h.last_safe_xy.copy()
                    h.activity = "retreating"
                continue
            if now_s < h.rest_until_s:
                continue
            if h.activity == "resting":
                h.activity = "idle"
            if h.spec.policy != "auto" or h.spec.specialty != Specialty.MEDIC:
                continue
            out += self._medic(h, now_s, claimed, open_requests)
        return out

    def _request(self, h: Human, kind: str, now_s: float, victim: int | None = None) -> HumanRequest:
        self._count += 1
        return HumanRequest(request_id=f"{h.human_id}-{self._count}", human_id=h.human_id, kind=kind,  # type: ignore[arg-type]
                            victim=victim, stamp_s=now_s)

    def _medic(self, h: Human, now_s: float, claimed: set[int], open_requests: set[tuple[str, str]]) -> list[HumanRequest]:
        world = self.world
        out: list[HumanRequest] = []
        if h.activity == "stabilising":
            if now_s < h.busy_until_s:
                return out
            victim = h.caring_for
            h.caring_for = None
            h.activity = "idle"
            if victim is not None and world.stabilise(h.xy, victim).ok:
                h.stabilised += 1
                out.append(self._request(h, "carry", now_s, victim))
                away = h.xy - world.victims_xy[victim]
                norm = float(np.hypot(*away))
                away = away / norm if norm > 1e-9 else np.array([0.0, -1.0])
                h.goal = h.xy + away * STEP_BACK_M
            return out
        if h.kit <= 0:
            if (h.human_id, "supplies") not in open_requests and not h.waiting_supplies:
                out.append(self._request(h, "supplies", now_s))
            h.waiting_supplies = True
            h.caring_for = None
            return out
        victim = h.caring_for
        if victim is None or not world.held[victim] or world.status[victim] != VictimStatus.WAITING:
            victim = self._nearest_patient(h, claimed)
            h.caring_for = victim
            if victim is None:
                return out
            claimed.add(victim)
        target = world.victims_xy[victim]
        if float(np.hypot(*(target - h.xy))) <= world.spec.reach_m * 0.999:
            h.goal = h.xy.copy()
            h.kit -= 1
            h.activity = "stabilising"
            h.busy_until_s = now_s + h.spec.care_time_s
        else:
            # stop just short of the victim, on the side the medic comes from
            delta = target - h.xy
            dist = float(np.hypot(*delta))
            h.goal = target - delta / dist * (world.spec.reach_m * 0.5)
        return out

    def _nearest_patient(self, h: Human, claimed: set[int]) -> int | None:
        world = self.world
        ids = np.flatnonzero(world.held & (world.status == VictimStatus.WAITING))
        ids = np.array([v for v in ids.tolist() if v not in claimed], dtype=int)
        # a patient inside a hazard (or too close to one) is not one a medic may walk to
        ids = np.array([v for v in ids.tolist() if not self.hazard_danger(world.victims_xy[v])], dtype=int)
        if not len(ids):
            return None
        d = np.hypot(*(world.victims_xy[ids] - h.xy).T)
        return int(ids[np.lexsort((ids, d))[0]])

    # -- telemetry -----------------------------------------------------------------------------------------

    def state(self, human: Human, now_s: float) -> HumanState:
        return HumanState(
            human_id=human.human_id, specialty=human.spec.specialty.value, stamp_s=now_s,
            x_m=float(human.xy[0]), y_m=float(human.xy[1]),
            vx_m_s=float(human.velocity[0]), vy_m_s=float(human.velocity[1]),
            need=self.need(human, now_s), activity=human.activity, kit=human.kit)
