"""The Bus port over a real Zenoh session: JSON envelopes on ``hrt/<mission>/<key>``, delivered only by ``pump``.

Threads. Zenoh calls its callbacks on its own threads; here every one of them only puts the raw item (key and
bytes, a query, a reply) on one thread-safe inbox. :meth:`ZenohBus.pump` takes items off that inbox and decodes,
validates, delivers and answers them in the caller's thread, so subscribers and services never run concurrently
with the node's own code. The callbacks are registered with ``indirect=False`` (they run on Zenoh's thread
instead of a Python thread Zenoh would start for each): that is what lets a process that forgets to close its
session still exit (STACK.md measured the hang with the default callbacks). A ZenohBus is used from one thread.

Validation. Every received payload goes through the :class:`~hrt.envelope.EnvelopeCodec`. One that fails is
dropped, counted in :attr:`ZenohBus.dropped` (key -> reason kind -> count), and logged at most once per second
per key with the key and the reason (on ``log_clock``, a ``WallClock(speed=1)`` unless given). Nothing a stranger
sends makes :meth:`~ZenohBus.pump` raise; a subscriber callback that raises is a bug and propagates.

Request/reply. :meth:`~ZenohBus.serve` declares a queryable; its handler runs in :meth:`~ZenohBus.pump`.
A handler that raises answers with an error reply and is logged; the service carries on. :meth:`~ZenohBus.request`
is a ``session.get`` carrying the request's envelope; it blocks at most ``timeout_s`` (real seconds), serving this
bus's own queued requests meanwhile (so a process may ask its own service), and returns None when no valid reply
came. Samples that arrive during a request wait, in order, for the next pump -- except, in a request made with
``deliver_urgent=True``, for subscriptions made ``urgent=True``: those get their samples while the request waits.
A robot's commands are urgent and its sensing is asked that way (:class:`hrt.world_client.BusWorld`), before
its tick: a ``pause`` is then obeyed and acknowledged while the robot waits for the world, not after its
decision. Such a subscription's callback runs inside ``request``; it must not ask anything itself.
"""

from __future__ import annotations

import itertools
import logging
import queue
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import zenoh

from hrt.bus import Callback, Handler, check_concrete_key, check_timeout
from hrt.clock import Clock, WallClock
from hrt.envelope import Envelope, EnvelopeCodec, EnvelopeError

DEFAULT_INBOX_LIMIT = 100_000
LOG_INTERVAL_S = 1.0

# Reasons counted besides the codec's own kinds (hrt.envelope: oversize, malformed JSON, ...).
INBOX_FULL = "inbox full"
NOT_A_PUT = "not a put"
NO_PAYLOAD = "no payload"
ERROR_REPLY = "error reply"
NO_REPLY = "no reply"
HANDLER_ERROR = "handler error"
UNEXPECTED_TYPE = "unexpected type"

# Inbox items are tuples whose first element says what they are. _REST: a sample already delivered to its urgent
# subscriptions during a request, kept (decoded) for the others.
_SAMPLE, _QUERY, _REPLY, _DONE, _CALL, _REST = range(6)


def _is_timeout(reply: zenoh.Reply) -> bool:
    # Zenoh ends a query that nobody finished in time with an error reply whose payload is "Timeout".
    error = reply.err
    return error is not None and error.payload.to_bytes() == b"Timeout"


def wire_prefix(mission: str) -> str:
    """The key prefix of one mission on the wire: ``hrt/<mission>/``."""
    if not mission or "/" in mission or "*" in mission or "$" in mission:
        raise ValueError(f"a mission name must be one key chunk without wildcards, got {mission!r}")
    return f"hrt/{mission}/"


@dataclass
class _WireSubscriber:
    """The one Zenoh subscriber a bus declares on a key expression, shared by all its subscriptions on it: a
    message is taken from Zenoh, queued and decoded once however many of the bus's endpoints listen to it (the
    robots of a group, a launcher and its console)."""

    key_expr: str
    subscriptions: list["ZenohSubscription"] = field(default_factory=list)
    subscriber: Any = None

    def urgent(self) -> bool:
        return any(s.urgent and s.open for s in self.subscriptions)


