"""Tabulates the kick engine's reach (`spl.kick_reach`) from the engine's own Check Ball test.

For every left-leg kick direction over the leg's range (5 degree steps) and every ball position of
a 5 mm grid in the torso frame, `plan_kick` is asked whether it takes the kick, for the shortest
and the longest kick of the calibrated distance model (their wind-ups differ); a position counts
as reachable when both are taken. The depth of each reachable position (its distance to the
nearest unreachable one) is written to `agent/motion/data/kick_reach.json`, which the soccer
behaviour and the light motion load. Takes about a minute.

    python -m tools.motion.kick_reach [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import cv2
import numpy as np

from agent.motion.kick_engine import DEFAULT_MODEL_PATH, KickDistanceModel, KickGeometry, plan_kick
from spl.kick_reach import KickReach

DEFAULT_PATH = os.path.join(os.path.dirname(DEFAULT_MODEL_PATH), "kick_reach.json")
X_RANGE = (30.0, 300.0)
Y_RANGE = (-130.0, 200.0)
CELL = 5.0
DISTANCES = (600.0, 3700.0)


def reachable_mask(heading: float, model: KickDistanceModel, geometry: KickGeometry, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """(nx, ny) bool: the left-leg kick in direction `heading` (rad) is taken for every distance."""
    mask = np.zeros((len(xs), len(ys)), dtype=bool)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            mask[i, j] = all(plan_kick(float(x), float(y), "left", heading, d, model.interpolation_time(d), model, geometry)[0] is not None
                             for d in DISTANCES)
    return mask


def depth_of(mask: np.ndarray, cell: float) -> np.ndarray:
    """mm: each reachable cell's distance to the nearest unreachable one (the grid's border counts as
    unreachable)."""
    padded = np.pad(mask.astype(np.uint8), 1)
    d = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    return d * cell


def tabulate(model: KickDistanceModel, geometry: KickGeometry = KickGeometry()) -> dict:
    xs = np.arange(X_RANGE[0], X_RANGE[1] + 0.5 * CELL, CELL)
    ys = np.arange(Y_RANGE[0], Y_RANGE[1] + 0.5 * CELL, CELL)
    lo, hi = -math.degrees(geometry.angle_inside), math.degrees(geometry.angle_outside)
    headings = list(np.arange(lo, hi + 1e-6, 5.0))
    if headings[-1] < hi - 1e-6:
        headings.append(hi)
    depth = np.array([depth_of(reachable_mask(math.radians(h), model, geometry, xs, ys), CELL) for h in headings])
    reach = KickReach(float(xs[0]), float(ys[0]), CELL, np.radians(headings), depth, np.zeros((len(headings), 2)))
    return {"generated_by": "python -m tools.motion.kick_reach", "distances_mm": list(DISTANCES), **reach.to_dict()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.motion.kick_reach", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=DEFAULT_PATH, help=f"table file (default {os.path.relpath(DEFAULT_PATH)})")
    args = ap.parse_args(argv)
    table = tabulate(KickDistanceModel.load())
    with open(args.out, "w") as fh:
        json.dump(table, fh, separators=(",", ":"))
        fh.write("\n")
    print(f"wrote {args.out}: {len(table['headings_deg'])} directions", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
