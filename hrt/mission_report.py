"""What a live mission did, from what its robots published and its log: the report ``hrt mission`` prints.

:class:`MissionWatch` collects, as a mission runs, every robot's states (its trajectory, distance and energy
spent), the score, the log's events and the end; once the mission is over, the commands each robot accepted come
from the mission log (:func:`hrt.mission_log.commands_obeyed`: the launcher does not listen to the acks, which
would put a third receiver on every burst of them while they travel to the operator).
:func:`report` turns that into one document (written as ``results.json``): rescued, energy per rescued, and per
robot its distance, energy, rounds, recharges, the victims it delivered and the operator commands it obeyed.
:func:`write_map` draws the trajectories (PNG).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from hrt.keys import robot_state
from hrt.messages import MissionEnd, MissionEvent, RobotState, Score


@dataclass
class Track:
    kind: str = ""
    points: list[tuple[float, float, float]] = field(default_factory=list)  # (t_s, x_m, y_m)
    distance_m: float = 0.0
    energy_used: float = 0.0  # fractions of a full battery
    last: RobotState | None = None


@dataclass
class MissionWatch:
    tracks: dict[str, Track] = field(default_factory=dict)
    score: Score | None = None
    events: list[MissionEvent] = field(default_factory=list)
    end: MissionEnd | None = None
    obeyed: Counter = field(default_factory=Counter)  # accepted commands per robot, from the mission log at the end
    # the mission's robots (None: any): a state from another, or on another robot's key, is not a track but counted
    # here per key (a tool that publishes states for a robot the mission does not have)
    robot_ids: frozenset[str] | None = None
    ignored: Counter = field(default_factory=Counter)

    def on_state(self, key: str, state: RobotState) -> None:
        if self.robot_ids is not None and (state.robot_id not in self.robot_ids or key != robot_state(state.robot_id)):
            self.ignored[key] += 1
            return
        track = self.tracks.setdefault(state.robot_id, Track(kind=state.kind))
        if not (math.isfinite(state.x_m) and math.isfinite(state.y_m)):
            return
        last = track.last
        if last is not None and math.isfinite(last.x_m):
            track.distance_m += math.hypot(state.x_m - last.x_m, state.y_m - last.y_m)
            drop = last.energy_fraction - state.energy_fraction
            if drop > 0:
                track.energy_used += drop
        track.points.append((state.stamp_s, state.x_m, state.y_m))
        track.last = state

    def on_score(self, key: str, score: Score) -> None:
        self.score = score

    @property
    def started(self) -> bool:
        """The world has said the mission started (its ``mission_start`` event was heard)."""
        return any(e.event == "mission_start" for e in self.events)

    def on_event(self, key: str, event: MissionEvent) -> None:
        self.events.append(event)

    def on_end(self, key: str, end: MissionEnd) -> None:
        self.end = end
        self.score = end.score


def report(watch: MissionWatch, meta: dict) -> dict:
    score = watch.score
    rescued = score.rescued if score else 0
    recharges = Counter(e.robot_id for e in watch.events if e.event == "recharge")
    obeyed = watch.obeyed
    robots = {}
    for robot_id, t in sorted(watch.tracks.items()):
        robots[robot_id] = {
            "kind": t.kind,
            "distance_m": round(t.distance_m, 3),
            "energy_percent": round(100 * t.energy_used, 3),
            "rounds": t.last.rounds if t.last else 0,
            "recharges": recharges.get(robot_id, 0),
            "rescued": (score.rescued_by.get(robot_id, 0) if score else 0),
            "commands_obeyed": obeyed.get(robot_id, 0),
            "final_energy_fraction": round(t.last.energy_fraction, 4) if t.last else None,
            "states_heard": len(t.points),  # one per decision tick (2 Hz of mission time) when it keeps up
        }
    energy = sum(r["energy_percent"] for r in robots.values())
    return {
        **meta,
        "end": watch.end.reason if watch.end else "no end received",
        "mission_time_s": round(watch.end.stamp_s, 3) if watch.end else None,
        "rescued": rescued,
        "victims": score.victims if score else None,
        "victims_found": score.victims_found if score else None,
        "supplies": score.supplies if score else None,
        "energy_percent": round(energy, 3),
        "energy_per_rescued": round(energy / rescued, 4) if rescued else None,
        "robots": robots,
        "states_ignored": dict(sorted(watch.ignored.items())),  # key -> states not of the mission's robot there
    }


def keep_up_note(doc: dict, decision_dt_s: float, share: float = 0.5) -> str:
    """A line saying that the robots did not keep up ("" when they did): a robot publishes its state once per
    decision tick, so one whose states number less than ``share`` of the mission's ticks decided that much less
    (a machine short of cores for the robots at that speed). Over half the team below it: the outcome says more of
    the machine than of the team."""
    seconds = doc.get("mission_time_s") or doc.get("duration_s") or 0.0
    ticks = seconds / decision_dt_s
    robots = doc.get("robots", {})
    if ticks < 10 or not robots:
        return ""
    heard = sorted(r["states_heard"] / ticks for r in robots.values())
    behind = sum(1 for h in heard if h < share)
    if 2 * behind <= len(heard):
        return ""
    return (f"note: {behind} of {len(heard)} robots published less than {100 * share:.0f} % of their decision ticks "
            f"(median {100 * heard[len(heard) // 2]:.0f} %): this machine did not keep up with them at "
            f"--speed {doc.get('speed', '?'):g}, so this outcome is not the team's; try a lower --speed")


def write_map(watch: MissionWatch, constants, path: Path) -> None:
    """The robots' trajectories over the area, shelter, charger and rescue area (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    fig, ax = plt.subplots(figsize=(7, 7))
    if constants is not None:
        r = constants.rescue_area
        ax.add_patch(Rectangle((r.x_min_m, r.y_min_m), r.x_max_m - r.x_min_m, r.y_max_m - r.y_min_m,
                               fill=False, ls="--", color="grey", label="rescue area"))
        for place, colour, name in ((constants.shelter, "green", "shelter"), (constants.charger, "orange", "charger")):
            ax.add_patch(Circle((place.x_m, place.y_m), place.radius_m, fill=False, color=colour, label=name))
        a = constants.area
        ax.set_xlim(a.x_min_m, a.x_max_m)
        ax.set_ylim(a.y_min_m, a.y_max_m)
    for robot_id, t in sorted(watch.tracks.items()):
        if t.points:
            xs, ys = [p[1] for p in t.points], [p[2] for p in t.points]
            ax.plot(xs, ys, lw=0.8, label=f"{robot_id} ({t.kind})")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title("Trajectories of the live mission")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
