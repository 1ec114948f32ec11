"""What the console knows of the mission: the latest of every message it watches, as plain data.

A :class:`MissionSnapshot` is fed the messages the console receives (:meth:`MissionSnapshot.take`) and read by the
pure renderers of :mod:`human_interface.view`. It keeps the latest RobotState and TreeSnapshot per robot, the acks
per command and the last ack per robot, the last mission events, the score, and the victims the teams reported;
and, in a mission with people, the latest HumanState per person, each request seen (``human/<id>/request``) with
the latest reply to it, and the needs arbiter's records (``team/arbiter``); and the team assignment, whose members
are robots of the mission before their first state arrives.
It does no I/O and reads no clock: every message carries its own stamp.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from hrt.messages import (
    Ack, ArbiterRecord, HumanRequest, HumanState, MissionConstants, MissionEvent, RequestStatus, RobotState, Score,
    TeamAssignment, TreeSnapshot, VictimReport,
)

LOG_KEPT = 1000
RECORDS_KEPT = 1000
REQUESTS_KEPT = 1000
CLOSED = ("refused", "served", "failed")


@dataclass(frozen=True)
class KnownVictim:
    victim_id: int
    x_m: float
    y_m: float
    needs_supply: bool
    reported_by: str


@dataclass
class MissionSnapshot:
    constants: MissionConstants | None = None
    states: dict[str, RobotState] = field(default_factory=dict)
    trees: dict[str, TreeSnapshot] = field(default_factory=dict)
    acks: dict[str, dict[str, list[Ack]]] = field(default_factory=dict)  # command id -> robot -> its acks, in order
    last_ack: dict[str, Ack] = field(default_factory=dict)  # robot -> its latest ack
    log: deque[MissionEvent] = field(default_factory=lambda: deque(maxlen=LOG_KEPT))
    score: Score | None = None
    victims: dict[int, KnownVictim] = field(default_factory=dict)
    people: dict[str, HumanState] = field(default_factory=dict)
    requests: dict[str, HumanRequest] = field(default_factory=dict)  # request id -> the request (the latest kept)
    replies: dict[str, RequestStatus] = field(default_factory=dict)  # request id -> the latest reply to it
    records: deque[ArbiterRecord] = field(default_factory=lambda: deque(maxlen=RECORDS_KEPT))
    assignment: TeamAssignment | None = None  # the mission's robots and teams, as the world lists them
    gone: set[str] = field(default_factory=set)  # robots whose node left the mission (robot_left), until back

    def take(self, message: object) -> None:
        """Fold one received message in (types the snapshot does not keep are ignored)."""
        if isinstance(message, RobotState):
            self.states[message.robot_id] = message
        elif isinstance(message, TreeSnapshot):
            self.trees[message.robot_id] = message
        elif isinstance(message, Ack):
            self.acks.setdefault(message.command_id, {}).setdefault(message.robot_id, []).append(message)
            self.last_ack[message.robot_id] = message
        elif isinstance(message, MissionEvent):
            self.log.append(message)
            if message.event == "robot_left":
                self.gone.add(message.robot_id)
            elif message.event == "robot_joined":
                self.gone.discard(message.robot_id)
        elif isinstance(message, Score):
            self.score = message
        elif isinstance(message, VictimReport):
            for victim_id, (x_m, y_m), needs in zip(message.victim_ids, message.xy_m, message.needs_supply):
                self.victims[victim_id] = KnownVictim(victim_id, x_m, y_m, needs, message.robot_id)
        elif isinstance(message, MissionConstants):
            self.constants = message
        elif isinstance(message, HumanState):
            self.people[message.human_id] = message
        elif isinstance(message, HumanRequest):
            self.requests[message.request_id] = message
            if len(self.requests) > REQUESTS_KEPT:
                self.requests.pop(next(iter(self.requests)))
        elif isinstance(message, RequestStatus):
            self.replies[message.request_id] = message
            if len(self.replies) > REQUESTS_KEPT:
                self.replies.pop(next(iter(self.replies)))
        elif isinstance(message, ArbiterRecord):
            self.records.append(message)
        elif isinstance(message, TeamAssignment):
            self.assignment = message

    def kinds(self) -> dict[str, str]:
        """Robot id -> kind, for every robot of the team assignment and every robot seen (a robot may be in the
        mission before its first state arrives, or publish states without being in the assignment)."""
        members = {m.robot_id: m.kind for m in self.assignment.members} if self.assignment is not None else {}
        return members | {robot_id: state.kind for robot_id, state in self.states.items()}

    def specialties(self) -> dict[str, str]:
        """Person id -> specialty, for every person seen."""
        return {human_id: state.specialty for human_id, state in self.people.items()}

    def open_requests(self, human_id: str) -> list[tuple[str, HumanRequest | None, RequestStatus]]:
        """(request id, the request if seen, its latest reply) of a person's requests not yet closed."""
        return [(rid, self.requests.get(rid), status) for rid, status in self.replies.items()
                if status.human_id == human_id and status.status not in CLOSED]
