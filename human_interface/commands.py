"""The console's command language: one line in, a typed command or a one-line error out, and completion.

Pure functions over what the console knows (:class:`Roster`: the robots seen so far and their kinds; the
:class:`~hrt.messages.MissionConstants` when the world answered): nothing here touches a bus or a terminal.

Orders (sent on ``robot/<target>/cmd``; what each does is :mod:`hrt.operator`'s table)::

    pause TARGET | resume TARGET | abort TARGET | estop TARGET | release TARGET
    goto TARGET X Y                  (metres, local ENU; checked against the mission area when it is known)
    return TARGET [shelter|charger]  (default shelter)

``TARGET`` is a robot id, a kind (carrier, supplier, observer, human) that a known robot has, or ``all``.

People (a mission with responders; sent on ``human/<id>/request``, answered on ``human/<id>/reply``)::

    request HUMAN KIND [victim V] [zone Z] [units N] [duration S]
                                     (KIND: supplies [units N], carry [victim V], scout zone Z, escort [duration S])
    why ROBOT                        (the needs arbiter's latest record naming it, from ``team/arbiter``)

``HUMAN`` is a person the console has seen (``human/<id>/state``); a victim is checked against the mission's
victim ids and a zone against the scenario's zones when they are known (else the world's arbiter refuses what
does not exist, and the console shows its reply).

Views and script lines::

    tree ROBOT | status ROBOT | map | log [N] | help [COMMAND]
    wait S                           (S seconds, 0 < S <= 3600)
    expect ROBOT MODE [within S]     (MODE: an operator mode, ``free`` or a body mode; see EXPECT_MODES)
    quit

:func:`parse` returns one of the command classes below, None for a blank line or a comment (``#``), or a
:class:`ParseError` whose ``message`` is the one line the console prints. :func:`complete` gives the
candidates for the word under the cursor.
"""

from __future__ import annotations

import math
import re
import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field

from hrt.body import BodyMode
from hrt.capabilities import RobotKind
from hrt.messages import REQUEST_FIELD_KIND, REQUEST_KINDS, VERBS, Command, HumanRequest, MissionConstants
from hrt.mission_script import option_refusal

ALL = "all"
KINDS: tuple[str, ...] = tuple(k.value for k in RobotKind)
PLACES = ("shelter", "charger")
FREE = "free"  # no operator order under way (RobotState.operator_mode == "")
OPERATOR_MODES = ("paused", "goto", "return", "estop")
BODY_MODES: tuple[str, ...] = tuple(m.value for m in BodyMode)
EXPECT_MODES: tuple[str, ...] = (FREE, *OPERATOR_MODES, *BODY_MODES)
MAX_WAIT_S = 3600.0
DEFAULT_LOG_LINES = 10
MAX_LOG_LINES = 1000
MAX_UNITS = 1000
# option -> the kind of request it goes with: HumanRequest's optional fields (``duration`` for ``duration_s``),
# the table scenario files are checked against too
REQUEST_OPTIONS = {("duration" if name == "duration_s" else name): kind for name, kind in REQUEST_FIELD_KIND.items()}

