"""Utility (U), Plan (Pl), Negotiation (Ne) and Agreement & Execution (A&E): taking a victim as a team.

* ``Utility`` scores the victims the robot could serve: expected utility is one victim per expected time
  (travel to it, plus its share of the way home); only victims it has the energy to serve are considered
  (Perception computed them). Fails when there is none, so the capability branch can search instead.
* ``Plan`` publishes a bid for its best few on the team's market (once; a pending bid is not repeated). A
  carrier starting a round that knows the map (an observer teammate shares it) plans the whole round with
  each: the load it would collect there, each victim the nearest to the one before. Winning the first victim
  reserves the rest of that plan for it (``hrt.negotiation``), and with a load it keeps to its plan while any
  of it is left, so it is not sent on into a cluster that teammates are emptying.
* ``Negotiation`` waits for the award: success when it won a victim, failure when it lost them all.
* ``AgreementExecution`` travels to the awarded victim and asks the world to pick it up (or supply it).
  Preempted, it stops the body; it gives the award back only if the task failed or the robot gave it up
  for a more basic need (Recharge does that).
"""

from __future__ import annotations

import py_trees

from hrt.behaviours.base import BrainBehaviour

Status = py_trees.common.Status

BID_SIZE = 3  # victims per bid: enough that most bidders win one when several want the same


class Utility(BrainBehaviour):
    def __init__(self, name: str = "Utility") -> None:
        super().__init__(name)

    def update(self) -> Status:
        b = self.beliefs
        if b.award is not None or b.bid_pending or len(b.candidates) > 0:
            return Status.SUCCESS
        return Status.FAILURE


class Plan(BrainBehaviour):
    def __init__(self, name: str = "Plan") -> None:
        super().__init__(name)

    def update(self) -> Status:
        b = self.beliefs
        if b.award is None and not b.bid_pending:
            self.brain.bid(b.candidates[:BID_SIZE], b.candidate_cost_s[:BID_SIZE])
        return Status.SUCCESS


class Negotiation(BrainBehaviour):
    def __init__(self, name: str = "Negotiation") -> None:
        super().__init__(name)

    def update(self) -> Status:
        b = self.beliefs
        if b.award is not None:
            return Status.SUCCESS
        return Status.RUNNING if b.bid_pending else Status.FAILURE


class AgreementExecution(BrainBehaviour):
    def __init__(self, name: str = "Agreement & Execution") -> None:
        super().__init__(name)
        self.handled = False

    def initialise(self) -> None:
        self.handled = False
        victim = self.beliefs.award
        if victim is not None:
            self.brain.goto(self.brain.victim_xy(victim), self)

    def update(self) -> Status:
        brain, b = self.brain, self.beliefs
        if brain.handling():
            return Status.RUNNING
        if self.handled:
            return Status.SUCCESS
        victim = b.award
        if victim is None:
            return Status.FAILURE
        if not brain.believes_waiting(victim):
            brain.release_award()
            return Status.FAILURE
        target = brain.victim_xy(victim)
        if brain.arrived(target, tolerance_m=brain.constants.reach_m * 0.999):
            if brain.serve(victim):
                self.handled = True
                return Status.RUNNING
            brain.release_award()
            return Status.FAILURE
        brain.goto_if_stalled(target, self)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.brain.cancel(self)
