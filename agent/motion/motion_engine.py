"""The motion engine: the IK walk, head control and the report's kick engine, every 10 ms tick.

Provides `MotionCommand` on the motion thread. Walk speeds are limited (2011 walk limits and
acceleration limits) and sent to the body, whose walk model moves the robot; the legs step
through the inverse kinematics. Head targets from `MotionRequest` are followed at the joint speed
limits. A rising `MotionRequest.kick` starts the kick state machine (`agent.motion.kick_engine`;
with the fast kick's durations when `kick_fast` is set), which stops the walk, fixes the head
during Check Ball and takes the ball position from the camera frames' `BallPercept`; `MotionCommand.kick_active` is set for the whole kick. While the
robot is fallen nothing walks or kicks (a running kick is aborted).

The calibrated kick distance model comes from the file the `kick_model` parameter names (read by
the configuration layer and handed to the constructor).
"""

from __future__ import annotations

import math

from agent.framework.module import MOTION, Module
from agent.memory.blocks import BallPercept, FrameInfo, MotionCommand, MotionRequest, SensorReadings
from agent.motion.head import HeadController, look_at
from agent.motion.kick_engine import (
    BallObservation,
    KickDistanceModel,
    KickEngine,
    KickGeometry,
    KickRequest,
    KickTiming,
    fast_kick_timing,
)
from agent.motion.walk import GaitParameters, WalkGait, WalkLimits
from spl.nao import HEAD_PITCH_MAX_SPEED, HEAD_YAW_MAX_SPEED, JOINT_INDEX
from spl.records import nested, quantity, record, text

TICK = 0.01
"""s per motion tick."""


@record
class MotionEngineParams:
    """The motion engine: walk limits and gait, head speeds, the kick engine's geometry and timing, the kick distance model."""

    kick_model: str = text("agent/motion/data/kick_model.json",
                           "the calibrated kick distance model (JSON: a, b, t_min, t_max; `spl calibrate-kick`), relative to the repository root")
    kick_default_distance: float = quantity(2000.0, "mm", "kick distance when a request names none")
    check_ball_look_x: float = quantity(150.0, "mm", "Check Ball: the head looks at this point in front of the robot (bottom camera)")
    check_ball_look_y: float = quantity(0.0, "mm", "Check Ball: ... at this offset to the left")
    head_yaw_speed: float = quantity(HEAD_YAW_MAX_SPEED, "rad/s", "fastest head yaw")
    head_pitch_speed: float = quantity(HEAD_PITCH_MAX_SPEED, "rad/s", "fastest head pitch")
    walk: WalkLimits = nested(WalkLimits, "walk speed and acceleration limits")
    gait: GaitParameters = nested(GaitParameters, "the stepping leg motion")
    kick: KickGeometry = nested(KickGeometry, "the kick's foot path")
    kick_timing: KickTiming = nested(KickTiming, "the kick's state durations")
    fast_kick_timing: KickTiming = nested(KickTiming, "the fast kick's state durations (`MotionRequest.kick_fast`)", factory=fast_kick_timing)


class MotionEngine(Module):
    requires = (FrameInfo, SensorReadings)
    uses = (MotionRequest, BallPercept)
    provides = (MotionCommand,)
    thread = MOTION
    Params = MotionEngineParams
    data_files = {"kick_model": "json"}

    def __init__(self, memory, rng, params=None, data=None):
        super().__init__(memory, rng, params, data)
        p = self.params
        self.walk = WalkGait(p.walk, p.gait)
        self.model = KickDistanceModel.from_dict(self.data["kick_model"])
        self.kick = KickEngine(self.model, p.kick, p.kick_timing,
                               check_ball_head=look_at(p.check_ball_look_x, p.check_ball_look_y, 0.0, camera="bottom"),
                               fast_timing=p.fast_kick_timing)
        self.head = HeadController(yaw_speed=p.head_yaw_speed, pitch_speed=p.head_pitch_speed)
        self.prev_kick_request = False
        self.last_camera_index = -1

    def _fresh_ball(self, frame: FrameInfo) -> BallObservation | None:
        """The ball of this tick's camera frame, when one arrived and saw it."""
        if not frame.camera_frame or frame.camera_index == self.last_camera_index:
            return None
        self.last_camera_index = frame.camera_index
        percept = self.memory.get(BallPercept)
        if not percept.seen:
            return None
        return BallObservation(percept.rel_x, percept.rel_y)

    def update(self) -> None:
        m = self.memory
        req = m.get(MotionRequest)
        sensors = m.get(SensorReadings)
        frame = m.get(FrameInfo)
        ball = self._fresh_ball(frame)

        rising = req.kick and not self.prev_kick_request
        self.prev_kick_request = req.kick
        if sensors.fallen:
            self.kick.abort("fallen")
        elif rising and not self.kick.active:
            distance = req.kick_distance if req.kick_distance > 0 else self.params.kick_default_distance
            self.kick.start(KickRequest(leg=req.kick_leg, heading=req.kick_heading, distance=distance, fast=req.kick_fast))

        camera = req.camera or "top"
        vx = vy = om = 0.0
        if self.kick.active:
            out = self.kick.step(TICK, ball)
            self.walk.reset()
            kicking = out.active
            q = out.joint_targets or list(self.walk.stand)
            head_target = out.head_fixed or (req.head_yaw, req.head_pitch)
            camera = out.camera or camera
        else:
            kicking = False
            walk_request = (0.0, 0.0, 0.0) if (req.stand or sensors.fallen) else (req.walk_vx, req.walk_vy, req.walk_omega)
            (vx, vy, om), q = self.walk.step(TICK, *walk_request)
            head_target = (req.head_yaw, req.head_pitch)
        yaw, pitch = self.head.step(TICK, *head_target)
        q[JOINT_INDEX["HeadYaw"]] = yaw
        q[JOINT_INDEX["HeadPitch"]] = pitch
        m.set(MotionCommand(tick=frame.tick, walk_vx=vx, walk_vy=vy, walk_omega=om, joint_targets=q,
                            kick_active=kicking, camera=camera))

    @property
    def kick_state(self) -> str:
        return self.kick.state

    @property
    def last_kick(self):
        """The record of the last finished or aborted kick."""
        return self.kick.last_record


def requested_heading_error(achieved: float, requested: float) -> float:
    """Smallest signed angle from requested to achieved (rad)."""
    return (achieved - requested + math.pi) % (2.0 * math.pi) - math.pi
