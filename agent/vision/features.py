"""Field lines, the centre circle and line intersections (report sections 3.2.1 and 3.3).

White runs that border the field (green on one side), are thin enough for a painted line at their
distance and lie below the horizon form blobs; Algorithm 1 chains them into segments. Each segment
is moved to the ground plane with the camera pose. A segment is a curve when the two halves of its
ground points meet at an angle above a threshold; a curve's circle through three of its points
(first, middle, last) is a centre-circle candidate when its radius is close to the field's. The
candidates' points give the centre circle (fixed-radius least squares). Straight lines of the two
scan directions that describe the same field line are merged; pairs of roughly perpendicular lines
that meet near their ends or interiors are L, T or X intersections.
"""

from __future__ import annotations

import math

import numpy as np

from spl.camera import CameraModel
from agent.vision.blobs import Blobs, Runs
from agent.vision.colortable import Colour
from agent.vision.detections import CircleDetection, IntersectionDetection, LineDetection
from agent.vision.segments import LineSegment, LineSegmentParams, find_segments
from spl.records import integer, nested, quantity, record


@record
class FeatureParams:
    """Field lines, the centre circle and line intersections."""

    line_width: float = quantity(50.0, "mm", "width of a painted line")
    circle_radius: float = quantity(600.0, "mm", "radius of the centre circle")
    circle_radius_tolerance: float = quantity(0.25, "", "accepted relative radius error of a three-point circle")
    circle_min_arc: float = quantity(math.radians(70.0), "rad", "arc of the centre circle (seen from its fitted centre) needed to accept it")
    circle_min_points: int = integer(16, "", "ground points of the centre circle needed to accept it")
    curve_angle: float = quantity(math.radians(12.0), "rad", "angle between the halves of a segment above which it is a curve")
    corner_deviation: float = quantity(60.0, "mm", "a polyline bending this far from its chord may be two lines meeting at a corner")
    corner_angle: float = quantity(math.radians(25.0), "rad", "smallest angle between two lines meeting at a corner")
    min_curve_points: int = integer(8, "", "ground points a curve needs")
    fit_tolerance: float = quantity(25.0, "mm", "RMS residual a piece may have around its line or circle fit, plus a share of distance")
    fit_tolerance_per_mm: float = quantity(0.01, "", "... that share of the distance")
    min_curve_length: float = quantity(300.0, "mm", "shortest curve")
    max_range: float = quantity(6000.0, "mm", "ground points farther than this are dropped")
    thickness_factor: float = quantity(2.5, "", "a line run may be this many times the expected line width thick")
    thickness_slack: float = quantity(5.0, "px", "... plus this")
    merge_angle: float = quantity(math.radians(10.0), "rad", "lines of the two scan directions this close in direction may be one field line")
    merge_offset: float = quantity(120.0, "mm", "... and this close sideways")
    merge_gap: float = quantity(400.0, "mm", "... with at most this gap between them")
    intersection_min_angle: float = quantity(math.radians(50.0), "rad", "smallest angle between two lines that intersect")
    min_intersection_length: float = quantity(250.0, "mm", "lines shorter than this take no part in intersections")
    end_margin: float = quantity(250.0, "mm", "an intersection this close to a segment's end (or beyond it) is at that end")
    reach: float = quantity(300.0, "mm", "largest distance from an intersection to a segment it belongs to")
    segment: LineSegmentParams = nested(LineSegmentParams, "Algorithm 1 over the lines' runs")


