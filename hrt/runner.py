"""The lockstep runner: builds one trial of a scenario and steps it, decision by decision.

Order of one decision tick (every ``decision_dt_s``): the world tells each robot what its sensors cover;
the collision monitor announces conflict groups; the bus delivers; every brain ticks its needs tree; the bus
delivers the bids; each team's market awards; the bus delivers the awards. Between decision ticks the fleet
moves in physics steps of ``physics_dt_s``. Time is a :class:`hrt.clock.LockstepClock`; one seed makes one
trial, bit for bit.

A scenario with people, requests or faults (:attr:`hrt.scenario.Scenario.uses_arbiter`) has a
:class:`hrt.team_session.TeamSession`: its teams come from the needs arbiter instead of
:func:`hrt.team_formation.form_teams`; at the start of each decision tick scripted faults, walks and requests fall
due and the people decide; at its end the arbiter answers what happened. People walk at every physics step.
"""

from __future__ import annotations

import math

import numpy as np

from hrt import keys
from hrt.brain import RobotBrain, Sensed, SeenAll, report_arrays
from hrt.bus import InMemoryBus
from hrt.clock import LockstepClock
from hrt.crew import berths as crew_berths, brain_for, initial_teams
from hrt.kinematics import CHARGING, KinematicFleet, close_pairs, min_separation_m
from hrt.metrics import TrialResult
from hrt.messages import Ack, Awards, Command, Conflicts, TeamAssignment, VictimReport
from hrt.needs import NeedThresholds
from hrt.negotiation import CollisionMonitor, TaskMarket
from hrt.scenario import Scenario
from hrt.world import World
from hrt.world_port import InProcessWorld

# what indexing the victims with no id gives, read-only so that one pair serves every robot
_NO_XY = np.empty((0, 2))
_NO_NEEDS = np.empty(0, dtype=bool)
_NO_XY.flags.writeable = _NO_NEEDS.flags.writeable = False


def new_bus() -> InMemoryBus:
    """The bus of a trial made without one: Python objects in one process, for speed. The tests replace it by
    one that encodes every payload through its wire envelope (tests/conftest.py), so nothing that could not
    cross a real bus crosses this one unnoticed."""
    return InMemoryBus()


