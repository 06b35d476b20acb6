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
class _LegGrid:
    """Per left-leg kick direction, a grid of ball positions in the torso frame; the right leg's
    kick is the left leg's mirrored (y and direction negated)."""

    x0: float
    """mm: ball x (forward, torso frame) of the grid's first row."""
    y0: float
    """mm: ball y (left) of the grid's first column."""
    cell: float
    """mm: grid spacing."""
    headings: np.ndarray
    """rad: the left leg's kick directions tabulated (ascending)."""

    def _heading_index(self, leg: str, heading: float) -> tuple[int, float]:
        """Index of the nearest tabulated direction, and the y sign (-1 for the right leg's mirror)."""
        sign = 1.0 if leg == "left" else -1.0
        i = int(np.argmin(np.abs(self.headings - sign * heading)))
        return i, sign

    def _cell(self, leg: str, heading: float, x: float, y: float, nx: int, ny: int) -> tuple[int, int, int, float] | None:
        """(direction index, ix, iy, y sign) of the ball at (x, y) mm for this kick; None off the grid."""
        i, sign = self._heading_index(leg, heading)
        ix = round((x - self.x0) / self.cell)
        iy = round((sign * y - self.y0) / self.cell)
        if not (0 <= ix < nx and 0 <= iy < ny):
            return None
        return i, ix, iy, sign


@dataclass(frozen=True)
class KickReach(_LegGrid):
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

    def depth_at(self, leg: str, heading: float, x: float, y: float) -> float:
        """mm the ball at (x, y) (torso frame) lies inside the reach of this kick; 0 outside."""
        c = self._cell(leg, heading, x, y, *self.depth.shape[1:])
        return 0.0 if c is None else float(self.depth[c[0], c[1], c[2]])

    def reachable(self, leg: str, heading: float, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether the kick engine takes this kick with the ball at (x, y), at least `margin` mm inside."""
        d = self.depth_at(leg, heading, x, y)
        return d > 0.0 and d >= margin

    def spot(self, leg: str, heading: float) -> tuple[float, float]:
        """mm (torso frame): the ball position deepest inside this kick's reach."""
        i, sign = self._heading_index(leg, heading)
        x, y = self.spots[i]
        return float(x), float(sign * y)


@dataclass(frozen=True)
class KickStrength(_LegGrid):
    """How much of the requested distance the kick engine gives the ball, by where the ball lies.

    Measured in the PyBullet world (`python -m tools.motion.kick_strength`, into
    `agent/motion/data/kick_strength.json`): inside the reach the foot meets the ball at full speed
    only over part of the region; near its far edge the swing is ending (a ball 220 mm ahead rolls a
    third of the way), near the stance foot or far out to the side the toe meets it off-centre. Per
    left-leg direction, per tabulated requested distance, per cell of a grid in the torso frame: the
    rolled distance over the requested one (0 where the engine refuses or the ball did not move) and
    the direction error. Mirrored for the right leg like `KickReach`. Units: mm, rad.
    """

    distances: np.ndarray
    """mm: the requested distances tabulated (ascending)."""
    ratio: np.ndarray
    """shape (distances, headings, nx, ny): rolled distance / requested distance."""
    heading_error: np.ndarray
    """rad, same shape: direction rolled minus direction requested (left leg's view)."""

    @classmethod
    def from_dict(cls, d: dict) -> "KickStrength":
        try:
            r = cls(float(d["x0_mm"]), float(d["y0_mm"]), float(d["cell_mm"]),
                    np.radians(np.asarray(d["headings_deg"], dtype=float)), np.asarray(d["distances_mm"], dtype=float),
                    np.asarray(d["ratio"], dtype=float), np.radians(np.asarray(d["heading_error_deg"], dtype=float)))
        except (KeyError, TypeError, ValueError) as exc:
            raise KickReachError(f"not a kick strength table ({exc})") from None
        shape = (len(r.distances), len(r.headings))
        if r.ratio.ndim != 4 or r.ratio.shape[:2] != shape or r.heading_error.shape != r.ratio.shape or r.cell <= 0.0 \
                or not np.all(np.isfinite(r.ratio)) or not np.all(np.isfinite(r.heading_error)) \
                or not np.all(np.diff(r.headings) > 0) or not np.all(np.diff(r.distances) > 0) or len(r.distances) == 0:
            raise KickReachError("not a kick strength table (ratio must be distances x headings x nx x ny, finite, "
                                 "like heading_error; headings and distances ascending)")
        return r

    def to_dict(self) -> dict:
        return {"x0_mm": self.x0, "y0_mm": self.y0, "cell_mm": self.cell,
                "headings_deg": [round(math.degrees(h), 3) for h in self.headings],
                "distances_mm": [float(v) for v in self.distances],
                "ratio": np.round(self.ratio, 3).tolist(),
                "heading_error_deg": np.round(np.degrees(self.heading_error), 2).tolist()}

    def at(self, leg: str, heading: float, distance: float, x: float, y: float) -> tuple[float, float]:
        """(ratio, heading error in rad, for this leg) of a kick with the ball at (x, y) mm (torso
        frame): the nearest tabulated direction and cell, linear between the tabulated distances."""
        c = self._cell(leg, heading, x, y, *self.ratio.shape[2:])
        if c is None:
            return 0.0, 0.0
        i, ix, iy, sign = c
        ratio = np.interp(distance, self.distances, self.ratio[:, i, ix, iy])
        err = np.interp(distance, self.distances, self.heading_error[:, i, ix, iy])
        return float(ratio), float(sign * err)
