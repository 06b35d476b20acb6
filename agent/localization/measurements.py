"""Landmark tables and measurement functions of the 7-state localization filter.

State vector (field frame, mm, rad, mm/s): x, y, theta, ball x, ball y, ball vx, ball vy.

Every measurement function maps sigma points `X` of shape (..., S, 7) to predicted measurements
(..., S, m); landmark parameters are arrays that broadcast against `X[..., 0]`, so one call
evaluates every (model, candidate landmark) pair of an ambiguous observation at once.

Measurement spaces:
* range/bearing (mm, rad) to a point: ball, goal posts, line intersections;
* robot-relative x/y (mm) of a point: the centre circle's centre;
* robot-relative foot point (mm) of an infinite line: the point of the line closest to the
  robot. It is continuous in the pose everywhere (also for a line through the robot), and its
  two components carry the line's distance and direction;
* field x/y (mm) of the ball: a teammate's shared ball.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spl.field import SPL_2011, FieldGeometry

X, Y, THETA, BALL_X, BALL_Y, BALL_VX, BALL_VY = range(7)
STATE_SIZE = 7
STATE_ANGLES = (THETA,)

RANGE_BEARING_ANGLES = (1,)
"""The bearing component of a range/bearing measurement is an angle."""


@dataclass(frozen=True)
class LandmarkTable:
    """The field's landmarks as numpy arrays (field frame, mm)."""

    post_xy: dict[tuple[str, str], tuple[float, float]]
    """(colour, side) -> post position."""
    line_a: np.ndarray
    """(11, 2) first end of each line."""
    line_u: np.ndarray
    """(11, 2) unit direction of each line."""
    line_length: np.ndarray
    """(11,) length of each line."""
    line_names: tuple[str, ...]
    intersection_xy: dict[str, np.ndarray]
    """kind ("L", "T", "X", "any") -> (M, 2) positions."""
    intersection_names: dict[str, tuple[str, ...]]
    centre: tuple[float, float]

    @staticmethod
    def of(field: FieldGeometry = SPL_2011) -> "LandmarkTable":
        posts = {(p.colour, p.side): (p.x, p.y) for p in field.goal_posts}
        a = np.array([[ln.x1, ln.y1] for ln in field.lines])
        b = np.array([[ln.x2, ln.y2] for ln in field.lines])
        length = np.linalg.norm(b - a, axis=1)
        u = (b - a) / length[:, None]
        inter: dict[str, np.ndarray] = {}
        names: dict[str, tuple[str, ...]] = {}
        for kind in ("L", "T", "X"):
            sel = [i for i in field.intersections if i.kind == kind]
            inter[kind] = np.array([[i.x, i.y] for i in sel])
            names[kind] = tuple(i.name for i in sel)
        inter["any"] = np.array([[i.x, i.y] for i in field.intersections])
        names["any"] = tuple(i.name for i in field.intersections)
        return LandmarkTable(
            post_xy=posts, line_a=a, line_u=u, line_length=length,
            line_names=tuple(ln.name for ln in field.lines),
            intersection_xy=inter, intersection_names=names, centre=(0.0, 0.0),
        )


# ---- measurement functions ------------------------------------------------------------------

def range_bearing(points: np.ndarray, lx, ly) -> np.ndarray:
    """Range and bearing from each sigma point's pose to the field point (lx, ly)."""
    dx = lx - points[..., X]
    dy = ly - points[..., Y]
    return np.stack((np.hypot(dx, dy), np.arctan2(dy, dx) - points[..., THETA]), axis=-1)


def ball_range_bearing(points: np.ndarray) -> np.ndarray:
    """Range and bearing from each sigma point's pose to its own ball."""
    return range_bearing(points, points[..., BALL_X], points[..., BALL_Y])


def relative_xy(points: np.ndarray, lx, ly) -> np.ndarray:
    """The field point (lx, ly) in each sigma point's robot frame."""
    dx = lx - points[..., X]
    dy = ly - points[..., Y]
    c = np.cos(points[..., THETA])
    s = np.sin(points[..., THETA])
    return np.stack((c * dx + s * dy, -s * dx + c * dy), axis=-1)


def line_foot(points: np.ndarray, ax, ay, ux, uy) -> np.ndarray:
    """Robot-relative foot point of the infinite field line through (ax, ay) along (ux, uy)."""
    dx = ax - points[..., X]
    dy = ay - points[..., Y]
    c = np.cos(points[..., THETA])
    s = np.sin(points[..., THETA])
    rx = c * dx + s * dy
    ry = -s * dx + c * dy
    vx = c * ux + s * uy
    vy = -s * ux + c * uy
    t = rx * vx + ry * vy
    return np.stack((rx - t * vx, ry - t * vy), axis=-1)


