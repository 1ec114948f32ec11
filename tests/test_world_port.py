"""The World port: a brain learns victims only from its sensing and its teammates, and changes the world
only through the rules it asks for."""

import msgspec
import numpy as np
import pytest
from sim_harness import scenario

from hrt import keys
from hrt.messages import MESSAGE_TYPES, Sighting
from hrt.runner import Trial
from hrt.scenario import load_scenario
from hrt.world import VictimStatus, World
from hrt.world_port import InProcessWorld, WorldPort

PORT_MEMBERS = ("constants", "sense", "pick_up", "supply", "drop_off", "restock", "may_recharge")


class StrictPort:
    """Exposes the World port's members and nothing else: reaching past it raises AttributeError."""

    def __init__(self, port: InProcessWorld) -> None:
        self._port = port
        self.calls: list[str] = []

    def __getattr__(self, name: str):
        if name not in PORT_MEMBERS:
            raise AttributeError(f"the brain reached past the World port: {name}")
        self.calls.append(name)
        return getattr(self._port, name)


def run(trial: Trial, seconds: float) -> None:
    sim = trial.scenario.simulation
    decide_every = sim.steps_per_decision
    for step in range(int(round(seconds / sim.physics_dt_s))):
        if step % decide_every == 0:
            trial.decide()
        trial.fleet.step(sim.physics_dt_s)
        trial.clock.advance(sim.physics_dt_s)


@pytest.mark.parametrize("name", ["3C3O-C", "default"])
def test_brains_behind_a_strict_port_decide_exactly_as_before(name):
    sc = load_scenario(name).with_duration(60.0)
    reference, strict = Trial(sc, seed=3), Trial(sc, seed=3)
    ports = []
    for brain in strict.brains:
        port = StrictPort(brain.world)
        brain.world = port
        ports.append(port)
    run(reference, 60.0)
    run(strict, 60.0)
    assert strict.world.rescued == reference.world.rescued > 0
    assert np.array_equal(strict.fleet.xy, reference.fleet.xy)
    assert any("pick_up" in p.calls for p in ports) and any("drop_off" in p.calls for p in ports)


def test_a_carrier_knows_only_the_victims_it_sensed():
    # a lone carrier with a 2 m sensing range, two victims 40 m apart: it knows of the one it passed by only
    sc = scenario(team="carrier = 1", victims=2, victim_box=(-30.0, 30.0, 30.0, 30.001), carrier_sensing_m=2.0)
    trial = Trial(sc, seed=1)
    brain = trial.brains[0]
    assert not brain.beliefs.known.any()
    assert not brain.beliefs.victim_xy.any()  # nothing known, nothing placed
    xy = trial.world.victims_xy
    trial.fleet.xy[0] = xy[0] + (0.5, 0.0)  # put it next to victim 0
    trial.decide()
    assert brain.beliefs.known.tolist() == [True, False]
    assert np.array_equal(brain.beliefs.victim_xy[0], xy[0])
    assert not brain.beliefs.victim_xy[1].any()


def test_a_supplied_victim_is_reported_so_that_carriers_take_it():
    # a supplier supplies the one victim that needs a resource; the carrier (1.5 m sensing, far away) learns of
    # it only from the supplier's report, and then carries it home
    sc = scenario(team="carrier = 1\nsupplier = 1", victims=1, cooperative=True, carrier_sensing_m=1.5,
                  extra_world="needs_supply_fraction = 1.0", duration_s=120.0)
    trial = Trial(sc, seed=0)
    reports = []
    trial.bus.subscribe(keys.ALL_VICTIM_REPORTS, lambda key, r: reports.append(r))
    result = trial.run()
    assert trial.world.supplies == 1
    assert any(r.robot_id == "s000" and r.needs_supply == (False,) for r in reports)
    assert result.rescued == 1


def test_the_in_process_port_senses_like_the_world():
    sc = load_scenario("default")
    world = World.generate(sc.world, np.random.default_rng(5))
    port = InProcessWorld(world)
    assert isinstance(port, WorldPort)
    assert port.constants.victim_count == sc.world.victims
    centre = world.victims_xy[0]
    sighting = port.sense("c000", centre, 3.0)
    d = np.hypot(*(world.victims_xy - centre).T)
    assert set(sighting.waiting_ids) == set(np.flatnonzero(d <= 3.0).tolist())
    for vid, (x, y), needs in zip(sighting.waiting_ids, sighting.waiting_xy_m, sighting.needs_supply):
        assert (x, y) == tuple(world.victims_xy[vid])
        assert needs == bool(world.needs_supply[vid])
    assert port.restock("s000", np.array([0.0, 0.0])).ok
    assert not port.restock("s000", np.array([30.0, 30.0])).ok
    assert port.restock("s000", np.array([30.0, 30.0])).reason == "not at the shelter"


def test_a_rule_request_is_read_the_same_by_every_server_of_world_rule():
    from hrt.messages import RuleRequest
    from hrt.world_port import apply_rule

    sc = load_scenario("default")
    world = World.generate(sc.world, np.random.default_rng(5))
    port = InProcessWorld(world)
    n = port.constants.victim_count
    x, y = (float(c) for c in world.victims_xy[0])
    ask = lambda rule, **kw: apply_rule(port, RuleRequest(robot_id="c000", rule=rule, x_m=x, y_m=y, **kw))  # noqa: E731
    for bad in ((), (0, 1), (n,), (-1,)):
        refused = ask("pick_up", victims=bad, load=0, capacity=3)
        assert (refused.ok, refused.reason) == (False, f"pick_up needs one victim id in 0..{n - 1}")
    assert world.status[0] == VictimStatus.WAITING  # nothing changed
    assert ask("pick_up", victims=(0,), load=0, capacity=3).ok
    assert world.status[0] == VictimStatus.CARRIED
    # a world without people has no hand-over: refused, not taken for another rule (a recharge)
    handed = ask("hand_over", human_id="medic1", units=2)
    assert (handed.ok, handed.reason) == (False, "no person in this mission")
    assert not ask("recharge").ok  # a victim is not at the charger


def test_every_message_type_crosses_json_and_back():
    assert len({t.SCHEMA for t in MESSAGE_TYPES}) == len(MESSAGE_TYPES)
    sighting = Sighting(waiting_ids=(1, 2), waiting_xy_m=((0.1, 0.2), (3.0, -4.5)), needs_supply=(True, False),
                        gone_ids=(7,))
    wire = msgspec.json.encode(sighting)
    assert msgspec.json.decode(wire, type=Sighting) == sighting
    with pytest.raises(msgspec.ValidationError):
        msgspec.json.decode(b'{"waiting_ids": ["x"], "waiting_xy_m": [], "needs_supply": [], "gone_ids": []}',
                            type=Sighting)


def test_keys_refuse_ids_that_are_not_one_chunk():
    assert keys.robot_state("c000") == "robot/c000/state"
    assert keys.check_chunk("c000") == "c000"
    # whitespace anywhere (a console's line splits there), not only at the ends
    for bad in ("", "a/b", "a*", "a b ", "dr who", "tab\there", "x$y"):
        with pytest.raises(ValueError):
            keys.check_chunk(bad)
