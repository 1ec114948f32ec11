"""The mission log: every event of a live mission, one JSON object per line, that survives a crash.

The world service appends each event (:class:`hrt.messages.MissionEvent`) as it happens and flushes it to the
operating system before it answers the request that caused it, so an event a robot was told about is in the
file even if any process is killed with ``kill -9`` the moment after; the file is fsynced at least once a
second (on a :class:`hrt.clock.Clock` of real time), so that at most the last second can be lost if the machine
itself goes down. The file is append-only: a restarted world service (``hrt world --resume LOG``) reads it back,
rebuilds its state from it and appends to it.

:func:`read_log` tolerates a last line torn by a crash (it is reported, not fatal); :func:`summarise` is what
``hrt log FILE`` prints.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from hrt.clock import Clock
from hrt.messages import Ack, MissionEvent

_encoder = msgspec.json.Encoder()
_decoder = msgspec.json.Decoder(MissionEvent)


class MissionLog:
    """An append-only JSON Lines file of mission events."""

    def __init__(self, path: str | Path, clock: Clock, fsync_every_s: float = 1.0) -> None:
        self.path = Path(path)
        self.clock = clock
        self.fsync_every_s = float(fsync_every_s)
        self._file = open(self.path, "ab")
        self._last_sync_s = clock.now_s()
        self._dirty = False
        self.written = 0

    def append(self, event: MissionEvent) -> None:
        self._file.write(_encoder.encode(event) + b"\n")
        self._file.flush()  # in the OS's hands now: survives the process being killed
        self._dirty = True
        self.written += 1
        self.tick()

    def tick(self) -> None:
        """fsync if something was written and a second has passed since the last one."""
        if self._dirty and self.clock.now_s() - self._last_sync_s >= self.fsync_every_s:
            self.sync()

    def sync(self) -> None:
        os.fsync(self._file.fileno())
        self._dirty = False
        self._last_sync_s = self.clock.now_s()

    def close(self) -> None:
        if not self._file.closed:
            self.sync()
            self._file.close()

    def __enter__(self) -> "MissionLog":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


@dataclass
class LogRead:
    events: list[MissionEvent]
    bad_lines: list[int] = field(default_factory=list)  # 1-based numbers of lines that were not events


def read_log(path: str | Path) -> LogRead:
    """Every event of a log; lines that are not events (a line torn by a crash) are listed, not fatal."""
    events, bad = [], []
    with open(path, "rb") as f:
        for number, line in enumerate(f, start=1):
            line = line.strip()
            if not line:
                continue
            try:
                events.append(_decoder.decode(line))
            except (msgspec.DecodeError, msgspec.ValidationError):
                bad.append(number)
    return LogRead(events, bad)


def ack_event(ack: Ack, stamp_s: float) -> MissionEvent:
    """A robot's answer to a command as a line of the log (event ``ack``): who answered which command how, by
    which operator, and ``count`` 1 for an accepted one (what :func:`commands_obeyed` counts)."""
    return MissionEvent(event="ack", stamp_s=stamp_s, robot_id=ack.robot_id,
                        detail=f"{ack.command_id} {ack.verb} {ack.status} by {ack.operator or '?'}"
                               + (f": {ack.reason}" if ack.reason else ""),
                        count=int(ack.status == "accepted"))


def commands_obeyed(events: list[MissionEvent]) -> Counter[str]:
    """Per robot, the commands it accepted: the ``ack`` events, whose ``count`` is 1 for an accepted command."""
    obeyed: Counter[str] = Counter()
    for e in events:
        if e.event == "ack" and e.count:
            obeyed[e.robot_id] += e.count
    return obeyed


@dataclass
class LogSummary:
    events: int
    by_type: dict[str, int]
    rescued: int
    rescued_by: dict[str, int]
    picked_up_by: dict[str, int]
    robots: list[str]
    people: list[str]
    first_s: float
    last_s: float
    bad_lines: list[int]


# events whose ``robot_id`` names a person, not a robot (hrt.human_side: who walked, asked, was refused, is in danger)
PERSON_EVENTS = frozenset({"walk", "danger", "safe", "request", "request_refused"})
# ... of which these may name someone the mission does not have (a request for an unknown person, refused)
_MAYBE_NOBODY = frozenset({"request_refused"})


def summarise(read: LogRead) -> LogSummary:
    by_type = Counter(e.event for e in read.events)
    rescued_by: Counter[str] = Counter()
    picked: Counter[str] = Counter()
    robots = set()
    people = set()
    for e in read.events:
        if e.robot_id and e.event not in _MAYBE_NOBODY:
            (people if e.event in PERSON_EVENTS else robots).add(e.robot_id)
        if e.event == "drop_off":
            rescued_by[e.robot_id] += e.count
        elif e.event == "pick_up":
            picked[e.robot_id] += len(e.victims)
    stamps = [e.stamp_s for e in read.events]
    return LogSummary(
        events=len(read.events),
        by_type=dict(sorted(by_type.items())),
        rescued=sum(rescued_by.values()),
        rescued_by=dict(sorted(rescued_by.items())),
        picked_up_by=dict(sorted(picked.items())),
        robots=sorted(robots),
        people=sorted(people),
        first_s=min(stamps, default=0.0),
        last_s=max(stamps, default=0.0),
        bad_lines=read.bad_lines,
    )
