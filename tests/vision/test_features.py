"""Ground-plane stages: circle fits, line vs curve, corner splits, merging, intersections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.vision.detections import LineDetection
from agent.vision.features import (
    FeatureParams,
    circle_through,
    find_intersections,
    fit_circle_fixed_radius,
    split_corners,
    _merge_lines,
)


def test_three_point_circle():
    cx, cy, r = circle_through((600.0, 0.0), (0.0, 600.0), (-600.0, 0.0))
    assert (cx, cy, r) == pytest.approx((0.0, 0.0, 600.0))
    cx, cy, r = circle_through((1100.0, 200.0), (500.0 + 600 * math.cos(1.0), 200 + 600 * math.sin(1.0)),
                               (500.0, 800.0))
    assert (cx, cy, r) == pytest.approx((500.0, 200.0, 600.0))
    assert circle_through((0, 0), (1, 1), (2, 2)) is None


def test_fixed_radius_fit_finds_the_centre_from_an_arc():
    rng = np.random.default_rng(0)
    a = np.linspace(0.2, 1.6, 40)
    pts = np.stack([1500 + 600 * np.cos(a), -300 + 600 * np.sin(a)], axis=1) + rng.normal(0, 5, (40, 2))
    cx, cy, rms = fit_circle_fixed_radius(pts, 600.0, (1400.0, -200.0))
    assert math.hypot(cx - 1500, cy + 300) < 15
    assert rms < 10


def test_corner_splits_into_two_straight_pieces_but_an_arc_does_not():
    p = FeatureParams()
    leg1 = np.stack([np.linspace(0, 1000, 20), np.zeros(20)], axis=1)
    leg2 = np.stack([np.full(20, 1000.0), np.linspace(0, 800, 20)], axis=1)
    corner = np.vstack([leg1, leg2[1:]])
    pieces = split_corners(corner, p)
    assert len(pieces) == 2
    assert np.allclose(pieces[0][-1], [1000.0, 0.0])
    a = np.linspace(0, math.pi / 2, 40)
    arc = np.stack([600 * np.cos(a), 600 * np.sin(a)], axis=1)
    assert len(split_corners(arc, p)) == 1


def _line(x1, y1, x2, y2):
    pts = np.stack([np.linspace(x1, x2, 10), np.linspace(y1, y2, 10)], axis=1)
    return LineDetection("line", x1, y1, x2, y2, 30.0, 0.0, ground=pts)


def test_collinear_pieces_merge_into_one_line():
    merged = _merge_lines([_line(1000, 0, 1000, 500), _line(1010, 700, 1005, 1500), _line(2000, 0, 2000, 800)],
                          FeatureParams())
    assert len(merged) == 2
    long = max(merged, key=lambda m: m.length)
    assert long.length == pytest.approx(1500, abs=30)


def test_intersections_are_l_t_and_x():
    p = FeatureParams()
    kinds = lambda lines: sorted(i.kind for i in find_intersections(lines, None, p))  # noqa: E731
    assert kinds([_line(1000, 0, 2000, 0), _line(1000, 0, 1000, 1000)]) == ["L"]
    assert kinds([_line(1000, -1000, 1000, 1000), _line(1000, 0, 2000, 0)]) == ["T"]
    assert kinds([_line(1000, -1000, 1000, 1000), _line(0, 0, 2000, 0)]) == ["X"]
    assert kinds([_line(1000, -1000, 1000, 1000), _line(2000, 0, 3000, 0)]) == []  # too far apart
    inter = find_intersections([_line(1000, 0, 2000, 0), _line(1000, 0, 1000, 1000)], None, p)[0]
    assert (inter.rel_x, inter.rel_y) == pytest.approx((1000.0, 0.0))