# name -> (usage, what it does); the order is the order of `help`.
HELP: dict[str, tuple[str, str]] = {
    "pause": ("pause TARGET", "hold where it is (a UGV stops, a UAV hovers), keeping its task"),
    "resume": ("resume TARGET", "leave a pause, goto or return: back to the task it left"),
    "abort": ("abort TARGET", "drop its task (given back to the team)"),
    "goto": ("goto TARGET X Y", "go to (X, Y) metres in the mission area, then hold there"),
    "return": ("return TARGET [shelter|charger]", "go to its berth at the shelter (default) or the charger, then hold"),
    "estop": ("estop TARGET", "latched emergency stop: only release resumes (Ctrl-X: estop all)"),
    "release": ("release TARGET", "end an estop: back to its task"),
    "request": ("request HUMAN KIND [victim V] [zone Z] [units N] [duration S]",
                "ask the robots for help on a person's behalf: supplies, carry, scout or escort"),
    "why": ("why ROBOT", "the needs arbiter's latest decision about the robot, and why"),
    "tree": ("tree ROBOT", "the robot's live behaviour tree (its last snapshot)"),
    "status": ("status ROBOT", "everything the robot last reported, and its last ack"),
    "map": ("map", "a text map of the area: robots, people (@), known victims, shelter (S), charger (C)"),
    "log": ("log [N]", f"the last N mission events (default {DEFAULT_LOG_LINES})"),
    "help": ("help [COMMAND]", "this list, or one command's usage"),
    "wait": ("wait S", "wait S seconds, showing what arrives (for scripts)"),
    "expect": ("expect ROBOT MODE [within S]",
               f"fail the script unless ROBOT is in MODE (now, or within S seconds); MODE: {', '.join(EXPECT_MODES)}"),
    "quit": ("quit", "leave the console (the mission goes on)"),
}
COMMAND_NAMES: tuple[str, ...] = tuple(HELP)
TARGET_TAKERS = VERBS  # commands whose first argument is a TARGET


# -- what a line means ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Order:
    """An operator order for the robots named by ``target`` (an id, a kind or ``all``)."""

    verb: str
    target: str
    x_m: float | None = None
    y_m: float | None = None
    place: str = "shelter"

    def message(self, command_id: str, operator: str) -> Command:
        return Command(command_id=command_id, verb=self.verb, target=self.target, operator=operator,  # type: ignore[arg-type]
                       x_m=self.x_m, y_m=self.y_m, place=self.place)  # type: ignore[arg-type]

    def text(self) -> str:
        if self.verb == "goto":
            return f"goto {self.target} {self.x_m:g} {self.y_m:g}"
        if self.verb == "return":
            return f"return {self.target} {self.place}"
        return f"{self.verb} {self.target}"


@dataclass(frozen=True)
class Ask:
    """A request on a person's behalf (``request HUMAN KIND ...``)."""

    human: str
    kind: str
    victim: int | None = None
    zone: str = ""
    units: int = 1
    duration_s: float = 60.0

    def message(self, request_id: str, stamp_s: float = 0.0) -> HumanRequest:
        return HumanRequest(request_id=request_id, human_id=self.human, kind=self.kind, victim=self.victim,  # type: ignore[arg-type]
                            zone=self.zone, units=self.units, duration_s=self.duration_s, stamp_s=stamp_s)

    def text(self) -> str:
        extra = {"carry": f" victim {self.victim}" if self.victim is not None else "", "scout": f" zone {self.zone}",
                 "supplies": f" units {self.units}", "escort": f" duration {self.duration_s:g}"}[self.kind]
        return f"request {self.human} {self.kind}{extra}"


@dataclass(frozen=True)
class ShowWhy:
    robot: str


@dataclass(frozen=True)
class ShowTree:
    robot: str


@dataclass(frozen=True)
class ShowStatus:
    robot: str


@dataclass(frozen=True)
class ShowMap:
    pass


@dataclass(frozen=True)
class ShowLog:
    lines: int = DEFAULT_LOG_LINES


@dataclass(frozen=True)
class ShowHelp:
    topic: str = ""


@dataclass(frozen=True)
class Wait:
    seconds: float


@dataclass(frozen=True)
class Expect:
    robot: str
    mode: str
    within_s: float = 0.0

    def text(self) -> str:
        return f"expect {self.robot} {self.mode}" + (f" within {self.within_s:g}" if self.within_s else "")


@dataclass(frozen=True)
class Quit:
    pass


@dataclass(frozen=True)
class ParseError:
    """A line that means nothing: ``message`` names the problem in one line."""

    message: str


Parsed = Order | Ask | ShowWhy | ShowTree | ShowStatus | ShowMap | ShowLog | ShowHelp | Wait | Expect | Quit


