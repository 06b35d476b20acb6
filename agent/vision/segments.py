"""Line-segment formation from blobs: the report's Algorithm 1 (section 3.2.1).

A short piece of a line or of a projected circle is modelled as a parabola y = a x^2 + b x + c in
blob coordinates. A segment starts from one blob, with a, b, c from the blob's end point, end slope
and rate of change of slope (y'' = 2a, b = y' - 2 a x, c = y - a x^2 - b x). Blobs further along
x whose start point lies on the predicted curve extend it; the parameters are then recomputed from
the added blob and the search recurses. Backtracking explores the alternatives; the best chain
(most runs covered) found below each node is kept. The best segment at the root is accepted when
it passes the threshold, and its blobs leave the pool.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agent.vision.blobs import Blobs
from spl.records import integer, quantity, record


@dataclass
class Parabola:
    a: float
    b: float
    c: float

    def at(self, x: float) -> float:
        return (self.a * x + self.b) * x + self.c

    def slope(self, x: float) -> float:
        return 2.0 * self.a * x + self.b

    @classmethod
    def through(cls, x: float, y: float, slope: float, rate: float) -> Parabola:
        """The parabola through (x, y) with slope y' and second derivative y'' there (Eqn. 3)."""
        a = rate / 2.0
        b = slope - 2.0 * a * x
        c = y - a * x * x - b * x
        return cls(a, b, c)


@dataclass
class LineSegment:
    """A chain of blobs along one parabola."""

    blobs: list[int]
    curve: Parabola
    runs: int
    """Runs covered by the chain (its support)."""
    x_start: float
    x_end: float
    colour: int = 0
    from_vertical_runs: bool = True
    points_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    points_y: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def image_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Run centres of the segment as image (u, v)."""
        if self.from_vertical_runs:
            return self.points_x, self.points_y
        return self.points_y, self.points_x


@record
class SegmentParams:
    """Algorithm 1's thresholds (the generic defaults)."""

    max_gap: float = quantity(40.0, "px", "largest x gap between the end of a segment and the start of a blob that extends it")
    tolerance: float = quantity(3.0, "px", "allowed distance between a blob's start and the prediction, plus a share of the gap")
    gap_tolerance: float = quantity(0.08, "", "extra tolerance per px of gap")
    slope_tolerance: float = quantity(0.6, "", "allowed difference between the predicted slope and a long blob's start slope")
    min_runs: int = integer(4, "", "runs a segment needs to be accepted")
    min_span: float = quantity(12.0, "px", "x extent a segment needs to be accepted")
    max_nodes: int = integer(200, "", "recursion budget per root blob")
    max_rate: float = quantity(0.05, "1/px", "largest |y''| taken from a blob; larger estimates are noise")


@record
class PostSegmentParams:
    """Algorithm 1's thresholds for goal posts (vertical segments of yellow and blue runs)."""

    max_gap: float = quantity(12.0, "px", "largest x gap between the end of a segment and the start of a blob that extends it")
    tolerance: float = quantity(4.0, "px", "allowed distance between a blob's start and the prediction, plus a share of the gap")
    gap_tolerance: float = quantity(0.08, "", "extra tolerance per px of gap")
    slope_tolerance: float = quantity(0.5, "", "allowed difference between the predicted slope and a long blob's start slope")
    min_runs: int = integer(3, "", "runs a segment needs to be accepted")
    min_span: float = quantity(8.0, "px", "x extent a segment needs to be accepted")
    max_nodes: int = integer(200, "", "recursion budget per root blob")
    max_rate: float = quantity(0.002, "1/px", "largest |y''| taken from a blob; larger estimates are noise")


@record
class LineSegmentParams:
    """Algorithm 1's thresholds for field lines (segments of white runs)."""

    max_gap: float = quantity(40.0, "px", "largest x gap between the end of a segment and the start of a blob that extends it")
    tolerance: float = quantity(3.0, "px", "allowed distance between a blob's start and the prediction, plus a share of the gap")
    gap_tolerance: float = quantity(0.08, "", "extra tolerance per px of gap")
    slope_tolerance: float = quantity(0.6, "", "allowed difference between the predicted slope and a long blob's start slope")
    min_runs: int = integer(5, "", "runs a segment needs to be accepted")
    min_span: float = quantity(16.0, "px", "x extent a segment needs to be accepted")
    max_nodes: int = integer(200, "", "recursion budget per root blob")
    max_rate: float = quantity(0.05, "1/px", "largest |y''| taken from a blob; larger estimates are noise")


def _curve_from_blob(x: float, y: float, slope: float, rate: float, n_runs: int, fallback: Parabola | None,
                     p: SegmentParams | PostSegmentParams | LineSegmentParams) -> Parabola:
    if fallback is not None:
        slope = slope if n_runs >= 3 else fallback.slope(x)
        rate = rate if n_runs >= 5 else 2.0 * fallback.a
    rate = max(-p.max_rate, min(p.max_rate, rate))
    return Parabola.through(x, y, slope, rate)


