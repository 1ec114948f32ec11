"""Team formation: which robots work together, as a :class:`hrt.messages.TeamAssignment` the brains receive.

The paper's experiments have two cases: a cooperating team of every robot (``all``), or one team per kind
whose members do not interact with the other kinds. Within a team, the searchers split the rescue area into
strips side by side in the order the robots are listed. The needs arbiter (a later part) replaces this
function with one that weighs human and robot needs; the brains only ever see the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hrt.capabilities import RobotKind
from hrt.messages import TeamAssignment, TeamMember
from hrt.world import Rect


@dataclass(frozen=True)
class Candidate:
    """A robot that can be put in a team: who it is, what it is, what it senses from where it starts."""

    robot_id: str
    kind: RobotKind
    sensing_range_m: float
    x_m: float
    y_m: float


def sees_whole_area(sensing_range_m: float, x_m: float, y_m: float, area: Rect) -> bool:
    """Its sensing covers every corner of ``area`` from (x, y)."""
    corners = ((area.x_min_m, area.y_min_m), (area.x_min_m, area.y_max_m), (area.x_max_m, area.y_min_m),
               (area.x_max_m, area.y_max_m))
    return max(math.hypot(cx - x_m, cy - y_m) for cx, cy in corners) <= sensing_range_m


def form_teams(candidates: list[Candidate], cooperative: bool, rescue_area: Rect, revision: int = 0) -> TeamAssignment:
    """One team of everyone (``all``) when the robots cooperate, else one team per kind (named by the kind)."""
    team_of = ["all" if cooperative else c.kind.value for c in candidates]
    sizes = {t: team_of.count(t) for t in team_of}
    seen: dict[str, int] = {}
    members = []
    for candidate, team in zip(candidates, team_of):
        index = seen.get(team, 0)
        seen[team] = index + 1
        members.append(TeamMember(
            robot_id=candidate.robot_id,
            kind=candidate.kind.value,
            team=team,
            strip_index=index,
            strip_count=sizes[team],
            sees_whole_area=sees_whole_area(candidate.sensing_range_m, candidate.x_m, candidate.y_m, rescue_area),
        ))
    return TeamAssignment(members=tuple(members), revision=revision)
