"""Scenarios: which map, which robot parameters, which team, cooperating or not -- read from TOML.

A scenario file names a map and a set of robot parameters (packaged under ``hrt/data/maps`` and
``hrt/data/robots``, or files next to it) or gives them inline as tables, and says who is in the team::

    name = "3C3O-C"
    map = "paper"            # hrt/data/maps/paper.toml (or a path, or an inline [map] table)
    robots = "paper"         # hrt/data/robots/paper.toml
    cooperative = true
    [team]
    carrier = 3
    observer = 3

To change one parameter, lay changes over a named set::

    [robots]
    base = "paper"
    [robots.carrier]
    speed_m_s = 0.8          # a slower carrier; everything else as in robots/paper.toml

A scenario may script operator commands at given mission times (the same commands a console or any tool
sends a live mission; see :mod:`hrt.operator`)::

    [[commands]]
    at_s = 30.0
    verb = "pause"           # pause, resume, abort, goto, return, estop, release
    target = "c000"          # a robot id (c000, s000, o000 ... in kind order), a kind, or "all"

    [[commands]]
    at_s = 45.0
    verb = "goto"
    target = "carrier"
    x_m = 5.0
    y_m = 20.0

A scenario may also put people in the team (``[[humans]]``, :mod:`hrt.humans`), and script their walks and
requests, faults of robots, and assertions on the outcome (:mod:`hrt.mission_script`). Such a scenario has its
teams formed by the needs arbiter (:mod:`hrt.arbiter`; ``arbiter = true`` asks for it without people).

The paper's four scenarios share one map and one set of robot parameters; only the team and the
cooperation flag change. Every mistake in a file is a :class:`hrt.errors.UserInputError` naming the file and
the field.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec
import numpy as np

from hrt.capabilities import RobotKind
from hrt.errors import UserInputError, as_toml, read_user_text
from hrt.humans import HumanSafetyRule, HumanSpec
from hrt.keys import check_chunk
from hrt.kinematics import KindSpec
from hrt.messages import REQUEST_FIELD_KIND, Verb
from hrt.mission_script import (FAULT_FIELD_KIND, Assertion, Paused, ScriptedFault, ScriptedRequest, ScriptedWalk, Zone,
                                option_refusal)
from hrt.operator import goto_refusal
from hrt.world import WorldSpec, berth_positions

Positive = Annotated[float, msgspec.Meta(gt=0, le=1e12)]
NonNegative = Annotated[float, msgspec.Meta(ge=0, le=1e12)]

PAPER_SCENARIOS = ("6C", "6O", "3C3O-NC", "3C3O-C")
KIND_ORDER = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)
ID_PREFIX = {RobotKind.CARRIER: "c", RobotKind.SUPPLIER: "s", RobotKind.OBSERVER: "o"}
# A trial is stepped in Python; past a day of mission time or ten million physics steps it would run for hours.
MAX_DURATION_S = 86_400.0
MAX_PHYSICS_STEPS = 10_000_000
MAX_TEAM = 100_000  # robots of one scenario (the largest bench has 3000)
MAX_SEARCH_LANES = 10_000  # lanes a searching robot lays over the rescue area (hrt.behaviours.capability)


class SimulationSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    duration_s: Annotated[float, msgspec.Meta(gt=0, le=MAX_DURATION_S)] = 300.0  # the paper's five minutes
    physics_dt_s: Positive = 0.1  # 10 Hz, the rate of the authors' scene (3000 frames in 300 s)
    decision_dt_s: Positive = 0.5  # the needs tree ticks at 2 Hz
    safety_distance_m: NonNegative = 1.5
    conflict_distance_m: NonNegative = 3.0  # robots predicted to pass closer than this negotiate

    @property
    def steps_per_decision(self) -> int:
        """Physics steps from one decision tick to the next (at least one)."""
        return max(1, int(round(self.decision_dt_s / self.physics_dt_s)))


class MapFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    world: WorldSpec
    simulation: SimulationSpec = SimulationSpec()


class RobotsFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    moving_step_m: Positive = 0.1  # the distance of one "moving step" of the energy model
    carrier: KindSpec | None = None
    supplier: KindSpec | None = None
    observer: KindSpec | None = None

    def kind(self, kind: RobotKind) -> KindSpec | None:
        return getattr(self, kind.value, None)


class ScriptedCommand(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """An operator command the scenario sends at mission time ``at_s``."""

    at_s: NonNegative
    verb: Verb
    target: str
    x_m: float | None = None
    y_m: float | None = None
    place: Literal["shelter", "charger"] = "shelter"
    operator: str = "script"


class ScenarioFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    team: dict[str, int]
    map: str | dict[str, Any] = "paper"
    robots: str | dict[str, Any] = "paper"
    cooperative: bool = False
    description: str = ""
    commands: tuple[ScriptedCommand, ...] = ()
    arbiter: bool = False
    humans: tuple[HumanSpec, ...] = ()
    human_safety: HumanSafetyRule = HumanSafetyRule()
    zones: tuple[Zone, ...] = ()
    walks: tuple[ScriptedWalk, ...] = ()
    requests: tuple[ScriptedRequest, ...] = ()
    faults: tuple[ScriptedFault, ...] = ()
    assertions: tuple[Assertion, ...] = ()


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    map_name: str
    robots_name: str
    world: WorldSpec
    simulation: SimulationSpec
    robots: RobotsFile
    team: dict[RobotKind, int]
    cooperative: bool
    commands: tuple[ScriptedCommand, ...] = ()
    arbiter: bool = False
    humans: tuple[HumanSpec, ...] = ()
    human_safety: HumanSafetyRule = HumanSafetyRule()
    zones: tuple[Zone, ...] = ()
    walks: tuple[ScriptedWalk, ...] = ()
    requests: tuple[ScriptedRequest, ...] = ()
    faults: tuple[ScriptedFault, ...] = ()
    assertions: tuple[Assertion, ...] = ()

    @property
    def uses_arbiter(self) -> bool:
        """Its teams are formed by the needs arbiter (people, requests or faults in it, or asked for)."""
        return bool(self.arbiter or self.humans or self.requests or self.faults)

    def roster(self) -> tuple[tuple[str, RobotKind], ...]:
        """Every robot of the team with its id (``c000``, ``s000``, ``o000``...), in kind order."""
        return self._roster

    # Made once per scenario (``functools.cached_property`` keeps them in the instance's ``__dict__``, which a
    # frozen dataclass allows; ``dataclasses.replace`` makes a new scenario without them): building a thousand
    # robots asks for the roster and the berths once per robot, and making them each time cost O(n^2).
    @functools.cached_property
    def _roster(self) -> tuple[tuple[str, RobotKind], ...]:
        return tuple((f"{ID_PREFIX[kind]}{k:03d}", kind) for kind in KIND_ORDER for k in range(self.team.get(kind, 0)))

    @functools.cached_property
    def berths(self) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's berth at the shelter and at the charger, in roster order (read-only arrays)."""
        shelter = berth_positions(self.world.shelter, self.team_size)
        charger = berth_positions(self.world.charger, self.team_size)
        shelter.flags.writeable = False
        charger.flags.writeable = False
        return shelter, charger

    @property
    def team_size(self) -> int:
        return sum(self.team.values())

    @property
    def heterogeneous(self) -> bool:
        return sum(1 for n in self.team.values() if n > 0) > 1

    def speed_m_s(self, kind: RobotKind) -> float:
        """Section V: in a cooperating heterogeneous team carriers go twice as fast and observers half."""
        spec = self.robots.kind(kind)
        assert spec is not None
        factor = spec.cooperative_speed_factor if (self.cooperative and self.heterogeneous) else 1.0
        return spec.speed_m_s * factor

    def energy_per_m(self, kind: RobotKind) -> float:
        spec = self.robots.kind(kind)
        assert spec is not None
        return spec.energy_per_step_percent / 100.0 / self.robots.moving_step_m

    def with_duration(self, duration_s: float) -> "Scenario":
        """The same scenario for ``duration_s`` of mission time (UserInputError when not in (0, one day])."""
        if not (math.isfinite(duration_s) and 0 < duration_s <= MAX_DURATION_S):
            raise UserInputError(f"--duration must be a number of seconds in (0, {MAX_DURATION_S:g}], got {duration_s:g}")
        sim = msgspec.structs.replace(self.simulation, duration_s=duration_s)
        check_simulation(sim, f"scenario {self.name}")
        return dataclasses.replace(self, simulation=sim)