def find_segments(blobs: Blobs, indices: list[int] | np.ndarray,
                  params: SegmentParams | PostSegmentParams | LineSegmentParams | None = None) -> list[LineSegment]:
    """Algorithm 1 over the blobs `indices` (one colour); returns the accepted segments.

    The curve of a chain is carried as plain (a, b, c) floats and candidates are scanned by their
    position in the x order; the arithmetic is that of `_curve_from_blob` and `Parabola`.
    """
    p = params or SegmentParams()
    ind = np.asarray(indices, dtype=np.int64).reshape(-1)
    if len(ind) == 0:
        return []
    # order by (xs, ys), ties in the given order (lexsort is stable)
    idx = ind[np.lexsort((blobs.ys[ind], blobs.xs[ind]))].tolist()
    n_idx = len(idx)
    xs = blobs.xs[idx].tolist()
    ys = blobs.ys[idx].tolist()
    xe = blobs.xe[idx].tolist()
    ye = blobs.ye[idx].tolist()
    s_start = blobs.slope_start[idx].tolist()
    s_end = blobs.slope_end[idx].tolist()
    rate = blobs.slope_rate[idx].tolist()
    n_runs = blobs.n_runs[idx].tolist()
    removed = [False] * n_idx
    segments: list[LineSegment] = []
    max_gap, tol, gap_tol, slope_tol = p.max_gap, p.tolerance, p.gap_tolerance, p.slope_tolerance
    max_rate = p.max_rate
    # per blob (by position): the curve it starts when it is a chain's root, the candidates after it
    # begin at the first position with a larger start x (a gap <= 0 never extends a chain)
    first = np.maximum(np.searchsorted(np.asarray(xs), np.asarray(xe), side="right"),
                       np.arange(1, n_idx + 1)).tolist()
    # every blob's root curve (`_curve_from_blob` without a fallback, all at once)
    xe_a, s_end_a = blobs.xe[idx], blobs.slope_end[idx]
    root_a = np.minimum(np.maximum(blobs.slope_rate[idx], -max_rate), max_rate) / 2.0
    root_b = s_end_a - 2.0 * root_a * xe_a
    root_c = blobs.ye[idx] - root_a * xe_a * xe_a - root_b * xe_a
    root_a, root_b, root_c = root_a.tolist(), root_b.tolist(), root_c.tolist()

    def recurse(last: int, ca: float, cb: float, cc: float, support: int, budget: list[int]):
        best_chain: tuple[int, ...] = (last,)
        best = (ca, cb, cc)
        best_support = support
        end_x = xe[last]
        for k in range(first[last], n_idx):
            xj = xs[k]
            gap = xj - end_x
            if gap > max_gap or budget[0] <= 0:
                break
            if removed[k]:
                continue
            # the blob's start on the predicted curve (and its start slope, for long blobs)
            if abs((ca * xj + cb) * xj + cc - ys[k]) > tol + gap_tol * gap:
                continue
            nr = n_runs[k]
            if nr >= 3 and abs(2.0 * ca * xj + cb - s_start[k]) > slope_tol:
                continue
            budget[0] -= 1
            # _curve_from_blob(xe, ye, s_end, rate, n_runs, fallback=(ca, cb, cc))
            x = xe[k]
            slope = s_end[k] if nr >= 3 else 2.0 * ca * x + cb
            r = rate[k] if nr >= 5 else 2.0 * ca
            r = max(-max_rate, min(max_rate, r))
            a = r / 2.0
            b = slope - 2.0 * a * x
            c = ye[k] - a * x * x - b * x
            chain, curve, sup = recurse(k, a, b, c, support + nr, budget)
            if sup > best_support:
                best_chain, best, best_support = (last,) + chain, curve, sup
        return best_chain, best, best_support

    for root in range(n_idx):
        if removed[root]:
            continue
        chain, (ca, cb, cc), support = recurse(root, root_a[root], root_b[root], root_c[root], n_runs[root],
                                               [p.max_nodes])
        span = xe[chain[-1]] - xs[chain[0]]
        if support >= p.min_runs and span >= p.min_span:
            for k in chain:
                removed[k] = True
            cx, cy = blobs.run_centres()
            off = blobs.offsets
            px, py = [], []
            for k in chain:
                a, b = off[idx[k]], off[idx[k] + 1]
                px.append(cx[a:b])
                py.append(cy[a:b])
            segments.append(LineSegment(
                blobs=[idx[k] for k in chain], curve=Parabola(ca, cb, cc), runs=support, x_start=xs[chain[0]],
                x_end=xe[chain[-1]], colour=int(blobs.colour[idx[chain[0]]]), from_vertical_runs=blobs.from_vertical_runs,
                points_x=np.concatenate(px), points_y=np.concatenate(py),
            ))
    return segments


def fit_parabola(x: np.ndarray, y: np.ndarray) -> Parabola:
    """Least-squares parabola through points (for reporting a segment's final curve)."""
    if len(x) >= 3 and np.ptp(x) > 0:
        a, b, c = np.polyfit(x, y, 2)
        return Parabola(float(a), float(b), float(c))
    if len(x) >= 2 and np.ptp(x) > 0:
        b, c = np.polyfit(x, y, 1)
        return Parabola(0.0, float(b), float(c))
    return Parabola(0.0, 0.0, float(np.mean(y)) if len(y) else 0.0)
