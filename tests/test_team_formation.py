"""Team formation on hand-made rosters, the teams written out."""

from hrt.capabilities import RobotKind
from hrt.team_formation import Candidate, form_teams, sees_whole_area
from hrt.world import Rect

AREA = Rect(x_min_m=-10.0, x_max_m=10.0, y_min_m=20.0, y_max_m=40.0)
ROSTER = [
    Candidate("c000", RobotKind.CARRIER, 1.5, 0.0, 0.0),
    Candidate("c001", RobotKind.CARRIER, 1.5, 2.0, 0.0),
    Candidate("o000", RobotKind.OBSERVER, 500.0, 4.0, 0.0),
]


def test_cooperating_robots_form_one_team_and_split_the_area():
    a = form_teams(ROSTER, cooperative=True, rescue_area=AREA)
    assert [(m.robot_id, m.team, m.strip_index, m.strip_count) for m in a.members] == [
        ("c000", "all", 0, 3), ("c001", "all", 1, 3), ("o000", "all", 2, 3)]
    assert [m.sees_whole_area for m in a.members] == [False, False, True]


def test_robots_that_do_not_cooperate_form_one_team_per_kind():
    a = form_teams(ROSTER, cooperative=False, rescue_area=AREA)
    assert [(m.robot_id, m.team, m.strip_index, m.strip_count) for m in a.members] == [
        ("c000", "carrier", 0, 2), ("c001", "carrier", 1, 2), ("o000", "observer", 0, 1)]
    assert [m.robot_id for m in a.team_of("carrier")] == ["c000", "c001"]
    assert a.member("nobody") is None


def test_seeing_the_whole_area_means_reaching_its_farthest_corner():
    # from (0, 0) the farthest corner of AREA is (+-10, 40): sqrt(100 + 1600) = 41.23 m
    assert sees_whole_area(41.24, 0.0, 0.0, AREA)
    assert not sees_whole_area(41.22, 0.0, 0.0, AREA)


def test_an_assignment_answers_who_is_where_as_a_scan_of_its_members_would():
    from hrt.messages import TeamAssignment, TeamMember

    def member(robot_id, team):
        return TeamMember(robot_id, "carrier", team, 0, 1, False)

    members = (member("c0", "a"), member("c1", "b"), member("c2", "a"), member("c1", "c"))
    assignment = TeamAssignment(members)
    assert assignment.member("c1") == members[1]  # the first of that id, as the scan found it
    assert assignment.member("nobody") is None
    assert assignment.team_of("a") == (members[0], members[2])  # in the members' order
    assert assignment.team_of("nowhere") == ()
    assert assignment == TeamAssignment(members)  # the index is not part of the message
