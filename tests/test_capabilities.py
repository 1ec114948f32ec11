"""The capability vector and the paper's dominance relations (labels com, sen, vel, eng, res, cap)."""

import math

import pytest

from hrt.capabilities import (
    CAPABILITY_FIELDS,
    Capability,
    DominanceFactors,
    RobotKind,
    capability_from_table,
    check_dominance,
    parse_kind,
)
from hrt.errors import UserInputError

GOOD = {"speed_m_s": 1.0, "com_range_m": 100.0, "sensing_range_m": 20.0, "energy_j": 1e6, "resources": 2.0, "capacity": 8.0}


def robots(**overrides):
    """A carrier/supplier/observer trio that keeps every relation with factors 3 and 1.5; override 'kind.field'."""
    table = {
        RobotKind.CARRIER: dict(GOOD),
        RobotKind.SUPPLIER: {**GOOD, "speed_m_s": 1.2, "energy_j": 9e5, "resources": 8.0, "capacity": 2.0},
        RobotKind.OBSERVER: {"speed_m_s": 10.0, "com_range_m": 1000.0, "sensing_range_m": 200.0, "energy_j": 2e5, "resources": 1.0, "capacity": 1.0},
    }
    for key, value in overrides.items():
        kind, field = key.split("__")
        table[RobotKind(kind)][field] = value
    return {kind: Capability(**values) for kind, values in table.items()}


def test_a_full_table_builds_the_vector_in_si_units():
    cap = capability_from_table({**GOOD, "capacity": 8}, "robots.carrier")
    assert cap == Capability(1.0, 100.0, 20.0, 1e6, 2.0, 8.0)
    assert isinstance(cap.capacity, float)
    assert CAPABILITY_FIELDS == ("speed_m_s", "com_range_m", "sensing_range_m", "energy_j", "resources", "capacity")


@pytest.mark.parametrize("field", CAPABILITY_FIELDS)
def test_a_missing_field_is_named(field):
    table = {k: v for k, v in GOOD.items() if k != field}
    with pytest.raises(UserInputError, match=rf"^robots\.carrier\.{field}: missing field$"):
        capability_from_table(table, "robots.carrier")


@pytest.mark.parametrize("field", ["speed_m_s", "com_range_m", "sensing_range_m", "energy_j"])
@pytest.mark.parametrize("value", [0, -3.5])
def test_speed_ranges_and_energy_must_be_positive(field, value):
    with pytest.raises(UserInputError) as info:
        capability_from_table({**GOOD, field: value}, "robots.observer")
    assert str(info.value) == f"robots.observer.{field}: must be > 0, got {value:g}"


@pytest.mark.parametrize("field", ["resources", "capacity"])
def test_resources_and_capacity_may_be_zero_but_not_negative(field):
    assert getattr(capability_from_table({**GOOD, field: 0}, "r"), field) == 0.0
    with pytest.raises(UserInputError) as info:
        capability_from_table({**GOOD, field: -1}, "r")
    assert str(info.value) == f"r.{field}: must be >= 0, got -1"


@pytest.mark.parametrize("value, shown", [("fast", '"fast"'), (True, "true"), (False, "false"), ([1, True], "[1, true]"),
                                          ({"a": "b"}, '{a = "b"}'), (None, "None")])
def test_a_value_that_is_not_a_number_is_named_as_toml_spells_it(value, shown):
    with pytest.raises(UserInputError) as info:
        capability_from_table({**GOOD, "speed_m_s": value}, "r")
    assert str(info.value) == f"r.speed_m_s: expected a number, got {shown}"


@pytest.mark.parametrize("value", [math.inf, math.nan])
def test_a_non_finite_value_is_refused(value):
    with pytest.raises(UserInputError, match=r"^r\.energy_j: must be finite"):
        capability_from_table({**GOOD, "energy_j": value}, "r")


def test_an_absurdly_large_value_is_refused():
    with pytest.raises(UserInputError) as info:
        capability_from_table({**GOOD, "speed_m_s": 3e12}, "r")
    assert str(info.value) == "r.speed_m_s: must be at most 1e+12, got 3e+12"


def test_an_unknown_field_and_a_non_table_are_refused():
    with pytest.raises(UserInputError, match=r"^r: unknown field 'mass_kg'"):
        capability_from_table({**GOOD, "mass_kg": 3.0}, "r")
    with pytest.raises(UserInputError, match=r"^r: expected a table"):
        capability_from_table(5, "r")


