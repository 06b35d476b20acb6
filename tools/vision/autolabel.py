"""Automatic labelling of camera frames from the field model and a known camera pose.

For a frame whose camera pose on the field is known (a robot's own log, a pose file per image),
every pixel's ray is cast into the model of the field: the carpet and its lines on the ground,
the goal posts and crossbars, and - where their positions are known - the ball and the robots
(a robot is its waist band and the white torso and hips above and below it, inside an envelope
whose other pixels - arms, head, joints - are left unlabelled). The nearest surface along each
ray names the pixel's region; regions are then eroded so that only pixels well inside them give
samples, and the field model's regions are screened for pixels whose colour is not theirs
(`labels.region_samples`).

Everything is in the field frame (mm); the camera model is the field-frame `CameraModel`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from field_server.rendering.geometry import Label
from spl.camera import CameraModel
from spl.field import SPL_2011, FieldGeometry
from spl.nao import NAO, STAND_TORSO_HEIGHT
from tools.vision.labels import IGNORE

ROBOT_ENVELOPE_RADIUS = 190.0
"""mm: around a standing robot's centre, everything that is not its band or torso core is left out."""
FALLEN_ENVELOPE_RADIUS = 420.0
"""mm: a lying robot is left out altogether (its posture is not known well enough)."""


@dataclass
class KnownRobot:
    team: str
    x: float
    y: float
    theta: float
    fallen: bool = False
    torso_height: float = STAND_TORSO_HEIGHT


@dataclass
class FieldObjects:
    """What is on the field besides the field itself (field frame, mm)."""

    ball: tuple[float, float] | None = None
    """Ball position, when known."""
    robots: list[KnownRobot] = field(default_factory=list)
    """Robots whose places are known; others may stand anywhere (`labels.robust_region_filter`
    screens the field model's regions for them)."""


class _Rays:
    """Unit rays of every pixel and a z-buffer of what they hit first."""

    def __init__(self, camera: CameraModel) -> None:
        k = camera.intrinsics
        self.h, self.w = k.height, k.width
        uu, vv = np.meshgrid(np.arange(k.width, dtype=np.float64), np.arange(k.height, dtype=np.float64))
        px = np.stack([uu.ravel(), vv.ravel()], axis=1)
        self.d = camera.rays(px).reshape(k.height, k.width, 3)
        self.c = camera.position.astype(np.float64)
        self.camera = camera
        self.t = np.full((k.height, k.width), np.inf)
        self.region = np.full((k.height, k.width), int(Label.SURROUNDINGS), dtype=np.uint8)
        self.owner = np.full((k.height, k.width), -1, dtype=np.int16)

    def window(self, corners: np.ndarray) -> tuple[slice, slice] | None:
        """Image rows/columns that can show a primitive with these world corners (None: none)."""
        cam = self.camera.world_to_camera(corners)
        if (cam[:, 0] <= 10.0).all():
            return None  # behind the camera
        if (cam[:, 0] <= 10.0).any():
            return slice(0, self.h), slice(0, self.w)
        uv, _ = self.camera.project(corners)
        u0, v0 = np.floor(uv.min(axis=0)).astype(int) - 2
        u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + 3
        u0, v0, u1, v1 = max(0, u0), max(0, v0), min(self.w, u1), min(self.h, v1)
        if u0 >= u1 or v0 >= v1:
            return None
        return slice(v0, v1), slice(u0, u1)

    def put(self, win, t_hit: np.ndarray, region: int, owner: int = -1) -> None:
        """Take the hits `t_hit` (inf: none) in window `win` where they are nearer than what was there."""
        rows, cols = win
        t = self.t[rows, cols]
        nearer = t_hit < t
        t[nearer] = t_hit[nearer]
        self.region[rows, cols][nearer] = region
        self.owner[rows, cols][nearer] = owner


