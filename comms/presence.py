"""Presence of the mission's nodes through Zenoh liveliness tokens at ``hrt/<mission>/alive/<id>``.

A node :meth:`~Presence.announce`\\ s its id: the token lives as long as its session (or until :meth:`close`), and
Zenoh withdraws it when the process dies: at once when the process is killed (its TCP link closes; STACK.md
measured about 8 ms), and after the link lease when it hangs (1 s with ``comms.zenoh_config``'s settings).

Watchers get ``callback(node_id, alive)`` for every token that appears or goes, starting with the ones already
there (history); :attr:`Presence.alive` is the set they describe. (Zenoh's one-shot liveliness query is not
offered: from a client it came back empty in about 1 of 4 tries in the first moments after connecting, even once
in a while later, where the watch's history missed nothing.) Like bus messages, events are only enqueued on Zenoh's thread and delivered by a pump in the
caller's thread: by the given :class:`~comms.zenoh_bus.ZenohBus`'s :meth:`~comms.zenoh_bus.ZenohBus.pump` when
there is one (so a node loop waits on one inbox), else by :meth:`Presence.pump`.
"""

from __future__ import annotations

import queue
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from comms.zenoh_bus import ZenohBus, wire_prefix

PresenceCallback = Callable[[str, bool], None]


def check_node_id(node_id: str) -> str:
    """``node_id`` unchanged if it can be one key chunk; ValueError otherwise."""
    if not node_id or any(c in node_id for c in "/*$?#") or node_id.strip() != node_id:
        raise ValueError(f"a node id must be one key chunk without '/', '*', '$', '?', '#' or spaces: {node_id!r}")
    return node_id


@dataclass
class PresenceWatch:
    """What :meth:`Presence.watch` returns; :meth:`close` undeclares its liveliness subscriber."""

    callback: PresenceCallback
    _subscriber: Any = None
    open: bool = True

    def close(self) -> None:
        if self.open:
            self.open = False
            self._subscriber.undeclare()


class Presence:
    """Announce this node and watch the others on ``hrt/<mission>/alive/*``."""

    def __init__(self, session: zenoh.Session, mission: str, bus: ZenohBus | None = None) -> None:
        self.session = session
        self.prefix = wire_prefix(mission) + "alive/"
        self._bus = bus
        self._own_inbox: queue.SimpleQueue[tuple] = queue.SimpleQueue()
        self._tokens: dict[str, zenoh.LivelinessToken] = {}
        self._watches: list[PresenceWatch] = []
        self.alive: set[str] = set()
        """The nodes seen alive by the events delivered so far."""
        self.closed = False

    def __enter__(self) -> "Presence":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def announce(self, node_id: str) -> None:
        """Declare this process's token for ``node_id`` (once per id; withdrawn on close or death)."""
        check_node_id(node_id)
        if node_id in self._tokens:
            raise ValueError(f"node {node_id!r} is already announced by this process")
        self._tokens[node_id] = self.session.liveliness().declare_token(self.prefix + node_id)

    def withdraw(self, node_id: str) -> None:
        """Undeclare the token of ``node_id`` (it is seen gone, as if the node had ended)."""
        token = self._tokens.pop(node_id, None)
        if token is not None:
            token.undeclare()

    def watch(self, callback: PresenceCallback, node_expr: str = "*") -> PresenceWatch:
        """``callback(node_id, alive)`` for the tokens matching ``alive/<node_expr>``, present ones first."""
        watch = PresenceWatch(callback)

        def on_sample(sample: zenoh.Sample) -> None:
            event = (watch, str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)
            if self._bus is not None:
                self._bus.enqueue_call(self._deliver, *event)
            else:
                self._own_inbox.put(event)

        watch._subscriber = self.session.liveliness().declare_subscriber(
            self.prefix + node_expr, zenoh.handlers.Callback(on_sample, indirect=False), history=True
        )
        self._watches.append(watch)
        return watch

    def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
        """Deliver queued events when this Presence has no bus (with one, the bus's pump does it)."""
        delivered = 0
        if max_items is None:
            max_items = max(1, self._own_inbox.qsize())  # what is queued now, not a flood that keeps coming
        while delivered < max_items:
            try:
                event = self._own_inbox.get(timeout=timeout_s) if delivered == 0 and timeout_s > 0 else (
                    self._own_inbox.get_nowait()
                )
            except queue.Empty:
                break
            self._deliver(*event)
            delivered += 1
        return delivered

    def close(self) -> None:
        """Withdraw every token of this process and stop every watch."""
        if self.closed:
            return
        self.closed = True
        for node_id in list(self._tokens):
            self.withdraw(node_id)
        for watch in self._watches:
            watch.close()

    def _deliver(self, watch: PresenceWatch, wire_key: str, alive: bool) -> None:
        if not watch.open:
            return
        node_id = wire_key[len(self.prefix):]
        if alive:
            self.alive.add(node_id)
        else:
            self.alive.discard(node_id)
        watch.callback(node_id, alive)
