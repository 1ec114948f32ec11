"""The Bus port over real Zenoh sessions on loopback: envelopes, delivery only by pump, drops, request/reply."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import threading
import textwrap

import pytest
import zenoh

from comms.zenoh_bus import ZenohBus
from comms.zenoh_config import build_config
from hrt.bus import Bus
from hrt.clock import LockstepClock
from hrt.envelope import Envelope
from zenoh_harness import WAIT_S, Pose, Where, codec, eventually, free_tcp_endpoint, peer_pair


@pytest.fixture
def pair():
    """Bus ``a`` (sender "a") and bus ``b`` (sender "b") on two connected sessions, mission "t"."""
    with peer_pair() as (first, second):
        clock = LockstepClock(start_s=10.0)
        with ZenohBus(first, "t", codec(), "a", clock) as a, ZenohBus(second, "t", codec(), "b", clock) as b:
            yield a, b, clock


def until_linked(sender: ZenohBus, receiver: ZenohBus) -> None:
    """Wait until ``receiver``'s declarations so far have reached ``sender`` (Zenoh propagates them in order)."""
    seen = []
    sync = receiver.subscribe("sync", lambda key, payload: seen.append(payload))

    def ping():
        sender.publish("sync", Where("sync"))
        receiver.pump(timeout_s=0.01)

    eventually(lambda: seen, ping)
    sync.close()


@pytest.fixture
def pumping():
    """Start a thread that pumps a bus until the test ends (the serving side of request/reply)."""
    threads = []

    def start(bus: ZenohBus) -> threading.Thread:
        stop = threading.Event()
        thread = threading.Thread(target=lambda: [bus.pump(timeout_s=0.01) for _ in iter(stop.is_set, True)])
        thread.stop = stop
        thread.start()
        threads.append(thread)
        return thread

    yield start
    for thread in threads:
        thread.stop.set()
        thread.join(WAIT_S)


def test_a_message_crosses_between_sessions_in_its_envelope(pair):
    a, b, clock = pair
    seen = []
    b.subscribe("robot/*/pose", lambda key, env: seen.append((key, env)), with_envelope=True)
    raw = []
    b.session.declare_subscriber("hrt/t/robot/c1/pose", zenoh.handlers.Callback(
        lambda s: raw.append((str(s.key_expr), json.loads(s.payload.to_bytes()))), indirect=False))
    until_linked(a, b)
    a.publish("robot/c1/pose", Pose(1.5, -2.0))
    clock.advance(0.5)
    a.publish("robot/c1/pose", Pose(3.0, 4.0))
    eventually(lambda: len(seen) == 2, lambda: b.pump(timeout_s=0.01))
    # the first seq numbers went on the "sync" key, as many as the link took to come up
    first_seq = a.published - 2
    assert seen == [
        ("robot/c1/pose", Envelope("hrt.pose/1", "a", 10.0, first_seq, Pose(1.5, -2.0))),
        ("robot/c1/pose", Envelope("hrt.pose/1", "a", 10.5, first_seq + 1, Pose(3.0, 4.0))),
    ]
    # on the wire the key carries the mission prefix; callers see the relative key
    eventually(lambda: len(raw) == 2)
    assert raw[0] == ("hrt/t/robot/c1/pose", {
        "schema": "hrt.pose/1", "sender": "a", "stamp_s": 10.0, "seq": first_seq, "data": {"x_m": 1.5, "y_m": -2.0},
    })


def test_callbacks_run_only_in_pump_in_the_callers_thread(pair):
    a, b, _ = pair
    threads = []
    b.subscribe("robot/**", lambda key, payload: threads.append(threading.get_ident()))
    until_linked(a, b)
    for i in range(5):
        a.publish("robot/c1/pose", Pose(float(i), 0.0))
    eventually(lambda: b.pending() >= 5)
    assert threads == []  # arrived, queued, not delivered
    assert b.pump(max_items=2) == 2
    assert len(threads) == 2
    assert b.pump() == 3
    assert threads == [threading.get_ident()] * 5


