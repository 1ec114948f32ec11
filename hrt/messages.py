"""Every message that crosses a bus, as msgspec Structs: units in field names, ids instead of numpy masks.

Each type names its wire schema in ``SCHEMA`` (``hrt.<type>/<version>``); :data:`MESSAGE_TYPES` lists them
all, so the envelope codec (:mod:`hrt.envelope`) can check every payload and ``hrt schema`` can print the JSON
Schema of each. Positions are local ENU metres from the mission origin (x east, y north). Victims are named
by their integer id (0 .. ``victim_count - 1``, handed out by the world).

Keys for each message are built by :mod:`hrt.keys`.
"""

from __future__ import annotations

import functools
from typing import Annotated, ClassVar, Literal

import msgspec

from hrt.world import Place, Rect

# -- negotiation (team/**) ---------------------------------------------------------------------------------


class ConflictGroup(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Robots heading into each other, with what the right-of-way rule needs to know about each."""

    SCHEMA: ClassVar[str] = "hrt.conflict_group/1"
    members: tuple[str, ...]
    energy: tuple[float, ...]  # energy fraction of each member, same order
    xy: tuple[tuple[float, float], ...]
    heading: tuple[tuple[float, float], ...]  # unit vectors, (0, 0) when not moving
    first: str = ""  # who goes first by :func:`hrt.negotiation.right_of_way`, filled in by the monitor

    def goes_first(self) -> str:
        if self.first:
            return self.first
        from hrt.negotiation import right_of_way

        return right_of_way(self.members, self.energy)


class Conflicts(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One decision tick's conflict groups (``team/conflicts``)."""

    SCHEMA: ClassVar[str] = "hrt.conflicts/1"
    groups: tuple[ConflictGroup, ...]


class VictimReport(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Victims a robot newly sensed (or whose need of a resource it saw change), for its teammates.

    It reaches the teammates within ``com_range_m`` of where the sender was (``sender_xy_m``): a live node
    drops a report from farther away, as the lockstep runner does."""

    SCHEMA: ClassVar[str] = "hrt.victim_report/1"
    robot_id: str
    victim_ids: tuple[int, ...]
    xy_m: tuple[tuple[float, float], ...]  # same order as victim_ids
    needs_supply: tuple[bool, ...]  # it needs a resource before it can be carried (now)
    sender_xy_m: tuple[float, float] = (0.0, 0.0)
    com_range_m: float = 0.0


class Bid(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A robot asks its team's market for one of its best few victims (``team/<team>/bid``)."""

    SCHEMA: ClassVar[str] = "hrt.bid/1"
    robot_id: str
    task: Literal["carry", "supply"]
    victims: tuple[int, ...]  # best first
    cost_s: tuple[float, ...]  # expected time to serve each victim (lower is a higher expected utility)
    # per victim: the rest of the round the bidder plans around it (reserved for it if it wins that victim)
    round_plans: tuple[tuple[int, ...], ...] = ()


class Release(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A robot gives a task back, or says it is done (``team/<team>/release``)."""

    SCHEMA: ClassVar[str] = "hrt.release/1"
    robot_id: str
    task: Literal["carry", "supply"]
    victim: int  # -1: none (only the round's reservations end)
    done: bool = False  # served: the victim stays owned, so nobody is sent after it again
    round_over: bool = False  # its round is over (delivered, or gone to recharge): its reservations end


class Awards(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One round of the auction: what each bidder won (None: nothing), and every victim now owned, by task."""

    SCHEMA: ClassVar[str] = "hrt.awards/1"
    won: dict[str, int | None]
    owned: dict[str, tuple[int, ...]]  # task -> victims owned (awarded or reserved), ascending
    reserved: dict[str, tuple[int, ...]] = {}  # robot -> the victims of its round plan still reserved for it


class TeamMember(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    robot_id: str
    kind: str
    team: str
    strip_index: int  # it sweeps strip ``strip_index`` of ``strip_count`` of the rescue area
    strip_count: int
    sees_whole_area: bool  # its sensing covers the whole rescue area from where it starts


class TeamAssignment(msgspec.Struct, frozen=True, forbid_unknown_fields=True, dict=True):
    """Who is in which team (``team/assignment``): produced by team formation, received by every brain."""

    SCHEMA: ClassVar[str] = "hrt.team_assignment/1"
    members: tuple[TeamMember, ...]
    revision: int = 0

    def member(self, robot_id: str) -> TeamMember | None:
        """The first member of that id (None when it is in no team)."""
        return self._by_id.get(robot_id)

    def team_of(self, team: str) -> tuple[TeamMember, ...]:
        return self._by_team.get(team, ())

    # Indexed once per assignment (``dict=True`` gives the struct a __dict__ for them; the wire is unchanged):
    # every one of a thousand brains asks for itself and its team, which cost O(n) each by scanning.
    @functools.cached_property
    def _by_id(self) -> dict[str, TeamMember]:
        found: dict[str, TeamMember] = {}
        for m in self.members:
            found.setdefault(m.robot_id, m)
        return found

    @functools.cached_property
    def _by_team(self) -> dict[str, tuple[TeamMember, ...]]:
        teams: dict[str, list[TeamMember]] = {}
        for m in self.members:
            teams.setdefault(m.team, []).append(m)
        return {team: tuple(members) for team, members in teams.items()}


# -- the world service (world/**) ----------------------------------------------------------------------------


class MissionConstants(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """What a robot is told once at the start: the places, reach and handling times, the victims' id range."""

    SCHEMA: ClassVar[str] = "hrt.mission_constants/1"
    area: Rect
    rescue_area: Rect
    shelter: Place
    charger: Place
    reach_m: float
    pick_up_time_s: float
    drop_off_time_s: float
    supply_time_s: float
    recharge_time_s: float
    victim_count: int


class ConstantsRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A robot asks the world for the mission constants (and the team assignment, the start)."""

    SCHEMA: ClassVar[str] = "hrt.constants_request/1"
    robot_id: str


class SenseRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A robot asks what its sensors see from (x, y) with its range (``world/sense``)."""

    SCHEMA: ClassVar[str] = "hrt.sense_request/1"
    robot_id: str
    x_m: float
    y_m: float
    range_m: float


class Sighting(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """What a robot's sensors see now: the waiting victims in range, and those in range that are gone."""

    SCHEMA: ClassVar[str] = "hrt.sighting/1"
    waiting_ids: tuple[int, ...]
    waiting_xy_m: tuple[tuple[float, float], ...]
    needs_supply: tuple[bool, ...]
    gone_ids: tuple[int, ...]
    robots_xy_m: tuple[tuple[float, float], ...] = ()  # other robots near it, nearest first (last known places)
    robots_v_m_s: tuple[tuple[float, float], ...] = ()  # their velocities then, in the same order (empty: unknown)
    robots_age_s: tuple[float, ...] = ()  # how old each of those places is (mission seconds)
    # people near it (and the one its task is for, wherever they are), nearest first: what it keeps safe
    people_ids: tuple[str, ...] = ()
    people_xy_m: tuple[tuple[float, float], ...] = ()  # same order as people_ids


Rule = Literal["pick_up", "supply", "drop_off", "restock", "recharge", "hand_over"]


class RuleRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A robot asks the world to apply a rule where its body is."""

    SCHEMA: ClassVar[str] = "hrt.rule_request/1"
    robot_id: str
    rule: Rule
    x_m: float
    y_m: float
    victims: tuple[int, ...] = ()
    load: int = 0
    capacity: int = 0
    resources_left: int = 0
    human_id: str = ""  # hand_over: to whom
    units: int = 0  # hand_over: how many units of resource


class RuleReply(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The world's answer to a rule: yes or no, with the reason."""

    SCHEMA: ClassVar[str] = "hrt.rule_reply/1"
    ok: bool
    reason: str = ""
    count: int = 0  # victims delivered by a drop-off


class Score(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The mission's score so far (``world/score``, on change)."""

    SCHEMA: ClassVar[str] = "hrt.score/1"
    rescued: int
    victims: int
    victims_found: int
    supplies: int
    recharges: int
    rescued_by: dict[str, int] = {}


class MissionEvent(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One line of the mission log (``log``)."""

    SCHEMA: ClassVar[str] = "hrt.mission_event/1"
    event: str
    stamp_s: float
    robot_id: str = ""
    victims: tuple[int, ...] = ()
    detail: str = ""
    count: int = 0


class MissionStart(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """When mission time zero was (Unix seconds) and how fast it runs: every node builds its clock from it."""

    SCHEMA: ClassVar[str] = "hrt.mission_start/1"
    mission: str
    scenario: str
    seed: int
    epoch_unix_s: float
    speed: float
    duration_s: float


class MissionEnd(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The mission is over (``world/end``): why, when, and the final score. Every robot holds and leaves."""

    SCHEMA: ClassVar[str] = "hrt.mission_end/1"
    reason: str
    stamp_s: float
    score: Score


class Tick(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Lockstep over the bus: every node advances to ``now_s`` and decides if ``decide`` (then reports done)."""

    SCHEMA: ClassVar[str] = "hrt.tick/1"
    step: int
    now_s: float
    decide: bool


class BodyRow(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A kinematic body's whole state (one row of the fleet), for lockstep over the bus."""

    x_m: float
    y_m: float
    goal_x_m: float
    goal_y_m: float
    speed_m_s: float
    mode: int  # index into hrt.body.BodyMode
    energy_fraction: float
    busy_until_s: float
    charge_until_s: float


class ReportBatch(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    victim_ids: tuple[int, ...]
    xy_m: tuple[tuple[float, float], ...]
    needs_supply: tuple[bool, ...]


class StepInput(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Lockstep over the bus: everything a robot's brain gets at one decision tick, from the world service
    that steps the mission (the lockstep runner's inbox, body and deliveries, in the runner's order)."""

    SCHEMA: ClassVar[str] = "hrt.step_input/1"
    robot_id: str
    step: int
    now_s: float
    charging: bool  # the runner does not tick a charging robot's tree (unless an operator order is in force)
    body: BodyRow
    awards: tuple[Awards, ...] = ()  # delivered since its last step, in order
    commands: tuple[Command, ...] = ()
    sensed: Sighting | None = None
    seen_all_waiting: tuple[int, ...] | None = None  # it sees the whole area: every waiting victim
    seen_all_xy_m: tuple[tuple[float, float], ...] = ()  # every victim's position (by id)
    seen_all_needing: tuple[int, ...] = ()  # victims that need a resource now
    reports: tuple[ReportBatch, ...] = ()
    conflict: ConflictGroup | None = None


class StepOutput(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """What a robot's brain did at one lockstep tick: its body afterwards and what it published."""

    SCHEMA: ClassVar[str] = "hrt.step_output/1"
    robot_id: str
    step: int
    ticked: bool
    body: BodyRow
    reports: tuple[VictimReport, ...] = ()
    releases: tuple[Release, ...] = ()
    bids: tuple[Bid, ...] = ()
    acks: tuple["Ack", ...] = ()
    rounds: int = 0
    yields: int = 0
    sees_whole_area: bool = False
    operator_mode: str = ""


class TickDone(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Lockstep over the bus: a node finished a step."""

    SCHEMA: ClassVar[str] = "hrt.tick_done/1"
    node_id: str
    step: int


# -- robots (robot/**) ---------------------------------------------------------------------------------------

Verb = Literal["pause", "resume", "abort", "goto", "return", "estop", "release"]
VERBS: tuple[str, ...] = ("pause", "resume", "abort", "goto", "return", "estop", "release")


# a name or id a command carries: robots echo the id and the operator's name in every ack and the mission log keeps
# them, so one command cannot make either grow by megabytes
CommandText = Annotated[str, msgspec.Meta(max_length=128)]


class Command(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """An operator command on ``robot/<target>/cmd``: target is a robot id, a kind, or ``all``."""

    SCHEMA: ClassVar[str] = "hrt.command/1"
    command_id: CommandText
    verb: Verb
    target: CommandText
    operator: CommandText = ""
    x_m: float | None = None  # goto
    y_m: float | None = None
    place: Literal["shelter", "charger"] = "shelter"  # return


AckStatus = Literal["accepted", "rejected", "done"]


class Ack(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A robot's answer to a command (``robot/<id>/ack``): accepted, rejected (with the reason) or done."""

    SCHEMA: ClassVar[str] = "hrt.ack/1"
    command_id: str
    robot_id: str
    verb: str
    status: AckStatus
    reason: str = ""
    operator: str = ""
    stamp_s: float = 0.0


class RobotState(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """What a robot publishes at a fixed rate on ``robot/<id>/state``."""

    SCHEMA: ClassVar[str] = "hrt.robot_state/1"
    robot_id: str
    kind: str
    team: str
    stamp_s: float
    x_m: float
    y_m: float
    z_m: float
    vx_m_s: float
    vy_m_s: float
    energy_fraction: float
    body_mode: str  # hrt.body.BodyMode
    operator_mode: str  # "" (none), paused, goto, return, estop
    need: str  # the branch of the needs tree that runs: operator, safety, basic, capability ...
    task: str  # what it is doing, in a few words
    load: int
    award: int | None
    rounds: int
    needs: dict[str, float] = {}
    resources_left: int = 0  # units of resource on board (a supplier's)


class RobotFault(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A scripted fault the world service plays on a live robot (``robot/<id>/fault``): ``fail`` (it stops for
    good), ``drain`` (its battery is left at ``energy_fraction``), ``link`` (its team radio is down for
    ``duration_s``; 0: for good)."""

    SCHEMA: ClassVar[str] = "hrt.robot_fault/1"
    robot_id: str
    kind: Literal["fail", "drain", "link"]
    energy_fraction: float = 0.1
    duration_s: float = 0.0
    stamp_s: float = 0.0


class TreeSnapshot(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The robot's behaviour tree after a tick, published when the running branch changes."""

    SCHEMA: ClassVar[str] = "hrt.tree_snapshot/1"
    robot_id: str
    stamp_s: float
    tip: str  # the deepest running behaviour
    active_path: tuple[str, ...]  # root .. tip
    drawing: str  # py_trees' unicode drawing with statuses


# -- humans in the team (human/**) and the needs arbiter ----------------------------------------------------

RequestKind = Literal["supplies", "carry", "scout", "escort"]
REQUEST_KINDS: tuple[str, ...] = ("supplies", "carry", "scout", "escort")
# the kind of request each optional field of HumanRequest belongs to (the console's options: duration for duration_s)
REQUEST_FIELD_KIND: dict[str, str] = {"victim": "carry", "zone": "scout", "units": "supplies", "duration_s": "escort"}



class HumanRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A person asks the robots for help (``human/<id>/request``): bring supplies to me, carry this victim,
    scout zone Z, escort me. The needs arbiter answers on ``human/<id>/reply`` (:class:`RequestStatus`)."""

    SCHEMA: ClassVar[str] = "hrt.human_request/1"
    request_id: CommandText  # the world logs it and every reply echoes it: bounded like a command's id
    human_id: CommandText
    kind: RequestKind
    victim: int | None = None  # carry: the victim's id (None: the waiting victim nearest to the person)
    zone: str = ""  # scout: a zone the scenario names
    units: int = 1  # supplies: how many units of resource
    duration_s: float = 60.0  # escort: how long after the robot has joined the person
    stamp_s: float = 0.0


RequestState = Literal["accepted", "refused", "assigned", "served", "failed"]


class RequestStatus(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """What became of a request (``human/<id>/reply``): refused with the reason, assigned to robots, served."""

    SCHEMA: ClassVar[str] = "hrt.request_status/1"
    request_id: str
    human_id: str
    status: RequestState
    reason: str = ""
    robots: tuple[str, ...] = ()
    stamp_s: float = 0.0


class HumanState(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Where a person is and what they need now (``human/<id>/state``): what robots keep clear of."""

    SCHEMA: ClassVar[str] = "hrt.human_state/1"
    human_id: str
    specialty: str
    stamp_s: float
    x_m: float
    y_m: float
    vx_m_s: float
    vy_m_s: float
    need: str  # the most urgent unmet need: safety, basic, capability, or "" (all met)
    activity: str  # walking, resting, stabilising, waiting, retreating, idle
    kit: int = 0  # a medic's care kits left


TaskKind = Literal["supplies", "carry", "scout", "escort", "none"]


class TaskOrder(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The arbiter tasks one robot for a person (``robot/<id>/task``); kind ``none`` withdraws the order.

    ``lead`` does what was asked (hands over, carries, sweeps, escorts); ``support`` goes along to the site,
    keeping clear of the person, until the request is served."""

    SCHEMA: ClassVar[str] = "hrt.task_order/1"
    order_id: str  # the request (or safety need) it serves
    robot_id: str
    kind: TaskKind
    role: Literal["lead", "support"] = "lead"
    human_id: str = ""
    victim: int | None = None
    x_m: float = 0.0  # the site: the victim, the zone's centre, the person when ordered
    y_m: float = 0.0
    zone: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # scout: x_min, x_max, y_min, y_max
    units: int = 1
    duration_s: float = 0.0  # escort: how long after joining (0: until withdrawn)
    revision: int = 0


class ScoredTeam(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One candidate team the arbiter weighed: its members, whether it meets the requirement, its score."""

    robots: tuple[str, ...]
    kinds: tuple[str, ...]
    feasible: bool
    reason: str = ""  # why it is not feasible
    distance_m: float = 0.0  # l: how far its farthest member is from the site
    round_s: float = 0.0  # the paper's lambda = E[T] of a round trip for this team
    utility: float = 0.0  # expected rounds of service within the horizon (Eq. 9's objective)
    energy_percent: float = 0.0  # the trip's energy, summed over the members


class ArbiterRecord(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One decision of the needs arbiter, explained (``team/arbiter``): what triggered it, which need won,
    the candidates scored and how, the team formed and its expected utility, the needs it overrode."""

    SCHEMA: ClassVar[str] = "hrt.arbiter_record/1"
    stamp_s: float
    revision: int
    trigger: str  # start, request, failure, drain, link, operator, served, safety
    need: str  # human safety, robot safety, human request, robot basic, utility
    subject: str  # the request id, person, robot or team the decision is about
    robots: tuple[str, ...]  # the team formed (empty: none could be)
    expected_utility: float
    candidates: tuple[ScoredTeam, ...] = ()
    overrides: tuple[str, ...] = ()  # needs of the chosen robots this one beat ("c000 basic: energy 0.25")
    text: str = ""  # the decision in one line


MESSAGE_TYPES: tuple[type[msgspec.Struct], ...] = (
    ConflictGroup, Conflicts, VictimReport, Bid, Release, Awards, TeamAssignment, MissionConstants,
    ConstantsRequest, SenseRequest, Sighting, RuleRequest, RuleReply, Score, MissionEvent, MissionStart,
    MissionEnd, Tick, TickDone, StepInput, StepOutput,
    Command, Ack, RobotState, RobotFault, TreeSnapshot,
    HumanRequest, RequestStatus, HumanState, TaskOrder, ArbiterRecord,
)


def by_schema_name() -> dict[str, type[msgspec.Struct]]:
    return {t.SCHEMA: t for t in MESSAGE_TYPES}
