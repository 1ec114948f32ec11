"""The console's engine: it runs parsed commands against a mission over a bus, without any terminal.

An :class:`OperatorSession` subscribes to what the operator watches (robot states, trees and acks, the log, the
score, victim reports, the team assignment, which it also asks the world for so that it knows every robot of the
mission before their states arrive) into a :class:`~human_interface.snapshot.MissionSnapshot`, sends orders on
``robot/<target>/cmd`` with the operator's name and a fresh command id, and writes every line the operator
should read through ``emit``: each ack as it comes (accepted / rejected with the reason / done, per robot), one
line per command whose targeted robots stay silent past ``ack_timeout_s``, and the answers to views. In a mission
with people it also watches ``human/*/state``, ``human/*/request``, ``human/*/reply`` and ``team/arbiter``,
sends ``request`` lines as :class:`~hrt.messages.HumanRequest` on ``human/<id>/request`` and writes each reply to
a request it sent as it comes (accepted, refused with the reason, assigned to robots, served, failed).

Nothing blocks but :meth:`OperatorSession.poll` (at most its ``timeout_s``): ``wait`` and ``expect ... within``
start a timer that later polls finish, so a terminal front end keeps drawing while one runs and a script front
end polls until :meth:`OperatorSession.busy` is False. Time is the given Clock (real seconds by default).

No mission reachable: the session may start without a bus (``bus=None``) and with ``connect`` to retry; while
there is no bus, or ``link_up(bus)`` says the router is gone, an order prints one line and nothing is sent.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hrt import keys
from hrt.bus import Bus
from hrt.clock import Clock, WallClock
from hrt.messages import (
    VERBS, Ack, ArbiterRecord, ConstantsRequest, HumanRequest, HumanState, MissionConstants, MissionEnd,
    MissionEvent, RequestStatus, RobotState, Score, TeamAssignment, TreeSnapshot, VictimReport,
)
from human_interface import view
from human_interface.acks import DEFAULT_ACK_TIMEOUT_S, AckTracker
from human_interface.commands import (
    Ask, Expect, Order, ParseError, Quit, Roster, ShowHelp, ShowLog, ShowMap, ShowStatus, ShowTree, ShowWhy, Wait,
    help_text, mode_matches, parse,
)
from human_interface.snapshot import MissionSnapshot

CONSTANTS_TIMEOUT_S = 0.5
PEOPLE_WAIT_S = 1.0  # a request line waits this long for the first person's state (the world sends them at 2 Hz)
STATE_WAIT_S = 1.0  # an expect or status line waits this long for its robot's first state (sent at 2 Hz)
TEAM_WAIT_S = 30.0  # a script's line about robots waits this long for the mission's team (a world started later)
MAX_LINE_CHARS = 500  # a longer line is refused whole (no command needs more; a paste gone wrong does)
RECONNECT_EVERY_S = 2.0
LINK_CHECK_S = 1.0

# what the console watches: key -> the type it carries
WATCHED: dict[str, type] = {
    keys.ALL_STATES: RobotState, keys.ALL_TREES: TreeSnapshot, keys.ALL_ACKS: Ack, keys.LOG: MissionEvent,
    keys.WORLD_SCORE: Score, keys.ALL_VICTIM_REPORTS: VictimReport,
    keys.ALL_HUMAN_STATES: HumanState, keys.ALL_HUMAN_REQUESTS: HumanRequest, keys.ALL_HUMAN_REPLIES: RequestStatus,
    keys.ARBITER: ArbiterRecord, keys.ASSIGNMENT: TeamAssignment, keys.WORLD_END: MissionEnd,
}
SENDS = (*VERBS, "request")  # lines that put something on the bus


def _pattern(key: str) -> str:
    parts = key.split("/")
    if parts[0] in ("robot", "human") and len(parts) == 3:
        return f"{parts[0]}/*/{parts[2]}"
    if parts[0] == "team" and len(parts) == 4:
        return keys.ALL_VICTIM_REPORTS
    return key


# what a line did (OperatorSession.execute)
DONE, BAD, QUIT, STARTED = "done", "bad", "quit", "started"


@dataclass
class _Timer:
    """A running ``wait`` or ``expect ... within``."""

    command: Wait | Expect
    deadline_s: float


class OperatorSession:
    def __init__(
        self,
        bus: Bus | None,
        operator: str,
        emit: Callable[[str], None],
        constants: MissionConstants | None = None,
        clock: Clock | None = None,
        ack_timeout_s: float = DEFAULT_ACK_TIMEOUT_S,
        link_up: Callable[[Bus], bool] | None = None,
        connect: Callable[[], Bus] | None = None,
        where: str = "the mission",
        zones: tuple[str, ...] | None = None,
        quit_ends_mission: bool = False,
        team_wait_s: float = 0.0,
    ) -> None:
        """``team_wait_s``: how long (real seconds) a line about robots waits for the mission's team when no robot
        is known yet, the router reachable (a script's; a terminal's line is answered at once)."""
        if not operator:
            raise ValueError("an operator session needs the operator's name")
        self.operator = operator
        self.emit = emit
        self.snapshot = MissionSnapshot(constants=constants)
        self.clock = clock or WallClock(speed=1.0)
        self.tracker = AckTracker(ack_timeout_s)
        self.where = where
        self.zones = zones  # the scenario's zones (None: not told; the world checks them)
        self.quit_ends_mission = quit_ends_mission  # hrt mission's console: leaving it ends the mission
        self.team_wait_s = team_wait_s
        self.asked: set[str] = set()  # ids of the requests this console sent
        self.failed: list[str] = []  # expectations that failed
        self.bad_lines = 0
        self.sent = 0
        self._link_up = link_up or (lambda _bus: True)
        self._owned: list[Bus] = []  # buses this session opened through ``connect``
        self._connect = connect
        self._next_connect_s = 0.0
        self._next_team_ask_s = 0.0
        self._next_link_check_s = 0.0
        self._link_was_up = True
        self._tag = uuid.uuid4().hex[:6]  # command ids unique across consoles
        self._timer: _Timer | None = None
        self._told_end: MissionEnd | None = None  # the mission's end, once said
        self._subscriptions: list[Any] = []
        self.bus: Bus | None = None
        if bus is not None:
            self._attach(bus)

    # -- the bus ---------------------------------------------------------------------------------------------

    def _attach(self, bus: Bus) -> None:
        self.bus = bus
        take = self._take
        for key in WATCHED:
            self._subscriptions.append(bus.subscribe(key, take))

    def _take(self, key: str, message: object) -> None:
        kind = WATCHED.get(_pattern(key))
        if kind is None or not isinstance(message, kind):
            return  # a valid message of another type on a watched key: not what this key carries
        self.snapshot.take(message)
        if isinstance(message, Ack):
            self.emit(self.tracker.on_ack(message))
        elif isinstance(message, MissionEnd):
            if message != self._told_end:  # the world says it more than once (for nodes that join late): one line
                self._told_end = message
                self.emit(f"the mission has ended at {message.stamp_s:.1f} s: {message.reason} "
                          f"({message.score.rescued} rescued); what the table shows is its last word")
        elif isinstance(message, MissionEvent) and message.event == "robot_left":
            self.emit(f"{message.robot_id} is gone from the mission (its node left): the table marks it")
        elif isinstance(message, RequestStatus) and message.request_id in self.asked:
            robots = f" ({', '.join(message.robots)})" if message.robots else ""
            reason = f": {message.reason}" if message.reason else ""
            self.emit(f"{message.request_id} for {message.human_id}: {message.status}{robots}{reason}")

    def reachable(self) -> bool:
        if self.bus is None and self._connect is not None and self.clock.now_s() >= self._next_connect_s:
            self._next_connect_s = self.clock.now_s() + RECONNECT_EVERY_S
            try:
                bus = self._connect()
                self._owned.append(bus)
                self._attach(bus)
                self.emit(f"connected to {self.where}")
            except Exception:  # noqa: BLE001 - any failure to connect means: still unreachable
                pass
        return self.bus is not None and self._link_up(self.bus)

    def roster(self) -> Roster:
        return Roster(self.snapshot.kinds(), self.snapshot.specialties(), self.zones)

    def _ask_team(self) -> None:
        """The mission's robots from the world (``team/assignment``), until it has answered once (later changes
        arrive on the key): a console that has just connected then knows every robot, not only those whose first
        state it has heard. Asked at most every RECONNECT_EVERY_S while no world answers."""
        if self.snapshot.assignment is not None or self.bus is None or self.clock.now_s() < self._next_team_ask_s:
            return
        self._next_team_ask_s = self.clock.now_s() + RECONNECT_EVERY_S
        reply = self.bus.request(keys.ASSIGNMENT, ConstantsRequest(robot_id=self.operator), CONSTANTS_TIMEOUT_S)
        if isinstance(reply, TeamAssignment) and self.snapshot.assignment is None:
            self.snapshot.take(reply)

    def _await_team(self) -> None:
        """A script started before its mission's world: a line about robots waits up to ``team_wait_s`` for the
        team (asked of the world every RECONNECT_EVERY_S), saying so once, instead of refusing every robot it names
        as unknown. Not while no router is reachable: that line is refused at once, as on a terminal."""
        if not self.reachable():
            return
        self.emit(f"waiting up to {self.team_wait_s:g} s for the mission's robots (no world has answered yet)")
        step_s = 0.1
        for _ in range(round(self.team_wait_s / step_s)):  # counted, as _pump_until does: any clock ends it
            if self.snapshot.kinds() or self.bus is None:
                return
            self._ask_team()
            self.poll(timeout_s=step_s)

    def _await_people(self) -> None:
        """People are known only from their states (``human/<id>/state``): a request line when none has been heard
        yet waits up to PEOPLE_WAIT_S real seconds for one, so that a script may start with a request."""
        self._pump_until(lambda: bool(self.snapshot.people), PEOPLE_WAIT_S)

    def _pump_until(self, heard: Callable[[], bool], wait_s: float) -> None:
        """Pump the bus until ``heard()`` or ``wait_s`` real seconds have passed (at once without a bus)."""
        step_s = 0.05
        for _ in range(round(wait_s / step_s)):
            if heard() or self.bus is None:
                return
            self.bus.pump(timeout_s=step_s)

    def _await_state(self, robot_id: str) -> None:
        """An expect or status line about a robot of the mission not heard yet waits up to STATE_WAIT_S real
        seconds for its first state, so that a script may start with one (as with a request and the people)."""
        self._pump_until(lambda: robot_id in self.snapshot.states or robot_id not in self.snapshot.kinds(),
                         STATE_WAIT_S)

    def _constants(self) -> MissionConstants | None:
        if self.snapshot.constants is None and self.bus is not None:
            reply = self.bus.request(keys.WORLD_CONSTANTS, ConstantsRequest(robot_id=self.operator), CONSTANTS_TIMEOUT_S)
            if isinstance(reply, MissionConstants):
                self.snapshot.constants = reply
        return self.snapshot.constants

    # -- the loop ----------------------------------------------------------------------------------------------

    def poll(self, timeout_s: float = 0.0) -> None:
        """Take in what arrived (waiting up to ``timeout_s`` for it), report silent robots, advance a timer."""
        if self.bus is not None:
            self.bus.pump(timeout_s=timeout_s)
            self._watch_link()
        else:
            if timeout_s > 0:
                self.clock.sleep_until(self.clock.now_s() + timeout_s)
            self.reachable()  # a console started before its mission connects once the mission is there
        now_s = self.clock.now_s()
        for line in self.tracker.overdue(now_s):
            self.emit(line)
        timer = self._timer
        if timer is None:
            return
        if isinstance(timer.command, Expect) and self._expect_met(timer.command):
            self._timer = None
            self.emit(f"ok: {timer.command.text()}")
        elif now_s >= timer.deadline_s:
            self._timer = None
            if isinstance(timer.command, Expect):
                self._fail(timer.command)

    def _watch_link(self) -> None:
        """One line when the mission's router goes away, and one when it is back."""
        now_s = self.clock.now_s()
        if now_s < self._next_link_check_s:
            return
        self._next_link_check_s = now_s + LINK_CHECK_S
        up = self._link_up(self.bus)
        if up != self._link_was_up:
            self._link_was_up = up
            self.emit(f"connected to {self.where} again" if up else
                      f"lost {self.where}: the table shows what was last heard; orders are not sent")

    def busy(self) -> bool:
        """A ``wait`` or ``expect ... within`` is running."""
        return self._timer is not None

    def outstanding(self) -> bool:
        """Some robot still owes an answer to a command sent (before its deadline)."""
        return self.tracker.outstanding()

    # -- one line --------------------------------------------------------------------------------------------

    def execute(self, line: str) -> str:
        """Run one line: DONE, BAD (its one-line error was emitted; nothing else changed), QUIT or STARTED (a timer)."""
        if len(line) > MAX_LINE_CHARS:
            self.bad_lines += 1
            self.emit(f"a line of {len(line)} characters (at most {MAX_LINE_CHARS}): nothing done")
            return BAD
        first = line.split(maxsplit=1)[0].lower() if line.split() else ""
        if first in SENDS and not self.reachable():
            self.bad_lines += 1
            self.emit(f"no mission reachable at {self.where}: nothing sent")
            return BAD
        if first:
            self._ask_team()
        if first in (*VERBS, "expect", "status", "tree") and not self.snapshot.kinds() and self.team_wait_s > 0:
            self._await_team()
        if first == "request":
            self._await_people()
        if first in ("expect", "status"):
            self._await_state(line.split()[1] if len(line.split()) > 1 else "")
        constants = self._constants() if first in ("goto", "request") else self.snapshot.constants
        parsed = parse(line, self.roster(), constants)
        if parsed is None:
            return DONE
        if isinstance(parsed, ParseError):
            self.bad_lines += 1
            self.emit(parsed.message)
            return BAD
        if isinstance(parsed, Order):
            self.send(parsed)
        elif isinstance(parsed, Ask):
            self.ask(parsed)
        elif isinstance(parsed, ShowWhy):
            for text in view.why_lines(self.snapshot, parsed.robot):
                self.emit(text)
        elif isinstance(parsed, ShowTree):
            self.emit(view.tree_view(self.snapshot, parsed.robot))
        elif isinstance(parsed, ShowStatus):
            for text in view.status_lines(self.snapshot, parsed.robot):
                self.emit(text)
        elif isinstance(parsed, ShowMap):
            self.emit(view.area_map(self.snapshot))
        elif isinstance(parsed, ShowLog):
            for text in view.log_lines(self.snapshot, parsed.lines):
                self.emit(text)
        elif isinstance(parsed, ShowHelp):
            for text in help_text(parsed.topic, self.quit_ends_mission):
                self.emit(text)
        elif isinstance(parsed, Wait):
            self._timer = _Timer(parsed, self.clock.now_s() + parsed.seconds)
            return STARTED
        elif isinstance(parsed, Expect):
            if self._expect_met(parsed):
                self.emit(f"ok: {parsed.text()}")
            elif parsed.within_s > 0:
                self._timer = _Timer(parsed, self.clock.now_s() + parsed.within_s)
                return STARTED
            else:
                self._fail(parsed)
        elif isinstance(parsed, Quit):
            return QUIT
        return DONE

    def send(self, order: Order) -> str:
        """Publish ``order`` (the console must be connected) and expect an answer from every robot it targets."""
        assert self.bus is not None
        self.sent += 1
        command_id = f"{self.operator}-{self._tag}-{self.sent}"
        robots = self.roster().members(order.target)
        self.tracker.expect(command_id, order.text(), robots, self.clock.now_s())
        self.bus.publish(keys.robot_cmd(order.target), order.message(command_id, self.operator))
        self.emit(f"sent {order.text()} ({command_id}) to {', '.join(robots)}")
        return command_id

    def ask(self, ask: Ask) -> str:
        """Publish a request on the person's key (the console must be connected); its replies are shown as they come."""
        assert self.bus is not None
        self.sent += 1
        request_id = f"{self.operator}-{self._tag}-{self.sent}"
        self.asked.add(request_id)
        self.bus.publish(keys.human_request(ask.human), ask.message(request_id))
        self.emit(f"sent {ask.text()} ({request_id})")
        return request_id

    def _expect_met(self, expect: Expect) -> bool:
        state = self.snapshot.states.get(expect.robot)
        return state is not None and mode_matches(expect.mode, state.operator_mode, state.body_mode)

    def _fail(self, expect: Expect) -> None:
        state = self.snapshot.states.get(expect.robot)
        now = "no state" if state is None else f"operator {state.operator_mode or 'free'}, body {state.body_mode}"
        line = f"expectation failed: {expect.text()} ({expect.robot} is {now})"
        self.failed.append(line)
        self.emit(line)

    def close(self) -> None:
        for subscription in self._subscriptions:
            subscription.close()
        self._subscriptions.clear()
        for bus in self._owned:
            bus.close()  # type: ignore[attr-defined]
        self._owned.clear()
