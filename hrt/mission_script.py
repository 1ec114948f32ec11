"""Scripted missions: what a scenario file makes happen at given mission times, and what it asserts of the outcome.

Beside operator commands (``[[commands]]``, :mod:`hrt.scenario`), a scenario may hold::

    [[zones]]                      # named places a request can name
    name = "north"
    x_min_m = -10.0
    x_max_m = 10.0
    y_min_m = 50.0
    y_max_m = 60.0

    [[walks]]                      # a person walks somewhere
    at_s = 5.0
    human = "medic1"
    x_m = 4.0
    y_m = 35.0

    [[requests]]                   # a person asks the robots (hrt.messages.HumanRequest)
    at_s = 20.0
    human = "medic1"
    kind = "supplies"              # supplies (units), carry (victim; none: the nearest), scout (zone), escort (duration_s)

    [[faults]]
    at_s = 60.0
    robot = "c001"
    kind = "fail"                  # fail (for good), drain (battery to energy_fraction), link (down for duration_s)
    # drain needs energy_fraction (0..1: what is left of a full battery; no default);
    # link without duration_s is down for the rest of the mission

    [[assertions]]                 # checked when the mission ends; a failed one makes `hrt run-mission` exit 1
    kind = "rescued_at_least"      # count
    count = 10
    [[assertions]]
    kind = "paused"                # robot paused at at_s and resumed by resumed_by_s
    robot = "c000"
    at_s = 30.0
    resumed_by_s = 60.0
    [[assertions]]
    kind = "human_safe"            # no robot within distance_m of a person faster than speed_m_s
    distance_m = 3.0
    speed_m_s = 0.5
    [[assertions]]
    kind = "requests_served"       # every request served within within_s of being made
    within_s = 120.0

Every table is checked when the file is read (:func:`hrt.scenario.check_script`): a time below zero or not before
the end of the mission (the map's ``simulation.duration_s``), an unknown person, robot, zone or victim, a place
outside the mission area, a request no robot of the team could serve (supplies without a supplier), a field of
another kind of request or fault (``zone`` on a supplies request, ``duration_s`` on a drain), a drain without
``energy_fraction``, or a malformed assertion is a :class:`hrt.errors.UserInputError` naming the entry. Times
are checked against the file's own duration: ``--duration`` may then shorten a run, and what falls after its
end is not played.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal, Union

import msgspec

from hrt.messages import RequestKind
from hrt.world import Rect

NonNegative = Annotated[float, msgspec.Meta(ge=0, le=1e12)]
Positive = Annotated[float, msgspec.Meta(gt=0, le=1e12)]
Coordinate = Annotated[float, msgspec.Meta(ge=-1e12, le=1e12)]
Fraction = Annotated[float, msgspec.Meta(ge=0, le=1)]


class Zone(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    x_min_m: Coordinate
    x_max_m: Coordinate
    y_min_m: Coordinate
    y_max_m: Coordinate

    @property
    def rect(self) -> Rect:
        return Rect(self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)


class ScriptedWalk(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    at_s: NonNegative
    human: str
    x_m: Coordinate
    y_m: Coordinate


class ScriptedRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    at_s: NonNegative
    human: str
    kind: RequestKind
    victim: Annotated[int, msgspec.Meta(ge=0)] | None = None
    zone: str = ""
    units: Annotated[int, msgspec.Meta(ge=1, le=1000)] = 1
    duration_s: Positive = 60.0


class ScriptedFault(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    at_s: NonNegative
    robot: str
    kind: Literal["fail", "drain", "link"]
    energy_fraction: Fraction | None = None  # drain (required): the battery is left at this part of a full one
    duration_s: Positive | None = None  # link: down for this long (none: for the rest of the mission)


FAULT_FIELD_KIND: dict[str, str] = {"energy_fraction": "drain", "duration_s": "link"}


def option_refusal(field_name: str, kind: str, kinds: dict[str, str]) -> str:
    """Why an optional field cannot be given to an entry of ``kind`` ("" when it can): ``kinds`` names the kind
    each field belongs to (:data:`hrt.messages.REQUEST_FIELD_KIND`, :data:`FAULT_FIELD_KIND`); the wording is
    the console's for a request option of another kind."""
    owner = kinds.get(field_name)
    return "" if owner is None or owner == kind else f"{field_name} goes with {owner}, not {kind}"


