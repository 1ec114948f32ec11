"""A small fake mission for the console's tests: robots that publish their state and obey commands over real Zenoh.

It is not the live mission (``hrt mission``): one thread, one ZenohBus, a few point robots that drive in circles.
What it shares with the real robots is the part the console sees: RobotState on ``robot/<id>/state``, TreeSnapshot
on ``robot/<id>/tree`` when the running branch changes, and the acks of :class:`hrt.operator.OperatorOrders`
(accepted / rejected with the reason / done) on ``robot/<id>/ack``; it also answers ``world/constants``.
Robots listed in ``silent`` never answer commands (for the console's timeout line).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from comms.zenoh_bus import ZenohBus
from comms.zenoh_config import build_config
from hrt import keys
from hrt.clock import WallClock
from hrt.envelope import EnvelopeCodec
from hrt.messages import MESSAGE_TYPES, Command, ConstantsRequest, MissionConstants, RobotState, TreeSnapshot
from hrt.operator import ESTOP, GOTO, NONE, PAUSED, RETURN, OperatorOrders, targets
from hrt.world import Place, Rect

STEP_S = 0.02
STATE_EVERY_S = 0.05
SPEED_M_S = 20.0

CONSTANTS = MissionConstants(
    area=Rect(0.0, 100.0, 0.0, 80.0), rescue_area=Rect(20.0, 100.0, 0.0, 80.0),
    shelter=Place(5.0, 5.0, 3.0), charger=Place(5.0, 70.0, 3.0), reach_m=1.0, pick_up_time_s=1.0,
    drop_off_time_s=1.0, supply_time_s=1.0, recharge_time_s=5.0, victim_count=10,
)


@dataclass
class FakeRobot:
    robot_id: str
    kind: str
    x_m: float
    y_m: float
    orders: OperatorOrders = field(init=False)
    angle: float = 0.0
    tip: str = ""

    def __post_init__(self) -> None:
        self.orders = OperatorOrders(self.robot_id)


class FakeMission:
    """``robots``: id -> kind. ``config_settings``: extra Zenoh settings (key -> JSON value), e.g. credentials."""

    def __init__(
        self,
        robots: Mapping[str, str],
        listen: str | None = None,
        connect: str | None = None,
        mission: str = "default",
        silent: Iterable[str] = (),
        config_settings: Mapping[str, Any] | None = None,
        constants: MissionConstants = CONSTANTS,
    ) -> None:
        import json

        if listen:
            config = build_config(mode="router", listen=[listen])
        else:
            config = build_config(mode="client", connect=[connect])
        for key, value in (config_settings or {}).items():
            config.insert_json5(key, json.dumps(value))
        self.clock = WallClock(speed=1.0)
        self.bus = ZenohBus.open(config, mission, EnvelopeCodec(MESSAGE_TYPES), sender="fake-mission", clock=self.clock)
        self.constants = constants
        self.silent = set(silent)
        self.commands_received = 0
        self.robots = [
            FakeRobot(robot_id, kind, 30.0 + 5.0 * (i % 10), 20.0 + 5.0 * (i // 10))
            for i, (robot_id, kind) in enumerate(sorted(robots.items()))
        ]
        self.bus.subscribe(keys.ALL_COMMANDS, self._on_command)
        self.bus.serve(keys.WORLD_CONSTANTS, self._on_constants)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="fake-mission", daemon=True)
        self._lock = threading.Lock()

    def __enter__(self) -> "FakeMission":
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        self.bus.close()

    def _on_constants(self, _key: str, request: Any) -> MissionConstants | None:
        return self.constants if isinstance(request, ConstantsRequest) else None

    def _on_command(self, _key: str, command: Any) -> None:
        if not isinstance(command, Command):
            return
        self.commands_received += 1
        now_s = self.clock.now_s()
        for robot in self.robots:
            if robot.robot_id in self.silent or not targets(command, robot.robot_id, robot.kind):
                continue
            robot.orders.take(command, self.constants, now_s)

    def _loop(self) -> None:
        next_state_s = 0.0
        while not self._stop.is_set():
            self.bus.pump(timeout_s=STEP_S)
            now_s = self.clock.now_s()
            for robot in self.robots:
                self._step(robot, now_s)
            if now_s >= next_state_s:
                next_state_s = now_s + STATE_EVERY_S
                for robot in self.robots:
                    self.bus.publish(keys.robot_state(robot.robot_id), self._state(robot, now_s))

    def _step(self, robot: FakeRobot, now_s: float) -> None:
        orders = robot.orders
        mode = orders.mode
        if mode == GOTO or mode == RETURN:
            goal = orders.goal_xy if mode == GOTO else (
                (self.constants.shelter.x_m, self.constants.shelter.y_m) if orders.place == "shelter"
                else (self.constants.charger.x_m, self.constants.charger.y_m))
            dx, dy = goal[0] - robot.x_m, goal[1] - robot.y_m
            distance = math.hypot(dx, dy)
            step = SPEED_M_S * STEP_S
            if distance <= step:
                robot.x_m, robot.y_m = goal
                if not orders.arrived:
                    orders.arrived = True
                    orders.finish(now_s)
            else:
                robot.x_m += dx / distance * step
                robot.y_m += dy / distance * step
        elif mode == PAUSED:
            orders.finish(now_s)  # it stands still at once
        elif mode == NONE:
            robot.angle += 0.5 * STEP_S  # circles around where it started
            robot.x_m += math.cos(robot.angle) * 0.2
            robot.y_m += math.sin(robot.angle) * 0.2
        for ack in orders.drain():
            self.bus.publish(keys.robot_ack(robot.robot_id), ack)
        tip = {NONE: "Explore", PAUSED: "Hold", GOTO: "GoTo", RETURN: "Return", ESTOP: "EStop"}[mode]
        if tip != robot.tip:
            robot.tip = tip
            path = ("Needs", "Operator", tip) if mode != NONE else ("Needs", "Capability", tip)
            drawing = "\n".join(f"{'    ' * i}{'{-}' if i < 2 else '-->'} {name} [*]" for i, name in enumerate(path))
            self.bus.publish(keys.robot_tree(robot.robot_id),
                             TreeSnapshot(robot_id=robot.robot_id, stamp_s=now_s, tip=tip, active_path=path, drawing=drawing))

    def _state(self, robot: FakeRobot, now_s: float) -> RobotState:
        mode = robot.orders.mode
        body = {ESTOP: "stopped", PAUSED: "holding"}.get(mode, "holding" if robot.orders.arrived else "moving")
        return RobotState(
            robot_id=robot.robot_id, kind=robot.kind, team="t1", stamp_s=now_s, x_m=robot.x_m, y_m=robot.y_m, z_m=0.0,
            vx_m_s=0.0, vy_m_s=0.0, energy_fraction=0.8, body_mode=body, operator_mode=mode,
            need="operator" if mode else "capability", task="explore" if not mode else mode, load=0, award=None, rounds=0,
        )
