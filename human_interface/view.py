"""What the operator sees, as pure functions of a :class:`~human_interface.snapshot.MissionSnapshot`.

* :func:`robot_table`: one row per robot (id, kind, position, energy, need, task, mode, last ack), a rich Table;
* :func:`people_table`: one row per person (id, specialty, position, need, open request), beside it;
* :func:`why_lines`: the answer to ``why ROBOT`` (the needs arbiter's latest record naming it);
* :func:`area_map`: a text map of the mission area with the robots, the victims reported, the shelter and the
  charger, and a legend naming each robot's mark;
* :func:`tree_view`, :func:`status_lines`, :func:`log_lines`, :func:`score_line`: the answers to ``tree``,
  ``status``, ``log`` and the score under the table.

:func:`to_text` and :func:`to_ansi` render any of them to a string with rich (no terminal needed), which is how
the tests read them and how the console puts them on screen.
"""

from __future__ import annotations

import io
import math
import string

from rich.console import Console, RenderableType
from rich.table import Table

from hrt.messages import Ack, RobotState
from hrt.world import Rect
from human_interface.snapshot import MissionSnapshot

MAP_WIDTH, MAP_HEIGHT = 60, 20
ROBOT_MARKS = string.digits[1:] + string.ascii_lowercase + string.ascii_uppercase
SHELTER, CHARGER, VICTIM, VICTIM_NEEDS_SUPPLY, SEVERAL = "S", "C", "v", "+", "*"
PERSON = "@"  # every person (the line under the map names them); not a robot's mark


def to_text(renderable: RenderableType | str, width: int = 120) -> str:
    """``renderable`` as plain text, ``width`` columns wide."""
    console = Console(file=io.StringIO(), width=width, color_system=None, record=True, legacy_windows=False)
    console.print(renderable)
    return console.export_text()


def to_ansi(renderable: RenderableType | str, width: int = 120) -> str:
    """``renderable`` with ANSI colours, for a terminal ``width`` columns wide."""
    buffer = io.StringIO()
    console = Console(file=buffer, width=width, force_terminal=True, color_system="standard", legacy_windows=False)
    console.print(renderable)
    return buffer.getvalue()


def mode_of(state: RobotState) -> str:
    """The operator's order when one is under way, else what the body does."""
    return state.operator_mode or state.body_mode


def ack_text(ack: Ack | None) -> str:
    if ack is None:
        return ""
    text = f"{ack.verb} {ack.status}"
    return f"{text} ({ack.reason})" if ack.status == "rejected" and ack.reason else text


def robot_table(snapshot: MissionSnapshot) -> Table:
    table = Table(title=f"robots ({len(snapshot.states)})", title_justify="left", expand=False)
    for name, justify in (("id", "left"), ("kind", "left"), ("x, y, z m", "right"), ("energy", "right"),
                          ("need", "left"), ("task", "left"), ("mode", "left"), ("last ack", "left")):
        # one line per robot whatever the width (a cell too long ends in an ellipsis; `status ROBOT` has it
        # whole): the console sizes the table by its rows, and a wrapped cell pushed robots off a small screen
        table.add_column(name, justify=justify, no_wrap=True, overflow="ellipsis")  # type: ignore[arg-type]
    for robot_id in sorted(snapshot.states):
        s = snapshot.states[robot_id]
        mode = "GONE" if robot_id in snapshot.gone else mode_of(s)  # its last state stays, but nothing drives it
        style = "bold red" if mode in ("estop", "stopped", "fault", "GONE") else ("yellow" if s.operator_mode else "")
        table.add_row(robot_id, s.kind, f"{s.x_m:.1f}, {s.y_m:.1f}, {s.z_m:.1f}", f"{100 * s.energy_fraction:.0f}%",
                      s.need, s.task, mode, ack_text(snapshot.last_ack.get(robot_id)), style=style)
    if not snapshot.states:
        table.caption = "no robot seen yet"
    return table


