"""Light motion: `MotionRequest` to walk and kick commands for the light world (headless games).

The light world moves discs, so no joint trajectory is needed: this provider limits the walk
speeds (the light world then applies the walk's acceleration and noise, as the PyBullet world does
for the motion engine), moves the head towards its targets at the joints' speed limit, and runs a
kick as the kick engine times it: from a rising `MotionRequest.kick` the robot stands still with
`kick_active` set for `kick_duration` s, and `strike_delay` s after the request the command says
`kick_strike` with the requested leg, direction and distance - the moment the engine's foot meets
the ball, when the light world gives the ball the kick engine's measured result (the fast kick,
`MotionRequest.kick_fast`, has its own shorter times). Both times are the kick engine's, measured
in the PyBullet world by `python -m tools.sim.kick_outcome` (`tools/sim/data/kick_outcome.json`;
a test keeps them equal). Like the engine's Check Ball, the
kick is refused `check_ball_time` s after the request when the ball (the ball model's, robot-relative)
is out of the foot's reach for the requested direction (the engine's reach table, `spl.kick_reach`),
or after `check_ball_max` s when no ball is known: the robot stood for nothing, as in the PyBullet
world. While fallen nothing walks or kicks.

It runs on the cognition thread (30 Hz) after the behaviour: the light world holds each command
until the next one, as the PyBullet world holds the last command it got.
"""

from __future__ import annotations

from agent.framework.module import COGNITION, Module
from agent.memory.blocks import BallModel, FrameInfo, MotionCommand, MotionRequest, SensorReadings
from spl.kick_reach import KickReach
from spl.records import quantity, record, text
from spl.nao import (
    HEAD_PITCH_MAX_SPEED,
    HEAD_YAW_MAX_SPEED,
    JOINT_INDEX,
    JOINT_LIMITS,
    WALK_MAX_OMEGA,
    WALK_MAX_VX,
    WALK_MAX_VX_BACK,
    WALK_MAX_VY,
    stand_posture,
)

HEAD_YAW = JOINT_INDEX["HeadYaw"]
HEAD_PITCH = JOINT_INDEX["HeadPitch"]
YAW_LIMITS = JOINT_LIMITS["HeadYaw"]
PITCH_LIMITS = JOINT_LIMITS["HeadPitch"]
YAW_LO, YAW_HI = YAW_LIMITS
PITCH_LO, PITCH_HI = PITCH_LIMITS


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


@record
class LightMotionParams:
    strike_delay: float = quantity(1.44, "s", "from the kick request to the ball moving (the kick engine's, measured)")
    kick_duration: float = quantity(2.62, "s", "how long the kick engine's kick takes (measured)")
    default_kick_distance: float = quantity(2000.0, "mm", "kick distance when a request names none (the motion engine's default)")
    check_ball_time: float = quantity(0.30, "s", "from the kick request to the kick engine's reach test (head settling and three camera frames)")
    check_ball_max: float = quantity(0.70, "s", "the kick is given up after this long when no ball is known (the kick engine's Check Ball)")
    fast_strike_delay: float = quantity(0.53, "s", "the fast kick (`MotionRequest.kick_fast`): from the request to the ball moving (measured)")
    fast_kick_duration: float = quantity(1.2, "s", "... how long it takes (measured)")
    fast_check_ball_time: float = quantity(0.09, "s", "... from the request to the reach test (head settling and one camera frame)")
    kick_reach: str = text("agent/motion/data/kick_reach.json", "the kick engine's reach table (`python -m tools.motion.kick_reach`), relative to the repository root")


