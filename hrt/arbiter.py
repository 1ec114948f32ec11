"""The needs arbiter: forms teams and tasks robots from the needs of the people and of the robots.

It replaces :func:`hrt.team_formation.form_teams` in a scenario that asks for it (one with people, requests or
faults, or ``arbiter = true``); the paper's scenarios keep ``form_teams``. It is pure: the lockstep runner (and,
later, the world service) hands it a snapshot of the robots (:class:`RobotTable`) and the needs that ask for
robots (:class:`Task`), and gets back a :class:`Decision`: the team assignment, the task orders, and one
:class:`hrt.messages.ArbiterRecord` per decision.

The order of needs (the design's "Humans in the team"), and what each does here:

1. **human safety**: a person in danger (near a hazard) gets an escort first; any robot that can reach them
   and still get to the charger with ``floor`` energy left may be taken, even one whose own battery is low;
2. **robot safety**: a robot that failed, lost its link, is charging or is under an operator's order is tasked
   by no one; a team it served is formed again without it;
3. **human requests**, in the order they were made (bring supplies, carry a victim, scout a zone, escort me),
   with the same energy floor: a request comes before a robot's own basic needs;
4. **robot basic needs**: a robot below ``recharge_below`` that no person needs goes to recharge (its own
   tree does that; the arbiter records it and tasks it with nothing else);
5. **utility**: every robot still working forms the utility teams of the paper (one cooperating team, or one per
   kind, as the scenario says) and takes victims through the team's task market.

Scoring a task's candidate teams is the paper's Eq. 9 (``rescue_mission_problem`` in :mod:`hrt.theory`): among
compositions of up to ``max_team`` robots (the nearest free robots of each kind), the one that maximises the
expected utility subject to the capability requirement. For a candidate team G at distance l (its farthest
member's, since the team serves when its last member is there) from the task's site:

* lambda = E[T] = 2l/v_G + 2 t_c c n / sen_G (Eq. ``time``; v_G its slowest member, sen_G its pooled sensing);
* expected rounds in the time left t_n: t_n (1 - e^-lambda) / lambda (Eq. ``time3``), no more than the rounds its
  members' batteries allow (the energy each robot has left, down to ``floor``, over one round's energy);
* feasible when its per-round totals meet the requirement (capacity for a carry, resources for supplies, speed
  for an escort: its slowest member keeps pace with the person) and every member can get to the site and then
  to the charger with at least ``floor`` of its battery;
* the utility is those rounds; ties go to the lower energy, then the smaller team, then the ids.

Teams are stable: a task keeps its team while every member can still serve it; a failure, a drained battery, an
operator's order or a served request is what makes the arbiter decide again (the ``trigger`` of the record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations_with_replacement

import numpy as np

from hrt.capabilities import Capability, RobotKind
from hrt.messages import ArbiterRecord, ScoredTeam, TaskOrder, TeamAssignment
from hrt.team_formation import Candidate, form_teams
from hrt.theory import Mission, composition_expectation, expected_round_time, expected_rounds
from hrt.world import Rect

HUMAN_SAFETY, ROBOT_SAFETY, HUMAN_REQUEST, ROBOT_BASIC, UTILITY = (
    "human safety", "robot safety", "human request", "robot basic", "utility")
NEED_ORDER = (HUMAN_SAFETY, ROBOT_SAFETY, HUMAN_REQUEST, ROBOT_BASIC, UTILITY)


@dataclass
class RobotTable:
    """The robots as the arbiter sees them, one row each (roster order)."""

    ids: list[str]
    kinds: list[RobotKind]
    xy: np.ndarray  # (n, 2)
    energy: np.ndarray  # fraction of a full battery
    speed_m_s: np.ndarray  # cruise speed
    room: np.ndarray  # victims it can still load
    resources: np.ndarray  # resource units it has left
    sensing_m: np.ndarray
    energy_per_m: np.ndarray  # fraction of a battery per metre
    alive: np.ndarray  # bool: not failed
    linked: np.ndarray  # bool: its link is up
    free: np.ndarray  # bool: not charging, not under an operator's order

    def __post_init__(self) -> None:
        self.index = {r: i for i, r in enumerate(self.ids)}

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True)
class Task:
    """A need that asks for robots: a person's safety or request."""

    task_id: str
    need: str  # HUMAN_SAFETY or HUMAN_REQUEST
    kind: str  # supplies, carry, scout, escort
    human_id: str
    site: tuple[float, float]
    requirement: dict[str, float]  # per round: capacity, resources (team totals), speed_m_s (its slowest)
    victim: int | None = None
    zone: Rect | None = None
    units: int = 1
    duration_s: float = 0.0


