"""Robot kinds and the paper's capability vector (Eqs. 1-3), with its dominance relations.

Each kind of agent has a capability vector C(v, com, sen, eng, res, cap) -- here in SI units and with names
that say so. The paper assumes each kind dominates in its own speciality (its "Robot Safety Needs",
"Basic Needs" and "Capabilities" relations, LaTeX labels ``com``, ``sen``, ``vel``, ``eng``, ``res``,
``cap``)::

    com_o >> com_s ~ com_c        sen_o >> sen_s ~ sen_c        v_o > v_s ~ v_c
    eng_c > eng_s >> eng_o        res_s >> res_c > res_o        cap_c >> cap_s > cap_o

The paper does not quantify ``>>`` and ``~``. We read ``a >> b`` as ``a >= much_greater * b`` and ``a ~ b`` as
``max(a, b) <= approx * min(a, b)``, with both factors set per profile (defaults 3 and 1.5). A profile that
breaks a relation is not refused -- a researcher may want to study exactly that -- but
:func:`check_dominance` names every broken relation so the break is never silent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any, Mapping

from hrt.errors import UserInputError, as_toml


class RobotKind(StrEnum):
    CARRIER = "carrier"
    SUPPLIER = "supplier"
    OBSERVER = "observer"
    HUMAN = "human"  # a human responder: a team member with a capability vector and needs of its own


# The short subscripts the paper uses (c, s, o); "h" is ours for humans.
KIND_SUBSCRIPT = {
    RobotKind.CARRIER: "c",
    RobotKind.SUPPLIER: "s",
    RobotKind.OBSERVER: "o",
    RobotKind.HUMAN: "h",
}


@dataclass(frozen=True, slots=True)
class Capability:
    """The capability vector C(v, com, sen, eng, res, cap) of one agent kind."""

    speed_m_s: float  # v: maximum speed
    com_range_m: float  # com: communication range
    sensing_range_m: float  # sen: sensing range
    energy_j: float  # eng: energy store when full
    resources: float  # res: units of rescue resource it can provide per round
    capacity: float  # cap: victims it can carry per round

    # Fields that must be strictly positive; resources and capacity may be zero (an observer may carry none).
    POSITIVE = ("speed_m_s", "com_range_m", "sensing_range_m", "energy_j")


CAPABILITY_FIELDS = tuple(f.name for f in fields(Capability))

# The largest magnitude any profile number may have: far beyond any robot (1e12 J is 280 MWh), and small enough
# that products of a few of them stay finite.
MAX_MAGNITUDE = 1e12

# The paper's symbol for each field, used in messages.
PAPER_SYMBOL = {
    "speed_m_s": "v",
    "com_range_m": "com",
    "sensing_range_m": "sen",
    "energy_j": "eng",
    "resources": "res",
    "capacity": "cap",
}


def capability_from_table(table: Mapping[str, Any], where: str) -> Capability:
    """Build a Capability from a TOML table; ``where`` names the table in error messages.

    Raises :class:`UserInputError` for a missing or unknown field, a non-number, a non-finite value, a
    speed/range/energy that is not > 0, or a negative resource or capacity.
    """
    if not isinstance(table, Mapping):
        raise UserInputError(f"{where}: expected a table of {', '.join(CAPABILITY_FIELDS)}")
    unknown = sorted(set(table) - set(CAPABILITY_FIELDS))
    if unknown:
        raise UserInputError(f"{where}: unknown field {unknown[0]!r} (expected {', '.join(CAPABILITY_FIELDS)})")
    values: dict[str, float] = {}
    for name in CAPABILITY_FIELDS:
        if name not in table:
            raise UserInputError(f"{where}.{name}: missing field")
        value = table[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserInputError(f"{where}.{name}: expected a number, got {as_toml(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise UserInputError(f"{where}.{name}: must be finite, got {value}")
        if abs(value) > MAX_MAGNITUDE:
            raise UserInputError(f"{where}.{name}: must be at most {MAX_MAGNITUDE:g}, got {value:g}")
        if name in Capability.POSITIVE and value <= 0:
            raise UserInputError(f"{where}.{name}: must be > 0, got {value:g}")
        if value < 0:
            raise UserInputError(f"{where}.{name}: must be >= 0, got {value:g}")
        values[name] = value
    return Capability(**values)


def parse_kind(name: str, where: str) -> RobotKind:
    try:
        return RobotKind(name)
    except ValueError:
        known = ", ".join(k.value for k in RobotKind)
        raise UserInputError(f"{where}: unknown robot kind {name!r} (known: {known})") from None


@dataclass(frozen=True, slots=True)
class DominanceFactors:
    much_greater: float = 3.0  # a >> b  <=>  a >= much_greater * b
    approx: float = 1.5  # a ~ b   <=>  max(a, b) <= approx * min(a, b)


@dataclass(frozen=True, slots=True)
class DominanceViolation:
    relation: str  # the paper's label: com, sen, vel, eng, res, cap
    statement: str  # the part that fails, e.g. "sen_o >> sen_s"
    detail: str  # the numbers

    def __str__(self) -> str:
        return f"dominance relation '{self.relation}' broken: {self.statement} ({self.detail})"


# (relation label, field, chain) -- a chain reads left to right: kind, operator, kind, operator, kind.
DOMINANCE_RELATIONS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("com", "com_range_m", ("observer", ">>", "supplier", "~", "carrier")),
    ("sen", "sensing_range_m", ("observer", ">>", "supplier", "~", "carrier")),
    ("vel", "speed_m_s", ("observer", ">", "supplier", "~", "carrier")),
    ("eng", "energy_j", ("carrier", ">", "supplier", ">>", "observer")),
    ("res", "resources", ("supplier", ">>", "carrier", ">", "observer")),
    ("cap", "capacity", ("carrier", ">>", "supplier", ">", "observer")),
)


def _links(chain: tuple[str, ...]) -> list[tuple[str, str, str]]:
    """The pairwise statements a chain makes.

    Adjacent kinds are compared with the operator between them. ``a >> b ~ c`` also says ``a >> c`` (the
    observer out-senses the carrier as well as the supplier), which does not follow from the two adjacent
    links because ``~`` allows a factor; ``a > b >> c`` and ``a >> b > c`` imply their outer link already.
    """
    links = [(chain[i], chain[i + 1], chain[i + 2]) for i in range(0, len(chain) - 2, 2)]
    if len(chain) == 5 and chain[3] == "~":
        links.append((chain[0], chain[1], chain[4]))
    return links


def _holds(op: str, a: float, b: float, factors: DominanceFactors) -> bool:
    if op == ">":
        return a > b
    if op == ">>":
        return a >= factors.much_greater * b and a > b
    if op == "~":
        lo, hi = min(a, b), max(a, b)
        return hi <= factors.approx * lo if lo > 0 else hi == lo
    raise ValueError(f"unknown relation operator {op!r}")


def check_dominance(
    robots: Mapping[RobotKind, Capability], factors: DominanceFactors = DominanceFactors()
) -> list[DominanceViolation]:
    """Every link of the paper's dominance relations that ``robots`` breaks.

    A link is checked only when both of its kinds are in ``robots``; human responders are not part of the
    paper's relations and are ignored.
    """
    violations: list[DominanceViolation] = []
    for label, field_name, chain in DOMINANCE_RELATIONS:
        symbol = PAPER_SYMBOL[field_name]
        for left_name, op, right_name in _links(chain):
            left, right = RobotKind(left_name), RobotKind(right_name)
            if left not in robots or right not in robots:
                continue
            a, b = getattr(robots[left], field_name), getattr(robots[right], field_name)
            if not _holds(op, a, b, factors):
                statement = f"{symbol}_{KIND_SUBSCRIPT[left]} {op} {symbol}_{KIND_SUBSCRIPT[right]}"
                detail = f"{a:g} vs {b:g}"
                if op == ">>":
                    detail += f"; '>>' needs a factor of {factors.much_greater:g}"
                elif op == "~":
                    detail += f"; '~' allows a factor of {factors.approx:g}"
                violations.append(DominanceViolation(label, statement, detail))
    return violations
