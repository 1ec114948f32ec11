"""Scripted missions: people, requests, faults and assertions, run in the lockstep runner; and their bad input."""

from pathlib import Path

import pytest

from hrt import keys
from hrt.cli import main
from hrt.errors import UserInputError
from hrt.humans import HumanSafetyRule
from hrt.messages import HumanRequest, RequestStatus
from hrt.runner import Trial
from hrt.scenario import cut_off_note, load_scenario, parse_scenario
from hrt.world import VictimStatus

MISSIONS = Path(__file__).resolve().parent.parent / "examples" / "missions"
EXAMPLES = sorted(MISSIONS.glob("*.toml"))


def run(path: Path, seed: int = 0) -> Trial:
    trial = Trial(load_scenario(str(path)), seed)
    trial.run()
    return trial


@pytest.fixture(scope="module")
def trials() -> dict[str, Trial]:
    return {p.stem: run(p) for p in EXAMPLES}


def test_there_are_several_example_missions():
    assert {p.stem for p in EXAMPLES} >= {"medic", "carrier-fails", "operator-and-faults", "hazard-escort"}


@pytest.mark.parametrize("name", [p.stem for p in EXAMPLES])
def test_every_example_mission_meets_its_assertions(trials, name):
    trial = trials[name]
    verdicts = trial.session.verdicts()
    assert verdicts, f"{name} asserts nothing"
    assert [str(v) for v in verdicts if not v.passed] == []
    result = trial.result()
    assert result.human_rule_breaches == 0
    assert result.closest_human_m is not None and result.speed_at_closest_m_s is not None


def test_the_medic_asks_for_supplies_and_carries_and_the_log_says_why_each_robot_went(trials):
    s = trials["medic"].session
    served = [e for e in s.log if e.event == "request_served"]
    kinds = {e.detail.split("(")[1].split(" ")[0] for e in served}
    assert kinds == {"supplies", "carry"}
    for event in served:
        request_id = event.detail.split(" ")[0]
        record = next(r for r in reversed(s.records) if r.subject == request_id and r.robots)
        assert event.robot_id in record.robots, (event, record.text)
        assert record.need == "human request" and record.candidates and record.expected_utility > 0
    # supplies can only come from the supplier (the only robot with resources): the record scored the others
    supplies = [r for r in s.records if "supplies" in r.text and r.robots]
    assert supplies and all(r.robots == ("s000",) for r in supplies)
    assert any(c.reason.startswith("resources 0") for r in supplies for c in r.candidates)
    world = trials["medic"].world
    assert world.stabilisations >= 2
    carried = [int(e.detail.split("victim ")[1]) for e in s.log if e.event == "request" and "carry" in e.detail]
    rescued_after_care = [v for v in carried if world.status[v] == VictimStatus.RESCUED]
    assert rescued_after_care and all(world.stabilised[v] for v in rescued_after_care)


def test_a_carrier_that_dies_mid_task_is_replaced_and_the_victim_still_rescued(trials):
    trial = trials["carrier-fails"]
    s = trial.session
    fault = next(e for e in s.log if e.event == "fault")
    assert fault.robot_id == "c002" and len(fault.victims) == 1  # it had the requested victim on board
    victim = fault.victims[0]
    served = next(e for e in s.log if e.event == "request_served")
    assert served.robot_id != "c002" and served.stamp_s > fault.stamp_s
    assert trial.world.status[victim] == VictimStatus.RESCUED
    reformed = [r for r in s.records if r.trigger == "failure"]
    assert any("c002 can no longer serve" in r.text and r.robots and "c002" not in r.robots for r in reformed)
    assert {m.robot_id for m in trial.assignment.members} == {"c000", "c001"}  # the utility team, formed again


def test_an_escort_is_served_only_after_its_duration_with_the_person_and_its_robot_stays_meanwhile(trials):
    trial = trials["operator-and-faults"]
    [asked] = [r for r in trial.scenario.requests if r.kind == "escort"]
    [times] = [t for t in trial.session.request_times if t.kind == "escort"]
    assert asked.duration_s > 0 and times.served_s is not None
    assert times.served_s - times.made_s >= asked.duration_s  # not on joining: the person wanted it that long
    [lead] = times.robots[:1]
    errands = [e for e in trial.session.log if e.robot_id == lead and e.event in ("pick_up", "drop_off")
               and times.made_s <= e.stamp_s < times.served_s]
    assert errands == []  # it stayed with the person (it had a victim on board and did not take it home first)


