"""A lean tick of a py_trees tree: the same decisions as py_trees' own tick, without its per-node overhead.

py_trees stays the definition of the brain: it builds the tree, draws it and keeps every node's state
(``status``, a composite's ``current_child``). :class:`TickEngine` only replaces the machinery of one tick.
py_trees ticks through nested generators, formats a debug message per node per tick before the log level is
checked, builds ``list(Status)`` per node per tick, and re-creates a generator on every stop; in the lockstep
experiment that was more than a third of the run. The engine compiles the tree once into plain closures that
call the same ``initialise``/``update``/``terminate`` of the same nodes, in the same order, with the same
statuses, including preemption (``stop(INVALID)`` cascading down a branch in py_trees' order). An
``initialise`` or ``terminate`` a class does not override is py_trees' empty default, and is not called.
A memory-less Sequence or Selector and every memory-less composite and plain leaf below it are written out
as one function of straight-line Python (the same statements as those closures, unrolled over the
children; :class:`_Straight`), compiled once per shape of tree: a tick of the needs tree is then one call
plus the behaviours' own, where the closures made one call per node.

What it covers by its own code, mirroring py_trees 2.x line by line: leaf behaviours (any subclass that
keeps ``Behaviour.tick``/``Behaviour.stop``), ``Sequence`` and ``Selector`` (memory or not), and decorators
that keep ``Decorator.tick``/``Decorator.stop`` (Inverter, Timeout, Retry...). Any other node (a
``Parallel``, ``EternalGuard``, ``OneShot``, a class that overrides ``tick`` or ``stop``) is ticked and
stopped by py_trees itself, so the engine is never wrong about a node it does not know, only slower.

Not kept: py_trees' debug log lines (when ``py_trees.logging.level`` is DEBUG, :meth:`TickEngine.tick` hands
the whole tick to py_trees, so they still appear) and the ``iterator`` attribute that py_trees re-creates on
every stop and never reads. The tree's shape must not change after the engine is built (build a new one).
``tests/test_tick_engine.py`` holds the engine equal to py_trees, node by node, after every tick.
"""

from __future__ import annotations

import functools
from typing import Callable

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status
from py_trees.composites import Composite, Selector, Sequence
from py_trees.decorators import Decorator

RUNNING, SUCCESS, FAILURE, INVALID = Status.RUNNING, Status.SUCCESS, Status.FAILURE, Status.INVALID
_STATUSES = tuple(Status)
_DEBUG = py_trees.logging.Level.INFO  # below this level py_trees logs every tick: let it do the tick

Tick = Callable[[], Status]
Stop = Callable[[Status], None]


def _nothing(*_: object) -> None:
    pass


def _checked(node: Behaviour, status: object) -> Status:
    """As py_trees: an update that returns anything but a Status is logged and read as INVALID."""
    if status in _STATUSES:
        return status  # type: ignore[return-value]
    node.logger.error(f"A behaviour returned an invalid status, setting to INVALID [{status}][{node.name}]")
    return INVALID


def _hook(node: Behaviour, name: str) -> Callable | None:
    """The node's ``initialise`` or ``terminate``, or None when its class keeps py_trees' empty default."""
    if _keeps(type(node), name, (Behaviour,)):
        return None
    return getattr(node, name)


def _own_method(node: Behaviour, name: str, *owners: type) -> bool:
    """Whether ``node``'s class takes method ``name`` unchanged from one of ``owners``."""
    return _keeps(type(node), name, owners)


@functools.cache
def _keeps(cls: type, name: str, owners: tuple[type, ...]) -> bool:
    """Whether class ``cls`` takes method ``name`` unchanged from one of ``owners`` (asked once per class: a
    thousand robots' trees are made of the same few classes)."""
    method = getattr(cls, name)
    return any(method is getattr(owner, name) for owner in owners)