@dataclass(frozen=True)
class Roster:
    """The robots the console knows of (from their states): id -> kind."""

    kinds: Mapping[str, str] = field(default_factory=dict)
    people: Mapping[str, str] = field(default_factory=dict)  # person id -> specialty, for every person seen
    zones: tuple[str, ...] | None = None  # the scenario's zones, when the console was told them

    @property
    def robot_ids(self) -> tuple[str, ...]:
        return tuple(sorted(self.kinds))

    @property
    def present_kinds(self) -> tuple[str, ...]:
        return tuple(sorted(set(self.kinds.values())))

    def members(self, target: str) -> tuple[str, ...]:
        """The known robots that ``target`` names."""
        if target == ALL:
            return self.robot_ids
        if target in self.kinds:
            return (target,)
        return tuple(r for r in self.robot_ids if self.kinds[r] == target)


# -- parsing ---------------------------------------------------------------------------------------------------


class _Bad(Exception):
    pass


def parse(line: str, roster: Roster, constants: MissionConstants | None = None) -> Parsed | ParseError | None:
    """What ``line`` asks for, given the robots known and the mission constants (None: not known yet)."""
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    try:
        words = shlex.split(text, comments=True)
    except ValueError as exc:
        return ParseError(f"cannot read the line: {exc}")
    if not words:
        return None
    name, args = words[0].lower(), words[1:]
    try:
        if name in VERBS:
            return _order(name, args, roster, constants)
        if name in ("tree", "status", "why"):
            _arity(name, args, 1, 1)
            robot = _robot(args[0], roster)
            return ShowTree(robot) if name == "tree" else ShowStatus(robot) if name == "status" else ShowWhy(robot)
        if name == "request":
            return _request(args, roster, constants)
        if name == "map":
            _arity(name, args, 0, 0)
            return ShowMap()
        if name == "log":
            _arity(name, args, 0, 1)
            return ShowLog(_count(args[0], "log: N") if args else DEFAULT_LOG_LINES)
        if name == "help":
            _arity(name, args, 0, 1)
            topic = args[0].lower() if args else ""
            if topic and topic not in HELP:
                raise _Bad(f"help: unknown command {args[0]!r} (commands: {', '.join(COMMAND_NAMES)})")
            return ShowHelp(topic)
        if name == "wait":
            _arity(name, args, 1, 1)
            return Wait(_seconds(args[0], "wait: S"))
        if name == "expect":
            return _expect(args, roster)
        if name == "quit":
            _arity(name, args, 0, 0)
            return Quit()
    except _Bad as exc:
        return ParseError(str(exc))
    return ParseError(f"unknown command {words[0]!r} (type help; commands: {', '.join(COMMAND_NAMES)})")


def _arity(name: str, args: list[str], low: int, high: int) -> None:
    if not low <= len(args) <= high:
        raise _Bad(f"{name}: expected `{HELP[name][0]}`, got {len(args)} argument{'s' if len(args) != 1 else ''}")


def _order(verb: str, args: list[str], roster: Roster, constants: MissionConstants | None) -> Order:
    if verb == "goto":
        _arity(verb, args, 3, 3)
    elif verb == "return":
        _arity(verb, args, 1, 2)
    else:
        _arity(verb, args, 1, 1)
    target = _target(args[0], roster)
    if verb == "goto":
        x_m, y_m = _number(args[1], "goto: X"), _number(args[2], "goto: Y")
        if constants is not None and not constants.area.contains(x_m, y_m):
            a = constants.area
            raise _Bad(f"goto: ({x_m:g}, {y_m:g}) is outside the mission area "
                       f"x {a.x_min_m:g}..{a.x_max_m:g}, y {a.y_min_m:g}..{a.y_max_m:g}")
        return Order(verb, target, x_m=x_m, y_m=y_m)
    if verb == "return":
        place = args[1].lower() if len(args) > 1 else "shelter"
        if place not in PLACES:
            raise _Bad(f"return: unknown place {args[1]!r} (shelter or charger)")
        return Order(verb, target, place=place)
    return Order(verb, target)


