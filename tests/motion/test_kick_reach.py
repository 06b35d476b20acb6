"""The kick engine's reach table: it says what the engine's own Check Ball says, for both legs."""

import math

import numpy as np
import pytest

from agent.motion.kick_engine import KickDistanceModel, plan_kick
from spl.kick_reach import KickReach, KickReachError
from tools.motion.kick_reach import DEFAULT_PATH, DISTANCES


@pytest.fixture(scope="module")
def reach():
    import json
    with open(DEFAULT_PATH) as fh:
        return KickReach.from_dict(json.load(fh))


def engine_takes(leg, heading, x, y, model):
    return all(plan_kick(x, y, leg, heading, d, model.interpolation_time(d), model)[0] is not None for d in DISTANCES)


def test_the_table_agrees_with_the_kick_engine_away_from_the_region_edge(reach):
    model = KickDistanceModel.load()
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(160):
        leg = "left" if rng.random() < 0.5 else "right"
        i = int(rng.integers(len(reach.headings)))
        heading = (1.0 if leg == "left" else -1.0) * float(reach.headings[i])
        x, y = float(rng.uniform(60.0, 260.0)), float(rng.uniform(-140.0, 140.0))
        depth = reach.depth_at(leg, heading, x, y)
        if 0.0 < depth < 6.0:
            continue  # within a grid cell of the edge: either answer is the table's resolution
        if depth == 0.0 and not any(reach.depth_at(leg, heading, x + dx, y + dy) == 0.0 for dx in (-6, 6) for dy in (-6, 6)):
            continue
        assert engine_takes(leg, heading, x, y, model) == (depth > 0.0), (leg, math.degrees(heading), x, y, depth)
        checked += 1
    assert checked > 100


def test_each_kick_has_a_spot_deep_inside_its_reach_mirrored_for_the_right_leg(reach):
    model = KickDistanceModel.load()
    for h in reach.headings:
        x, y = reach.spot("left", float(h))
        assert reach.depth_at("left", float(h), x, y) >= 25.0
        assert reach.spot("right", -float(h)) == pytest.approx((x, -y))
        assert engine_takes("left", float(h), x, y, model)
        assert engine_takes("right", -float(h), x, -y, model)
    # a straight kick takes the ball in front of its own foot, an angled one nearer the middle
    assert reach.spot("left", 0.0)[1] > 40.0
    assert reach.spot("left", math.radians(-30.0))[1] < reach.spot("left", 0.0)[1] - 30.0


def test_a_malformed_table_is_refused_with_a_reason():
    with pytest.raises(KickReachError, match="not a kick reach table"):
        KickReach.from_dict({"x0_mm": 0})
    with pytest.raises(KickReachError, match="headings x nx x ny"):
        KickReach.from_dict({"x0_mm": 0, "y0_mm": 0, "cell_mm": 5, "headings_deg": [0, 5], "depth_mm": [[[1.0]]]})
