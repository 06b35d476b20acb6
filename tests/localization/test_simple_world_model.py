"""The simple world model's landmark fit: consistent sightings correct the pose, a wrong match does not."""

import math

import numpy as np

from agent.memory.memory import Memory
from agent.world_model.simple import SimpleWorldModel, fit_residual, rigid_fit


def sightings(pose, landmarks):
    """Robot-relative positions of field landmarks seen from pose (x, y, theta)."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    return [(c * (lx - x) + s * (ly - y), -s * (lx - x) + c * (ly - y)) for lx, ly in landmarks]


def model_at(pose, sigma=80.0):
    m = SimpleWorldModel(Memory(), np.random.default_rng(0))
    m.pose, m.sigma = list(pose), sigma
    return m


def test_a_consistent_two_landmark_fit_pulls_the_pose_towards_the_truth():
    truth = (2000.0, 500.0, 0.2)
    corners = [(3000.0, -1100.0), (2400.0, -1100.0)]
    m = model_at((2150.0, 400.0, 0.25))
    pairs = list(zip(corners, sightings(truth, corners)))
    assert fit_residual(pairs, *rigid_fit(corners, [b for _, b in pairs])) < 1.0
    before = math.hypot(m.pose[0] - truth[0], m.pose[1] - truth[1])
    m._correct(pairs)
    assert math.hypot(m.pose[0] - truth[0], m.pose[1] - truth[1]) < 0.7 * before


def test_two_sightings_laid_out_unlike_their_matches_leave_the_pose_alone():
    # from a headless game (seed 4, blue-3 at 13.9 s): two percepts 85 mm apart matched to corners
    # 600 mm apart; their fit is a pose 2.6 m away and 46 degrees turned
    pose = (-1300.0, -200.0, -0.05)
    pairs = [((3000.0, -1100.0), (3988.0, -282.0)), ((2400.0, -1100.0), (4055.0, -335.0))]
    fit = rigid_fit([a for a, _ in pairs], [b for _, b in pairs])
    assert fit_residual(pairs, *fit) > 200.0
    m = model_at(pose)
    m._correct(pairs)
    assert m.pose == list(pose)
