"""Theory profiles: the packaged default, and one clear refusal for each kind of bad input."""

import copy
import tomllib
from importlib import resources

import pytest

from hrt.capabilities import RobotKind
from hrt.errors import UserInputError
from hrt.profile import load_profile, parse_profile, profile_from_dict

DEFAULT_TEXT = (resources.files("hrt") / "data" / "profiles" / "default.toml").read_text(encoding="utf-8")
DEFAULT = tomllib.loads(DEFAULT_TEXT)


def variant(**changes):
    """The default profile's data with dotted paths set (value None deletes the key)."""
    data = copy.deepcopy(DEFAULT)
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        table = data
        for key in parents:
            table = table[key]
        if value is None:
            del table[last]
        else:
            table[last] = value
    return data


def refused(data) -> str:
    with pytest.raises(UserInputError) as info:
        profile_from_dict(data, "test.toml")
    message = str(info.value)
    assert "\n" not in message
    return message


def test_the_default_profile_loads_and_keeps_the_paper_dominance_relations():
    profile = load_profile()
    assert profile.source == "default"
    assert profile.dominance_violations == ()
    assert set(profile.robots) >= {RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER}
    assert profile.team_size == 3 * DEFAULT["teams"]["m"]
    assert profile.mission.l_m == DEFAULT["mission"]["l_m"]
    assert profile.mission.n_obstacles == DEFAULT["mission"]["n_obstacles"]
    assert profile.robots[RobotKind.OBSERVER].sensing_range_m == DEFAULT["robots"]["observer"]["sensing_range_m"]
    assert profile.teams["e4"] == {RobotKind.CARRIER: 2, RobotKind.SUPPLIER: 2, RobotKind.OBSERVER: 2}
    assert profile.requirement == {"capacity": 200.0, "resources": 200.0}


def test_the_default_profile_makes_the_papers_choice_of_limiting_factor_the_minimum():
    # res_cso writes 3m res_c, 3m cap_s, 3m cap_o: with the default numbers those are min(cap, res) per kind.
    robots = load_profile().robots
    assert robots[RobotKind.CARRIER].resources <= robots[RobotKind.CARRIER].capacity
    assert robots[RobotKind.SUPPLIER].capacity <= robots[RobotKind.SUPPLIER].resources
    assert robots[RobotKind.OBSERVER].capacity <= robots[RobotKind.OBSERVER].resources