def check_simulation(sim: SimulationSpec, where: str) -> None:
    """The mission is a whole number of physics steps, at least one, at most MAX_PHYSICS_STEPS, and a decision
    comes every whole number of them: the runner steps in physics steps, so any other time would be rounded to one
    without a word (a 1 s mission of 5 s steps ran no step at all)."""
    steps = sim.duration_s / sim.physics_dt_s
    if steps > MAX_PHYSICS_STEPS:
        raise UserInputError(
            f"{where}: simulation: duration_s / physics_dt_s = {sim.duration_s:g} / {sim.physics_dt_s:g} = {steps:.3g} "
            f"physics steps, more than {MAX_PHYSICS_STEPS:g}")
    for name, value in (("duration_s", sim.duration_s), ("decision_dt_s", sim.decision_dt_s)):
        count = value / sim.physics_dt_s
        whole = round(count)
        if whole < 1 or abs(count - whole) > 1e-6 * max(1.0, count):
            below, above = max(1, math.floor(count)), max(1, math.ceil(count))
            nearest = sorted({below * sim.physics_dt_s, above * sim.physics_dt_s})
            raise UserInputError(
                f"{where}: simulation: {name} = {value:g} s is not a whole number of physics steps of "
                f"{sim.physics_dt_s:g} s (physics_dt_s): {' or '.join(f'{t:g} s' for t in nearest)}")