def _cylinder_z(c, d, x0: float, y0: float, r: float, z0: float, z1: float) -> np.ndarray:
    """Ray parameter of the first hit of a vertical cylinder's side between z0 and z1 (inf: none)."""
    ox, oy = c[0] - x0, c[1] - y0
    dx, dy = d[..., 0], d[..., 1]
    a = dx * dx + dy * dy
    b = 2.0 * (ox * dx + oy * dy)
    cc = ox * ox + oy * oy - r * r
    disc = b * b - 4.0 * a * cc
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / (2.0 * a)
    z = c[2] + t * d[..., 2]
    ok = (disc >= 0) & (t > 0) & (z >= z0) & (z <= z1)
    return np.where(ok, t, np.inf)


def _cylinder_y(c, d, x0: float, z0: float, r: float, y_lo: float, y_hi: float) -> np.ndarray:
    """First hit of a cylinder along the y axis (axis x = x0, z = z0) between y_lo and y_hi."""
    ox, oz = c[0] - x0, c[2] - z0
    dx, dz = d[..., 0], d[..., 2]
    a = dx * dx + dz * dz
    b = 2.0 * (ox * dx + oz * dz)
    cc = ox * ox + oz * oz - r * r
    disc = b * b - 4.0 * a * cc
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / (2.0 * a)
    y = c[1] + t * d[..., 1]
    ok = (disc >= 0) & (t > 0) & (y >= y_lo) & (y <= y_hi)
    return np.where(ok, t, np.inf)


