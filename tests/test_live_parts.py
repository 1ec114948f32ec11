"""The live mission's parts on an in-process bus that encodes every message: the world service adjudicates,
robots rescue, every rescue is counted once, commands are acknowledged, a robot that goes away is accounted for."""

import numpy as np
import pytest
from live_harness import LiveInProcess

from hrt import keys
from hrt.messages import Command, MissionEvent
from hrt.scenario import load_scenario


def logged(live: LiveInProcess) -> list[MissionEvent]:
    events = []
    live.bus.subscribe(keys.LOG, lambda key, e: events.append(e))
    return events


def check_log_against_score(events: list[MissionEvent], rescued: int) -> None:
    """Every delivered victim was picked up before by the same robot and is delivered once; the log's
    deliveries add up to the score."""
    picked_by: dict[int, str] = {}
    delivered: set[int] = set()
    for e in events:
        if e.event == "pick_up":
            (v,) = e.victims
            assert v not in delivered
            picked_by[v] = e.robot_id
        elif e.event == "dropped":
            for v in e.victims:
                assert picked_by.pop(v) == e.robot_id
        elif e.event == "drop_off":
            assert e.count == len(e.victims)
            for v in e.victims:
                assert picked_by.pop(v) == e.robot_id
                assert v not in delivered
                delivered.add(v)
    assert len(delivered) == rescued


@pytest.mark.parametrize("name", ["3C3O-C", "default"])
def test_robots_on_the_bus_rescue_and_the_log_agrees_with_the_score(name):
    live = LiveInProcess(load_scenario(name).with_duration(90.0), seed=2)
    events = logged(live)
    live.run(90.0)
    live.bus.pump()
    score = live.service.score()
    assert score.rescued > 10
    assert score.rescued == sum(score.rescued_by.values())
    check_log_against_score(events, score.rescued)


def test_a_robot_that_goes_away_puts_down_what_it_carried_and_nothing_counts_twice():
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(200.0), seed=1)
    events = logged(live)
    for _ in range(400):
        live.run(0.5)
        if len(live.nodes["c001"].brain.beliefs.load) >= 3:
            break
    carried = sorted(live.nodes["c001"].brain.beliefs.load)
    assert len(carried) >= 3
    gone = live.nodes.pop("c001")
    gone.close()
    live.service.robot_present("c001", False)
    live.bus.pump()
    assert [e.victims for e in events if e.event == "dropped"] == [tuple(carried)]
    assert all(live.service.world.status[v] == 0 for v in carried)  # waiting again, where it was
    where = (live.service.states.get("c001") or gone.state())
    live.run(150.0)
    live.bus.pump()
    score = live.service.score()
    check_log_against_score(events, score.rescued)
    assert "c001" not in {e.robot_id for e in events if e.event == "drop_off" and e.stamp_s > 0
                          and e.stamp_s >= max(x.stamp_s for x in events if x.event == "dropped")}
    assert any(live.service.world.status[v] == 2 for v in carried), "another robot fetched what it left"
    assert np.isfinite(where.x_m)


def test_every_token_gone_while_the_worlds_own_link_is_down_costs_no_robot_its_load_and_a_real_leave_still_does():
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(200.0), seed=1)
    events = logged(live)
    link = [True]
    live.service.link_up = lambda: link[0]
    for _ in range(400):
        live.run(0.5)
        if len(live.nodes["c001"].brain.beliefs.load) >= 3:
            break
    carried = dict(live.service.carried_by)
    assert sorted(v for v, r in carried.items() if r == "c001") == sorted(live.nodes["c001"].brain.beliefs.load)
    # the router restarts: this world is cut off, and every robot's token goes at once
    link[0] = False
    for robot_id in live.nodes:
        live.service.robot_present(robot_id, False)
    live.run(5.0)  # far past the grace: nobody is judged gone while the world itself is cut off
    link[0] = True
    for robot_id in live.nodes:
        live.service.robot_present(robot_id, True)  # their tokens, declared again once the router is back
    live.run(2.0)
    assert [e for e in events if e.event in ("robot_left", "dropped", "robot_joined") and e.stamp_s > 0] == []
    assert all(live.service.carried_by.get(v) == r for v, r in carried.items() if live.service.world.status[v] == 1)
    # a robot that leaves for real, the world's link up: gone once the grace is over, its load put down
    load = sorted(v for v, r in live.service.carried_by.items() if r == "c001")
    live.nodes.pop("c001").close()
    live.service.robot_present("c001", False)
    live.run(1.0)  # two decision ticks: the service judges at its own
    assert [e.robot_id for e in events if e.event == "robot_left"] == ["c001"]
    assert [e.victims for e in events if e.event == "dropped"] == ([tuple(load)] if load else [])


