"""Foxglove scene pieces shared by the field server's and the robots' logs (SDK messages).

Everything is drawn in the `field` frame (metres, z up; the project's field coordinates are mm),
so the truth in `field.mcap` and each robot's beliefs in its own log line up when the files
are opened together. The colours of the scene are `COLOURS`: one table for the logs, the live
view and `spl view`.
"""

from __future__ import annotations

import math

from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Duration,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from spl.field import FieldGeometry
from spl.nao import NAO, STAND_TORSO_HEIGHT

FIELD_FRAME = "field"

COLOURS: dict[str, tuple[float, float, float]] = {
    "blue": (0.12, 0.35, 0.95),
    "red": (0.93, 0.16, 0.35),
    "ball": (1.0, 0.5, 0.0),
    "carpet": (0.16, 0.5, 0.2),
    "line": (1.0, 1.0, 1.0),
    "yellow_goal": (0.95, 0.85, 0.1),
    "blue_goal": (0.2, 0.45, 1.0),
    "fallen": (0.3, 0.3, 0.3),
    "penalized": (0.55, 0.55, 0.55),
    "uncertainty": (1.0, 1.0, 0.3),
}
"""RGB 0..1 of everything the scene, the live view and the match videos draw."""

ROBOT_RADIUS = 0.1
"""m: the drawn robot's body (a cylinder of the NAO's torso width)."""


_COLOURS_MADE: dict[tuple[str, float], Color] = {}
"""Colours made so far (SDK messages are immutable, so one object serves every message)."""


def colour(name: str, alpha: float = 1.0) -> Color:
    made = _COLOURS_MADE.get((name, alpha))
    if made is None:
        r, g, b = COLOURS[name]
        made = _COLOURS_MADE[(name, alpha)] = Color(r=r, g=g, b=b, a=alpha)
    return made


_DURATIONS: dict[float, Duration] = {}


def _lifetime(seconds: float) -> Duration | None:
    """The `Duration` of an entity's lifetime (None for 0: forever), made once per value."""
    if seconds <= 0:
        return None
    made = _DURATIONS.get(seconds)
    if made is None:
        made = _DURATIONS[seconds] = Duration.from_secs(seconds)
    return made


def stamp(sim_time: float) -> Timestamp:
    ns = max(0, int(round(sim_time * 1e9)))
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def yaw(theta: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))


def euler(roll: float, pitch: float, yaw_: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the quaternion of z-y-x (yaw, pitch, roll) Euler angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw_ / 2), math.sin(yaw_ / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quaternion(q: tuple[float, float, float, float]) -> Quaternion:
    return Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])


def rotation(roll: float, pitch: float, yaw_: float) -> Quaternion:
    return quaternion(euler(roll, pitch, yaw_))


def pose(x_mm: float, y_mm: float, z_m: float = 0.0, theta: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x_mm / 1000.0, y=y_mm / 1000.0, z=z_m), orientation=yaw(theta))


def _segment(x1: float, y1: float, x2: float, y2: float) -> list[Point3]:
    return [Point3(x=x1 / 1000.0, y=y1 / 1000.0, z=0.002), Point3(x=x2 / 1000.0, y=y2 / 1000.0, z=0.002)]


