"""The in-memory Bus: Zenoh key-expression matching, deterministic queued delivery, the envelope mode, services."""

from typing import ClassVar

import msgspec
import pytest

from hrt.bus import Bus, InMemoryBus, key_matches
from hrt.clock import LockstepClock
from hrt.envelope import Envelope, EnvelopeCodec


@pytest.mark.parametrize(
    "expr, key, expected",
    [
        ("hrt/m1/robot/c1/state", "hrt/m1/robot/c1/state", True),
        ("hrt/m1/robot/*/state", "hrt/m1/robot/c1/state", True),
        ("hrt/m1/robot/*/state", "hrt/m1/robot/c1/cmd", False),
        ("hrt/m1/robot/*", "hrt/m1/robot/c1/state", False),  # * is exactly one chunk
        ("hrt/m1/**", "hrt/m1/robot/c1/state", True),
        ("hrt/m1/**", "hrt/m1", True),  # ** matches zero chunks too
        ("hrt/**/state", "hrt/m1/robot/c1/state", True),
        ("hrt/**/state", "hrt/m1/robot/c1/ack", False),
        ("hrt/m1/team/**", "hrt/m2/team/award", False),
    ],
)
def test_key_expressions_match_like_zenoh(expr, key, expected):
    assert key_matches(expr, key) is expected


def test_delivery_waits_for_pump_and_keeps_publication_order():
    bus = InMemoryBus()
    seen = []
    bus.subscribe("team/**", lambda key, payload: seen.append(("a", key, payload)))
    bus.subscribe("team/award", lambda key, payload: seen.append(("b", key, payload)))
    bus.publish("team/bid", 1)
    bus.publish("team/award", 2)
    assert seen == []
    assert bus.pump() == 2
    assert seen == [("a", "team/bid", 1), ("a", "team/award", 2), ("b", "team/award", 2)]


def test_a_callback_that_publishes_is_delivered_on_the_next_pump():
    bus = InMemoryBus()
    seen = []

    def echo(key, payload):
        seen.append(payload)
        if payload < 3:
            bus.publish("ping", payload + 1)

    bus.subscribe("ping", echo)
    bus.publish("ping", 1)
    assert bus.pump() == 1
    assert seen == [1]
    bus.pump()
    bus.pump()
    assert seen == [1, 2, 3]


def test_a_closed_subscription_receives_nothing_more():
    bus = InMemoryBus()
    seen = []
    sub = bus.subscribe("x", lambda k, p: seen.append(p))
    bus.publish("x", 1)
    bus.pump()
    sub.close()
    sub.close()  # closing twice is harmless
    bus.publish("x", 2)
    bus.pump()
    assert seen == [1]


def test_publishing_on_a_wildcard_is_refused_and_queues_nothing():
    bus = InMemoryBus()
    with pytest.raises(ValueError, match="wildcard"):
        bus.publish("robot/*/cmd", {})
    assert bus.pump() == 0


def test_in_memory_bus_and_its_endpoints_satisfy_the_port():
    assert isinstance(InMemoryBus(), Bus)
    assert isinstance(InMemoryBus().endpoint("c1"), Bus)


# --- the envelope mode, request/reply and endpoints ---------------------------------------------------------------

class Pose(msgspec.Struct, frozen=True):
    SCHEMA: ClassVar[str] = "hrt.pose/1"
    x_m: float
    y_m: float
    tags: list[str] = []


class Where(msgspec.Struct, frozen=True):
    SCHEMA: ClassVar[str] = "hrt.where/1"
    robot_id: str


def codec() -> EnvelopeCodec:
    return EnvelopeCodec([Pose, Where])


def test_with_a_codec_subscribers_get_a_copy_that_crossed_the_wire():
    bus = InMemoryBus(codec=codec())
    seen = []
    bus.subscribe("robot/*/pose", lambda key, payload: seen.append(payload))
    sent = Pose(1.0, 2.0, ["a"])
    bus.publish("robot/c1/pose", sent)
    bus.pump()
    assert seen == [sent]
    assert seen[0] is not sent and seen[0].tags is not sent.tags


@pytest.mark.parametrize(
    "payload, reason",
    [
        ({"x_m": 1.0}, "dict is not a message type"),
        (Pose(float("nan"), 0.0), "does not survive its own schema"),
        (Pose(0.0, 0.0, [object()]), "cannot encode Pose"),
    ],
)
def test_with_a_codec_what_cannot_cross_a_wire_fails_at_publish_naming_the_key(payload, reason):
    bus = InMemoryBus(codec=codec())
    seen = []
    bus.subscribe("**", lambda key, p: seen.append(p))
    with pytest.raises(ValueError, match=rf"cannot send on 'robot/c1/pose': .*{reason}"):
        bus.publish("robot/c1/pose", payload)
    assert bus.pump() == 0 and seen == []


