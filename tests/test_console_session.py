"""The console's engine over a mission's lifetime: it connects by itself, says when a robot or the mission is gone,
waits for a robot's first state, refuses a line too long, and says what quit does where it runs."""

from __future__ import annotations

from console_harness import CONSTANTS

from hrt import keys
from hrt.bus import InMemoryBus
from hrt.clock import LockstepClock
from hrt.messages import MissionEnd, MissionEvent, RobotState, Score, TeamAssignment, TeamMember
from human_interface import view
from human_interface.session import BAD, DONE, MAX_LINE_CHARS, OperatorSession


def state(robot_id: str, stamp_s: float = 1.0) -> RobotState:
    return RobotState(robot_id=robot_id, kind="carrier", team="t0", stamp_s=stamp_s, x_m=30.0, y_m=20.0, z_m=0.0,
                      vx_m_s=0.0, vy_m_s=0.0, energy_fraction=0.9, body_mode="holding", operator_mode="",
                      need="capability", task="", load=0, award=None, rounds=0)


def session_on(bus, lines, **options) -> OperatorSession:
    return OperatorSession(bus, "alice", lines.append, constants=CONSTANTS, clock=bus.clock, **options)


def test_a_console_started_before_its_mission_connects_without_an_order():
    clock = LockstepClock()
    lines: list[str] = []
    tries: list[float] = []

    def connect():
        tries.append(clock.now_s())
        if len(tries) < 2:
            raise OSError("no router yet")
        return InMemoryBus(clock=clock)

    session = OperatorSession(None, "alice", lines.append, constants=CONSTANTS, clock=clock, connect=connect,
                              where="tcp/127.0.0.1:7447")
    session.poll()
    assert session.bus is None and tries == [0.0]  # not there yet
    clock.advance(1.0)
    session.poll()
    assert tries == [0.0]  # tried again only after RECONNECT_EVERY_S
    clock.advance(1.5)
    session.poll()  # nobody typed anything
    assert session.bus is not None and lines[-1] == "connected to tcp/127.0.0.1:7447"


def test_the_end_of_the_mission_and_a_robot_gone_are_said_and_shown():
    bus = InMemoryBus(clock=LockstepClock())
    lines: list[str] = []
    session = session_on(bus, lines)
    for robot_id in ("c000", "c001"):
        bus.publish(keys.robot_state(robot_id), state(robot_id))
    bus.publish(keys.LOG, MissionEvent(event="robot_left", stamp_s=2.0, robot_id="c001"))
    session.poll()
    assert lines[-1] == "c001 is gone from the mission (its node left): the table marks it"
    table = view.to_text(view.robot_table(session.snapshot), width=200)
    assert "GONE" in [line for line in table.splitlines() if "c001" in line][0]
    assert "GONE" not in [line for line in table.splitlines() if "c000" in line][0]
    bus.publish(keys.LOG, MissionEvent(event="robot_joined", stamp_s=3.0, robot_id="c001"))  # it came back
    session.poll()
    assert "GONE" not in view.to_text(view.robot_table(session.snapshot), width=200)
    end = MissionEnd(reason="time is up", stamp_s=300.0,
                     score=Score(rescued=42, victims=100, victims_found=60, supplies=0, recharges=0))
    for _ in range(4):  # the world says it again for nodes that join late: the console once
        bus.publish(keys.WORLD_END, end)
        session.poll()
    assert lines[-1].startswith("the mission has ended at 300.0 s: time is up (42 rescued)")
    assert sum(line.startswith("the mission has ended") for line in lines) == 1


def test_losing_the_router_is_said_once_and_so_is_its_return():
    bus = InMemoryBus(clock=LockstepClock())
    lines: list[str] = []
    up = [True]
    session = session_on(bus, lines, link_up=lambda _bus: up[0], where="the mission m")
    session.poll()
    up[0] = False
    for _ in range(3):
        bus.clock.advance(1.0)
        session.poll()
    assert [line for line in lines if "lost" in line] == [
        "lost the mission m: the table shows what was last heard; orders are not sent"]
    up[0] = True
    bus.clock.advance(1.0)
    session.poll()
    assert lines[-1] == "connected to the mission m again"


