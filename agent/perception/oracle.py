"""Oracle perception: percepts from the true world, with honest noise (the report's behaviour simulation).

For each camera frame the oracle takes the true positions of the ball, goal posts, line
intersections, field lines, the centre circle and robots, keeps what the active camera could see
(its ground footprint from the measured head angles, and a distance limit per object type), drops
some detections at random (recognition rates like B-Human's oracle), and adds distance and bearing
noise. Percepts are robot-relative, exactly as vision would report them.
"""

from __future__ import annotations

import math

import numpy as np

from agent.framework.module import COGNITION, Module
from agent.memory.blocks import (
    BallPercept,
    FieldFeaturePercept,
    FieldLinePercept,
    FrameInfo,
    GoalPercept,
    GoalPostPercept,
    GroundTruth,
    IntersectionPercept,
    MotionCommand,
    RobotIdentity,
    RobotPercept,
    SeenRobot,
    SensorReadings,
)
from spl.field import SPL_2011
from spl.nao import JOINT_INDEX, NAO
from spl.records import quantity, record


def _rot(x: float, y: float, c: float, s: float) -> tuple[float, float]:
    return c * x - s * y, s * x + c * y


def camera_footprint_rays(head_yaw: float, head_pitch: float, camera: str, torso_height: float) -> list[tuple[bool, float, float, float]]:
    """Where the rays of the image corners and edge midpoints meet the ground (robot frame, mm).

    One entry per ray of `_FOOTPRINT_RAYS`: (True, x, y, distance) for a ray that hits the ground,
    (False, x, y, 0) with the unit horizontal direction for a ray at or above the horizon. Cutting
    them at a range (`footprint_polygon`) gives the footprint of that range; the rays do not
    depend on it, so one frame computes them once.
    """
    if camera == "bottom":
        cx, cz, cpitch = NAO.bottom_camera_x, NAO.bottom_camera_z, NAO.bottom_camera_pitch
    else:
        cx, cz, cpitch = NAO.top_camera_x, NAO.top_camera_z, NAO.top_camera_pitch
    pitch = head_pitch + cpitch
    cp, sp = math.cos(head_pitch), math.sin(head_pitch)
    cy, sy = math.cos(head_yaw), math.sin(head_yaw)
    # camera position: neck joint, then along the pitched head
    hx = cx * cp + cz * sp
    hz = -cx * sp + cz * cp
    px, py = hx * cy, hx * sy
    pz = torso_height + NAO.neck_offset_z + hz
    c_pitch, s_pitch = math.cos(pitch), math.sin(pitch)
    rays = []
    for ry, rz in _FOOTPRINT_RAY_DIRECTIONS:
        # rotate by pitch (down positive) about y, then yaw about z
        dx = c_pitch + s_pitch * rz
        dz = -s_pitch + c_pitch * rz
        wx, wy = dx * cy - ry * sy, dx * sy + ry * cy
        if dz < -1e-6:
            t = pz / -dz
            gx, gy = px + wx * t, py + wy * t
            rays.append((True, gx, gy, math.hypot(gx, gy)))
        else:
            horiz = math.hypot(wx, wy)
            rays.append((False, wx / horiz, wy / horiz, 0.0))
    return rays


def footprint_polygon(rays: list[tuple[bool, float, float, float]], max_range: float) -> list[tuple[float, float]]:
    """The footprint polygon of `camera_footprint_rays`, cut at `max_range` (counter-clockwise)."""
    pts = []
    for ground, x, y, d in rays:
        if ground:
            if d > max_range:
                x, y = x * max_range / d, y * max_range / d
        else:
            x, y = x * max_range, y * max_range
        pts.append((x, y))
    # order the polygon counter-clockwise around its centre
    mx = sum([q[0] for q in pts]) / len(pts)
    my = sum([q[1] for q in pts]) / len(pts)
    atan2 = math.atan2
    pts.sort(key=lambda q: atan2(q[1] - my, q[0] - mx))
    return pts


def camera_footprint_points(head_yaw: float, head_pitch: float, camera: str, torso_height: float,
                            max_range: float) -> list[tuple[float, float]]:
    """Ground polygon (robot frame, mm, counter-clockwise) seen by the camera, cut at `max_range`.

    Rays of the image corners and edge midpoints are intersected with the ground; rays at or
    above the horizon end at `max_range`. Plain floats: this runs for every robot on every frame.
    """
    return footprint_polygon(camera_footprint_rays(head_yaw, head_pitch, camera, torso_height), max_range)