BAD_PAYLOADS = [
    ("robot/c1/pose", b"{not json", "malformed JSON"),
    ("robot/c2/pose", json.dumps({"schema": "hrt.foo/9", "sender": "x", "stamp_s": 0, "seq": 0, "data": {}}).encode(),
     "unknown schema"),
    ("robot/c3/pose", json.dumps({"schema": "hrt.pose/1", "sender": "x", "stamp_s": 0, "seq": 0,
                                  "data": {"x_m": "north", "y_m": 0}}).encode(), "bad data"),
    ("robot/c4/pose", b" " * 5000, "oversize"),
    ("robot/c5/pose", b'[1, 2, 3]', "bad envelope"),
]


def test_subscriptions_on_one_key_share_one_zenoh_subscriber_each_getting_every_message(pair):
    a, b, _ = pair
    first, second, other = [], [], []
    s1 = b.subscribe("robot/*/pose", lambda key, payload: first.append(payload))
    s2 = b.subscribe("robot/*/pose", lambda key, payload: second.append(payload))
    b.subscribe("robot/*/pose", lambda key, payload: other.append(payload), expect=Where)
    until_linked(a, b)
    a.publish("robot/c1/pose", Pose(1.0, 2.0))
    a.session.put("hrt/t/robot/c1/pose", b"{not json")
    eventually(lambda: "malformed JSON" in b.dropped.get("robot/c1/pose", {}), lambda: b.pump(timeout_s=0.01))
    assert first == second == [Pose(1.0, 2.0)]
    assert other == []  # each subscription keeps its own expectation...
    assert b.dropped["robot/c1/pose"] == {"unexpected type": 1, "malformed JSON": 1}  # ...a bad payload counts once
    s1.close()
    a.publish("robot/c1/pose", Pose(3.0, 4.0))
    eventually(lambda: len(second) == 2, lambda: b.pump(timeout_s=0.01))
    assert first == [Pose(1.0, 2.0)]  # the closed one hears nothing more, the other goes on
    s2.close()
    s2.close()  # closing twice is harmless


def test_bad_payloads_are_dropped_counted_per_key_and_reason_and_never_raise(pair):
    a, b, _ = pair
    seen = []
    b.subscribe("robot/*/pose", lambda key, payload: seen.append((key, payload)), expect=Pose)
    until_linked(a, b)
    for key, data, _ in BAD_PAYLOADS:
        a.session.put(f"hrt/t/{key}", data)
    a.session.put("hrt/t/robot/c6/pose", a.codec.encode(Where("c6"), "a", 0.0, 0))  # valid, but not a Pose
    a.session.delete("hrt/t/robot/c7/pose")
    a.publish("robot/c8/pose", Pose(1.0, 1.0))  # and a good one after all of them
    eventually(lambda: seen, lambda: b.pump(timeout_s=0.01))
    assert seen == [("robot/c8/pose", Pose(1.0, 1.0))]
    expected = {key: {kind: 1} for key, _, kind in BAD_PAYLOADS}
    expected["robot/c6/pose"] = {"unexpected type": 1}
    expected["robot/c7/pose"] = {"not a put": 1}
    assert b.dropped == expected


def test_a_node_that_does_not_pump_keeps_at_most_its_inbox_limit_and_counts_the_rest():
    with peer_pair() as (first, second):
        clock = LockstepClock()
        with ZenohBus(first, "t", codec(), "a", clock) as a, \
                ZenohBus(second, "t", codec(), "b", clock, inbox_limit=5) as b:
            seen = []
            b.subscribe("robot/*/pose", lambda key, payload: seen.append(payload))
            until_linked(a, b)
            for k in range(20):
                a.publish("robot/c1/pose", Pose(float(k), 0.0))
            # pump(max_items=0) delivers nothing and counts what the full inbox turned away
            eventually(lambda: b.dropped.get("*", {}).get("inbox full", 0) >= 15, lambda: b.pump(max_items=0))
            b.pump()
            assert seen == [Pose(float(k), 0.0) for k in range(5)]  # the first five, in order
            assert b.dropped == {"*": {"inbox full": 15}}
            a.publish("robot/c1/pose", Pose(99.0, 0.0))  # room again: it goes on
            eventually(lambda: len(seen) == 6, lambda: b.pump(timeout_s=0.01))
            assert seen[-1] == Pose(99.0, 0.0)


