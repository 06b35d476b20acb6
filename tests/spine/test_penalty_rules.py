"""The penalty rules on scripted observations (no physics): each penalty called, and a near miss."""

import math

import pytest

from field_server.referee import PenaltyReferee, RefereeObservation, RefereeParams, RobotObservation
from spl.penalties import DEFAULT_REFEREE_CONFIG, load_referee_config

DT = 0.01
GOALS = {"blue": "blue", "red": "yellow"}


def run(script, seconds, referee=None, state="playing"):
    """Feed `script(t) -> (robots, contacts, ball_contacts, ball)` to a referee; the calls with their times."""
    ref = referee or PenaltyReferee()
    calls = []
    for i in range(round(seconds / DT) + 1):
        t = round(i * DT, 6)
        robots, contacts, ball_contacts, ball = script(t)
        obs = RefereeObservation(sim_time=t, state=state, ball_x=ball[0], ball_y=ball[1], robots=robots, contacts=contacts,
                                 ball_contacts=ball_contacts, defended_goal=GOALS)
        calls += ref.observe(obs)
    return calls


def robot(key, x, y, theta=0.0, **kw):
    team, player = key.split("-")
    return RobotObservation(team=team, player=int(player), x=x, y=y, theta=theta, **kw)


FAR_BALL = (2500.0, 1800.0)


def test_the_shipped_parameter_file_loads_and_matches_the_defaults():
    params = RefereeParams.from_config(load_referee_config(DEFAULT_REFEREE_CONFIG))
    assert params == RefereeParams()


@pytest.mark.parametrize("bad, words", [
    ({"player_pushing": {"secondz": 1.0}}, "player_pushing.secondz"),
    ({"pushing": {}}, "unknown referee section"),
    ({"ball_holding": {"seconds": -1}}, "non-negative"),
    ({"ball_holding": {"enabled": 1}}, "true or false"),
])
def test_bad_parameters_are_refused_by_name(bad, words):
    with pytest.raises(ValueError, match=words):
        RefereeParams.from_config(bad)


# ---- player pushing ------------------------------------------------------------------------------
def pushing_script(push_seconds, victim_walks=0.0, victim_falls_at=None):
    def script(t):
        pushing = t < push_seconds
        a = robot("blue-3", 0.0, 0.0, walk_vx=150.0 if pushing else 0.0, push_force=250.0 if pushing else 2.0, vx=20.0)
        b = robot("red-2", 200.0, 0.0, math.pi, walk_vx=-victim_walks, push_force=250.0 if pushing else 2.0,
                  fallen=victim_falls_at is not None and t >= victim_falls_at)
        contacts = [("blue-3", "red-2")] if pushing and (int(t * 100) % 7 != 0) else []  # contacts flicker
        return [a, b], contacts, [], FAR_BALL
    return script


def test_sustained_pushing_is_called_on_the_pusher_only():
    calls = run(pushing_script(3.0), 3.0)
    assert [(c.penalty, c.team, c.player) for c in calls] == [("player_pushing", "blue", 3)]
    c = calls[0]
    assert c.sim_time == pytest.approx(2.0, abs=0.03) and c.duration >= 2.0
    assert (c.other_team, c.other_player, c.other_x) == ("red", 2, 200.0) and c.value == 250.0
    assert "blue-3 walked into red-2" in c.evidence


def test_a_short_push_is_no_pushing():
    assert run(pushing_script(1.8), 4.0) == []


def test_pushing_an_opponent_over_is_called_at_once():
    calls = run(pushing_script(3.0, victim_falls_at=0.8), 1.0)
    assert [(c.penalty, c.team, c.player) for c in calls] == [("player_pushing", "blue", 3)]
    assert calls[0].sim_time == pytest.approx(0.8, abs=0.011) and "pushed it over" in calls[0].evidence


def test_an_opponent_falling_at_first_touch_is_no_pushing():
    assert run(pushing_script(3.0, victim_falls_at=0.2), 1.0) == []


def test_two_robots_walking_into_each_other_alike_is_no_pushing():
    assert run(pushing_script(5.0, victim_walks=140.0), 5.0) == []


def test_teammates_do_not_push_each_other():
    def script(t):
        a = robot("blue-3", 0.0, 0.0, walk_vx=150.0, push_force=250.0)
        b = robot("blue-2", 200.0, 0.0, math.pi)
        return [a, b], [("blue-3", "blue-2")], [], FAR_BALL
    assert run(script, 4.0) == []


# ---- illegal defender ------------------------------------------------------------------------------
def defender_script(x, player=2, seconds_inside=10.0):
    def script(t):
        inside = t < seconds_inside
        return [robot(f"blue-{player}", x if inside else -1500.0, 500.0)], [], [], FAR_BALL
    return script


def test_a_field_player_in_its_own_penalty_area_is_an_illegal_defender():
    calls = run(defender_script(-2600.0), 1.0)
    assert [(c.penalty, c.team, c.player) for c in calls] == [("illegal_defender", "blue", 2)]
    assert calls[0].sim_time == pytest.approx(0.5, abs=0.011) and "blue goal" in calls[0].evidence


def test_just_in_front_of_the_penalty_area_is_legal():
    assert run(defender_script(-2390.0), 3.0) == []  # the area ends 600 mm in front of the goal line


def test_a_brief_visit_to_the_penalty_area_is_legal():
    assert run(defender_script(-2600.0, seconds_inside=0.4), 3.0) == []


def test_the_goalkeeper_may_be_in_its_penalty_area():
    assert run(defender_script(-2800.0, player=1), 3.0) == []