def _target(name: str, roster: Roster) -> str:
    if name == ALL or name in roster.kinds:
        if name == ALL and not roster.kinds:
            raise _Bad("no robot is known yet: nothing to command (is the mission running?)")
        return name
    if name in KINDS:
        if not roster.members(name):
            raise _Bad(f"no robot of kind {name!r} is known (kinds present: {', '.join(roster.present_kinds) or 'none'})")
        return name
    raise _Bad(_unknown(name, roster, "robot or kind"))


def _robot(name: str, roster: Roster) -> str:
    if name in roster.kinds:
        return name
    raise _Bad(_unknown(name, roster, "robot"))


def _unknown(name: str, roster: Roster, what: str) -> str:
    if not roster.kinds:
        return f"unknown {what} {name!r}: no robot is known yet (is the mission running?)"
    known = ", ".join(roster.robot_ids)
    extra = f"; kinds: {', '.join(roster.present_kinds)}; or all" if what != "robot" else ""
    return f"unknown {what} {name!r} (robots: {known}{extra})"


# numbers as an operator types them: ASCII digits, a point, an exponent (Python's float() also takes "1_0" and
# other scripts' digits, which the console would then have sent as a number nobody typed)
_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", re.ASCII)
_WHOLE = re.compile(r"\d+", re.ASCII)