def field_entities(g: FieldGeometry, sim_time: float = 0.0) -> list[SceneEntity]:
    """The carpet, the lines, the centre circle, penalty marks and both goals."""
    t = stamp(sim_time)
    carpet = CubePrimitive(pose=pose(0.0, 0.0, -0.005), size=Vector3(x=g.carpet_length / 1000.0, y=g.carpet_width / 1000.0, z=0.01),
                           color=colour("carpet"))
    points: list[Point3] = []
    for ln in g.lines:
        points += _segment(ln.x1, ln.y1, ln.x2, ln.y2)
    lines = [LinePrimitive(type=LinePrimitiveLineType.LineList, pose=pose(0, 0), thickness=g.line_width / 1000.0, points=points,
                           color=colour("line"))]
    r = g.centre_circle_radius
    circle = [Point3(x=r * math.cos(a) / 1000.0, y=r * math.sin(a) / 1000.0, z=0.002)
              for a in (2 * math.pi * i / 64 for i in range(65))]
    lines.append(LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=pose(0, 0), thickness=g.line_width / 1000.0, points=circle,
                               color=colour("line")))
    marks = [CubePrimitive(pose=pose(*g.penalty_mark(c), 0.002), size=Vector3(x=0.1, y=0.1, z=0.002), color=colour("line"))
             for c in ("yellow", "blue")]
    entities = [SceneEntity(timestamp=t, frame_id=FIELD_FRAME, id="field/carpet", cubes=[carpet] + marks, lines=lines)]
    h = g.goal_height / 1000.0
    d = 2 * g.goal_post_radius / 1000.0
    for c in ("yellow", "blue"):
        posts = [CylinderPrimitive(pose=pose(p.x, p.y, h / 2), size=Vector3(x=d, y=d, z=h), color=colour(f"{c}_goal"))
                 for p in g.posts_of(c)]
        x = g.goal_x(c)
        bar = CubePrimitive(pose=pose(x, 0.0, h), size=Vector3(x=d, y=(g.goal_width + 2 * g.goal_post_radius) / 1000.0, z=d),
                            color=colour(f"{c}_goal"))
        entities.append(SceneEntity(timestamp=t, frame_id=FIELD_FRAME, id=f"field/{c}_goal", cylinders=posts, cubes=[bar]))
    return entities


def field_scene(g: FieldGeometry, sim_time: float = 0.0) -> SceneUpdate:
    return SceneUpdate(entities=field_entities(g, sim_time))


_ROBOT_HEIGHT = STAND_TORSO_HEIGHT / 1000.0 + 0.15
"""m: the drawn robot's height."""
_BODY_SIZE = Vector3(x=2 * ROBOT_RADIUS, y=2 * ROBOT_RADIUS, z=_ROBOT_HEIGHT)
_NOSE_SIZE = Vector3(x=0.06, y=0.04, z=0.04)
_LYING_SIZE = Vector3(x=_ROBOT_HEIGHT, y=NAO.torso_width / 1000.0 * 1.6, z=0.1)


def robot_body(x: float, y: float, team: str, alpha: float = 1.0, theta: float = 0.0) -> CylinderPrimitive:
    """A standing robot's body as one cylinder."""
    return CylinderPrimitive(pose=pose(x, y, _ROBOT_HEIGHT / 2, theta), size=_BODY_SIZE, color=colour(team, alpha))


def robot_entity(entity_id: str, sim_time: float, team: str, player: int, x: float, y: float, theta: float,
                 fallen: bool = False, penalized: bool = False, alpha: float = 1.0, label: str = "",
                 lifetime: float = 0.0, spheres: list | None = None, nose: bool = True, text: bool = True) -> SceneEntity:
    """A robot: a team-coloured body with a nose showing its heading; lying flat when fallen,
    grey and labelled when penalized. `nose` and `text` off draw a plain body (smaller messages)."""
    height = _ROBOT_HEIGHT
    if fallen:
        body = CubePrimitive(pose=pose(x, y, 0.06, theta), size=_LYING_SIZE, color=colour("penalized" if penalized else team, alpha))
        cubes, cylinders = [body], []
    else:
        cylinders = [robot_body(x, y, "penalized" if penalized else team, alpha, theta)]
        cubes = [CubePrimitive(pose=pose(x + 110 * math.cos(theta), y + 110 * math.sin(theta), height * 0.85, theta),
                               size=_NOSE_SIZE, color=colour("line", alpha))] if nose else []
    words = label or f"{team[0].upper()}{player}"
    if penalized:
        words += " penalized"
    elif fallen:
        words += " fallen"
    texts = [TextPrimitive(pose=pose(x, y, height + 0.15), billboard=True, font_size=14.0, scale_invariant=True,
                           color=colour(team, 1.0), text=words)] if text or penalized or fallen else []
    return SceneEntity(timestamp=stamp(sim_time), frame_id=FIELD_FRAME, id=entity_id, cubes=cubes, cylinders=cylinders, texts=texts,
                       spheres=[x for x in spheres or [] if x is not None], lifetime=_lifetime(lifetime))