@dataclass(eq=False)  # each subscription is itself: two with the same callback are still two
class ZenohSubscription:
    """What :meth:`ZenohBus.subscribe` returns; :meth:`close` ends it (and undeclares the Zenoh subscriber when
    it was the last one on its key expression)."""

    key_expr: str
    callback: Callback
    with_envelope: bool
    expect: tuple[type, ...] | None
    _bus: Any = None
    open: bool = True
    urgent: bool = False

    def close(self) -> None:
        if self.open:
            self.open = False
            self._bus._unsubscribe(self)


@dataclass
class ZenohService:
    """What :meth:`ZenohBus.serve` returns; :meth:`close` undeclares the queryable."""

    key_expr: str
    handler: Handler
    with_envelope: bool
    _queryable: Any = None
    open: bool = True

    def close(self) -> None:
        if self.open:
            self.open = False
            self._queryable.undeclare()


class ZenohBus:
    """The Bus port over ``session``: keys relative to ``hrt/<mission>/``, payloads in ``codec``'s envelopes.

    ``sender`` is this node's id in every envelope it sends (``seq`` counts its messages); ``clock`` stamps them
    with mission time. ``log_clock`` paces the drop reports (default: real time). The session stays the
    caller's unless the bus was made by :meth:`open`; :meth:`close` (or leaving ``with``) undeclares everything.
    """

    def __init__(
        self,
        session: zenoh.Session,
        mission: str,
        codec: EnvelopeCodec,
        sender: str,
        clock: Clock,
        log: logging.Logger | None = None,
        log_clock: Clock | None = None,
        inbox_limit: int = DEFAULT_INBOX_LIMIT,
    ) -> None:
        if not sender:
            raise ValueError("a bus needs a sender id")
        self.session = session
        self.mission = mission
        self.prefix = wire_prefix(mission)
        self.codec = codec
        self.sender = sender
        self.clock = clock
        self.log = log or logging.getLogger("hrt.bus")
        self.log_clock = log_clock or WallClock(speed=1.0)
        self.dropped: dict[str, dict[str, int]] = {}
        self.published = 0
        self.delivered = 0
        self._seq = 0
        # a SimpleQueue (in C, no Condition to notify) costs a fraction of a Queue per item; the limit is checked
        # by hand, without a lock, so the callbacks of Zenoh's threads may overshoot it by a few items at most
        self._inbox: queue.SimpleQueue[tuple] = queue.SimpleQueue()
        self._inbox_limit = int(inbox_limit)
        self._deferred: deque[tuple] = deque()
        self._overflow = 0
        self._overflow_lock = threading.Lock()
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._wires: dict[str, _WireSubscriber] = {}  # key expression -> its one Zenoh subscriber
        self._services: list[ZenohService] = []
        self._tokens = itertools.count()
        self._last_report_s: dict[str, float] = {}
        self._unreported: dict[str, int] = {}
        self._owned_session = False
        self.closed = False

    @classmethod
    def open(
        cls, config: zenoh.Config, mission: str, codec: EnvelopeCodec, sender: str, clock: Clock, **kwargs: Any
    ) -> "ZenohBus":
        """Open a session from ``config`` (see ``comms.zenoh_config``) and a bus that closes it on close."""
        from comms.zenoh_config import open_session

        session = open_session(config)
        try:
            bus = cls(session, mission, codec, sender, clock, **kwargs)
        except BaseException:
            session.close()
            raise
        bus._owned_session = True
        return bus

    def __enter__(self) -> "ZenohBus":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # --- publish / subscribe ----------------------------------------------------------------------------------

    def publish(self, key: str, payload: Any) -> None:
        """Encode ``payload`` and put it on ``hrt/<mission>/<key>`` (the key's publisher is declared once)."""
        self._check_open()
        check_concrete_key(key)
        self._put(key, self._encode(key, payload))

    def _put(self, key: str, data: bytes) -> None:
        publisher = self._publishers.get(key)
        if publisher is None:
            publisher = self.session.declare_publisher(self.prefix + key, encoding=zenoh.Encoding.APPLICATION_JSON)
            self._publishers[key] = publisher
        publisher.put(data)
        self.published += 1

    def subscribe(
        self,
        key_expr: str,
        callback: Callback,
        with_envelope: bool = False,
        expect: type | tuple[type, ...] | None = None,
        urgent: bool = False,
    ) -> ZenohSubscription:
        """Deliver messages on keys matching ``key_expr`` to ``callback(key, payload)`` at :meth:`pump`.

        ``with_envelope=True``: ``callback(key, envelope)``, the :class:`~hrt.envelope.Envelope` with sender,
        stamp and seq. ``expect``: the message type(s) this key carries; a valid envelope of another type is
        dropped and counted as ``unexpected type``. ``urgent=True``: also delivered while this bus waits in a
        ``request(..., deliver_urgent=True)`` (see the module's docstring).
        """
        self._check_open()
        expected = (expect,) if isinstance(expect, type) else (tuple(expect) if expect is not None else None)
        subscription = ZenohSubscription(key_expr, callback, with_envelope, expected, self, urgent=urgent)
        wire = self._wires.get(key_expr)
        if wire is None:
            wire = self._wires[key_expr] = _WireSubscriber(key_expr)
            put_kind = zenoh.SampleKind.PUT

            def on_sample(sample: zenoh.Sample) -> None:
                # Zenoh's thread: copy out the key and the bytes, nothing else.
                put = sample.kind == put_kind
                self._enqueue((_SAMPLE, wire, str(sample.key_expr), sample.payload.to_bytes() if put else None))

            wire.subscriber = self.session.declare_subscriber(
                self.prefix + key_expr, zenoh.handlers.Callback(on_sample, indirect=False)
            )
        wire.subscriptions.append(subscription)
        return subscription

    def _unsubscribe(self, subscription: ZenohSubscription) -> None:
        wire = self._wires.get(subscription.key_expr)
        if wire is None or subscription not in wire.subscriptions:
            return
        wire.subscriptions.remove(subscription)
        if not wire.subscriptions:
            del self._wires[subscription.key_expr]
            wire.subscriber.undeclare()

    # --- request / reply --------------------------------------------------------------------------------------

    def serve(self, key_expr: str, handler: Handler, with_envelope: bool = False) -> ZenohService:
        """Answer requests on keys matching ``key_expr`` with ``handler(key, request) -> reply`` at :meth:`pump`.

        ``with_envelope=True``: ``handler(key, envelope)``. A handler returning None sends no reply.
        """
        self._check_open()
        service = ZenohService(key_expr, handler, with_envelope)

        def on_query(query: zenoh.Query) -> None:
            self._enqueue((_QUERY, service, query))

        service._queryable = self.session.declare_queryable(
            self.prefix + key_expr, zenoh.handlers.Callback(on_query, indirect=False)
        )
        self._services.append(service)
        return service

    def request(self, key: str, payload: Any, timeout_s: float, deliver_urgent: bool = False) -> Any | None:
        """The reply of the service on ``key`` to ``payload``, or None if no valid one came within ``timeout_s``.

        ``deliver_urgent=True``: urgent subscriptions get what arrives meanwhile (see the module's docstring)."""
        self._check_open()
        check_concrete_key(key)
        check_timeout(timeout_s)
        return self._request(key, self._encode(key, payload), timeout_s, deliver_urgent)

    def _request(self, key: str, data: bytes, timeout_s: float, deliver_urgent: bool = False) -> Any | None:
        self._check_open()
        check_concrete_key(key)
        check_timeout(timeout_s)
        token = next(self._tokens)
        self.session.get(
            self.prefix + key,
            zenoh.handlers.Callback(
                lambda reply: self._enqueue((_REPLY, token, reply)),
                lambda: self._enqueue((_DONE, token)),
                indirect=False,
            ),
            payload=data,
            encoding=zenoh.Encoding.APPLICATION_JSON,
            timeout=timeout_s,
        )
        if deliver_urgent:
            self._deliver_deferred_urgent()
        got_reply = False
        while True:
            try:
                # Zenoh ends every query by its timeout (the _DONE item); the margin only guards against a lost one.
                item = self._inbox.get(timeout=timeout_s + 1.0)
            except queue.Empty:
                break
            kind = item[0]
            if kind == _REPLY and item[1] == token:
                if _is_timeout(item[2]):
                    break
                got_reply = True
                answer = self._read_reply(key, item[2])
                if answer is not None:
                    return answer.data
            elif kind == _DONE and item[1] == token:
                break
            elif kind == _QUERY:
                self._answer(item[1], item[2])
            elif kind in (_REPLY, _DONE):
                pass  # late replies to an earlier request that gave up
            elif kind == _SAMPLE and deliver_urgent and item[1].urgent():
                self._deferred.extend(self._deliver_urgent_part(item))
            else:
                self._deferred.append(item)
        if not got_reply:
            self._count(key, NO_REPLY, "no reply within the timeout", log=False)
        return None

    def _deliver_deferred_urgent(self) -> None:
        """Urgent samples an earlier request set aside go to their urgent subscriptions first, so that those see
        every sample in the order it came (a ``pause`` then a ``resume`` stay in that order)."""
        if not any(item[0] == _SAMPLE and item[1].urgent() for item in self._deferred):
            return
        kept: deque[tuple] = deque()
        for item in self._deferred:
            if item[0] == _SAMPLE and item[1].urgent():
                kept.extend(self._deliver_urgent_part(item))
            else:
                kept.append(item)
        self._deferred = kept

    def _deliver_urgent_part(self, item: tuple) -> tuple[tuple, ...]:
        """A sample to its wire's urgent subscriptions now; what is left to deliver at the next pump (its _REST
        item, or nothing when every subscription was urgent or it could not be decoded)."""
        rest = self._deliver(item[1], item[2], item[3], urgent_only=True)
        return () if rest is None else (rest,)

    # --- the node loop's side ---------------------------------------------------------------------------------

    def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
        """Deliver and serve what is queued (at most ``max_items``); return how many items were handled.

        With nothing queued, wait up to ``timeout_s`` real seconds for the first item. Without ``max_items``, at
        most what was queued when pump started is handled, so a flood cannot keep the caller here.
        """
        self._fold_overflow()
        if timeout_s > 0 and not self._deferred and self._inbox.empty():
            try:
                self._deferred.append(self._inbox.get(timeout=timeout_s))
            except queue.Empty:
                return 0
        budget = len(self._deferred) + self._inbox.qsize() if max_items is None else max_items
        handled = 0
        for _ in range(budget):
            item = self._deferred.popleft() if self._deferred else self._take_nowait()
            if item is None:
                break
            if self._handle(item):
                handled += 1
        return handled

    def pending(self) -> int:
        """How many received items wait for the next pump (approximate while Zenoh keeps delivering)."""
        return len(self._deferred) + self._inbox.qsize()

    def wait(self, timeout_s: float) -> int:
        """Block up to ``timeout_s`` for something to arrive, then deliver what is queued: ``pump(timeout_s=...)``."""
        return self.pump(timeout_s=timeout_s)

    def close(self) -> None:
        """Undeclare every subscriber, queryable and publisher; end queued queries; close an owned session."""
        if self.closed:
            return
        self.closed = True
        for wire in list(self._wires.values()):
            for subscription in list(wire.subscriptions):
                subscription.close()
        for service in self._services:
            service.close()
        for publisher in self._publishers.values():
            publisher.undeclare()
        self._publishers.clear()
        while True:
            item = self._deferred.popleft() if self._deferred else self._take_nowait()
            if item is None:
                break
            if item[0] == _QUERY:
                item[2].drop()  # the asker gets its answer (none) now, not at its timeout
        if self._owned_session:
            self.session.close()

    # --- internals --------------------------------------------------------------------------------------------

    def enqueue_call(self, function: Any, *args: Any) -> None:
        """Thread-safe: run ``function(*args)`` at the next pump (how comms.presence delivers its events)."""
        self._enqueue((_CALL, function, args))

    def _enqueue(self, item: tuple) -> None:
        if self._inbox.qsize() < self._inbox_limit:
            self._inbox.put(item)
        else:
            if item[0] == _QUERY:
                item[2].drop()
            with self._overflow_lock:
                self._overflow += 1

    def _fold_overflow(self) -> None:
        if self._overflow:
            with self._overflow_lock:
                lost, self._overflow = self._overflow, 0
            self._count("*", INBOX_FULL, f"{lost} messages lost: the node does not pump fast enough", n=lost)

    def _take_nowait(self) -> tuple | None:
        try:
            return self._inbox.get_nowait()
        except queue.Empty:
            return None

    def _handle(self, item: tuple) -> bool:
        kind = item[0]
        if kind == _SAMPLE:
            self._deliver(item[1], item[2], item[3])
        elif kind == _REST:
            self._fan_out(item[1], item[2], item[3], urgent=False)
        elif kind == _QUERY:
            self._answer(item[1], item[2])
        elif kind == _CALL:
            item[1](*item[2])
        else:
            return False  # a late reply or end of an abandoned request
        return True

    def _relative(self, wire_key: str) -> str:
        return wire_key[len(self.prefix):] if wire_key.startswith(self.prefix) else wire_key

    def _deliver(self, wire: _WireSubscriber, wire_key: str, data: bytes | None,
                 urgent_only: bool = False) -> tuple | None:
        """Decode a sample and hand it to the wire's subscriptions (``urgent_only``: to its urgent ones, and
        return the _REST item that carries it to the others at the next pump, or None when there are none)."""
        if not wire.subscriptions:
            return None  # closed while the message waited
        key = self._relative(wire_key)
        if data is None:
            self._count(key, NOT_A_PUT, "a delete sample (hrt never deletes)")
            return None
        try:
            envelope = self.codec.decode(data)
        except EnvelopeError as exc:
            self._count(key, exc.kind, exc.reason)
            return None
        if not urgent_only:
            self._fan_out(wire, key, envelope, urgent=None)
            return None
        self._fan_out(wire, key, envelope, urgent=True)
        if any(not s.urgent for s in wire.subscriptions):
            return (_REST, wire, key, envelope)
        return None

    def _fan_out(self, wire: _WireSubscriber, key: str, envelope: Envelope, urgent: bool | None) -> None:
        """``envelope`` to the open subscriptions of ``wire`` (``urgent``: only those that are, or are not; None:
        all of them)."""
        for subscription in list(wire.subscriptions):  # a callback may close or add subscriptions
            if not subscription.open or (urgent is not None and subscription.urgent != urgent):
                continue
            if subscription.expect is not None and not isinstance(envelope.data, subscription.expect):
                expected = " or ".join(t.__name__ for t in subscription.expect)
                self._count(key, UNEXPECTED_TYPE, f"{envelope.schema} where {expected} was expected")
                continue
            self.delivered += 1
            subscription.callback(key, envelope if subscription.with_envelope else envelope.data)

    def _answer(self, service: ZenohService, query: zenoh.Query) -> None:
        with query:  # dropping the query tells the asker that no more replies come
            if not service.open:
                return
            key = self._relative(str(query.key_expr))
            if query.payload is None:
                self._count(key, NO_PAYLOAD, "a request without payload")
                query.reply_err(f"bad request: no payload on {key}")
                return
            try:
                request = self.codec.decode(query.payload.to_bytes())
            except EnvelopeError as exc:
                self._count(key, exc.kind, exc.reason)
                query.reply_err(f"bad request: {exc.reason}")
                return
            try:
                reply = service.handler(key, request if service.with_envelope else request.data)
                if reply is None:
                    return
                data = self._encode(key, reply)
            except Exception as exc:  # a broken handler must not take the service down
                self._count(key, HANDLER_ERROR, f"the handler raised on a request from {request.sender}: {exc!r}",
                            exc_info=True, what="service error", level=logging.ERROR)
                query.reply_err(f"service error: {type(exc).__name__}: {exc}")
                return
            query.reply(query.key_expr, data, encoding=zenoh.Encoding.APPLICATION_JSON)

    def _read_reply(self, key: str, reply: zenoh.Reply) -> Envelope | None:
        sample = reply.ok
        if sample is None:
            error = reply.err
            message = error.payload.to_string() if error is not None else "?"
            self._count(key, ERROR_REPLY, f"the service answered with an error: {message}", what="request failed")
            return None
        try:
            return self.codec.decode(sample.payload.to_bytes())
        except EnvelopeError as exc:
            self._count(key, exc.kind, f"bad reply: {exc.reason}", what="request failed")
            return None

    def _encode(self, key: str, payload: Any) -> bytes:
        data = _encode_on(key, self.codec, payload, self.sender, self.clock.now_s(), self._seq)
        self._seq += 1
        return data

    def forget_unanswered(self, *keys: str) -> None:
        """Take back the ``no reply`` counts of ``keys``: requests that asked whether a service was there yet (a
        node waiting for its world) went unanswered by design, and are not messages the node lost."""
        for key in keys:
            per_key = self.dropped.get(key)
            if per_key is not None:
                per_key.pop(NO_REPLY, None)
                if not per_key:
                    del self.dropped[key]

    def endpoint(self, sender: str) -> "ZenohEndpoint":
        """Another sender's handle on this bus (same session, same inbox, same pump): how one process runs
        several robots, each publishing as itself (see :class:`ZenohEndpoint`)."""
        return ZenohEndpoint(self, sender)

    def _count(
        self,
        key: str,
        kind: str,
        reason: str,
        n: int = 1,
        log: bool = True,
        exc_info: bool = False,
        what: str = "dropped a message",
        level: int = logging.WARNING,
    ) -> None:
        per_key = self.dropped.setdefault(key, {})
        per_key[kind] = per_key.get(kind, 0) + n
        if not log:
            return
        now_s = self.log_clock.now_s()
        last_s = self._last_report_s.get(key)
        if last_s is not None and now_s - last_s < LOG_INTERVAL_S:
            self._unreported[key] = self._unreported.get(key, 0) + n
            return
        self._last_report_s[key] = now_s
        more = self._unreported.pop(key, 0)
        suffix = f" ({more} more on this key since the last report)" if more else ""
        self.log.log(level, "%s%s: %s: %s%s", self.prefix, key, what, reason, suffix, exc_info=exc_info)

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError("this bus is closed")


