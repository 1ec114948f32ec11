"""The Bus port (publish/subscribe and request/reply on key expressions) and its in-process implementation.

Keys follow Zenoh's syntax so that the same keys serve both modes: chunks separated by ``/``, ``*`` matches
exactly one chunk, ``**`` matches zero or more. Callers use keys relative to the mission (``robot/c000/state``);
the live implementation, ``comms.zenoh_bus.ZenohBus``, puts them under ``hrt/<mission>/`` on the wire. The
:class:`InMemoryBus` here carries messages inside one process, in a deterministic order, for the lockstep
experiment and unit tests.

Delivery in :class:`InMemoryBus` is queued: :meth:`InMemoryBus.publish` only enqueues, and
:meth:`InMemoryBus.pump` delivers everything queued so far in publication order, subscribers in order of
subscription. A callback that publishes does not recurse; its messages go out on the next pump.

With an :class:`~hrt.envelope.EnvelopeCodec`, :class:`InMemoryBus` encodes every payload into its JSON envelope
at publish and decodes it again, so subscribers get a copy that crossed a (virtual) wire and a payload that could
not cross a real one fails at the publisher, naming the key. Without a codec, Python objects pass as they are.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Callable, Protocol, runtime_checkable

from hrt.clock import Clock
from hrt.envelope import Envelope, EnvelopeCodec, EnvelopeError

Callback = Callable[[str, Any], None]
"""``callback(key, payload)``, or ``callback(key, envelope)`` for a subscription made ``with_envelope=True``."""

Handler = Callable[[str, Any], Any]
"""``handler(key, request) -> reply``: a service's answer to one request (None: no answer)."""


@runtime_checkable
class Subscription(Protocol):
    def close(self) -> None:
        """Stop delivering (or serving); closing twice is harmless."""
        ...


@runtime_checkable
class Bus(Protocol):
    """Publish and subscribe, serve and request, by key expression (keys relative to the mission).

    Messages are delivered only by :meth:`pump`, in the thread that calls it: a callback never runs
    concurrently with the caller's own code, whatever the transport does underneath. The one exception is asked
    for on both sides: an ``urgent`` subscription is also delivered inside a ``request(..., deliver_urgent=True)``.
    """

    def publish(self, key: str, payload: Any) -> None:
        """Send ``payload`` on the concrete ``key`` (no wildcards). Raises ValueError if it cannot be sent."""
        ...

    def subscribe(self, key_expr: str, callback: Callback, with_envelope: bool = False,
                  urgent: bool = False) -> Subscription:
        """Deliver every message on a key matching ``key_expr`` to ``callback(key, payload)`` at :meth:`pump`.

        With ``with_envelope=True`` the callback gets ``(key, envelope)`` instead: an
        :class:`~hrt.envelope.Envelope` with the sender, its mission-time stamp, its sequence number, and the
        payload as ``envelope.data`` (how a robot learns who sent a command).

        With ``urgent=True`` the callback also gets what arrives while the caller waits in a
        ``request(..., deliver_urgent=True)`` (a robot's commands, during the sensing it asks before its tick).
        Such a callback must not make a request itself.
        """
        ...

    def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
        """Deliver queued messages (at most ``max_items``) and serve queued requests; return how many.

        With ``timeout_s > 0`` wait up to that long (real seconds) for the first one if none is queued.
        """
        ...

    def serve(self, key_expr: str, handler: Handler, with_envelope: bool = False) -> Subscription:
        """Answer requests on keys matching ``key_expr`` with ``handler(key, request) -> reply``.

        With ``with_envelope=True`` the handler gets ``(key, envelope)``: who asks is ``envelope.sender``.
        """
        ...

    def request(self, key: str, payload: Any, timeout_s: float, deliver_urgent: bool = False) -> Any | None:
        """Ask the service on ``key`` and return its reply, or None if none came within ``timeout_s``.

        ``deliver_urgent=True``: while waiting, deliver to the ``urgent`` subscriptions (the caller says that it
        is at a point where their callbacks may run); the rest waits for :meth:`pump`.
        """
        ...

    def close(self) -> None:
        """Close every subscription and service of this bus; nothing is delivered afterwards."""
        ...


@lru_cache(maxsize=1 << 16)
def key_matches(key_expr: str, key: str) -> bool:
    """True if the concrete ``key`` matches ``key_expr`` (``*`` one chunk, ``**`` any number of chunks).

    Remembered per pair: a trial asks the same few subscriptions about the same robots' keys many thousand
    times (a pure function of two strings, so remembering it changes nothing)."""
    return _match(key_expr.split("/"), key.split("/"))


