"""Basic motion: walk-speed pass-through with a stepping gait, head control and a simple kick.

Runs every 10 ms tick. The walk: the requested speeds are limited and sent to the body; the legs
step (hip, knee and ankle pitch swing in anti-phase at a cadence that grows with speed) so they
visibly move in camera images. The head moves to its targets at the joint speed limit. The kick:
a fixed joint trajectory of one leg (lift and draw back, swing forward through the ball, return)
whose swing time sets its strength; the walk stops while it runs.
The kick engine of the report replaces this by configuration.
"""

from __future__ import annotations

import math

from agent.framework.module import MOTION, Module
from agent.memory.blocks import FrameInfo, MotionCommand, MotionRequest, SensorReadings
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

TICK = 0.01


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def _smooth(a: float) -> float:
    """Smooth 0..1 ramp (cosine)."""
    a = _clamp(a, 0.0, 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * a)


class BasicMotion(Module):
    requires = (FrameInfo, SensorReadings)
    uses = (MotionRequest,)
    provides = (MotionCommand,)
    thread = MOTION
    parameters = {
        "step_frequency": 2.0,  # Hz at full speed
        "step_amplitude": 0.22,  # rad of hip pitch swing at full forward speed
        "step_lift": 0.35,  # rad of extra knee bend of the swing leg
        "kick_lift_time": 0.30,  # s
        "kick_swing_time": 0.13,  # s
        "kick_hold_time": 0.10,  # s
        "kick_return_time": 0.35,  # s
    }

    def __init__(self, memory, rng, params=None):
        super().__init__(memory, rng, params)
        self.stand = stand_posture()
        self.phase = 0.0
        self.head = [0.0, 0.0]
        self.kick_leg = ""
        self.kick_t = -1.0
        self.prev_kick_request = False

    def _kick_targets(self, q: list[float]) -> bool:
        """Joint targets of the running kick; False when it has ended."""
        p = self.params
        t = self.kick_t
        t1 = p["kick_lift_time"]
        t2 = t1 + p["kick_swing_time"]
        t3 = t2 + p["kick_hold_time"]
        t4 = t3 + p["kick_return_time"]
        if t >= t4:
            return False
        side = "L" if self.kick_leg == "left" else "R"
        hip, knee, ankle = JOINT_INDEX[f"{side}HipPitch"], JOINT_INDEX[f"{side}KneePitch"], JOINT_INDEX[f"{side}AnklePitch"]
        back = (0.30, 0.75, -0.25)  # deltas from the stand posture: hip back, knee bent, toes up
        fwd = (-0.55, -0.55, -0.05)  # hip forward, knee straight
        if t < t1:
            a, src, dst = _smooth(t / t1), (0, 0, 0), back
        elif t < t2:
            a, src, dst = (t - t1) / (t2 - t1), back, fwd  # linear: constant swing speed
        elif t < t3:
            a, src, dst = 1.0, fwd, fwd
        else:
            a, src, dst = _smooth((t - t3) / (t4 - t3)), fwd, (0, 0, 0)
        for j, s0, s1 in zip((hip, knee, ankle), src, dst):
            q[j] = self.stand[j] + s0 + a * (s1 - s0)
        return True

    def update(self) -> None:
        m = self.memory
        req = m.get(MotionRequest)
        sensors = m.get(SensorReadings)
        frame = m.get(FrameInfo)
        q = list(self.stand)

        # kick start on a new request, never while fallen or kicking
        if req.kick and not self.prev_kick_request and self.kick_t < 0 and not sensors.fallen:
            self.kick_leg = req.kick_leg or "left"
            self.kick_t = 0.0
        self.prev_kick_request = req.kick

        vx = vy = om = 0.0
        kicking = False
        if self.kick_t >= 0:
            kicking = self._kick_targets(q)
            self.kick_t = self.kick_t + TICK if kicking else -1.0
        if not kicking and not req.stand and not sensors.fallen:
            vx = _clamp(req.walk_vx, -WALK_MAX_VX_BACK, WALK_MAX_VX)
            vy = _clamp(req.walk_vy, -WALK_MAX_VY, WALK_MAX_VY)
            om = _clamp(req.walk_omega, -WALK_MAX_OMEGA, WALK_MAX_OMEGA)
            effort = max(abs(vx) / WALK_MAX_VX, abs(vy) / WALK_MAX_VY, abs(om) / WALK_MAX_OMEGA)
            if effort > 0.02:
                p = self.params
                self.phase = (self.phase + TICK * p["step_frequency"] * (0.6 + 0.4 * effort)) % 1.0
                s = math.sin(2 * math.pi * self.phase)
                amp = p["step_amplitude"] * (vx / WALK_MAX_VX)
                for side, sign in (("L", 1.0), ("R", -1.0)):
                    swing = max(0.0, sign * s)
                    q[JOINT_INDEX[f"{side}HipPitch"]] += -sign * amp * s - 0.5 * p["step_lift"] * swing
                    q[JOINT_INDEX[f"{side}KneePitch"]] += p["step_lift"] * swing
                    q[JOINT_INDEX[f"{side}AnklePitch"]] += -0.5 * p["step_lift"] * swing + sign * amp * s
                    q[JOINT_INDEX[f"{side}ShoulderPitch"]] += sign * 0.8 * amp * s

        # head at its speed limit
        for i, (name, target, vmax) in enumerate((("HeadYaw", req.head_yaw, HEAD_YAW_MAX_SPEED), ("HeadPitch", req.head_pitch, HEAD_PITCH_MAX_SPEED))):
            lo, hi = JOINT_LIMITS[name]
            target = _clamp(target, lo, hi)
            step = _clamp(target - self.head[i], -vmax * TICK, vmax * TICK)
            self.head[i] += step
            q[JOINT_INDEX[name]] = self.head[i]

        m.set(MotionCommand(tick=frame.tick, walk_vx=vx, walk_vy=vy, walk_omega=om, joint_targets=q,
                            kick_active=kicking, camera=req.camera or "top"))
