"""The people and the needs arbiter in a live mission's parts (world service, robot nodes) on an in-process bus
that encodes every message: requests served by the teams the arbiter forms, refusals, faults, a robot gone."""

from live_harness import LiveInProcess

from hrt import keys
from hrt.live_team import records_of
from hrt.messages import HumanRequest, MissionEvent, RequestStatus, TaskOrder
from hrt.scenario import load_scenario


def run(name: str, seconds: float, seed: int = 0, before=None):
    live = LiveInProcess(load_scenario(f"examples/missions/{name}.toml").with_duration(seconds), seed=seed)
    events: list[MissionEvent] = []
    replies: list[RequestStatus] = []
    tasks: list[TaskOrder] = []
    live.bus.subscribe(keys.LOG, lambda key, e: events.append(e))
    live.bus.subscribe(keys.ALL_HUMAN_REPLIES, lambda key, r: replies.append(r))
    live.bus.subscribe(keys.ALL_TASKS, lambda key, t: tasks.append(t))
    if before is not None:
        before(live)
    live.run(seconds)
    live.bus.pump()
    return live, events, replies, tasks


def test_the_medic_is_supplied_and_her_victims_carried_by_the_teams_the_arbiter_formed():
    live, events, replies, tasks = run("medic", 100.0)
    served = [r for r in replies if r.status == "served"]
    kinds = {e.detail.split("(")[1].split(" ")[0] for e in events if e.event == "request_served"}
    assert kinds == {"supplies", "carry"}
    records = records_of(events)
    for status in served:  # every robot that served a request went there on an arbiter's record naming it
        (robot,) = status.robots
        assert any(r.subject == status.request_id and robot in r.robots and r.need == "human request" for r in records)
        assert any(t.order_id == status.request_id and t.robot_id == robot and t.kind != "none" for t in tasks)
    supplies = [e for e in events if e.event == "hand_over"]
    assert supplies and all(e.robot_id == "s000" for e in supplies)
    assert live.service.team.monitor.breaches == 0


def test_a_request_for_an_unknown_person_or_zone_is_refused_with_the_reason_and_the_mission_goes_on():
    def ask(live):
        live.bus.publish(keys.human_request("ghost"), HumanRequest(request_id="x1", human_id="ghost", kind="carry"))
        live.bus.publish(keys.human_request("medic1"), HumanRequest(request_id="x2", human_id="medic1", kind="scout",
                                                                    zone="nowhere"))
        live.bus.publish(keys.human_request("medic1"), MissionEvent(event="not a request", stamp_s=0.0))
    live, events, replies, _ = run("medic", 20.0, before=ask)
    refused = {e.detail for e in events if e.event == "request_refused"}
    assert refused == {"x1 (carry): unknown person 'ghost'",
                       "x2 (scout): unknown zone 'nowhere' (zones of this scenario: none)"}
    assert [r.reason for r in replies if r.request_id == "x2"] == ["unknown zone 'nowhere' (zones of this scenario: none)"]
    assert sum(live.service.dropped.values()) == 1
    assert any(e.event == "request" for e in events)  # the medic's own requests still go on


def test_a_carrier_that_fails_with_the_victim_on_board_the_team_is_formed_again_and_the_victim_rescued():
    live, events, replies, _ = run("carrier-fails", 200.0)
    fault = next(e for e in events if e.event == "fault")
    assert fault.robot_id == "c002" and fault.stamp_s == 60.0 and fault.victims  # it had the victim on board
    (victim,) = fault.victims
    again = [r for r in records_of(events) if r.trigger == "failure" and r.subject == "script-0"]
    assert len(again) == 1 and again[0].robots and "c002" not in again[0].robots
    served = [r for r in replies if r.status == "served" and r.request_id == "script-0"]
    assert served and served[0].robots == again[0].robots
    assert live.service.world.status[victim] == 2  # rescued
    assert live.nodes["c002"].failed


def test_a_robot_gone_mid_task_is_a_failure_the_arbiter_answers():
    live = LiveInProcess(load_scenario("examples/missions/carrier-fails.toml").with_duration(200.0), seed=0)
    events: list[MissionEvent] = []
    live.bus.subscribe(keys.LOG, lambda key, e: events.append(e))
    live.run(30.0)
    lead = live.service.team.arbiter.teams["script-0"][0]
    gone = live.nodes.pop(lead)
    gone.close()
    live.service.robot_present(lead, False)  # what its liveliness token's loss does
    live.run(170.0)
    live.bus.pump()
    again = [r for r in records_of(events) if r.trigger.startswith("failure") and r.subject == "script-0"]
    assert again and lead not in again[-1].robots and again[-1].robots
    assert any(e.event == "request_served" and e.robot_id in again[-1].robots for e in events)


