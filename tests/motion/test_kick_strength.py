"""The kick engine's strength table: it says what the engine does to the ball in the PyBullet world."""

import json
import math

import numpy as np
import pytest

from agent.motion.kick_engine import KickDistanceModel
from spl.kick_reach import KickReach, KickReachError, KickStrength
from tools.motion.calibration import NOMINAL_BALL, KickRig
from tools.motion.kick_reach import DEFAULT_PATH as REACH_PATH
from tools.motion.kick_strength import DEFAULT_PATH
from tools.sim.kick_outcome import kick_once


@pytest.fixture(scope="module")
def strength():
    with open(DEFAULT_PATH) as fh:
        return KickStrength.from_dict(json.load(fh))


@pytest.fixture(scope="module")
def reach():
    with open(REACH_PATH) as fh:
        return KickReach.from_dict(json.load(fh))


def test_the_table_agrees_with_the_kick_engine_in_the_pybullet_world(strength):
    rig = KickRig(5, KickDistanceModel.load())
    try:
        # strong at the foot's spot, weak where the swing is ending (far edge of the reach), for both legs
        for leg, heading, x, y, distance in [("left", 0.0, 150.0, 60.0, 850.0), ("left", 0.0, 225.0, 45.0, 2500.0),
                                             ("right", math.radians(20.0), 145.0, -15.0, 2500.0),
                                             ("right", 0.0, 210.0, -30.0, 850.0)]:
            sign = 1.0 if leg == "left" else -1.0
            r = kick_once(rig, leg, heading, distance, (x - NOMINAL_BALL[0], y - sign * NOMINAL_BALL[1]))
            ratio, error = strength.at(leg, heading, distance, x, y)
            assert r["distance"] / distance == pytest.approx(ratio, abs=0.12), (leg, heading, x, y, distance)
            assert math.remainder(r["heading"] - heading, math.tau) == pytest.approx(error, abs=math.radians(3.0))
    finally:
        rig.close()


def test_every_kick_is_strong_at_its_spot_and_weak_at_the_far_edge_of_its_reach(strength, reach):
    for h in reach.headings:
        x, y = reach.spot("left", float(h))
        for d in strength.distances:
            assert strength.at("left", float(h), float(d), x, y)[0] > 0.85, (math.degrees(h), d)
            assert strength.at("right", -float(h), float(d), x, -y)[0] > 0.85
        # 80 mm beyond the spot the toe arrives at the end of the swing
        assert strength.at("left", float(h), 2500.0, x + 80.0, y)[0] < 0.6, math.degrees(h)
    # outside the reach nothing moves the ball
    assert strength.at("left", 0.0, 850.0, 150.0, -80.0)[0] == 0.0
    assert strength.at("left", 0.0, 850.0, 400.0, 50.0) == (0.0, 0.0)


def test_between_the_tabulated_distances_the_strength_is_linear(strength):
    a = strength.at("left", 0.0, strength.distances[0], 210.0, 45.0)[0]
    b = strength.at("left", 0.0, strength.distances[-1], 210.0, 45.0)[0]
    mid = 0.5 * float(strength.distances[0] + strength.distances[-1])
    assert strength.at("left", 0.0, mid, 210.0, 45.0)[0] == pytest.approx(0.5 * (a + b))
    assert strength.at("left", 0.0, 10_000.0, 210.0, 45.0)[0] == pytest.approx(b)


def test_a_malformed_table_is_refused_with_a_reason():
    with pytest.raises(KickReachError, match="not a kick strength table"):
        KickStrength.from_dict({"x0_mm": 0})
    good = dict(x0_mm=0, y0_mm=0, cell_mm=15, headings_deg=[0], distances_mm=[850], ratio=[[[[1.0]]]], heading_error_deg=[[[[0.0]]]])
    assert KickStrength.from_dict(good).at("left", 0.0, 850.0, 0.0, 0.0) == (1.0, 0.0)
    with pytest.raises(KickReachError, match="distances x headings"):
        KickStrength.from_dict({**good, "ratio": [[[1.0]]]})
    with pytest.raises(KickReachError, match="finite"):
        KickStrength.from_dict({**good, "ratio": [[[[float("nan")]]]]})