def _sphere(c, d, centre: np.ndarray, r: float) -> np.ndarray:
    o = c - centre
    b = 2.0 * (d @ o)
    cc = float(o @ o) - r * r
    disc = b * b - 4.0 * cc
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / 2.0
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _box(c_local: np.ndarray, d_local: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First hit of an axis-aligned box [lo, hi] by rays in its own frame (slab test; inf: none),
    and the axis (0, 1, 2) of the face each ray enters through (2: the top or the bottom)."""
    d = np.where(np.abs(d_local) < 1e-12, 1e-12, d_local)
    t0 = (lo - c_local) / d
    t1 = (hi - c_local) / d
    near, far = np.minimum(t0, t1), np.maximum(t0, t1)
    t_near = near.max(axis=-1)
    t_far = far.min(axis=-1)
    return np.where((t_near <= t_far) & (t_near > 0), t_near, np.inf), near.argmax(axis=-1)


def _strip_distance(px, py, x1: float, y1: float, x2: float, y2: float, half: float, extend: float) -> np.ndarray:
    """Signed box distance (mm; negative inside) from points to a painted strip along a segment,
    `half` wide on each side, running `extend` past both end points (outside its corners the
    distance is the larger of the two axis distances: never more than the true one)."""
    ux, uy = x2 - x1, y2 - y1
    n = math.hypot(ux, uy)
    ux, uy = ux / n, uy / n
    dx, dy = px - x1, py - y1
    along = dx * ux + dy * uy
    across = np.abs(dx * uy - dy * ux)
    return np.maximum(across - half, np.maximum(-extend - along, along - n - extend))


def _ground(rays: _Rays, f: FieldGeometry) -> None:
    """Carpet, lines and the floor around the carpet. A pixel whose footprint on the ground may
    reach across a boundary (a line thinner than a pixel far away, the carpet's edge) is left out."""
    d = rays.d
    down = d[..., 2] < -1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down, -rays.c[2] / d[..., 2], np.inf)
    rows, cols = np.nonzero(np.isfinite(t))
    tt = t[rows, cols]
    x = rays.c[0] + tt * d[rows, cols, 0]
    y = rays.c[1] + tt * d[rows, cols, 1]
    # ground footprint of a pixel: range / f across the ray, stretched by range / height along the ground
    height = max(float(rays.c[2]), 1.0)
    half_fp = tt * np.maximum(1.0, tt / height) / rays.camera.intrinsics.fx / 2.0
    hx, hy = f.carpet_length / 2.0, f.carpet_width / 2.0
    edge = np.minimum(hx - np.abs(x), hy - np.abs(y))  # > 0 on the carpet
    region = np.full(len(tt), IGNORE, dtype=np.uint8)
    region[edge <= -half_fp] = Label.FLOOR
    on_carpet = edge > -half_fp
    xc, yc = x[on_carpet], y[on_carpet]
    half = f.line_width / 2.0
    # signed distance (mm, negative inside paint) to the nearest marking: the circle, the lines
    # (strips running half a line width past their end points) and the marks (100 mm crosses, a dash)
    inside = np.abs(np.hypot(xc, yc) - f.centre_circle_radius) - half
    for ln in f.lines:
        inside = np.minimum(inside, _strip_distance(xc, yc, ln.x1, ln.y1, ln.x2, ln.y2, half, half))
    marks = [(mx, my, True) for mx, my in (f.penalty_mark("yellow"), f.penalty_mark("blue"))] + [(0.0, 0.0, False)]
    for mx, my, cross in marks:
        inside = np.minimum(inside, _strip_distance(xc, yc, mx - 50.0, my, mx + 50.0, my, half, 0.0))
        if cross:
            inside = np.minimum(inside, _strip_distance(xc, yc, mx, my - 50.0, mx, my + 50.0, half, 0.0))
    fp = half_fp[on_carpet]
    sub = np.full(len(xc), IGNORE, dtype=np.uint8)
    clear = edge[on_carpet] >= fp
    sub[clear & (inside >= fp)] = Label.CARPET
    sub[clear & (inside <= -fp)] = Label.LINE
    region[on_carpet] = sub
    rays.t[rows, cols] = tt
    rays.region[rows, cols] = region


def _goals(rays: _Rays, f: FieldGeometry) -> None:
    r, h = f.goal_post_radius, f.goal_height
    for colour, label in (("yellow", Label.GOAL_YELLOW), ("blue", Label.GOAL_BLUE)):
        left, right = f.posts_of(colour)
        for post in (left, right):
            corners = np.array([[post.x + sx * r, post.y + sy * r, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, h)])
            win = rays.window(corners)
            if win is not None:
                rays.put(win, _cylinder_z(rays.c, rays.d[win], post.x, post.y, r, 0.0, h), label)
        y_lo, y_hi = min(left.y, right.y), max(left.y, right.y)
        corners = np.array([[left.x + sx * r, y, h - r + sz * r] for sx in (-1, 1) for y in (y_lo, y_hi) for sz in (-1, 1)])
        win = rays.window(corners)
        if win is not None:
            rays.put(win, _cylinder_y(rays.c, rays.d[win], left.x, h - r, r, y_lo, y_hi), label)


def _ball(rays: _Rays, f: FieldGeometry, ball: tuple[float, float]) -> None:
    r = f.ball_radius
    centre = np.array([ball[0], ball[1], r])
    corners = centre + np.array([[sx, sy, sz] for sx in (-r, r) for sy in (-r, r) for sz in (-r, r)])
    win = rays.window(corners)
    if win is not None:
        rays.put(win, _sphere(rays.c, rays.d[win], centre, r), Label.BALL)


def robot_cores(torso_height: float) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(lo, hi, part) boxes of a standing robot in its own frame (mm): the band, the torso above
    it and the hips below it, and the arms and head as occluders that give no samples ("ignore")."""
    h = torso_height
    band_x, band_y = NAO.torso_depth / 2.0 + 6.0, NAO.torso_width / 2.0 + 6.0
    arm_in, arm_out = NAO.shoulder_offset_y - 32.0, NAO.shoulder_offset_y + 62.0
    neck = h + NAO.neck_offset_z
    return [
        (np.array([-34.0, arm_in, h - 135.0]), np.array([34.0, arm_out, h + NAO.shoulder_offset_z + 32.0]), "ignore"),
        (np.array([-34.0, -arm_out, h - 135.0]), np.array([34.0, -arm_in, h + NAO.shoulder_offset_z + 32.0]), "ignore"),
        (np.array([-72.0, -66.0, neck - 15.0]), np.array([72.0, 66.0, neck + 2.0 * NAO.head_radius + 10.0]), "ignore"),
        (np.array([-band_x, -band_y, h - 46.0]), np.array([band_x, band_y, h + 2.0]), "band"),
        (np.array([-NAO.torso_depth / 2.0, -NAO.torso_width / 2.0 + 12.0, h + 2.0]),
         np.array([NAO.torso_depth / 2.0, NAO.torso_width / 2.0 - 12.0, h + 120.0]), "body"),
        (np.array([-34.0, -38.0, h - 98.0]), np.array([34.0, 38.0, h - 46.0]), "body"),
    ]


def _robots(rays: _Rays, robots: list[KnownRobot]) -> None:
    band = {"red": Label.BAND_RED, "blue": Label.BAND_BLUE}
    envelopes = []
    for i, rb in enumerate(robots):
        top = rb.torso_height + NAO.neck_offset_z + 2.0 * NAO.head_radius
        radius = FALLEN_ENVELOPE_RADIUS if rb.fallen else ROBOT_ENVELOPE_RADIUS
        z_top = 260.0 if rb.fallen else top + 20.0
        corners = np.array([[rb.x + sx * radius, rb.y + sy * radius, z] for sx in (-1, 1) for sy in (-1, 1)
                            for z in (0.0, z_top)])
        win = rays.window(corners)
        if win is None:
            continue
        envelopes.append((i, win, rb.x, rb.y, radius, z_top))
        if rb.fallen:
            continue
        c, s = math.cos(rb.theta), math.sin(rb.theta)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        c_local = rot.T @ (rays.c - np.array([rb.x, rb.y, 0.0]))
        d_local = rays.d[win] @ rot
        for lo, hi, part in robot_cores(rb.torso_height):
            label = {"band": band.get(rb.team, Label.BAND_BLUE), "body": Label.ROBOT_BODY, "ignore": IGNORE}[part]
            t_hit, face = _box(c_local, d_local, lo, hi)
            if part == "band":
                # the band shows on its sides only: seen from above (a robot close by), the torso
                # covers its top, and the torso's sides are wider than the core box above it
                rays.put(win, np.where(face == 2, np.inf, t_hit), label, owner=i)
                rays.put(win, np.where(face == 2, t_hit, np.inf), IGNORE, owner=i)
            else:
                rays.put(win, t_hit, label, owner=i)
    for i, win, x, y, radius, z_top in envelopes:
        # the envelope's own surface, or the ground inside it when looking from above
        t_env = _cylinder_z(rays.c, rays.d[win], x, y, radius, 0.0, z_top)
        rows, cols = win
        d = rays.d[win]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_ground = np.where(d[..., 2] < 0, -rays.c[2] / d[..., 2], np.inf)
        gx = rays.c[0] + t_ground * d[..., 0]
        gy = rays.c[1] + t_ground * d[..., 1]
        t_hit = rays.t[rows, cols]
        inside = (np.hypot(gx - x, gy - y) <= radius) & (t_ground <= t_hit + 1.0)
        # rays passing through the envelope in front of what they hit, unless it is this robot's core
        through = (t_env < t_hit) | inside
        mine = rays.owner[rows, cols] == i
        rays.region[rows, cols][through & ~mine] = IGNORE


def auto_label(camera: CameraModel, objects: FieldObjects | None = None, field: FieldGeometry = SPL_2011) -> np.ndarray:
    """Region map (H, W) of `Label` values (IGNORE where nothing is claimed) of a field-frame camera."""
    objects = objects or FieldObjects()
    rays = _Rays(camera)
    _ground(rays, field)
    _goals(rays, field)
    if objects.ball is not None:
        _ball(rays, field, objects.ball)
    if objects.robots:
        _robots(rays, objects.robots)
    return rays.region
