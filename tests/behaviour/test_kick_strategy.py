"""The kick region (Table 3, Figure 10), Table 4's kicks and Algorithm 2 (report section 7.1)."""

import math

import pytest

from agent.behaviour.parameters import SoccerParams
from agent.behaviour.strategy import (
    KICK_NAMES,
    AttackFrame,
    KickRegion,
    choose_kick,
    evaluate_kicks,
    goal_gaps,
    heading_error,
    kick_options,
)
from spl.field import SPL_2011

P = SoccerParams()
L = SPL_2011.half_length


def all_verdicts(ball, heading_deg, opponents, theta_var=0.0004):
    region = KickRegion(P, opponents=opponents)
    kicks = kick_options(ball, math.radians(heading_deg), opponents, P, region)
    return evaluate_kicks(ball, kicks, heading_error(theta_var, P), region, stop_at_first=False)


def test_figure_11_a_robot_in_front_of_the_goal_with_the_keeper_in_it():
    # the ball 1.4 m in front of the goal, the robot facing the goal line, the keeper in the goal on the ball's line
    v = all_verdicts((1600.0, 300.0), 0.0, [(2800.0, 300.0)])
    assert [x.kick.name for x in v] == list(KICK_NAMES)
    assert v[0].valid, v[0]
    assert not v[2].valid and v[2].reason == "towards an opponent"
    assert not v[5].valid and v[5].reason == "towards an opponent"
    for i in (3, 4, 6, 7, 9):
        assert not v[i].valid and v[i].reason != "towards an opponent", (i, v[i])
    assert v[8].valid and v[10].valid
    # Algorithm 2 takes kick 0 and evaluates no further
    region = KickRegion(P, opponents=[(2800.0, 300.0)])
    first = evaluate_kicks((1600.0, 300.0), kick_options((1600.0, 300.0), 0.0, [(2800.0, 300.0)], P, region),
                           heading_error(0.0004, P), region)
    assert len(first) == 1 and choose_kick(first).kick.name == "large_gap"


def test_the_large_gap_is_on_the_side_away_from_the_keeper():
    region = KickRegion(P)
    large, small = goal_gaps((1500.0, 0.0), [(2850.0, 250.0)], P, region)
    assert large < 0.0 < small  # keeper on the left: the larger gap is to the right
    # no keeper: the centre of the goal, and just inside the near post
    large, small = goal_gaps((1500.0, 600.0), [], P, region)
    assert large == pytest.approx(math.atan2(-600.0, L - 1500.0))
    assert small == pytest.approx(math.atan2(region.mouth_y - 600.0, L - 1500.0))


def test_a_kick_that_scores_is_valid_and_one_beside_the_post_is_not():
    region = KickRegion(P)
    assert region.check((2000.0, 0.0), (3500.0, 100.0)).valid
    assert not region.check((2000.0, 0.0), (3500.0, 900.0)).valid


def test_sideline_strip_funnel_and_opening_angle():
    region = KickRegion(P)
    start = (-1000.0, 0.0)
    assert region.check(start, (500.0, 0.0)).valid
    assert region.check(start, (0.0, 1900.0)).reason == "into the sideline strip"
    assert region.check(start, (-1100.0, 500.0)).reason == "not forward enough (opening angle)"
    # near the goal the funnel is narrow: a kick ending 1.5 m to the side there is outside it
    assert region.check((1000.0, 0.0), (2500.0, 1500.0)).reason == "outside the funnel towards the goal"


def test_no_kick_ends_in_front_of_the_own_goal():
    region = KickRegion(P)
    assert region.check((-2700.0, 1200.0), (-2600.0, 200.0)).reason == "ends in front of the own goal"


def test_inside_the_shooting_radius_only_goals_are_valid():
    region = KickRegion(P)
    assert not region.check((2400.0, 300.0), (2900.0, 300.0)).valid  # a pass in front of the goal
    assert region.check((2400.0, 300.0), (3200.0, 100.0)).valid      # a shot


def test_from_a_corner_the_area_in_front_of_the_goal_is_valid():
    region = KickRegion(P)
    corner = (2700.0, 1600.0)
    assert region.in_corner(corner)
    assert region.check(corner, (2500.0, 200.0)).valid  # a cross, though it goes backwards
    assert not KickRegion(P).check((0.0, 1600.0), (-200.0, 200.0)).valid


def test_kicks_through_or_stopping_near_an_opponent_are_invalid():
    region = KickRegion(P, opponents=[(700.0, 0.0)])
    assert region.check((0.0, 0.0), (1500.0, 0.0)).reason == "towards an opponent"    # through it
    assert region.check((0.0, 0.0), (600.0, 100.0)).reason == "towards an opponent"   # stops at it
    assert region.check((0.0, 0.0), (1400.0, 900.0)).valid


def test_uncertain_heading_invalidates_a_kick_valid_when_certain():
    # a medium straight kick near the funnel's edge: fine with a good heading, not with 20 deg doubt
    certain = all_verdicts((-1500.0, 1000.0), 0.0, [], theta_var=0.0)
    doubtful = all_verdicts((-1500.0, 1000.0), 0.0, [], theta_var=math.radians(20.0) ** 2)
    assert certain[5].kick.name == "medium_straight"
    assert certain[5].valid and not doubtful[5].valid


def test_attack_frame_round_trip_for_the_team_attacking_minus_x():
    f = AttackFrame(-1)
    assert f.point(1000.0, 200.0) == (-1000.0, -200.0)
    assert f.field_point(*f.point(1000.0, 200.0)) == (1000.0, 200.0)
    assert f.angle(0.0) == pytest.approx(-math.pi) or f.angle(0.0) == pytest.approx(math.pi)


def test_spl_view_kick_region_draws_figure_11(tmp_path, capsys):
    import json

    from tools import view

    out = tmp_path / "fig11.png"
    assert view.command(["kick-region", "--x", "1600", "--y", "300", "--keeper", "2800,300", "--out", str(out)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["chosen"] == "large_gap"
    assert [k["valid"] for k in result["kicks"]] == [True, False, False, False, False, False, False, False, True, False, True]
    assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert view.command(["kick-region", "--x", "1600", "--y", "300", "--keeper", "28,a", "--out", str(out)]) == 2
    assert "expected X,Y" in capsys.readouterr().err


def test_a_gap_kick_from_far_out_is_long_enough_to_cross_the_goal_line():
    # 3.6 m from the goal centre: the long distance (3.5 m) would stop short of the line
    ball = (-500.0, 800.0)
    region = KickRegion(P)
    kicks = kick_options(ball, 0.0, [], P, region)
    large = kicks[0]
    to_line = (L - ball[0]) / math.cos(large.heading)
    assert large.distance > to_line and large.distance <= P.kick_max_distance
    assert region.scores(ball, (ball[0] + large.distance * math.cos(large.heading), ball[1] + large.distance * math.sin(large.heading)))
    # near the goal the gap kicks keep the long distance; the other kicks keep theirs
    near = kick_options((1600.0, 300.0), 0.0, [], P, region)
    assert near[0].distance == near[1].distance == P.long_distance
    assert [k.distance for k in near[2:]] == [P.long_distance] * 3 + [P.medium_distance] * 3 + [P.short_distance] * 3