class RescuedAtLeast(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="kind", tag="rescued_at_least"):
    count: Annotated[int, msgspec.Meta(ge=0)]

    def __str__(self) -> str:
        return f"rescued at least {self.count}"


class Paused(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="kind", tag="paused"):
    robot: str
    at_s: NonNegative
    resumed_by_s: NonNegative

    def __str__(self) -> str:
        return f"{self.robot} paused at {self.at_s:g} s and resumed by {self.resumed_by_s:g} s"


class HumanSafe(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="kind", tag="human_safe"):
    distance_m: NonNegative
    speed_m_s: NonNegative

    def __str__(self) -> str:
        return f"no robot within {self.distance_m:g} m of a person faster than {self.speed_m_s:g} m/s"


class RequestsServed(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="kind", tag="requests_served"):
    within_s: Positive

    def __str__(self) -> str:
        return f"every request served within {self.within_s:g} s"


Assertion = Union[RescuedAtLeast, Paused, HumanSafe, RequestsServed]


# -- what a trial recorded, and the verdicts ------------------------------------------------------------------


@dataclass
class Close:
    """A robot near a person at one physics step: when, who, how close, how fast."""

    stamp_s: float
    robot_id: str
    human_id: str
    distance_m: float
    speed_m_s: float


@dataclass
class RequestTimes:
    request_id: str
    human_id: str
    kind: str
    made_s: float
    served_s: float | None = None
    robots: tuple[str, ...] = ()


@dataclass
class Outcome:
    """What a scripted mission's assertions are checked against."""

    duration_s: float
    rescued: int
    modes: dict[str, list[tuple[float, str]]] = field(default_factory=dict)  # robot -> (t, operator mode) changes
    close: list[Close] = field(default_factory=list)  # samples within the largest asserted distance
    requests: list[RequestTimes] = field(default_factory=list)


@dataclass(frozen=True)
class Verdict:
    assertion: str
    passed: bool
    detail: str

    def __str__(self) -> str:
        return f"{'PASS' if self.passed else 'FAIL'} {self.assertion}: {self.detail}"


def _mode_at(changes: list[tuple[float, str]], t_s: float) -> str:
    mode = ""
    for stamp, m in changes:
        if stamp <= t_s + 1e-9:
            mode = m
        else:
            break
    return mode