def test_a_profile_file_loads_from_a_path(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(DEFAULT_TEXT.replace("t_n_s = 3600.0", "t_n_s = 120.0"), encoding="utf-8")
    profile = load_profile(path)
    assert profile.mission.t_n_s == 120.0
    assert profile.source == str(path)


def test_a_human_responder_may_be_listed_and_is_outside_the_dominance_relations():
    human = {"speed_m_s": 1.4, "com_range_m": 50.0, "sensing_range_m": 30.0, "energy_j": 8e6, "resources": 3.0, "capacity": 1.0}
    profile = profile_from_dict(variant(robots__human=human), "test.toml")
    assert profile.robots[RobotKind.HUMAN].speed_m_s == 1.4
    assert profile.dominance_violations == ()


def test_optional_parts_take_their_defaults():
    data = variant(mission__e_r_j=None, requirement=None, dominance=None)
    profile = profile_from_dict(data, "test.toml")
    assert profile.mission.e_r_j == 1.0  # the paper's one point of energy per rescue
    assert profile.requirement == {}
    assert (profile.dominance.much_greater, profile.dominance.approx) == (3.0, 1.5)


@pytest.mark.parametrize(
    "path, field",
    [
        ("mission__l_m", "mission.l_m"),
        ("mission__t_n_s", "mission.t_n_s"),
        ("mission__n_obstacles", "mission.n_obstacles"),
        ("robots__carrier__speed_m_s", "robots.carrier.speed_m_s"),
        ("robots__observer", "robots.observer"),
        ("teams__m", "teams.m"),
        ("teams__e3", "teams.e3"),
        ("teams__e4__observer", "teams.e4.observer"),
        ("mission", "mission"),
        ("teams", "teams"),
    ],
)
def test_a_missing_field_is_named(path, field):
    assert refused(variant(**{path: None})) == f"{field}: missing field"


@pytest.mark.parametrize("value", [0, 0.0, -1.5])
@pytest.mark.parametrize(
    "path, field",
    [
        ("robots__carrier__speed_m_s", "robots.carrier.speed_m_s"),
        ("robots__supplier__sensing_range_m", "robots.supplier.sensing_range_m"),
        ("robots__observer__speed_m_s", "robots.observer.speed_m_s"),
        ("mission__t_n_s", "mission.t_n_s"),
        ("mission__l_m", "mission.l_m"),
    ],
)
def test_a_zero_or_negative_speed_sensing_range_or_horizon_is_refused(path, field, value):
    message = refused(variant(**{path: value}))
    assert message == f"{field}: must be > 0, got {value:g}"


@pytest.mark.parametrize("path, field", [("mission__t_c_s", "mission.t_c_s"), ("mission__e_c_j", "mission.e_c_j"), ("mission__c_m", "mission.c_m")])
def test_a_negative_cost_is_refused(path, field):
    assert refused(variant(**{path: -2})) == f"{field}: must be >= 0, got -2"


@pytest.mark.parametrize("path, field", [("mission__e_t_j", "mission.e_t_j"), ("requirement__capacity", "requirement.capacity"),
                                         ("robots__observer__energy_j", "robots.observer.energy_j")])
def test_an_absurdly_large_number_is_refused(path, field):
    assert refused(variant(**{path: 2e12})) == f"{field}: must be at most 1e+12, got 2e+12"


def test_a_round_trip_that_would_never_end_is_refused():
    # 2 l / v = 2 * 200 / 1e-10 = 4e12 s: beyond any mission, and it would make the closed forms 0/0
    message = refused(variant(robots__supplier__speed_m_s=1e-10))
    assert message.startswith("robots.supplier: one round trip would take E[T] = 2l/v + 2 t_c c n / sen = 4e+12 s")
    assert "speed_m_s = 1e-10" in message
    # and so would a sensing range so short that every leg meets 1e13 obstacles
    message = refused(variant(robots__carrier__sensing_range_m=1e-11))
    assert message.startswith("robots.carrier: one round trip") and "sensing_range_m = 1e-11" in message


def test_a_team_with_no_robots_is_refused():
    message = refused(variant(teams__e2={"carrier": 0, "observer": 0}))
    assert message == "teams.e2: a team with no robots"


def test_m_of_zero_is_a_team_with_no_robots():
    message = refused(variant(teams__m=0))
    assert message.startswith("teams.m: a team with no robots") and "3m = 0" in message


def test_a_combination_without_one_of_its_kinds_is_refused():
    message = refused(variant(teams__e1={"carrier": 6, "supplier": 0}))
    assert message.startswith("teams.e1.supplier:") and "got 0" in message


def test_a_team_of_the_wrong_size_is_refused():
    message = refused(variant(teams__e4={"carrier": 2, "supplier": 2, "observer": 1}))
    assert message == "teams.e4: 5 robots, but every team of the comparison has 3m = 6"


def test_a_kind_that_does_not_belong_to_a_combination_is_refused():
    message = refused(variant(teams__e1={"carrier": 3, "supplier": 2, "observer": 1}))
    assert message.startswith("teams.e1.observer: unknown field")


@pytest.mark.parametrize(
    "path, value, expected",
    [
        ("mission__n_obstacles", 2.5, "mission.n_obstacles: expected a whole number, got 2.5"),
        ("teams__m", "two", "teams.m: expected a number, got \"two\""),
        ("mission__t_n_s", True, "mission.t_n_s: expected a number, got true"),
        ("mission__t_n_s", float("inf"), "mission.t_n_s: must be finite, got inf"),
        ("robots__carrier__capacity", "lots", "robots.carrier.capacity: expected a number, got \"lots\""),
        ("mission", 3, "mission: expected a table, got 3"),
        ("dominance__approx", 0.5, "dominance.approx: must be >= 1, got 0.5"),
        ("requirement__capacity", -1, "requirement.capacity: must be >= 0, got -1"),
    ],
)
def test_a_wrong_value_is_named(path, value, expected):
    assert refused(variant(**{path: value})) == expected


@pytest.mark.parametrize(
    "path, expected_start",
    [
        ("mission__speed", "mission.speed: unknown field"),
        ("requirement__victims", "requirement.victims: unknown field"),
        ("robots__carrier__colour", "robots.carrier: unknown field 'colour'"),
        ("robots__tank", "robots.tank: unknown robot kind 'tank'"),
        ("extras", "extras: unknown field"),
    ],
)
def test_an_unknown_field_is_named(path, expected_start):
    value = {"speed_m_s": 1.0} if path == "robots__tank" else 1
    assert refused(variant(**{path: value})).startswith(expected_start)


def test_a_file_mistake_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text(DEFAULT_TEXT.replace("speed_m_s = 1.0 ", "speed_m_s = 0.0 "), encoding="utf-8")
    with pytest.raises(UserInputError) as info:
        load_profile(path)
    assert str(info.value) == f"{path}: robots.carrier.speed_m_s: must be > 0, got 0"


def test_malformed_toml_is_refused_on_one_line():
    with pytest.raises(UserInputError) as info:
        parse_profile("[mission\nl_m = 1\n", "bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: not valid TOML:") and "line 1" in message and "\n" not in message


def test_an_unreadable_file_is_refused(tmp_path):
    with pytest.raises(UserInputError) as info:
        load_profile(tmp_path / "missing.toml")
    assert str(info.value) == f"{tmp_path / 'missing.toml'}: cannot read profile: No such file or directory"
    with pytest.raises(UserInputError, match="cannot read profile"):
        load_profile(tmp_path)  # a directory
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"speed = 1\n\xff\xfe\x00garbage")
    with pytest.raises(UserInputError) as info:
        load_profile(binary)
    assert str(info.value) == f"{binary}: cannot read profile: not UTF-8 text (byte 0xff at offset 10); TOML files are UTF-8"


def test_a_profile_that_breaks_dominance_loads_and_names_the_relation():
    # sen_o >> sen_s needs a factor 3: an observer that senses only twice as far breaks it
    data = variant(robots__observer__sensing_range_m=40.0)
    profile = profile_from_dict(data, "test.toml")
    relations = {(v.relation, v.statement) for v in profile.dominance_violations}
    assert ("sen", "sen_o >> sen_s") in relations
    assert ("sen", "sen_o >> sen_c") in relations
    assert all(v.relation == "sen" for v in profile.dominance_violations)


def test_dominance_factors_come_from_the_profile():
    # With '>>' meaning only a factor 1.5, the same observer satisfies the relation.
    data = variant(robots__observer__sensing_range_m=40.0, dominance__much_greater=1.5)
    assert profile_from_dict(data, "test.toml").dominance_violations == ()


def test_an_empty_endurance_table_is_refused_like_a_partial_one_and_no_table_means_no_batteries():
    assert DEFAULT["endurance"]  # the default counts batteries
    message = refused(variant(endurance={}))
    assert message.startswith("endurance: empty table") and "[endurance.carrier]" in message
    assert refused(variant(endurance__carrier=None)).startswith("endurance.carrier: missing field")
    assert profile_from_dict(variant(endurance=None), "test.toml").endurance == {}
