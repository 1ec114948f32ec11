"""The World port over a bus: a robot node's client of the world service (``hrt world``).

Every call is one request on ``world/sense`` or ``world/rule/<id>`` (Zenoh queryables in a live mission); the
mission constants are asked once, on ``world/constants``. When the service does not answer within
``timeout_s`` a rule comes back refused with the reason ``world service not answering`` and a sensing comes back
None, and :attr:`BusWorld.reachable` turns False until an answer comes again: the node then keeps its robot
holding (it does not drive on blind).
"""

from __future__ import annotations

import numpy as np

from hrt import keys
from hrt.bus import Bus
from hrt.messages import ConstantsRequest, MissionConstants, RuleReply, RuleRequest, SenseRequest, Sighting
from hrt.world import RuleResult

NOT_ANSWERING = "world service not answering"


class WorldUnreachable(RuntimeError):
    """The world service did not answer the first request (its constants)."""


class BusWorld:
    def __init__(self, bus: Bus, robot_id: str, timeout_s: float = 1.0, constants: MissionConstants | None = None
                 ) -> None:
        """Asks the mission constants once (unless given): :class:`WorldUnreachable` when no world answers. A
        caller that waits for a world that comes later asks again until its own deadline (``hrt robot``): with
        no world on the bus a query comes back at once, so tries are no measure of time."""
        self.bus = bus
        self.robot_id = robot_id
        self.timeout_s = float(timeout_s)
        self.reachable = True
        self.unanswered = 0  # requests that got no answer
        if constants is None:
            constants = bus.request(keys.WORLD_CONSTANTS, ConstantsRequest(robot_id), self.timeout_s)
            if not isinstance(constants, MissionConstants):
                raise WorldUnreachable(f"the world service did not answer on {keys.WORLD_CONSTANTS}")
        self.constants = constants

    def _ask(self, key: str, request, kind: type, deliver_urgent: bool = False):
        reply = self.bus.request(key, request, self.timeout_s, deliver_urgent=deliver_urgent)
        if isinstance(reply, kind):
            self.reachable = True
            return reply
        self.reachable = False
        self.unanswered += 1
        return None

    def sense(self, robot_id: str, xy: np.ndarray, range_m: float) -> Sighting | None:
        """What the robot at ``xy`` senses. A node asks it before its tick (:meth:`hrt.robot_node.RobotNode.decide`),
        where an operator's command may be taken: the bus delivers urgent subscriptions (commands) while this
        waits, so that a ``pause`` is obeyed and acknowledged now, not after a reply slowed by a busy world."""
        return self._ask(keys.WORLD_SENSE, SenseRequest(robot_id, float(xy[0]), float(xy[1]), float(range_m)), Sighting,
                         deliver_urgent=True)

    def _rule(self, robot_id: str, rule: str, xy: np.ndarray, **fields) -> RuleResult:
        reply = self._ask(keys.world_rule(robot_id), RuleRequest(robot_id=robot_id, rule=rule, x_m=float(xy[0]),
                                                       y_m=float(xy[1]), **fields), RuleReply)
        if reply is None:
            return RuleResult(False, NOT_ANSWERING)
        return RuleResult(reply.ok, reply.reason, reply.count)

    def pick_up(self, robot_id: str, xy: np.ndarray, victim: int, load: int, capacity: int) -> RuleResult:
        return self._rule(robot_id, "pick_up", xy, victims=(int(victim),), load=int(load), capacity=int(capacity))

    def supply(self, robot_id: str, xy: np.ndarray, victim: int, resources_left: int) -> RuleResult:
        return self._rule(robot_id, "supply", xy, victims=(int(victim),), resources_left=int(resources_left))

    def drop_off(self, robot_id: str, xy: np.ndarray, victims: list[int]) -> RuleResult:
        return self._rule(robot_id, "drop_off", xy, victims=tuple(int(v) for v in victims))

    def restock(self, robot_id: str, xy: np.ndarray) -> RuleResult:
        return self._rule(robot_id, "restock", xy)

    def may_recharge(self, robot_id: str, xy: np.ndarray) -> RuleResult:
        return self._rule(robot_id, "recharge", xy)

    def hand_over(self, robot_id: str, xy: np.ndarray, human_id: str, units: int) -> RuleResult:
        """Hand ``units`` of resource to a person within reach (a mission with people)."""
        return self._rule(robot_id, "hand_over", xy, human_id=human_id, units=int(units))