def check(assertion: Assertion, outcome: Outcome, tolerance_s: float = 0.0) -> Verdict:
    """The verdict on one assertion. ``tolerance_s`` is a live mission's (0 in the lockstep runner, where times are
    exact): a robot counts as paused at ``at_s`` if it reported being paused at some time in
    [``at_s``, ``at_s + tolerance_s``], and as resumed by ``resumed_by_s`` if it reported so by
    ``resumed_by_s + tolerance_s``; a request counts as served in time if within ``within_s + tolerance_s``."""
    text = str(assertion)
    if isinstance(assertion, RescuedAtLeast):
        return Verdict(text, outcome.rescued >= assertion.count, f"rescued {outcome.rescued} by {outcome.duration_s:g} s")
    if isinstance(assertion, Paused):
        changes = outcome.modes.get(assertion.robot, [])
        paused_s = assertion.at_s
        if _mode_at(changes, assertion.at_s) != "paused":
            late = next((t for t, m in changes if assertion.at_s < t <= assertion.at_s + tolerance_s + 1e-9
                         and m == "paused"), None)
            if late is None:
                return Verdict(text, False, f"at {assertion.at_s:g} s its operator mode was "
                                            f"{_mode_at(changes, assertion.at_s) or 'none'!r}"
                               + (f" (and not paused within {tolerance_s:g} s after)" if tolerance_s else ""))
            paused_s = late
        resumed = next((t for t, m in changes if t > paused_s and m != "paused"), None)
        if resumed is None or resumed > assertion.resumed_by_s + tolerance_s + 1e-9:
            when = "not at all" if resumed is None else f"at {resumed:g} s"
            return Verdict(text, False, f"paused at {paused_s:g} s, resumed {when}")
        return Verdict(text, True, f"paused at {paused_s:g} s, resumed at {resumed:g} s")
    if isinstance(assertion, HumanSafe):
        bad = [c for c in outcome.close if c.distance_m <= assertion.distance_m and c.speed_m_s > assertion.speed_m_s + 1e-9]
        near = [c for c in outcome.close if c.distance_m <= assertion.distance_m]
        if bad:
            c = bad[0]
            return Verdict(text, False, f"{len(bad)} step(s); first at {c.stamp_s:g} s: {c.robot_id} {c.distance_m:.2f} m "
                                        f"from {c.human_id} at {c.speed_m_s:.2f} m/s")
        if near:
            c = min(near, key=lambda c: c.distance_m)
            return Verdict(text, True, f"closest {c.robot_id} {c.distance_m:.2f} m from {c.human_id} at {c.stamp_s:g} s, "
                                       f"{c.speed_m_s:.2f} m/s; fastest within {assertion.distance_m:g} m "
                                       f"{max(x.speed_m_s for x in near):.2f} m/s")
        return Verdict(text, True, f"no robot came within {assertion.distance_m:g} m of a person")
    if isinstance(assertion, RequestsServed):
        late = []
        for r in outcome.requests:
            if r.served_s is None:
                if outcome.duration_s - r.made_s > assertion.within_s + tolerance_s:
                    late.append(f"{r.request_id} ({r.kind}, made at {r.made_s:g} s) not served")
            elif r.served_s - r.made_s > assertion.within_s + tolerance_s + 1e-9:
                late.append(f"{r.request_id} ({r.kind}) made at {r.made_s:g} s, served at {r.served_s:g} s")
        if late:
            return Verdict(text, False, "; ".join(late))
        served = [r for r in outcome.requests if r.served_s is not None]
        worst = max((r.served_s - r.made_s for r in served), default=0.0)
        # an unserved request whose time was not up when the mission ended is not late: say so, not only "1 of 2"
        open_ = len(outcome.requests) - len(served)
        still = f" ({open_} still within {assertion.within_s:g} s of being made at the end)" if open_ else ""
        return Verdict(text, True, f"{len(served)} of {len(outcome.requests)} served{still}, slowest in {worst:.1f} s")
    raise TypeError(f"not an assertion: {assertion!r}")


class CommandPlayer:
    """A scenario's operator commands (``[[commands]]``) as :class:`hrt.messages.Command` messages, each once,
    when mission time reaches it (what ``hrt mission --scenario`` sends from the operator's session; ids
    ``script-<k>`` as the lockstep runner's)."""

    def __init__(self, commands) -> None:
        self._pending = sorted(enumerate(commands), key=lambda kc: kc[1].at_s)

    def __len__(self) -> int:
        return len(self._pending)

    def due(self, now_s: float):
        from hrt.messages import Command

        out = []
        while self._pending and self._pending[0][1].at_s <= now_s + 1e-9:
            k, c = self._pending.pop(0)
            out.append(Command(command_id=f"script-{k}", verb=c.verb, target=c.target, operator=c.operator,
                               x_m=c.x_m, y_m=c.y_m, place=c.place))
        return out


def largest_asserted_distance(assertions: tuple[Assertion, ...], default_m: float) -> float:
    return max([default_m] + [a.distance_m for a in assertions if isinstance(a, HumanSafe)])


def finite_or(value: float, default: float) -> float:
    return value if math.isfinite(value) else default
