"""What a robot logs, how often, and the Foxglove views of it.

`AgentLog` is the block sink the runtime writes to (`write(topic, record, t)`) and the place the
interface hands camera images and team-communication events. Topics are prefixed per robot
(`/blue/1/...`, see `logs.recorder`). What is written (`LogPolicy`):

* every block as its typed channel (`/blue/1/RobotPose`, protobuf), only when it differs from
  the last one written on its channel (a reader holds the last value, so nothing is lost);
* `FrameInfo` every tick (the ticks a replay counts);
* the motion-rate blocks: `SensorReadings` in full on camera frames (what cognition reads),
  every `motion_every` ticks, and whenever one of its discrete fields (flags) changes, the only
  part of it the motion modules read between camera frames; `MotionCommand` every
  `motion_every` ticks and when a discrete field changes, and a digest of every tick's command
  (`MotionCommandDigests`, one message a camera frame), so a replay checks every command exactly
  (`agent.interfaces.replay`);
* the filters' full state (`OpponentTracks`, `OpponentModel`, `LocalizationModels`,
  `TeamMessageOut`, `CameraMatrix`, `VisionDebug`) every `beliefs_every` camera frames;
* the camera every `images_every` camera frames as a JPEG `foxglove.CompressedImage`
  (`/blue/1/camera/image`, frame `blue/1/camera_top`) with the frame's detections as
  `foxglove.ImageAnnotations` (`/blue/1/camera/detections`) and the intrinsics as
  `foxglove.CameraCalibration`; the raw YUYV `CameraImage` too with `raw_images` (for
  `spl replay --from images`);
* the robot's beliefs as a `foxglove.SceneUpdate` in the field frame (`/blue/1/belief`: own pose
  with its uncertainty, ball, opponents, teammates as they shared themselves) every
  `scene_every` camera frames;
* the behaviour as `foxglove.Log` lines when its role, kick or task tree changes
  (`/blue/1/log/behaviour`) and every team-communication event (`/blue/1/log/teamcomm`, one
  message a tick, a line an event).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from typing import Any

import cv2
import msgspec
import numpy as np
from foxglove.messages import (
    CameraCalibration,
    Duration,
    CircleAnnotation,
    Color,
    CompressedImage,
    ImageAnnotations,
    Point2,
    PointsAnnotation,
    PointsAnnotationType,
    SceneEntity,
    SceneUpdate,
    TextAnnotation,
)

from agent.memory.blocks import (
    BallModel,
    BallPercept,
    BehaviourTrace,
    FieldFeaturePercept,
    FrameInfo,
    GoalPercept,
    MotionCommand,
    OpponentModel,
    RobotIdentity,
    RobotPercept,
    RobotPose,
    SensorReadings,
    TeamMessagesIn,
)
from agent.memory.vision_blocks import CameraImage, CameraMatrix
from agent.vision.camera_matrix import camera_model_from_block
from logs.recorder import Recorder
from logs.scene import FIELD_FRAME, ball_entity, colour, ellipse, log_line, robot_body, robot_entity, robot_frame, stamp
from spl.camera import NAO_INTRINSICS
from spl.field import SPL_2011
from spl.records import integer, pack, record, records


@record
class MotionCommandDigests:
    """Fingerprints of the `MotionCommand` of every tick since the previous message (one message
    per camera frame): a replay compares the commands it regenerates with these, tick by tick."""

    first_tick: int = integer(0, "tick", "tick of the first digest")
    digests: list[int] = records("per tick from first_tick on: the first 8 bytes of the BLAKE2b hash of the command's MessagePack bytes, as a signed integer")


def command_digest(cmd: MotionCommand) -> int:
    return int.from_bytes(hashlib.blake2b(pack(cmd), digest_size=8).digest(), "little", signed=True)


@dataclass
class LogPolicy:
    """How much a robot logs (the defaults keep a robot's log near 100 KB per simulated second)."""

    images_every: int = 30
    """camera frames between logged camera images (0: none; 1: every frame)."""
    raw_images: bool = False
    """also log the raw YUYV `CameraImage` at that rate (lossless, for `spl replay --from images`)."""
    jpeg_quality: int = 60
    """JPEG quality of the logged camera images (OpenCV, 0..100)."""
    motion_every: int = 10
    """ticks between full motion-rate blocks (SensorReadings, MotionCommand) besides camera frames and discrete changes."""
    beliefs_every: int = 10
    """camera frames between the filters' full state (the `sampled` blocks)."""
    scene_every: int = 6
    """camera frames between the belief scenes (0: none)."""
    sampled: tuple[str, ...] = ("OpponentTracks", "OpponentModel", "LocalizationModels", "TeamMessageOut", "CameraMatrix", "VisionDebug")
    live_camera_every: int = 0
    """camera frames between images sent to the live view only (0: this robot's camera is not shown live)."""

    @classmethod
    def everything(cls) -> "LogPolicy":
        """Every block every time it is written (replayed logs, debugging)."""
        return cls(images_every=1, motion_every=1, beliefs_every=1, scene_every=1)


def _discrete(record: Any) -> tuple:
    """The flags, enums and integers of a record (what changes stepwise)."""
    return tuple(v for v in msgspec.structs.astuple(record) if isinstance(v, (bool, int, str)) and not isinstance(v, float))


_NUMBER = re.compile(r"-?\d+(\.\d+)?(e-?\d+)?")
TEAMCOMM_LEVEL = {"sent": "debug", "delivered": "debug", "duplicated": "info", "dropped": "warning", "corrupted": "warning", "rejected": "warning"}
_WHITE = Color(r=1.0, g=1.0, b=1.0, a=1.0)
_CLEAR = Color(r=0.0, g=0.0, b=0.0, a=0.0)


class AgentLog:
    """The robot's log: typed blocks by the policy, and the Foxglove views derived from them."""

    def __init__(self, recorder: Recorder, identity: RobotIdentity, policy: LogPolicy | None = None) -> None:
        self.recorder = recorder
        self.identity = identity
        self.policy = policy or LogPolicy()
        self.frame = FrameInfo()
        self._discrete: dict[str, tuple] = {}
        self._image: CameraImage | None = None
        self._live_image: CameraImage | None = None
        self._digests: list[int] = []
        self._digest_start = 0
        self._digest_time = 0.0
        self._teamcomm: list[tuple[str, str, float]] = []
        self._last_trace_key: tuple | None = None
        self.team = str(identity.team)
        self.player = identity.player
        self._held: list[tuple[Any, tuple]] | None = None

    # ---- holding the writes of a tick -------------------------------------------------------------
    def hold(self) -> None:
        """From now on keep the writes (blocks, images, frame views) in order instead of encoding
        them, until `release`: the simulator interface holds a tick's log while it computes and
        answers, and writes it afterwards, while the field server steps the physics."""
        if self._held is None:
            self._held = []

    def release(self) -> None:
        """Write everything held, in the order it came, and stop holding."""
        held, self._held = self._held, None
        if held:
            for method, args in held:
                method(*args)

    def write(self, topic: str, block: Any, sim_time: float) -> None:
        if self._held is not None:
            self._held.append((self._write, (topic, block, sim_time)))
            return
        self._write(topic, block, sim_time)

    def image(self, image: CameraImage) -> None:
        """A camera image captured this frame (logged with the frame's detections in `frame_done`)."""
        if self._held is not None:
            self._held.append((self._image_now, (image,)))
            return
        self._image_now(image)

    def frame_done(self, memory) -> None:
        """After the tick's modules ran: the views of this frame."""
        if self._held is not None:
            self._held.append((self._frame_done_now, (memory,)))
            return
        self._frame_done_now(memory)

    # ---- the runtime's blocks -----------------------------------------------------------------
    def _write(self, topic: str, block: Any, sim_time: float) -> None:
        name = topic.lstrip("/")
        p = self.policy
        rec = self.recorder
        if isinstance(block, FrameInfo):
            self._flush_teamcomm()
            if block.camera_frame:
                self._flush_digests()
            self.frame = block
            rec.write(name, block, sim_time)
            return
        tick, camera = self.frame.tick, self.frame.camera_frame
        if isinstance(block, (SensorReadings, MotionCommand)):
            if isinstance(block, MotionCommand):
                if not self._digests:
                    self._digest_start = block.tick
                self._digests.append(command_digest(block))
                self._digest_time = sim_time
                camera = False  # commands are not what cognition reads
            d = _discrete(block) if not isinstance(block, MotionCommand) else (block.kick_active, str(block.camera), len(block.joint_targets))
            changed = self._discrete.get(name) != d
            self._discrete[name] = d
            if camera or changed or p.motion_every <= 1 or tick % p.motion_every == 0:
                rec.write(name, block, sim_time)
            return
        if name == "teamcomm":
            rec.write(name, block, sim_time)
            ev = block
            self._teamcomm.append((f"{ev.kind} {ev.side} #{ev.sequence} {ev.sender or '?'} -> {ev.receiver or 'team'}"
                                   + (f": {ev.reason}" if ev.reason else ""), TEAMCOMM_LEVEL.get(ev.kind, "info"), sim_time))
            return
        if name in p.sampled and p.beliefs_every > 1 and self.frame.camera_index % p.beliefs_every != 0:
            return
        rec.write(name, block, sim_time, changes_only=True)
        if isinstance(block, BehaviourTrace):
            self._behaviour(block, sim_time)

    # ---- what the interface hands over ------------------------------------------------------------
    def _image_now(self, image: CameraImage) -> None:
        every = self.policy.images_every
        if every > 0 and image.frame_index % every == 0:
            self._image = image
            if self.policy.raw_images:
                self.recorder.write("CameraImage", image, image.sim_time)
        live = self.policy.live_camera_every
        if live > 0 and image.frame_index % live == 0 and self._image is None:
            self._live_image = image

    def _frame_done_now(self, memory) -> None:
        f = self.frame
        if self._image is not None:
            self._camera_views(self._image, memory, f.sim_time, self.recorder.write_message)
            self._image = None
        if self._live_image is not None:
            self._camera_views(self._live_image, memory, f.sim_time, self.recorder.publish)
            self._live_image = None
        every = self.policy.scene_every
        if f.camera_frame and every > 0 and f.camera_index % every == 0:
            self.recorder.write_message("belief", self.belief_scene(memory, f.sim_time), f.sim_time)

    # ---- views ----------------------------------------------------------------------------------
    def belief_scene(self, memory, t: float) -> SceneUpdate:
        """Own pose with its uncertainty, the ball, opponents, and teammates as they shared themselves."""
        team, player = self.team, self.player
        other = "red" if team == "blue" else "blue"
        base = f"{team}/{player}/belief"
        life = max(0.5, 2.0 * self.policy.scene_every / 30.0)
        entities: list[SceneEntity] = []
        pose = memory.get(RobotPose)
        if pose.valid:
            c = pose.covariance
            ell = ellipse(pose.x, pose.y, c[0], c[1], c[4], "uncertainty") if len(c) >= 5 else None
            entities.append(robot_entity(f"{base}/self", t, team, player, pose.x, pose.y, pose.theta, alpha=0.45,
                                         label=f"{team[0].upper()}{player} belief", lifetime=life, spheres=[ell]))
        ball = memory.get(BallModel)
        if ball.valid:
            c = ball.covariance
            ell = ellipse(ball.x, ball.y, c[0], c[1], c[3], "ball", alpha=0.25) if len(c) >= 4 else None
            entities.append(ball_entity(f"{base}/ball", t, ball.x, ball.y, SPL_2011.ball_radius * 1.5, alpha=0.5, lifetime=life, spheres=[ell]))
        opponents = memory.get(OpponentModel).opponents
        if opponents:
            ells = [ellipse(o.x, o.y, o.covariance[0], o.covariance[1], o.covariance[5], other, alpha=0.2) if len(o.covariance) >= 6 else None
                    for o in opponents]
            entities.append(SceneEntity(timestamp=stamp(t), frame_id=FIELD_FRAME, id=f"{base}/opponents", lifetime=Duration.from_secs(life),
                                        cylinders=[robot_body(o.x, o.y, other, 0.3) for o in opponents], spheres=[e for e in ells if e is not None]))
        for m in memory.get(TeamMessagesIn).latest:
            if m.player == player:
                continue
            entities.append(robot_entity(f"{base}/teammate/{m.player}", t, team, m.player, m.x, m.y, m.theta, fallen=m.fallen,
                                         penalized=m.penalized, alpha=0.25, lifetime=life, text=False))
            if m.ball_age < 2.0:
                entities.append(ball_entity(f"{base}/teammate/{m.player}/ball", t, m.ball_x, m.ball_y, SPL_2011.ball_radius, alpha=0.3,
                                            lifetime=life))
        return SceneUpdate(entities=entities)

    def _camera_views(self, image: CameraImage, memory, t: float, emit) -> None:
        """The image as JPEG, its calibration and the frame's detections, given to `emit`
        (the recorder's `write_message`, or `publish` for the live view only)."""
        frame_id = robot_frame(self.team, self.player, f"camera_{image.camera}")
        yuyv = np.frombuffer(image.data, np.uint8).reshape(image.height, image.width, 2)
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(yuyv, cv2.COLOR_YUV2BGR_YUYV), [cv2.IMWRITE_JPEG_QUALITY, self.policy.jpeg_quality])
        if not ok:
            return
        ts = stamp(t)
        emit("camera/image", CompressedImage(timestamp=ts, frame_id=frame_id, data=jpeg.tobytes(), format="jpeg"), t)
        cm = memory.get(CameraMatrix) if memory.has(CameraMatrix) else None
        k = (cm.fx, cm.fy, cm.cx, cm.cy) if cm is not None and cm.fx > 0 else (NAO_INTRINSICS.fx, NAO_INTRINSICS.fy, NAO_INTRINSICS.cx, NAO_INTRINSICS.cy)
        fx, fy, cx, cy = k
        emit("camera/calibration", CameraCalibration(
            timestamp=ts, frame_id=frame_id, width=image.width, height=image.height, distortion_model="plumb_bob", D=[0.0] * 5,
            K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0], R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]), t)
        emit("camera/detections", detections(memory, t, cm if cm is not None and cm.valid else None), t)

    def _behaviour(self, trace: BehaviourTrace, t: float) -> None:
        key = (str(trace.role), trace.kick_choice, tuple(_NUMBER.sub("#", ln) for ln in trace.lines))
        if key == self._last_trace_key:
            return
        self._last_trace_key = key
        head = f"role {trace.role or '-'}" + (f" ({trace.role_reason})" if trace.role_reason else "")
        if trace.kick_choice:
            head += f"; kick {trace.kick_choice}: {trace.kick_reason}"
        text = "\n".join([head, *trace.lines])
        self.recorder.write_message("log/behaviour", log_line(t, text, f"{self.team}/{self.player}/behaviour",
                                                              "warning" if trace.kick_choice else "info"), t)

    def _flush_digests(self) -> None:
        if self._digests:
            self.recorder.write("MotionCommandDigests", MotionCommandDigests(first_tick=self._digest_start, digests=self._digests), self._digest_time)
            self._digests = []

    def _flush_teamcomm(self) -> None:
        if self._teamcomm:
            order = ("debug", "info", "warning", "error")
            level = max((lv for _, lv, _ in self._teamcomm), key=order.index)
            t = self._teamcomm[0][2]
            text = "\n".join(line for line, _, _ in self._teamcomm)
            self.recorder.write_message("log/teamcomm", log_line(t, text, f"{self.team}/{self.player}/teamcomm", level), t)
            self._teamcomm = []

    def close(self) -> None:
        """Write what is still pending (held writes, the last digests and team-comm lines) and finish the file."""
        if not self.recorder.closed:
            self.release()
            self._flush_teamcomm()
            self._flush_digests()
        self.recorder.close()