def test_a_person_in_danger_is_escorted_before_anything_else(trials):
    s = trials["hazard-escort"].session
    danger = next(e for e in s.log if e.event == "danger")
    safe = next(e for e in s.log if e.event == "safe")
    assert safe.stamp_s > danger.stamp_s
    record = next(r for r in s.records if r.need == "human safety")
    assert record.stamp_s == danger.stamp_s and record.robots


def test_operator_pause_and_link_loss_are_seen_in_the_mission(trials):
    s = trials["operator-and-faults"].session
    assert s.modes["c000"][:2] == [(30.0, "paused"), (50.0, "")]
    assert [e.event for e in s.log if e.robot_id == "c001" and e.event not in WORLD_EVENTS] == ["fault", "link_up"]


WORLD_EVENTS = {"pick_up", "supply", "drop_off", "restock", "recharge", "ack"}  # the world's, as in a live log


def test_the_log_holds_every_rule_the_world_applied_and_every_ack(trials):
    trial = trials["operator-and-faults"]
    log = trial.session.log
    assert sum(e.count for e in log if e.event == "drop_off") == trial.result().rescued > 0
    dropped = [v for e in log if e.event == "drop_off" for v in e.victims]
    picked = [v for e in log if e.event == "pick_up" for v in e.victims]
    assert len(set(dropped)) == len(dropped) and set(dropped) <= set(picked)
    acks = [(e.stamp_s, e.robot_id, e.detail, e.count) for e in log if e.event == "ack"]
    assert [(a.robot_id, a.command_id, a.verb, a.status) for a in trial.acks] == [
        (robot, *detail.split(" ")[:3]) for _, robot, detail, _ in acks]
    assert (30.0, "c000", "script-0 pause accepted by script", 1) in acks


def test_the_speed_rule_near_people():
    rule = HumanSafetyRule(caution_m=3.0, speed_limit_m_s=0.5)
    # it could be inside 3 m before deciding again at 3 + (2 + 1.2) * 0.5 = 4.6 m: slow from there on
    assert rule.speed_cap(4.5, 2.0, 1.2, 0.5) == 0.5
    assert rule.speed_cap(4.7, 2.0, 1.2, 0.5) == float("inf")