def test_drops_are_logged_at_most_once_per_second_per_key(caplog):
    log_clock = LockstepClock()
    with peer_pair() as (first, second):
        with ZenohBus(first, "t", codec(), "a", LockstepClock()) as a, \
                ZenohBus(second, "t", codec(), "b", LockstepClock(), log_clock=log_clock) as b:
            b.subscribe("robot/**", lambda key, payload: None)
            until_linked(a, b)

            def send_bad(key: str, count: int) -> None:
                before = sum(b.dropped.get(key, {}).values())
                for _ in range(count):
                    a.session.put(f"hrt/t/{key}", b"garbage")
                eventually(lambda: sum(b.dropped.get(key, {}).values()) == before + count,
                           lambda: b.pump(timeout_s=0.01))

            with caplog.at_level(logging.WARNING, logger="hrt.bus"):
                send_bad("robot/c1/cmd", 3)
                send_bad("robot/c2/cmd", 1)
                log_clock.advance(0.9)
                send_bad("robot/c1/cmd", 1)
                log_clock.advance(0.1)
                send_bad("robot/c1/cmd", 1)
    lines = [r.getMessage() for r in caplog.records if r.name == "hrt.bus"]
    assert lines == [
        "hrt/t/robot/c1/cmd: dropped a message: malformed JSON: invalid character (byte 0)",
        "hrt/t/robot/c2/cmd: dropped a message: malformed JSON: invalid character (byte 0)",
        "hrt/t/robot/c1/cmd: dropped a message: malformed JSON: invalid character (byte 0)"
        " (3 more on this key since the last report)",
    ]


def test_request_reply_round_trip_runs_the_handler_in_the_pumping_thread(pair, pumping):
    a, b, _ = pair
    handled_in = []

    def where(key, request):
        handled_in.append(threading.get_ident())
        return Pose(float(len(request.robot_id)), 0.0)

    b.serve("world/where/*", where)
    until_linked(a, b)
    server = pumping(b)
    assert a.request("world/where/c123", Where("c123"), timeout_s=WAIT_S) == Pose(4.0, 0.0)
    assert handled_in == [server.ident]


def test_a_handler_with_the_envelope_learns_who_asks(pair, pumping):
    a, b, _ = pair
    b.serve("world/whoami", lambda key, env: Where(env.sender), with_envelope=True)
    until_linked(a, b)
    pumping(b)
    assert a.request("world/whoami", Where("?"), timeout_s=WAIT_S) == Where("a")


def test_a_request_nobody_serves_returns_none_after_the_timeout(pair):
    a, _, _ = pair
    assert a.request("world/nobody", Where("c1"), timeout_s=0.05) is None
    assert a.dropped == {"world/nobody": {"no reply": 1}}


def test_a_request_to_a_service_that_does_not_pump_times_out(pair):
    a, b, _ = pair
    b.serve("world/slow", lambda key, request: request)
    until_linked(a, b)
    assert a.request("world/slow", Where("c1"), timeout_s=0.1) is None
    assert a.dropped == {"world/slow": {"no reply": 1}}
    b.pump()  # the stale query is answered into the void without harm


def test_a_raising_handler_answers_an_error_and_the_service_carries_on(pair, pumping, caplog):
    a, b, _ = pair
    calls = []

    def flaky(key, request):
        calls.append(request.robot_id)
        if request.robot_id == "bad":
            raise RuntimeError("world bug")
        return Pose(1.0, 2.0)

    b.serve("world/flaky", flaky)
    until_linked(a, b)
    pumping(b)
    with caplog.at_level(logging.WARNING, logger="hrt.bus"):
        assert a.request("world/flaky", Where("bad"), timeout_s=WAIT_S) is None
        assert a.request("world/flaky", Where("good"), timeout_s=WAIT_S) == Pose(1.0, 2.0)
    assert calls == ["bad", "good"]
    assert a.dropped == {"world/flaky": {"error reply": 1}}
    assert b.dropped == {"world/flaky": {"handler error": 1}}
    errors = [r for r in caplog.records if r.levelno == logging.ERROR]
    assert len(errors) == 1 and "RuntimeError('world bug')" in errors[0].getMessage()
    assert errors[0].exc_info is not None


