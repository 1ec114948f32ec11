"""The needs behaviour tree of Fig. 2, the same for every robot kind.

::

    Robot (sequence)
      Perception                                      Pe
      Needs (selector: the first unmet need, most urgent first, wins the tick)
        Operator (sequence)                           Op
          Operator order?      -> Obey operator
        Safety (sequence)                             Sa
          Collision conflict?  -> Give way
        Human request (sequence)                      Hr
          Task for a person?   -> Serve the person
        Basic needs (sequence)                        BN
          Energy low?          -> Recharge
        Capability (selector)                         Ca
          Deliver (sequence): Load ready? -> Deliver
          Teaming (sequence): Utility -> Plan -> Negotiation -> Agreement & Execution    U Pl Ne A&E
          Search

The Operator branch is not in Fig. 2: it is the paper's Section VI (people interrupt and re-task robots)
put above every need of the robot's own (:mod:`hrt.behaviours.operator`). The Human request branch is the
needs arbiter's order of needs (:mod:`hrt.arbiter`): a person's request comes before the robot's basic needs
(:mod:`hrt.behaviours.request`). Safety towards people is a reflex on every body command (:mod:`hrt.brain`),
not a branch, so that it holds whichever branch moves the body.

Every composite is memory-less, so the conditions of the more urgent needs are checked on every tick and a
need that becomes unmet (a conflict, a low battery) preempts the branch that was running: py_trees calls
that branch's ``terminate(INVALID)``, which stops what its ``initialise`` started.
"""

from __future__ import annotations

import py_trees

from hrt.behaviours.basic import EnergyLow, Recharge
from hrt.behaviours.capability import Deliver, LoadReady, Search
from hrt.behaviours.operator import ObeyOperator, OperatorOrder
from hrt.behaviours.perception import Perception
from hrt.behaviours.request import ServeTask, TaskForPerson
from hrt.behaviours.safety import CollisionConflict, GiveWay
from hrt.behaviours.teaming import AgreementExecution, Negotiation, Plan, Utility


def build_needs_tree(name: str = "Robot") -> py_trees.behaviour.Behaviour:
    """A fresh tree (not yet set up: the brain calls ``setup(brain=...)`` on every node)."""
    Sequence, Selector = py_trees.composites.Sequence, py_trees.composites.Selector
    operator = Sequence("Operator", memory=False, children=[OperatorOrder(), ObeyOperator()])
    safety = Sequence("Safety", memory=False, children=[CollisionConflict(), GiveWay()])
    request = Sequence("Human request", memory=False, children=[TaskForPerson(), ServeTask()])
    basic = Sequence("Basic needs", memory=False, children=[EnergyLow(), Recharge()])
    deliver = Sequence("Deliver", memory=False, children=[LoadReady(), Deliver("Deliver to shelter")])
    teaming = Sequence(
        "Teaming", memory=False, children=[Utility(), Plan(), Negotiation(), AgreementExecution()]
    )
    capability = Selector("Capability", memory=False, children=[deliver, teaming, Search()])
    needs = Selector("Needs", memory=False, children=[operator, safety, request, basic, capability])
    return Sequence(name, memory=False, children=[Perception(), needs])


def render_tree(show_status: bool = False, root: py_trees.behaviour.Behaviour | None = None) -> str:
    """The tree as py_trees' unicode drawing."""
    return py_trees.display.unicode_tree(root or build_needs_tree(), show_status=show_status)
