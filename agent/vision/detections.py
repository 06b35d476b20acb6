"""What the vision pipeline reports (robot-relative ground frame, mm, rad; image px)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


class GroundPoint:
    """A detection with a robot-relative ground position `rel_x`, `rel_y` (mm)."""

    rel_x: float
    rel_y: float

    @property
    def distance(self) -> float:
        return math.hypot(self.rel_x, self.rel_y)

    @property
    def bearing(self) -> float:
        return math.atan2(self.rel_y, self.rel_x)


@dataclass
class BallDetection(GroundPoint):
    image_x: float
    image_y: float
    radius_px: float
    rel_x: float
    rel_y: float
    distance_sigma: float
    bearing_sigma: float
    confidence: float
    rescan: bool = False
    """Found by the high-resolution re-scan."""


@dataclass
class PostDetection(GroundPoint):
    colour: str
    side: str
    image_x: float
    image_y: float
    """Row of the post's base (or of the lowest visible part)."""
    top_y: float
    width_px: float
    rel_x: float
    rel_y: float
    distance_sigma: float
    bearing_sigma: float
    base_visible: bool
    method: str
    """How the distance was found: base, top or width."""


@dataclass
class LineDetection:
    kind: str
    """line or curve (by the angle between the two halves on the ground)."""
    x1: float
    y1: float
    x2: float
    y2: float
    sigma: float
    half_angle: float
    """Angle between the two halves of the segment on the ground (rad)."""
    image_u: np.ndarray = field(default_factory=lambda: np.zeros(0))
    image_v: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ground: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    circle: tuple[float, float, float] | None = None
    """Three-point circle (centre x, centre y, radius) of a curve."""
    on_centre_circle: bool = False

    @property
    def length(self) -> float:
        return math.hypot(self.x2 - self.x1, self.y2 - self.y1)


@dataclass
class IntersectionDetection(GroundPoint):
    kind: str
    rel_x: float
    rel_y: float
    distance_sigma: float
    bearing_sigma: float


@dataclass
class CircleDetection:
    rel_x: float
    rel_y: float
    radius: float
    sigma: float
    points: int
    arc: float
    """Angular extent of the arc seen (rad)."""


@dataclass
class RobotDetection(GroundPoint):
    team: str
    image_x: float
    image_y: float
    rel_x: float
    rel_y: float
    distance_sigma: float
    bearing_sigma: float
    bbox: tuple[float, float, float, float]
    """(u0, v0, u1, v1) image box from the band to the feet."""
    feet_found: bool
