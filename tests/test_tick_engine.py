"""The lean tick engine against py_trees' own tick, on random trees of every kind of node py_trees offers.

Two copies of one random tree (sequences and selectors with and without memory, decorators, a parallel, an
eternal guard, one-shots) get the same scripted leaves. One is ticked by ``tick_once()``, the other by
:class:`hrt.tick_engine.TickEngine`. After every tick, the calls each leaf received (initialise, update,
terminate and the status it was given, in order) and every node's status and running child must match.
"""

from __future__ import annotations

import random

import py_trees
import pytest
from py_trees.common import Status

from hrt.tick_engine import TickEngine

S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING


class Scripted(py_trees.behaviour.Behaviour):
    """A leaf that returns its script's statuses in turn and writes every lifecycle call into ``log``."""

    def __init__(self, name: str, script: list[Status], log: list) -> None:
        super().__init__(name)
        self.script, self.log, self.count = script, log, 0

    def initialise(self) -> None:
        self.log.append((self.name, "initialise"))

    def update(self) -> Status | None:
        status = self.script[self.count % len(self.script)]
        self.count += 1
        self.log.append((self.name, "update", status))
        return status

    def terminate(self, new_status: Status) -> None:
        self.log.append((self.name, "terminate", new_status))


class Quiet(Scripted):
    """A leaf with py_trees' empty initialise and terminate (the engine skips calling them)."""

    initialise = py_trees.behaviour.Behaviour.initialise
    terminate = py_trees.behaviour.Behaviour.terminate


class OwnStop(Scripted):
    """A leaf that overrides ``stop`` itself: the engine must leave its stopping to py_trees."""

    def stop(self, new_status: Status) -> None:
        self.log.append((self.name, "stop", new_status))
        super().stop(new_status)


