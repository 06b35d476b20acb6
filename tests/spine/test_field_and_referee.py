from collections import Counter

from field_server.referee import AutoReferee
from spl.field import SPL_2011


def test_field_has_the_reports_ambiguity_counts():
    assert len(SPL_2011.lines) == 11
    assert len(SPL_2011.intersections) == 16
    assert Counter(i.kind for i in SPL_2011.intersections) == {"L": 8, "T": 6, "X": 2}
    assert len(SPL_2011.goal_posts) == 4
    left, right = SPL_2011.posts_of("yellow")
    assert abs(left.y - right.y) == SPL_2011.goal_width and left.y > 0  # facing +x, left is +y


def test_goal_needs_the_whole_ball_over_the_line_between_the_posts():
    g = SPL_2011
    edge = g.half_length + g.line_width / 2 + g.ball_radius
    assert g.ball_in_goal(edge + 1, 0) == "yellow"
    assert g.ball_in_goal(edge - 1, 0) is None  # touching the line: no goal
    assert g.ball_in_goal(-(edge + 1), 300) == "blue"
    assert g.ball_in_goal(edge + 1, g.goal_width / 2 + 10) is None  # beside the post


def test_out_of_field():
    g = SPL_2011
    m = g.line_width / 2 + g.ball_radius
    assert g.ball_out(0, g.half_width + m + 1) == "sideline"
    assert g.ball_out(0, g.half_width + m - 1) is None
    assert g.ball_out(g.half_length + m + 1, 1500) == "goal_line"
    assert g.ball_out(g.half_length + m + 1, 0) is None  # that is a goal


def test_referee_reports_once_until_the_ball_is_placed():
    ref = AutoReferee()
    ref.touched("red", 4)
    assert ref.observe(0, 0, 1.0) == []
    ev = ref.observe(-3200, 100, 2.0)
    assert len(ev) == 1 and ev[0].kind == "goal" and ev[0].goal_colour == "blue"
    assert (ev[0].last_touch_team, ev[0].last_touch_player) == ("red", 4)
    assert ref.observe(-3210, 100, 2.01) == []
    ref.ball_placed()
    ev = ref.observe(1000, 2200, 3.0)
    assert len(ev) == 1 and ev[0].kind == "ball_out" and ev[0].out_side == "sideline"
    assert ev[0].last_touch_team == ""  # placement clears the last touch