def test_a_scripts_first_expect_waits_for_its_robots_first_state():
    bus = InMemoryBus(clock=LockstepClock())
    lines: list[str] = []
    member = TeamMember("c001", "carrier", "t0", 0, 1, False)
    bus.publish(keys.ASSIGNMENT, TeamAssignment((member,)))
    session = session_on(bus, lines)
    session.poll()  # it knows c001 from the assignment, not yet from a state
    bus.publish(keys.robot_state("c001"), state("c001"))  # on its way, not yet taken
    assert session.execute("expect c001 free") == DONE
    assert lines[-1] == "ok: expect c001 free" and not session.failed


def test_a_line_too_long_is_refused_in_one_short_line_and_nothing_is_sent():
    bus = InMemoryBus(clock=LockstepClock())
    lines: list[str] = []
    sent: list = []
    bus.subscribe(keys.ALL_COMMANDS, lambda key, command: sent.append(command))
    session = session_on(bus, lines)
    line = "pause all " + "x" * MAX_LINE_CHARS
    assert session.execute(line) == BAD
    bus.pump()
    assert sent == [] and lines[-1] == f"a line of {len(line)} characters (at most {MAX_LINE_CHARS}): nothing done"


def test_help_says_what_quit_does_where_the_console_runs():
    lines: list[str] = []
    session_on(InMemoryBus(clock=LockstepClock()), lines).execute("help quit")
    session_on(InMemoryBus(clock=LockstepClock()), lines, quit_ends_mission=True).execute("help quit")
    assert lines == ["quit: leave the console (the mission goes on)",
                     "quit: end the mission and leave (every robot holds; the report follows)"]


def test_a_scripts_first_status_line_waits_for_its_robots_first_state_too():
    bus = InMemoryBus(clock=LockstepClock())
    lines: list[str] = []
    bus.publish(keys.ASSIGNMENT, TeamAssignment((TeamMember("c001", "carrier", "t0", 0, 1, False),)))
    session = session_on(bus, lines)
    session.poll()
    bus.publish(keys.robot_state("c001"), state("c001"))
    assert session.execute("status c001") == DONE
    assert not any("no state received" in line for line in lines) and any("c001 (carrier" in line for line in lines)


def test_a_scripts_line_about_robots_waits_for_a_world_that_comes_later_and_a_terminals_does_not():
    member = TeamMember("c001", "carrier", "t0", 0, 1, False)

    class WorldLater(InMemoryBus):
        """The mission's world answers from the fifth pump on: its team assignment comes then."""

        pumps = 0

        def pump(self, max_items: int | None = None, timeout_s: float = 0.0) -> int:
            self.pumps += 1
            if self.pumps == 5:
                self.publish(keys.ASSIGNMENT, TeamAssignment((member,)))
            return super().pump(max_items, timeout_s)

    for team_wait_s, expected in ((5.0, DONE), (0.0, BAD)):  # a script's session, a terminal's
        bus = WorldLater(clock=LockstepClock())
        sent: list[object] = []
        bus.subscribe(keys.ALL_COMMANDS, lambda key, command: sent.append(command))
        lines: list[str] = []
        session = session_on(bus, lines, team_wait_s=team_wait_s)
        assert session.execute("pause c001") == expected, lines
        bus.pump()
        if expected == DONE:
            assert lines[0] == "waiting up to 5 s for the mission's robots (no world has answered yet)"
            assert [c.target for c in sent] == ["c001"]
        else:
            assert lines == ["unknown robot or kind 'c001': no robot is known yet (is the mission running?)"]
            assert sent == []
    # no world at all: the script's line is refused once the wait is over, as before
    bus = InMemoryBus(clock=LockstepClock())
    lines = []
    assert session_on(bus, lines, team_wait_s=1.0).execute("pause c001") == BAD
    assert lines[-1] == "unknown robot or kind 'c001': no robot is known yet (is the mission running?)"