def line_run_mask(runs: Runs, camera: CameraModel, p: FeatureParams) -> np.ndarray:
    """White runs that can be painted lines: beside green, thin enough, below the horizon."""
    mask = (runs.colour == Colour.WHITE) & ((runs.prev_colour == Colour.GREEN) | (runs.next_colour == Colour.GREEN))
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return mask
    x = (runs.line[idx] * runs.line_step).astype(float)
    y = (runs.start[idx] + runs.end[idx] + 1) * (runs.sample_step * 0.5) - 0.5
    uv = np.stack([x, y], axis=1) if runs.vertical else np.stack([y, x], axis=1)
    xy, ok = camera.image_to_plane(uv, 0.0)
    with np.errstate(invalid="ignore"):  # rows not on the ground are NaN: replaced by inf
        dist = np.where(ok, np.hypot(xy[:, 0] - camera.position[0], xy[:, 1] - camera.position[1]), np.inf)
    rng = np.sqrt(dist ** 2 + camera.position[2] ** 2)
    expected = camera.intrinsics.fx * p.line_width / np.maximum(rng, 1.0)
    length = (runs.end[idx] - runs.start[idx] + 1) * runs.sample_step
    mask[idx] = ok & (length <= p.thickness_factor * expected + p.thickness_slack) & (dist < p.max_range)
    return mask


def _angle_between(d1, d2) -> float:
    """Angle between two directions, ignoring their sense (0..pi/2)."""
    x1, y1 = float(d1[0]), float(d1[1])
    x2, y2 = float(d2[0]), float(d2[1])
    n = math.hypot(x1, y1) * math.hypot(x2, y2)
    if n < 1e-12:
        return 0.0
    return math.acos(min(1.0, abs(x1 * x2 + y1 * y2) / n))


def circle_through(p1, p2, p3) -> tuple[float, float, float] | None:
    """Centre (x, y) and radius of the circle through three points, None when they are collinear."""
    (x1, y1), (x2, y2), (x3, y3) = p1, p2, p3
    d = 2.0 * (x1 * (y2 - y3) + x2 * (y3 - y1) + x3 * (y1 - y2))
    if abs(d) < 1e-9:
        return None
    s1, s2, s3 = x1 * x1 + y1 * y1, x2 * x2 + y2 * y2, x3 * x3 + y3 * y3
    ux = (s1 * (y2 - y3) + s2 * (y3 - y1) + s3 * (y1 - y2)) / d
    uy = (s1 * (x3 - x2) + s2 * (x1 - x3) + s3 * (x2 - x1)) / d
    return float(ux), float(uy), float(math.hypot(x1 - ux, y1 - uy))


def fit_circle_fixed_radius(points: np.ndarray, radius: float, centre: tuple[float, float],
                            iterations: int = 8) -> tuple[float, float, float]:
    """Centre of a circle of known radius through points (Gauss-Newton); returns (cx, cy, rms)."""
    c = np.array(centre, dtype=float)
    for _ in range(iterations):
        d = points - c
        r = np.linalg.norm(d, axis=1)
        r = np.maximum(r, 1e-6)
        res = r - radius
        jac = -d / r[:, None]
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        c = c + step
        if np.linalg.norm(step) < 0.1:
            break
    res = np.linalg.norm(points - c, axis=1) - radius
    return float(c[0]), float(c[1]), float(np.sqrt(np.mean(res ** 2)))


