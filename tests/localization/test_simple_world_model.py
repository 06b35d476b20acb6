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