def test_a_command_on_the_bus_is_acknowledged_by_every_robot_it_names():
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    acks = []
    live.bus.subscribe(keys.ALL_ACKS, lambda key, a: acks.append(a))
    live.run(5.0)
    live.bus.publish(keys.robot_cmd("carrier"), Command(command_id="p1", verb="pause", target="carrier", operator="op"))
    live.bus.pump()
    live.run(2.0)
    live.bus.pump()
    accepted = sorted(a.robot_id for a in acks if a.command_id == "p1" and a.status == "accepted")
    done = sorted(a.robot_id for a in acks if a.command_id == "p1" and a.status == "done")
    assert accepted == done == ["c000", "c001", "c002"]
    assert all(a.operator == "op" for a in acks)
    held = {r: live.nodes[r].body.xy.copy() for r in accepted}
    live.run(5.0)
    assert all(np.array_equal(live.nodes[r].body.xy, held[r]) for r in accepted)
    assert all(live.nodes[r].state().operator_mode == "paused" for r in accepted)


def test_the_world_writes_every_ack_into_its_log_file_without_putting_it_on_the_log_key(tmp_path):
    from hrt.mission_log import MissionLog, commands_obeyed, read_log

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    live.service.log = MissionLog(tmp_path / "mission.log", live.clock)
    events = logged(live)
    live.run(1.0)
    live.bus.publish(keys.robot_cmd("carrier"), Command(command_id="p1", verb="pause", target="carrier", operator="op"))
    live.bus.pump()
    live.run(1.0)
    live.service.end("test")
    live.bus.pump()
    live.service.close()
    in_file = [e for e in read_log(tmp_path / "mission.log").events if e.event == "ack"]
    assert sorted((e.robot_id, e.detail) for e in in_file) == [
        (r, f"p1 pause {status} by op") for r in ("c000", "c001", "c002") for status in ("accepted", "done")]
    assert not any(e.event == "ack" for e in events)
    assert [e.event for e in events] == ["mission_end"]  # the other events still go out on the log key
    # what results.json counts as obeyed: the accepted ones, once each
    assert dict(commands_obeyed(in_file)) == {"c000": 1, "c001": 1, "c002": 1}


def test_the_world_logs_an_ack_only_from_its_robots_own_key(tmp_path):
    from hrt.messages import Ack
    from hrt.mission_log import MissionLog, commands_obeyed, read_log

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    live.service.log = MissionLog(tmp_path / "mission.log", live.clock)
    forged = Ack(command_id="x1", robot_id="c001", verb="pause", status="accepted", operator="op")
    live.bus.publish(keys.robot_ack("c000"), forged)  # c000's key, c001's name
    live.bus.publish(keys.robot_ack("z999"), Ack(command_id="x2", robot_id="z999", verb="pause", status="accepted"))
    live.bus.publish(keys.robot_ack("c001"), forged)  # the real one
    live.bus.pump()
    live.service.end("test")
    live.bus.pump()
    live.service.close()
    in_file = [e for e in read_log(tmp_path / "mission.log").events if e.event == "ack"]
    assert [(e.robot_id, e.detail) for e in in_file] == [("c001", "x1 pause accepted by op")]
    assert dict(commands_obeyed(in_file)) == {"c001": 1}
    assert sorted(key for key, _why in live.service.dropped) == ["robot/c000/ack", "robot/z999/ack"]


def test_without_the_world_a_robot_holds_and_says_so():
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    events = logged(live)
    live.run(20.0)
    node = live.nodes["c000"]
    node.world_present(False)
    live.run(1.0)
    held = node.body.xy.copy()
    live.run(5.0)
    assert np.array_equal(node.body.xy, held)
    assert node.state().need == "world lost"
    assert [e.robot_id for e in events if e.event == "world_lost"] == ["c000"]
    node.world_present(True)
    live.run(5.0)
    assert node.state().need != "world lost"
    assert [e.robot_id for e in events if e.event == "world_back"] == ["c000"]


def test_a_robot_in_a_conflict_publishes_its_safety_need_from_the_nearest_robot():
    from hrt.messages import ConflictGroup

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    live.run(2.0)
    node = live.nodes["c000"]
    assert node.state().needs["safety"] == 1.0  # in no conflict: nobody known near
    x, y = (float(v) for v in node.body.xy)
    node.brain.beliefs.conflict = ConflictGroup(members=("c000", "c001"), energy=(0.9, 0.8),
                                                xy=((x, y), (x + 0.75, y)), heading=((0.0, 1.0), (0.0, -1.0)))
    # 0.75 m away against a safety distance of 1.5 m: the safety need half met (hrt.needs.needs_levels)
    assert node.state().needs["safety"] == pytest.approx(0.5)