def test_a_live_assertion_allows_the_documented_tolerance_and_no_more():
    from hrt.mission_script import Outcome, Paused, RequestsServed, RequestTimes, check

    # the robot reported the pause 0.8 s after the asserted time and the resume 0.6 s after the deadline
    outcome = Outcome(duration_s=100.0, rescued=0, modes={"c000": [(30.8, "paused"), (51.6, "")]},
                      requests=[RequestTimes("r1", "medic1", "carry", 10.0, served_s=70.9)])
    paused = Paused(robot="c000", at_s=30.0, resumed_by_s=51.0)
    served = RequestsServed(within_s=60.0)
    assert not check(paused, outcome).passed and not check(served, outcome).passed  # exact, as in lockstep
    assert check(paused, outcome, tolerance_s=1.0).passed and check(served, outcome, tolerance_s=1.0).passed
    assert check(paused, outcome, tolerance_s=1.0).detail == "paused at 30.8 s, resumed at 51.6 s"
    assert not check(paused, outcome, tolerance_s=0.5).passed  # 0.8 s late is more than half a second
    assert not check(served, outcome, tolerance_s=0.5).passed  # served 60.9 s after it was made


def test_a_request_unserved_at_the_end_fails_only_once_its_time_was_up_and_the_verdict_says_which():
    from hrt.mission_script import Outcome, RequestsServed, RequestTimes, check

    served = RequestsServed(within_s=60.0)
    first = RequestTimes("r1", "medic1", "carry", 10.0, served_s=12.5)
    # made 30 s before the end: its 60 s were not up, so it is not late
    young = Outcome(duration_s=100.0, rescued=0, requests=[first, RequestTimes("r2", "medic1", "scout", 70.0)])
    verdict = check(served, young)
    assert verdict.passed
    assert verdict.detail == "1 of 2 served (1 still within 60 s of being made at the end), slowest in 2.5 s"
    old = Outcome(duration_s=100.0, rescued=0, requests=[first, RequestTimes("r2", "medic1", "scout", 30.0)])
    assert not check(served, old).passed and check(served, old).detail == "r2 (scout, made at 30 s) not served"


def test_scripted_operator_commands_go_out_once_each_when_their_time_comes():
    from hrt.mission_script import CommandPlayer
    from hrt.scenario import ScriptedCommand

    player = CommandPlayer((ScriptedCommand(at_s=50.0, verb="resume", target="c000"),
                            ScriptedCommand(at_s=30.0, verb="pause", target="c000")))
    assert player.due(29.9) == []
    assert [(c.command_id, c.verb) for c in player.due(30.0)] == [("script-1", "pause")]
    assert player.due(49.0) == []
    assert [(c.command_id, c.verb, c.operator) for c in player.due(80.0)] == [("script-0", "resume", "script")]
    assert player.due(1000.0) == [] and len(player) == 0


def test_a_robot_near_the_medic_slows_live_and_the_monitor_sees_no_breach():
    live, events, _, _ = run("medic", 60.0)
    monitor = live.service.team.monitor
    near = [c for c in monitor.close if c.distance_m <= live.scenario.human_safety.caution_m]
    assert near  # robots did come near her (to hand over, to carry) ...
    assert max(c.speed_m_s for c in near) <= live.scenario.human_safety.speed_limit_m_s + 1e-9  # ... slowly
    assert any(n.brain.nearest_person_m < 30.0 for n in live.nodes.values())  # told where she is


def test_the_safety_monitor_measures_a_flying_robot_from_the_person_in_three_dimensions():
    import numpy as np

    from hrt.human_side import SafetyMonitor
    from hrt.humans import HumanSafetyRule

    def sample(height_m):
        monitor = SafetyMonitor(HumanSafetyRule(caution_m=3.0, speed_limit_m_s=0.5), watch_m=3.0)
        # a drone at 5 m/s passing right over a medic standing at (10, 0)
        monitor.observe(1.0, ["o1"], np.array([[10.0, 0.0]]), np.array([5.0]), np.array([True]), ["medic"],
                        np.array([[10.0, 0.0]]), height_m=height_m)
        return monitor

    cruising = sample(np.array([10.0]))
    assert cruising.breaches == 0 and cruising.closest_m == 10.0 and cruising.close == []
    landing = sample(np.array([2.0]))  # coming down beside her, still fast: within the 3 m
    assert landing.breaches == 1 and landing.closest_m == 2.0
    on_the_ground = sample(None)  # the lockstep runner's robots: the ground distance
    assert on_the_ground.breaches == 1 and on_the_ground.closest_m == 0.0
