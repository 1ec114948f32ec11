"""The envelope codec: what round-trips, what every malformed input is refused with, and the generated schemas."""

import json
from typing import ClassVar

import msgspec
import pytest

from hrt.envelope import Envelope, EnvelopeCodec, EnvelopeError, json_schema, schemas


class Pose(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    SCHEMA: ClassVar[str] = "hrt.pose/1"
    x_m: float
    y_m: float
    label: str | None = None


class Ack(msgspec.Struct, frozen=True):
    SCHEMA: ClassVar[str] = "hrt.ack/2"
    command_id: int
    accepted: bool


class NotRegistered(msgspec.Struct):
    SCHEMA: ClassVar[str] = "hrt.not_registered/1"
    x: int


CODEC = EnvelopeCodec([Pose, Ack], max_payload_bytes=1024)


def wire(**fields) -> bytes:
    envelope = {"schema": "hrt.pose/1", "sender": "c000", "stamp_s": 1.5, "seq": 3, "data": {"x_m": 1.0, "y_m": 2.0}}
    envelope.update(fields)
    return json.dumps(envelope).encode()


def test_a_payload_round_trips_with_its_envelope_fields():
    data = CODEC.encode(Pose(1.25, -3.0, "dock"), sender="c000", stamp_s=12.5, seq=7)
    assert json.loads(data) == {
        "schema": "hrt.pose/1",
        "sender": "c000",
        "stamp_s": 12.5,
        "seq": 7,
        "data": {"x_m": 1.25, "y_m": -3.0, "label": "dock"},
    }
    assert CODEC.decode(data) == Envelope("hrt.pose/1", "c000", 12.5, 7, Pose(1.25, -3.0, "dock"))
    assert CODEC.decode(memoryview(data)).data == Pose(1.25, -3.0, "dock")


def test_the_schema_selects_the_type_of_data():
    envelope = CODEC.decode(CODEC.encode(Ack(4, True), "op", 0.0, 0))
    assert envelope.data == Ack(4, True)
    assert envelope.schema == "hrt.ack/2"


@pytest.mark.parametrize(
    "data, kind, reason",
    [
        (b'{"schema": "hrt.pose/1", ', "malformed JSON", "malformed JSON: Input data was truncated"),
        (b"\xff\xfe{}", "malformed JSON", "malformed JSON: invalid character (byte 0)"),
        (b'{"schema": "hrt.pose/1", "stamp_s": NaN}', "malformed JSON", "malformed JSON: invalid character (byte 36)"),
        (b"[1, 2]", "bad envelope", "envelope: Expected `object`, got `array`"),
        (b'"hello"', "bad envelope", "envelope: Expected `object`, got `str`"),
        (wire(data=None)[:-1] + b', "extra": 1}', "bad envelope", "envelope: Object contains unknown field `extra`"),
        (b'{"schema": "hrt.pose/1", "sender": "c", "stamp_s": 1, "data": {}}', "bad envelope",
         "envelope: Object missing required field `seq`"),
        (wire(seq=-1), "bad envelope", "envelope: Expected `int` >= 0 - at `$.seq`"),
        (wire(sender=""), "bad envelope", "envelope: Expected `str` of length >= 1 - at `$.sender`"),
        (wire(stamp_s="now"), "bad envelope", "envelope: Expected `float`, got `str` - at `$.stamp_s`"),
        (wire(schema="hrt.foo/9"), "unknown schema", "unknown schema 'hrt.foo/9'"),
        (wire(data={"x_m": "a", "y_m": 2.0}), "bad data", "data: Expected `float`, got `str` - at `$.x_m`"),
        (wire(data={"x_m": 1.0}), "bad data", "data: Object missing required field `y_m`"),
        (wire(data={"x_m": 1.0, "y_m": 2.0, "z_m": 0.0}), "bad data", "data: Object contains unknown field `z_m`"),
        (wire(data={"x_m": None, "y_m": 2.0}), "bad data", "data: Expected `float`, got `null` - at `$.x_m`"),
        (wire()[:-2] + b', "y_m": 1e999}}', "bad data", None),  # a duplicate key carrying an infinity
        (wire(data={"x_m": 1.0, "y_m": 2.0, "label": "x" * 2000}), "oversize", None),
    ],
)
def test_every_kind_of_bad_input_is_refused_with_a_reason(data, kind, reason):
    with pytest.raises(EnvelopeError) as caught:
        CODEC.decode(data)
    assert caught.value.kind == kind
    if reason is not None:
        assert caught.value.reason == reason
    assert isinstance(caught.value, ValueError)


def test_oversize_is_refused_before_parsing_and_names_both_sizes():
    with pytest.raises(EnvelopeError, match=r"^payload of 3000 bytes exceeds 1024$"):
        CODEC.decode(b"{" * 3000)  # would be malformed JSON too: the size check comes first


def test_forbid_unknown_fields_is_the_types_choice():
    lenient = wire(schema="hrt.ack/2", data={"command_id": 1, "accepted": False, "note": "ignored"})
    assert CODEC.decode(lenient).data == Ack(1, False)


def test_a_nan_in_a_float_field_is_refused_at_the_sender():
    with pytest.raises(EnvelopeError, match=r"does not survive its own schema: Expected `float`, got `null`"):
        CODEC.encode(Pose(float("nan"), 0.0), "c000", 0.0, 0)
    with pytest.raises(EnvelopeError, match="stamp_s must be finite"):
        CODEC.encode(Pose(0.0, 0.0), "c000", float("inf"), 0)


def test_only_registered_types_and_serialisable_values_encode():
    with pytest.raises(EnvelopeError, match="NotRegistered is not a message type of this codec"):
        CODEC.encode(NotRegistered(1), "c000", 0.0, 0)
    with pytest.raises(EnvelopeError, match="dict is not a message type"):
        CODEC.encode({"x_m": 1.0}, "c000", 0.0, 0)
    with pytest.raises(EnvelopeError, match="cannot encode Pose"):
        CODEC.encode(Pose(0.0, 0.0, label=object()), "c000", 0.0, 0)
    with pytest.raises(EnvelopeError, match="exceeds 1024"):
        CODEC.encode(Pose(0.0, 0.0, label="x" * 2000), "c000", 0.0, 0)


def test_a_codec_refuses_bad_or_clashing_schema_names():
    class Unnamed(msgspec.Struct):
        x: int

    class BadName(msgspec.Struct):
        SCHEMA: ClassVar[str] = "robot_state"

    class Clash(msgspec.Struct):
        SCHEMA: ClassVar[str] = "hrt.pose/1"

    with pytest.raises(ValueError, match="Unnamed.SCHEMA must be a string like 'hrt.robot_state/1', got None"):
        EnvelopeCodec([Unnamed])
    with pytest.raises(ValueError, match="got 'robot_state'"):
        EnvelopeCodec([BadName])
    with pytest.raises(ValueError, match="claimed by both Pose and Clash"):
        EnvelopeCodec([Pose, Clash])
    with pytest.raises(TypeError, match="msgspec.Struct subclass"):
        EnvelopeCodec([dict])


def test_the_json_schema_describes_the_envelope_and_the_data():
    document = json_schema(Pose)
    envelope = document["$defs"]["PoseEnvelope"]
    assert document["$ref"] == "#/$defs/PoseEnvelope"
    assert envelope["properties"]["schema"] == {"const": "hrt.pose/1"}
    assert envelope["properties"]["data"] == {"$ref": "#/$defs/Pose"}
    assert set(envelope["required"]) == {"schema", "sender", "stamp_s", "seq", "data"}
    assert envelope["additionalProperties"] is False
    pose = document["$defs"]["Pose"]
    assert pose["properties"]["x_m"] == {"type": "number"}
    assert set(pose["required"]) == {"x_m", "y_m"}
    assert schemas([Pose, Ack]).keys() == {"hrt.pose/1", "hrt.ack/2"}


def test_a_command_whose_names_would_swell_every_ack_and_the_log_is_refused_on_the_way_in_and_out():
    from hrt.messages import MESSAGE_TYPES, Command

    codec = EnvelopeCodec(MESSAGE_TYPES)
    data = {"command_id": "x1", "verb": "pause", "target": "all", "operator": "a" * 128}
    command = {"schema": "hrt.command/1", "sender": "tool", "stamp_s": 0.0, "seq": 1, "data": data}
    assert codec.decode(json.dumps(command).encode()).data.operator == "a" * 128
    for field in ("operator", "command_id", "target"):
        swollen = {**command, "data": {**data, field: "a" * 129}}
        with pytest.raises(EnvelopeError) as refused:
            codec.decode(json.dumps(swollen).encode())
        assert refused.value.kind == "bad data" and f"$.{field}" in refused.value.reason
    with pytest.raises(EnvelopeError):  # a sender finds out at once
        codec.encode(Command(command_id="x1", verb="pause", target="all", operator="a" * 129), "tool", 0.0, 1)


def test_a_request_whose_ids_would_swell_every_reply_and_the_log_is_refused_on_the_way_in():
    from hrt.messages import MESSAGE_TYPES

    codec = EnvelopeCodec(MESSAGE_TYPES)
    data = {"request_id": "r" * 128, "human_id": "medic1", "kind": "escort"}
    request = {"schema": "hrt.human_request/1", "sender": "tool", "stamp_s": 0.0, "seq": 1, "data": data}
    assert codec.decode(json.dumps(request).encode()).data.request_id == "r" * 128
    for field in ("request_id", "human_id"):
        swollen = {**request, "data": {**data, field: "r" * 129}}
        with pytest.raises(EnvelopeError) as refused:
            codec.decode(json.dumps(swollen).encode())
        assert refused.value.kind == "bad data" and f"$.{field}" in refused.value.reason