def ball_field_xy(points: np.ndarray) -> np.ndarray:
    return points[..., BALL_X:BALL_Y + 1]


def two_posts(points: np.ndarray, left: tuple[float, float], right: tuple[float, float]) -> np.ndarray:
    """Range/bearing to the left post, then to the right post (a whole goal)."""
    return np.concatenate((range_bearing(points, *left), range_bearing(points, *right)), axis=-1)


# ---- observed quantities -------------------------------------------------------------------

def observed_line_foot(x1: float, y1: float, x2: float, y2: float, sigma: float, min_sigma: float):
    """Foot point (2,) and its covariance (2, 2) of a seen segment (robot-relative ends, mm).

    The ends are uncertain by `sigma` each, perpendicular to the line; the foot point is then
    uncertain by sigma/sqrt(2) across the line and, through the direction error
    sqrt(2) * sigma / length, by distance * that error along it.
    """
    ex, ey = x2 - x1, y2 - y1
    length = math.hypot(ex, ey)
    ux, uy = ex / length, ey / length
    t = x1 * ux + y1 * uy
    fx, fy = x1 - t * ux, y1 - t * uy
    d = math.hypot(fx, fy)
    s_across = max(sigma / math.sqrt(2.0), min_sigma)
    s_dir = math.sqrt(2.0) * max(sigma, min_sigma) / length
    s_along = math.hypot(d * s_dir, min_sigma)
    nx, ny = -uy, ux
    r = (s_across ** 2) * np.array([[nx * nx, nx * ny], [nx * ny, ny * ny]]) + (s_along ** 2) * np.array(
        [[ux * ux, ux * uy], [ux * uy, uy * uy]]
    )
    return np.array([fx, fy]), r


def segment_fits_lines(
    means: np.ndarray, table: LandmarkTable, ends_rel: np.ndarray, margin: np.ndarray
) -> np.ndarray:
    """(K, 11) whether the seen segment, placed on the field by each model's mean pose, lies
    along each field line's extent (both ends within [-margin, length + margin] along it).

    `ends_rel` (2, 2): the segment's two robot-relative ends; `margin` (K,) mm per model.
    """
    c = np.cos(means[:, THETA])[:, None]
    s = np.sin(means[:, THETA])[:, None]
    ex = means[:, X][:, None] + c * ends_rel[:, 0][None, :] - s * ends_rel[:, 1][None, :]  # (K, 2)
    ey = means[:, Y][:, None] + s * ends_rel[:, 0][None, :] + c * ends_rel[:, 1][None, :]
    # along-line coordinate of both ends for every line: (K, 2, 11)
    t = (ex[:, :, None] - table.line_a[None, None, :, 0]) * table.line_u[None, None, :, 0] + (
        ey[:, :, None] - table.line_a[None, None, :, 1]
    ) * table.line_u[None, None, :, 1]
    m = margin[:, None, None]
    inside = (t >= -m) & (t <= table.line_length[None, None, :] + m)
    return inside.all(axis=1)


def pose_from_two_posts(meas: np.ndarray, left: tuple[float, float], right: tuple[float, float]) -> np.ndarray:
    """Robot pose(s) (..., 3) that see the left and right posts at the given ranges/bearings
    (..., 4) = (r_left, b_left, r_right, b_right): the rigid transform mapping both seen posts
    onto the true ones (rotation from the post-to-post direction, translation from their mean)."""
    q1x = meas[..., 0] * np.cos(meas[..., 1])
    q1y = meas[..., 0] * np.sin(meas[..., 1])
    q2x = meas[..., 2] * np.cos(meas[..., 3])
    q2y = meas[..., 2] * np.sin(meas[..., 3])
    th = math.atan2(right[1] - left[1], right[0] - left[0]) - np.arctan2(q2y - q1y, q2x - q1x)
    c, s = np.cos(th), np.sin(th)
    mx, my = 0.5 * (q1x + q2x), 0.5 * (q1y + q2y)
    px = 0.5 * (left[0] + right[0]) - (c * mx - s * my)
    py = 0.5 * (left[1] + right[1]) - (s * mx + c * my)
    return np.stack((px, py, th), axis=-1)
