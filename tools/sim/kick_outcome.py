"""Measures what the kick engine does to the ball in the PyBullet world, for the light world.

The light world does not swing a leg: when the light motion reports the foot's contact, it gives the
ball the kick engine's result directly. That result is measured here, with the shipped calibrated
distance model (`agent/motion/data/kick_model.json`): the engine kicks at requested distances over
its reach and angles over both legs' range, with a seeded small variation of the ball position, and
for each kick the time from the request to the ball moving, the rolled distance against the
requested one and the direction against the requested one are recorded; then the fast kick
(`MotionRequest.kick_fast`) once per distance and leg, summarized apart (`fast_kick`). The summary (medians,
spreads, reach) is written to `tools/sim/data/kick_outcome.json`, which `spl sim` loads.

    python -m tools.sim.kick_outcome [--kicks N] [--seed S] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from agent.memory.blocks import MotionRequest
from agent.motion.kick_engine import KickDistanceModel, KickGeometry
from tools.motion.calibration import BALL_JITTER, NOMINAL_BALL, KickRig

DEFAULT_PATH = os.path.join(os.path.dirname(__file__), "data", "kick_outcome.json")
DISTANCES = (600.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0)
ANGLES_LEFT = (0.0, -10.0, -20.0, 4.0)
"""Degrees for the left leg (negative: inside); mirrored for the right leg."""
MOVING_SPEED = 50.0
"""mm/s: the ball counts as moving from this speed on."""


def kick_once(rig: KickRig, leg: str, heading: float, distance: float, offset: tuple[float, float], fast: bool = False) -> dict:
    h, w = rig.harness, rig.world
    rx, ry = -1500.0, 0.0
    w.place_robot(h.key, rx, ry, 0.0)
    sign = 1.0 if leg == "left" else -1.0
    bx, by = rx + NOMINAL_BALL[0] + offset[0], ry + sign * NOMINAL_BALL[1] + offset[1]
    w.place_ball(bx, by)
    h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
    h.run(0.3)
    h.request = MotionRequest(stand=True, kick=True, kick_leg=leg, kick_heading=heading, kick_distance=distance, kick_fast=fast,
                              head_pitch=0.35, camera="bottom")
    start = w.sim_time
    h.step()
    h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
    engine = h.module.kick
    moved_at = None
    ended_at = None
    for _ in range(1200):
        h.step()
        _, _, vx, vy = w.ball_state()
        if moved_at is None and math.hypot(vx, vy) > MOVING_SPEED:
            moved_at = w.sim_time - start
        if ended_at is None and not engine.active:
            ended_at = w.sim_time - start
        if ended_at is not None and (moved_at is not None or ended_at > 3.0) and math.hypot(vx, vy) < 3.0:
            break
    x, y, _, _ = w.ball_state()
    rec = engine.last_record
    d = math.hypot(x - bx, y - by)
    return {"leg": leg, "requested_distance": distance, "requested_heading": heading, "distance": d,
            "heading": math.atan2(y - by, x - bx) if d > 1.0 else 0.0, "moved_after": moved_at, "duration": ended_at,
            "aborted": rec.aborted if rec else "no kick", "fast": fast}


def _figures(results: list[dict]) -> dict:
    """Timing, distance and direction figures of a set of kicks."""
    ok = [r for r in results if not r["aborted"] and r["moved_after"] is not None]
    rel = np.array([(r["distance"] - r["requested_distance"]) / r["requested_distance"] for r in ok])
    ang = np.array([math.degrees((r["heading"] - r["requested_heading"] + math.pi) % (2 * math.pi) - math.pi) for r in ok])
    return {
        "kicks": len(results), "kicks_moving_the_ball": len(ok),
        "strike_delay_s": round(float(np.median([r["moved_after"] for r in ok])), 3),
        "strike_delay_s_range": [round(min(r["moved_after"] for r in ok), 3), round(max(r["moved_after"] for r in ok), 3)],
        "kick_duration_s": round(float(np.median([r["duration"] for r in results if r["duration"] is not None])), 3),
        "distance_bias": round(float(np.median(rel)), 4),
        "distance_sigma": round(float(1.4826 * np.median(np.abs(rel - np.median(rel)))), 4),
        "heading_bias_deg": round(float(np.median(ang)), 3),
        "heading_sigma_deg": round(float(1.4826 * np.median(np.abs(ang - np.median(ang)))), 3),
    }


def _kicks(rig: KickRig, kicks_per_setting: int, fast: bool, log=None) -> list[dict]:
    """Kicks at every distance, both legs, `kicks_per_setting` each, the angles taking turns."""
    results = []
    for i, dist in enumerate(DISTANCES):
        for leg in ("left", "right"):
            for k in range(kicks_per_setting):
                ang = ANGLES_LEFT[(i + k + (leg == "right")) % len(ANGLES_LEFT)]
                heading = math.radians(ang if leg == "left" else -ang)
                offset = (float(rig.rng.normal(0, BALL_JITTER)), float(rig.rng.normal(0, BALL_JITTER)))
                r = kick_once(rig, leg, heading, dist, offset, fast=fast)
                results.append(r)
                if log:
                    log(f"{'fast ' if fast else ''}{leg:5s} {dist:5.0f} mm {math.degrees(heading):+4.0f} deg -> {r['distance']:6.0f} mm "
                        f"{math.degrees(r['heading']):+5.1f} deg, moved after {r['moved_after']} s, {r['aborted']}")
    return results


def measure(kicks_per_setting: int = 1, seed: int = 0, log=None) -> dict:
    rig = KickRig(seed, KickDistanceModel.load())
    results = _kicks(rig, kicks_per_setting, False, log)
    fast = _kicks(rig, 1, True, log)  # the fast kick (MotionRequest.kick_fast): once per distance and leg
    rig.close()
    model = KickDistanceModel.load()
    return {
        "form": "achieved distance = clamp(requested, reach) * (1 + N(distance_bias, distance_sigma)); "
                "achieved heading = requested heading (bounded to the leg's range) + N(heading_bias, heading_sigma)",
        "measured_with": "python -m tools.sim.kick_outcome",
        "seed": seed,
        **_figures(results),
        "reach_mm": [round(model.expected_distance(model.t_max), 1), round(model.expected_distance(model.t_min), 1)],
        "angle_inside_deg": round(math.degrees(KickGeometry().angle_inside), 2),
        "angle_outside_deg": round(math.degrees(KickGeometry().angle_outside), 2),
        "fast_kick": _figures(fast),
        "kicks_measured": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in results + fast],
    }


def command(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.sim.kick_outcome", description=__doc__.splitlines()[0])
    ap.add_argument("--kicks", type=int, default=2, help="kicks per distance, leg and angle setting")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=DEFAULT_PATH)
    args = ap.parse_args(argv)
    summary = measure(args.kicks, args.seed, log=lambda s: print(s, file=sys.stderr, flush=True))
    with open(args.out, "w") as fh:
        json.dump(summary, fh, indent=1)
        fh.write("\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "kicks_measured"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(command(sys.argv[1:]))
