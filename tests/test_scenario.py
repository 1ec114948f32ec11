"""Scenario files: packaged names, paths, inline tables, and the richer default scenario end to end."""

from importlib import resources

import numpy as np
import pytest

from hrt.capabilities import RobotKind
from hrt.errors import UserInputError
from hrt.runner import Trial
from hrt.scenario import load_scenario, packaged_names, parse_scenario, rescue_note
from hrt.world import VictimStatus


def test_the_packaged_scenarios_are_the_papers_four_and_the_default():
    assert set(packaged_names("scenarios")) >= {"6C", "6O", "3C3O-NC", "3C3O-C", "default"}
    for name in packaged_names("scenarios"):
        assert load_scenario(name).name == name


def test_a_scenario_file_may_name_a_map_next_to_it(tmp_path):
    paper_map = (resources.files("hrt") / "data" / "maps" / "paper.toml").read_text()
    (tmp_path / "mine.toml").write_text(paper_map.replace("victims = 130", "victims = 7"))
    (tmp_path / "s.toml").write_text('name = "s"\nmap = "mine.toml"\n[team]\nobserver = 2\n')
    scenario = load_scenario(str(tmp_path / "s.toml"))
    assert scenario.world.victims == 7 and scenario.map_name == "mine"
    assert load_scenario(tmp_path / "s.toml") == scenario  # a Path as well as a str


def test_a_victim_site_outside_the_rescue_area_is_named(tmp_path):
    paper_map = (resources.files("hrt") / "data" / "maps" / "paper.toml").read_text()
    first_site = paper_map.split("victim_sites = [", 1)[1].split("]", 1)[0].split("[", 1)[1]
    (tmp_path / "far.toml").write_text(paper_map.replace(first_site, "500.0, 500.0", 1))
    (tmp_path / "s.toml").write_text('name = "s"\nmap = "far.toml"\n[team]\nobserver = 2\n')
    with pytest.raises(UserInputError, match=r"victim_sites\[0\]: \(500, 500\) is outside the rescue area \(x -25"):
        load_scenario(str(tmp_path / "s.toml"))


def test_a_shelter_or_charger_outside_the_area_and_a_typos_worth_of_victims_are_refused_by_name():
    base = 'name = "x"\n[team]\ncarrier = 1\n[map]\nbase = "paper"\n'
    with pytest.raises(UserInputError, match=r"world.shelter: \(1000, 0\) is outside the area \(x -40..40"):
        parse_scenario(base + "[map.world.shelter]\nx_m = 1000.0\n", "x.toml")
    with pytest.raises(UserInputError, match=r"world.charger: \(0, -500\) is outside the area"):
        parse_scenario(base + "[map.world.charger]\ny_m = -500.0\n", "x.toml")
    with pytest.raises(UserInputError, match=r"<= 1000000 - at `\$.world.victims`"):
        parse_scenario(base + "[map.world]\nvictims = 100000000\n", "x.toml")
    assert parse_scenario(base + "[map.world]\nvictims = 1000000\n", "x.toml").world.victims == 1_000_000


@pytest.mark.parametrize("extra, message", [
    # a count of robots far past any map: refused before anything is made per robot
    ("[team]\ncarrier = 1000000000000\n", r"team: 1000000000000 robots, more than 100,000"),
    # lanes two sensing ranges apart over 50 m: 2.5e10 of them
    ('[robots]\nbase = "paper"\n[robots.carrier]\nsensing_range_m = 1e-9\n',
     r"robots.carrier.sensing_range_m = 1e-09 m: its search lanes .* would number 2.5e\+10, more than 10,000: give "
     r"it at least 0.0025 m"),
    # the berths of a shelter in a corner of the area (a row of 10 berths 2 m apart, centred on it), or laid far
    # apart, put robots off the map
    ("[map.world.shelter]\nx_m = -40.0\ny_m = -10.0\n",
     r"the shelter's berths for a team of 3 reach outside the area: 3 of them, such as \(-49, -10\)"),
    ("[map.world.shelter]\nberth_spacing_m = 1e5\nradius_m = 1e6\n", r"the shelter's berths for a team of 3 reach "
     r"outside the area: 3 of them, such as \(-450000, 0\)"),
    ("[map.world.area]\ny_max_m = 20.0\n", r"world.rescue_area \(x -25..25, y 30..70\) is not inside the area"),
    # times the runner would round to physics steps without a word
    ("[map.simulation]\nduration_s = 1.0\nphysics_dt_s = 5.0\n",
     r"simulation: duration_s = 1 s is not a whole number of physics steps of 5 s \(physics_dt_s\): 5 s"),
    ("[map.simulation]\nduration_s = 10.3\nphysics_dt_s = 0.25\n", r"duration_s = 10.3 s .* 10.25 s or 10.5 s"),
    ("[map.simulation]\ndecision_dt_s = 0.5\nphysics_dt_s = 0.3\n", r"decision_dt_s = 0.5 s .* 0.3 s or 0.6 s"),
    # an assertion at a time the mission never reaches can only fail
    ('[[commands]]\nat_s = 10.0\nverb = "pause"\ntarget = "c000"\n[[assertions]]\nkind = "paused"\n'
     'robot = "c000"\nat_s = 500.0\nresumed_by_s = 600.0\n',
     r"assertions\[0\]: at_s = 500 s is not before the end of the mission \(it lasts 300 s"),
])
def test_a_scenario_the_runner_could_only_misread_is_refused_by_name(extra, message):
    base = 'name = "x"\n[map]\nbase = "paper"\n'
    team = "" if extra.startswith("[team]") else "[team]\ncarrier = 3\n"
    with pytest.raises(UserInputError, match=message):
        parse_scenario(base + team + extra, "x.toml")