_FOOTPRINT_RAYS = ((-1, -1), (0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0))
# each ray in the camera frame (forward x, left y, up z; image right is -y, image down is -z): (y, z) at x = 1
_FOOTPRINT_RAY_DIRECTIONS = tuple((-math.tan(NAO.camera_fov_x / 2) * ax, -math.tan(NAO.camera_fov_y / 2) * ay) for ax, ay in _FOOTPRINT_RAYS)


def camera_footprint(head_yaw: float, head_pitch: float, camera: str, torso_height: float, max_range: float) -> np.ndarray:
    """`camera_footprint_points` as an 8 x 2 array."""
    return np.array(camera_footprint_points(head_yaw, head_pitch, camera, torso_height, max_range))


def inside(poly, x: float, y: float) -> bool:
    """Point in convex counter-clockwise polygon (a sequence of (x, y))."""
    x1, y1 = poly[-1]
    for x2, y2 in poly:
        if (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1) < 0:
            return False
        x1, y1 = x2, y2
    return True


def clip_segment(poly, a: tuple[float, float], b: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The part of segment a-b inside a convex counter-clockwise polygon (Cyrus-Beck), or None."""
    t0, t1 = 0.0, 1.0
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    x1, y1 = poly[-1]
    for x2, y2 in poly:
        ex, ey = x2 - x1, y2 - y1
        # inside is left of the edge: cross(e, p - p1) >= 0
        num = ex * (ay - y1) - ey * (ax - x1)
        den = ex * dy - ey * dx
        x1, y1 = x2, y2
        if abs(den) < 1e-12:
            if num < 0:
                return None
            continue
        t = -num / den
        if den > 0:
            if t > t0:
                t0 = t
        elif t < t1:
            t1 = t
        if t0 > t1:
            return None
    return (ax + t0 * dx, ay + t0 * dy), (ax + t1 * dx, ay + t1 * dy)


@record
class OracleParams:
    """The oracle's noise model: how far each object type is seen, how often, and how precisely."""

    ball_range: float = quantity(5000.0, "mm", "farthest ball seen")
    ball_rate: float = quantity(0.9, "", "probability that a ball in view is seen")
    post_range: float = quantity(8000.0, "mm", "farthest goal post seen")
    post_rate: float = quantity(0.9, "", "probability that a goal post in view is seen")
    intersection_range: float = quantity(5000.0, "mm", "farthest line intersection seen")
    intersection_rate: float = quantity(0.6, "", "probability that an intersection in view is seen")
    line_range: float = quantity(5000.0, "mm", "field lines are cut at this distance")
    line_rate: float = quantity(0.6, "", "probability that a field line in view is seen")
    circle_range: float = quantity(3500.0, "mm", "farthest centre circle seen")
    circle_rate: float = quantity(0.2, "", "probability that the centre circle in view is seen")
    robot_range: float = quantity(4000.0, "mm", "farthest robot seen")
    robot_rate: float = quantity(0.6, "", "probability that a robot in view is seen")
    distance_noise: float = quantity(0.06, "", "standard deviation of distances relative to the distance")
    distance_noise_min: float = quantity(15.0, "mm", "smallest standard deviation of distances")
    bearing_noise: float = quantity(math.radians(2.0), "rad", "standard deviation of bearings")
    min_line_length: float = quantity(150.0, "mm", "length of a line that must be in view for it to be seen")


FOOTPRINT_MARGIN = 1.0
"""mm: a point (or a whole segment) farther than this outside a footprint's bounding box is out of
view without the polygon test; closer ones take the exact test, so the answer is the polygon's."""


def _bounded_footprint(rays: list[tuple[bool, float, float, float]], max_range: float) -> tuple:
    """(polygon, min x, max x, min y, max y): `footprint_polygon` and its bounding box widened by the margin."""
    pts = []
    for ground, x, y, d in rays:
        if ground:
            if d > max_range:
                x, y = x * max_range / d, y * max_range / d
        else:
            x, y = x * max_range, y * max_range
        pts.append((x, y))
    xs = [q[0] for q in pts]
    ys = [q[1] for q in pts]
    # counter-clockwise around the centre: the order `footprint_polygon` sorts into
    mx = sum(xs) / len(xs)
    my = sum(ys) / len(ys)
    atan2 = math.atan2
    poly = sorted(pts, key=lambda q: atan2(q[1] - my, q[0] - mx))
    m = FOOTPRINT_MARGIN
    return poly, min(xs) - m, max(xs) + m, min(ys) - m, max(ys) + m


def _cuts(rays: list[tuple[bool, float, float, float]], max_range: float) -> bool:
    """Whether cutting at `max_range` moves a ray's end (else every such range gives one polygon)."""
    for ground, _x, _y, d in rays:
        if not ground or d > max_range:
            return True
    return False


class OraclePerception(Module):
    """Percepts from ground truth with field-of-view limits, misses and noise.

    Per frame the camera's ground rays are computed once and cut at each object type's range; a
    point far outside a footprint's bounding box skips the polygon test. The random draws are the
    same, in the same order, as one `random()` per object in view and two normal draws per noisy
    measurement (`normal(0, s)` is `0 + s * standard_normal()` in numpy, so it is written so).
    """

    requires = (GroundTruth, RobotIdentity, FrameInfo, SensorReadings)
    uses = (MotionCommand,)
    provides = (BallPercept, GoalPercept, FieldFeaturePercept, RobotPercept)
    thread = COGNITION
    Params = OracleParams

    def __init__(self, memory, rng, params=None):
        super().__init__(memory, rng, params)
        self.field = SPL_2011
        self._posts = tuple((post.x, post.y, post.colour, post.side) for post in self.field.goal_posts)
        self._intersections = tuple((it.x, it.y, it.kind) for it in self.field.intersections)
        self._lines = tuple((line.x1, line.y1, line.x2, line.y2) for line in self.field.lines)

    def _me(self, truth: GroundTruth, ident: RobotIdentity):
        for r in truth.robots:
            if r.team == ident.team and r.player == ident.player:
                return r
        return None

    def _noisy(self, rx: float, ry: float) -> tuple[float, float, float, float, float, float]:
        """Noisy (rel_x, rel_y, distance, bearing, sigma_d, sigma_b) of a true relative point."""
        p = self.params
        d = math.hypot(rx, ry)
        b = math.atan2(ry, rx)
        sd = max(p.distance_noise_min, p.distance_noise * d)
        sb = p.bearing_noise
        gauss = self.rng.standard_normal
        dn = max(1.0, d + (0.0 + sd * gauss()))
        bn = b + (0.0 + sb * gauss())
        return dn * math.cos(bn), dn * math.sin(bn), dn, bn, sd, sb

    def update(self) -> None:
        mem = self.memory
        truth = mem.get(GroundTruth)
        ident = mem.get(RobotIdentity)
        sensors = mem.get(SensorReadings)
        me = self._me(truth, ident)
        if me is None or me.fallen or not me.active or len(sensors.joint_angles) <= _HEAD_PITCH:
            for t in self.provides:
                mem.set(t())
            return
        p = self.params
        camera = mem.get(MotionCommand).camera or "top"  # the camera streaming this frame
        joints = sensors.joint_angles
        rays = camera_footprint_rays(joints[_HEAD_YAW], joints[_HEAD_PITCH], camera, sensors.torso_height)
        c, s = math.cos(-me.theta), math.sin(-me.theta)
        mx, my = me.x, me.y
        random = self.rng.random
        noisy = _noise_model(p, self.rng.standard_normal)
        fp_cache: dict[float | None, tuple] = {}
        m = FOOTPRINT_MARGIN
        # `_cuts(rays, range)` for every range at once: a ray above the horizon, or one reaching farther
        sky = False
        farthest = 0.0
        for ground, _x, _y, d in rays:
            if not ground:
                sky = True
            elif d > farthest:
                farthest = d

        def footprint(rng_mm: float) -> tuple:
            # ranges that cut no ray share one polygon (the same points in the same order)
            key = rng_mm if sky or farthest > rng_mm else None
            got = fp_cache.get(key)
            if got is None:
                got = fp_cache[key] = _bounded_footprint(rays, rng_mm)
            return got

        # ball
        ball = BallPercept()
        dx, dy = truth.ball_x - mx, truth.ball_y - my
        bx, by = c * dx - s * dy, s * dx + c * dy
        # a footprint lies within its range: a point beyond it (and the margin) is out of view
        if bx * bx + by * by <= (p.ball_range + m) ** 2:
            poly, x0, x1, y0, y1 = footprint(p.ball_range)
            seen = x0 <= bx <= x1 and y0 <= by <= y1 and inside(poly, bx, by) and random() < p.ball_rate
        else:
            seen = False
        if seen:
            x, y, d, b, sd, sb = noisy(bx, by)
            ball = BallPercept(seen=True, rel_x=x, rel_y=y, distance=d, bearing=b, distance_sigma=sd, bearing_sigma=sb, confidence=p.ball_rate)
        mem.set(ball)

        # goal posts
        posts = []
        by_colour: dict[str, list[GoalPostPercept]] = {}
        rate, limit = p.post_rate, (p.post_range + m) ** 2
        poly = None
        for fx, fy, colour, side in self._posts:
            dx, dy = fx - mx, fy - my
            px, py = c * dx - s * dy, s * dx + c * dy
            if px * px + py * py > limit:
                continue
            if poly is None:
                poly, x0, x1, y0, y1 = footprint(p.post_range)
            if x0 <= px <= x1 and y0 <= py <= y1 and inside(poly, px, py) and random() < rate:
                x, y, d, b, sd, sb = noisy(px, py)
                gp = GoalPostPercept(colour=colour, side="unknown", rel_x=x, rel_y=y, distance=d, bearing=b, distance_sigma=sd, bearing_sigma=sb)
                posts.append(gp)
                by_colour.setdefault(colour, []).append((gp, side))
        whole = ""
        for colour, seen in by_colour.items():
            if len(seen) == 2:
                whole = colour
                for gp, side in seen:
                    gp.side = side
        mem.set(GoalPercept(posts=posts, whole_goal=whole))

        # field features
        feats = FieldFeaturePercept()
        found = feats.intersections
        poly, x0, x1, y0, y1 = footprint(p.intersection_range)
        rate = p.intersection_rate
        for fx, fy, kind in self._intersections:
            dx, dy = fx - mx, fy - my
            ix, iy = c * dx - s * dy, s * dx + c * dy
            if x0 <= ix <= x1 and y0 <= iy <= y1 and inside(poly, ix, iy) and random() < rate:
                x, y, d, b, sd, sb = noisy(ix, iy)
                found.append(IntersectionPercept(kind=kind, rel_x=x, rel_y=y, distance=d, bearing=b, distance_sigma=sd, bearing_sigma=sb))
        poly, x0, x1, y0, y1 = footprint(p.line_range)
        rate, min_length = p.line_rate, p.min_line_length
        for ax, ay, bx2, by2 in self._lines:
            dx, dy = ax - mx, ay - my
            ux, uy = c * dx - s * dy, s * dx + c * dy
            dx, dy = bx2 - mx, by2 - my
            vx, vy = c * dx - s * dy, s * dx + c * dy
            if (ux < x0 and vx < x0) or (ux > x1 and vx > x1) or (uy < y0 and vy < y0) or (uy > y1 and vy > y1):
                continue  # wholly beyond one side of the footprint's box
            seg = clip_segment(poly, (ux, uy), (vx, vy))
            if seg is None:
                continue
            (x1s, y1s), (x2s, y2s) = seg
            if math.hypot(x2s - x1s, y2s - y1s) < min_length or not random() < rate:
                continue
            n1, n2 = noisy(x1s, y1s), noisy(x2s, y2s)
            feats.lines.append(FieldLinePercept(x1=n1[0], y1=n1[1], x2=n2[0], y2=n2[1], sigma=max(n1[4], n2[4])))
        dx, dy = 0.0 - mx, 0.0 - my
        ccx, ccy = c * dx - s * dy, s * dx + c * dy
        if ccx * ccx + ccy * ccy <= (p.circle_range + m) ** 2:
            poly, x0, x1, y0, y1 = footprint(p.circle_range)
            seen = x0 <= ccx <= x1 and y0 <= ccy <= y1 and inside(poly, ccx, ccy) and random() < p.circle_rate
        else:
            seen = False
        if seen:
            x, y, d, b, sd, sb = noisy(ccx, ccy)
            feats.centre_circle_seen, feats.centre_circle_x, feats.centre_circle_y, feats.centre_circle_sigma = True, x, y, sd
        mem.set(feats)

        # robots
        mem.set(RobotPercept(robots=_seen_robots(truth, me, c, s, p, footprint, random, noisy)))


def _seen_robots(truth: GroundTruth, me, c: float, s: float, p, footprint, random, noisy) -> list[SeenRobot]:
    """The other active robots in the robot range's footprint that pass the recognition draw, with noise."""
    mx, my = me.x, me.y
    seen = []
    rate, limit = p.robot_rate, (p.robot_range + FOOTPRINT_MARGIN) ** 2
    poly = None
    for other in truth.robots:
        if other is me or not other.active:
            continue
        dx, dy = other.x - mx, other.y - my
        ox, oy = c * dx - s * dy, s * dx + c * dy
        if ox * ox + oy * oy > limit:
            continue
        if poly is None:
            poly, x0, x1, y0, y1 = footprint(p.robot_range)
        if x0 <= ox <= x1 and y0 <= oy <= y1 and inside(poly, ox, oy) and random() < rate:
            x, y, d, b, sd, sb = noisy(ox, oy)
            seen.append(SeenRobot(team=other.team, rel_x=x, rel_y=y, distance=d, bearing=b, distance_sigma=sd, bearing_sigma=sb))
    return seen


@record
class OracleRobotParams:
    """The robot part of the oracle's noise model (`OracleParams`' robot and noise fields, same defaults)."""

    robot_range: float = quantity(4000.0, "mm", "farthest robot seen")
    robot_rate: float = quantity(0.6, "", "probability that a robot in view is seen")
    distance_noise: float = quantity(0.06, "", "standard deviation of distances relative to the distance")
    distance_noise_min: float = quantity(15.0, "mm", "smallest standard deviation of distances")
    bearing_noise: float = quantity(math.radians(2.0), "rad", "standard deviation of bearings")


class OracleRobotPerception(Module):
    """The oracle's robot percepts alone, for configurations that read no other percept.

    With the ground-truth world model (headless behaviour games) the only percept any module reads
    is `RobotPercept` (the soccer behaviour's obstacles): ball, goal and field features would be
    computed and never read. This provider sees robots exactly as `OraclePerception` does (the same
    footprint, range, recognition rate and noise); its random draws are the robots' only.
    """

    requires = (GroundTruth, RobotIdentity, FrameInfo, SensorReadings)
    uses = (MotionCommand,)
    provides = (RobotPercept,)
    thread = COGNITION
    Params = OracleRobotParams

    def update(self) -> None:
        mem = self.memory
        truth = mem.get(GroundTruth)
        ident = mem.get(RobotIdentity)
        sensors = mem.get(SensorReadings)
        me = None
        for r in truth.robots:
            if r.team == ident.team and r.player == ident.player:
                me = r
                break
        if me is None or me.fallen or not me.active or len(sensors.joint_angles) <= _HEAD_PITCH:
            mem.set(RobotPercept())
            return
        p = self.params
        camera = mem.get(MotionCommand).camera or "top"
        joints = sensors.joint_angles
        rays = camera_footprint_rays(joints[_HEAD_YAW], joints[_HEAD_PITCH], camera, sensors.torso_height)
        c, s = math.cos(-me.theta), math.sin(-me.theta)

        def footprint(rng_mm: float) -> tuple:
            return _bounded_footprint(rays, rng_mm)

        noisy = _noise_model(p, self.rng.standard_normal)
        mem.set(RobotPercept(robots=_seen_robots(truth, me, c, s, p, footprint, self.rng.random, noisy)))


def _noise_model(p: OracleParams, gauss):
    """`OraclePerception._noisy` with the parameters bound (the same draws and arithmetic)."""
    dmin, drel, sb = p.distance_noise_min, p.distance_noise, p.bearing_noise
    hypot, atan2, cos, sin = math.hypot, math.atan2, math.cos, math.sin

    def noisy(rx: float, ry: float) -> tuple[float, float, float, float, float, float]:
        d = hypot(rx, ry)
        b = atan2(ry, rx)
        sd = max(dmin, drel * d)
        dn = max(1.0, d + (0.0 + sd * gauss()))
        bn = b + (0.0 + sb * gauss())
        return dn * cos(bn), dn * sin(bn), dn, bn, sd, sb

    return noisy


_HEAD_YAW = JOINT_INDEX["HeadYaw"]
_HEAD_PITCH = JOINT_INDEX["HeadPitch"]
