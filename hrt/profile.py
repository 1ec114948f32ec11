"""Theory profiles: the TOML file that holds everything Section IV of the paper needs.

A profile has the robots' capability vectors (``[robots.carrier]``, ``[robots.supplier]``,
``[robots.observer]``, optionally ``[robots.human]``), the factors that give the paper's ``>>`` and ``~`` a
meaning (``[dominance]``), the mission parameters (``[mission]``), the team counts (``[teams]``) and the
capability requirement TC of the composition problem (``[requirement]``, optional). The default profile ships
in the package (``hrt/data/profiles/default.toml``) and documents every field.

Every mistake in a profile raises :class:`hrt.errors.UserInputError` with one line naming the field and the
value. A profile that breaks the paper's dominance relations is loaded -- a researcher may study exactly that --
and the broken relations come back in :attr:`Profile.dominance_violations`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from hrt.capabilities import (
    CAPABILITY_FIELDS,
    MAX_MAGNITUDE,
    Capability,
    DominanceFactors,
    DominanceViolation,
    RobotKind,
    capability_from_table,
    check_dominance,
    parse_kind,
)
from hrt.errors import UserInputError, as_toml, read_user_text
from hrt.theory import MAX_TEAM_SIZE, Endurance, Mission, expected_round_time

PAPER_KINDS = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)

# The paper's four heterogeneous combinations and the kinds each one is made of.
COMBINATIONS: dict[str, tuple[RobotKind, ...]] = {
    "e1": (RobotKind.CARRIER, RobotKind.SUPPLIER),
    "e2": (RobotKind.CARRIER, RobotKind.OBSERVER),
    "e3": (RobotKind.SUPPLIER, RobotKind.OBSERVER),
    "e4": (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER),
}

# mission field -> (must be > 0 rather than >= 0, whole number)
MISSION_FIELDS: dict[str, tuple[bool, bool]] = {
    "l_m": (True, False),
    "n_obstacles": (False, True),
    "c_m": (False, False),
    "t_c_s": (False, False),
    "e_c_j": (False, False),
    "e_t_j": (False, False),
    "t_n_s": (True, False),
    "e_r_j": (False, False),
}
OPTIONAL_MISSION_FIELDS = {"e_r_j": 1.0}

DEFAULT_PROFILE = "default.toml"


@dataclass(frozen=True, slots=True)
class Profile:
    source: str  # the file it came from, or "default" for the packaged one
    robots: dict[RobotKind, Capability]
    dominance: DominanceFactors
    mission: Mission
    m: int  # homogeneous groups have 3m robots; every team of the comparison has 3m
    teams: dict[str, dict[RobotKind, int]]  # e1..e4 -> counts of each kind in it
    requirement: dict[str, float] = field(default_factory=dict)  # TC, by capability field
    dominance_violations: tuple[DominanceViolation, ...] = ()
    requirement_per_round: dict[str, float] = field(default_factory=dict)  # TC of one round, by capability field
    endurance: dict[RobotKind, Endurance] = field(default_factory=dict)  # empty: batteries do not count

    @property
    def team_size(self) -> int:
        return 3 * self.m


def _number(value: Any, where: str, *, positive: bool = False, whole: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserInputError(f"{where}: expected a number, got {as_toml(value)}")
    if not math.isfinite(value):
        raise UserInputError(f"{where}: must be finite, got {value}")
    if abs(value) > MAX_MAGNITUDE:
        raise UserInputError(f"{where}: must be at most {MAX_MAGNITUDE:g}, got {value:g}")
    if whole and not (isinstance(value, int) or float(value).is_integer()):
        raise UserInputError(f"{where}: expected a whole number, got {as_toml(value)}")
    if positive and value <= 0:
        raise UserInputError(f"{where}: must be > 0, got {value:g}")
    if value < 0:
        raise UserInputError(f"{where}: must be >= 0, got {value:g}")
    return float(value)


def _table(data: Mapping[str, Any], key: str, where: str, *, required: bool = True) -> Mapping[str, Any]:
    name = f"{where}.{key}" if where else key
    if key not in data:
        if required:
            raise UserInputError(f"{name}: missing field")
        return {}
    value = data[key]
    if not isinstance(value, Mapping):
        raise UserInputError(f"{name}: expected a table, got {as_toml(value)}")
    return value


def _check_known(table: Mapping[str, Any], known: set[str] | tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(known))
    if unknown:
        name = f"{where}.{unknown[0]}" if where else unknown[0]
        raise UserInputError(f"{name}: unknown field (expected one of {', '.join(sorted(known))})")


def _robots(data: Mapping[str, Any]) -> dict[RobotKind, Capability]:
    table = _table(data, "robots", "")
    robots: dict[RobotKind, Capability] = {}
    for name, entry in table.items():
        kind = parse_kind(name, f"robots.{name}")
        robots[kind] = capability_from_table(entry, f"robots.{name}")
    for kind in PAPER_KINDS:
        if kind not in robots:
            raise UserInputError(f"robots.{kind.value}: missing field")
    return robots


def _dominance(data: Mapping[str, Any]) -> DominanceFactors:
    table = _table(data, "dominance", "", required=False)
    _check_known(table, ("much_greater", "approx"), "dominance")
    defaults = DominanceFactors()
    values = {}
    for name in ("much_greater", "approx"):
        value = table.get(name, getattr(defaults, name))
        values[name] = _number(value, f"dominance.{name}", positive=True)
        if values[name] < 1:
            raise UserInputError(f"dominance.{name}: must be >= 1, got {values[name]:g}")
    return DominanceFactors(**values)


def _mission(data: Mapping[str, Any]) -> Mission:
    table = _table(data, "mission", "")
    _check_known(table, tuple(MISSION_FIELDS), "mission")
    values: dict[str, Any] = {}
    for name, (positive, whole) in MISSION_FIELDS.items():
        if name not in table:
            if name in OPTIONAL_MISSION_FIELDS:
                values[name] = OPTIONAL_MISSION_FIELDS[name]
                continue
            raise UserInputError(f"mission.{name}: missing field")
        number = _number(table[name], f"mission.{name}", positive=positive, whole=whole)
        values[name] = int(number) if whole else number
    return Mission(**values)


def _teams(data: Mapping[str, Any]) -> tuple[int, dict[str, dict[RobotKind, int]]]:
    table = _table(data, "teams", "")
    _check_known(table, ("m", *COMBINATIONS), "teams")
    if "m" not in table:
        raise UserInputError("teams.m: missing field")
    m = int(_number(table["m"], "teams.m", whole=True))
    if m < 1:
        raise UserInputError(f"teams.m: a team with no robots (3m = {3 * m}); m must be >= 1")
    if 3 * m > MAX_TEAM_SIZE:
        raise UserInputError(f"teams.m: must be at most {MAX_TEAM_SIZE // 3} (3m robots, every composition of them "
                             f"is searched), got {m}")
    teams: dict[str, dict[RobotKind, int]] = {}
    for label, kinds in COMBINATIONS.items():
        entry = _table(table, label, "teams")
        where = f"teams.{label}"
        _check_known(entry, tuple(kind.value for kind in kinds), where)
        counts: dict[RobotKind, int] = {}
        for kind in kinds:
            if kind.value not in entry:
                raise UserInputError(f"{where}.{kind.value}: missing field")
            counts[kind] = int(_number(entry[kind.value], f"{where}.{kind.value}", whole=True))
        total = sum(counts.values())
        if total == 0:
            raise UserInputError(f"{where}: a team with no robots")
        for kind, count in counts.items():
            if count == 0:
                raise UserInputError(f"{where}.{kind.value}: the paper's combination {label} needs at least one {kind.value}, got 0")
        if total != 3 * m:
            raise UserInputError(f"{where}: {total} robots, but every team of the comparison has 3m = {3 * m}")
        teams[label] = counts
    return m, teams


def _requirement(data: Mapping[str, Any], key: str = "requirement") -> dict[str, float]:
    table = _table(data, key, "", required=False)
    _check_known(table, CAPABILITY_FIELDS, key)
    return {name: _number(value, f"{key}.{name}") for name, value in table.items()}


def _endurance(data: Mapping[str, Any]) -> dict[RobotKind, Endurance]:
    """``[endurance.<kind>]``: optional, but when given, for every paper kind (a team of any mix may be searched).
    An ``[endurance]`` table given empty is refused like a partial one: it would silently mean "no batteries"."""
    table = _table(data, "endurance", "", required=False)
    if not table:
        if "endurance" in data:
            kinds = ", ".join(f"[endurance.{kind.value}]" for kind in PAPER_KINDS)
            raise UserInputError(f"endurance: empty table (give every kind's endurance, {kinds}, or leave "
                                 f"[endurance] out for no batteries)")
        return {}
    out: dict[RobotKind, Endurance] = {}
    for name, entry in table.items():
        kind = parse_kind(name, f"endurance.{name}")
        entry = _table(table, name, "endurance")
        _check_known(entry, ("energy_per_m_j", "recharge_time_s"), f"endurance.{name}")
        for key in ("energy_per_m_j", "recharge_time_s"):
            if key not in entry:
                raise UserInputError(f"endurance.{name}.{key}: missing field")
        out[kind] = Endurance(_number(entry["energy_per_m_j"], f"endurance.{name}.energy_per_m_j"),
                              _number(entry["recharge_time_s"], f"endurance.{name}.recharge_time_s"))
    for kind in PAPER_KINDS:
        if kind not in out:
            raise UserInputError(f"endurance.{kind.value}: missing field (give every kind's endurance, or none)")
    return out


def profile_from_dict(data: Mapping[str, Any], source: str) -> Profile:
    """Build a Profile from parsed TOML; the first mistake raises UserInputError naming the field."""
    _check_known(data, ("robots", "dominance", "mission", "teams", "requirement", "requirement_per_round", "endurance"), "")
    robots = _robots(data)
    dominance = _dominance(data)
    mission = _mission(data)
    m, teams = _teams(data)
    requirement = _requirement(data)
    per_round = _requirement(data, "requirement_per_round")
    endurance = _endurance(data)
    for kind, capability in robots.items():
        # A lone robot has the longest rounds of any team (least sensing, its own speed): keep them finite.
        round_s = expected_round_time(mission, capability.speed_m_s, capability.sensing_range_m)
        if not round_s <= MAX_MAGNITUDE:
            raise UserInputError(
                f"robots.{kind.value}: one round trip would take E[T] = 2l/v + 2 t_c c n / sen = {round_s:.3g} s, "
                f"more than {MAX_MAGNITUDE:g} s (speed_m_s = {capability.speed_m_s:g}, sensing_range_m = "
                f"{capability.sensing_range_m:g})"
            )
    violations = tuple(check_dominance(robots, dominance))
    return Profile(source, robots, dominance, mission, m, teams, requirement, violations, per_round, endurance)


def parse_profile(text: str, source: str) -> Profile:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserInputError(f"{source}: not valid TOML: {' '.join(str(exc).split())}") from None
    try:
        return profile_from_dict(data, source)
    except UserInputError as exc:
        raise UserInputError(f"{source}: {exc}") from None


def load_profile(path: str | Path | None = None) -> Profile:
    """Load a profile from ``path``, or the packaged default when ``path`` is None."""
    if path is None:
        text = (resources.files("hrt") / "data" / "profiles" / DEFAULT_PROFILE).read_text(encoding="utf-8")
        return parse_profile(text, "default")
    return parse_profile(read_user_text(path, "profile"), str(path))