def test_lockstep_is_refused_a_scripted_mission_it_would_not_run_whole():
    from hrt.scenario import lockstep_refusal

    assert lockstep_refusal(load_scenario("default")) == "" and lockstep_refusal(load_scenario("6O")) == ""
    medic = load_scenario("examples/missions/medic.toml")
    assert lockstep_refusal(medic).startswith("--lockstep steps a scenario's robots only, and medic has people")
    checked = parse_scenario('name = "x"\n[team]\ncarrier = 2\n[[assertions]]\nkind = "rescued_at_least"\n'
                             'count = 1\n', "x.toml")
    assert "x has assertions" in lockstep_refusal(checked)


def test_berths_closer_than_the_safety_distance_are_refused_by_name():
    base = 'name = "x"\n[team]\ncarrier = 2\n[map]\nbase = "paper"\n'
    with pytest.raises(UserInputError, match=r"shelter's berths are 2 m apart, closer than the safety distance \(2.5 m\)"):
        parse_scenario(base + "[map.simulation]\nsafety_distance_m = 2.5\n", "x.toml")
    spaced = base + "[map.simulation]\nsafety_distance_m = 2.5\n[map.world.shelter]\nberth_spacing_m = 2.5\n"
    with pytest.raises(UserInputError, match=r"charger's berths are 2 m apart"):
        parse_scenario(spaced, "x.toml")
    alone = 'name = "x"\n[team]\ncarrier = 1\n[map]\nbase = "paper"\n[map.simulation]\nsafety_distance_m = 3.0\n'
    assert parse_scenario(alone, "x.toml").simulation.safety_distance_m == 3.0  # one robot parks next to nobody


def test_a_team_that_cannot_rescue_is_told_so_and_the_packaged_ones_are_not():
    paper = '[map]\nbase = "paper"\n'
    suppliers = parse_scenario('name = "s"\n[team]\nsupplier = 4\n' + paper, "s.toml")
    assert "no robot of its team carries victims" in rescue_note(suppliers)
    needing = parse_scenario('name = "n"\n[team]\ncarrier = 3\nobserver = 3\n' + paper
                             + "[map.world]\nneeds_supply_fraction = 0.5\n", "n.toml")
    assert "50 % of its victims need a resource" in rescue_note(needing)
    mixed = parse_scenario('name = "m"\n[team]\ncarrier = 3\nsupplier = 1\n' + paper
                           + "[map.world]\nneeds_supply_fraction = 0.5\n", "m.toml")
    assert rescue_note(mixed) == ""
    caring = 'name = "c"\n[team]\ncarrier = 3\n' + paper + "[map.world]\nneeds_care_fraction = 1.0\n"
    assert "100 % of its victims need a medic's care" in rescue_note(parse_scenario(caring, "c.toml"))
    medic = '[[humans]]\nid = "m1"\nspecialty = "medic"\nx_m = 0.0\ny_m = 30.0\n'
    assert rescue_note(parse_scenario(caring.replace("[map]", medic + "[map]"), "c.toml")) == ""
    # humans-0 is the people study's team without a medic: its fifth of victims that need care is the point
    assert [n for n in packaged_names("scenarios") if rescue_note(load_scenario(n))] == ["humans-0"]


def test_a_map_or_scenario_path_that_is_no_file_says_so(tmp_path):
    with pytest.raises(UserInputError, match=r"map file '.*nonexistent.toml' not found"):
        parse_scenario('name = "x"\nmap = "nonexistent.toml"\n[team]\ncarrier = 1\n', "x.toml", base=tmp_path)
    (tmp_path / "robots.toml").mkdir()
    with pytest.raises(UserInputError, match=r"robot file '.*robots.toml' is not a file"):
        parse_scenario('name = "x"\nrobots = "robots.toml"\n[team]\ncarrier = 1\n', "x.toml", base=tmp_path)
    (tmp_path / "s.toml").mkdir()
    with pytest.raises(UserInputError, match=r"scenario file '.*s.toml' is not a file"):
        load_scenario(str(tmp_path / "s.toml"))