def test_the_world_names_a_robots_neighbours_nearest_first_with_their_velocities_and_how_old_that_is():
    import msgspec

    live = LiveInProcess(load_scenario("6C").with_duration(60.0), seed=0)
    live.run(1.0)
    service, now = live.service, live.clock.now_s()
    for robot_id, state in list(service.states.items()):
        service.states[robot_id] = msgspec.structs.replace(state, x_m=100.0, y_m=100.0)  # all far away
    c001 = service.states["c001"]
    service.states["c001"] = msgspec.structs.replace(c001, x_m=3.0, y_m=0.0, vx_m_s=1.0, vy_m_s=-0.5,
                                                     stamp_s=now - 0.4)
    service.states["c002"] = msgspec.structs.replace(c001, robot_id="c002", x_m=0.0, y_m=6.0, vx_m_s=2.0, vy_m_s=0.0,
                                                     stamp_s=now - 30.0)  # long silent
    xy, v, age = service._robots_near("c000", 0.0, 0.0)
    assert xy == ((3.0, 0.0), (0.0, 6.0)) and v == ((1.0, -0.5), (2.0, 0.0))
    assert age == (pytest.approx(0.4), pytest.approx(30.0))


def test_a_sensing_sees_only_what_the_named_robots_sensors_could_from_where_it_is():
    from hrt.messages import SenseRequest

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    live.run(40.0)  # everyone is out in the area, states heard
    service, world = live.service, live.service.world
    carrier = "c000"
    state = service.states[carrier]
    own_range = live.scenario.robots.carrier.sensing_range_m

    def ask(robot_id, x, y, range_m):
        return live.bus.request(keys.WORLD_SENSE, SenseRequest(robot_id, x, y, range_m), 1.0)

    def world_sees(x, y, range_m):
        [(waiting, _gone)] = world.sense(np.array([[x, y]]), np.array([range_m]))
        return tuple(waiting.tolist())

    # a range far beyond a carrier's sensors is answered for the carrier's own range
    wide = 200.0
    assert len(world_sees(state.x_m, state.y_m, wide)) > len(world_sees(state.x_m, state.y_m, own_range))
    assert ask(carrier, state.x_m, state.y_m, wide).waiting_ids == world_sees(state.x_m, state.y_m, own_range)
    # asked from a building far from where the carrier's states put it: nothing in sight, however often asked
    far = max(map(tuple, world.victims_xy.tolist()), key=lambda v: np.hypot(v[0] - state.x_m, v[1] - state.y_m))
    assert np.hypot(far[0] - state.x_m, far[1] - state.y_m) > 30.0 and world_sees(*far, own_range)
    for k in range(200):
        reply = ask(carrier, far[0] + k * 0.01, far[1], own_range)
        assert reply.waiting_ids == () and reply.robots_xy_m == ()
    # a robot the mission does not have gets no answer
    assert ask("z999", state.x_m, state.y_m, own_range) is None
    dropped = {why: n for (key, why), n in service.dropped.items() if key == keys.WORLD_SENSE}
    assert dropped == {f"a sensing range beyond c000's {own_range:g} m": 1,
                       "a sensing for c000 far from its last state": 200,
                       "a sensing for no robot of this mission": 1}
    live.service.end("test")
    live.bus.pump()


