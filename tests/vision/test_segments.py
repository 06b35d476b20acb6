"""Algorithm 1: chaining blobs along a parabola, with gaps, outliers and a threshold."""

from __future__ import annotations

import numpy as np
import pytest

from agent.vision.blobs import form_blobs, run_lengths
from agent.vision.colortable import Colour
from agent.vision.segments import Parabola, SegmentParams, find_segments, fit_parabola

G, W = Colour.GREEN, Colour.WHITE


def _blobs_on_curve(curve, columns, thickness=2, shape=(120, 160), extra=()):
    """HorizontalBlobs from a white curve row = curve(column px) drawn on the given grid columns."""
    g = np.full((shape[1], shape[0]), G, dtype=np.uint8)  # scan lines x samples (columns x rows)
    for c in list(columns) + list(extra):
        row_px = curve(c * 4)
        r = int(round(row_px / 2))
        if 0 <= r < shape[0] - thickness:
            g[c, r:r + thickness] = W
    runs = run_lengths(g, 4, 2, True)
    return form_blobs(runs, (W,))


def test_parabola_from_point_slope_and_rate():
    p = Parabola.through(10.0, 5.0, 2.0, 0.4)
    assert p.at(10.0) == pytest.approx(5.0)
    assert p.slope(10.0) == pytest.approx(2.0)
    assert 2 * p.a == pytest.approx(0.4)


def test_known_parabola_is_found_across_gaps():
    truth = Parabola(0.002, -0.5, 150.0)
    # three stretches with gaps of two scan columns: three separate blobs
    cols = list(range(5, 25)) + list(range(27, 47)) + list(range(49, 70))
    blobs = _blobs_on_curve(truth.at, cols, thickness=3)
    assert len(blobs) == 3
    segs = find_segments(blobs, np.arange(len(blobs)))
    assert len(segs) == 1
    s = segs[0]
    assert sorted(s.blobs) == [0, 1, 2]
    assert s.runs == len(cols)
    fit = fit_parabola(s.points_x, s.points_y)
    xs = np.linspace(20, 276, 20)
    assert np.abs(np.array([fit.at(x) for x in xs]) - truth.at(xs) - 2.5).max() < 2.0
    assert fit.a == pytest.approx(truth.a, rel=0.2)


def test_blob_off_the_curve_is_left_out_and_becomes_its_own_segment():
    truth = Parabola(0.0, 0.3, 60.0)
    cols = list(range(5, 20)) + list(range(22, 40))
    g = np.full((160, 120), G, dtype=np.uint8)
    for c in cols:
        r = int(round(truth.at(c * 4) / 2))
        g[c, r:r + 2] = W
    for c in range(20, 30):
        g[c, 100:102] = W  # a separate straight blob far below the line
    blobs = form_blobs(run_lengths(g, 4, 2, True), (W,))
    segs = find_segments(blobs, np.arange(len(blobs)))
    assert sorted(s.runs for s in segs) == [10, len(cols)]
    long = max(segs, key=lambda s: s.runs)
    assert np.all(np.abs(long.points_y - truth.at(long.points_x) - 1.5) < 3)


def test_threshold_rejects_short_segments():
    blobs = _blobs_on_curve(lambda x: 100.0, range(10, 13))
    assert find_segments(blobs, np.arange(len(blobs)), SegmentParams(min_runs=4)) == []
    assert len(find_segments(blobs, np.arange(len(blobs)), SegmentParams(min_runs=3, min_span=8))) == 1


def test_backtracking_prefers_the_longer_branch():
    # a short decoy continues at the end of the first stretch, the true line continues further on
    g = np.full((160, 120), G, dtype=np.uint8)
    for c in range(5, 20):
        g[c, 50:52] = W
    for c in range(21, 23):
        g[c, 53:55] = W  # decoy: close enough to be taken, but leads nowhere
    for c in range(24, 60):
        g[c, 50:52] = W
    blobs = form_blobs(run_lengths(g, 4, 2, True), (W,))
    segs = find_segments(blobs, np.arange(len(blobs)), SegmentParams(tolerance=4.0))
    best = max(segs, key=lambda s: s.runs)
    assert best.runs == 15 + 36