def _whole(text: str) -> bool:
    return _WHOLE.fullmatch(text) is not None


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _Bad(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise _Bad(f"{what} must be a finite number, got {text!r}")
    if not _DECIMAL.fullmatch(text):
        raise _Bad(f"{what} must be a number in plain digits, got {text!r}")
    return value


def _seconds(text: str, what: str) -> float:
    value = _number(text, what)
    if not 0 < value <= MAX_WAIT_S:
        raise _Bad(f"{what} must be more than 0 and at most {MAX_WAIT_S:g} seconds, got {text!r}")
    return value


def _count(text: str, what: str) -> int:
    if not _whole(text) or not 1 <= int(text) <= MAX_LOG_LINES:
        raise _Bad(f"{what} must be a whole number from 1 to {MAX_LOG_LINES}, got {text!r}")
    return int(text)


def _expect(args: list[str], roster: Roster) -> Expect:
    if len(args) not in (2, 4):
        raise _Bad(f"expect: expected `{HELP['expect'][0]}`, got {len(args)} argument{'s' if len(args) != 1 else ''}")
    robot = _robot(args[0], roster)
    mode = args[1].lower()
    if mode not in EXPECT_MODES:
        raise _Bad(f"expect: unknown mode {args[1]!r} (modes: {', '.join(EXPECT_MODES)})")
    within_s = 0.0
    if len(args) == 4:
        if args[2].lower() != "within":
            raise _Bad(f"expect: expected `within S` after the mode, got {args[2]!r}")
        within_s = _seconds(args[3], "expect: within S")
    return Expect(robot, mode, within_s)


def _request(args: list[str], roster: Roster, constants: MissionConstants | None) -> Ask:
    usage = HELP["request"][0]
    if len(args) < 2 or len(args) % 2:
        raise _Bad(f"request: expected `{usage}`, got {len(args)} argument{'s' if len(args) != 1 else ''}")
    human, kind = args[0], args[1].lower()
    if human not in roster.people:
        known = ", ".join(sorted(roster.people))
        raise _Bad(f"request: unknown person {human!r} " + (f"(people: {known})" if known else
                                                            "(no person seen yet: does the mission have any?)"))
    if kind not in REQUEST_KINDS:
        raise _Bad(f"request: unknown kind {args[1]!r} (kinds: {', '.join(REQUEST_KINDS)})")
    options: dict[str, str] = {}
    for key, value in zip(args[2::2], args[3::2]):
        key = key.lower()
        if key not in REQUEST_OPTIONS:
            raise _Bad(f"request: unknown option {key!r} (options: {', '.join(REQUEST_OPTIONS)})")
        if refusal := option_refusal(key, kind, REQUEST_OPTIONS):
            raise _Bad(f"request: {refusal}")
        if key in options:
            raise _Bad(f"request: {key} given twice")
        options[key] = value
    ask = Ask(human, kind)
    if "victim" in options:
        text = options["victim"]
        if not _whole(text):
            raise _Bad(f"request: victim V must be a victim id (a whole number), got {text!r}")
        victim = int(text)
        if constants is not None and victim >= constants.victim_count:
            raise _Bad(f"request: unknown victim {victim} (victims are 0..{constants.victim_count - 1})")
        ask = Ask(human, kind, victim=victim)
    if kind == "scout":
        if "zone" not in options:
            raise _Bad("request: scout needs `zone Z`" + (f" (zones: {', '.join(roster.zones)})" if roster.zones else ""))
        zone = options["zone"]
        if roster.zones is not None and zone not in roster.zones:
            raise _Bad(f"request: unknown zone {zone!r} (zones of this mission: {', '.join(roster.zones) or 'none'})")
        ask = Ask(human, kind, zone=zone)
    if "units" in options:
        text = options["units"]
        if not _whole(text) or not 1 <= int(text) <= MAX_UNITS:
            raise _Bad(f"request: units N must be a whole number from 1 to {MAX_UNITS}, got {text!r}")
        ask = Ask(human, kind, units=int(text))
    if "duration" in options:
        ask = Ask(human, kind, duration_s=_seconds(options["duration"], "request: duration S"))
    return ask


def mode_matches(mode: str, operator_mode: str, body_mode: str) -> bool:
    """A robot whose state says ``operator_mode`` and ``body_mode`` is in the expected ``mode``."""
    return mode == (operator_mode or FREE) or mode == body_mode


# -- completion ------------------------------------------------------------------------------------------------


def complete(before_cursor: str, roster: Roster) -> list[str]:
    """The words that may stand where the word under the cursor is (the text before it), in order."""
    words = before_cursor.split()
    if before_cursor and not before_cursor[-1].isspace():
        typed = words.pop() if words else ""
    else:
        typed = ""
    index = len(words)  # the position of the word being typed
    if index == 0:
        options: tuple[str, ...] = COMMAND_NAMES
    else:
        options = _argument_options(words[0].lower(), index, roster)
    return [o for o in options if o.startswith(typed)]


def _argument_options(name: str, index: int, roster: Roster) -> tuple[str, ...]:
    if name in TARGET_TAKERS and index == 1:
        return (*roster.robot_ids, *roster.present_kinds, ALL)
    if name == "return" and index == 2:
        return PLACES
    if name in ("tree", "status", "expect", "why") and index == 1:
        return roster.robot_ids
    if name == "request" and index == 1:
        return tuple(sorted(roster.people))
    if name == "request" and index == 2:
        return REQUEST_KINDS
    if name == "request" and index >= 3 and index % 2 == 1:
        return tuple(REQUEST_OPTIONS)
    if name == "expect" and index == 2:
        return EXPECT_MODES
    if name == "expect" and index == 3:
        return ("within",)
    if name == "help" and index == 1:
        return COMMAND_NAMES
    return ()


QUIT_ENDS_MISSION = "end the mission and leave (every robot holds; the report follows)"


def help_text(topic: str = "", quit_ends_mission: bool = False) -> list[str]:
    """The lines of ``help`` (every command) or of ``help COMMAND``; ``quit_ends_mission``: the console of
    ``hrt mission``, where leaving ends the mission (``hrt console`` leaves it running)."""
    entries = dict(HELP)
    if quit_ends_mission:
        entries["quit"] = (HELP["quit"][0], QUIT_ENDS_MISSION)
    if topic:
        usage, what = entries[topic]
        return [f"{usage}: {what}"]
    width = max(len(u) for u, _ in entries.values())
    lines = [f"{usage:<{width}}  {what}" for usage, what in entries.values()]
    lines.append("TARGET: a robot id, a kind (carrier, supplier, observer, human) or all.  Ctrl-X: estop all.")
    return lines