class TickEngine:
    """Ticks the tree rooted at ``root`` as ``root.tick_once()`` does, faster.

    >>> engine = TickEngine(tree)   # after tree.setup(...)
    >>> status = engine.tick()      # same node states as tree.tick_once()
    """

    def __init__(self, root: Behaviour, inline: bool = True) -> None:
        """``inline=False`` keeps every node a closure of its own (the engine before straight-line code; the
        tests compare both with py_trees)."""
        self.root = root
        self.inline = inline
        self.inlined = 0  # nodes whose tick is part of straight-line code
        self._stops: dict[int, Stop] = {}
        self._tick = self._compile(root)

    def tick(self) -> Status:
        """One tick of the whole tree; returns the root's new status."""
        if py_trees.logging.level < _DEBUG:
            self.root.tick_once()
            return self.root.status
        return self._tick()

    # -- compiling: one closure per node for its tick, one for its stop ------------------------------------

    def _stop_of(self, node: Behaviour) -> Stop:
        stop = self._stops.get(id(node))
        if stop is None:
            stop = self._stops[id(node)] = self._compile_stop(node)
        return stop

    def _stop_or_none(self, node: Behaviour) -> Stop | None:
        """None when stopping ``node`` only sets its status (a leaf with py_trees' stop and no terminate)."""
        if not node.children and _own_method(node, "stop", Behaviour) and _hook(node, "terminate") is None:
            return None
        return self._stop_of(node)

    def _finish_or_none(self, node: Behaviour) -> Stop | None:
        """None when stopping composite ``node`` with SUCCESS or FAILURE only sets its status."""
        if _own_method(node, "stop", Composite, Sequence, Selector) and _hook(node, "terminate") is None:
            return None
        return self._stop_of(node)

    def _compile_stop(self, node: Behaviour) -> Stop:
        terminate = _hook(node, "terminate") or _nothing
        if isinstance(node, Composite) and _own_method(node, "stop", Composite, Sequence, Selector):
            children = list(node.children)
            pairs = [(c, self._stop_or_none(c)) for c in children]

            def stop_composite(new_status: Status) -> None:  # Composite.stop
                if new_status is INVALID:
                    node.current_child = None
                    for child, child_stop in pairs:
                        if child.status is not INVALID:
                            if child_stop is None:
                                child.status = INVALID
                            else:
                                child_stop(INVALID)
                terminate(new_status)
                node.status = new_status

            return stop_composite
        if isinstance(node, Decorator) and _own_method(node, "stop", Decorator):
            decorated = node.decorated
            decorated_stop = self._stop_of(decorated)

            def stop_decorator(new_status: Status) -> None:  # Decorator.stop
                terminate(new_status)
                if new_status is INVALID:
                    decorated_stop(new_status)
                if decorated.status is RUNNING:
                    decorated_stop(INVALID)
                node.status = new_status

            return stop_decorator
        if not node.children and _own_method(node, "stop", Behaviour):

            def stop_leaf(new_status: Status) -> None:  # Behaviour.stop
                terminate(new_status)
                node.status = new_status

            return stop_leaf
        return node.stop  # a node the engine does not know: py_trees stops it

    def _compile(self, node: Behaviour) -> Tick:
        if self.inline and _straight(node):
            return _Straight(self).compile(node)
        if type(node).tick is Sequence.tick:
            return self._compile_sequence(node)  # type: ignore[arg-type]
        if type(node).tick is Selector.tick:
            return self._compile_selector(node)  # type: ignore[arg-type]
        if isinstance(node, Decorator) and type(node).tick is Decorator.tick:
            return self._compile_decorator(node)
        if not node.children and type(node).tick is Behaviour.tick and _own_method(node, "stop", Behaviour):
            return self._compile_leaf(node)
        return self._compile_foreign(node)

    def _compile_foreign(self, node: Behaviour) -> Tick:
        def tick_foreign() -> Status:
            # the node's generator yields itself last, after its subtree, and then ends: running it out is
            # what a py_trees parent sees when it gets the node back
            for _ in node.tick():
                pass
            return node.status

        return tick_foreign

    def _compile_leaf(self, node: Behaviour) -> Tick:
        # Behaviour.tick, with Behaviour.stop inlined (its terminate, then the status set below)
        initialise, update = _hook(node, "initialise"), node.update
        terminate = _hook(node, "terminate")
        if terminate is None:

            def tick_leaf() -> Status:
                if initialise is not None and node.status is not RUNNING:
                    initialise()
                new_status = update()
                if new_status not in _STATUSES:
                    new_status = _checked(node, new_status)
                node.status = new_status
                return new_status

            return tick_leaf

        def tick_leaf_terminating() -> Status:
            if initialise is not None and node.status is not RUNNING:
                initialise()
            new_status = update()
            if new_status not in _STATUSES:
                new_status = _checked(node, new_status)
            if new_status is not RUNNING:
                terminate(new_status)
            node.status = new_status
            return new_status

        return tick_leaf_terminating

    def _compile_decorator(self, node: Decorator) -> Tick:
        initialise, update, stop = _hook(node, "initialise") or _nothing, node.update, self._stop_of(node)
        tick_decorated = self._compile(node.decorated)

        def tick_decorator() -> Status:  # Decorator.tick
            if node.status is not RUNNING:
                initialise()
            tick_decorated()
            new_status = update()
            if new_status not in _STATUSES:
                new_status = _checked(node, new_status)
            if new_status is not RUNNING:
                stop(new_status)
            node.status = new_status
            return new_status

        return tick_decorator

    def _compile_sequence(self, node: Sequence) -> Tick:
        initialise, stop = _hook(node, "initialise"), self._stop_of(node)
        children = list(node.children)
        n = len(children)
        ticks = [self._compile(c) for c in children]
        stops = [self._stop_or_none(c) for c in children]
        finish = self._finish_or_none(node)
        memory = node.memory
        first = children[0] if children else None
        every = list(zip(children, stops))
        # per child k: its tick, the child after it (None for the last) and the (child, stop) pairs after it
        steps = [(ticks[k], children[k + 1] if k + 1 < n else None, every[k + 1:]) for k in range(n)]

        def tick_sequence() -> Status:  # Sequence.tick
            index = 0
            if node.status is not RUNNING:
                node.current_child = first
                for child, child_stop in every:
                    if child.status is not INVALID:
                        if child_stop is None:
                            child.status = INVALID
                        else:
                            child_stop(INVALID)
                if initialise is not None:
                    initialise()
            elif memory and node.current_child is not None:
                index = children.index(node.current_child)
            else:
                node.current_child = first
            if not n:
                node.current_child = None
                stop(SUCCESS)
                return SUCCESS
            for tick, following, after in (steps if index == 0 else steps[index:]):
                status = tick()
                if status is not SUCCESS:
                    if not memory:  # kill the dangling runners after it
                        for child, child_stop in after:
                            if child.status is not INVALID:
                                if child_stop is None:
                                    child.status = INVALID
                                else:
                                    child_stop(INVALID)
                    if status is RUNNING:
                        node.status = status
                    elif finish is None and status is not INVALID:
                        node.status = status
                    else:  # FAILURE, or INVALID from an update that returned no status: it cascades
                        stop(status)
                    return status
                if following is not None:
                    node.current_child = following
            if finish is None:
                node.status = SUCCESS
            else:
                finish(SUCCESS)
            return SUCCESS

        return tick_sequence

    def _compile_selector(self, node: Selector) -> Tick:
        initialise, stop = _hook(node, "initialise"), self._stop_of(node)
        children = list(node.children)
        n = len(children)
        ticks = [self._compile(c) for c in children]
        stops = [self._stop_or_none(c) for c in children]
        finish = self._finish_or_none(node)
        memory = node.memory
        first = children[0] if children else None
        last = children[-1] if children else None
        every = list(zip(children, stops))
        # per child k: its tick, the child itself and the (child, stop) pairs after it
        steps = [(ticks[k], children[k], every[k + 1:]) for k in range(n)]

        def tick_selector() -> Status:  # Selector.tick
            if node.status is not RUNNING:
                node.current_child = first
                if initialise is not None:
                    initialise()
            if not n:
                node.current_child = None
                stop(FAILURE)
                return FAILURE
            if memory:
                index = children.index(node.current_child)
                for child, child_stop in every[:index]:  # clear the statuses before the remembered child
                    if child.status is not INVALID:
                        if child_stop is None:
                            child.status = INVALID
                        else:
                            child_stop(INVALID)
            else:
                index = 0
            previous = node.current_child
            for tick, child, after in (steps if index == 0 else steps[index:]):
                status = tick()
                if status is RUNNING or status is SUCCESS:
                    node.current_child = child
                    if previous is None or previous != child:  # it interrupted: invalidate the lower priorities
                        for lower, lower_stop in after:
                            if lower.status is not INVALID:
                                if lower_stop is None:
                                    lower.status = INVALID
                                else:
                                    lower_stop(INVALID)
                    if status is RUNNING or finish is None:
                        node.status = status
                    else:
                        finish(status)
                    return status
            if finish is None:
                node.status = FAILURE
            else:
                finish(FAILURE)
            node.current_child = last
            return FAILURE

        return tick_selector