def check_search_lanes(scenario: "Scenario", where: str) -> None:
    """A robot that searches lays lanes two sensing ranges apart over the rescue area (hrt.behaviours.capability):
    a sensing range so short that they would number more than MAX_SEARCH_LANES is refused (1e-9 m made billions of
    waypoints and ran out of memory)."""
    width_m = scenario.world.rescue_area.x_max_m - scenario.world.rescue_area.x_min_m
    for kind, count in scenario.team.items():
        spec = scenario.robots.kind(kind)
        if count and spec is not None and width_m / (2.0 * spec.sensing_range_m) > MAX_SEARCH_LANES:
            least = width_m / (2.0 * MAX_SEARCH_LANES)
            raise UserInputError(
                f"{where}: robots.{kind.value}.sensing_range_m = {spec.sensing_range_m:g} m: its search lanes (two "
                f"sensing ranges apart) over the rescue area's {width_m:g} m would number "
                f"{width_m / (2.0 * spec.sensing_range_m):.3g}, more than {MAX_SEARCH_LANES:,}: give it at least "
                f"{least:.3g} m")


def check_world(world: WorldSpec, where: str) -> None:
    """What the field types cannot say: every rectangle has its minimum below its maximum, the shelter and the
    charger are in the area, and every victim site (a building where victims lie) is in the rescue area: the
    victims are drawn around the sites and kept in the rescue area, so those of a site outside it would all lie
    on its edge."""
    for name in ("area", "rescue_area"):
        rect = getattr(world, name)
        for axis in ("x", "y"):
            low, high = getattr(rect, f"{axis}_min_m"), getattr(rect, f"{axis}_max_m")
            if not low < high:
                raise UserInputError(
                    f"{where}: world.{name}: {axis}_min_m ({low:g}) must be below {axis}_max_m ({high:g})")
    a = world.area
    r = world.rescue_area
    if not (a.x_min_m <= r.x_min_m and r.x_max_m <= a.x_max_m and a.y_min_m <= r.y_min_m and r.y_max_m <= a.y_max_m):
        raise UserInputError(
            f"{where}: world.rescue_area (x {r.x_min_m:g}..{r.x_max_m:g}, y {r.y_min_m:g}..{r.y_max_m:g}) is not "
            f"inside the area (x {a.x_min_m:g}..{a.x_max_m:g}, y {a.y_min_m:g}..{a.y_max_m:g}): its victims would lie "
            f"where no robot may go")
    for name in ("shelter", "charger"):  # robots start there and come back: one outside the area is unreachable
        place = getattr(world, name)
        if not a.contains(place.x_m, place.y_m):
            raise UserInputError(
                f"{where}: world.{name}: ({place.x_m:g}, {place.y_m:g}) is outside the area "
                f"(x {a.x_min_m:g}..{a.x_max_m:g}, y {a.y_min_m:g}..{a.y_max_m:g})")
    r = world.rescue_area
    for k, (x, y) in enumerate(world.victim_sites):
        if not r.contains(x, y):
            raise UserInputError(
                f"{where}: world.victim_sites[{k}]: ({x:g}, {y:g}) is outside the rescue area "
                f"(x {r.x_min_m:g}..{r.x_max_m:g}, y {r.y_min_m:g}..{r.y_max_m:g}), where the victims lie")