def _match(pattern: list[str], chunks: list[str]) -> bool:
    if not pattern:
        return not chunks
    head, rest = pattern[0], pattern[1:]
    if head == "**":
        return any(_match(rest, chunks[i:]) for i in range(len(chunks) + 1))
    if not chunks:
        return False
    if head == "*" or head == chunks[0]:
        return _match(rest, chunks[1:])
    return False


def check_concrete_key(key: str) -> None:
    """Raise ValueError unless ``key`` is a concrete key one can publish or request on."""
    if "*" in key:
        raise ValueError(f"cannot publish on a key expression with wildcards: {key!r}")
    if not key or key.startswith("/") or key.endswith("/") or "//" in key:
        raise ValueError(f"a key needs non-empty chunks separated by single '/': {key!r}")


def check_timeout(timeout_s: float) -> None:
    if not timeout_s > 0:
        raise ValueError(f"a request timeout must be > 0 s, got {timeout_s}")


@dataclass
class _InMemorySubscription:
    bus: "InMemoryBus"
    key_expr: str
    callback: Callback
    with_envelope: bool = False
    open: bool = True

    def close(self) -> None:
        if self.open:
            self.open = False
            self.bus._subscriptions.remove(self)


@dataclass
class _InMemoryService:
    bus: "InMemoryBus"
    key_expr: str
    handler: Handler
    sender: str
    with_envelope: bool = False
    open: bool = True

    def close(self) -> None:
        if self.open:
            self.open = False
            self.bus._services.remove(self)


class InMemoryBus:
    """A deterministic bus inside one process.

    ``codec``: encode and decode every payload through the JSON envelope (None: pass Python objects).
    ``sender``: who this bus publishes as; :meth:`endpoint` gives other senders on the same bus.
    ``clock``: stamps envelopes with mission time (None: stamp 0.0).
    """

    def __init__(self, codec: EnvelopeCodec | None = None, sender: str = "inproc", clock: Clock | None = None) -> None:
        self.codec = codec
        self.sender = sender
        self.clock = clock
        self._subscriptions: list[_InMemorySubscription] = []
        self._services: list[_InMemoryService] = []
        # (key, payload, envelope or None, sender, seq): the envelope exists when a codec made one.
        self._queue: deque[tuple[str, Any, Envelope | None, str, int]] = deque()
        self._seq: dict[str, int] = {}
        self.published = 0

    def __enter__(self) -> "InMemoryBus":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def endpoint(self, sender: str) -> "InMemoryEndpoint":
        """A view of this bus that publishes, serves and requests as ``sender`` (one per robot in lockstep)."""
        return InMemoryEndpoint(self, sender)

    def publish(self, key: str, payload: Any) -> None:
        self._publish(key, payload, self.sender)

    def subscribe(self, key_expr: str, callback: Callback, with_envelope: bool = False,
                  urgent: bool = False) -> _InMemorySubscription:
        """As the port's; ``urgent`` changes nothing here: a request is answered at once, so nothing arrives while
        it waits."""
        subscription = _InMemorySubscription(self, key_expr, callback, with_envelope)
        self._subscriptions.append(subscription)
        return subscription

    def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
        """Deliver every message queued before this call (at most ``max_items``); return how many.

        ``timeout_s`` is accepted for the port's sake: in one thread nothing can arrive while waiting.
        """
        delivered = 0
        count = len(self._queue) if max_items is None else min(max_items, len(self._queue))
        for _ in range(count):
            key, payload, envelope, sender, seq = self._queue.popleft()
            for subscription in list(self._subscriptions):
                if subscription.open and key_matches(subscription.key_expr, key):
                    if subscription.with_envelope:
                        if envelope is None:
                            envelope = self._envelope(payload, sender, seq)
                        subscription.callback(key, envelope)
                    else:
                        subscription.callback(key, payload)
            delivered += 1
        return delivered

    def serve(self, key_expr: str, handler: Handler, with_envelope: bool = False) -> _InMemoryService:
        return self._serve(key_expr, handler, self.sender, with_envelope)

    def request(self, key: str, payload: Any, timeout_s: float, deliver_urgent: bool = False) -> Any | None:
        """Ask the first service whose key expression matches ``key``; it answers at once, in this call (so
        ``deliver_urgent`` has nothing to deliver).

        A handler that raises propagates its exception: in one process a broken service is a bug to see.
        """
        return self._request(key, payload, timeout_s, self.sender)

    def close(self) -> None:
        for subscription in list(self._subscriptions):
            subscription.close()
        for service in list(self._services):
            service.close()
        self._queue.clear()

    # The shared implementation, parameterised by sender so that endpoints reuse it.

    def _publish(self, key: str, payload: Any, sender: str) -> None:
        check_concrete_key(key)
        seq = self._next_seq(sender)
        envelope = self._through_wire(key, payload, sender, seq) if self.codec is not None else None
        if envelope is not None:
            payload = envelope.data
        self._queue.append((key, payload, envelope, sender, seq))
        self.published += 1

    def _serve(self, key_expr: str, handler: Handler, sender: str, with_envelope: bool = False) -> _InMemoryService:
        service = _InMemoryService(self, key_expr, handler, sender, with_envelope)
        self._services.append(service)
        return service

    def _request(self, key: str, payload: Any, timeout_s: float, sender: str) -> Any | None:
        check_concrete_key(key)
        check_timeout(timeout_s)
        seq = self._next_seq(sender)
        envelope = self._through_wire(key, payload, sender, seq) if self.codec is not None else None
        if envelope is not None:
            payload = envelope.data
        for service in list(self._services):
            if service.open and key_matches(service.key_expr, key):
                if service.with_envelope:
                    reply = service.handler(key, envelope or self._envelope(payload, sender, seq))
                else:
                    reply = service.handler(key, payload)
                if reply is not None and self.codec is not None:
                    reply = self._through_wire(key, reply, service.sender, self._next_seq(service.sender)).data
                return reply
        return None

    def _next_seq(self, sender: str) -> int:
        seq = self._seq.get(sender, 0)
        self._seq[sender] = seq + 1
        return seq

    def _stamp_s(self) -> float:
        return self.clock.now_s() if self.clock is not None else 0.0

    def _through_wire(self, key: str, payload: Any, sender: str, seq: int) -> Envelope:
        assert self.codec is not None
        try:
            return self.codec.decode(self.codec.encode(payload, sender, self._stamp_s(), seq))
        except EnvelopeError as exc:
            raise EnvelopeError(f"cannot send on {key!r}: {exc.reason}", exc.kind) from None

    def _envelope(self, payload: Any, sender: str, seq: int) -> Envelope:
        return Envelope(getattr(type(payload), "SCHEMA", ""), sender, self._stamp_s(), seq, payload)


