"""Helpers for the tests that run real Zenoh sessions on loopback: free endpoints, peer pairs, bounded waits."""

from __future__ import annotations

import contextlib
import socket
from collections.abc import Callable, Iterator
from typing import ClassVar

import msgspec
import zenoh

from comms.zenoh_config import build_config, open_session
from hrt.clock import WallClock
from hrt.envelope import EnvelopeCodec

WAIT_S = 10.0  # a bound on waits that normally end in milliseconds; only a broken bus reaches it


class Pose(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    SCHEMA: ClassVar[str] = "hrt.pose/1"
    x_m: float
    y_m: float


class Where(msgspec.Struct, frozen=True):
    SCHEMA: ClassVar[str] = "hrt.where/1"
    robot_id: str


def codec(max_payload_bytes: int = 4096) -> EnvelopeCodec:
    return EnvelopeCodec([Pose, Where], max_payload_bytes=max_payload_bytes)


def free_tcp_endpoint() -> str:
    """A loopback TCP endpoint whose port the kernel just handed out (free unless someone grabs it meanwhile)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{probe.getsockname()[1]}"


@contextlib.contextmanager
def peer_pair() -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    """Two connected sessions on loopback: a listening peer and a client of it (multicast scouting off).

    A client, because a peer that connects waits out Zenoh's scouting delay (0.5 s) about every other open.
    """
    listen = free_tcp_endpoint()
    with open_session(build_config(mode="peer", listen=[listen])) as first:
        with open_session(build_config(mode="client", connect=[listen])) as second:
            yield first, second


def eventually(condition: Callable[[], bool], pump: Callable[[], object] = lambda: None, wait_s: float = WAIT_S) -> None:
    """Pump until ``condition()`` holds; fail after ``wait_s`` of real time."""
    clock = WallClock()
    while not condition():
        if clock.now_s() > wait_s:
            raise AssertionError(f"condition not met within {wait_s} s")
        pump()
        clock.sleep_until(clock.now_s() + 0.002)
