"""The visible world as primitives, shared by the fast and the reference renderer.

Everything is in the field frame, mm. Ground markings are flat quads on z = 0; goals, walls, the
ball and the robots are boxes, cylinders, spheres and vertical quads. Each primitive carries a
`Label` saying what it is (the label map of both renderers) and so which material colour it has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from spl.geometry import rot_x, rot_y, rot_z
from spl.field import FieldGeometry
from spl.nao import JOINT_INDEX, NAO, STAND_TORSO_HEIGHT, stand_posture


class Label(IntEnum):
    """What a pixel shows (values of the label map)."""

    SURROUNDINGS = 0
    CARPET = 1
    LINE = 2
    BALL = 3
    GOAL_YELLOW = 4
    GOAL_BLUE = 5
    ROBOT_BODY = 6
    BAND_RED = 7
    BAND_BLUE = 8
    ROBOT_JOINT = 9
    FLOOR = 10
    WALL = 11


LABEL_NAMES = {lab.value: lab.name.lower() for lab in Label}

BASE_COLOURS_BGR: dict[int, tuple[int, int, int]] = {
    Label.SURROUNDINGS: (120, 112, 105),
    Label.CARPET: (40, 135, 45),
    Label.LINE: (240, 240, 240),
    Label.BALL: (10, 100, 255),
    Label.GOAL_YELLOW: (20, 215, 235),
    Label.GOAL_BLUE: (215, 150, 30),
    Label.ROBOT_BODY: (225, 225, 222),
    Label.BAND_RED: (130, 50, 225),
    Label.BAND_BLUE: (120, 35, 15),
    Label.ROBOT_JOINT: (65, 65, 70),
    Label.FLOOR: (95, 105, 115),
    Label.WALL: (150, 155, 160),
}
"""Material colours (BGR, 0..255) under neutral light."""

BAND_LABEL = {"red": Label.BAND_RED, "blue": Label.BAND_BLUE}


@dataclass(frozen=True)
class Quad:
    """A flat convex polygon (world points (N, 3)); `ground` marks polygons lying on z = 0."""

    points: np.ndarray
    label: int
    ground: bool = True


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (3,), rotation (3, 3) body -> world, half extents (3,)."""

    centre: np.ndarray
    rotation: np.ndarray
    half: np.ndarray
    label: int


@dataclass(frozen=True)
class Cylinder:
    """A cylinder whose axis is the rotation's local z: centre, radius, half length."""

    centre: np.ndarray
    rotation: np.ndarray
    radius: float
    half_length: float
    label: int


@dataclass(frozen=True)
class Sphere:
    centre: np.ndarray
    radius: float
    label: int


# ============================================================================ ground marks ===


def _strip(x1: float, y1: float, x2: float, y2: float, width: float, extend: float = 0.0) -> np.ndarray:
    """Ground quad (4, 3) of a painted strip along a segment."""
    d = np.array([x2 - x1, y2 - y1], dtype=float)
    n = np.linalg.norm(d)
    d /= n
    p = np.array([-d[1], d[0]]) * width / 2.0
    a = np.array([x1, y1]) - d * extend
    b = np.array([x2, y2]) + d * extend
    pts = np.array([a + p, b + p, b - p, a - p])
    return np.hstack([pts, np.zeros((4, 1))])


def carpet_quad(field: FieldGeometry) -> Quad:
    hx, hy = field.carpet_length / 2.0, field.carpet_width / 2.0
    pts = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    return Quad(pts, Label.CARPET)