def _line_fit(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre, unit direction, rms perpendicular residual) of the least-squares line (the means
    as np.mean computes them: the sum, divided by the count)."""
    n = len(pts)
    centre = np.add.reduce(pts, axis=0) / n
    d = pts - centre
    sxx, syy, sxy = float(d[:, 0] @ d[:, 0]), float(d[:, 1] @ d[:, 1]), float(d[:, 0] @ d[:, 1])
    phi = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    c, s = math.cos(phi), math.sin(phi)
    direction = np.array([c, s])
    normal = np.array([-s, c])
    rms = math.sqrt(float(np.add.reduce((d @ normal) ** 2)) / n)
    return centre, direction, rms


def _circle_fit_rms(pts: np.ndarray) -> float:
    """RMS radial residual of the algebraic (Kasa) circle fit."""
    a = np.column_stack([pts, np.ones(len(pts))])
    rhs = (pts ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, rhs, rcond=None)
    cx, cy = sol[0] / 2, sol[1] / 2
    r2 = sol[2] + cx * cx + cy * cy
    if r2 <= 0:
        return math.inf
    return math.sqrt(float(np.add.reduce((np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - math.sqrt(r2)) ** 2)) / len(pts))


class _Fits:
    """Line and circle fits of ranges i..j-1 of one point array, each computed once (corner
    splitting and the pieces' classification ask for some ranges twice); the arithmetic of
    `_line_fit` and `_circle_fit_rms` on the slice."""

    def __init__(self, pts: np.ndarray):
        self.pts = pts
        self._lines: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, float]] = {}
        self._circles: dict[tuple[int, int], float] = {}

    def line(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray, float]:
        fit = self._lines.get((i, j))
        if fit is None:
            fit = self._lines[(i, j)] = _line_fit(self.pts[i:j])
        return fit

    def circle_rms(self, i: int, j: int) -> float:
        rms = self._circles.get((i, j))
        if rms is None:
            rms = self._circles[(i, j)] = _circle_fit_rms(self.pts[i:j])
        return rms


def _split_ranges(fits: _Fits, i: int, j: int, p: FeatureParams, depth: int) -> list[tuple[int, int]]:
    """`split_corners` on points i..j-1 of `fits.pts`: the pieces as (first, end) index ranges (the
    pieces are slices of the points, so no copies are made)."""
    n = j - i
    if depth == 0 or n < 8:
        return [(i, j)]
    seg = fits.pts[i:j]
    a, b = seg[0], seg[-1]
    chord = b - a
    L = float(np.hypot(*chord))
    if L < 1e-6:
        return [(i, j)]
    normal = np.array([-chord[1], chord[0]]) / L
    dev = np.abs((seg - a) @ normal)
    k = int(np.argmax(dev))
    if dev[k] < p.corner_deviation or k < 3 or k > n - 4:
        return [(i, j)]
    n_left, n_right = k + 1, n - k
    _, d1, r1 = fits.line(i, i + k + 1)
    _, d2, r2 = fits.line(i + k, j)
    two_lines = math.sqrt((r1 * r1 * n_left + r2 * r2 * n_right) / (n_left + n_right))
    if _angle_between(d1, d2) < p.corner_angle or two_lines >= fits.circle_rms(i, j):
        return [(i, j)]
    return _split_ranges(fits, i, i + k + 1, p, depth - 1) + _split_ranges(fits, i + k, j, p, depth - 1)


def split_corners(pts: np.ndarray, p: FeatureParams, depth: int = 2) -> list[np.ndarray]:
    """Split an ordered ground polyline at corners (two straight pieces fit better than a circle)."""
    return [pts[i:j] for i, j in _split_ranges(_Fits(pts), 0, len(pts), p, depth)]


def ground_pieces(seg: LineSegment, xy: np.ndarray, ok: np.ndarray, camera: CameraModel,
                  p: FeatureParams) -> list[LineDetection]:
    """A segment on the ground plane (its points already projected: xy, ok), split at corners,
    each piece classified line or curve."""
    u, v = seg.image_points()
    cam = camera.position
    keep = ok.copy()
    keep[ok] = np.hypot(xy[ok, 0] - cam[0], xy[ok, 1] - cam[1]) < p.max_range
    if keep.sum() < 2:
        return []
    # the points are in order along the segment already (x of the blob frame): a chain's blobs
    # follow each other along x, a blob's runs lie on successive scan lines
    pts_all = xy[keep]
    return _pieces_all(pts_all, [(0, len(pts_all))], u[keep], v[keep], camera, p)


def _pieces_all(pts_all: np.ndarray, bounds: list[tuple[int, int]], uk: np.ndarray, vk: np.ndarray,
                camera: CameraModel, p: FeatureParams) -> list[LineDetection]:
    """`ground_pieces` of every segment `bounds` (ranges of the ground points `pts_all`, image
    points uk, vk alongside), in order."""
    cam = camera.position
    cam_x, cam_y = float(cam[0]), float(cam[1])
    fits = _Fits(pts_all)
    out = []
    for first, end in bounds:
        for i, j in _split_ranges(fits, first, end, p, 2):
            n = j - i
            if n < 2:
                continue
            pts = pts_all[i:j]
            centre, direction, line_rms = fits.line(i, j)
            dist = math.hypot(centre[0] - cam_x, centre[1] - cam_y)
            tol = p.fit_tolerance + p.fit_tolerance_per_mm * dist
            t = (pts - centre) @ direction
            t_min, t_max = t.min(), t.max()
            length = float(t_max - t_min)
            half_angle = 0.0
            kind = "line"
            circle = None
            if n >= p.min_curve_points and length >= p.min_curve_length:
                mid = n // 2
                _, d1, _ = fits.line(i, i + mid + 1)
                _, d2, _ = fits.line(i + mid, j)
                half_angle = _angle_between(d1, d2)
                if half_angle > p.curve_angle:
                    kind = "curve"
                    circle = circle_through(*pts[[0, mid, -1]].tolist())  # as Python floats (same values)
            if kind == "line" and line_rms > tol:
                continue  # neither straight nor a clean arc: not a field marking
            if kind == "curve" and fits.circle_rms(i, j) > tol:
                continue
            sigma = 0.04 * dist + dist * dist / max(cam[2], 100.0) / camera.intrinsics.fx + 15.0
            if kind == "line":
                cx, cy = centre.tolist()
                dx, dy = direction.tolist()
                t_min, t_max = float(t_min), float(t_max)
                x1, y1, x2, y2 = cx + dx * t_min, cy + dy * t_min, cx + dx * t_max, cy + dy * t_max
            else:
                x1, y1, x2, y2 = float(pts[0, 0]), float(pts[0, 1]), float(pts[-1, 0]), float(pts[-1, 1])
            out.append(LineDetection(kind=kind, x1=x1, y1=y1, x2=x2, y2=y2,
                                     sigma=float(sigma), half_angle=half_angle, image_u=uk[i:j], image_v=vk[i:j],
                                     ground=pts, circle=circle))
    return out


def _merge_lines(lines: list[LineDetection], p: FeatureParams) -> list[LineDetection]:
    """Merge straight lines that lie on one field line (same direction, small offset, overlapping)."""
    out: list[LineDetection] = []
    for ln in sorted(lines, key=lambda q: -q.length):
        for m in out:
            dx, dy = m.x2 - m.x1, m.y2 - m.y1
            L = math.hypot(dx, dy)
            if L < 1e-6:
                continue
            ux, uy = dx / L, dy / L
            if _angle_between((ux, uy), (ln.x2 - ln.x1, ln.y2 - ln.y1)) > p.merge_angle:
                continue
            off_a = -(ln.x1 - m.x1) * uy + (ln.y1 - m.y1) * ux
            off_b = -(ln.x2 - m.x1) * uy + (ln.y2 - m.y1) * ux
            if abs(off_a) > p.merge_offset or abs(off_b) > p.merge_offset:
                continue
            ta = (ln.x1 - m.x1) * ux + (ln.y1 - m.y1) * uy
            tb = (ln.x2 - m.x1) * ux + (ln.y2 - m.y1) * uy
            lo, hi = min(ta, tb), max(ta, tb)
            if lo > L + p.merge_gap or hi < -p.merge_gap:
                continue
            t0, t1 = min(0.0, lo), max(L, hi)
            x0, y0 = m.x1, m.y1
            m.x1, m.y1, m.x2, m.y2 = x0 + ux * t0, y0 + uy * t0, x0 + ux * t1, y0 + uy * t1
            m.ground = np.vstack([m.ground, ln.ground])
            m.image_u = np.concatenate([m.image_u, ln.image_u])
            m.image_v = np.concatenate([m.image_v, ln.image_v])
            break
        else:
            out.append(ln)
    return out


def find_circle(curves: list[LineDetection], lines: list[LineDetection], p: FeatureParams) -> CircleDetection | None:
    """The centre circle from curves whose three-point circle has about the right radius."""
    cands = [c for c in curves if c.circle is not None
             and abs(c.circle[2] - p.circle_radius) <= p.circle_radius_tolerance * p.circle_radius]
    if not cands:
        return None
    pts = np.vstack([c.ground for c in cands])
    w = np.array([len(c.ground) for c in cands], dtype=float)
    guess = (float(np.average([c.circle[0] for c in cands], weights=w)),
             float(np.average([c.circle[1] for c in cands], weights=w)))
    # points of straight pieces that lie on the candidate circle belong to it too (all pieces'
    # distances in one pass, np.linalg.norm's arithmetic)
    lens = np.array([len(ln.ground) for ln in lines], dtype=np.int64)
    if lens.sum():
        g = np.concatenate([ln.ground for ln in lines]) - np.array(guess)
        off = ~(np.abs(np.sqrt(np.add.reduce(g * g, axis=1)) - p.circle_radius) < 0.15 * p.circle_radius)
        n_off = np.bincount(np.repeat(np.arange(len(lines)), lens), weights=off, minlength=len(lines))
        on = [ln.ground for ln, n, k in zip(lines, lens.tolist(), n_off.tolist()) if n and k == 0]
        if on:
            pts = np.vstack([pts] + on)
    cx, cy, rms = fit_circle_fixed_radius(pts, p.circle_radius, guess)
    if rms > 0.12 * p.circle_radius:
        return None
    ang = np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx)
    ang = np.sort(ang)
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * math.pi]))
    arc = float(2 * math.pi - gaps.max()) if len(ang) > 1 else 0.0
    if arc < p.circle_min_arc or len(pts) < p.circle_min_points:
        return None
    dist = math.hypot(cx, cy)
    sigma = 0.05 * dist + 40.0 + rms
    return CircleDetection(rel_x=cx, rel_y=cy, radius=p.circle_radius, sigma=float(sigma), points=len(pts), arc=arc)


def find_intersections(lines: list[LineDetection], circle: CircleDetection | None,
                       p: FeatureParams) -> list[IntersectionDetection]:
    """L, T and X intersections of roughly perpendicular lines, and X where a line crosses the circle."""
    out = []
    long_lines = [ln for ln in lines if ln.length >= p.min_intersection_length]
    for i in range(len(long_lines)):
        A = long_lines[i]
        ax, ay, adx, ady = A.x1, A.y1, A.x2 - A.x1, A.y2 - A.y1
        la = math.hypot(adx, ady)
        for j in range(i + 1, len(long_lines)):
            B = long_lines[j]
            bx, by, bdx, bdy = B.x1, B.y1, B.x2 - B.x1, B.y2 - B.y1
            if _angle_between((adx, ady), (bdx, bdy)) < p.intersection_min_angle:
                continue
            det = adx * (-bdy) - (-bdx) * ady
            if abs(det) < 1e-9:
                continue
            rx, ry = bx - ax, by - ay
            s = (rx * (-bdy) - (-bdx) * ry) / det
            t = (adx * ry - ady * rx) / det
            lb = math.hypot(bdx, bdy)
            pa = (s * la, (1 - s) * la)
            pb = (t * lb, (1 - t) * lb)
            if min(pa) < -p.reach or min(pb) < -p.reach:
                continue
            at_end_a = min(pa) < p.end_margin
            at_end_b = min(pb) < p.end_margin
            kind = "L" if at_end_a and at_end_b else ("T" if at_end_a or at_end_b else "X")
            px, py = ax + s * adx, ay + s * ady
            dist = math.hypot(px, py)
            out.append(IntersectionDetection(kind, px, py, max(A.sigma, B.sigma) * 1.5, 0.03 + 30.0 / max(dist, 100.0)))
    if circle is not None:
        for ln in lines:
            dx, dy = ln.x2 - ln.x1, ln.y2 - ln.y1
            L = math.hypot(dx, dy)
            if L < 1e-6:
                continue
            ux, uy = dx / L, dy / L
            off = -(circle.rel_x - ln.x1) * uy + (circle.rel_y - ln.y1) * ux
            if abs(off) > 150.0:
                continue
            t_c = (circle.rel_x - ln.x1) * ux + (circle.rel_y - ln.y1) * uy
            for sgn in (-1.0, 1.0):
                t = t_c + sgn * circle.radius
                if -p.reach < t < L + p.reach:
                    px, py = ln.x1 + ux * t, ln.y1 + uy * t
                    dist = math.hypot(px, py)
                    out.append(IntersectionDetection("X", px, py, circle.sigma + ln.sigma,
                                                     0.03 + 30.0 / max(dist, 100.0)))
    return out


def _mark_on_circle(dets: list[LineDetection], circle: CircleDetection) -> None:
    """Mark the detections whose ground points lie on the circle: median distance from its rim
    below 15 % of its radius (the distances and medians of all detections in one pass, with the
    arithmetic of np.linalg.norm and np.median)."""
    lens = np.array([len(d.ground) for d in dets], dtype=np.int64)
    if not lens.sum():
        return
    g = np.concatenate([d.ground for d in dets]) - np.array([circle.rel_x, circle.rel_y])
    e = np.abs(np.sqrt(np.add.reduce(g * g, axis=1)) - circle.radius)
    group = np.repeat(np.arange(len(dets)), lens)
    e = e[np.lexsort((e, group))]  # sorted within each detection
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    half = lens // 2
    upper = e[np.minimum(first + half, len(e) - 1)]
    lower = e[np.maximum(first + half - 1, 0)]
    med = np.where(lens % 2 == 1, upper, (lower + upper) / 2)
    for d, n, m in zip(dets, lens.tolist(), med.tolist()):
        if n and m < 0.15 * circle.radius:
            d.on_centre_circle = True


def detect_field_features(camera: CameraModel, blob_sets: list[Blobs], p: FeatureParams,
                          exclude: list[tuple[float, float, float, float]] | None = None):
    """(lines, curves, centre circle, intersections, image segments) from the white blobs of both
    scan directions (blobs whose centre lies in an `exclude` box are left out)."""
    segs: list[LineSegment] = []
    for blobs in blob_sets:
        idx = np.flatnonzero(blobs.colour == Colour.WHITE)
        if exclude and len(idx):
            cu, cv = blobs.centres_image(idx)
            box = np.array(exclude, dtype=float)  # (boxes, 4): u0, v0, u1, v1
            cu, cv = cu[:, None], cv[:, None]
            inside = ((box[:, 0] <= cu) & (cu <= box[:, 2]) & (box[:, 1] <= cv) & (cv <= box[:, 3])).any(axis=1)
            idx = idx[~inside].astype(np.int64)
        if len(idx):
            segs.extend(find_segments(blobs, idx, p.segment))
    detections = []
    if segs:
        us, vs = zip(*(s.image_points() for s in segs))
        counts = np.cumsum([0] + [len(q) for q in us])
        uv_all = np.empty((int(counts[-1]), 2))
        uv_all[:, 0] = np.concatenate(us)
        uv_all[:, 1] = np.concatenate(vs)
        xy_all, ok_all = camera.image_to_plane(uv_all, 0.0)
        # ground_pieces of every segment, the point-wise work done once for all of them
        cam = camera.position
        with np.errstate(invalid="ignore"):
            keep = ok_all & (np.hypot(xy_all[:, 0] - cam[0], xy_all[:, 1] - cam[1]) < p.max_range)
        kept = np.cumsum(np.concatenate([[0], keep]))[counts].tolist()  # kept points before each segment
        pts = xy_all[keep]
        uk, vk = uv_all[keep, 0], uv_all[keep, 1]
        bounds = [(kept[k], kept[k + 1]) for k in range(len(segs)) if kept[k + 1] - kept[k] >= 2]
        if bounds:
            detections = _pieces_all(pts, bounds, uk, vk, camera, p)
    curves = [d for d in detections if d.kind == "curve"]
    lines = _merge_lines([d for d in detections if d.kind == "line"], p)
    circle = find_circle(curves, lines, p)
    if circle is not None:
        _mark_on_circle(curves + lines, circle)
        lines = [ln for ln in lines if not ln.on_centre_circle]
    intersections = find_intersections(lines, circle, p)
    return lines, curves, circle, intersections, segs
