"""The JSON envelope every bus message travels in, its codec, and the JSON Schemas generated from the message types.

On the wire a message is one UTF-8 JSON object (DESIGN.md, "The Zenoh key space")::

    {"schema": "hrt.robot_state/1", "sender": "c000", "stamp_s": 12.5, "seq": 7, "data": {...}}

A message type is a ``msgspec.Struct`` with a class attribute ``SCHEMA: ClassVar[str]`` of the form
``hrt.<type>/<version>``. :class:`EnvelopeCodec` knows a fixed set of such types: it encodes a payload into an
envelope and decodes bytes back into an :class:`Envelope` whose ``data`` is the typed Struct, validating
everything on the way in (size, JSON, envelope fields, schema, the data's types with msgspec's own validation).
Every failure is an :class:`EnvelopeError` with a short ``reason`` and a ``kind`` (its category, for counting).

JSON cannot carry NaN or infinity: msgspec writes them as ``null`` and refuses ``NaN`` literals and out-of-range
numbers on the way in. :meth:`EnvelopeCodec.encode` therefore checks that its output decodes again, so a NaN in a
``float`` field fails at the sender instead of at every receiver (in a ``float | None`` field it arrives as None).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Annotated, Any, Literal

import msgspec

DEFAULT_MAX_PAYLOAD_BYTES = 256 * 1024
SCHEMA_PATTERN = re.compile(r"^hrt\.[a-z][a-z0-9_]*/[1-9][0-9]*$")

# Error kinds, the categories a receiver counts drops by (the reason carries the detail).
OVERSIZE = "oversize"
MALFORMED_JSON = "malformed JSON"
BAD_ENVELOPE = "bad envelope"
UNKNOWN_SCHEMA = "unknown schema"
BAD_DATA = "bad data"
UNENCODABLE = "unencodable"


class EnvelopeError(ValueError):
    """A payload that is not a valid envelope of a known message type (or a message that cannot become one)."""

    def __init__(self, reason: str, kind: str = BAD_DATA) -> None:
        super().__init__(reason)
        self.reason = reason
        self.kind = kind


class Envelope(msgspec.Struct, frozen=True):
    """One decoded message: who sent it, when (mission time), its sequence number and the typed payload."""

    schema: str
    sender: str
    stamp_s: float
    seq: int
    data: Any


# The envelope's own fields, shared by the decoder and the generated JSON Schemas.
SchemaName = Annotated[str, msgspec.Meta(min_length=1, max_length=128)]
Sender = Annotated[str, msgspec.Meta(min_length=1, max_length=128)]
Seq = Annotated[int, msgspec.Meta(ge=0)]


class _WireEnvelope(msgspec.Struct, forbid_unknown_fields=True):
    # The envelope as read off the wire: ``data`` stays raw until the schema says which type it is.
    schema: SchemaName
    sender: Sender
    stamp_s: float
    seq: Seq
    data: msgspec.Raw


class _OutgoingEnvelope(msgspec.Struct):
    schema: str
    sender: str
    stamp_s: float
    seq: int
    data: Any


def schema_of(message_type: type) -> str:
    """The ``SCHEMA`` of a message type, checked to be of the form ``hrt.<type>/<version>``."""
    if not (isinstance(message_type, type) and issubclass(message_type, msgspec.Struct)):
        raise TypeError(f"a message type must be a msgspec.Struct subclass, got {message_type!r}")
    schema = getattr(message_type, "SCHEMA", None)
    if not isinstance(schema, str) or not SCHEMA_PATTERN.match(schema):
        raise ValueError(
            f"{message_type.__name__}.SCHEMA must be a string like 'hrt.robot_state/1', got {schema!r}"
        )
    return schema


class EnvelopeCodec:
    """Encodes payloads of known message types into envelopes and decodes and validates them back.

    One codec is built once per process from the message types it may send or receive; it reuses its msgspec
    encoder and decoders, so a small message costs a few microseconds each way.
    """

    def __init__(
        self,
        types: Iterable[type[msgspec.Struct]],
        max_payload_bytes: int = DEFAULT_MAX_PAYLOAD_BYTES,
    ) -> None:
        if not max_payload_bytes > 0:
            raise ValueError(f"max_payload_bytes must be > 0, got {max_payload_bytes}")
        self.max_payload_bytes = int(max_payload_bytes)
        self._decoders: dict[str, msgspec.json.Decoder] = {}
        self._types: dict[str, type[msgspec.Struct]] = {}
        for message_type in types:
            schema = schema_of(message_type)
            known = self._types.get(schema)
            if known is not None and known is not message_type:
                raise ValueError(f"schema {schema!r} is claimed by both {known.__name__} and {message_type.__name__}")
            self._types[schema] = message_type
            self._decoders[schema] = msgspec.json.Decoder(message_type)
        self._encoder = msgspec.json.Encoder()
        self._envelope_decoder = msgspec.json.Decoder(_WireEnvelope)

    @property
    def types(self) -> dict[str, type[msgspec.Struct]]:
        """The known message types by schema name."""
        return dict(self._types)

    def encode(self, payload: msgspec.Struct, sender: str, stamp_s: float, seq: int) -> bytes:
        """The envelope of ``payload`` as JSON bytes; raises :class:`EnvelopeError` if it could not be decoded."""
        schema = getattr(type(payload), "SCHEMA", None)
        decoder = self._decoders.get(schema) if isinstance(schema, str) else None
        if decoder is None or self._types[schema] is not type(payload):
            raise EnvelopeError(f"{type(payload).__name__} is not a message type of this codec", UNENCODABLE)
        if not math.isfinite(stamp_s):
            raise EnvelopeError(f"stamp_s must be finite, got {stamp_s}", UNENCODABLE)
        if not sender or len(sender) > 128 or seq < 0:
            raise EnvelopeError(f"sender must be 1-128 characters and seq >= 0, got {sender!r}, {seq}", UNENCODABLE)
        try:
            data = self._encoder.encode(payload)
        except (TypeError, ValueError, OverflowError) as exc:
            raise EnvelopeError(f"cannot encode {type(payload).__name__}: {exc}", UNENCODABLE) from None
        try:
            decoder.decode(data)
        except msgspec.DecodeError as exc:
            raise EnvelopeError(
                f"{type(payload).__name__} does not survive its own schema: {exc} (NaN and infinity encode as null)",
                UNENCODABLE,
            ) from None
        wire = self._encoder.encode(_OutgoingEnvelope(schema, sender, float(stamp_s), int(seq), msgspec.Raw(data)))
        if len(wire) > self.max_payload_bytes:
            raise EnvelopeError(f"payload of {len(wire)} bytes exceeds {self.max_payload_bytes}", OVERSIZE)
        return wire

    def decode(self, data: bytes | memoryview) -> Envelope:
        """The validated :class:`Envelope` in ``data``; raises :class:`EnvelopeError` naming what was wrong."""
        if len(data) > self.max_payload_bytes:
            raise EnvelopeError(f"payload of {len(data)} bytes exceeds {self.max_payload_bytes}", OVERSIZE)
        try:
            wire = self._envelope_decoder.decode(data)
        except msgspec.ValidationError as exc:
            raise EnvelopeError(f"envelope: {exc}", BAD_ENVELOPE) from None
        except msgspec.DecodeError as exc:
            raise EnvelopeError(f"malformed JSON: {_after_colon(exc)}", MALFORMED_JSON) from None
        decoder = self._decoders.get(wire.schema)
        if decoder is None:
            raise EnvelopeError(f"unknown schema {_short(wire.schema)!r}", UNKNOWN_SCHEMA)
        try:
            payload = decoder.decode(wire.data)
        except msgspec.DecodeError as exc:
            raise EnvelopeError(f"data: {exc}", BAD_DATA) from None
        return Envelope(wire.schema, wire.sender, wire.stamp_s, wire.seq, payload)


def _after_colon(exc: Exception) -> str:
    # msgspec says "JSON is malformed: invalid character (byte 0)"; keep the part after the colon.
    text = str(exc)
    return text.split(": ", 1)[1] if text.startswith("JSON is malformed: ") else text


def _short(text: str, limit: int = 60) -> str:
    # A stranger's schema string goes into log lines: keep it bounded.
    return text if len(text) <= limit else text[:limit] + "..."


def json_schema(message_type: type[msgspec.Struct]) -> dict[str, Any]:
    """The JSON Schema of the envelope that carries ``message_type`` (``schema`` a const, ``data`` the type)."""
    schema = schema_of(message_type)
    envelope = msgspec.defstruct(
        f"{message_type.__name__}Envelope",
        [
            ("schema", Literal[schema]),  # type: ignore[valid-type]
            ("sender", Sender),
            ("stamp_s", float),
            ("seq", Seq),
            ("data", message_type),
        ],
        forbid_unknown_fields=True,
    )
    document = msgspec.json.schema(envelope)
    definition = document["$defs"][envelope.__name__]
    definition["properties"]["schema"] = {"const": schema}
    definition["description"] = f"The JSON envelope of one {schema} message on the hrt bus."
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": schema, **document}


def schemas(types: Iterable[type[msgspec.Struct]]) -> dict[str, dict[str, Any]]:
    """The envelope JSON Schema of each message type, by schema name."""
    return {schema_of(t): json_schema(t) for t in types}


__all__ = [
    "DEFAULT_MAX_PAYLOAD_BYTES",
    "Envelope",
    "EnvelopeCodec",
    "EnvelopeError",
    "json_schema",
    "schema_of",
    "schemas",
]
