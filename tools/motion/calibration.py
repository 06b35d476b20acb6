"""`spl calibrate-kick`: the report's kick distance calibration, in the simulator.

Procedure (report §6.1.3): a robot and the ball are placed on the simulated field; the kick
engine kicks at `--times` interpolation times spread over 0.17–0.4 s, `--kicks` times each, with
a seeded small variation of the ball position and alternating legs; the distance the ball
rolled is measured, a linear model of the time against the logarithm of the distance,
t = a·ln(d) + b (d in mm), is fitted, and the model file the kick engine loads is written.
Then the fitted engine kicks at requested distances over 0.5–4 m and angles over the legs'
range to report achieved-vs-requested distance and direction errors. A PNG plot of distance
against interpolation time with the fit is written beside the model file (or to `--plot`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from dataclasses import dataclass

import cv2
import numpy as np

from agent.memory.blocks import MotionRequest
from agent.motion.kick_engine import DEFAULT_MODEL_PATH, KickDistanceModel
from agent.motion.motion_engine import MotionEngine
from tools.motion.harness import MotionHarness, PerceptNoise
from field_server.world import FieldWorld

T_MIN, T_MAX = 0.17, 0.40
NOMINAL_BALL = (150.0, 50.0)
"""mm: ball spot in front of the kicking foot (robot-relative; y mirrored for the right leg)."""
BALL_JITTER = 6.0
"""mm: standard deviation of the seeded ball-position variation."""
MOVED_MM = 100.0
"""A kick 'moves the ball' when it rolls at least this far."""
VALIDATION_DISTANCES = (500.0, 750.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 4000.0)
VALIDATION_ANGLES_LEFT = (0.0, -15.0, -30.0, 5.0)
"""Degrees for the left leg (negative = inside); mirrored for the right leg."""


@dataclass
class KickResult:
    leg: str
    requested_distance: float
    requested_heading: float
    interpolation_time: float
    distance: float
    heading: float
    duration: float
    aborted: str
    max_tilt: float
    """rad: largest torso roll/pitch during the kick (the robot must stay standing)."""

    @property
    def moved(self) -> bool:
        return self.distance >= MOVED_MM

    def as_dict(self) -> dict:
        return {
            "leg": self.leg, "requested_distance_mm": round(self.requested_distance, 1),
            "requested_heading_deg": round(math.degrees(self.requested_heading), 2),
            "interpolation_time_s": round(self.interpolation_time, 4), "distance_mm": round(self.distance, 1),
            "heading_deg": round(math.degrees(self.heading), 2), "duration_s": round(self.duration, 3),
            "aborted": self.aborted, "max_tilt_deg": round(math.degrees(self.max_tilt), 2),
        }


class KickRig:
    """One robot and the ball in a FieldWorld, kicking through the MotionEngine."""

    def __init__(self, seed: int, model: KickDistanceModel):
        self.rng = np.random.default_rng(seed)
        self.world = FieldWorld(np.random.default_rng(seed + 1))
        self.model = model
        self.harness = MotionHarness(self.world, self._engine, np.random.default_rng(seed + 2), x=-1500.0, y=0.0, theta=0.0,
                                     percept_noise=PerceptNoise(position_sigma=3.0))

    def _engine(self, memory):
        return MotionEngine(memory, np.random.default_rng(0), data={"kick_model": dataclasses.asdict(self.model)})

    def set_model(self, model: KickDistanceModel) -> None:
        self.model = model
        self.harness.module.kick.model = model

    def kick(self, leg: str, heading: float, distance: float, ball_offset: tuple[float, float] = (0.0, 0.0),
             max_roll_s: float = 9.0, fast: bool = False) -> KickResult:
        h, w = self.harness, self.world
        rx, ry = -1500.0, 0.0
        w.place_robot(h.key, rx, ry, 0.0)
        sign = 1.0 if leg == "left" else -1.0
        bx = rx + NOMINAL_BALL[0] + ball_offset[0]
        by = ry + sign * NOMINAL_BALL[1] + ball_offset[1]
        w.place_ball(bx, by)
        h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
        h.run(0.3)
        h.request = MotionRequest(stand=True, kick=True, kick_leg=leg, kick_heading=heading, kick_distance=distance,
                                  kick_fast=fast, head_pitch=0.35, camera="bottom")
        h.step()
        h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
        engine = h.module.kick
        tilt = 0.0
        for _ in range(600):
            if not engine.active:
                break
            h.step()
            s = w.sensors(h.key)
            tilt = max(tilt, abs(s.imu_roll), abs(s.imu_pitch))
        record = engine.last_record
        # let the ball roll out
        for _ in range(int(max_roll_s / 0.01)):
            h.step()
            _, _, vx, vy = w.ball_state()
            if math.hypot(vx, vy) < 3.0:
                break
        x, y, _, _ = w.ball_state()
        dist = math.hypot(x - bx, y - by)
        heading_achieved = math.atan2(y - by, x - bx) if dist > 1.0 else 0.0
        plan = record.plan if record else None
        return KickResult(leg, distance, heading, plan.interpolation_time if plan else 0.0, dist, heading_achieved,
                          record.duration if record else 0.0, record.aborted if record else "no kick", tilt)

    def close(self) -> None:
        self.world.close()


def fit_log_linear(times: np.ndarray, distances: np.ndarray) -> dict:
    """Least-squares t = a·ln(d) + b with R² and residuals (in time and in distance)."""
    x = np.log(distances)
    a, b = np.polyfit(x, times, 1)
    pred = a * x + b
    ss_res = float(np.sum((times - pred) ** 2))
    ss_tot = float(np.sum((times - times.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 0.0
    d_pred = np.exp((times - b) / a)
    return {
        "a": float(a), "b": float(b), "r2": r2,
        "residuals_s": [round(float(v), 5) for v in (times - pred)],
        "rms_residual_s": math.sqrt(ss_res / len(times)),
        "distance_residual_pct": [round(float(v), 2) for v in 100.0 * (distances - d_pred) / d_pred],
    }


def draw_plot(path: str, times: np.ndarray, distances: np.ndarray, a: float, b: float) -> None:
    """PNG of distance against interpolation time: kicks as dots, the fit as a curve (OpenCV drawing)."""
    width, height, margin = 800, 560, 70
    img = np.full((height, width, 3), 255, np.uint8)
    t_lo, t_hi = 0.15, 0.42
    d_hi = max(4500.0, float(distances.max()) * 1.1)

    def px(t: float, d: float) -> tuple[int, int]:
        u = margin + (t - t_lo) / (t_hi - t_lo) * (width - 2 * margin)
        v = height - margin - d / d_hi * (height - 2 * margin)
        return int(round(u)), int(round(v))

    black, grey = (0, 0, 0), (200, 200, 200)
    cv2.rectangle(img, px(t_lo, d_hi), px(t_hi, 0.0), black, 1)
    for t in np.arange(0.15, 0.4201, 0.05):
        cv2.line(img, px(t, 0), px(t, d_hi), grey, 1)
        cv2.putText(img, f"{t:.2f}", (px(t, 0)[0] - 18, height - margin + 22), cv2.FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv2.LINE_AA)
    for d in np.arange(0.0, d_hi + 1, 1000.0):
        cv2.line(img, px(t_lo, d), px(t_hi, d), grey, 1)
        cv2.putText(img, f"{d / 1000:.0f} m", (8, px(t_lo, d)[1] + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv2.LINE_AA)
    for t in (T_MIN, T_MAX):
        cv2.line(img, px(t, 0), px(t, d_hi), (0, 160, 0), 1)
    curve = [px(t, math.exp((t - b) / a)) for t in np.linspace(T_MIN, T_MAX, 100)]
    cv2.polylines(img, [np.array(curve, np.int32)], False, (200, 60, 0), 2, cv2.LINE_AA)
    for t, d in zip(times, distances):
        cv2.circle(img, px(float(t), float(d)), 4, (0, 0, 220), -1, cv2.LINE_AA)
    cv2.putText(img, f"kick distance vs interpolation time   t = {a:.4f} ln(d) + {b:.4f}", (margin, 35),
                cv2.FONT_HERSHEY_SIMPLEX, 0.6, black, 1, cv2.LINE_AA)
    cv2.putText(img, "interpolation time (s)", (width // 2 - 90, height - 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv2.LINE_AA)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    cv2.imwrite(path, img)


def calibrate(n_times: int = 7, n_kicks: int = 5, seed: int = 0, model_out: str = DEFAULT_MODEL_PATH,
              plot_path: str | None = None, validate: bool = True, log=None) -> dict:
    started = time.monotonic()
    times = np.linspace(T_MIN, T_MAX, n_times)
    rig = KickRig(seed, KickDistanceModel(t_min=T_MIN, t_max=T_MIN))
    calibration: list[KickResult] = []
    for t in times:
        rig.set_model(KickDistanceModel(a=0.0, b=float(t), t_min=float(t), t_max=float(t)))
        for k in range(n_kicks):
            leg = "left" if k % 2 == 0 else "right"
            offset = (float(rig.rng.normal(0, BALL_JITTER)), float(rig.rng.normal(0, BALL_JITTER)))
            res = rig.kick(leg, 0.0, 0.0, offset)
            calibration.append(res)
            if log:
                log(f"t={t:.3f} {leg:5s} d={res.distance:6.0f} mm heading={math.degrees(res.heading):+5.1f} deg {res.aborted}")
    used = [r for r in calibration if r.moved and not r.aborted]
    t_arr = np.array([r.interpolation_time for r in used])
    d_arr = np.array([r.distance for r in used])
    fit = fit_log_linear(t_arr, d_arr)
    per_time = []
    for t in times:
        ds = [r.distance for r in calibration if abs(r.interpolation_time - t) < 1e-9 and not r.aborted]
        per_time.append({"t_s": round(float(t), 4), "mean_mm": round(float(np.mean(ds)), 1) if ds else None,
                         "std_mm": round(float(np.std(ds)), 1) if ds else None, "kicks": len(ds)})
    model = KickDistanceModel(a=fit["a"], b=fit["b"], t_min=T_MIN, t_max=T_MAX)
    model_doc = {
        "a": model.a, "b": model.b, "t_min": T_MIN, "t_max": T_MAX,
        "form": "t = a * ln(d) + b, t in s (Kick state interpolation time), d in mm",
        "r2": round(fit["r2"], 5), "kicks": len(used), "times": n_times, "kicks_per_time": n_kicks, "seed": seed,
        "reachable_distance_mm": [round(model.expected_distance(T_MAX), 1), round(model.expected_distance(T_MIN), 1)],
    }
    os.makedirs(os.path.dirname(os.path.abspath(model_out)), exist_ok=True)
    with open(model_out, "w") as fh:
        json.dump(model_doc, fh, indent=2)
        fh.write("\n")
    plot_path = plot_path or os.path.join(os.path.dirname(os.path.abspath(model_out)), "kick_calibration.png")
    draw_plot(plot_path, t_arr, d_arr, model.a, model.b)

    summary: dict = {
        "model_file": os.path.abspath(model_out), "plot_file": os.path.abspath(plot_path),
        "a": round(model.a, 5), "b": round(model.b, 5), "r2": round(fit["r2"], 4),
        "rms_residual_s": round(fit["rms_residual_s"], 4),
        "distance_residual_pct": fit["distance_residual_pct"],
        "per_time": per_time,
        "calibration_kicks_moved": f"{sum(r.moved for r in calibration)}/{len(calibration)}",
        "reachable_distance_mm": model_doc["reachable_distance_mm"],
    }
    if validate:
        rig.set_model(model)
        checks: list[KickResult] = []
        for i, dist in enumerate(VALIDATION_DISTANCES):
            for leg in ("left", "right"):
                ang = VALIDATION_ANGLES_LEFT[(i + (leg == "right")) % len(VALIDATION_ANGLES_LEFT)]
                heading = math.radians(ang if leg == "left" else -ang)
                offset = (float(rig.rng.normal(0, BALL_JITTER)), float(rig.rng.normal(0, BALL_JITTER)))
                res = rig.kick(leg, heading, dist, offset)
                checks.append(res)
                if log:
                    log(f"check {leg:5s} {dist:5.0f} mm {math.degrees(heading):+4.0f} deg -> {res.distance:6.0f} mm {math.degrees(res.heading):+5.1f} deg {res.aborted}")
        valid = [r for r in checks if not r.aborted]
        d_err = np.array([100.0 * (r.distance - r.requested_distance) / r.requested_distance for r in valid])
        a_err = np.array([math.degrees((r.heading - r.requested_heading + math.pi) % (2 * math.pi) - math.pi) for r in valid if r.moved])
        durations = [r.duration for r in valid]
        summary.update({
            "validation_kicks": len(checks),
            "validation_aborted": len(checks) - len(valid),
            "distance_error_pct_median": round(float(np.median(d_err)), 2),
            "distance_abs_error_pct_median": round(float(np.median(np.abs(d_err))), 2),
            "distance_within_20pct": f"{int(np.sum(np.abs(d_err) <= 20.0))}/{len(d_err)}",
            "angle_error_deg_median": round(float(np.median(a_err)), 2) if len(a_err) else None,
            "angle_abs_error_deg_max": round(float(np.max(np.abs(a_err))), 2) if len(a_err) else None,
            "angle_within_10deg": f"{int(np.sum(np.abs(a_err) <= 10.0))}/{len(a_err)}",
            "moved_fraction": round(sum(r.moved for r in valid) / max(1, len(valid)), 3),
            "kick_duration_s": {"min": round(min(durations), 2), "median": round(float(np.median(durations)), 2), "max": round(max(durations), 2)},
            "max_torso_tilt_deg": round(math.degrees(max(r.max_tilt for r in checks)), 2),
            "validation": [r.as_dict() for r in checks],
        })
    summary["calibration"] = [r.as_dict() for r in calibration]
    summary["wall_s"] = round(time.monotonic() - started, 1)
    rig.close()
    return summary


def command(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="spl calibrate-kick", description=__doc__.splitlines()[0])
    ap.add_argument("--times", type=int, default=7, help="interpolation times over 0.17-0.4 s")
    ap.add_argument("--kicks", type=int, default=5, help="kicks per interpolation time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    ap.add_argument("--model", default=DEFAULT_MODEL_PATH, help="model file to write (default: the shipped one)")
    ap.add_argument("--plot", default=None, help="PNG path (default: beside the model file)")
    ap.add_argument("--no-validate", action="store_true", help="skip the achieved-vs-requested kicks")
    args = ap.parse_args(argv)
    if args.times < 2 or args.kicks < 1:
        ap.error("need at least 2 times and 1 kick per time")
    log = None if args.json else (lambda s: print(s, flush=True))
    summary = calibrate(args.times, args.kicks, args.seed, args.model, args.plot, not args.no_validate, log)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"model: t = {summary['a']:.5f} ln(d) + {summary['b']:.5f}   R² = {summary['r2']:.4f}   -> {summary['model_file']}")
        print(f"reachable distances {summary['reachable_distance_mm'][0]:.0f}-{summary['reachable_distance_mm'][1]:.0f} mm; plot {summary['plot_file']}")
        for row in summary["per_time"]:
            print(f"  t = {row['t_s']:.3f} s: {row['mean_mm']} ± {row['std_mm']} mm ({row['kicks']} kicks)")
        if "validation_kicks" in summary:
            for k in ("distance_error_pct_median", "distance_abs_error_pct_median", "distance_within_20pct", "angle_error_deg_median",
                      "angle_abs_error_deg_max", "angle_within_10deg", "moved_fraction", "kick_duration_s", "max_torso_tilt_deg"):
                print(f"  {k}: {summary[k]}")
    return 0


if __name__ == "__main__":
    sys.exit(command(sys.argv[1:]))