@dataclass
class InMemoryEndpoint:
    """One sender's handle on a shared :class:`InMemoryBus`; closing it closes only what it opened."""

    bus: InMemoryBus
    sender: str
    _opened: list[Subscription] = field(default_factory=list)

    def __enter__(self) -> "InMemoryEndpoint":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def publish(self, key: str, payload: Any) -> None:
        self.bus._publish(key, payload, self.sender)

    def subscribe(self, key_expr: str, callback: Callback, with_envelope: bool = False,
                  urgent: bool = False) -> Subscription:
        subscription = self.bus.subscribe(key_expr, callback, with_envelope, urgent)
        self._opened.append(subscription)
        return subscription

    def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
        return self.bus.pump(max_items, timeout_s)

    def serve(self, key_expr: str, handler: Handler, with_envelope: bool = False) -> Subscription:
        service = self.bus._serve(key_expr, handler, self.sender, with_envelope)
        self._opened.append(service)
        return service

    def request(self, key: str, payload: Any, timeout_s: float, deliver_urgent: bool = False) -> Any | None:
        return self.bus._request(key, payload, timeout_s, self.sender)

    def close(self) -> None:
        for opened in self._opened:
            opened.close()
        self._opened.clear()


def typed(kind: type | tuple[type, ...], callback: Callable[[str, Any], Any],
          on_mismatch: Callable[[str, Any], None] | None = None) -> Callable[[str, Any], Any]:
    """``callback`` for payloads of ``kind`` only: a well-formed message of another type on the key (a tool's
    mistake, or a stranger's) is handed to ``on_mismatch`` (or dropped) and never reaches the callback. For a
    service, the answer to a mismatched request is None (no reply)."""

    def deliver(key: str, payload: Any) -> Any:
        if isinstance(payload, kind):
            return callback(key, payload)
        if on_mismatch is not None:
            on_mismatch(key, payload)
        return None

    return deliver
