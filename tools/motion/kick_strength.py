"""Measures the kick engine's strength over its reach in the PyBullet world (`spl.kick_reach.KickStrength`).

The reach table says where the engine takes a kick; it does not say how hard the foot meets the
ball there. Near the far edge of the reach the swing is ending when the toe arrives, near the stance
foot and far out to the side the toe meets the ball off-centre. This tool places the ball on every
reachable cell of a grid in the torso frame, for every tabulated left-leg direction and for a short
and a long requested distance, kicks it with the engine and the shipped distance model, and
records the rolled distance over the requested one and the direction error. The table
(`agent/motion/data/kick_strength.json`) is read by the soccer behaviour (kick only where the kick
is strong) and by the light world (a kick gives the ball what the engine would give it from there).
About five minutes.

    python -m tools.motion.kick_strength [--cell MM] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from agent.motion.kick_engine import KickDistanceModel
from spl.kick_reach import KickReach, KickStrength
from tools.motion.calibration import NOMINAL_BALL, KickRig
from tools.motion.kick_reach import DEFAULT_PATH as REACH_PATH
from tools.sim.kick_outcome import kick_once

DEFAULT_PATH = os.path.join(os.path.dirname(REACH_PATH), "kick_strength.json")
X_RANGE = (60.0, 250.0)
Y_RANGE = (-90.0, 170.0)
DISTANCES = (850.0, 2500.0)
"""mm: a short and a long kick (the wind-up differs; strength is linear between them)."""


def tabulate(reach: KickReach, cell: float = 15.0, seed: int = 0, log=None) -> KickStrength:
    xs = np.arange(X_RANGE[0], X_RANGE[1] + 1e-6, cell)
    ys = np.arange(Y_RANGE[0], Y_RANGE[1] + 1e-6, cell)
    shape = (len(DISTANCES), len(reach.headings), len(xs), len(ys))
    ratio, error = np.zeros(shape), np.zeros(shape)
    rig = KickRig(seed, KickDistanceModel.load())
    try:
        for j, dist in enumerate(DISTANCES):
            for i, h in enumerate(reach.headings):
                for ix, x in enumerate(xs):
                    for iy, y in enumerate(ys):
                        if not reach.reachable("left", float(h), float(x), float(y)):
                            continue
                        r = kick_once(rig, "left", float(h), dist, (float(x) - NOMINAL_BALL[0], float(y) - NOMINAL_BALL[1]))
                        if r["aborted"] or r["moved_after"] is None:
                            continue
                        ratio[j, i, ix, iy] = r["distance"] / dist
                        error[j, i, ix, iy] = math.remainder(r["heading"] - float(h), math.tau)
                if log:
                    got = ratio[j, i][ratio[j, i] > 0]
                    log(f"{dist:5.0f} mm {math.degrees(h):+5.1f} deg: {got.size} cells, median ratio {np.median(got) if got.size else 0:.2f}")
    finally:
        rig.close()
    return KickStrength(float(xs[0]), float(ys[0]), cell, reach.headings, np.asarray(DISTANCES), ratio, error)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.motion.kick_strength", description=__doc__.splitlines()[0])
    ap.add_argument("--cell", type=float, default=15.0, help="grid spacing, mm (default 15)")
    ap.add_argument("--out", default=DEFAULT_PATH, help=f"table file (default {os.path.relpath(DEFAULT_PATH)})")
    args = ap.parse_args(argv)
    if args.cell <= 0.0:
        ap.error("--cell must be positive")
    with open(REACH_PATH) as fh:
        reach = KickReach.from_dict(json.load(fh))
    table = tabulate(reach, args.cell, log=lambda s: print(s, file=sys.stderr, flush=True))
    with open(args.out, "w") as fh:
        json.dump({"generated_by": "python -m tools.motion.kick_strength", **table.to_dict()}, fh, separators=(",", ":"))
        fh.write("\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
