"""The World port: what a robot may ask of the world, and nothing more.

A brain never reads the world's ground truth. It is told the mission constants once
(:class:`hrt.messages.MissionConstants`: places, reach, handling times, how many victim ids there are), learns
victims only from what its sensors see (:meth:`WorldPort.sense`) and what teammates report, and changes the
world only by asking for a rule where its body is (pick up, supply, drop off, restock, recharge), each
answered with the rule's result.

Two implementations:

* :class:`InProcessWorld` here, over the :class:`hrt.world.World` of a lockstep trial;
* :class:`hrt.world_client.BusWorld`, a client of the world service over any Bus (Zenoh in a live mission).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from hrt.messages import MissionConstants, RuleRequest, Sighting
from hrt.world import RuleResult, World, WorldSpec


@runtime_checkable
class WorldPort(Protocol):
    constants: MissionConstants

    def sense(self, robot_id: str, xy: np.ndarray, range_m: float) -> Sighting | None:
        """What the robot's sensors see from ``xy`` (None when the world cannot be reached)."""
        ...

    def pick_up(self, robot_id: str, xy: np.ndarray, victim: int, load: int, capacity: int) -> RuleResult: ...

    def supply(self, robot_id: str, xy: np.ndarray, victim: int, resources_left: int) -> RuleResult: ...

    def drop_off(self, robot_id: str, xy: np.ndarray, victims: list[int]) -> RuleResult: ...

    def restock(self, robot_id: str, xy: np.ndarray) -> RuleResult: ...

    def may_recharge(self, robot_id: str, xy: np.ndarray) -> RuleResult: ...


def rule_key_refusal(key: str, request: RuleRequest) -> str:
    """Why a rule request on ``key`` is not its robot's ("" when it is): a robot asks on ``world/rule/<its id>``,
    the key the router lets only that robot's login ask on (comms.zenoh_auth)."""
    asked_for = key.rsplit("/", 1)[-1]
    if asked_for != request.robot_id:
        return f"a rule for {request.robot_id!r} asked on the key of {asked_for!r} (world/rule/<its own id>)"
    return ""


def apply_rule(world: WorldPort, r: RuleRequest) -> RuleResult:
    """A robot's request on ``world/rule/<id>`` applied to ``world``: the one reading of a rule request, for every
    server of that key (the world service, the lockstep bus). Pick up and supply name one victim id of the
    mission; a drop-off ignores ids the mission does not have; a hand-over needs a world with people (one with a
    ``hand_over(robot_id, xy, human_id, units)`` method)."""
    xy = np.array([r.x_m, r.y_m])
    n = world.constants.victim_count
    if r.rule in ("pick_up", "supply") and (len(r.victims) != 1 or not 0 <= r.victims[0] < n):
        return RuleResult(False, f"{r.rule} needs one victim id in 0..{n - 1}")
    if r.rule == "pick_up":
        return world.pick_up(r.robot_id, xy, r.victims[0], r.load, r.capacity)
    if r.rule == "supply":
        return world.supply(r.robot_id, xy, r.victims[0], r.resources_left)
    if r.rule == "drop_off":
        return world.drop_off(r.robot_id, xy, [v for v in r.victims if 0 <= v < n])
    if r.rule == "restock":
        return world.restock(r.robot_id, xy)
    if r.rule == "recharge":
        return world.may_recharge(r.robot_id, xy)
    hand_over = getattr(world, "hand_over", None)
    if hand_over is None:
        return RuleResult(False, "no person in this mission")
    return hand_over(r.robot_id, xy, r.human_id, r.units)


def constants_of(spec: WorldSpec, victim_count: int) -> MissionConstants:
    return MissionConstants(
        area=spec.area,
        rescue_area=spec.rescue_area,
        shelter=spec.shelter,
        charger=spec.charger,
        reach_m=spec.reach_m,
        pick_up_time_s=spec.pick_up_time_s,
        drop_off_time_s=spec.drop_off_time_s,
        supply_time_s=spec.supply_time_s,
        recharge_time_s=spec.recharge_time_s,
        victim_count=victim_count,
    )


def sighting_of(world: World, waiting: np.ndarray, gone: np.ndarray) -> Sighting:
    """A :class:`Sighting` message from the ids :meth:`hrt.world.World.sense` returned."""
    needing = world.needs_supply[waiting] & ~world.supplied[waiting]
    return Sighting(
        waiting_ids=tuple(waiting.tolist()),
        waiting_xy_m=tuple(map(tuple, world.victims_xy[waiting].tolist())),
        needs_supply=tuple(needing.tolist()),
        gone_ids=tuple(gone.tolist()),
    )


class InProcessWorld:
    """The World port over the trial's own :class:`hrt.world.World` (the lockstep runner's)."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.constants = constants_of(world.spec, len(world.status))

    def sense(self, robot_id: str, xy: np.ndarray, range_m: float) -> Sighting:
        [(waiting, gone)] = self.world.sense(np.asarray(xy, dtype=float).reshape(1, 2), np.array([range_m]))
        return sighting_of(self.world, waiting, gone)

    def pick_up(self, robot_id: str, xy: np.ndarray, victim: int, load: int, capacity: int) -> RuleResult:
        return self.world.pick_up(xy, victim, load, capacity)

    def supply(self, robot_id: str, xy: np.ndarray, victim: int, resources_left: int) -> RuleResult:
        return self.world.supply(xy, victim, resources_left)

    def drop_off(self, robot_id: str, xy: np.ndarray, victims: list[int]) -> RuleResult:
        return self.world.drop_off(xy, victims)

    def restock(self, robot_id: str, xy: np.ndarray) -> RuleResult:
        return self.world.restock(xy)

    def may_recharge(self, robot_id: str, xy: np.ndarray) -> RuleResult:
        return self.world.may_recharge(xy)