def test_a_malformed_request_gets_an_error_reply_and_is_counted(pair, pumping):
    a, b, _ = pair
    b.serve("world/where/*", lambda key, request: Pose(0.0, 0.0))
    until_linked(a, b)
    pumping(b)
    replies = list(a.session.get("hrt/t/world/where/c1", payload=b'{"schema": 1}', timeout=WAIT_S))
    assert len(replies) == 1 and replies[0].err is not None
    assert replies[0].err.payload.to_string() == "bad request: envelope: Expected `str`, got `int` - at `$.schema`"
    assert b.dropped == {"world/where/c1": {"bad envelope": 1}}


def test_a_bus_can_ask_its_own_service_without_another_thread(pair):
    a, _, _ = pair
    a.serve("self/echo", lambda key, request: Pose(7.0, 7.0))
    eventually(lambda: a.request("self/echo", Where("x"), timeout_s=0.5) == Pose(7.0, 7.0))


def test_samples_that_arrive_during_a_request_wait_in_order_for_the_next_pump(pair, pumping):
    a, b, _ = pair
    seen = []
    a.subscribe("robot/**", lambda key, payload: seen.append(payload.x_m))
    until_linked(b, a)

    def serve_after_publishing(key, request):
        for i in range(3):
            b.publish("robot/c1/pose", Pose(float(i), 0.0))
        return Pose(9.0, 9.0)

    b.serve("world/x", serve_after_publishing)
    until_linked(a, b)
    pumping(b)
    assert a.request("world/x", Where("x"), timeout_s=WAIT_S) == Pose(9.0, 9.0)
    eventually(lambda: len(seen) == 3, lambda: a.pump(timeout_s=0.01))
    assert seen == [0.0, 1.0, 2.0]


def test_urgent_subscriptions_get_their_samples_while_a_request_that_allows_it_waits(pair, pumping):
    a, b, _ = pair
    urgent, plain, other_key = [], [], []
    a.subscribe("robot/*/cmd", lambda key, payload: urgent.append(payload.x_m), urgent=True)
    a.subscribe("robot/*/cmd", lambda key, payload: plain.append(payload.x_m))  # the same key, not urgent
    a.subscribe("robot/*/pose", lambda key, payload: other_key.append(payload.x_m))
    until_linked(b, a)

    def serve_once_the_asker_has_them(key, request):
        b.publish("robot/c1/pose", Pose(-1.0, 0.0))
        for i in range(3):
            b.publish("robot/c1/cmd", Pose(float(i), 0.0))
        # the reply waits for the asker to have taken the commands: only an urgent delivery can do that
        eventually(lambda: len(urgent) == 3)
        return Pose(9.0, 9.0)

    b.serve("world/sense", serve_once_the_asker_has_them)
    until_linked(a, b)
    pumping(b)
    assert a.request("world/sense", Where("x"), timeout_s=WAIT_S, deliver_urgent=True) == Pose(9.0, 9.0)
    assert urgent == [0.0, 1.0, 2.0]
    assert plain == [] and other_key == []  # the rest waits for the pump, as without urgency
    eventually(lambda: len(plain) == 3 and len(other_key) == 1, lambda: a.pump(timeout_s=0.01))
    assert plain == [0.0, 1.0, 2.0] and other_key == [-1.0]
    assert urgent == [0.0, 1.0, 2.0]  # each subscription got each sample once


def test_an_urgent_sample_set_aside_by_a_plain_request_goes_before_later_ones(pair, pumping):
    a, b, _ = pair
    urgent = []
    a.subscribe("robot/*/cmd", lambda key, payload: urgent.append(payload.x_m), urgent=True)
    until_linked(b, a)
    published = []

    def publish_then_answer(key, request):
        b.publish("robot/c1/cmd", Pose(float(len(published)), 0.0))
        published.append(key)
        if key == "world/sense":
            eventually(lambda: len(urgent) == 2)
        return Pose(9.0, 9.0)

    b.serve("world/*", publish_then_answer)
    until_linked(a, b)
    pumping(b)
    # a rule asked during a tick: the command that came meanwhile waits (a plain request delivers nothing)
    assert a.request("world/rule", Where("x"), timeout_s=WAIT_S) == Pose(9.0, 9.0)
    eventually(lambda: a.pending() > 0)
    assert urgent == []
    # then the sensing before the next tick: the earlier command first, then the new one
    assert a.request("world/sense", Where("x"), timeout_s=WAIT_S, deliver_urgent=True) == Pose(9.0, 9.0)
    assert urgent == [0.0, 1.0]