def test_an_envelope_subscription_learns_the_sender_stamp_and_sequence():
    clock = LockstepClock(start_s=4.0)
    bus = InMemoryBus(codec=codec(), clock=clock)
    operator, robot = bus.endpoint("op"), bus.endpoint("c1")
    seen = []
    bus.subscribe("robot/**", lambda key, env: seen.append((key, env)), with_envelope=True)
    operator.publish("robot/c1/cmd", Where("c1"))
    clock.advance(0.5)
    robot.publish("robot/c1/pose", Pose(1.0, 2.0))
    operator.publish("robot/c1/cmd", Where("c2"))
    bus.pump()
    assert seen == [
        ("robot/c1/cmd", Envelope("hrt.where/1", "op", 4.0, 0, Where("c1"))),
        ("robot/c1/pose", Envelope("hrt.pose/1", "c1", 4.5, 0, Pose(1.0, 2.0))),
        ("robot/c1/cmd", Envelope("hrt.where/1", "op", 4.5, 1, Where("c2"))),
    ]


def test_an_envelope_subscription_works_without_a_codec_too():
    bus = InMemoryBus(sender="world")
    seen = []
    bus.subscribe("world/score", lambda key, env: seen.append(env), with_envelope=True)
    bus.publish("world/score", Pose(0.0, 0.0))
    bus.publish("world/score", 3)
    bus.pump()
    assert [(e.schema, e.sender, e.seq, e.data) for e in seen] == [
        ("hrt.pose/1", "world", 0, Pose(0.0, 0.0)),
        ("", "world", 1, 3),
    ]


def test_pump_delivers_at_most_max_items_in_order():
    bus = InMemoryBus()
    seen = []
    bus.subscribe("x", lambda k, p: seen.append(p))
    for i in range(5):
        bus.publish("x", i)
    assert bus.pump(max_items=2) == 2
    assert seen == [0, 1]
    assert bus.pump() == 3
    assert seen == [0, 1, 2, 3, 4]


def test_request_is_answered_by_the_first_matching_service_through_the_codec():
    bus = InMemoryBus(codec=codec())
    world = bus.endpoint("world")
    asked = []

    def where(key, request):
        asked.append((key, request))
        return Pose(3.0, 4.0, [request.robot_id])

    world.serve("world/where/*", where)
    world.serve("world/**", lambda key, request: Pose(-1.0, -1.0))
    reply = bus.endpoint("c1").request("world/where/c1", Where("c1"), timeout_s=0.1)
    assert reply == Pose(3.0, 4.0, ["c1"])
    assert asked == [("world/where/c1", Where("c1"))]
    assert bus.request("world/other", Where("c1"), timeout_s=0.1) == Pose(-1.0, -1.0)
    assert bus.request("nobody/here", Where("c1"), timeout_s=0.1) is None


def test_a_service_reply_that_cannot_cross_the_wire_raises_in_process():
    bus = InMemoryBus(codec=codec())
    bus.serve("world/where/*", lambda key, request: {"not": "a message"})
    with pytest.raises(ValueError, match="cannot send on 'world/where/c1': dict is not a message type"):
        bus.request("world/where/c1", Where("c1"), timeout_s=0.1)


def test_a_raising_handler_propagates_in_process():
    bus = InMemoryBus()

    def broken(key, request):
        raise RuntimeError("world bug")

    bus.serve("world/**", broken)
    with pytest.raises(RuntimeError, match="world bug"):
        bus.request("world/x", 1, timeout_s=0.1)


@pytest.mark.parametrize(
    "key, timeout_s, match",
    [("world/*", 0.1, "wildcard"), ("world//x", 0.1, "non-empty chunks"), ("world/x", 0.0, "timeout must be > 0")],
)
def test_bad_requests_are_refused(key, timeout_s, match):
    bus = InMemoryBus()
    bus.serve("**", lambda k, r: r)
    with pytest.raises(ValueError, match=match):
        bus.request(key, 1, timeout_s=timeout_s)


def test_closing_an_endpoint_closes_only_what_it_opened_and_closing_the_bus_closes_all():
    bus = InMemoryBus()
    robot = bus.endpoint("c1")
    seen = []
    robot.subscribe("x", lambda k, p: seen.append(("robot", p)))
    robot.serve("svc", lambda k, r: "robot")
    bus.subscribe("x", lambda k, p: seen.append(("bus", p)))
    robot.close()
    bus.publish("x", 1)
    bus.pump()
    assert seen == [("bus", 1)]
    assert bus.request("svc", 0, timeout_s=0.1) is None
    bus.serve("svc", lambda k, r: "bus")
    with bus:
        bus.publish("x", 2)
    assert bus.pump() == 0
    assert bus.request("svc", 0, timeout_s=0.1) is None
    assert seen == [("bus", 1)]


@pytest.mark.parametrize("with_codec", [True, False])
def test_a_service_with_the_envelope_learns_who_asks(with_codec):
    bus = InMemoryBus(codec=codec() if with_codec else None)
    bus.endpoint("world").serve("world/whoami", lambda key, env: Where(env.sender), with_envelope=True)
    assert bus.endpoint("c7").request("world/whoami", Where("?"), timeout_s=0.1) == Where("c7")
