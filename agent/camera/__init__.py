"""Camera model and the camera-matrix module (report section 3.3)."""

from agent.camera.model import (
    NAO_INTRINSICS,
    CameraCalibration,
    CameraModel,
    Intrinsics,
    camera_in_field,
    camera_in_ground,
    head_chain,
)

__all__ = [
    "NAO_INTRINSICS",
    "CameraCalibration",
    "CameraModel",
    "Intrinsics",
    "camera_in_field",
    "camera_in_ground",
    "head_chain",
]
