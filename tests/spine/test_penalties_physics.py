"""The penalty rules on the PyBullet field and in the headless simulator's light world (the same
referee code on both): scripted robots commit a foul, or nearly do."""

import math

import numpy as np
import pytest

from field_server.light_world import LightWorld
from field_server.referee import PenaltyReferee
from field_server.world import FieldWorld, WalkNoise

GOALS = {"blue": "blue", "red": "yellow"}
EVERY = 5
"""ticks between observations, as in the field server"""


@pytest.fixture(params=["pybullet", "light"])
def world(request):
    w = FieldWorld(np.random.default_rng(0)) if request.param == "pybullet" else LightWorld(np.random.default_rng(0))
    yield w
    w.close()


def exact():
    return WalkNoise(sigma_v=0.0, sigma_omega=0.0, odometry_sigma=0.0)


def play(w, ticks, commands, ball=None):
    """Step the world with `commands(tick) -> {robot: (vx, vy, omega)}`; the referee's calls
    (`play.touching`: the ticks on which robots touched)."""
    ref = PenaltyReferee()
    calls = []
    play.touching = 0
    if ball is not None:
        w.place_ball(*ball)
    for tick in range(ticks):
        for key, (vx, vy, om) in commands(tick).items():
            w.set_command(key, vx, vy, om, None, False)
        w.step()
        play.touching += bool(w.robot_contacts())
        if tick % EVERY == 0:
            calls += ref.observe(w.referee_observation("playing", GOALS))
    return calls


def test_walking_into_a_standing_opponent_is_pushing(world):
    world.add_robot("blue", 3, -500.0, 0.0, 0.0, exact())
    world.add_robot("red", 2, -250.0, 0.0, math.pi, exact())
    calls = play(world, 400, lambda t: {"blue-3": (200.0, 0.0, 0.0), "red-2": (0.0, 0.0, 0.0)}, ball=(2000.0, 1500.0))
    assert [(c.penalty, c.team, c.player, c.other_team, c.other_player) for c in calls] == [("player_pushing", "blue", 3, "red", 2)]
    assert calls[0].value >= 60.0 and calls[0].duration >= 0.3


def test_a_short_bump_is_no_pushing(world):
    world.add_robot("blue", 3, -500.0, 0.0, 0.0, exact())
    world.add_robot("red", 2, -250.0, 0.0, math.pi, exact())
    # contact from about 0.55 s, back off at 0.9 s: the opponent stays up
    calls = play(world, 400, lambda t: {"blue-3": (200.0 if t < 90 else -150.0, 0.0, 0.0), "red-2": (0.0, 0.0, 0.0)}, ball=(2000.0, 1500.0))
    assert calls == [] and not world.robots["red-2"].fallen
    assert play.touching >= 30  # they did touch, for a third of a second and more


@pytest.mark.parametrize("stop_x, called", [(-2700.0, True), (-2250.0, False)])
def test_a_field_player_walking_into_its_penalty_area(world, stop_x, called):
    world.add_robot("blue", 2, -1900.0, 0.0, math.pi, exact())

    def commands(t):
        x = world.robot_pose("blue-2")[0]
        return {"blue-2": (200.0 if x > stop_x else 0.0, 0.0, 0.0)}
    calls = play(world, 700, commands, ball=(2000.0, 1500.0))
    assert [(c.penalty, c.player) for c in calls] == ([("illegal_defender", 2)] if called else [])
    if called:
        assert calls[0].x < -2400.0


@pytest.mark.parametrize("stop_y, called", [(2400.0, True), (2150.0, False)])
def test_walking_off_the_field(world, stop_y, called):
    world.add_robot("red", 4, 1000.0, 1700.0, math.pi / 2, exact())

    def commands(t):
        y = world.robot_pose("red-4")[1]
        return {"red-4": (200.0 if y < stop_y else 0.0, 0.0, 0.0)}
    calls = play(world, 600, commands, ball=(0.0, 0.0))
    assert [(c.penalty, c.player) for c in calls] == ([("leaving_the_field", 4)] if called else [])


@pytest.mark.parametrize("ball_x, called", [(800.0, True), (1200.0, False)])
def test_standing_still_near_the_ball(world, ball_x, called):
    world.add_robot("red", 3, 0.0, 0.0, 0.0, exact())
    calls = play(world, 1600, lambda t: {"red-3": (0.0, 0.0, 0.0)}, ball=(ball_x, 0.0))
    assert [(c.penalty, c.player) for c in calls] == ([("inactive_player", 3)] if called else [])
    if called:
        assert calls[0].sim_time == pytest.approx(15.0, abs=0.1)


@pytest.mark.parametrize("walk_seconds, called", [(6.0, True), (2.0, False)])
def test_walking_with_the_ball_against_the_body(world, walk_seconds, called):
    world.add_robot("blue", 3, -1000.0, 0.0, 0.0, exact())

    def commands(t):
        return {"blue-3": (120.0 if t * 0.01 < walk_seconds else 0.0, 0.0, 0.0)}
    calls = play(world, 700, commands, ball=(-850.0, 0.0))
    assert [(c.penalty, c.player) for c in calls] == ([("ball_holding", 3)] if called else [])
    if called:
        assert calls[0].sim_time == pytest.approx(3.3, abs=0.3) and "against it" in calls[0].evidence