def _encode_on(key: str, codec, payload: Any, sender: str, stamp_s: float, seq: int) -> bytes:
    """One envelope for ``key`` from ``sender``; a payload the codec refuses is an error naming the key."""
    try:
        return codec.encode(payload, sender, stamp_s, seq)
    except EnvelopeError as exc:
        raise EnvelopeError(f"cannot send on {key!r}: {exc.reason}", exc.kind) from None


class ZenohEndpoint:
    """One sender's handle on a shared :class:`ZenohBus` (the Zenoh twin of :class:`hrt.bus.InMemoryEndpoint`).

    What it publishes and asks carries its own ``sender`` and ``seq`` in the envelope; what it subscribes to
    and serves arrives through the shared bus's inbox, delivered by the shared :meth:`ZenohBus.pump` (which this
    endpoint's :meth:`pump` calls). :meth:`close` closes only what it opened; the bus and its session stay.
    """

    def __init__(self, bus: ZenohBus, sender: str) -> None:
        if not sender:
            raise ValueError("an endpoint needs a sender id")
        self.bus = bus
        self.sender = sender
        self._seq = 0
        self._opened: list[ZenohSubscription | ZenohService] = []

    @property
    def session(self) -> zenoh.Session:
        return self.bus.session

    @property
    def prefix(self) -> str:
        return self.bus.prefix

    @property
    def clock(self) -> Clock:
        return self.bus.clock

    def _encode(self, key: str, payload: Any) -> bytes:
        data = _encode_on(key, self.bus.codec, payload, self.sender, self.bus.clock.now_s(), self._seq)
        self._seq += 1
        return data

    def publish(self, key: str, payload: Any) -> None:
        self.bus._check_open()
        check_concrete_key(key)
        self.bus._put(key, self._encode(key, payload))

    def subscribe(self, key_expr: str, callback: Callback, with_envelope: bool = False,
                  expect: type | tuple[type, ...] | None = None, urgent: bool = False) -> ZenohSubscription:
        subscription = self.bus.subscribe(key_expr, callback, with_envelope, expect, urgent)
        self._opened.append(subscription)
        return subscription

    def serve(self, key_expr: str, handler: Handler, with_envelope: bool = False) -> ZenohService:
        service = self.bus.serve(key_expr, handler, with_envelope)
        self._opened.append(service)
        return service

    def request(self, key: str, payload: Any, timeout_s: float, deliver_urgent: bool = False) -> Any | None:
        return self.bus._request(key, self._encode(key, payload), timeout_s, deliver_urgent)

    def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
        return self.bus.pump(max_items, timeout_s)

    def close(self) -> None:
        for opened in self._opened:
            opened.close()
        self._opened.clear()


__all__ = ["ZenohBus", "ZenohEndpoint", "ZenohService", "ZenohSubscription", "wire_prefix"]
