"""The console's people commands: `request` and `why` parsed (every bad input one line, nothing sent), the
people table and the why view rendered from a snapshot, and a session that sends a request and shows its replies."""

import pytest
from console_harness import CONSTANTS

from hrt import keys
from hrt.bus import InMemoryBus
from hrt.clock import LockstepClock
from hrt.messages import ArbiterRecord, HumanRequest, HumanState, RequestStatus, RobotState, ScoredTeam
from human_interface import view
from human_interface.commands import Ask, ParseError, Roster, ShowWhy, complete, parse
from human_interface.session import BAD, DONE, OperatorSession
from human_interface.snapshot import MissionSnapshot

ROSTER = Roster({"c1": "carrier", "s1": "supplier"}, {"medic1": "medic", "eng1": "engineer"}, ("west", "north"))


def p(line, roster=ROSTER, constants=CONSTANTS):
    return parse(line, roster, constants)


def test_requests_of_every_kind_and_why():
    assert p("request medic1 supplies") == Ask("medic1", "supplies", units=1)
    assert p("request medic1 supplies units 3") == Ask("medic1", "supplies", units=3)
    assert p("request medic1 carry") == Ask("medic1", "carry", victim=None)
    assert p("request medic1 carry victim 4") == Ask("medic1", "carry", victim=4)
    assert p("request eng1 scout zone west") == Ask("eng1", "scout", zone="west")
    assert p("request eng1 escort") == Ask("eng1", "escort", duration_s=60.0)
    assert p("REQUEST eng1 Escort duration 30") == Ask("eng1", "escort", duration_s=30.0)
    assert p("why c1") == ShowWhy("c1")
    message = p("request medic1 carry victim 4").message("alice-1", 12.5)
    assert message == HumanRequest(request_id="alice-1", human_id="medic1", kind="carry", victim=4, stamp_s=12.5)


BAD_LINES = [
    ("request", "request: expected `request HUMAN KIND [victim V] [zone Z] [units N] [duration S]`, got 0 arguments"),
    ("request medic1", "request: expected `request HUMAN KIND"),
    ("request medic1 carry victim", "request: expected `request HUMAN KIND"),
    ("request ghost carry", "request: unknown person 'ghost' (people: eng1, medic1)"),
    ("request c1 carry", "request: unknown person 'c1'"),
    ("request medic1 fly", "request: unknown kind 'fly' (kinds: supplies, carry, scout, escort)"),
    ("request medic1 carry victim 999", "request: unknown victim 999 (victims are 0..9)"),
    ("request medic1 carry victim -1", "request: victim V must be a victim id (a whole number), got '-1'"),
    ("request medic1 carry victim two", "request: victim V must be a victim id (a whole number), got 'two'"),
    ("request eng1 scout", "request: scout needs `zone Z` (zones: west, north)"),
    ("request eng1 scout zone east", "request: unknown zone 'east' (zones of this mission: west, north)"),
    ("request medic1 supplies units 0", "request: units N must be a whole number from 1 to 1000, got '0'"),
    ("request medic1 supplies units 1.5", "request: units N must be a whole number from 1 to 1000, got '1.5'"),
    ("request medic1 supplies units many", "request: units N must be a whole number from 1 to 1000, got 'many'"),
    ("request eng1 escort duration 0", "request: duration S must be more than 0 and at most 3600 seconds, got '0'"),
    ("request eng1 escort duration inf", "request: duration S must be a finite number, got 'inf'"),
    ("request eng1 escort duration soon", "request: duration S must be a number, got 'soon'"),
    ("request medic1 carry units 2", "request: units goes with supplies, not carry"),
    ("request medic1 carry victim 1 victim 2", "request: victim given twice"),
    ("request medic1 carry speed 2", "request: unknown option 'speed' (options: victim, zone, units, duration)"),
    ("why", "why: expected `why ROBOT`, got 0 arguments"),
    ("why medic1", "unknown robot 'medic1' (robots: c1, s1)"),
]


@pytest.mark.parametrize("line, message", BAD_LINES)
def test_every_bad_request_or_why_gets_one_line_naming_the_problem(line, message):
    result = p(line)
    assert isinstance(result, ParseError)
    assert result.message.startswith(message), result.message
    assert "\n" not in result.message


def test_without_people_seen_or_zones_told_the_console_says_so_or_leaves_the_zone_to_the_world():
    assert p("request medic1 carry", Roster({"c1": "carrier"})).message == (
        "request: unknown person 'medic1' (no person seen yet: does the mission have any?)")
    untold = Roster({"c1": "carrier"}, {"eng1": "engineer"})
    assert p("request eng1 scout zone anywhere", untold) == Ask("eng1", "scout", zone="anywhere")
    assert p("request eng1 carry victim 999", untold, constants=None) == Ask("eng1", "carry", victim=999)


def test_completion_of_people_kinds_and_options():
    assert complete("request ", ROSTER) == ["eng1", "medic1"]
    assert complete("request m", ROSTER) == ["medic1"]
    assert complete("request medic1 ", ROSTER) == ["supplies", "carry", "scout", "escort"]
    assert complete("request medic1 s", ROSTER) == ["supplies", "scout"]
    assert complete("request medic1 carry ", ROSTER) == ["victim", "zone", "units", "duration"]
    assert complete("why ", ROSTER) == ["c1", "s1"]


def person(human_id="medic1", need="", x=1.0, y=2.0):
    return HumanState(human_id=human_id, specialty="medic", stamp_s=3.0, x_m=x, y_m=y, vx_m_s=0.0, vy_m_s=0.0,
                      need=need, activity="waiting")