class LightMotion(Module):
    requires = (FrameInfo, SensorReadings, MotionRequest)
    uses = (BallModel,)
    provides = (MotionCommand,)
    thread = COGNITION
    Params = LightMotionParams
    data_files = {"kick_reach": "json"}

    def __init__(self, memory, rng, params=None, data=None):
        super().__init__(memory, rng, params, data)
        self.reach = KickReach.from_dict(self.data["kick_reach"])
        self.checked = False
        self.refused = 0
        """kicks refused by the reach test so far"""
        self.joints = stand_posture()
        self.prev_kick_request = False
        self.kick_start = -1.0
        self.kick: tuple[str, float, float] | None = None
        self.struck = False
        self.fast = False
        """the running kick is the fast kick"""
        self.last_time = -1.0

    def update(self) -> None:
        m = self.memory
        req = m.get(MotionRequest)
        sensors = m.get(SensorReadings)
        frame = m.get(FrameInfo)
        t = frame.sim_time
        dt = t - self.last_time if self.last_time >= 0.0 else 0.0
        self.last_time = t
        p = self.params

        rising = req.kick and not self.prev_kick_request
        self.prev_kick_request = req.kick
        if sensors.fallen:
            self.kick_start = -1.0
        elif rising and self.kick_start < 0.0:
            distance = req.kick_distance if req.kick_distance > 0 else p.default_kick_distance
            self.kick = (req.kick_leg, req.kick_heading, distance)
            self.kick_start = t
            self.fast = req.kick_fast
            self.struck = self.checked = False
        kicking = False
        strike = False
        if self.kick_start >= 0.0 and not self.checked:
            self._check_ball(t - self.kick_start)
        if self.kick_start >= 0.0:
            elapsed = t - self.kick_start
            if elapsed >= (p.fast_kick_duration if self.fast else p.kick_duration):
                self.kick_start = -1.0
            else:
                kicking = True
                if not self.struck and elapsed >= (p.fast_strike_delay if self.fast else p.strike_delay):
                    strike = self.struck = True
        vx = vy = om = 0.0
        if not kicking and not req.stand and not sensors.fallen:
            vx = _clamp(req.walk_vx, -WALK_MAX_VX_BACK, WALK_MAX_VX)
            vy = _clamp(req.walk_vy, -WALK_MAX_VY, WALK_MAX_VY)
            om = _clamp(req.walk_omega, -WALK_MAX_OMEGA, WALK_MAX_OMEGA)
        q = self.joints
        yaw, pitch = q[HEAD_YAW], q[HEAD_PITCH]
        step = HEAD_YAW_MAX_SPEED * dt
        yaw += _clamp(_clamp(req.head_yaw, YAW_LO, YAW_HI) - yaw, -step, step)
        step = HEAD_PITCH_MAX_SPEED * dt
        pitch += _clamp(_clamp(req.head_pitch, PITCH_LO, PITCH_HI) - pitch, -step, step)
        if yaw != q[HEAD_YAW] or pitch != q[HEAD_PITCH]:
            q = self.joints = list(q)  # a new list: the previous command keeps its own
            q[HEAD_YAW], q[HEAD_PITCH] = yaw, pitch
        leg, heading, distance = self.kick if (strike and self.kick) else ("", 0.0, 0.0)
        m.set(MotionCommand(tick=frame.tick, walk_vx=vx, walk_vy=vy, walk_omega=om, joint_targets=q, kick_active=kicking,
                            camera=req.camera or "top", kick_strike=strike, kick_leg=leg, kick_heading=heading, kick_distance=distance,
                            kick_fast=strike and self.fast))

    def _check_ball(self, elapsed: float) -> None:
        """The kick engine's Check Ball: the leg (when the request left it open) and the reach test."""
        p = self.params
        if elapsed < (p.fast_check_ball_time if self.fast else p.check_ball_time):
            return
        ball = self.memory.get(BallModel) if self.memory.has(BallModel) else None
        if ball is None or not ball.valid:
            if elapsed >= p.check_ball_max:
                self.kick_start, self.checked = -1.0, True
                self.refused += 1
            return
        self.checked = True
        leg, heading, distance = self.kick
        if leg not in ("left", "right"):
            leg = "left" if ball.rel_y >= 0.0 else "right"
        self.kick = (leg, heading, distance)
        if not self.reach.reachable(leg, heading, ball.rel_x, ball.rel_y):
            self.kick_start = -1.0
            self.refused += 1