class Logged(py_trees.composites.Sequence):
    """A composite with lifecycle hooks of its own (py_trees calls them too)."""

    def __init__(self, name: str, log: list, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.log = log

    def initialise(self) -> None:
        self.log.append((self.name, "initialise"))

    def terminate(self, new_status: Status) -> None:
        self.log.append((self.name, "terminate", new_status))


DECORATORS = (
    lambda name, child: py_trees.decorators.Inverter(name, child),
    lambda name, child: py_trees.decorators.SuccessIsRunning(name, child),
    lambda name, child: py_trees.decorators.FailureIsRunning(name, child),
    lambda name, child: py_trees.decorators.RunningIsFailure(name, child),
    lambda name, child: py_trees.decorators.Retry(name, child, num_failures=2),
    lambda name, child: py_trees.decorators.Repeat(name, child, num_success=2),
    lambda name, child: py_trees.decorators.Count(name, child),
    lambda name, child: py_trees.decorators.OneShot(name, child, py_trees.common.OneShotPolicy.ON_COMPLETION),
)


def random_tree(seed: int, log: list, depth: int = 0) -> py_trees.behaviour.Behaviour:
    """The same seed builds the same tree (names are positions, so the two copies can be compared)."""
    rng = random.Random(seed)
    counter = iter(range(10_000))

    def build(depth: int) -> py_trees.behaviour.Behaviour:
        name = f"n{next(counter)}"
        roll = rng.random()
        if depth >= 4 or roll < 0.35:
            script = [rng.choice((S, F, R, R)) for _ in range(rng.randint(1, 6))]
            if rng.random() < 0.05:
                script.append(None)  # not a status: py_trees reads it as INVALID
            return rng.choice((Scripted, Scripted, Scripted, Quiet, OwnStop))(name, script, log)
        if roll < 0.5:
            return rng.choice(DECORATORS)(name, build(depth + 1))
        children = [build(depth + 1) for _ in range(rng.randint(0 if roll < 0.52 else 1, 4))]
        if roll < 0.55:
            policy = rng.choice((py_trees.common.ParallelPolicy.SuccessOnAll(),
                                 py_trees.common.ParallelPolicy.SuccessOnOne()))
            return py_trees.composites.Parallel(name, policy, children=children)
        if roll < 0.58:
            guard = Scripted(name + "-guard", [rng.choice((S, F, R)) for _ in range(3)], log)
            condition = lambda: guard.update() == S  # noqa: E731
            return py_trees.decorators.EternalGuard(name, py_trees.composites.Sequence(name + "-seq", memory=False,
                                                                                      children=children), condition)
        if roll < 0.62:
            return Logged(name, log, memory=rng.random() < 0.5, children=children)
        kind = py_trees.composites.Sequence if rng.random() < 0.5 else py_trees.composites.Selector
        return kind(name, memory=rng.random() < 0.5, children=children)

    return build(depth)


def snapshot(root: py_trees.behaviour.Behaviour) -> list[tuple]:
    """Every node's status, and for composites the position of its current child."""
    nodes = list(root.iterate())
    where = {id(node): k for k, node in enumerate(nodes)}
    return [(node.name, node.status,
             where.get(id(getattr(node, "current_child", None)), None) if hasattr(node, "current_child") else "-")
            for node in nodes]


@pytest.mark.parametrize("inline, shape_seen", [(True, False), (True, True), (False, False)],
                         ids=["straight-line", "straight-line of a shape written before", "closures"])
@pytest.mark.parametrize("seed", range(400))
def test_the_engine_makes_every_call_py_trees_makes_in_the_same_order(seed, inline, shape_seen):
    import hrt.tick_engine as tick_engine

    log_ref, log_lean, log_first = [], [], []
    reference, lean = random_tree(seed, log_ref), random_tree(seed, log_lean)
    tick_engine._MADE.clear()
    if shape_seen:  # a tree of the same shape first: the lean one's code is not written again but reused
        TickEngine(random_tree(seed, log_first), inline=inline)
    engine = TickEngine(lean, inline=inline)
    for tick in range(25):
        reference.tick_once()
        status = engine.tick()
        assert status == reference.status, f"tick {tick}"
        assert log_lean == log_ref, f"tick {tick}"
        assert snapshot(lean) == snapshot(reference), f"tick {tick}"
    assert log_first == []  # the reused code ticks the lean tree's own nodes, not the first tree's


def test_the_random_trees_exercise_preemption_memory_and_foreign_nodes():
    """The comparison above is only as good as the trees: they must preempt running leaves, resume
    remembered children, and contain nodes the engine hands to py_trees."""
    preempted = resumed = 0
    foreign = set()
    mixed = 0  # trees with straight-line code inside a closure's node and a closure's node inside it
    for seed in range(400):
        log: list = []
        root = random_tree(seed, log)
        inlined = TickEngine(random_tree(seed, []), inline=True).inlined
        memories = {getattr(n, "memory", None) for n in root.iterate() if n.children}
        mixed += 0 < inlined < len(list(root.iterate())) and {True, False} <= memories
        foreign |= {type(n).__name__ for n in root.iterate()
                    if isinstance(n, (py_trees.composites.Parallel, py_trees.decorators.EternalGuard,
                                      py_trees.decorators.OneShot))}
        running_before: set[str] = set()
        for _ in range(25):
            root.tick_once()
            preempted += sum(1 for e in log if e[1] == "terminate" and e[2] == Status.INVALID and e[0] in running_before)
            log.clear()
            resumed += sum(1 for n in root.iterate() if getattr(n, "memory", False) and n.status == R
                           and n.current_child is not n.children[0])
            running_before = {n.name for n in root.iterate() if n.status == R}
    assert preempted > 100 and resumed > 100
    assert foreign == {"Parallel", "EternalGuard", "OneShot"}
    assert mixed > 50


def test_the_needs_tree_is_ticked_as_straight_line_code_with_no_node_left_to_a_closure():
    from hrt.tree import build_needs_tree

    tree = build_needs_tree()
    assert TickEngine(tree).inlined == len(list(tree.iterate()))


class Invalid(py_trees.behaviour.Behaviour):
    def update(self):
        return None


def test_an_update_that_returns_no_status_reads_as_invalid_as_in_py_trees():
    reference = py_trees.composites.Selector("root", memory=False, children=[Invalid("bad"), py_trees.behaviours.Success("ok")])
    lean = py_trees.composites.Selector("root", memory=False, children=[Invalid("bad"), py_trees.behaviours.Success("ok")])
    reference.tick_once()
    assert TickEngine(lean).tick() == reference.status == S
    assert snapshot(lean) == snapshot(reference)
    assert lean.children[0].status == Status.INVALID


def test_at_debug_level_py_trees_ticks_so_its_log_lines_still_appear(capsys):
    root = py_trees.composites.Sequence("root", memory=False, children=[py_trees.behaviours.Success("ok")])
    engine = TickEngine(root)
    engine.tick()
    assert "tick()" not in capsys.readouterr().out
    level = py_trees.logging.level
    py_trees.logging.level = py_trees.logging.Level.DEBUG
    try:
        assert engine.tick() == S
    finally:
        py_trees.logging.level = level
    assert "Sequence.tick()" in capsys.readouterr().out