def test_unknown_map_and_unknown_fields_are_named():
    with pytest.raises(UserInputError, match="unknown map 'atlantis'"):
        parse_scenario('name = "x"\nmap = "atlantis"\n[team]\ncarrier = 1\n', "x.toml")
    with pytest.raises(UserInputError, match="x.toml.*wheels"):
        parse_scenario('name = "x"\nwheels = 4\n[team]\ncarrier = 1\n', "x.toml")
    with pytest.raises(UserInputError, match="no robots"):
        parse_scenario('name = "x"\n[team]\ncarrier = 0\n', "x.toml")
    with pytest.raises(UserInputError, match="must be >= 0"):
        parse_scenario('name = "x"\n[team]\ncarrier = -1\n', "x.toml")
    for bad, shown in (('"three"', '"three"'), ("2.5", "2.5"), ("true", "true")):
        with pytest.raises(UserInputError, match=f"x.toml: team.observer: a number of robots is a whole number, "
                                                 f"got {shown}"):
            parse_scenario(f'name = "x"\n[team]\ncarrier = 1\nobserver = {bad}\n', "x.toml")


def test_the_default_scenario_supplies_victims_meets_obstacles_and_rescues():
    trial = Trial(load_scenario("default").with_duration(200.0), seed=2)
    result = trial.run()
    world = trial.world
    assert result.supplies > 0 and result.obstacle_encounters > 0 and result.rescued > 0
    rescued = world.status == VictimStatus.RESCUED
    # a victim that needed a resource was only ever carried after a supplier served it
    assert not (rescued & world.needs_supply & ~world.supplied).any()
    assert np.count_nonzero(rescued & world.needs_supply) > 0


def test_a_scenario_changes_one_parameter_of_a_named_set():
    text = """
name = "slow"
[team]
carrier = 3
observer = 5
[robots]
base = "paper"
[robots.carrier]
speed_m_s = 0.8
[map]
base = "paper"
[map.world]
victims = 40
"""
    scenario = parse_scenario(text, "slow.toml")
    paper = load_scenario("6C")
    assert scenario.robots.carrier.speed_m_s == 0.8
    assert scenario.robots.carrier.capacity == paper.robots.carrier.capacity
    assert scenario.robots.observer == paper.robots.observer
    assert scenario.world.victims == 40 and scenario.world.victim_sites == paper.world.victim_sites
    with pytest.raises(UserInputError, match="slow.toml.*paper with changes"):
        parse_scenario(text.replace("speed_m_s = 0.8", "speed_m_s = -1"), "slow.toml")


@pytest.mark.parametrize("rows, per_row, team, said", [
    (1, 2, 3, "the shelter has 2 berths (1 row of 2)"),
    (2, 1, 3, "the shelter has 2 berths (2 rows of 1)"),
    (1, 1, 2, "the shelter has 1 berth (1 row of 1)"),
])
def test_a_shelter_too_small_for_the_team_is_counted_in_good_english(rows, per_row, team, said):
    text = (f'name = "small"\nrobots = "paper"\n[team]\ncarrier = {team}\n[map]\nbase = "paper"\n'
            f'[map.world.shelter]\nrows = {rows}\nberths_per_row = {per_row}\n')
    with pytest.raises(UserInputError) as info:
        parse_scenario(text, "small.toml")
    assert str(info.value).endswith(f"larger than the map can place: {said}")


def test_the_roster_and_berths_made_once_belong_to_their_own_scenario():
    import dataclasses

    import msgspec

    scenario = load_scenario("3C3O-C")
    assert scenario.roster() is scenario.roster()  # made once
    shelter, _ = scenario.berths
    with pytest.raises(ValueError):
        shelter[0, 0] = 1.0  # shared by every robot built from it: read-only
    moved = dataclasses.replace(scenario, world=msgspec.structs.replace(
        scenario.world, shelter=msgspec.structs.replace(scenario.world.shelter, x_m=scenario.world.shelter.x_m + 7.0)))
    assert (moved.berths[0][:, 0] - shelter[:, 0]).tolist() == [7.0] * 6  # its own berths, not the cached ones
    bigger = dataclasses.replace(scenario, team={**scenario.team, RobotKind.CARRIER: 4})
    assert [rid for rid, _ in bigger.roster()] == ["c000", "c001", "c002", "c003", "o000", "o001", "o002"]
    assert scenario.with_duration(10.0).roster() == scenario.roster()
