"""The kick engine's reach: where the ball must lie for a kick of each leg and direction.

The kick engine (`agent.motion.kick_engine.plan_kick`) refuses a kick in Check Ball when the ball
is out of its foot's reach for the requested direction: the contact point would move more than a
few centimetres off the kick line, or the swing foot's path has no inverse-kinematics solution.
That test runs the leg's inverse kinematics along the whole path (several milliseconds), so it is
tabulated once (`python -m tools.motion.kick_reach`, into `agent/motion/data/kick_reach.json`) and
read through this record by the behaviour (where to put the ball, whether to kick now) and by the
light world's motion (which refuses the same kicks the engine refuses).

The table holds, per left-leg kick direction (robot frame, 5 degree steps over the leg's range),
the *depth* of every ball position of a 5 mm grid in the torso frame: its distance (mm) inside the
reachable region, 0 outside. A right-leg kick is the left-leg kick mirrored (y and direction
negated). Units: mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class KickReachError(ValueError):
    """A kick reach table that is malformed."""


@dataclass(frozen=True)
class KickReach:
    x0: float
    """mm: ball x (forward, torso frame) of the grid's first row."""
    y0: float
    """mm: ball y (left) of the grid's first column."""
    cell: float
    """mm: grid spacing."""
    headings: np.ndarray
    """rad: the left leg's kick directions tabulated (ascending)."""
    depth: np.ndarray
    """mm, shape (headings, nx, ny): distance of each ball position inside the reachable region."""
    spots: np.ndarray
    """mm, shape (headings, 2): the deepest ball position of each direction (where to align)."""

    @classmethod
    def from_dict(cls, d: dict) -> "KickReach":
        try:
            headings = np.radians(np.asarray(d["headings_deg"], dtype=float))
            depth = np.asarray(d["depth_mm"], dtype=float)
            r = cls(float(d["x0_mm"]), float(d["y0_mm"]), float(d["cell_mm"]), headings, depth, np.zeros((len(headings), 2)))
        except (KeyError, TypeError, ValueError) as exc:
            raise KickReachError(f"not a kick reach table ({exc})") from None
        if depth.ndim != 3 or depth.shape[0] != len(headings) or len(headings) == 0 or r.cell <= 0.0 \
                or not np.all(np.isfinite(depth)) or not np.all(np.diff(headings) > 0):
            raise KickReachError("not a kick reach table (depth must be headings x nx x ny, finite; headings ascending)")
        for i in range(len(headings)):
            ix, iy = np.unravel_index(int(np.argmax(depth[i])), depth[i].shape)
            r.spots[i] = (r.x0 + ix * r.cell, r.y0 + iy * r.cell)
        return r

    def to_dict(self) -> dict:
        return {"x0_mm": self.x0, "y0_mm": self.y0, "cell_mm": self.cell,
                "headings_deg": [round(math.degrees(h), 3) for h in self.headings],
                "depth_mm": [[[round(float(v), 1) for v in row] for row in grid] for grid in self.depth]}

    def _heading_index(self, leg: str, heading: float) -> tuple[int, float]:
        """Index of the nearest tabulated direction, and the y sign (-1 for the right leg's mirror)."""
        sign = 1.0 if leg == "left" else -1.0
        h = sign * heading
        i = int(np.argmin(np.abs(self.headings - h)))
        return i, sign

    def depth_at(self, leg: str, heading: float, x: float, y: float) -> float:
        """mm the ball at (x, y) (torso frame) lies inside the reach of this kick; 0 outside."""
        i, sign = self._heading_index(leg, heading)
        ix = round((x - self.x0) / self.cell)
        iy = round((sign * y - self.y0) / self.cell)
        nx, ny = self.depth.shape[1:]
        if not (0 <= ix < nx and 0 <= iy < ny):
            return 0.0
        return float(self.depth[i, ix, iy])

    def reachable(self, leg: str, heading: float, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether the kick engine takes this kick with the ball at (x, y), at least `margin` mm inside."""
        d = self.depth_at(leg, heading, x, y)
        return d > 0.0 and d >= margin

    def spot(self, leg: str, heading: float) -> tuple[float, float]:
        """mm (torso frame): the ball position deepest inside this kick's reach."""
        i, sign = self._heading_index(leg, heading)
        x, y = self.spots[i]
        return float(x), float(sign * y)
