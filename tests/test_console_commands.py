"""The console's command language: every command, every bad input, and completion (pure functions)."""

import pytest

from hrt.messages import Command
from human_interface.commands import (
    COMMAND_NAMES, EXPECT_MODES, Expect, Order, ParseError, Quit, Roster, ShowHelp, ShowLog, ShowMap, ShowStatus,
    ShowTree, Wait, complete, help_text, mode_matches, parse,
)
from console_harness import CONSTANTS

ROSTER = Roster({"c1": "carrier", "c2": "carrier", "o1": "observer"})


def p(line, roster=ROSTER, constants=CONSTANTS):
    return parse(line, roster, constants)


@pytest.mark.parametrize("verb", ["pause", "resume", "abort", "estop", "release"])
@pytest.mark.parametrize("target", ["c1", "o1", "carrier", "observer", "all"])
def test_orders_with_a_target(verb, target):
    assert p(f"{verb} {target}") == Order(verb, target)


def test_goto_and_return():
    assert p("goto c1 10 20.5") == Order("goto", "c1", x_m=10.0, y_m=20.5)
    assert p("goto all -0 80") == Order("goto", "all", x_m=0.0, y_m=80.0)  # the area's edges are inside
    assert p("return o1") == Order("return", "o1", place="shelter")
    assert p("return carrier charger") == Order("return", "carrier", place="charger")
    assert p("RETURN c2 Shelter") == Order("return", "c2", place="shelter")


def test_an_order_becomes_the_bus_command_with_operator_and_id():
    message = p("goto c1 10 20").message("op-1", "alice")
    assert message == Command(command_id="op-1", verb="goto", target="c1", operator="alice", x_m=10.0, y_m=20.0)
    assert p("return c1 charger").message("x", "bob").place == "charger"


def test_views_and_script_lines():
    assert p("tree c1") == ShowTree("c1")
    assert p("status o1") == ShowStatus("o1")
    assert p("map") == ShowMap()
    assert p("log") == ShowLog(10)
    assert p("log 3") == ShowLog(3)
    assert p("help") == ShowHelp("")
    assert p("help goto") == ShowHelp("goto")
    assert p("wait 1.5") == Wait(1.5)
    assert p("expect c1 paused") == Expect("c1", "paused", 0.0)
    assert p("expect c1 holding within 2") == Expect("c1", "holding", 2.0)
    assert p("quit") == Quit()


def test_blank_lines_and_comments_mean_nothing():
    assert p("") is None
    assert p("   ") is None
    assert p("# pause all") is None
    assert p("pause c1   # the first carrier") == Order("pause", "c1")


BAD = [
    ("fly c1", "unknown command 'fly'"),
    ("pause", "pause: expected `pause TARGET`, got 0 arguments"),
    ("pause c1 c2", "pause: expected `pause TARGET`, got 2 arguments"),
    ("pause r9", "unknown robot or kind 'r9' (robots: c1, c2, o1; kinds: carrier, observer; or all)"),
    ("pause supplier", "no robot of kind 'supplier' is known (kinds present: carrier, observer)"),
    ("goto c1 10", "goto: expected `goto TARGET X Y`, got 2 arguments"),
    ("goto c1 ten 20", "goto: X must be a number, got 'ten'"),
    ("goto c1 10 nan", "goto: Y must be a finite number, got 'nan'"),
    ("goto c1 10 inf", "goto: Y must be a finite number, got 'inf'"),
    ("goto c1 1_0 20", "goto: X must be a number in plain digits, got '1_0'"),
    ("goto c1 \uff11 20", "goto: X must be a number in plain digits, got '\uff11'"),  # a full-width 1
    ("log \u0663", "log: N must be a whole number from 1 to 1000, got '\u0663'"),  # an Arabic-Indic 3
    ("goto c1 500 5", "goto: (500, 5) is outside the mission area x 0..100, y 0..80"),
    ("goto c1 50 -1", "goto: (50, -1) is outside the mission area x 0..100, y 0..80"),
    ("return c1 home", "return: unknown place 'home' (shelter or charger)"),
    ("return c1 shelter now", "return: expected `return TARGET [shelter|charger]`, got 3 arguments"),
    ("tree", "tree: expected `tree ROBOT`, got 0 arguments"),
    ("tree carrier", "unknown robot 'carrier' (robots: c1, c2, o1)"),
    ("status r9", "unknown robot 'r9' (robots: c1, c2, o1)"),
    ("map big", "map: expected `map`, got 1 argument"),
    ("log 0", "log: N must be a whole number from 1 to 1000, got '0'"),
    ("log many", "log: N must be a whole number from 1 to 1000, got 'many'"),
    ("log -3", "log: N must be a whole number from 1 to 1000, got '-3'"),
    ("help fly", "help: unknown command 'fly'"),
    ("wait", "wait: expected `wait S`, got 0 arguments"),
    ("wait 0", "wait: S must be more than 0 and at most 3600 seconds, got '0'"),
    ("wait -1", "wait: S must be more than 0 and at most 3600 seconds, got '-1'"),
    ("wait 1e9", "wait: S must be more than 0 and at most 3600 seconds, got '1e9'"),
    ("wait soon", "wait: S must be a number, got 'soon'"),
    ("expect c1", "expect: expected `expect ROBOT MODE [within S]`, got 1 argument"),
    ("expect c1 flying", "expect: unknown mode 'flying'"),
    ("expect r9 paused", "unknown robot 'r9'"),
    ("expect c1 paused in 2", "expect: expected `within S` after the mode, got 'in'"),
    ("expect c1 paused within", "expect: expected `expect ROBOT MODE [within S]`, got 3 arguments"),
    ("expect c1 paused within 0", "expect: within S must be more than 0"),
    ("quit now", "quit: expected `quit`, got 1 argument"),
    ('pause "c1', "cannot read the line: No closing quotation"),
]


