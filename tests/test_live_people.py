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