def test_a_rule_asked_for_a_robot_far_from_where_its_own_states_put_it_is_refused():
    from hrt.messages import RuleRequest

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    events = logged(live)
    live.run(40.0)  # everyone is out in the area, states heard
    shelter = live.scenario.world.shelter
    distance = {rid: np.hypot(s.x_m - shelter.x_m, s.y_m - shelter.y_m) for rid, s in live.service.states.items()}
    robot = max(distance, key=distance.get)
    state = live.service.states[robot]
    assert distance[robot] > 30.0  # where a forged drop-off would be asked from: 30 m is 2 s at a drone's 15 m/s
    spoof = RuleRequest(robot_id=robot, rule="drop_off", x_m=shelter.x_m, y_m=shelter.y_m, victims=(1, 2, 3))
    reply = live.bus.request(keys.world_rule(robot), spoof, 1.0)
    assert not reply.ok and f"{distance[robot]:.0f} m from where {robot}'s last state put it" in reply.reason
    assert any(key == keys.world_rule(robot) for key, _why in live.service.dropped)  # counted, for the log
    # where the robot is, the rule is the world's to judge as always (here: not at the shelter to restock)
    honest = RuleRequest(robot_id=robot, rule="restock", x_m=state.x_m, y_m=state.y_m)
    assert "last state" not in live.bus.request(keys.world_rule(robot), honest, 1.0).reason
    # and a robot's rule asks on its own key: on another robot's it is refused and counted
    other = next(rid for rid in live.service.states if rid != robot)
    elsewhere = live.bus.request(keys.world_rule(other), honest, 1.0)
    assert not elsewhere.ok and f"asked on the key of {other!r}" in elsewhere.reason
    assert any(key == keys.world_rule(other) for key, _why in live.service.dropped)
    live.run(20.0)
    live.service.end("test")
    live.bus.pump()
    check_log_against_score(events, live.service.world.rescued)  # the mission went on, every rescue its own


def test_a_request_for_a_person_in_a_mission_without_people_is_refused_not_left_unanswered():
    from hrt.messages import HumanRequest, RequestStatus

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(20.0), seed=0)
    events = logged(live)
    replies: list[tuple[str, RequestStatus]] = []
    live.bus.subscribe(keys.ALL_HUMAN_REPLIES, lambda key, status: replies.append((key, status)))
    live.bus.publish(keys.human_request("nobody"), HumanRequest(request_id="t1", human_id="nobody", kind="carry"))
    live.bus.pump()
    live.bus.pump()
    [(key, status)] = replies
    assert key == keys.human_reply("nobody") and status.request_id == "t1" and status.status == "refused"
    assert status.reason == "this mission has no people (scenario 3C3O-C lists none in [[humans]])"
    assert any(e.event == "request_refused" and "t1 (carry)" in e.detail for e in events)


def test_every_robot_sends_its_tree_again_within_ten_seconds_for_a_console_that_joins_late():
    from hrt.robot_node import TREE_REFRESH_S

    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    trees: dict[str, list[float]] = {}
    live.bus.subscribe(keys.ALL_TREES, lambda key, tree: trees.setdefault(tree.robot_id, []).append(tree.stamp_s))
    live.run(45.0)
    assert set(trees) == set(live.nodes)
    dt = live.scenario.simulation.decision_dt_s
    for robot_id, stamps in trees.items():
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        assert stamps[0] <= dt and max(gaps) <= TREE_REFRESH_S + dt, (robot_id, stamps)
        assert stamps[-1] >= 45.0 - TREE_REFRESH_S - dt


def test_a_robot_holds_when_its_world_does_not_answer_and_says_whether_the_world_is_gone_or_only_silent():
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    events = logged(live)
    live.run(5.0)
    node = live.nodes["c000"]
    for s in live.service._subscriptions:  # the world stops answering (a loaded machine), its token still there
        s.close()
    node.decide()
    live.bus.pump()
    assert node.state().need == "world lost"
    silent = [e.detail for e in events if e.event == "world_lost" and e.robot_id == "c000"]
    assert silent == ["c000: world service not answering (its sensing timed out), holding until it answers"]
    node._holding_blind = False  # a new episode: this time its token goes
    node.world_present(False)
    node.decide()
    live.bus.pump()
    gone = [e.detail for e in events if e.event == "world_lost" and e.robot_id == "c000"][1:]
    assert gone == ["c000: world service gone, holding until it is back"]


def test_release_hands_a_taken_over_drone_back_to_its_robot_without_an_estop_and_is_refused_otherwise():
    live = LiveInProcess(load_scenario("3C3O-C").with_duration(60.0), seed=0)
    acks = []
    live.bus.subscribe(keys.ALL_ACKS, lambda key, a: acks.append(a))
    live.run(2.0)
    drone = live.nodes["o000"].body
    released = []
    drone.taken_over = "a return to launch accepted from system 255 component 190"  # as MavlinkBody says it
    drone.release = lambda: released.append(True)
    for target in ("o000", "c000"):  # c000's body was taken by nobody: nothing to release
        live.bus.publish(keys.robot_cmd(target), Command(command_id=f"r-{target}", verb="release", target=target,
                                                         operator="op"))
    live.bus.pump()
    live.run(1.0)
    said = {(a.robot_id, a.status) for a in acks}
    assert {("o000", "accepted"), ("o000", "done")} <= said and released == [True]
    assert ("c000", "rejected") in said and ("c000", "accepted") not in said