class Trial:
    def __init__(self, scenario: Scenario, seed: int, trial: int = 0, bus: InMemoryBus | None = None,
                 brain_factory=None) -> None:
        """``brain_factory(scenario, index, body, clock, world, bus, assignment)`` makes each robot's brain
        (default :func:`hrt.crew.brain_for`; :mod:`hrt.lockstep_bus` puts each in a process of its own)."""
        self.scenario = scenario
        self.seed = int(seed)
        self.trial = trial
        world_seed, fleet_seed = np.random.SeedSequence(self.seed).spawn(2)
        self.world = World.generate(scenario.world, np.random.default_rng(world_seed))
        self.world_port = InProcessWorld(self.world)
        self.clock = LockstepClock()
        self.bus = new_bus() if bus is None else bus
        sim = scenario.simulation
        self.thresholds = NeedThresholds(safety_distance_m=sim.safety_distance_m)

        roster = scenario.roster()
        ids = [robot_id for robot_id, _ in roster]
        kinds = [kind for _, kind in roster]
        n = len(ids)
        berths, _ = crew_berths(scenario)
        specs = [scenario.robots.kind(kind) for kind in kinds]
        sensing = np.array([s.sensing_range_m for s in specs])
        self.sensing_range_m = sensing
        self.com_range_m = np.array([s.com_range_m for s in specs])
        obstacles = scenario.world.obstacles
        self.fleet = KinematicFleet(
            ids,
            kinds,
            berths,
            energy_per_m=np.array([scenario.energy_per_m(kind) for kind in kinds]),
            safety_distance_m=sim.safety_distance_m,
            rng=np.random.default_rng(fleet_seed),
            obstacle_rate_per_m=self.world.obstacle_rate_per_m(sensing),
            obstacle_time_s=obstacles.tackle_time_s,
            obstacle_energy=obstacles.tackle_energy_percent / 100.0,
        )
        # Teams: one cooperating team, or one team per kind when the kinds do not interact; formed by the needs
        # arbiter when the scenario has people, requests or faults.
        self.session = None
        if scenario.uses_arbiter:
            from hrt.team_session import TeamSession

            self.session = TeamSession(self)
            self.world_port = self.session.logged_rules(self.world_port)  # every applied rule in the mission log
            self.assignment: TeamAssignment = self.session.start_assignment()
        else:
            self.assignment = initial_teams(scenario)
        teams = sorted({m.team for m in self.assignment.members})
        self.markets = {t: TaskMarket(self.bus, t, len(self.world.status)) for t in teams}
        self.monitor = CollisionMonitor(self.bus, sim.conflict_distance_m, horizon_s=2 * sim.decision_dt_s)
        factory = brain_for if brain_factory is None else brain_factory
        self.brains: list[RobotBrain] = [
            factory(scenario, i, self.fleet.body(i), self.clock, self.world_port, self.bus, self.assignment)
            for i in range(n)
        ]
        self.by_id = {b.beliefs.robot_id: b for b in self.brains}
        self.by_team: dict[str, list[RobotBrain]] = {}
        for brain in self.brains:
            self.by_team.setdefault(brain.beliefs.team, []).append(brain)
        # brains[i] drives robot i of the fleet: the fleet rows of each team, for the batched range checks
        self.fleet_index = {b.beliefs.robot_id: i for i, b in enumerate(self.brains)}
        self.team_rows = {t: np.array([self.fleet_index[b.beliefs.robot_id] for b in members])
                          for t, members in self.by_team.items()}
        self._reports: dict[str, list] = {}
        self.bus.subscribe(keys.ALL_VICTIM_REPORTS, self._route_victims)
        self.bus.subscribe(keys.ALL_AWARDS, self._route_awards)
        self.bus.subscribe(keys.CONFLICTS, self._route_conflicts)
        self.bus.subscribe(keys.ALL_COMMANDS, self._route_command)
        self.acks: list[Ack] = []  # every ack the robots sent, in order
        self.bus.subscribe(keys.ALL_ACKS, lambda key, ack: self.acks.append(ack))
        self._script = list(scenario.commands)  # scripted operator commands not yet sent
        self.sees_all = [b.sees_whole_area for b in self.brains]  # per robot: its sensing covers the whole area
        self._needing: np.ndarray | None = None  # waiting victims that need a resource, as last handed out
        self.min_separation_m = math.inf
        if self.session is not None:
            self.session.attach()

    # -- routing: one subscription per message family, dictionary lookups after that ----------------------

    def _route_victims(self, key: str, report: VictimReport) -> None:
        _, team, _, sender = key.split("/")
        if sender in self.by_id:
            self._reports.setdefault(team, []).append((self.by_id[sender], report_arrays(report)))

    def _deliver_reports(self) -> None:
        """A sighting reaches the teammates within the sender's communication range.

        Reports of one round are delivered together: a teammate in range of every sender gets their union
        once (a thousand observers that all see the same victims cost one union, not a thousand copies)."""
        for team, reports in self._reports.items():
            members = self.by_team[team]
            index = self.team_rows[team]
            senders = np.array([self.fleet_index[s.beliefs.robot_id] for s, _ in reports])
            d = np.hypot(*(self.fleet.xy[index][:, None, :] - self.fleet.xy[senders][None, :, :]).transpose(2, 0, 1))
            in_range = d <= self.com_range_m[senders][None, :]
            in_range &= index[:, None] != senders[None, :]  # not to itself
            everything = None
            if self.session is not None:
                in_range &= self.session.linked[index][:, None]
            for brain, row in zip(members, in_range):
                if row.all() or (row.sum() == len(row) - 1 and self.fleet_index[brain.beliefs.robot_id] in senders):
                    if everything is None:
                        everything = _union([r for _, r in reports])
                    brain.inbox.reports.append(everything)
                elif row.any():
                    brain.inbox.reports.append(_union([reports[k][1] for k in np.flatnonzero(row)]))
        self._reports = {}

    def _route_awards(self, key: str, awards: Awards) -> None:
        for brain in self.by_team.get(key.split("/")[1], ()):
            if self.session is None or self.session.reaches(self.fleet_index[brain.beliefs.robot_id]):
                brain.on_awards(awards)

    def _route_conflicts(self, key: str, conflicts: Conflicts) -> None:
        for group in conflicts.groups:
            for member in group.members:
                brain = self.by_id.get(member)  # a member may be a robot of another process: not ours to tell
                if brain is not None:
                    brain.inbox.conflict = group

    def _route_command(self, key: str, command: Command) -> None:
        if key.split("/")[1] != command.target:
            return  # a command must be sent on its target's key
        for brain in self.brains:
            b = brain.beliefs
            if command.target in (b.robot_id, b.kind.value, "all"):
                if self.session is not None and not self.session.reaches(self.fleet_index[b.robot_id]):
                    continue  # its link is down: the command never reaches it
                brain.on_command(command)

    def _send_script(self) -> None:
        now = self.clock.now_s()
        while self._script and self._script[0].at_s <= now + 1e-9:
            k = len(self.scenario.commands) - len(self._script)
            c = self._script.pop(0)
            self.bus.publish(keys.robot_cmd(c.target), Command(
                command_id=f"script-{k}", verb=c.verb, target=c.target, operator=c.operator,
                x_m=c.x_m, y_m=c.y_m, place=c.place))

    def _publish_acks(self) -> None:
        for brain in self.brains:
            if brain.orders.outbox:
                for ack in brain.orders.drain():
                    self.bus.publish(keys.robot_ack(ack.robot_id), ack)

    # -- stepping ------------------------------------------------------------------------------------------

    def decide(self) -> None:
        fleet, world = self.fleet, self.world
        if self.session is not None:
            self.session.before_decide()
        needing = world.needs_supply & ~world.supplied
        # (bool masks of one length: equal bytes are equal masks)
        if self._needing is None or needing.tobytes() != self._needing.tobytes():
            self._needing = needing  # a new object only when a need changed: brains compare by identity first
        needing = self._needing
        sees_all = self.sees_all
        limited = [i for i, whole in enumerate(sees_all) if not whole]
        available = world.available()  # one mask for the sensing and the whole-area view (both only read it)
        if limited:
            for i, (waiting, gone) in zip(limited, world.sense(fleet.xy[limited], self.sensing_range_m[limited],
                                                               available)):
                if len(waiting):
                    self.brains[i].inbox.sensed = Sensed(waiting, world.victims_xy[waiting], needing[waiting], gone)
                else:  # it sees no waiting victim (most ticks of a short-sighted robot): the empty arrays, shared
                    self.brains[i].inbox.sensed = Sensed(waiting, _NO_XY, _NO_NEEDS, gone)
        if len(limited) < len(sees_all):
            seen = SeenAll(world.waiting_mask(available), world.victims_xy, needing)
            for i, whole in enumerate(sees_all):
                if whole:
                    self.brains[i].inbox.seen_all = seen
        movers, heading = fleet.movers()  # only two moving robots can be in conflict
        if len(movers) > 1:  # (fewer: detect finds no pair, and there is nothing to announce)
            groups = self.monitor.detect([fleet.robot_ids[i] for i in movers], fleet.xy[movers], heading,
                                         fleet.speed[movers], fleet.energy[movers])
            self.monitor.announce(groups)
        if self._script:
            self._send_script()
        self.bus.pump()
        charging = (fleet.mode == CHARGING).tolist()  # a charging robot's tree is not ticked (RobotBrain.decide)
        now_s = self.clock.now_s()
        if self.session is not None:  # a robot that failed decides nothing any more
            for brain, skip, up in zip(self.brains, charging, self.session.alive.tolist()):
                if up:
                    brain.decide(skip, now_s)
        else:
            for brain, skip in zip(self.brains, charging):
                brain.decide(skip, now_s)
        self._publish_acks()
        self.bus.pump()
        self._deliver_reports()
        for market in self.markets.values():
            market.resolve()
        self.bus.pump()
        if self.session is not None:
            self.session.after_decide()
        self.sees_all = [b.sees_whole_area for b in self.brains]

    def run(self) -> TrialResult:
        sim = self.scenario.simulation
        steps = int(round(sim.duration_s / sim.physics_dt_s))
        decide_every = sim.steps_per_decision
        hazards = bool(self.scenario.world.hazards)
        for step in range(steps):
            if step % decide_every == 0:
                self.decide()
            factor = self.world.energy_factor(self.fleet.xy) if hazards else None
            self.fleet.step(sim.physics_dt_s, factor)
            if self.session is not None:
                self.session.step(sim.physics_dt_s)
            self.clock.advance(sim.physics_dt_s)
            self._track_separation()
        return self.result()

    def _track_separation(self) -> None:
        if len(self.fleet) < 2:
            return
        if len(self.fleet) <= 64:
            self.min_separation_m = min(self.min_separation_m, min_separation_m(self.fleet.xy))
            return
        radius = max(self.scenario.simulation.safety_distance_m * 2, 1e-6)
        pairs = close_pairs(self.fleet.xy, radius)
        if len(pairs):
            d = np.hypot(*(self.fleet.xy[pairs[:, 0]] - self.fleet.xy[pairs[:, 1]]).T).min()
            self.min_separation_m = min(self.min_separation_m, float(d))

    def result(self) -> TrialResult:
        energy_percent = float(self.fleet.energy_used.sum() * 100.0)
        rescued = int(self.world.rescued)
        return TrialResult(
            scenario=self.scenario.name,
            trial=self.trial,
            seed=self.seed,
            rescued=rescued,
            energy_percent=round(energy_percent, 6),
            energy_per_rescued=round(energy_percent / rescued, 6) if rescued else math.inf,
            rounds=sum(b.beliefs.rounds for b in self.brains),
            recharges=int(self.world.recharges),
            collisions_avoided=sum(b.beliefs.yields for b in self.brains),
            blocked_moves=int(self.fleet.blocked_moves),
            obstacle_encounters=int(self.fleet.encounters.sum()),
            supplies=int(self.world.supplies),
            victims_found=int(self.world.discovered.sum()),
            min_separation_m=self.min_separation_m,
            duration_s=self.clock.now_s(),
            **(self._people_metrics() if self.session is not None else {}),
        )

    def _people_metrics(self) -> dict:
        s = self.session
        return dict(
            humans=len(s.crew),
            requests=len(s.request_times),
            requests_served=sum(1 for r in s.request_times if r.served_s is not None),
            requests_refused=len(s.refused),
            stabilised=int(self.world.stabilisations),
            closest_human_m=round(s.closest_m, 6),
            speed_at_closest_m_s=round(s.speed_at_closest, 6),
            human_rule_breaches=s.breaches,
            failures=int((~s.alive).sum()),
        )


def _union(reports: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Several victim reports as one: each victim once, with what the first report said of it."""
    if len(reports) > 1:
        # a report that is the very same arrays as an earlier one adds nothing (teammates that see the whole
        # area send the same victims, converted once: hrt.brain.report_arrays)
        seen: set[int] = set()
        distinct = []
        for r in reports:
            if id(r) not in seen:
                seen.add(id(r))
                distinct.append(r)
        reports = distinct
    if len(reports) == 1:
        return reports[0]
    ids = np.concatenate([r[0] for r in reports])
    unique, first = np.unique(ids, return_index=True)
    return unique, np.concatenate([r[1] for r in reports])[first], np.concatenate([r[2] for r in reports])[first]


def run_trial(scenario: Scenario, seed: int, trial: int = 0) -> TrialResult:
    return Trial(scenario, seed, trial).run()