def test_what_cannot_be_sent_raises_at_publish_naming_the_key(pair):
    a, _, _ = pair
    with pytest.raises(ValueError, match=r"cannot send on 'robot/c1/pose': .*does not survive its own schema"):
        a.publish("robot/c1/pose", Pose(float("nan"), 0.0))
    with pytest.raises(ValueError, match="wildcards"):
        a.publish("robot/*/pose", Pose(0.0, 0.0))
    with pytest.raises(ValueError, match="cannot send on 'world/x': dict is not a message type"):
        a.request("world/x", {"robot_id": "c1"}, timeout_s=0.1)
    assert a.published == 0


def test_close_undeclares_everything_and_a_closed_bus_refuses_work(pair):
    a, b, _ = pair
    seen = []
    b.subscribe("robot/**", lambda key, payload: seen.append(payload))
    until_linked(a, b)
    b.close()
    b.close()  # twice is harmless
    a.publish("robot/c1/pose", Pose(0.0, 0.0))
    assert b.pump(timeout_s=0.05) == 0 and seen == []
    with pytest.raises(RuntimeError, match="closed"):
        b.publish("robot/c1/pose", Pose(0.0, 0.0))


def test_a_bus_opened_from_a_config_owns_and_closes_its_session():
    config = build_config(mode="peer", listen=[free_tcp_endpoint()])
    with ZenohBus.open(config, "t", codec(), "a", LockstepClock()) as bus:
        session = bus.session
        assert not session.is_closed()
    assert session.is_closed()


def test_the_zenoh_bus_satisfies_the_port(pair):
    assert isinstance(pair[0], Bus)


def test_a_process_that_forgets_to_close_still_exits():
    # STACK.md: a Python-callback subscriber left open hangs the interpreter at exit. The bus's callbacks are
    # direct (indirect=False), so a node that dies of an exception without closing anything still ends.
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(__import__("pathlib").Path(__file__).parent)!r})
        from comms.zenoh_bus import ZenohBus
        from comms.presence import Presence
        from comms.zenoh_config import build_config, open_session
        from hrt.clock import LockstepClock
        from zenoh_harness import codec
        session = open_session(build_config(mode="peer", listen=[{free_tcp_endpoint()!r}]))
        bus = ZenohBus(session, "t", codec(), "a", LockstepClock())
        bus.subscribe("**", lambda k, p: None)
        bus.serve("svc/**", lambda k, r: r)
        presence = Presence(session, "t", bus)
        presence.announce("a")
        presence.watch(lambda node, alive: None)
        print("declared", flush=True)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "declared"


def test_endpoints_share_one_session_and_pump_but_each_sends_as_itself(pair, pumping):
    a, b, _ = pair
    c1, c2 = a.endpoint("c1"), a.endpoint("c2")
    seen = []
    b.subscribe("robot/*/pose", lambda key, env: seen.append((key, env.sender, env.seq)), with_envelope=True)
    asked = []
    b.serve("world/where", lambda key, env: asked.append(env.sender) or Where(env.sender), with_envelope=True)
    pumping(b)
    heard = []
    c2.subscribe("robot/c2/cmd", lambda key, payload: heard.append(payload))
    until_linked(a, b)
    c1.publish("robot/c1/pose", Pose(1.0, 1.0))
    c2.publish("robot/c2/pose", Pose(2.0, 2.0))
    c1.publish("robot/c1/pose", Pose(1.0, 2.0))
    eventually(lambda: len(seen) == 3)
    assert sorted(seen) == [("robot/c1/pose", "c1", 0), ("robot/c1/pose", "c1", 1), ("robot/c2/pose", "c2", 0)]
    assert c2.request("world/where", Where("?"), 5.0) == Where("c2")  # it asks as itself too
    assert asked == ["c2"]
    b.publish("robot/c2/cmd", Where("go"))
    eventually(lambda: heard, lambda: c1.pump(timeout_s=0.01))  # any handle's pump delivers to every endpoint
    c2.close()  # closes what c2 opened, not the bus
    b.publish("robot/c2/cmd", Where("again"))
    c1.publish("robot/c1/pose", Pose(0.0, 0.0))
    eventually(lambda: len(seen) == 4)
    a.pump(timeout_s=0.2)
    assert heard == [Where("go")] and not a.closed
