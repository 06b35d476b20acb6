"""The NAO H25 as data: joints, limits, link lengths and camera placement.

Lengths in mm, angles in rad, masses in kg. Public approximate figures; the simulated robot, the
camera model and the inverse kinematics all read them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

JOINT_NAMES: tuple[str, ...] = (
    "HeadYaw", "HeadPitch",
    "LShoulderPitch", "LShoulderRoll", "RShoulderPitch", "RShoulderRoll",
    "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll",
    "RHipYawPitch", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll",
)
"""The 18 simulated joints, in the order of `SensorReadings.joint_angles` and `MotionCommand.joint_targets`."""

JOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(JOINT_NAMES)}

JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "HeadYaw": (math.radians(-119.5), math.radians(119.5)),
    "HeadPitch": (math.radians(-38.5), math.radians(29.5)),
    "LShoulderPitch": (math.radians(-119.5), math.radians(119.5)),
    "LShoulderRoll": (math.radians(-18.0), math.radians(76.0)),
    "RShoulderPitch": (math.radians(-119.5), math.radians(119.5)),
    "RShoulderRoll": (math.radians(-76.0), math.radians(18.0)),
    "LHipYawPitch": (math.radians(-65.6), math.radians(42.4)),
    "LHipRoll": (math.radians(-21.7), math.radians(45.3)),
    "LHipPitch": (math.radians(-88.0), math.radians(27.7)),
    "LKneePitch": (math.radians(-5.3), math.radians(121.0)),
    "LAnklePitch": (math.radians(-68.2), math.radians(52.9)),
    "LAnkleRoll": (math.radians(-22.8), math.radians(44.1)),
    "RHipYawPitch": (math.radians(-65.6), math.radians(42.4)),
    "RHipRoll": (math.radians(-45.3), math.radians(21.7)),
    "RHipPitch": (math.radians(-88.0), math.radians(27.7)),
    "RKneePitch": (math.radians(-5.3), math.radians(121.0)),
    "RAnklePitch": (math.radians(-68.2), math.radians(52.9)),
    "RAnkleRoll": (math.radians(-44.1), math.radians(22.8)),
}
"""Joint position limits (rad). NAO convention: pitch positive bends forward/down, knee positive bends."""

HEAD_YAW_MAX_SPEED = math.radians(400.0)
"""rad/s, head yaw joint speed limit."""
HEAD_PITCH_MAX_SPEED = math.radians(400.0)
"""rad/s, head pitch joint speed limit."""


@dataclass(frozen=True)
class NaoDimensions:
    height: float = 573.0
    """Standing height (mm)."""
    mass: float = 5.2
    """Total mass (kg)."""
    neck_offset_z: float = 126.5
    """Head yaw joint above the torso origin (mm)."""
    shoulder_offset_y: float = 98.0
    """Shoulder joints from the torso's mid-plane (mm)."""
    shoulder_offset_z: float = 100.0
    """Shoulder joints above the torso origin (mm)."""
    upper_arm_length: float = 105.0
    """Shoulder to elbow (mm)."""
    lower_arm_length: float = 113.7
    """Elbow to hand (mm)."""
    hip_offset_y: float = 50.0
    """Hip joints from the torso's mid-plane (mm)."""
    hip_offset_z: float = 85.0
    """Hip joints below the torso origin (mm)."""
    thigh_length: float = 100.0
    """Hip to knee (mm)."""
    tibia_length: float = 102.9
    """Knee to ankle (mm)."""
    foot_height: float = 45.19
    """Ankle joint above the sole (mm)."""
    foot_length: float = 160.0
    """Sole length, toe to heel (mm)."""
    foot_width: float = 88.0
    """Sole width (mm)."""
    foot_forward: float = 30.0
    """Sole centre ahead of the ankle joint (mm)."""
    torso_width: float = 110.0
    """Torso box width (mm)."""
    torso_depth: float = 80.0
    """Torso box depth (mm)."""
    torso_height: float = 180.0
    """Torso box height, centred 45 mm above the torso origin (mm)."""
    head_radius: float = 60.0
    """Head sphere radius (mm)."""
    top_camera_x: float = 58.71
    """Top camera ahead of the head yaw joint (mm)."""
    top_camera_z: float = 63.64
    """Top camera above the head yaw joint (mm)."""
    top_camera_pitch: float = math.radians(1.2)
    """Top camera pitched down relative to the head (rad)."""
    bottom_camera_x: float = 50.71
    """Bottom camera ahead of the head yaw joint (mm)."""
    bottom_camera_z: float = 17.74
    """Bottom camera above the head yaw joint (mm)."""
    bottom_camera_pitch: float = math.radians(39.7)
    """Bottom camera pitched down relative to the head (rad)."""
    camera_width: int = 640
    """Image columns (px)."""
    camera_height: int = 480
    """Image rows (px)."""
    camera_fov_x: float = math.radians(60.97)
    """Horizontal field of view (rad)."""
    camera_fov_y: float = math.radians(47.64)
    """Vertical field of view (rad)."""

    @property
    def leg_length(self) -> float:
        return self.thigh_length + self.tibia_length

    @property
    def standing_torso_height(self) -> float:
        """Torso origin above the ground when standing with knees slightly bent (mm)."""
        return STAND_TORSO_HEIGHT


NAO = NaoDimensions()

STAND_KNEE = math.radians(40.0)
"""Knee angle of the standing/walking posture (rad)."""
STAND_HIP_PITCH = -STAND_KNEE / 2.0
STAND_ANKLE_PITCH = -STAND_KNEE / 2.0


def _stand_height() -> float:
    a, b = NAO.thigh_length, NAO.tibia_length
    # thigh tilted forward by -hip pitch, tibia back: vertical drop of each segment
    drop = a * math.cos(STAND_HIP_PITCH) + b * math.cos(STAND_HIP_PITCH + STAND_KNEE)
    return NAO.hip_offset_z + drop + NAO.foot_height


STAND_TORSO_HEIGHT = _stand_height()
"""Torso origin above the ground in the standing posture (mm)."""


def stand_posture() -> list[float]:
    """Joint angles (rad) of the standing posture, in `JOINT_NAMES` order."""
    q = [0.0] * len(JOINT_NAMES)
    for side in "LR":
        q[JOINT_INDEX[f"{side}HipPitch"]] = STAND_HIP_PITCH
        q[JOINT_INDEX[f"{side}KneePitch"]] = STAND_KNEE
        q[JOINT_INDEX[f"{side}AnklePitch"]] = STAND_ANKLE_PITCH
        q[JOINT_INDEX[f"{side}ShoulderPitch"]] = math.radians(90.0)
    q[JOINT_INDEX["LShoulderRoll"]] = math.radians(8.0)
    q[JOINT_INDEX["RShoulderRoll"]] = math.radians(-8.0)
    return q


WALK_MAX_VX = 200.0
"""Forward walk speed limit (mm/s), the 2011 walk."""
WALK_MAX_VX_BACK = 100.0
"""Backward walk speed limit (mm/s)."""
WALK_MAX_VY = 100.0
"""Sideways walk speed limit (mm/s)."""
WALK_MAX_OMEGA = math.radians(60.0)
"""Turn rate limit (rad/s)."""
WALK_ACC_X = 400.0
"""Forward acceleration limit (mm/s^2)."""
WALK_ACC_Y = 300.0
"""Sideways acceleration limit (mm/s^2)."""
WALK_ACC_OMEGA = math.radians(180.0)
"""Turn acceleration limit (rad/s^2)."""