@dataclass(frozen=True)
class MissionModel:
    """The mission as the paper's model needs it (Section IV), in the units of the fleet (energy: fractions)."""

    n_obstacles: int
    c_m: float
    t_c_s: float
    e_c_fraction: float
    charger_xy: tuple[float, float]
    shelter_xy: tuple[float, float]
    rescue_area: Rect
    duration_s: float
    cooperative: bool


@dataclass
class Decision:
    assignment: TeamAssignment | None  # None: unchanged
    orders: list[TaskOrder]  # new orders and withdrawals (kind "none")
    records: list[ArbiterRecord]


@dataclass
class Arbiter:
    model: MissionModel
    candidates: list[Candidate]  # every robot of the roster, as team formation sees it
    capabilities: dict[RobotKind, Capability]  # per kind, for the utility teams' expectation
    recharge_below: float = 0.30
    floor: float = 0.10
    max_team: int = 2
    revision: int = 0
    teams: dict[str, tuple[str, ...]] = field(default_factory=dict)  # task id -> robots serving it
    _members: tuple[str, ...] | None = None  # robots of the last utility assignment
    _basic: frozenset[str] = frozenset()
    _unserved: set[str] = field(default_factory=set)  # tasks already recorded as having no feasible team
    assignment: TeamAssignment | None = None

    # -- the decision --------------------------------------------------------------------------------------

    def decide(self, now_s: float, robots: RobotTable, tasks: list[Task], trigger: str) -> Decision:
        records: list[ArbiterRecord] = []
        orders: list[TaskOrder] = []
        usable = robots.alive & robots.linked & robots.free
        open_ids = {t.task_id for t in tasks}
        # tasks that are gone (served, withdrawn): their robots are free again
        for task_id in [t for t in self.teams if t not in open_ids]:
            for robot in self.teams.pop(task_id):
                orders.append(TaskOrder(order_id=task_id, robot_id=robot, kind="none", revision=self.revision))
        taken: set[str] = set()
        ordered = sorted(tasks, key=lambda t: 0 if t.need == HUMAN_SAFETY else 1)  # stable: requests in order
        for task in ordered:
            team = self.teams.get(task.task_id)
            if team and all(r in robots.index and usable[robots.index[r]] and robots.energy[robots.index[r]] >= self.floor
                            for r in team) and not (set(team) & taken):
                taken |= set(team)
                continue
            lost = tuple(r for r in (team or ()) if r not in robots.index or not usable[robots.index[r]]
                         or robots.energy[robots.index[r]] < self.floor)
            for robot in team or ():
                if robot not in lost:
                    orders.append(TaskOrder(order_id=task.task_id, robot_id=robot, kind="none", revision=self.revision))
            self.teams.pop(task.task_id, None)
            scored, chosen = self.score(now_s, robots, task, usable, taken)
            if chosen is not None or task.task_id not in self._unserved or lost:
                self.revision += 1
            overrides = tuple(
                f"{r} basic: energy {robots.energy[robots.index[r]]:.2f} < {self.recharge_below:.2f}"
                for r in (chosen.robots if chosen else ())
                if robots.energy[robots.index[r]] < self.recharge_below)
            why = f"{trigger}: {', '.join(lost)} can no longer serve; " if lost else ""
            if chosen is None:
                if task.task_id in self._unserved and not lost:
                    continue  # recorded already; it is tried again at every decision until a team can be formed
                self._unserved.add(task.task_id)
                text = f"{why}{task.need} {task.task_id} ({task.kind} for {task.human_id}): no feasible team of {len(scored)} scored"
                records.append(ArbiterRecord(now_s, self.revision, trigger, task.need, task.task_id, (), 0.0,
                                             tuple(scored), (), text))
                continue
            self._unserved.discard(task.task_id)
            self.teams[task.task_id] = chosen.robots
            taken |= set(chosen.robots)
            lead = self._lead(task, chosen.robots, robots)
            for robot in chosen.robots:
                orders.append(self._order(task, robot, "lead" if robot == lead else "support"))
            text = (f"{why}{task.need} {task.task_id} ({task.kind} for {task.human_id}): "
                    f"{'+'.join(chosen.robots)} (lead {lead}), expected utility {chosen.utility:.2f} rounds, "
                    f"lambda {chosen.round_s:.1f} s, {chosen.energy_percent:.1f} % energy; best of {len(scored)} scored")
            if overrides:
                text += f"; over {'; '.join(overrides)}"
            records.append(ArbiterRecord(now_s, self.revision, trigger, task.need, task.task_id, chosen.robots,
                                         chosen.utility, tuple(scored), overrides, text))
        # robot safety: robots out of every team
        members = tuple(r for i, r in enumerate(robots.ids) if robots.alive[i])
        # robot basic needs: the ones no person took
        basic = frozenset(r for i, r in enumerate(robots.ids)
                          if robots.alive[i] and r not in taken and robots.energy[i] < self.recharge_below)
        for robot in sorted(basic - self._basic):
            i = robots.index[robot]
            records.append(ArbiterRecord(now_s, self.revision, trigger, ROBOT_BASIC, robot, (robot,), 0.0, (), (),
                                         f"{trigger}: robot basic {robot}: energy {robots.energy[i]:.2f} < "
                                         f"{self.recharge_below:.2f}, it recharges; no person needs it"))
        self._basic = basic
        assignment = None
        if members != self._members:
            gone = sorted(set(self._members or ()) - set(members))
            for robot in gone:
                records.append(ArbiterRecord(now_s, self.revision, trigger, ROBOT_SAFETY, robot, (), 0.0, (), (),
                                             f"{trigger}: robot safety {robot}: out of every team"))
            self._members = members
            self.revision += 1
            keep = set(members)
            assignment = form_teams([c for c in self.candidates if c.robot_id in keep], self.model.cooperative,
                                    self.model.rescue_area, revision=self.revision)
            self.assignment = assignment
            records += self._utility_records(now_s, assignment, trigger)
        return Decision(assignment, orders, records)

    # -- scoring (Eq. 9) -----------------------------------------------------------------------------------

    def score(self, now_s: float, robots: RobotTable, task: Task, usable: np.ndarray,
              taken: set[str]) -> tuple[list[ScoredTeam], ScoredTeam | None]:
        """Every candidate team for ``task`` scored, best first, and the best feasible one (None if none)."""
        free = usable.copy()
        for robot in taken:
            free[robots.index[robot]] = False
        site = np.array(task.site, dtype=float)
        d = np.hypot(robots.xy[:, 0] - site[0], robots.xy[:, 1] - site[1])
        to_charger = math.hypot(site[0] - self.model.charger_xy[0], site[1] - self.model.charger_xy[1])
        nearest: dict[RobotKind, list[int]] = {}
        kinds = np.array([k.value for k in robots.kinds])
        # a robot that could not get there and on to the charger with ``floor`` left is no member of any team;
        # the nearest such robot of each kind is scored alone, so the record says why it was not sent
        encounters = self.model.c_m * self.model.n_obstacles / np.maximum(robots.sensing_m, 1e-9)
        trip = (d + to_charger) * robots.energy_per_m + 2 * encounters * self.model.e_c_fraction
        enough = robots.energy - trip >= self.floor
        short: list[int] = []
        for kind in sorted({k for k in robots.kinds}, key=lambda k: k.value):
            low = np.flatnonzero(free & ~enough & (kinds == kind.value))
            if len(low):
                short.append(int(low[np.argmin(d[low])]))
            rows = np.flatnonzero(free & enough & (kinds == kind.value))
            if not len(rows):
                continue
            if len(rows) > self.max_team:
                rows = rows[np.argpartition(d[rows], self.max_team - 1)[:self.max_team]]
            nearest[kind] = sorted(rows.tolist(), key=lambda i: (d[i], robots.ids[i]))
        horizon = max(1.0, self.model.duration_s - now_s)
        scored: list[ScoredTeam] = [self._score_team(robots, [i], d, to_charger, horizon, task) for i in short]
        for size in range(1, self.max_team + 1):
            for combo in combinations_with_replacement(sorted(nearest, key=lambda k: k.value), size):
                rows, ok = [], True
                for kind in sorted(set(combo), key=lambda k: k.value):
                    want = combo.count(kind)
                    if len(nearest[kind]) < want:
                        ok = False
                        break
                    rows += nearest[kind][:want]
                if ok:
                    scored.append(self._score_team(robots, rows, d, to_charger, horizon, task))
        scored.sort(key=lambda s: (not s.feasible, -s.utility, s.energy_percent, len(s.robots), s.robots))
        best = scored[0] if scored and scored[0].feasible else None
        return scored, best

    def _score_team(self, robots: RobotTable, rows: list[int], d: np.ndarray, to_charger: float, horizon: float,
                    task: Task) -> ScoredTeam:
        m = self.model
        ids = tuple(robots.ids[i] for i in rows)
        kinds = tuple(robots.kinds[i].value for i in rows)
        l_m = float(max(d[i] for i in rows))
        speed = float(min(robots.speed_m_s[i] for i in rows))
        sensing = float(sum(robots.sensing_m[i] for i in rows))
        mission = Mission(l_m=l_m, n_obstacles=m.n_obstacles, c_m=m.c_m, t_c_s=m.t_c_s, e_c_j=m.e_c_fraction,
                          e_t_j=0.0, t_n_s=horizon)
        lam = expected_round_time(mission, speed, sensing)
        encounters = m.c_m * m.n_obstacles / sensing if sensing > 0 else 0.0
        reason = ""
        totals = {"capacity": float(sum(robots.room[i] for i in rows)),
                  "resources": float(sum(robots.resources[i] for i in rows)),
                  "speed_m_s": speed}
        for name, need in task.requirement.items():
            if totals[name] < need:
                reason = f"{name} {totals[name]:g} < {need:g}"
                break
        energy = 0.0
        battery_rounds = math.inf
        for i in rows:
            trip = (d[i] + to_charger) * robots.energy_per_m[i] + 2 * encounters * m.e_c_fraction
            energy += trip
            left = robots.energy[i] - trip
            if not reason and left < self.floor:
                reason = f"{robots.ids[i]} would have {left:.2f} < {self.floor:.2f} of its battery left"
            per_round = 2 * d[i] * robots.energy_per_m[i] + 2 * encounters * m.e_c_fraction
            if per_round > 0:
                battery_rounds = min(battery_rounds, math.floor(max(0.0, robots.energy[i] - self.floor) / per_round))
        rounds = min(expected_rounds(horizon, lam), battery_rounds) if lam > 0 else min(horizon, battery_rounds)
        feasible = not reason and rounds > 0
        if not reason and rounds <= 0:
            reason = "no round fits its batteries"
        return ScoredTeam(ids, kinds, feasible, reason, round(l_m, 3), round(float(lam), 3),
                          round(float(rounds), 3) if feasible else 0.0, round(float(energy) * 100, 3))

    def _lead(self, task: Task, team: tuple[str, ...], robots: RobotTable) -> str:
        """The member that does what was asked: the first (nearest) one with the capability the task needs."""
        need = "room" if task.kind == "carry" else "resources" if task.kind == "supplies" else None
        if need is not None:
            for robot in team:
                if getattr(robots, need)[robots.index[robot]] > 0:
                    return robot
        return team[0]

    def _order(self, task: Task, robot: str, role: str) -> TaskOrder:
        zone = (task.zone.x_min_m, task.zone.x_max_m, task.zone.y_min_m, task.zone.y_max_m) if task.zone else (0.0,) * 4
        return TaskOrder(order_id=task.task_id, robot_id=robot, kind=task.kind, role=role,  # type: ignore[arg-type]
                         human_id=task.human_id, victim=task.victim, x_m=float(task.site[0]),
                         y_m=float(task.site[1]), zone=zone, units=task.units, duration_s=task.duration_s,
                         revision=self.revision)

    # -- the utility teams ---------------------------------------------------------------------------------

    def _utility_records(self, now_s: float, assignment: TeamAssignment, trigger: str) -> list[ArbiterRecord]:
        """One record per utility team: its composition and the paper's expected utility of it (and of the
        other grouping, so the scenario's choice can be checked against the model)."""
        m = self.model
        area = m.rescue_area
        centre = ((area.x_min_m + area.x_max_m) / 2, (area.y_min_m + area.y_max_m) / 2)
        l_m = math.hypot(centre[0] - m.shelter_xy[0], centre[1] - m.shelter_xy[1])
        mission = Mission(l_m=l_m, n_obstacles=m.n_obstacles, c_m=m.c_m, t_c_s=m.t_c_s, e_c_j=m.e_c_fraction,
                          e_t_j=0.0, t_n_s=max(1.0, m.duration_s - now_s))
        out = []
        teams = sorted({x.team for x in assignment.members})
        for team in teams:
            members = assignment.team_of(team)
            counts: dict[RobotKind, int] = {}
            for x in members:
                counts[RobotKind(x.kind)] = counts.get(RobotKind(x.kind), 0) + 1
            expectation = composition_expectation(mission, self.capabilities, counts)
            # a round rescues as many as the team can carry (the map's victims need no resource to be carried
            # unless it says so: the paper's cap ∩ res with res not binding)
            utility = expectation.rounds * sum(n * self.capabilities[k].capacity for k, n in counts.items())
            robots = tuple(x.robot_id for x in members)
            composition = ", ".join(f"{n} {k.value}" for k, n in sorted(counts.items(), key=lambda kv: kv[0].value))
            scored = [ScoredTeam(robots, tuple(x.kind for x in members), True, "", round(l_m, 3),
                                 round(expectation.lam_s, 3), round(utility, 3), 0.0)]
            out.append(ArbiterRecord(
                now_s, self.revision, trigger, UTILITY, team, robots, round(utility, 3), tuple(scored), (),
                f"{trigger}: utility team {team!r} of {len(robots)} ({composition}): expected utility "
                f"{utility:.1f} victims in the {mission.t_n_s:g} s left (lambda {expectation.lam_s:.1f} s)"))
        return out


def capabilities_of(scenario) -> dict[RobotKind, Capability]:
    """Each robot kind of a scenario as the paper's capability vector (energy: 1.0 is one full battery)."""
    out = {}
    for kind in (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER):
        spec = scenario.robots.kind(kind)
        if spec is None:
            continue
        out[kind] = Capability(speed_m_s=scenario.speed_m_s(kind), com_range_m=spec.com_range_m,
                               sensing_range_m=spec.sensing_range_m, energy_j=1.0, resources=spec.resources,
                               capacity=spec.capacity)
    return out


def why(records: list[ArbiterRecord], robot_id: str) -> ArbiterRecord | None:
    """The latest record that explains what ``robot_id`` does (what the console's ``why ROBOT`` shows)."""
    for record in reversed(records):
        if robot_id in record.robots or record.subject == robot_id:
            return record
    return None