def field_markings(field: FieldGeometry, circle_segments: int = 48) -> list[Quad]:
    """Lines, centre circle and penalty marks as ground quads (label LINE)."""
    w = field.line_width
    out = [Quad(_strip(ln.x1, ln.y1, ln.x2, ln.y2, w, extend=w / 2.0), Label.LINE) for ln in field.lines]
    r_in = field.centre_circle_radius - w / 2.0
    r_out = field.centre_circle_radius + w / 2.0
    a = np.linspace(0.0, 2.0 * math.pi, circle_segments + 1)
    for i in range(circle_segments):
        c0, s0, c1, s1 = math.cos(a[i]), math.sin(a[i]), math.cos(a[i + 1]), math.sin(a[i + 1])
        pts = np.array([[r_in * c0, r_in * s0, 0], [r_out * c0, r_out * s0, 0],
                        [r_out * c1, r_out * s1, 0], [r_in * c1, r_in * s1, 0]], dtype=float)
        out.append(Quad(pts, Label.LINE))
    half_mark = 50.0
    for colour in ("yellow", "blue"):
        mx, my = field.penalty_mark(colour)
        out.append(Quad(_strip(mx - half_mark, my, mx + half_mark, my, w), Label.LINE))
        out.append(Quad(_strip(mx, my - half_mark, mx, my + half_mark, w), Label.LINE))
    out.append(Quad(_strip(-half_mark, 0.0, half_mark, 0.0, w), Label.LINE))
    return out


def wall_quads(field: FieldGeometry, distance: float = 1200.0, height: float = 1500.0) -> list[Quad]:
    """Four vertical walls around the carpet (the room), label WALL."""
    hx = field.carpet_length / 2.0 + distance
    hy = field.carpet_width / 2.0 + distance
    corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
    out = []
    for i in range(4):
        (x1, y1), (x2, y2) = corners[i], corners[(i + 1) % 4]
        pts = np.array([[x1, y1, 0.0], [x2, y2, 0.0], [x2, y2, height], [x1, y1, height]])
        out.append(Quad(pts, Label.WALL, ground=False))
    return out


def floor_quad(field: FieldGeometry, distance: float = 1200.0) -> Quad:
    hx = field.carpet_length / 2.0 + distance
    hy = field.carpet_width / 2.0 + distance
    pts = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    return Quad(pts, Label.FLOOR)


# ================================================================================== goals ===


def goal_primitives(field: FieldGeometry) -> list[tuple[str, list[Cylinder]]]:
    """Per goal colour: the two posts and the crossbar."""
    out = []
    r = field.goal_post_radius
    h = field.goal_height
    for colour, label in (("yellow", Label.GOAL_YELLOW), ("blue", Label.GOAL_BLUE)):
        left, right = field.posts_of(colour)
        parts = []
        for post in (left, right):
            parts.append(Cylinder(np.array([post.x, post.y, h / 2.0]), np.eye(3), r, h / 2.0, label))
        gx = left.x
        bar = Cylinder(np.array([gx, 0.0, h - r]), rot_x(math.pi / 2.0), r, abs(left.y - right.y) / 2.0, label)
        parts.append(bar)
        out.append((colour, parts))
    return out


# ================================================================================== robots ===


def _limb(start: np.ndarray, direction: np.ndarray, length: float, thickness: float,
          rotation: np.ndarray, label: int) -> Box:
    """A box from `start` along `direction` (unit, world), rotated like `rotation` about it."""
    centre = start + direction * length / 2.0
    return Box(centre, rotation, np.array([thickness, thickness, length / 2.0]), label)