def test_the_opponents_penalty_area_is_no_illegal_defence():
    assert run(defender_script(2600.0), 3.0) == []


# ---- leaving the field --------------------------------------------------------------------------------
def leaving_script(y):
    return lambda t: ([robot("red-4", 1000.0, y)], [], [], FAR_BALL)


def test_a_robot_wholly_beyond_the_lines_has_left_the_field():
    calls = run(leaving_script(2000.0 + 25.0 + 260.0), 1.0)
    assert [(c.penalty, c.team, c.player) for c in calls] == [("leaving_the_field", "red", 4)]
    assert calls[0].value == pytest.approx(260.0) and calls[0].sim_time == pytest.approx(0.3, abs=0.011)


def test_a_robot_on_the_sideline_has_not_left_the_field():
    assert run(leaving_script(2000.0 + 25.0 + 240.0), 2.0) == []


# ---- ball holding -------------------------------------------------------------------------------------
def holding_script(hold_seconds, player=4, x=0.0, ball_rel=(60.0, 0.0), contact=False, walk=0.0):
    def script(t):
        holding = t < hold_seconds
        ball = (x + ball_rel[0], ball_rel[1]) if holding else (x + 600.0, 0.0)
        return [robot(f"blue-{player}", x, 0.0, walk_vx=walk)], [], [f"blue-{player}"] if contact and holding else [], ball
    return script


def test_the_ball_kept_between_the_legs_is_ball_holding():
    calls = run(holding_script(5.0), 4.0)
    assert [(c.penalty, c.team, c.player) for c in calls] == [("ball_holding", "blue", 4)]
    assert calls[0].sim_time == pytest.approx(3.0, abs=0.011) and "between its legs" in calls[0].evidence


def test_the_ball_kept_against_the_robot_is_ball_holding():
    calls = run(holding_script(5.0, ball_rel=(140.0, 40.0), contact=True, walk=100.0), 4.0)
    assert [c.penalty for c in calls] == ["ball_holding"] and "against it" in calls[0].evidence


def test_a_ball_resting_against_a_standing_robot_is_not_kept():
    assert run(holding_script(10.0, ball_rel=(140.0, 40.0), contact=True, walk=0.0), 5.0) == []


def test_the_ball_in_front_of_the_feet_is_no_holding():
    assert run(holding_script(10.0, ball_rel=(145.0, 50.0)), 5.0) == []  # the kick engine's spot


def test_a_ball_kept_for_less_than_the_limit_is_no_holding():
    assert run(holding_script(2.9), 5.0) == []


def test_the_goalkeeper_may_hold_the_ball_in_its_penalty_area():
    assert run(holding_script(5.0, player=1, x=-2800.0), 5.0) == []
    assert [c.penalty for c in run(holding_script(5.0, player=1, x=-1000.0), 5.0)] == ["ball_holding"]


# ---- inactive player ---------------------------------------------------------------------------------
def test_a_robot_lying_without_getting_up_is_inactive():
    def script(t):
        return [robot("red-3", 0.0, 0.0, fallen=True, getting_up=False)], [], [], FAR_BALL
    calls = run(script, 11.0)
    assert [(c.penalty, c.player) for c in calls] == [("inactive_player", 3)] and calls[0].sim_time == pytest.approx(10.0, abs=0.011)


def test_a_fallen_robot_getting_up_is_not_inactive():
    def script(t):
        return [robot("red-3", 0.0, 0.0, fallen=True, getting_up=t % 6.0 > 2.0)], [], [], FAR_BALL
    assert run(script, 20.0) == []


def test_a_robot_standing_still_near_the_ball_is_inactive():
    def script(t):
        return [robot("red-2", 0.0, 0.0)], [], [], (800.0, 0.0)
    calls = run(script, 16.0)
    assert [(c.penalty, c.player) for c in calls] == [("inactive_player", 2)] and calls[0].value == 800.0


def test_standing_still_far_from_the_ball_or_moving_is_not_inactive():
    assert run(lambda t: ([robot("red-2", 0.0, 0.0)], [], [], (1200.0, 0.0)), 20.0) == []
    assert run(lambda t: ([robot("red-2", 0.0, 0.0, vx=30.0 if int(t) % 10 == 0 else 0.0)], [], [], (800.0, 0.0)), 20.0) == []


# ---- request for pickup ------------------------------------------------------------------------------
def falling_script(fall_times):
    def script(t):
        falls = sum(1 for f in fall_times if t >= f)
        return [robot("blue-2", 0.0, 0.0, falls=falls)], [], [], FAR_BALL
    return script


def test_a_robot_that_keeps_falling_is_taken_out():
    calls = run(falling_script([1.0, 10.0, 20.0]), 21.0)
    assert [(c.penalty, c.player) for c in calls] == [("request_for_pickup", 2)]
    assert calls[0].sim_time == pytest.approx(20.0, abs=0.011) and "fell 3 times" in calls[0].evidence


def test_falls_spread_over_time_are_no_pickup():
    assert run(falling_script([1.0, 20.0, 40.0]), 41.0) == []


# ---- when the referee looks --------------------------------------------------------------------------
def test_nothing_is_called_outside_playing_or_on_penalized_robots():
    assert run(defender_script(-2600.0), 3.0, state="ready") == []
    assert run(lambda t: ([robot("blue-2", -2600.0, 0.0, penalized=True)], [], [], FAR_BALL), 3.0) == []


def test_a_robot_is_called_once_until_it_has_been_taken_off():
    calls = run(defender_script(-2600.0), 4.0)
    assert len(calls) == 1