def test_a_failed_assertion_exits_1_with_the_assertion_and_its_times(tmp_path, capsys):
    text = (MISSIONS / "operator-and-faults.toml").read_text().replace("resumed_by_s = 51.0", "resumed_by_s = 45.0")
    path = tmp_path / "late.toml"
    path.write_text(text)
    assert main(["run-mission", str(path), "--quiet", "--out", str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    assert "FAIL c000 paused at 35 s and resumed by 45 s: paused at 35 s, resumed at 50 s" in out
    assert (tmp_path / "out" / "log.jsonl").read_text().count('"event":"arbiter"') >= 2


def test_why_about_an_id_the_scenario_does_not_have_is_one_line_before_the_run(capsys, monkeypatch):
    import hrt.runner

    monkeypatch.setattr(hrt.runner, "Trial", lambda *a, **k: (_ for _ in ()).throw(AssertionError("it ran")))
    assert main(["run-mission", str(MISSIONS / "medic.toml"), "--why", "c000", "--why", "zzz"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("--why zzz: no robot or person of scenario medic has that id "
                        "(c000, c001, c002, s000, o000, o001, o002, medic1)") and "\n" not in err


def test_the_log_run_mission_writes_is_read_by_hrt_log(tmp_path, capsys):
    import json

    out = tmp_path / "out"
    assert main(["run-mission", str(MISSIONS / "medic.toml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    rescued = json.loads((out / "result.json").read_text())["result"]["rescued"]
    assert main(["log", str(out / "log.jsonl"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["bad_lines"] == [] and summary["rescued"] == rescued > 0
    assert summary["by_type"]["arbiter"] >= 2 and summary["by_type"]["request"] >= 1
    assert summary["events"] == len((out / "log.jsonl").read_text().splitlines())
    # what it printed is that log: each line of the log but the arbiter's, in order
    lines = [line.split()[2] for line in printed.splitlines()[1:printed.splitlines().index("arbiter:")]]
    logged = [json.loads(line)["event"] for line in (out / "log.jsonl").read_text().splitlines()]
    assert lines == [e for e in logged if e != "arbiter"]


# -- bad input -------------------------------------------------------------------------------------------------

BASE = """
name = "bad"
map = "paper"
robots = "paper"
cooperative = true
[team]
carrier = 2
observer = 1
[[humans]]
id = "medic1"
specialty = "medic"
x_m = 0.0
y_m = 20.0
[[zones]]
name = "north"
x_min_m = -5.0
x_max_m = 5.0
y_min_m = 60.0
y_max_m = 70.0
"""


@pytest.mark.parametrize("table, message", [
    ('[[requests]]\nat_s = 5.0\nhuman = "nobody"\nkind = "escort"',
     "requests[0]: unknown person 'nobody' (people of this scenario: medic1)"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "supplies"',
     "requests[0] (supplies for medic1): no robot of this team carries supplies (no supplier)"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "scout"\nzone = "south"',
     "requests[0] (scout for medic1): unknown zone 'south' (zones of this scenario: north)"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "carry"\nvictim = 500',
     "requests[0] (carry for medic1): unknown victim 500 (victims are 0..129)"),
    ('[[faults]]\nat_s = 5.0\nrobot = "c009"\nkind = "fail"', "faults[0]: unknown robot 'c009'"),
    ('[[walks]]\nat_s = -1.0\nhuman = "medic1"\nx_m = 0.0\ny_m = 0.0', "Expected `float` >= 0.0 - at `$.walks[0].at_s`"),
    ('[[requests]]\nat_s = -2.0\nhuman = "medic1"\nkind = "escort"', "Expected `float` >= 0.0 - at `$.requests[0].at_s`"),
    ('[[assertions]]\nkind = "rescued_most"\ncount = 3', "Invalid value 'rescued_most' - at `$.assertions[0].kind`"),
    ('[[assertions]]\nkind = "human_safe"\ndistance_m = 3.0', "Object missing required field `speed_m_s` - at `$.assertions[0]`"),
    ('[[assertions]]\nkind = "paused"\nrobot = "c000"\nat_s = 30.0\nresumed_by_s = 10.0',
     "assertions[0] (paused): resumed_by_s (10) is before at_s (30)"),
    ('[[commands]]\nat_s = 5.0\nverb = "goto"\ntarget = "c000"\nx_m = 5000.0\ny_m = 0.0',
     "commands[0]: goto target (5000, 0) is outside the mission area x "),
    ('[[commands]]\nat_s = 5.0\nverb = "pause"\ntarget = "c000"\nx_m = 3.0',
     "commands[0] (pause): x_m goes with goto, not pause"),
    ('[[commands]]\nat_s = 5.0\nverb = "goto"\ntarget = "c000"\nx_m = 3.0\ny_m = 3.0\nplace = "charger"',
     "commands[0] (goto): place goes with return, not goto"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "supplies"\nzone = "north"',
     "requests[0] (supplies for medic1): zone goes with scout, not supplies"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "carry"\nzone = "north"',
     "requests[0] (carry for medic1): zone goes with scout, not carry"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "escort"\nunits = 1',  # given, though the default
     "requests[0] (escort for medic1): units goes with supplies, not escort"),
    ('[[requests]]\nat_s = 5.0\nhuman = "medic1"\nkind = "scout"\nzone = "north"\nvictim = 3',
     "requests[0] (scout for medic1): victim goes with carry, not scout"),
    ('[[requests]]\nat_s = 300.0\nhuman = "medic1"\nkind = "escort"',
     "requests[0]: at_s = 300 s is not before the end of the mission (it lasts 300 s"),
    ('[[walks]]\nat_s = 301.0\nhuman = "medic1"\nx_m = 0.0\ny_m = 20.0',
     "walks[0]: at_s = 301 s is not before the end of the mission (it lasts 300 s"),
    ('[[faults]]\nat_s = 5000.0\nrobot = "c000"\nkind = "fail"',
     "faults[0]: at_s = 5000 s is not before the end of the mission (it lasts 300 s"),
    ('[[commands]]\nat_s = 10.0\nverb = "pause"\ntarget = "c000"\n[[commands]]\nat_s = 900.0\nverb = "resume"\ntarget = "c000"',
     "commands[1]: at_s = 900 s is not before the end of the mission (it lasts 300 s"),
    ('[[faults]]\nat_s = 5.0\nrobot = "c000"\nkind = "drain"',
     "faults[0] (drain of c000): needs energy_fraction, what is left of a full battery (0..1)"),
    ('[[faults]]\nat_s = 5.0\nrobot = "c000"\nkind = "link"\nenergy_fraction = 0.2',
     "faults[0] (link of c000): energy_fraction goes with drain, not link"),
    ('[[faults]]\nat_s = 5.0\nrobot = "c000"\nkind = "fail"\nduration_s = 20.0',
     "faults[0] (fail of c000): duration_s goes with link, not fail"),
    ('[[zones]]\nname = "far"\nx_min_m = 1000.0\nx_max_m = 2000.0\ny_min_m = 0.0\ny_max_m = 10.0',
     "zones[1] (far): lies wholly outside the mission area x -40..40, y -10..80"),
])
def test_a_bad_mission_file_is_refused_with_one_line_naming_it(table, message):
    with pytest.raises(UserInputError) as info:
        parse_scenario(BASE + table, "bad.toml")
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("table, good, bad, message", [
    ("walks", 'at_s = 50.0\nhuman = "medic1"\nx_m = 1.0\ny_m = 21.0', 'at_s = 10.0\nhuman = "medic1"\nx_m = 1000.0\ny_m = 0.0',
     "walks[1]: (1000, 0) is outside the mission area"),
    ("requests", 'at_s = 50.0\nhuman = "medic1"\nkind = "escort"', 'at_s = 10.0\nhuman = "ghost"\nkind = "escort"',
     "requests[1]: unknown person 'ghost'"),
    ("commands", 'at_s = 50.0\nverb = "pause"\ntarget = "c000"', 'at_s = 10.0\nverb = "pause"\ntarget = "c007"',
     "commands[1]: unknown target 'c007'"),
])
def test_a_bad_entry_is_named_by_its_index_in_the_file_not_in_time_order(table, good, bad, message):
    # the bad entry is second in the file but first in time
    with pytest.raises(UserInputError) as info:
        parse_scenario(BASE + f"[[{table}]]\n{good}\n[[{table}]]\n{bad}\n", "bad.toml")
    assert message in str(info.value)


def test_walks_are_played_in_time_order_whatever_their_order_in_the_file():
    text = BASE + "".join(f'[[walks]]\nat_s = {t}\nhuman = "medic1"\nx_m = {x}\ny_m = 20.0\n' for t, x in ((20.0, 4.0), (5.0, 2.0)))
    trial = Trial(parse_scenario(text, "walks.toml").with_duration(30.0), 0)
    trial.run()
    walked = [(e.stamp_s, e.detail) for e in trial.session.log if e.event == "walk"]
    assert walked == [(5.0, "walks to (2, 20)"), (20.0, "walks to (4, 20)")]


def test_a_scripted_goto_inside_the_area_and_entries_before_the_end_are_accepted():
    scenario = parse_scenario(BASE + '[[commands]]\nat_s = 5.0\nverb = "goto"\ntarget = "c000"\nx_m = 10.0\ny_m = 10.0\n'
                              '[[requests]]\nat_s = 299.5\nhuman = "medic1"\nkind = "escort"\nduration_s = 20.0\n', "ok.toml")
    assert scenario.commands[0].x_m == 10.0 and scenario.requests[0].at_s == 299.5


def test_a_link_fault_without_duration_is_down_for_the_rest_of_the_mission():
    text = BASE + '[[faults]]\nat_s = 5.0\nrobot = "c001"\nkind = "link"\n[[faults]]\nat_s = 5.0\nrobot = "c000"\nkind = "link"\nduration_s = 10.0\n'
    trial = Trial(parse_scenario(text, "link.toml").with_duration(40.0), 0)
    trial.run()
    ups = [e.robot_id for e in trial.session.log if e.event == "link_up"]
    assert ups == ["c000"]
    assert not trial.session.reaches(trial.fleet_index["c001"]) and trial.session.reaches(trial.fleet_index["c000"])


def test_a_bad_mission_file_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BASE + '[[requests]]\nat_s = 5.0\nhuman = "nobody"\nkind = "escort"\n')
    assert main(["run-mission", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown person 'nobody'" in err


def test_a_bad_live_request_is_refused_with_a_reason_and_the_mission_goes_on():
    scenario = parse_scenario(BASE + "[[assertions]]\nkind = \"rescued_at_least\"\ncount = 1\n", "ok.toml")
    trial = Trial(scenario.with_duration(60.0), 0)
    replies: list[RequestStatus] = []
    trial.bus.subscribe(keys.ALL_HUMAN_REPLIES, lambda key, status: replies.append(status))
    trial.decide()
    trial.bus.publish(keys.human_request("medic1"), HumanRequest("x1", "medic1", "supplies"))
    trial.bus.publish(keys.human_request("ghost"), HumanRequest("x2", "ghost", "escort"))
    trial.bus.publish(keys.human_request("medic1"), HumanRequest("x3", "medic1", "scout", zone="nowhere"))
    trial.bus.publish(keys.human_request("medic1"), HumanRequest("x4", "medic1", "escort", duration_s=20.0))
    result = trial.run()
    refused = {r.request_id: r.reason for r in replies if r.status == "refused"}
    # a request for a person nobody knows is refused too, on the reply key of the person it was asked for (so
    # whoever asked, a console or a tool, learns why)
    assert refused == {"x1": "no robot of this team carries supplies (no supplier)",
                       "x2": "unknown person 'ghost'",
                       "x3": "unknown zone 'nowhere' (zones of this scenario: north)"}
    assert [r.reason for r in trial.session.refused if r.request_id == "x2"] == ["unknown person 'ghost'"]
    assert any(r.request_id == "x4" and r.status == "served" for r in replies)
    assert result.rescued > 0 and result.requests == 1 and result.requests_refused == 3


def test_a_live_request_with_an_option_of_another_kind_or_no_id_is_refused_as_a_scenario_file_would_be():
    trial = Trial(parse_scenario(BASE, "ok.toml").with_duration(30.0), 0)
    replies: list[RequestStatus] = []
    trial.bus.subscribe(keys.ALL_HUMAN_REPLIES, lambda key, status: replies.append(status))
    trial.decide()
    for request in (HumanRequest("y1", "medic1", "escort", zone="north"),
                    HumanRequest("y2", "medic1", "scout", zone="north", units=3),
                    HumanRequest("y3", "medic1", "escort", victim=2),
                    HumanRequest("", "medic1", "escort"),
                    HumanRequest("y5", "medic1", "escort", units=1)):  # its default: it asks for nothing
        trial.bus.publish(keys.human_request("medic1"), request)
    trial.run()
    answers = {r.request_id: (r.status, r.reason) for r in replies if r.status in ("refused", "accepted")}
    assert answers == {"y1": ("refused", "zone goes with scout, not escort"),
                       "y2": ("refused", "units goes with supplies, not scout"),
                       "y3": ("refused", "victim goes with carry, not escort"),
                       "": ("refused", "a request needs a request id (its replies are known by it)"),
                       "y5": ("accepted", "")}


def test_the_responder_experiment_scenarios_have_0_1_and_3_people():
    for n in (0, 1, 3):
        scenario = load_scenario(f"humans-{n}")
        assert len(scenario.humans) == n and scenario.uses_arbiter
        assert scenario.world.needs_care_fraction == 0.2


def test_a_shorter_duration_names_the_scripted_entries_it_cuts_off(capsys):
    scenario = load_scenario("examples/missions/operator-and-faults.toml")
    assert cut_off_note(scenario) == ""  # the file's own duration: every entry happens
    # the file's entries at or after 45 s: commands at 50, the walk at 45, the faults at 70 and 80
    assert cut_off_note(scenario.with_duration(45.0)) == (
        "note: scenario operator-and-faults now ends at 45 s, before 4 of its scripted entries (walks[0] at 45 s, "
        "commands[1] at 50 s, faults[0] at 70 s and 1 more): they will not happen")
    assert main(["experiment", "--scenario", "examples/missions/operator-and-faults.toml", "--duration", "45",
                 "--trials", "1", "--no-figure"]) == 0
    err = capsys.readouterr().err
    assert "before 4 of its scripted entries" in err


def test_a_speed_limit_of_zero_near_people_holds_robots_there_without_a_numeric_warning(tmp_path):
    import warnings

    from hrt.runner import run_trial
    from hrt.scenario import load_scenario

    (tmp_path / "still.toml").write_text('name = "still"\n[team]\ncarrier = 1\nobserver = 1\n[human_safety]\n'
                                         'speed_limit_m_s = 0.0\n[[humans]]\nid = "medic1"\nspecialty = "medic"\n'
                                         'x_m = 0.0\ny_m = 30.0\n')
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a division by a zero step had warned, and read NaN
        result = run_trial(load_scenario(tmp_path / "still.toml").with_duration(120.0), 0)
    assert result.human_rule_breaches == 0