def packaged_names(folder: str) -> list[str]:
    root = resources.files("hrt") / "data" / folder
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def _read_toml(text: str, where: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserInputError(f"{where}: malformed TOML: {exc}") from None


def _convert(data: Any, kind: type, where: str):
    try:
        return msgspec.convert(data, kind)
    except msgspec.ValidationError as exc:
        raise UserInputError(f"{where}: {exc}") from None


def _merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes`` laid over it, table by table."""
    merged = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _read_part(ref: str, folder: str, base: Path | None, where: str) -> tuple[str, dict[str, Any], str]:
    """The raw table of a map or robot set named by a packaged name or a path: (name, data, where)."""
    candidate = Path(ref)
    if base is not None and not candidate.is_absolute():
        candidate = base / candidate
    if ref.endswith(".toml") and candidate.is_file():
        return candidate.stem, _read_toml(read_user_text(candidate, f"{folder[:-1]} file"), str(candidate)), str(candidate)
    if ref in packaged_names(folder):
        text = (resources.files("hrt") / "data" / folder / f"{ref}.toml").read_text()
        return ref, _read_toml(text, f"{folder}/{ref}.toml"), f"{folder}/{ref}.toml"
    if ref.endswith(".toml"):  # a path, then: it names no file (a missing one, or a folder)
        what = "is not a file" if candidate.exists() else "not found"
        raise UserInputError(f"{where}: {folder[:-1]} file {str(candidate)!r} {what}")
    known = ", ".join(packaged_names(folder))
    raise UserInputError(f"{where}: unknown {folder[:-1]} {ref!r} (known: {known}, or a path to a .toml file)")


def _load_part(ref: str | dict[str, Any], folder: str, kind: type, base: Path | None, where: str):
    """A map or robot set: a packaged name, a path relative to the scenario file, or an inline table; an
    inline table with ``base = "<name or path>"`` changes only what it lists of that base."""
    if isinstance(ref, dict):
        if "base" in ref:
            if not isinstance(ref["base"], str):
                raise UserInputError(f"{where}: {folder[:-1]}.base must be a name or a path, got {ref['base']!r}")
            name, data, _ = _read_part(ref["base"], folder, base, where)
            changes = {k: v for k, v in ref.items() if k != "base"}
            return f"{name}+changes", _convert(_merge(data, changes), kind, f"{where} ({folder[:-1]} {name} with changes)")
        return "inline", _convert(ref, kind, f"{where} (inline {folder[:-1]})")
    name, data, source = _read_part(ref, folder, base, where)
    return name, _convert(data, kind, source)


def parse_scenario(text: str, where: str, base: Path | None = None) -> Scenario:
    raw = _read_toml(text, where)
    team_table = raw.get("team")
    if isinstance(team_table, dict):  # msgspec names a bad count only as $.team[...]: name its kind here
        for name, count in team_table.items():
            if not isinstance(count, int) or isinstance(count, bool):
                raise UserInputError(f"{where}: team.{name}: a number of robots is a whole number, got {as_toml(count)}")
    data = _convert(raw, ScenarioFile, where)
    map_name, map_file = _load_part(data.map, "maps", MapFile, base, where)
    robots_name, robots = _load_part(data.robots, "robots", RobotsFile, base, where)
    team: dict[RobotKind, int] = {}
    for name, count in data.team.items():
        try:
            kind = RobotKind(name)
        except ValueError:
            raise UserInputError(f"{where}: team: unknown robot kind {name!r} (known: carrier, supplier, observer)") from None
        if kind == RobotKind.HUMAN:
            raise UserInputError(f"{where}: team.human: people are not counted in [team]; list each in [[humans]]")
        if count < 0:
            raise UserInputError(f"{where}: team.{name}: must be >= 0, got {count}")
        if count and robots.kind(kind) is None:
            raise UserInputError(f"{where}: team.{name}: the robot set {robots_name!r} has no [{name}] parameters")
        team[kind] = count
    scenario = Scenario(
        name=data.name,
        description=data.description,
        map_name=map_name,
        robots_name=robots_name,
        world=map_file.world,
        simulation=map_file.simulation,
        robots=robots,
        team=team,
        cooperative=data.cooperative,
        commands=tuple(sorted(data.commands, key=lambda c: c.at_s)),
        arbiter=data.arbiter,
        humans=data.humans,
        human_safety=data.human_safety,
        zones=data.zones,
        walks=tuple(data.walks),  # in the file's order, as requests and faults: errors name the file's index
        requests=data.requests,
        faults=data.faults,
        assertions=data.assertions,
    )
    if scenario.team_size == 0:
        raise UserInputError(f"{where}: team: no robots")
    if scenario.team_size > MAX_TEAM:  # before anything is made per robot (ten million ids took 2.4 GB)
        raise UserInputError(f"{where}: team: {scenario.team_size} robots, more than {MAX_TEAM:,} (a mission's limit)")
    check_search_lanes(scenario, where)
    names = {robot_id for robot_id, _ in scenario.roster()} | {k.value for k in KIND_ORDER} | {"all"}
    for k, (command, given) in enumerate(zip(data.commands, raw.get("commands", ()))):
        for field_name, verb in (("x_m", "goto"), ("y_m", "goto"), ("place", "return")):
            if field_name in given and command.verb != verb:  # given but never read: not what the file meant
                raise UserInputError(f"{where}: commands[{k}] ({command.verb}): {field_name} goes with {verb}, "
                                     f"not {command.verb}")
        if command.target not in names:
            raise UserInputError(f"{where}: commands[{k}]: unknown target {command.target!r} "
                                 f"(a robot id of this team such as {scenario.roster()[0][0]!r}, a kind, or 'all')")
        if command.verb == "goto":
            reason = goto_refusal(command.x_m, command.y_m, scenario.world.area)
            if reason:
                raise UserInputError(f"{where}: commands[{k}]: {reason}")
        _check_before_end("commands", k, command.at_s, scenario, where)
    check_world(scenario.world, where)
    check_simulation(scenario.simulation, where)
    for k, request in enumerate(raw.get("requests", ())):  # what was given, not what the defaults filled in
        for field_name in request:
            reason = option_refusal(field_name, request["kind"], REQUEST_FIELD_KIND)
            if reason:
                raise UserInputError(f"{where}: requests[{k}] ({request['kind']} for {request['human']}): {reason}")
    check_script(scenario, where)
    safety_m = scenario.simulation.safety_distance_m
    for place_name in ("shelter", "charger"):
        place = getattr(scenario.world, place_name)
        if scenario.team_size > 1 and place.berth_spacing_m < safety_m:
            raise UserInputError(
                f"{where}: the {place_name}'s berths are {place.berth_spacing_m:g} m apart, closer than the safety "
                f"distance ({safety_m:g} m): robots parked side by side there would break it (space the berths "
                f"at least that far apart, or lower simulation.safety_distance_m)")
        berths = place.berths_per_row * place.rows
        if scenario.team_size > berths:
            raise UserInputError(
                f"{where}: a team of {scenario.team_size} robots is larger than the map can place: "
                f"the {place_name} has {_count(berths, 'berth')} ({_count(place.rows, 'row')} of {place.berths_per_row})"
            )
        placed = berth_positions(place, scenario.team_size)
        far_m = float(np.hypot(*(placed - (place.x_m, place.y_m)).T).max())
        if far_m > place.radius_m:
            raise UserInputError(
                f"{where}: a team of {scenario.team_size} robots is larger than the map can place: its berths reach "
                f"{far_m:.1f} m from the {place_name}'s centre, outside its radius of {place.radius_m:g} m"
            )
        a = scenario.world.area
        outside = [(x, y) for x, y in placed.tolist() if not a.contains(x, y)]
        if outside:  # robots would start (or come back) off the map
            x, y = outside[0]
            raise UserInputError(
                f"{where}: the {place_name}'s berths for a team of {scenario.team_size} reach outside the area: "
                f"{len(outside)} of them, such as ({x:g}, {y:g}) (area x {a.x_min_m:g}..{a.x_max_m:g}, "
                f"y {a.y_min_m:g}..{a.y_max_m:g}; berths are laid {place.berth_spacing_m:g} m apart in rows of "
                f"{place.berths_per_row} around ({place.x_m:g}, {place.y_m:g}))")
    return scenario


def _count(n: int, noun: str) -> str:
    """"1 row", "2 rows"."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _check_before_end(table: str, k: int, at_s: float, scenario: Scenario, where: str) -> None:
    """An entry at or after the end of the mission would never happen: refused, naming the mission's duration."""
    end_s = scenario.simulation.duration_s
    if at_s >= end_s:
        raise UserInputError(f"{where}: {table}[{k}]: at_s = {at_s:g} s is not before the end of the mission "
                             f"(it lasts {end_s:g} s: simulation.duration_s)")


def cut_off_note(scenario: Scenario) -> str:
    """A line naming the scripted entries a shortened mission ends before ("" when none): a ``--duration`` shorter
    than the file's own is a fair quick look, but its late commands, walks, requests, faults and ``paused``
    assertions would otherwise vanish without a word (a late ``paused`` assertion then fails)."""
    end_s = scenario.simulation.duration_s
    late = []
    for table, entries in (("commands", scenario.commands), ("walks", scenario.walks),
                           ("requests", scenario.requests), ("faults", scenario.faults),
                           ("assertions", scenario.assertions)):
        for k, entry in enumerate(entries):
            at_s = getattr(entry, "at_s", None)  # of the assertions only ``paused`` has a time
            if at_s is not None and at_s >= end_s:
                late.append((at_s, f"{table}[{k}] at {at_s:g} s"))
    if not late:
        return ""
    names = [name for _, name in sorted(late)]
    shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
    return (f"note: scenario {scenario.name} now ends at {end_s:g} s, before {len(names)} of its scripted entries "
            f"({shown}): they will not happen")


def team_specs(scenario: Scenario) -> list[KindSpec]:
    """The parameters of each kind the team has (every such kind has them: parse_scenario checks)."""
    return [scenario.robots.kind(kind) for kind, count in scenario.team.items() if count > 0]


def rescue_note(scenario: Scenario) -> str:
    """A line saying why the team can rescue no victim, or some of them never ("" when nothing stands in the
    way): a team with no robot that carries victims, victims that need a resource first and no robot that
    brings one, or victims that need a medic's care and no medic. Such a scenario is still run (it may be the point of a study), but 0 rescued should not come
    as a surprise."""
    specs = team_specs(scenario)
    if not any(spec.capacity > 0 for spec in specs):
        return (f"note: scenario {scenario.name}: no robot of its team carries victims (capacity 0): "
                f"it cannot rescue any")
    share = scenario.world.needs_supply_fraction
    if share > 0 and not any(spec.resources > 0 for spec in specs):
        return (f"note: scenario {scenario.name}: {100 * share:g} % of its victims need a resource before they "
                f"can be carried, and no robot of its team brings one (resources 0): those cannot be rescued")
    care = scenario.world.needs_care_fraction
    if care > 0 and not any(h.specialty.value == "medic" for h in scenario.humans):
        return (f"note: scenario {scenario.name}: {100 * care:g} % of its victims need a medic's care before they "
                f"can be carried, and no medic is in its team ([[humans]] with specialty \"medic\"): those cannot "
                f"be rescued")
    return ""


def scripted_parts(scenario: Scenario) -> list[str]:
    """What of a scripted mission ``scenario`` has, by name (people, requests, faults, assertions, the needs
    arbiter): what only a whole run, from its start, plays and checks."""
    return [name for name, present in (("people", scenario.humans), ("requests", scenario.requests),
                                       ("faults", scenario.faults), ("assertions", scenario.assertions),
                                       ("the needs arbiter", scenario.arbiter)) if present]


def lockstep_refusal(scenario: Scenario) -> str:
    """Why ``--lockstep`` (robots' brains in their nodes, stepped by the world) cannot run ``scenario`` ("" when it
    can): it steps the robots of a trial only, not a scripted mission's people, requests and faults, nor checks
    its assertions; ``hrt run-mission FILE`` runs those in one lockstep trial, ``hrt mission`` live."""
    parts = scripted_parts(scenario)
    if not parts:
        return ""
    return (f"--lockstep steps a scenario's robots only, and {scenario.name} has {', '.join(parts)}: run it with "
            f"hrt run-mission FILE (one lockstep trial, its assertions checked) or live without --lockstep")


def resume_refusal(scenario: Scenario) -> str:
    """Why a world service of ``scenario`` that died cannot be resumed from its log ("" when it can): the log
    holds the victims' state, not the people's, their open requests, the arbiter's teams or what the assertions
    are checked against, and a resumed world would play the script (walks, requests, faults such as a drain) again
    from its start."""
    parts = scripted_parts(scenario)
    if not parts:
        return ""
    return (f"{scenario.name} has {', '.join(parts)}, whose state the mission log does not hold (a resumed world "
            f"would play its script again): it cannot be resumed")


def check_script(scenario: Scenario, where: str) -> None:
    """People, zones, walks, requests, faults and assertions name what exists and ask what the team can do."""
    world = scenario.world
    robots = {robot_id for robot_id, _ in scenario.roster()}
    people: set[str] = set()
    for k, human in enumerate(scenario.humans):
        try:
            check_chunk(human.id, "person id")
        except ValueError as exc:
            raise UserInputError(f"{where}: humans[{k}]: {exc}") from None
        if human.id in people or human.id in robots or human.id in {kind.value for kind in RobotKind} | {"all"}:
            raise UserInputError(f"{where}: humans[{k}]: id {human.id!r} is already taken")
        if not world.area.contains(human.x_m, human.y_m):
            raise UserInputError(f"{where}: humans[{k}] ({human.id}): ({human.x_m:g}, {human.y_m:g}) is outside the mission area")
        if any(math.hypot(human.x_m - z.x_m, human.y_m - z.y_m) <= z.radius_m for z in world.hazards):
            raise UserInputError(f"{where}: humans[{k}] ({human.id}): starts inside a hazard")
        people.add(human.id)
    zones: set[str] = set()
    for k, zone in enumerate(scenario.zones):
        if zone.name in zones or not zone.name:
            raise UserInputError(f"{where}: zones[{k}]: name {zone.name!r} is empty or given twice")
        if not (zone.x_min_m < zone.x_max_m and zone.y_min_m < zone.y_max_m):
            raise UserInputError(f"{where}: zones[{k}] ({zone.name}): each minimum must be below its maximum")
        a = world.area
        if zone.x_max_m <= a.x_min_m or zone.x_min_m >= a.x_max_m or zone.y_max_m <= a.y_min_m or zone.y_min_m >= a.y_max_m:
            # nobody could scout it: a request for it would wait for ever
            raise UserInputError(f"{where}: zones[{k}] ({zone.name}): lies wholly outside the mission area "
                                 f"x {a.x_min_m:g}..{a.x_max_m:g}, y {a.y_min_m:g}..{a.y_max_m:g}")
        zones.add(zone.name)

    def person(table: str, k: int, human: str) -> None:
        if human not in people:
            known = ", ".join(sorted(people)) or "none"
            raise UserInputError(f"{where}: {table}[{k}]: unknown person {human!r} (people of this scenario: {known})")

    for k, walk in enumerate(scenario.walks):
        person("walks", k, walk.human)
        if not world.area.contains(walk.x_m, walk.y_m):
            raise UserInputError(f"{where}: walks[{k}]: ({walk.x_m:g}, {walk.y_m:g}) is outside the mission area")
        _check_before_end("walks", k, walk.at_s, scenario, where)
    for k, request in enumerate(scenario.requests):
        person("requests", k, request.human)
        reason = request_refusal(scenario, request.kind, request.victim, request.zone)
        if reason:
            raise UserInputError(f"{where}: requests[{k}] ({request.kind} for {request.human}): {reason}")
        _check_before_end("requests", k, request.at_s, scenario, where)
    for k, fault in enumerate(scenario.faults):
        if fault.robot not in robots:
            raise UserInputError(f"{where}: faults[{k}]: unknown robot {fault.robot!r} (robots of this team: "
                                 f"{', '.join(sorted(robots))})")
        given = [name for name in FAULT_FIELD_KIND if getattr(fault, name) is not None]
        for reason in filter(None, (option_refusal(name, fault.kind, FAULT_FIELD_KIND) for name in given)):
            raise UserInputError(f"{where}: faults[{k}] ({fault.kind} of {fault.robot}): {reason}")
        if fault.kind == "drain" and fault.energy_fraction is None:
            raise UserInputError(f"{where}: faults[{k}] ({fault.kind} of {fault.robot}): needs energy_fraction, "
                                 f"what is left of a full battery (0..1)")
        _check_before_end("faults", k, fault.at_s, scenario, where)
    for k, assertion in enumerate(scenario.assertions):
        if isinstance(assertion, Paused):
            if assertion.robot not in robots:
                raise UserInputError(f"{where}: assertions[{k}] (paused): unknown robot {assertion.robot!r}")
            if assertion.resumed_by_s < assertion.at_s:
                raise UserInputError(f"{where}: assertions[{k}] (paused): resumed_by_s ({assertion.resumed_by_s:g}) "
                                     f"is before at_s ({assertion.at_s:g})")
            _check_before_end("assertions", k, assertion.at_s, scenario, where)  # else it can only fail


def request_refusal(scenario: Scenario, kind: str, victim: int | None, zone: str) -> str:
    """Why a request cannot be served by this scenario's team ("" when it can): what a live request is told too."""
    robots = team_specs(scenario)
    if kind == "supplies" and not any(spec.resources > 0 for spec in robots):
        return "no robot of this team carries supplies (no supplier)"
    if kind == "carry":
        if not any(spec.capacity > 0 for spec in robots):
            return "no robot of this team can carry a victim"
        if victim is not None and not 0 <= victim < scenario.world.victims:
            return f"unknown victim {victim} (victims are 0..{scenario.world.victims - 1})"
    if kind == "scout":
        names = [z.name for z in scenario.zones]
        if zone not in names:
            return f"unknown zone {zone!r} (zones of this scenario: {', '.join(names) or 'none'})"
    return ""


def load_scenario(name_or_path: str | os.PathLike) -> Scenario:
    """A packaged scenario by name (``6C``, ``default``...) or a scenario file by path (a str or a Path)."""
    path = Path(name_or_path)
    name_or_path = str(name_or_path)
    if name_or_path.endswith(".toml") or path.is_file():
        if not path.is_file():
            what = "is not a file" if path.exists() else "not found"
            raise UserInputError(f"scenario file {name_or_path!r} {what}")
        return parse_scenario(read_user_text(path, "scenario"), str(path), base=path.parent)
    if name_or_path not in packaged_names("scenarios"):
        known = ", ".join(packaged_names("scenarios"))
        raise UserInputError(f"unknown scenario {name_or_path!r} (known: {known}, or a path to a .toml file)")
    text = (resources.files("hrt") / "data" / "scenarios" / f"{name_or_path}.toml").read_text()
    return parse_scenario(text, f"scenario {name_or_path}")