def people_table(snapshot: MissionSnapshot) -> Table:
    table = Table(title=f"people ({len(snapshot.people)})", title_justify="left", expand=False)
    for name, justify in (("id", "left"), ("specialty", "left"), ("x, y m", "right"), ("need", "left"),
                          ("activity", "left"), ("open request", "left")):
        table.add_column(name, justify=justify, no_wrap=True, overflow="ellipsis")  # type: ignore[arg-type]
    for human_id in sorted(snapshot.people):
        h = snapshot.people[human_id]
        requests = []
        for request_id, request, status in snapshot.open_requests(human_id):
            what = request.kind if request is not None else request_id
            who = f" {'+'.join(status.robots)}" if status.status == "assigned" and status.robots else ""
            requests.append(f"{what} {status.status}{who}")
        table.add_row(human_id, h.specialty, f"{h.x_m:.1f}, {h.y_m:.1f}", h.need or "-", h.activity,
                      "; ".join(requests) or "-", style="bold red" if h.need == "safety" else "")
    return table


def why_lines(snapshot: MissionSnapshot, robot_id: str) -> list[str]:
    from hrt.arbiter import why

    record = why(list(snapshot.records), robot_id)
    if record is None:
        return [f"why {robot_id}: no arbiter record names it yet"]
    lines = [f"why {robot_id} at {record.stamp_s:.1f} s (team revision {record.revision}, {record.trigger}, {record.need}): "
             f"{record.text}"]
    for team in record.candidates[:5]:
        verdict = (f"utility {team.utility:g}, lambda {team.round_s:g} s, {team.energy_percent:g} % energy"
                   if team.feasible else f"not feasible: {team.reason}")
        lines.append(f"  {'+'.join(team.robots)}: {verdict}")
    if len(record.candidates) > 5:
        lines.append(f"  ... and {len(record.candidates) - 5} more scored")
    return lines


def score_line(snapshot: MissionSnapshot) -> str:
    score = snapshot.score
    if score is None:
        return "score: not reported yet"
    return (f"rescued {score.rescued}/{score.victims}, found {score.victims_found}, supplies {score.supplies}, "
            f"recharges {score.recharges}")


def _bounds(snapshot: MissionSnapshot) -> Rect | None:
    if snapshot.constants is not None:
        return snapshot.constants.area
    xs = [s.x_m for s in snapshot.states.values()] + [v.x_m for v in snapshot.victims.values()]
    ys = [s.y_m for s in snapshot.states.values()] + [v.y_m for v in snapshot.victims.values()]
    if not xs:
        return None
    return Rect(min(xs) - 1.0, max(xs) + 1.0, min(ys) - 1.0, max(ys) + 1.0)