def test_kinds_parse_by_name():
    assert parse_kind("observer", "robots.observer") is RobotKind.OBSERVER
    assert parse_kind("human", "robots.human") is RobotKind.HUMAN
    with pytest.raises(UserInputError, match=r"^robots\.tank: unknown robot kind 'tank' \(known: carrier, supplier, observer, human\)$"):
        parse_kind("tank", "robots.tank")


def test_a_trio_that_keeps_every_relation_has_no_violation():
    assert check_dominance(robots()) == []


@pytest.mark.parametrize(
    "case",
    [
        ({"observer__com_range_m": 250.0}, "com", "com_o >> com_s", "com_o >> com_c"),  # 250 < 3 * 100
        ({"supplier__com_range_m": 160.0}, "com", "com_s ~ com_c"),  # 160 / 100 > 1.5
        ({"observer__sensing_range_m": 59.0}, "sen", "sen_o >> sen_s", "sen_o >> sen_c"),
        ({"carrier__sensing_range_m": 12.0}, "sen", "sen_s ~ sen_c"),  # 20 / 12 > 1.5
        ({"observer__speed_m_s": 1.2}, "vel", "v_o > v_s"),  # equal is not greater
        ({"supplier__speed_m_s": 1.6}, "vel", "v_s ~ v_c"),
        ({"supplier__energy_j": 1e6}, "eng", "eng_c > eng_s"),  # equal is not greater
        ({"observer__energy_j": 3.1e5}, "eng", "eng_s >> eng_o"),  # 9e5 < 3 * 3.1e5
        ({"supplier__resources": 5.0}, "res", "res_s >> res_c"),
        ({"observer__resources": 2.0}, "res", "res_c > res_o"),
        ({"supplier__capacity": 3.0}, "cap", "cap_c >> cap_s"),
        ({"observer__capacity": 2.0}, "cap", "cap_s > cap_o"),
    ],
)
def test_each_broken_link_is_named(case):
    override, relation, *statements = case
    violations = check_dominance(robots(**override))
    assert [(v.relation, v.statement) for v in violations] == [(relation, s) for s in statements]
    assert str(violations[0]).startswith(f"dominance relation '{relation}' broken: {statements[0]} (")


def test_the_observer_must_dominate_the_carrier_too():
    # sen_o >> sen_s ~ sen_c: o = 3 s holds and s ~ c holds, but o < 3 c -- the paper's chain says o >> c.
    violations = check_dominance(robots(supplier__sensing_range_m=15.0, carrier__sensing_range_m=21.0, observer__sensing_range_m=46.0))
    assert [(v.relation, v.statement) for v in violations] == [("sen", "sen_o >> sen_c")]
    violations = check_dominance(robots(carrier__speed_m_s=1.3, supplier__speed_m_s=1.0, observer__speed_m_s=1.25))
    assert [(v.relation, v.statement) for v in violations] == [("vel", "v_o > v_c")]


def test_the_detail_gives_the_numbers_and_the_factor():
    [violation] = check_dominance(robots(observer__sensing_range_m=50.0))[:1]
    assert violation.detail == "50 vs 20; '>>' needs a factor of 3"
    [violation] = check_dominance(robots(supplier__com_range_m=160.0))
    assert violation.detail == "160 vs 100; '~' allows a factor of 1.5"


def test_factors_change_what_counts_as_dominance():
    trio = robots(observer__sensing_range_m=50.0)
    assert any(v.relation == "sen" for v in check_dominance(trio))
    assert check_dominance(trio, DominanceFactors(much_greater=2.0)) == []
    assert check_dominance(robots(supplier__com_range_m=160.0), DominanceFactors(approx=2.0)) == []


def test_only_links_between_present_kinds_are_checked_and_humans_are_ignored():
    trio = robots(observer__sensing_range_m=50.0)
    without_observer = {k: v for k, v in trio.items() if k is not RobotKind.OBSERVER}
    assert check_dominance(without_observer) == []
    human = Capability(1.5, 50.0, 30.0, 1e7, 5.0, 1.0)
    assert check_dominance({**robots(), RobotKind.HUMAN: human}) == []


def test_nothing_dominates_nothing():
    # res_s >> res_c and res_c > res_o need the left side to be strictly greater, even when both are zero.
    violations = check_dominance(robots(supplier__resources=0.0, carrier__resources=0.0, observer__resources=0.0))
    assert [(v.relation, v.statement) for v in violations] == [("res", "res_s >> res_c"), ("res", "res_c > res_o")]