def robot_primitives(
    team: str,
    x: float,
    y: float,
    theta: float,
    head_yaw: float = 0.0,
    head_pitch: float = 0.0,
    joint_angles: list[float] | None = None,
    torso_height: float | None = None,
    fallen: bool = False,
    detail: bool = True,
) -> list[Box | Sphere]:
    """A NAO-like robot: white torso, limbs and head, team waist band, darker joints.

    Built in the robot's ground frame from the joint angles (standing posture by default), then
    placed at its field pose; `detail=False` gives a few-box model for distant robots.
    """
    q = list(joint_angles) if joint_angles is not None and len(joint_angles) >= len(JOINT_INDEX) else stand_posture()
    h = STAND_TORSO_HEIGHT if torso_height is None or torso_height <= 0 else torso_height
    band = BAND_LABEL.get(team, Label.BAND_BLUE)
    eye = np.eye(3)
    parts: list[Box | Sphere] = []
    torso_c = np.array([0.0, 0.0, h + 45.0])
    parts.append(Box(torso_c, eye, np.array([NAO.torso_depth / 2, NAO.torso_width / 2, NAO.torso_height / 2]),
                     Label.ROBOT_BODY))
    parts.append(Box(np.array([0.0, 0.0, h - 22.0]), eye,
                     np.array([NAO.torso_depth / 2 + 6, NAO.torso_width / 2 + 6, 24.0]), band))
    parts.append(Box(np.array([0.0, 0.0, h - 70.0]), eye, np.array([34.0, 50.0, 28.0]), Label.ROBOT_BODY))
    head_c = np.array([0.0, 0.0, h + NAO.neck_offset_z + 50.0])
    parts.append(Sphere(head_c, NAO.head_radius, Label.ROBOT_BODY))
    if detail:
        r_head = rot_z(head_yaw) @ rot_y(head_pitch)
        face = head_c + r_head @ np.array([48.0, 0.0, 5.0])
        parts.append(Box(face, r_head, np.array([14.0, 38.0, 14.0]), Label.ROBOT_JOINT))
    for side, sy in (("L", 1.0), ("R", -1.0)):
        hip = np.array([0.0, sy * NAO.hip_offset_y, h - NAO.hip_offset_z])
        r_leg = rot_x(q[JOINT_INDEX[f"{side}HipRoll"]]) @ rot_y(q[JOINT_INDEX[f"{side}HipPitch"]])
        down = np.array([0.0, 0.0, -1.0])
        thigh_dir = r_leg @ down
        knee = hip + thigh_dir * NAO.thigh_length
        r_tibia = r_leg @ rot_y(q[JOINT_INDEX[f"{side}KneePitch"]])
        tibia_dir = r_tibia @ down
        ankle = knee + tibia_dir * NAO.tibia_length
        r_foot = r_tibia @ rot_y(q[JOINT_INDEX[f"{side}AnklePitch"]]) @ rot_x(q[JOINT_INDEX[f"{side}AnkleRoll"]])
        foot_c = ankle + r_foot @ np.array([NAO.foot_forward, 0.0, -NAO.foot_height + 15.0])
        if detail:
            parts.append(_limb(hip, thigh_dir, NAO.thigh_length, 30.0, r_leg, Label.ROBOT_BODY))
            parts.append(_limb(knee, tibia_dir, NAO.tibia_length, 28.0, r_tibia, Label.ROBOT_BODY))
            parts.append(Sphere(knee, 30.0, Label.ROBOT_JOINT))
            parts.append(Sphere(ankle, 22.0, Label.ROBOT_JOINT))
        else:
            parts.append(Box((hip + ankle) / 2.0, r_leg, np.array([30.0, 30.0, np.linalg.norm(ankle - hip) / 2.0]),
                             Label.ROBOT_BODY))
        parts.append(Box(foot_c, r_foot, np.array([NAO.foot_length / 2, NAO.foot_width / 2, 15.0]),
                         Label.ROBOT_BODY))
        shoulder = np.array([0.0, sy * NAO.shoulder_offset_y, h + NAO.shoulder_offset_z])
        r_arm = rot_y(q[JOINT_INDEX[f"{side}ShoulderPitch"]]) @ rot_z(q[JOINT_INDEX[f"{side}ShoulderRoll"]])
        arm_dir = r_arm @ np.array([1.0, 0.0, 0.0])
        r_arm_box = r_arm @ rot_y(math.pi / 2.0)
        if detail:
            elbow = shoulder + arm_dir * NAO.upper_arm_length
            parts.append(Sphere(shoulder, 28.0, Label.ROBOT_JOINT))
            parts.append(_limb(shoulder, arm_dir, NAO.upper_arm_length, 24.0, r_arm_box, Label.ROBOT_BODY))
            parts.append(Sphere(elbow, 20.0, Label.ROBOT_JOINT))
            parts.append(_limb(elbow, arm_dir, NAO.lower_arm_length, 20.0, r_arm_box, Label.ROBOT_BODY))
        else:
            length = NAO.upper_arm_length + NAO.lower_arm_length
            parts.append(_limb(shoulder, arm_dir, length, 24.0, r_arm_box, Label.ROBOT_BODY))
    if fallen:
        lie = rot_y(-math.pi / 2.0)
        lift = np.array([0.0, 0.0, NAO.torso_depth / 2.0 + 10.0])
        parts = [_transform(p, lie, lift) for p in parts]
    if x == 0.0 and y == 0.0 and theta == 0.0:
        return parts  # at the origin (the cached postures): the placement is the identity
    base_r = rot_z(theta)
    base_t = np.array([x, y, 0.0])
    return [_transform(p, base_r, base_t) for p in parts]