@pytest.mark.parametrize("line, message", BAD)
def test_every_bad_input_gets_one_line_naming_the_problem(line, message):
    result = p(line)
    assert isinstance(result, ParseError)
    assert result.message.startswith(message)
    assert "\n" not in result.message


def test_with_no_robot_known_orders_and_views_say_so():
    empty = Roster({})
    assert p("pause all", empty).message == "no robot is known yet: nothing to command (is the mission running?)"
    assert p("pause c1", empty).message.startswith("unknown robot or kind 'c1': no robot is known yet")
    assert p("tree c1", empty).message.startswith("unknown robot 'c1': no robot is known yet")


def test_goto_is_checked_by_the_robots_when_the_area_is_not_known():
    assert p("goto c1 500 5", constants=None) == Order("goto", "c1", x_m=500.0, y_m=5.0)


def test_expect_modes_match_operator_or_body_mode():
    assert mode_matches("paused", "paused", "holding")
    assert mode_matches("holding", "paused", "holding")
    assert mode_matches("free", "", "moving")
    assert not mode_matches("free", "goto", "moving")
    assert not mode_matches("paused", "", "holding")
    assert set(EXPECT_MODES) >= {"free", "paused", "estop", "stopped", "moving"}


def test_completion_of_command_names():
    assert complete("", ROSTER) == list(COMMAND_NAMES)
    assert complete("p", ROSTER) == ["pause"]
    assert complete("re", ROSTER) == ["resume", "return", "release", "request"]
    assert complete("e", ROSTER) == ["estop", "expect"]
    assert complete("zz", ROSTER) == []


def test_completion_of_targets_robots_places_modes_and_topics():
    assert complete("pause ", ROSTER) == ["c1", "c2", "o1", "carrier", "observer", "all"]
    assert complete("estop c", ROSTER) == ["c1", "c2", "carrier"]
    assert complete("goto a", ROSTER) == ["all"]
    assert complete("return c1 ", ROSTER) == ["shelter", "charger"]
    assert complete("return c1 ch", ROSTER) == ["charger"]
    assert complete("tree ", ROSTER) == ["c1", "c2", "o1"]  # robots only, no kinds
    assert complete("status o", ROSTER) == ["o1"]
    assert complete("expect c1 pa", ROSTER) == ["paused"]
    assert complete("expect c1 paused ", ROSTER) == ["within"]
    assert complete("help go", ROSTER) == ["goto"]
    assert complete("goto c1 ", ROSTER) == []  # a number goes there
    assert complete("map ", ROSTER) == []
    assert complete("pause ", Roster({})) == ["all"]


def test_help_lists_every_command_and_the_stop_all_key():
    lines = help_text()
    for name in COMMAND_NAMES:
        assert any(line.startswith(name) for line in lines), name
    assert "Ctrl-X" in lines[-1]
    assert help_text("goto") == ["goto TARGET X Y: go to (X, Y) metres in the mission area, then hold there"]