def ball_entity(entity_id: str, sim_time: float, x: float, y: float, radius_mm: float, alpha: float = 1.0,
                lifetime: float = 0.0, spheres: list | None = None) -> SceneEntity:
    d = 2 * radius_mm / 1000.0
    ball = SpherePrimitive(pose=pose(x, y, radius_mm / 1000.0), size=Vector3(x=d, y=d, z=d), color=colour("ball", alpha))
    return SceneEntity(timestamp=stamp(sim_time), frame_id=FIELD_FRAME, id=entity_id,
                       spheres=[ball] + [x for x in spheres or [] if x is not None],
                       lifetime=_lifetime(lifetime))


def ellipse(x: float, y: float, cxx: float, cxy: float, cyy: float, colour_name: str, alpha: float = 0.35,
            sigmas: float = 2.0) -> SpherePrimitive | None:
    """A flat ellipse covering `sigmas` standard deviations of a 2-D position covariance (mm^2);
    None for a covariance that is not finite and positive."""
    if not all(math.isfinite(v) for v in (x, y, cxx, cxy, cyy)):
        return None
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    disc = math.sqrt(max(0.0, tr * tr / 4 - det))
    l1, l2 = tr / 2 + disc, tr / 2 - disc
    if l1 <= 0 or l2 < 0:
        return None
    angle = 0.5 * math.atan2(2 * cxy, cxx - cyy)
    a, b = sigmas * math.sqrt(l1) / 1000.0 * 2, sigmas * math.sqrt(max(l2, 1.0)) / 1000.0 * 2
    return SpherePrimitive(pose=pose(x, y, 0.01, angle), size=Vector3(x=max(a, 0.01), y=max(b, 0.01), z=0.005),
                           color=colour(colour_name, alpha))


# ---- the truth ---------------------------------------------------------------------------------
TRUTH_LIFETIME = 0.5
"""s: a true robot or ball not drawn again within this time disappears (a robot taken off)."""


def robot_frame(team: str, player: int, part: str) -> str:
    """Frame id of a robot's part: `blue/1/base`, `blue/1/head`, `blue/1/camera_top`, ..."""
    return f"{team}/{player}/{part}"


def truth_scene(truth, sim_time: float, ball_radius_mm: float) -> SceneUpdate:
    """The true robots (team colours, fallen and penalized shown) and the ball (`spl.messages.GroundTruth`)."""
    entities = [robot_entity(f"truth/{r.team}/{r.player}", sim_time, str(r.team), r.player, r.x, r.y, r.theta,
                             fallen=r.fallen, penalized=r.penalized, lifetime=TRUTH_LIFETIME)
                for r in truth.robots if r.active]
    entities.append(ball_entity("truth/ball", sim_time, truth.ball_x, truth.ball_y, ball_radius_mm, lifetime=TRUTH_LIFETIME))
    return SceneUpdate(entities=entities)


def _mul(a: tuple, b: tuple) -> tuple[float, float, float, float]:
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


OPTICAL = euler(-math.pi / 2, 0.0, -math.pi / 2)
"""Camera body axes (x forward, y left, z up) to the optical axes images use (z forward, x right, y down)."""


_NECK = Vector3(x=0.0, y=0.0, z=(STAND_TORSO_HEIGHT + NAO.neck_offset_z) / 1000.0)
"""The head frame's place on the base frame."""
_CAMERAS = tuple((cam, Vector3(x=dx / 1000.0, y=0.0, z=dz / 1000.0), quaternion(_mul(euler(0.0, pitch, 0.0), OPTICAL)))
                 for cam, (dx, dz, pitch) in (("top", (NAO.top_camera_x, NAO.top_camera_z, NAO.top_camera_pitch)),
                                              ("bottom", (NAO.bottom_camera_x, NAO.bottom_camera_z, NAO.bottom_camera_pitch))))
"""Each camera's name, place and optical rotation on the head frame (fixed)."""
_ROBOT_FRAMES: dict[tuple[str, int], tuple[str, str, tuple[str, ...]]] = {}