# -- straight-line code: a memory-less composite and the subtree below it as one function ------------------


def _straight(node: Behaviour) -> bool:
    """A composite the straight-line code covers: a memory-less Sequence or Selector with children."""
    tick = type(node).tick
    return (tick is Sequence.tick or tick is Selector.tick) and not node.memory and bool(node.children)


def _plain_leaf(node: Behaviour) -> bool:
    return not node.children and type(node).tick is Behaviour.tick and _own_method(node, "stop", Behaviour)


# the shape of a subtree (see _Straight.shape) -> its compiled factory, the recipe of the factory's arguments
# ((what, index of the node in the subtree's pre-order walk) per argument) and how many nodes it inlines: one
# writing and one compile per shape of tree per process
_MADE: dict[tuple, tuple[Callable, tuple[tuple[str, int], ...], int]] = {}


class _Straight:
    """Writes the tick of a memory-less composite, and of every memory-less composite and plain leaf below it,
    as one Python function: the statements of :meth:`TickEngine._compile_sequence`, ``_compile_selector`` and
    ``_compile_leaf``, unrolled over the children, with no call per node. Any other node below is called as
    the engine's closure for it. The source depends only on the shape of the tree (the nodes and their
    methods are the factory's arguments), so the needs trees of a whole experiment share one compile; and the
    arguments are named by their node's place in the subtree, so a tree of a shape met before is not written
    again: its own nodes, methods and closures are taken in the recorded order (a thousand robots' trees cost
    one writing, not a thousand)."""

    def __init__(self, engine: TickEngine) -> None:
        self.engine = engine
        self.lines: list[str] = []
        self.values: list[object] = []
        self.names: dict[tuple, str] = {}
        self.selectors = 0
        self.inlined = 0  # nodes of this subtree written out (those of nested foreign nodes count themselves)

    def ref(self, key: tuple, value: object) -> str:
        name = self.names.get(key)
        if name is None:
            name = self.names[key] = f"v{len(self.values)}"
            self.values.append(value)
        return name

    def node(self, node: Behaviour) -> str:
        return self.ref(("node", id(node)), node)

    @staticmethod
    def walk(root: Behaviour) -> list[Behaviour]:
        """The subtree's nodes in pre-order."""
        nodes, todo = [], [root]
        while todo:
            node = todo.pop()
            nodes.append(node)
            todo.extend(reversed(node.children))
        return nodes

    @staticmethod
    def shape(nodes: list[Behaviour]) -> tuple:
        """What the written code depends on: per node its class (which methods it keeps from py_trees, hence
        which hooks and stops there are), its memory and its number of children."""
        return tuple((type(n), getattr(n, "memory", None), len(n.children)) for n in nodes)

    def compile(self, root: Behaviour) -> Tick:
        nodes = self.walk(root)
        shape = self.shape(nodes)
        made = _MADE.get(shape)
        if made is None:
            self.emit(root, "        ")
            params = ", ".join(f"v{k}" for k in range(len(self.values)))
            source = "\n".join([f"def make({params}):", "    def tick():", *self.lines, "        return s",
                                 "    return tick"])
            scope = {"RUNNING": RUNNING, "SUCCESS": SUCCESS, "FAILURE": FAILURE, "INVALID": INVALID,
                     "_STATUSES": _STATUSES, "_checked": _checked}
            exec(compile(source, "<hrt.tick_engine straight-line tick>", "exec"), scope)
            place = {id(n): k for k, n in enumerate(nodes)}
            recipe = tuple((what, place[node_id]) for what, node_id in self.names)  # names: in argument order
            made = _MADE[shape] = (scope["make"], recipe, self.inlined)
            self.engine.inlined += self.inlined
            return scope["make"](*self.values)
        make, recipe, inlined = made
        self.engine.inlined += inlined
        return make(*[self.argument(what, nodes[k]) for what, k in recipe])

    def argument(self, what: str, node: Behaviour) -> object:
        """The factory's argument ``what`` of ``node``, as :meth:`emit` takes it."""
        if what == "node":
            return node
        if what == "tick":
            return self.engine._compile(node)
        if what == "stop":  # _stop_or_none and _finish_or_none give _stop_of when they give a stop at all
            return self.engine._stop_of(node)
        if what == "update":
            return node.update
        return _hook(node, what)  # initialise, terminate

    def out(self, indent: str, line: str) -> None:
        self.lines.append(indent + line)

    def emit(self, node: Behaviour, ind: str) -> None:
        """Code that ticks ``node`` and leaves its new status in ``s``."""
        if _straight(node):
            self.inlined += 1
            if type(node).tick is Sequence.tick:
                self.sequence(node, ind)
            else:
                self.selector(node, ind)
        elif _plain_leaf(node):
            self.inlined += 1
            self.leaf(node, ind)
        else:
            tick = self.ref(("tick", id(node)), self.engine._compile(node))
            self.out(ind, f"s = {tick}()")

    def invalidate(self, child: Behaviour, ind: str) -> None:
        c, stop = self.node(child), self.engine._stop_or_none(child)
        self.out(ind, f"if {c}.status is not INVALID:")
        if stop is None:
            self.out(ind, f"    {c}.status = INVALID")
        else:
            self.out(ind, f"    {self.ref(('stop', id(child)), stop)}(INVALID)")

    def leaf(self, node: Behaviour, ind: str) -> None:  # _compile_leaf
        n = self.node(node)
        initialise, terminate = _hook(node, "initialise"), _hook(node, "terminate")
        if initialise is not None:
            self.out(ind, f"if {n}.status is not RUNNING:")
            self.out(ind, f"    {self.ref(('initialise', id(node)), initialise)}()")
        self.out(ind, f"s = {self.ref(('update', id(node)), node.update)}()")
        self.out(ind, "if s not in _STATUSES:")
        self.out(ind, f"    s = _checked({n}, s)")
        if terminate is not None:
            self.out(ind, "if s is not RUNNING:")
            self.out(ind, f"    {self.ref(('terminate', id(node)), terminate)}(s)")
        self.out(ind, f"{n}.status = s")

    def head(self, node: Behaviour) -> tuple[str, str | None, str, str | None]:
        n = self.node(node)
        initialise = _hook(node, "initialise")
        stop = self.ref(("stop", id(node)), self.engine._stop_of(node))
        finish = self.engine._finish_or_none(node)
        return (n, None if initialise is None else self.ref(("initialise", id(node)), initialise), stop,
                None if finish is None else self.ref(("stop", id(node)), finish))

    def sequence(self, node: Sequence, ind: str) -> None:  # _compile_sequence, memory-less
        n, initialise, stop, finish = self.head(node)
        children = list(node.children)
        first = self.node(children[0])
        self.out(ind, f"if {n}.status is not RUNNING:")
        self.out(ind, f"    {n}.current_child = {first}")
        for child in children:
            self.invalidate(child, ind + "    ")
        if initialise is not None:
            self.out(ind, f"    {initialise}()")
        self.out(ind, "else:")
        self.out(ind, f"    {n}.current_child = {first}")

        def chain(k: int, ind: str) -> None:
            self.emit(children[k], ind)
            self.out(ind, "if s is SUCCESS:")
            if k + 1 < len(children):
                self.out(ind, f"    {n}.current_child = {self.node(children[k + 1])}")
                chain(k + 1, ind + "    ")
            elif finish is None:
                self.out(ind, f"    {n}.status = SUCCESS")
            else:
                self.out(ind, f"    {finish}(SUCCESS)")
            self.out(ind, "else:")  # kill the dangling runners after it
            for later in children[k + 1:]:
                self.invalidate(later, ind + "    ")
            self.out(ind, "    if s is RUNNING:")
            self.out(ind, f"        {n}.status = s")
            if finish is None:
                self.out(ind, "    elif s is not INVALID:")
                self.out(ind, f"        {n}.status = s")
            self.out(ind, "    else:")  # FAILURE, or INVALID from an update that returned no status: it cascades
            self.out(ind, f"        {stop}(s)")

        chain(0, ind)

    def selector(self, node: Selector, ind: str) -> None:  # _compile_selector, memory-less
        n, initialise, _, finish = self.head(node)
        children = list(node.children)
        previous = f"p{self.selectors}"
        self.selectors += 1
        self.out(ind, f"if {n}.status is not RUNNING:")
        self.out(ind, f"    {n}.current_child = {self.node(children[0])}")
        if initialise is not None:
            self.out(ind, f"    {initialise}()")
        self.out(ind, f"{previous} = {n}.current_child")

        def chain(k: int, ind: str) -> None:
            child = self.node(children[k])
            self.emit(children[k], ind)
            self.out(ind, "if s is RUNNING or s is SUCCESS:")
            self.out(ind, f"    {n}.current_child = {child}")
            if k + 1 < len(children):
                self.out(ind, f"    if {previous} is None or {previous} != {child}:")  # it interrupted
                for lower in children[k + 1:]:
                    self.invalidate(lower, ind + "        ")
            if finish is None:
                self.out(ind, f"    {n}.status = s")
            else:
                self.out(ind, "    if s is RUNNING:")
                self.out(ind, f"        {n}.status = s")
                self.out(ind, "    else:")
                self.out(ind, f"        {finish}(s)")
            self.out(ind, "else:")
            if k + 1 < len(children):
                chain(k + 1, ind + "    ")
                return
            if finish is None:
                self.out(ind, f"    {n}.status = FAILURE")
            else:
                self.out(ind, f"    {finish}(FAILURE)")
            self.out(ind, f"    {n}.current_child = {self.node(children[-1])}")
            self.out(ind, "    s = FAILURE")

        chain(0, ind)
