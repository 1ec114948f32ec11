"""The fast paths of the experiment decide exactly as the reference ones, decision by decision.

On every packaged scenario, two trials of one seed run side by side: in one every robot's needs tree is
ticked by py_trees itself (``tick_once``), in the other by the lean engine the runner uses
(:class:`hrt.tick_engine.TickEngine`). After every decision, every node of every robot's tree must have the
same status and the same running child, and the fleets must be in the same state to the bit. Batteries start
low and spread, so that recharging preempts tasks within the few simulated seconds a test can afford.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt.bus import InMemoryBus
from hrt.capabilities import RobotKind
from hrt.kinematics import KinematicFleet
from hrt.runner import Trial
from hrt.scenario import PAPER_SCENARIOS, load_scenario, packaged_names
from hrt.world import Place, Rect, VictimStatus, World, WorldSpec
from sim_harness import between_decisions

DECISIONS = {"large": 12}  # a thousand robots ticked twice by py_trees: a few seconds of the suite


def tree_states(trial: Trial) -> list[list[tuple]]:
    out = []
    for brain in trial.brains:
        nodes = list(brain.tree.iterate())
        where = {id(n): k for k, n in enumerate(nodes)}
        out.append([(n.status, where.get(id(getattr(n, "current_child", None)))) for n in nodes])
    return out


def fleet_state(trial: Trial) -> list[bytes]:
    f = trial.fleet
    return [np.ascontiguousarray(a).tobytes() for a in (f.xy, f.goal, f.mode, f.energy, f.busy_until_s, f.speed)]


def low_batteries(trial: Trial) -> None:
    n = len(trial.fleet)
    trial.fleet.energy[:] = 0.32 + 0.1 * (np.arange(n) % 7) / 7  # some fall below the 30 % threshold mid-task


@pytest.mark.parametrize("name", packaged_names("scenarios"))
def test_the_lean_tick_decides_as_py_trees_after_every_decision(name):
    scenario = load_scenario(name)
    reference, lean = Trial(scenario, seed=3), Trial(scenario, seed=3)
    for brain in reference.brains:
        brain.tick = brain.tree.tick_once  # py_trees' own tick
    low_batteries(reference)
    low_batteries(lean)
    preempted = 0
    for decision in range(DECISIONS.get(name, 120)):
        running = [{k for k, (status, _) in enumerate(robot) if status.name == "RUNNING"}
                   for robot in tree_states(reference)]
        reference.decide()
        lean.decide()
        states = tree_states(reference)
        assert tree_states(lean) == states, f"decision {decision}"
        assert fleet_state(lean) == fleet_state(reference), f"decision {decision}"
        preempted += sum(1 for robot, was in zip(states, running) for k in was if robot[k][0].name == "INVALID")
        for trial in (reference, lean):
            between_decisions(trial)
    assert preempted > 0  # a running branch was cut off by a more urgent need at least once
    assert lean.result() == reference.result()


# -- the safety reflex: the fleet's pruned search against the plain algorithm --------------------------------


def plain_safety_filter(fleet: KinematicFleet, proposed: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """The reflex as ``hrt.kinematics`` documents it, without its shortcuts: every pair of robots, every pass
    over all of them (the oracle the fleet's faster search must agree with)."""
    n = len(fleet)
    i, j = np.triu_indices(n, k=1)
    mover = np.zeros(n, dtype=bool)
    mover[moving] = True
    pairs = np.column_stack([i, j])[mover[i] | mover[j]]
    result = proposed.copy()
    refused = plain_refuse(fleet, result, pairs)
    if not refused.size:
        return result
    wanted = proposed[refused] - fleet.xy[refused]
    still = refused
    for angle in (np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, 3 * np.pi / 4, -3 * np.pi / 4):
        if not still.size:
            break
        c, s = np.cos(angle), np.sin(angle)
        turn = wanted[np.searchsorted(refused, still)]
        trial = result.copy()
        trial[still] = fleet.xy[still] + np.column_stack([c * turn[:, 0] - s * turn[:, 1], s * turn[:, 0] + c * turn[:, 1]])
        back = plain_refuse(fleet, trial, pairs, only=still)
        accepted = np.setdiff1d(still, back)
        result[accepted] = trial[accepted]
        still = back
    fleet.blocked_moves += len(still)
    return result


def plain_refuse(fleet: KinematicFleet, result: np.ndarray, pairs: np.ndarray, only: np.ndarray | None = None):
    xy, energy = fleet.xy, fleet.energy
    a, b = pairs[:, 0], pairs[:, 1]
    if only is not None:
        keep = np.isin(a, only) | np.isin(b, only)
        a, b = a[keep], b[keep]
    d0 = xy[a] - xy[b]
    now_ab = np.sqrt((d0 * d0).sum(axis=1))
    reverted = []
    while True:
        dd = (result[a] - xy[a]) - (result[b] - xy[b])
        dd2 = (dd * dd).sum(axis=1)
        t = np.clip(-(d0 * dd).sum(axis=1) / np.where(dd2 > 0, dd2, 1.0), 0.0, 1.0)
        closest = d0 + dd * t[:, None]
        worse = (np.sqrt((closest * closest).sum(axis=1)) < np.minimum(now_ab, fleet.safety_distance_m) - 1e-9) & (dd2 > 0)
        if not worse.any():
            break
        wa, wb = a[worse], b[worse]
        a_first = (energy[wa] < energy[wb]) | ((energy[wa] == energy[wb]) & (wa < wb))
        loser, winner = np.where(a_first, wb, wa), np.where(a_first, wa, wb)
        revert = np.where(np.any(result[loser] != xy[loser], axis=1), loser, winner)
        if only is not None:
            revert = np.where(np.isin(revert, only), revert, np.where(revert == loser, winner, loser))
        revert = np.unique(revert)
        result[revert] = xy[revert]
        reverted.append(revert)
    return np.unique(np.concatenate(reverted)) if reverted else np.empty(0, dtype=int)


def crowd(n: int, seed: int) -> KinematicFleet:
    """``n`` robots on berths 2 m apart (safety distance 1.5 m), some of them fast, all crossing the crowd."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    xy = np.array([(2.0 * (k % side), 2.0 * (k // side)) for k in range(n)])
    fleet = KinematicFleet([f"r{k}" for k in range(n)], [RobotKind.CARRIER] * n, xy,
                           energy_per_m=np.full(n, 0.0045), safety_distance_m=1.5, rng=rng)
    fleet.energy[:] = rng.choice([0.5, 0.7, 0.9], n)  # ties in the right of way, broken by index
    centre = xy.mean(axis=0)
    for k in rng.choice(n, max(2, n * 2 // 3), replace=False):
        goal = 2 * centre - xy[k] + rng.uniform(-1.0, 1.0, 2)  # through the middle of the crowd
        fleet.goto(int(k), goal[0], goal[1], rng.choice([1.0, 2.0, 5.0]))
    return fleet


@pytest.mark.parametrize("n, seed", [(6, 0), (12, 1), (40, 2), (150, 3)])
def test_the_safety_reflex_refuses_and_steers_exactly_as_the_plain_algorithm(n, seed):
    fast, plain = crowd(n, seed), crowd(n, seed)
    plain._safety_filter = lambda proposed, moving: plain_safety_filter(plain, proposed, moving)
    for step in range(40):
        fast.step(0.25)
        plain.step(0.25)
        assert fast.xy.tobytes() == plain.xy.tobytes(), f"step {step}"
        assert fast.blocked_moves == plain.blocked_moves
    assert plain.blocked_moves > 0  # the crowd did make the reflex refuse and steer


@pytest.mark.parametrize("n", [2, 3, 6, 9, 16])
def test_the_small_fleet_reflex_on_floats_refuses_and_steers_as_the_array_reflex(n):
    """Random crowds of a few robots, random moves through them: the reflex on Python floats lets the same moves
    stand, to the bit, and counts the same blocked moves as the array code."""
    rng = np.random.default_rng(100 + n)
    refused = steered = 0
    for _ in range(300):
        array, floats = crowd(n, int(rng.integers(1 << 30))), None
        array.xy = array.xy + rng.normal(0.0, 0.4, (n, 2))  # off the grid: closer pairs, odd distances
        floats = KinematicFleet(array.robot_ids, array.kinds, array.xy, array.energy_per_m, 1.5, rng)
        floats.energy = array.energy.copy()
        moving = np.flatnonzero(rng.random(n) < 0.7)
        proposed = array.xy.copy()
        proposed[moving] += rng.normal(0.0, 0.8, (len(moving), 2))
        if len(moving) > 1 and rng.random() < 0.2:
            proposed[moving[1]] = proposed[moving[0]] + rng.normal(0.0, 0.3, 2)  # two aim at one place
        xy, moves = array.xy.tolist(), proposed.tolist()
        step_m = [0.0] * n
        for i in moving:
            sx, sy = moves[i][0] - xy[i][0], moves[i][1] - xy[i][1]
            step_m[i] = float(np.sqrt(sx * sx + sy * sy))
        expected = array._safety_filter(proposed.copy(), moving)
        got = floats._safety_filter_small(xy, moves, step_m)
        assert np.array(got).tobytes() == expected.tobytes()
        assert floats.blocked_moves == array.blocked_moves
        assert moves == proposed.tolist()  # the proposal is not changed
        refused += array.blocked_moves
        steered += int(((expected != proposed).any(axis=1) & (expected != array.xy).any(axis=1)).sum())
    assert steered > 0 and (refused > 0 or n < 6)  # moves were steered around, and in a crowd some refused


@pytest.mark.parametrize("n", [2, 3, 6, 16])
def test_the_closest_distance_of_a_few_robots_on_floats_is_the_array_formulas(n):
    from hrt.kinematics import min_separation_m

    rng = np.random.default_rng(n)
    for _ in range(200):
        xy = rng.uniform(-30.0, 30.0, (n, 2))
        xy[-1] = xy[0] + rng.choice([0.0, 1e-7, 1.5]) * np.array([0.6, 0.8])  # ties, and one on top of another
        i, j = np.triu_indices(n, k=1)
        d = xy[i] - xy[j]
        assert min_separation_m(xy) == float(np.sqrt((d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).min()))


def test_a_robot_that_senses_no_victim_gets_what_indexing_by_no_id_gives(monkeypatch):
    """The runner hands a robot that sees no waiting victim shared empty arrays: the same shapes, types and
    (no) values as indexing the world's arrays by its empty ids."""
    from hrt import runner

    scenario = load_scenario("6C")
    trial = Trial(scenario, seed=1)
    seen = {"empty": 0, "some": 0}
    sensed = runner.Sensed

    def checked(waiting, xy, needs, gone):
        expected_xy, expected_needs = trial.world.victims_xy[waiting], trial._needing[waiting]
        assert (xy.shape, xy.dtype, xy.tobytes()) == (expected_xy.shape, expected_xy.dtype, expected_xy.tobytes())
        assert (needs.shape, needs.dtype, needs.tobytes()) == (expected_needs.shape, expected_needs.dtype,
                                                               expected_needs.tobytes())
        seen["some" if len(waiting) else "empty"] += 1
        return sensed(waiting, xy, needs, gone)

    monkeypatch.setattr(runner, "Sensed", checked)
    for _ in range(150):
        trial.decide()
        between_decisions(trial)
    assert seen["empty"] > 0 and seen["some"] > 0


# -- sensing: the world's batched search against the plain one, robot by robot ------------------------------


def plain_sense(world: World, xy: np.ndarray, ranges: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    waiting = world.status == VictimStatus.WAITING
    out = []
    for k in range(len(xy)):
        d = world.victims_xy - xy[k]
        inside = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= ranges[k] ** 2
        world.discovered[inside & waiting] = True
        out.append((np.flatnonzero(inside & waiting), np.flatnonzero(inside & ~waiting)))
    return out


@pytest.mark.parametrize("robots, victims", [(3, 130), (40, 2000), (300, 2000)])  # the dense path, then the tree
def test_sensing_finds_what_each_robot_alone_would_find(robots, victims):
    rng = np.random.default_rng(robots)
    spec = WorldSpec(area=Rect(-200, 200, -250, 250), shelter=Place(0.0, 0.0, radius_m=10.0),
                     charger=Place(0.0, -100.0, radius_m=10.0), rescue_area=Rect(-150, 150, 40, 200),
                     victims=victims, victim_clusters=max(1, victims // 50), cluster_spread_m=5.0)
    fast, plain = World.generate(spec, np.random.default_rng(0)), World.generate(spec, np.random.default_rng(0))
    for world in (fast, plain):
        world.status[::3] = VictimStatus.CARRIED  # some are gone: a robot that sees their place forgets them
    xy = fast.victims_xy[rng.choice(victims, robots)] + rng.normal(0.0, 1.0, (robots, 2))  # among victims
    ranges = rng.choice([1.5, 2.0, 20.0], robots)
    ranges[0] = 500.0  # one sees everything
    given = fast.sense(xy, ranges, fast.available())  # the runner's call: the mask it has already
    got, expected = fast.sense(xy, ranges), plain_sense(plain, xy, ranges)
    assert len(got) == robots
    assert [(w.tolist(), g.tolist()) for w, g in given] == [(w.tolist(), g.tolist()) for w, g in got]
    for (w, g), (ew, eg) in zip(got, expected):
        assert w.tolist() == ew.tolist() and g.tolist() == eg.tolist()
        assert w.dtype == ew.dtype and g.dtype == eg.dtype
    assert (fast.discovered == plain.discovered).all()
    assert sum(len(w) for w, _ in got[1:]) > 0 and sum(len(g) for _, g in got[1:]) > 0


# -- a carrier's count of victims around each candidate, against counting one by one ----------------------


@pytest.mark.parametrize("points", [1, 30, 400, 401, 2000])  # all counted, then only the nearest few
def test_neighbour_counts_are_the_counts_one_by_one(points):
    from hrt.brain import NEIGHBOURHOOD_KEPT, _neighbour_counts

    rng = np.random.default_rng(points)
    sites = rng.uniform(0, 300, (40, 2))
    xy = sites[rng.integers(0, 40, points)] + rng.normal(0.0, 5.0, (points, 2))
    xy[-1] = xy[0] + (3.0, 4.0)  # 5 m apart, on the boundary (up to rounding)
    near = np.hypot(*(xy - (150.0, 0.0)).T)
    counted = (np.arange(points) if points <= 400
               else np.argpartition(near, NEIGHBOURHOOD_KEPT)[:NEIGHBOURHOOD_KEPT])
    expected = np.zeros(points, dtype=int)
    for i in counted:
        d = xy - xy[i]
        expected[i] = sum(1 for j in range(points) if j != i and d[j, 0] * d[j, 0] + d[j, 1] * d[j, 1] <= 25.0)
    got = _neighbour_counts(xy, 5.0, near)
    assert got.tolist() == expected.tolist()
    assert points == 1 or expected.sum() > 0


# -- a few robots stepped on Python floats, against the array step ------------------------------------------


def array_step(fleet: KinematicFleet):
    """``fleet.step`` forced onto the array path whatever the fleet's size (the reference)."""
    from hrt import kinematics

    step = fleet.step

    def stepped(dt_s, energy_factor=None):
        small, kinematics.SMALL_FLEET = kinematics.SMALL_FLEET, 0
        try:
            step(dt_s, energy_factor)
        finally:
            kinematics.SMALL_FLEET = small

    return stepped


def whole_state(fleet: KinematicFleet) -> list[bytes]:
    arrays = (fleet.xy, fleet.goal, fleet.mode, fleet.energy, fleet.energy_used, fleet.distance_m, fleet.velocity,
              fleet.busy_until_s, fleet.charge_until_s, fleet.encounters)
    return [np.ascontiguousarray(a).tobytes() for a in arrays] + [
        repr(fleet.rng.bit_generator.state).encode(), repr((fleet.blocked_moves, fleet.now_s)).encode()]


@pytest.mark.parametrize("n, seed", [(2, 0), (6, 1), (12, 2), (16, 3)])
def test_a_small_fleet_steps_as_the_array_step_to_the_bit(n, seed):
    fleets = []
    for _ in range(2):
        fleet = crowd(n, seed)
        fleet.obstacle_rate_per_m = np.full(n, 0.05)  # obstacles: the same Poisson draws from the same stream
        fleet.obstacle_time_s, fleet.obstacle_energy = 2.0, 0.01
        fleet.energy_per_m[0] = 0.0  # one that never tires
        fleet.energy[1] = 0.002  # one that runs flat within a step or two
        fleet.charge(n - 1, 1.5)  # one that charges, then holds
        fleets.append(fleet)
    small, reference = fleets
    reference.step = array_step(reference)
    factor = np.where(np.arange(n) % 3 == 0, 2.0, 1.0)  # a hazard doubles some robots' energy
    hits = 0
    for step in range(60):
        for fleet in fleets:
            fleet.step(0.25, factor if step % 2 else None)
        assert whole_state(small) == whole_state(reference), f"step {step}"
        hits = int(small.encounters.sum())
        if step == 30:  # new goals for everyone, through the crowd again
            for fleet in fleets:
                for k in range(n):
                    fleet.goto(k, float(fleet.xy[-1 - k, 0]), float(fleet.xy[-1 - k, 1]), 1.5)
    assert hits > 0  # obstacles were met
    assert small.blocked_moves > 0 or n < 6  # in a crowd, the reflex refused moves


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_a_paper_trial_steps_as_on_the_array_path(name):
    scenario = load_scenario(name)
    small, reference = Trial(scenario, seed=4), Trial(scenario, seed=4)
    reference.fleet.step = array_step(reference.fleet)
    for decision in range(400):
        for trial in (small, reference):
            trial.decide()
            between_decisions(trial)
        assert whole_state(small.fleet) == whole_state(reference.fleet), f"decision {decision}"
    assert small.result() == reference.result()


# -- reports shared in one process, against reports that each cross the wire ---------------------------------


def beliefs_state(trial: Trial) -> list[bytes]:
    out = []
    for brain in trial.brains:
        b = brain.beliefs
        out += [b.known.tobytes(), b.victim_xy.tobytes(), b.needs_supply.tobytes(), repr(b.new_sightings).encode()]
    return out


@pytest.mark.parametrize("name, decisions", [("3C3O-C", 60), ("large", 4)])
def test_reports_shared_in_one_process_decide_as_reports_that_cross_the_wire(name, decisions, monkeypatch):
    from hrt import runner
    from hrt.bus import InMemoryBus

    unions = []  # per union of reports: whether some of them were the very same arrays
    union = runner._union

    def counted(reports):
        unions.append(len({id(r) for r in reports}) < len(reports))
        return union(reports)

    monkeypatch.setattr(runner, "_union", counted)
    scenario = load_scenario(name)
    shared, wired = Trial(scenario, seed=2, bus=InMemoryBus()), Trial(scenario, seed=2)  # the tests' encoding bus
    for decision in range(decisions):
        for trial in (shared, wired):
            trial.decide()
            between_decisions(trial)
        assert beliefs_state(shared) == beliefs_state(wired), f"decision {decision}"
        assert fleet_state(shared) == fleet_state(wired), f"decision {decision}"
    assert shared.result() == wired.result()
    if name == "large":
        assert any(unions)  # the same report did reach teammates many times over, and was merged once


# -- the collision monitor on a few pairs, against its array code -------------------------------------------


def random_movers(rng, n: int, side_m: float, standing: float):
    """``n`` robots on a square of ``side_m``: positions, unit headings (a share ``standing`` of them zero),
    speeds and energies (with ties, which the monitor breaks by id), for the collision monitor's tests."""
    xy = rng.uniform(0.0, side_m, (n, 2))
    angle = rng.uniform(-np.pi, np.pi, n)
    heading = np.column_stack([np.cos(angle), np.sin(angle)])
    heading[rng.random(n) < standing] = 0.0
    speed = rng.choice([0.0, 1.0, 2.0, 5.0], n)
    energy = rng.choice([0.4, 0.6, 0.6, 0.9], n)
    return xy, heading, speed, energy


@pytest.mark.parametrize("seed", range(6))
def test_the_monitor_on_few_pairs_finds_the_groups_its_array_code_finds(seed, monkeypatch):
    from hrt import negotiation
    from hrt.bus import InMemoryBus

    rng = np.random.default_rng(seed)
    monitor = negotiation.CollisionMonitor(InMemoryBus(), conflict_distance_m=3.0, horizon_s=1.0)
    found = 0
    for _ in range(300):
        n = int(rng.integers(2, 9))
        xy, heading, speed, energy = random_movers(rng, n, side_m=12.0, standing=0.15)
        ids = [f"r{k}" for k in range(n)]
        few = monitor.detect(ids, xy, heading, speed, energy)
        monkeypatch.setattr(negotiation, "FEW_PAIRS", 0)
        assert monitor.detect(ids, xy, heading, speed, energy) == few
        monkeypatch.setattr(negotiation, "FEW_PAIRS", 32)
        found += len(few)
    assert found > 50  # conflicts were found, not only their absence


# -- the victims open to robots sharing the world's snapshot, built once, against each robot's own mask ------


def plain_open(b, carry: bool):
    """What ``hrt.brain._shared_open`` stands for, built by the robot alone (no sharing, no cache)."""
    mask = b.known & ~b.taken if b.taken is not None else b.known.copy()
    mask &= ~b.needs_supply if carry else b.needs_supply
    ids = np.flatnonzero(mask)
    vxy = b.victim_xy[ids]
    return ids, vxy, vxy[:, 0], vxy[:, 1]


def plans_state(trial: Trial) -> list:
    return [(b.beliefs.candidates.tobytes(), b.beliefs.candidate_cost_s.tobytes(),
             repr(b.beliefs.energy_needed_fraction), b._open_ids.tobytes()) for b in trial.brains]


@pytest.mark.parametrize("name, decisions", [("3C3O-C", 300), ("6O", 300), ("humans-3", 200), ("large", 12)])
def test_open_victims_shared_by_snapshot_holders_are_each_robots_own(name, decisions, monkeypatch):
    from hrt import brain

    scenario = load_scenario(name)
    shared, own = Trial(scenario, seed=5, bus=InMemoryBus()), Trial(scenario, seed=5, bus=InMemoryBus())
    low_batteries(shared)
    low_batteries(own)
    fast = brain._shared_open
    calls = {"shared": 0}

    def counted(b, carry):
        calls["shared"] += 1
        return fast(b, carry)

    for decision in range(decisions):
        monkeypatch.setattr(brain, "_shared_open", counted)
        shared.decide()
        monkeypatch.setattr(brain, "_shared_open", plain_open)
        own.decide()
        assert plans_state(shared) == plans_state(own), f"decision {decision}"
        assert fleet_state(shared) == fleet_state(own), f"decision {decision}"
        for trial in (shared, own):
            between_decisions(trial)
    assert shared.result() == own.result()
    assert calls["shared"] > 0


def test_open_victims_are_shared_only_by_robots_of_the_same_snapshot_market_and_task():
    from types import SimpleNamespace

    from hrt import brain

    rng = np.random.default_rng(7)
    checked = 0
    for tick in range(40):
        if tick % 8 == 0:  # a new snapshot; between, the same one (the world's arrays, kept from tick to tick)
            n = int(rng.integers(1, 60))
            known, needs = rng.random(n) < 0.7, rng.random(n) < 0.3
            xy = rng.uniform(-50.0, 50.0, (n, 2))
        else:
            xy[rng.integers(0, n)] += 3.0  # moved in place between ticks (a failed robot's victims)
        takens = [None, rng.random(n) < 0.2, rng.random(n) < 0.5]
        for _ in range(12):
            carry = bool(rng.random() < 0.5)
            b = SimpleNamespace(now_s=float(tick), known=known, taken=takens[int(rng.integers(0, 3))],
                                needs_supply=needs, victim_xy=xy, task_kind="carry" if carry else "supply")
            got, expected = brain._shared_open(b, carry), plain_open(b, carry)
            assert [a.tobytes() for a in got] == [a.tobytes() for a in expected]
            checked += len(got[0])
    assert checked > 0


@pytest.mark.parametrize("n, seed", [(2, 0), (6, 1), (16, 2)])
def test_a_small_fleets_movers_and_headings_are_the_array_codes(n, seed, monkeypatch):
    from hrt import kinematics

    rng = np.random.default_rng(seed)
    fleet = crowd(n, seed)
    found = 0
    for step in range(80):
        if step % 10 == 0:  # some are busy, some stand on their goal, some hold or charge
            k = int(rng.integers(0, n))
            fleet.busy(k, float(rng.choice([0.0, 0.5, 2.0])))
            j = int(rng.integers(0, n))
            fleet.goto(j, float(fleet.xy[j, 0]), float(fleet.xy[j, 1]), 1.0)
            if rng.random() < 0.5:
                fleet.charge(int(rng.integers(0, n)), 1.0)
            g = int(rng.integers(0, n))
            fleet.goto(g, float(fleet.xy[g, 0] + rng.normal(0.0, 1e-12)), float(fleet.xy[g, 1]) + rng.normal(), 2.0)
        small = fleet.movers()
        monkeypatch.setattr(kinematics, "SMALL_FLEET", 0)
        reference = fleet.movers()
        monkeypatch.setattr(kinematics, "SMALL_FLEET", 16)
        assert small[0].tolist() == reference[0].tolist() and small[0].dtype == reference[0].dtype
        assert small[1].tobytes() == reference[1].tobytes() and small[1].shape == reference[1].shape
        found += len(small[0])
        fleet.step(0.25)
    assert found > 0


# -- the safety reflex's passes over a few pairs on Python floats, against its array pass -------------------


def array_passes(fleet: KinematicFleet):
    """``fleet.step`` with every pass of the reflex on arrays, however few its pairs (the reference)."""
    from hrt import kinematics

    step = fleet.step

    def stepped(dt_s, energy_factor=None):
        few, kinematics.FEW_PAIRS = kinematics.FEW_PAIRS, -1
        try:
            step(dt_s, energy_factor)
        finally:
            kinematics.FEW_PAIRS = few

    return stepped


@pytest.mark.parametrize("n, seed", [(24, 0), (40, 2), (150, 3), (400, 4)])  # above SMALL_FLEET: the array reflex
def test_the_reflex_passes_over_few_pairs_refuse_as_its_array_passes(n, seed):
    from hrt import kinematics

    few, reference = crowd(n, seed), crowd(n, seed)
    reference.step = array_passes(reference)
    passes = {"few": 0}
    pass_few = kinematics.KinematicFleet._pass_few

    def counted(self, *args):
        passes["few"] += 1
        return pass_few(self, *args)

    few._pass_few = counted.__get__(few)
    for step in range(40):
        few.step(0.25)
        reference.step(0.25)
        assert whole_state(few) == whole_state(reference), f"step {step}"
    assert few.blocked_moves > 0 and passes["few"] > 0  # the crowd made the reflex refuse, in passes of few pairs


# (seed 6 of the large scenario: the reflex first refuses a move at decision 4, and 142 times by decision 12)
@pytest.mark.parametrize("name, decisions", [("large", 12), ("3C3O-C", 200)])
def test_a_trial_with_the_reflex_on_few_pairs_moves_as_on_arrays(name, decisions):
    scenario = load_scenario(name)
    few, reference = Trial(scenario, seed=6, bus=InMemoryBus()), Trial(scenario, seed=6, bus=InMemoryBus())
    reference.fleet.step = array_passes(reference.fleet)
    for decision in range(decisions):
        for trial in (few, reference):
            trial.decide()
            between_decisions(trial)
        assert whole_state(few.fleet) == whole_state(reference.fleet), f"decision {decision}"
    assert few.result() == reference.result()
    assert few.fleet.blocked_moves > 0 or name != "large"


# -- the collision monitor on many pairs (arrays, scipy's components), against its Python code on every pair ---


@pytest.mark.parametrize("robots, seed", [(40, 0), (300, 1), (1500, 2)])
def test_the_monitor_on_many_pairs_finds_the_groups_its_python_code_finds(robots, seed, monkeypatch):
    from hrt import negotiation

    rng = np.random.default_rng(seed)
    monitor = negotiation.CollisionMonitor(InMemoryBus(), conflict_distance_m=3.0, horizon_s=1.0)
    side = 4.0 * np.sqrt(robots)  # a crowd: each robot has a few within reach
    grouped = 0
    for _ in range(6):
        xy, heading, speed, energy = random_movers(rng, robots, side_m=side, standing=0.1)
        ids = [f"r{k:04d}" for k in range(robots)]
        fast = monitor.detect(ids, xy, heading, speed, energy)
        monkeypatch.setattr(negotiation, "FEW_PAIRS", 10**9)  # every pair on Python floats, union-find
        assert monitor.detect(ids, xy, heading, speed, energy) == fast
        monkeypatch.setattr(negotiation, "FEW_PAIRS", 32)
        grouped += sum(len(g.members) > 2 for g in fast)
    assert grouped > 0  # groups of more than two robots were found