def _robot_frames(team: str, player: int) -> tuple[str, str, tuple[str, ...]]:
    """A robot's base, head and camera frame ids (`_CAMERAS` order), made once per robot."""
    made = _ROBOT_FRAMES.get((team, player))
    if made is None:
        made = _ROBOT_FRAMES[(team, player)] = (robot_frame(team, player, "base"), robot_frame(team, player, "head"),
                                                tuple(robot_frame(team, player, f"camera_{cam}") for cam, _, _ in _CAMERAS))
    return made


def truth_transforms(truth, sim_time: float):
    """`foxglove.FrameTransforms`: field -> each robot's base -> head (yaw, pitch) -> both cameras (optical frames)."""
    from foxglove.messages import FrameTransform, FrameTransforms

    t = stamp(sim_time)
    out = []
    for r in truth.robots:
        if not r.active:
            continue
        base, head, cameras = _robot_frames(str(r.team), r.player)
        out.append(FrameTransform(timestamp=t, parent_frame_id=FIELD_FRAME, child_frame_id=base,
                                  translation=Vector3(x=r.x / 1000.0, y=r.y / 1000.0, z=0.0), rotation=yaw(r.theta)))
        out.append(FrameTransform(timestamp=t, parent_frame_id=base, child_frame_id=head, translation=_NECK,
                                  rotation=rotation(0.0, r.head_pitch, r.head_yaw)))
        for camera_frame, (_, place, turn) in zip(cameras, _CAMERAS):
            out.append(FrameTransform(timestamp=t, parent_frame_id=head, child_frame_id=camera_frame, translation=place, rotation=turn))
    return FrameTransforms(transforms=out)


def log_line(sim_time: float, text: str, name: str, level: str = "info"):
    """A `foxglove.Log` line."""
    from foxglove.messages import Log, LogLevel

    levels = {"debug": LogLevel.Debug, "info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}
    return Log(timestamp=stamp(sim_time), level=levels[level], message=text, name=name)


def referee_text(ev) -> str:
    """One line for a referee event (`spl.protocol.RefereeEvent`)."""
    if ev.kind == "goal":
        return f"goal in the {ev.goal_colour} goal (last touch {ev.last_touch_team} {ev.last_touch_player})"
    if ev.kind == "ball_out":
        return f"ball out over the {ev.out_side.replace('_', ' ')} at ({ev.x:.0f}, {ev.y:.0f}) mm (last touch {ev.last_touch_team} {ev.last_touch_player})"
    if ev.kind in ("robot_inactive", "robot_active"):
        return f"{ev.team} {ev.player} {'left the match' if ev.kind == 'robot_inactive' else 'is back'}"
    if ev.kind == "penalty":
        text = f"{'advisory: ' if ev.advisory else ''}{ev.penalty} called on {ev.team} {ev.player} at ({ev.x:.0f}, {ev.y:.0f}) mm"
        if ev.other_team:
            text += f" against {ev.other_team} {ev.other_player}"
        return text + (f": {ev.evidence}" if ev.evidence else "")
    if ev.kind == "robot_removed":
        return f"{ev.team} {ev.player} carried off the field" + (f" ({ev.penalty})" if ev.penalty else "")
    if ev.kind == "robot_returned":
        return f"{ev.team} {ev.player} back on the field"
    return ev.kind + (f": {ev.evidence}" if ev.evidence else "")


def game_state_text(gs) -> str:
    """One line for a game state (`spl.messages.GameState`): state, half, score, clock, penalties."""
    score = " : ".join(f"{t.team} {t.score}" for t in gs.teams)
    pen = [f"{t.team} {i}" for t in gs.teams for i, p in enumerate(t.penalties, start=1) if int(p)]
    half = "first half" if gs.first_half else "second half"
    text = f"{gs.state} ({half}), {score}, {gs.secs_remaining:.0f} s left"
    if gs.kicking_team:
        text += f", kick-off {gs.kicking_team}"
    if pen:
        text += ", penalized: " + ", ".join(pen)
    return text