def _transform(p: Box | Sphere, r: np.ndarray, t: np.ndarray) -> Box | Sphere:
    if isinstance(p, Sphere):
        return Sphere(r @ p.centre + t, p.radius, p.label)
    return Box(r @ p.centre + t, r @ p.rotation, p.half, p.label)


@dataclass(frozen=True)
class RobotParts:
    """A robot's parts as arrays (robot ground frame until placed): boxes and spheres."""

    box_centres: np.ndarray  # (B, 3)
    box_rotations: np.ndarray  # (B, 3, 3)
    box_halves: np.ndarray  # (B, 3)
    box_labels: np.ndarray  # (B,)
    sphere_centres: np.ndarray  # (S, 3)
    sphere_radii: np.ndarray  # (S,)
    sphere_labels: np.ndarray  # (S,)

    def placed(self, x: float, y: float, theta: float) -> RobotParts:
        r = rot_z(theta)
        t = np.array([x, y, 0.0])
        return RobotParts(self.box_centres @ r.T + t, np.einsum("ij,bjk->bik", r, self.box_rotations),
                          self.box_halves, self.box_labels, self.sphere_centres @ r.T + t,
                          self.sphere_radii, self.sphere_labels)


_PARTS_CACHE: dict[tuple, RobotParts] = {}


def robot_parts(team: str, head_yaw: float = 0.0, head_pitch: float = 0.0,
                joint_angles: list[float] | None = None, torso_height: float | None = None,
                fallen: bool = False, detail: bool = True) -> RobotParts:
    """`robot_primitives` at the origin as arrays, cached per posture (angles rounded to 0.01 rad)."""
    key = (team, round(head_yaw, 2), round(head_pitch, 2),
           None if joint_angles is None else tuple(round(a, 2) for a in joint_angles),
           None if torso_height is None else round(torso_height), fallen, detail)
    hit = _PARTS_CACHE.get(key)
    if hit is not None:
        return hit
    prims = robot_primitives(team, 0.0, 0.0, 0.0, key[1], key[2],
                             None if key[3] is None else list(key[3]), key[4], fallen, detail)
    boxes = [p for p in prims if isinstance(p, Box)]
    spheres = [p for p in prims if isinstance(p, Sphere)]
    parts = RobotParts(
        np.array([b.centre for b in boxes]), np.array([b.rotation for b in boxes]),
        np.array([b.half for b in boxes]), np.array([b.label for b in boxes], dtype=np.int32),
        np.array([s.centre for s in spheres]).reshape(-1, 3), np.array([s.radius for s in spheres]),
        np.array([s.label for s in spheres], dtype=np.int32),
    )
    if len(_PARTS_CACHE) > 4096:
        _PARTS_CACHE.clear()
    _PARTS_CACHE[key] = parts
    return parts
