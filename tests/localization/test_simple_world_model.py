"""The simple world model's landmark fit: matches that contradict each other move no pose."""

import math

import numpy as np
import pytest

from agent.memory import Memory
from agent.world_model.simple import SimpleWorldModel
from spl.geometry import to_relative


def model_at(pose):
    wm = SimpleWorldModel(Memory(), np.random.default_rng(0))
    wm.pose = list(pose)
    wm.sigma = 100.0
    return wm


def sighting(pose, landmark):
    return to_relative(pose, *landmark)


def test_consistent_matches_pull_the_pose_to_the_truth():
    truth = (1000.0, 500.0, 0.3)
    wm = model_at((1100.0, 450.0, 0.25))
    corners = [(4500.0, 3000.0), (4500.0, -3000.0), (3900.0, 1100.0)]
    pairs = [(c, sighting(truth, c)) for c in corners]
    for _ in range(30):
        wm._correct(pairs)
    assert math.hypot(wm.pose[0] - truth[0], wm.pose[1] - truth[1]) < 5.0
    assert wm.pose[2] == pytest.approx(truth[2], abs=0.005)


def test_two_sightings_85_mm_apart_matched_to_corners_600_mm_apart_are_not_fitted():
    truth = (1000.0, 500.0, 0.3)
    wm = model_at(truth)
    a = sighting(truth, (3900.0, 1100.0))
    b = (a[0] + 60.0, a[1] + 60.0)  # both sightings of one corner region, 85 mm apart
    wm._correct([((3900.0, 1100.0), a), ((4500.0, 1100.0), b)])
    assert wm.pose == [1000.0, 500.0, 0.3]


def test_of_three_matches_the_one_contradicting_both_others_is_dropped():
    truth = (-800.0, -300.0, 2.0)
    wm = model_at((-780.0, -320.0, 1.98))
    good = [(-4500.0, 3000.0), (-4500.0, -3000.0)]
    pairs = [(c, sighting(truth, c)) for c in good] + [((0.0, 0.0), sighting(truth, (-3000.0, 0.0)))]
    assert wm._consistent(pairs) == pairs[:2]
    for _ in range(30):
        wm._correct(pairs)
    assert math.hypot(wm.pose[0] - truth[0], wm.pose[1] - truth[1]) < 5.0


def _penalty_memory(penalty):
    from agent.memory.blocks import (BallPercept, FieldFeaturePercept, FrameInfo, GameState, GoalPercept, RobotIdentity,
                                     RobotPercept, SensorReadings, TeamInfo)

    m = Memory()
    m.set(RobotIdentity(team="blue", player=2))
    m.set(FrameInfo(sim_time=0.0, camera_frame=True))
    m.set(SensorReadings())
    m.set(GameState(state="playing", kicking_team="blue", teams=[TeamInfo(team="blue", goal_colour="blue", penalties=[0, penalty, 0, 0]),
                                                                 TeamInfo(team="red", goal_colour="yellow", penalties=[0] * 4)]))
    for b in (BallPercept(), GoalPercept(), FieldFeaturePercept(), RobotPercept()):
        m.set(b)
    return m


def _posts_seen_from(pose):
    """The goal posts a robot at `pose` sees within 90 degrees either side of its heading (a head scan)."""
    from agent.memory.blocks import GoalPercept, GoalPostPercept
    from spl.field import SPL_2011

    posts = []
    for p in SPL_2011.goal_posts:
        rx, ry = to_relative(pose, p.x, p.y)
        if abs(math.atan2(ry, rx)) < math.pi / 2:
            posts.append(GoalPostPercept(colour=p.colour, side="unknown", rel_x=rx, rel_y=ry, distance=math.hypot(rx, ry),
                                         bearing=math.atan2(ry, rx)))
    return GoalPercept(posts=posts)


@pytest.mark.parametrize("entry", [0, 1])
def test_back_from_a_penalty_the_belief_is_the_entry_spot_the_goals_show(entry):
    from agent.memory.blocks import FrameInfo, GameState, GoalPercept, RobotPose, TeamInfo
    from spl.rules import attack_sign, sideline_entry_position

    m = _penalty_memory(penalty=1)
    wm = SimpleWorldModel(m, np.random.default_rng(0))
    wm.update()
    wm.pose = [-900.0, -100.0, 2.4]  # where the belief drifted while the robot stood at the sideline
    wm.update()
    gs = m.get(GameState)
    truth = sideline_entry_position(2, attack_sign(gs, "blue"))[entry]
    m.set(GameState(state="playing", kicking_team="blue", teams=[TeamInfo(team="blue", goal_colour="blue", penalties=[0] * 4),
                                                                 TeamInfo(team="red", goal_colour="yellow", penalties=[0] * 4)]))
    for k in range(1, 31):  # one second back in play, standing at the entry spot
        m.set(FrameInfo(tick=k, sim_time=k / 30.0, camera_frame=True))
        m.set(_posts_seen_from(truth) if k > 3 else GoalPercept())  # the first frames see nothing yet
        wm.update()
    pose = m.get(RobotPose)
    assert math.hypot(pose.x - truth[0], pose.y - truth[1]) < 50.0, (pose, truth)
    assert abs(math.remainder(pose.theta - truth[2], 2 * math.pi)) < math.radians(3.0)