def area_map(snapshot: MissionSnapshot, width: int = MAP_WIDTH, height: int = MAP_HEIGHT) -> str:
    """The area as ``height`` rows of ``width`` characters, north up, with a frame and a legend."""
    area = _bounds(snapshot)
    if area is None:
        return "map: the mission area is not known yet and no robot has been seen"
    grid = [[" "] * width for _ in range(height)]

    def cell(x_m: float, y_m: float) -> tuple[int, int] | None:
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return None
        span_x = max(area.x_max_m - area.x_min_m, 1e-9)
        span_y = max(area.y_max_m - area.y_min_m, 1e-9)
        col = math.floor((x_m - area.x_min_m) / span_x * width)
        row = math.floor((area.y_max_m - y_m) / span_y * height)
        if not (-1 <= col <= width and -1 <= row <= height):
            return None  # well outside the area: not drawn
        return min(max(row, 0), height - 1), min(max(col, 0), width - 1)

    robot_cells: set[tuple[int, int]] = set()

    def put(x_m: float, y_m: float, mark: str, robot: bool = False) -> None:
        at = cell(x_m, y_m)
        if at is None:
            return
        row, col = at
        if robot:  # a robot is drawn over a victim or a place (it is what the operator looks for)
            grid[row][col] = SEVERAL if at in robot_cells else mark
            robot_cells.add(at)
        elif at not in robot_cells:
            grid[row][col] = mark if grid[row][col] == " " else SEVERAL

    for victim in snapshot.victims.values():
        put(victim.x_m, victim.y_m, VICTIM_NEEDS_SUPPLY if victim.needs_supply else VICTIM)
    if snapshot.constants is not None:
        put(snapshot.constants.shelter.x_m, snapshot.constants.shelter.y_m, SHELTER)
        put(snapshot.constants.charger.x_m, snapshot.constants.charger.y_m, CHARGER)
    legend = []
    for index, robot_id in enumerate(sorted(snapshot.states)):
        state = snapshot.states[robot_id]
        mark = ROBOT_MARKS[index] if index < len(ROBOT_MARKS) else SEVERAL
        put(state.x_m, state.y_m, mark, robot=True)
        legend.append(f"{mark} {robot_id}")
    for person in snapshot.people.values():  # drawn like robots: over victims and places
        put(person.x_m, person.y_m, PERSON, robot=True)
    title = (f"x {area.x_min_m:g}..{area.x_max_m:g} m (east), y {area.y_min_m:g}..{area.y_max_m:g} m (north); "
             f"{SHELTER} shelter, {CHARGER} charger, {VICTIM} victim, {VICTIM_NEEDS_SUPPLY} victim needing supplies, "
             f"{PERSON} person, {SEVERAL} several (robots and people over the rest)")
    lines = [title, "+" + "-" * width + "+"]
    lines += ["|" + "".join(row) + "|" for row in grid]
    lines.append("+" + "-" * width + "+")
    if legend:
        lines.append("robots: " + "  ".join(legend))
    if snapshot.people:
        lines.append("people (" + PERSON + "): " + ", ".join(
            f"{p.human_id} ({p.specialty}, {p.activity})" for _, p in sorted(snapshot.people.items())))
    return "\n".join(lines)


def tree_view(snapshot: MissionSnapshot, robot_id: str) -> str:
    tree = snapshot.trees.get(robot_id)
    if tree is None:
        return f"tree {robot_id}: no tree snapshot received from {robot_id} yet"
    head = f"tree {robot_id} at {tree.stamp_s:.1f} s: running {' > '.join(tree.active_path) or tree.tip}"
    return head + "\n" + tree.drawing.rstrip("\n")


def status_lines(snapshot: MissionSnapshot, robot_id: str) -> list[str]:
    state = snapshot.states.get(robot_id)
    if state is None:
        return [f"status {robot_id}: no state received from {robot_id} yet"]
    lines = [
        f"{robot_id} ({state.kind}, team {state.team or '-'}) at {state.stamp_s:.1f} s",
        f"  position {state.x_m:.1f}, {state.y_m:.1f}, {state.z_m:.1f} m; velocity {state.vx_m_s:.1f}, {state.vy_m_s:.1f} m/s",
        f"  energy {100 * state.energy_fraction:.0f}%; body {state.body_mode}; operator {state.operator_mode or 'none'}",
        f"  need {state.need}; task {state.task or '-'}; load {state.load}; award {'-' if state.award is None else state.award}; rounds {state.rounds}",
    ]
    if state.needs:
        lines.append("  needs " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(state.needs.items())))
    ack = snapshot.last_ack.get(robot_id)
    if ack is not None:
        lines.append(f"  last ack {ack_text(ack)} ({ack.command_id}{', by ' + ack.operator if ack.operator else ''})")
    return lines


def log_lines(snapshot: MissionSnapshot, count: int) -> list[str]:
    events = list(snapshot.log)[-count:]
    if not events:
        return ["log: no mission event received yet"]
    lines = []
    for e in events:
        parts = [f"{e.stamp_s:8.1f} s", e.event]
        if e.robot_id:
            parts.append(e.robot_id)
        if e.victims:
            parts.append("victims " + ",".join(str(v) for v in e.victims))
        if e.count:
            parts.append(f"x{e.count}")
        if e.detail:
            parts.append(e.detail)
        lines.append("  ".join(parts))
    return lines