def record(stamp_s, robots, subject="medic1-1", text="human request medic1-1 (carry for medic1): c1"):
    return ArbiterRecord(stamp_s=stamp_s, revision=int(stamp_s), trigger="request", need="human request",
                         subject=subject, robots=robots, expected_utility=2.0,
                         candidates=(ScoredTeam(robots=robots, kinds=("carrier",), feasible=True, utility=2.0,
                                                round_s=40.0, energy_percent=12.5),
                                     ScoredTeam(robots=("s1",), kinds=("supplier",), feasible=False,
                                                reason="capacity 0 < 1")), text=text)


def test_the_people_table_shows_each_person_and_their_open_request():
    snapshot = MissionSnapshot()
    snapshot.take(person())
    snapshot.take(person("eng1", need="safety", x=8.0, y=48.5))
    snapshot.take(HumanRequest(request_id="medic1-1", human_id="medic1", kind="carry", victim=3))
    snapshot.take(RequestStatus(request_id="medic1-1", human_id="medic1", status="accepted"))
    snapshot.take(RequestStatus(request_id="medic1-1", human_id="medic1", status="assigned", robots=("c1",)))
    snapshot.take(HumanRequest(request_id="medic1-2", human_id="medic1", kind="supplies"))
    snapshot.take(RequestStatus(request_id="medic1-2", human_id="medic1", status="served", robots=("s1",)))
    text = view.to_text(view.people_table(snapshot))
    medic = next(line for line in text.splitlines() if "medic1" in line)
    assert "1.0, 2.0" in medic and "carry assigned c1" in medic and "supplies" not in medic
    eng = next(line for line in text.splitlines() if "eng1" in line)
    assert "8.0, 48.5" in eng and "safety" in eng and eng.rstrip("│ ").endswith("-")


def test_why_shows_the_latest_record_naming_the_robot_and_its_candidates():
    snapshot = MissionSnapshot()
    assert view.why_lines(snapshot, "c1") == ["why c1: no arbiter record names it yet"]
    snapshot.take(record(2.0, ("c1",)))
    snapshot.take(record(9.0, ("s1",), subject="medic1-2", text="supplies for medic1: s1"))
    lines = view.why_lines(snapshot, "c1")
    assert lines[0] == ("why c1 at 2.0 s (team revision 2, request, human request): "
                        "human request medic1-1 (carry for medic1): c1")
    assert lines[1:] == ["  c1: utility 2, lambda 40 s, 12.5 % energy", "  s1: not feasible: capacity 0 < 1"]


def test_a_session_sends_a_request_on_the_persons_key_and_shows_each_reply_to_it():
    clock = LockstepClock()
    bus = InMemoryBus(clock=clock)
    lines: list[str] = []
    session = OperatorSession(bus, "alice", lines.append, constants=CONSTANTS, clock=clock, zones=("west",))
    sent: list[HumanRequest] = []
    bus.subscribe(keys.ALL_HUMAN_REQUESTS, lambda key, r: sent.append(r))
    bus.publish(keys.robot_state("c1"), RobotState(
        robot_id="c1", kind="carrier", team="t", stamp_s=0.0, x_m=0.0, y_m=0.0, z_m=0.0, vx_m_s=0.0, vy_m_s=0.0,
        energy_fraction=1.0, body_mode="holding", operator_mode="", need="", task="", load=0, award=None, rounds=0))
    bus.publish(keys.human_state("medic1"), person())
    bus.pump()
    assert session.execute("request medic1 scout zone nowhere") == BAD and sent == []
    assert lines[-1] == "request: unknown zone 'nowhere' (zones of this mission: west)"
    assert session.execute("request medic1 carry victim 2") == DONE
    bus.pump()
    (request,) = sent
    assert request.human_id == "medic1" and request.kind == "carry" and request.victim == 2
    assert lines[-1] == f"sent request medic1 carry victim 2 ({request.request_id})"
    bus.publish(keys.human_reply("medic1"), RequestStatus(request_id=request.request_id, human_id="medic1",
                                                          status="refused", reason="victim 2 needs a medic first"))
    bus.publish(keys.human_reply("medic1"), RequestStatus(request_id="someone-else", human_id="medic1",
                                                          status="accepted"))
    bus.pump()
    assert lines[-1] == f"{request.request_id} for medic1: refused: victim 2 needs a medic first"
    bus.publish(keys.ARBITER, record(4.0, ("c1",)))
    bus.pump()
    assert session.execute("why c1") == DONE
    assert lines[-3].startswith("why c1 at 4.0 s")


def test_a_request_line_before_any_persons_state_waits_for_one_then_is_sent():
    clock = LockstepClock()
    bus = InMemoryBus(clock=clock)
    lines: list[str] = []
    session = OperatorSession(bus, "alice", lines.append, constants=CONSTANTS, clock=clock)
    sent: list[HumanRequest] = []
    bus.subscribe(keys.ALL_HUMAN_REQUESTS, lambda key, r: sent.append(r))
    bus.publish(keys.human_state("medic1"), person())  # on its way: not yet taken in by the console
    assert not session.snapshot.people
    assert session.execute("request medic1 supplies units 2") == DONE  # the first line of a script, say
    bus.pump()
    assert [(r.human_id, r.kind, r.units) for r in sent] == [("medic1", "supplies", 2)]
    # a mission without people: the line still waits only so long, then is refused in one line
    lonely = OperatorSession(InMemoryBus(clock=clock), "alice", lines.append, constants=CONSTANTS, clock=clock)
    assert lonely.execute("request medic1 supplies") == BAD
    assert lines[-1].startswith("request: unknown person 'medic1' (no person seen yet")
