"""What every process of a live mission does the same way: open its bus and its presence, build its clock.

A node opens one Zenoh session from the shared flags (:mod:`comms.zenoh_config`), puts a
:class:`~comms.zenoh_bus.ZenohBus` over it with the envelope codec of every message type, announces itself by a
liveliness token (``alive/<id>``), and watches the others. Mission time is not known when a node starts: its
clock is a :class:`MissionClock` that reads 0 until the world service says when mission time began
(:class:`hrt.messages.MissionStart`), then the shared :class:`hrt.clock.WallClock` of that epoch and speed.
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import signal
import threading
from contextlib import contextmanager
from typing import Iterator, Mapping

from comms.presence import Presence
from comms.zenoh_bus import ZenohBus
from comms.zenoh_config import config_from_args
from hrt.clock import Clock, LockstepClock, WallClock
from hrt.envelope import EnvelopeCodec
from hrt.messages import MESSAGE_TYPES, MissionStart

log = logging.getLogger("hrt.node")


class MissionClock:
    """The Clock port of a node: 0 until :meth:`start`, then mission time from the shared epoch and speed."""

    def __init__(self) -> None:
        self._clock: Clock = LockstepClock()
        self.speed = 1.0
        self.started = False

    def start(self, start: MissionStart) -> None:
        self._clock = WallClock(start.speed, start.epoch_unix_s)
        self.speed = start.speed
        self.started = True

    def now_s(self) -> float:
        return self._clock.now_s()

    def sleep_until(self, t_s: float) -> None:
        self._clock.sleep_until(t_s)


def codec() -> EnvelopeCodec:
    return EnvelopeCodec(MESSAGE_TYPES)


@contextmanager
def open_node(args: argparse.Namespace, node_id: str, clock: Clock) -> Iterator[tuple[ZenohBus, Presence]]:
    """The node's bus and presence (closed, in that order, on leaving). With ``--credentials`` it logs in to the
    mission's router as ``--user`` (default: its role's user, ``world`` or ``robot``)."""
    config = config_from_args(args)
    if getattr(args, "credentials", None):
        from comms.zenoh_auth import apply_settings, client_auth_settings, load_credentials

        user = args.user or ("world" if node_id == "world" else "robot")
        apply_settings(config, client_auth_settings(load_credentials(args.credentials), user))
    bus = ZenohBus.open(config, args.mission, codec(), node_id, clock, log=logging.getLogger(f"hrt.bus.{node_id}"))
    try:
        presence = Presence(bus.session, args.mission, bus=bus)
        try:
            yield bus, presence
        finally:
            presence.close()
    finally:
        report_drops(bus, node_id)
        bus.close()


def report_drops(bus: ZenohBus, node_id: str) -> None:
    """One line per key: how many messages the bus dropped there, by reason (for the node's log)."""
    for key, reasons in sorted(bus.dropped.items()):
        counts = ", ".join(f"{reason} x{n}" for reason, n in sorted(reasons.items()))
        log.warning("%s: dropped on %s%s: %s", node_id, bus.prefix, key, counts)


def report_refused(refused: Mapping[tuple[str, str], int], node_id: str) -> None:
    """One line per key and reason: the well-formed messages a node dropped all the same (a command for nobody
    of the mission, a payload of another type), as :func:`report_drops` does for the malformed ones."""
    for (key, why), n in sorted(refused.items()):
        log.warning("%s: refused on %s: %s x%d", node_id, key, why, n)


def settle_heap() -> None:
    """Once a node is set up: collect what start-up left, and freeze the rest out of the collector's sight.

    A node's long-lived objects (its scenario, trees, codec, Zenoh handles: hundreds of thousands of them) would
    otherwise be traversed by every full collection, which then held a robot or the world service for 15-50 ms
    now and then -- long enough to make a command's acknowledgements late (bench/bench_mission.py ``acks``).
    Frozen objects are never freed, which is what they would be anyway.
    """
    gc.collect()
    gc.freeze()


PARENT_ENV = "HRT_LAUNCHER_PID"


class StopFlag:
    """Set by SIGTERM or SIGINT (or by the caller): the node loop ends cleanly at its next pump. A node that
    ``hrt mission`` started (``HRT_LAUNCHER_PID`` in its environment) also ends when the launcher is gone, so
    that a launcher killed outright leaves no orphan behind."""

    def __init__(self) -> None:
        self._event = threading.Event()
        parent = os.environ.get(PARENT_ENV, "")
        self._parent = int(parent) if parent.isdigit() else None

    def install(self) -> "StopFlag":
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self._event.set())
        return self

    def set(self) -> None:
        self._event.set()

    def __call__(self) -> bool:
        if self._parent is not None and os.getppid() != self._parent:
            self._event.set()
        return self._event.is_set()