def detections(memory, t: float, camera: CameraMatrix | None) -> ImageAnnotations:
    """The frame's percepts drawn on its image: the ball, goal posts, robots (image positions) and,
    with a camera matrix, the field lines and intersections seen (ground points projected)."""
    ts = stamp(t)
    circles, points, texts = [], [], []
    ball = memory.get(BallPercept)
    if ball.seen:
        circles.append(CircleAnnotation(timestamp=ts, position=Point2(x=ball.image_x, y=ball.image_y), diameter=max(4.0, 2 * ball.radius_px),
                                        thickness=2.0, outline_color=colour("ball"), fill_color=_CLEAR))
        texts.append(TextAnnotation(timestamp=ts, position=Point2(x=ball.image_x + ball.radius_px + 4, y=ball.image_y), text=f"ball {ball.distance:.0f} mm",
                                    font_size=14.0, text_color=colour("ball"), background_color=_CLEAR))
    for post in memory.get(GoalPercept).posts:
        c = colour(f"{post.colour}_goal") if f"{post.colour}_goal" in ("yellow_goal", "blue_goal") else _WHITE
        points.append(PointsAnnotation(timestamp=ts, type=PointsAnnotationType.LineStrip, thickness=3.0, outline_color=c,
                                       points=[Point2(x=post.image_x, y=post.image_y), Point2(x=post.image_x, y=post.image_y - 60.0)]))
        texts.append(TextAnnotation(timestamp=ts, position=Point2(x=post.image_x + 4, y=post.image_y - 60.0),
                                    text=f"{post.colour} post {post.side}", font_size=12.0, text_color=c, background_color=_CLEAR))
    for r in memory.get(RobotPercept).robots:
        c = colour(r.team) if r.team in ("blue", "red") else _WHITE
        points.append(PointsAnnotation(timestamp=ts, type=PointsAnnotationType.LineLoop, thickness=2.0, outline_color=c,
                                       points=[Point2(x=r.image_x - 25, y=r.image_y), Point2(x=r.image_x + 25, y=r.image_y),
                                               Point2(x=r.image_x + 25, y=r.image_y - 90), Point2(x=r.image_x - 25, y=r.image_y - 90)]))
        texts.append(TextAnnotation(timestamp=ts, position=Point2(x=r.image_x + 28, y=r.image_y - 90), text=f"robot {r.team}",
                                    font_size=12.0, text_color=c, background_color=_CLEAR))
    if camera is not None:
        model = camera_model_from_block(camera)
        ff = memory.get(FieldFeaturePercept)
        ends = np.array([[x, y, 0.0] for ln in ff.lines for x, y in ((ln.x1, ln.y1), (ln.x2, ln.y2))]).reshape(-1, 3)
        if len(ends):
            pix = model.project(ends)[0].reshape(-1, 2, 2)
            pts = [Point2(x=float(u), y=float(v)) for seg in pix if np.isfinite(seg).all() for u, v in seg]
            if pts:
                points.append(PointsAnnotation(timestamp=ts, type=PointsAnnotationType.LineList, thickness=2.0,
                                               outline_color=Color(r=0.2, g=1.0, b=1.0, a=1.0), points=pts))
        for it in ff.intersections:
            u, v = model.project(np.array([[it.rel_x, it.rel_y, 0.0]]))[0][0]
            if np.isfinite(u) and np.isfinite(v):
                circles.append(CircleAnnotation(timestamp=ts, position=Point2(x=float(u), y=float(v)), diameter=10.0, thickness=2.0,
                                                outline_color=Color(r=1.0, g=0.2, b=1.0, a=1.0), fill_color=_CLEAR))
                texts.append(TextAnnotation(timestamp=ts, position=Point2(x=float(u) + 6, y=float(v)), text=it.kind, font_size=12.0,
                                            text_color=Color(r=1.0, g=0.2, b=1.0, a=1.0), background_color=_CLEAR))
    return ImageAnnotations(circles=circles, points=points, texts=texts)
