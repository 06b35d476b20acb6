"""`spl bench vision`: the report's Table 1 as ratios on this machine, pipeline and renderer cost.

* Table 1: segmenting one whole 640 x 480 frame with (a) a YUV-ordered table and one read per
  channel, (b) the VUY-ordered table and one read per channel, (c) the VUY table and one 32-bit read
  per pixel pair. Medians over repeated runs, in ms, and the ratios to (a) next to the report's
  (138.6 -> 112.9 -> 96.0 ms on the NAO's Geode, ratios 1 : 0.814 : 0.693). Run for the shipped
  64^3 table and for a 128^3 table (2 MB, beyond the caches) to show the cache effect.
* Vision pipeline: median wall and CPU time per frame over seeded rendered scenes.
* Fast renderer: median wall and CPU time per frame (with and without the label map).

`--scenes match`: the renderer and the pipeline on views taken from a recorded match instead of
random scenes (the truth frames of a `field.mcap`, `--log`; without it a short oracle match is
recorded first): for every truth frame and robot, the robots and ball in front of its camera are
counted, and views with 3 or more in front, spread over the match, are rendered as that robot's
camera saw them. Median and p90
CPU per frame, next to the same figures for the random scenes, and the pipeline's median wall time
per stage.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

REPORT_MS = {"naive": 138.616, "vuy": 112.867, "vuy_paired": 96.023}


def _median_ms(fn, repeats: int) -> tuple[float, float]:
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        wall.append((time.perf_counter() - t0) * 1000.0)
        cpu.append((time.thread_time() - c0) * 1000.0)
    return float(np.median(wall)), float(np.median(cpu))


def _table1(frames: list[np.ndarray], bits: int, repeats: int, table_vuy: np.ndarray | None) -> dict:
    """Whole-frame segmentation timings for a table of 2^bits entries per channel."""
    size = 1 << bits
    shift = 8 - bits
    if table_vuy is None:
        gen = np.random.default_rng(0)
        table_vuy = gen.integers(0, 8, (size, size, size), dtype=np.uint8)
    vuy = np.ascontiguousarray(table_vuy).reshape(-1)
    yuv = np.ascontiguousarray(table_vuy.transpose(2, 1, 0)).reshape(-1)
    mask = size - 1

    def naive(frame):
        y0 = frame[:, 0::4].astype(np.uint32)
        u = frame[:, 1::4].astype(np.uint32)
        y1 = frame[:, 2::4].astype(np.uint32)
        v = frame[:, 3::4].astype(np.uint32)
        idx = np.empty(y0.shape + (2,), dtype=np.uint32)
        idx[..., 0] = ((y0 >> shift) << (2 * bits)) | ((u >> shift) << bits) | (v >> shift)
        idx[..., 1] = ((y1 >> shift) << (2 * bits)) | ((u >> shift) << bits) | (v >> shift)
        return yuv[idx]

    def vuy_reads(frame):
        y0 = frame[:, 0::4].astype(np.uint32)
        u = frame[:, 1::4].astype(np.uint32)
        y1 = frame[:, 2::4].astype(np.uint32)
        v = frame[:, 3::4].astype(np.uint32)
        idx = np.empty(y0.shape + (2,), dtype=np.uint32)
        idx[..., 0] = ((v >> shift) << (2 * bits)) | ((u >> shift) << bits) | (y0 >> shift)
        idx[..., 1] = ((v >> shift) << (2 * bits)) | ((u >> shift) << bits) | (y1 >> shift)
        return vuy[idx]

    def paired(frame):
        w = frame.view("<u4")
        base = ((w >> (24 + shift)) << (2 * bits)) | (((w >> (8 + shift)) & mask) << bits)
        idx = np.empty(w.shape + (2,), dtype=np.uint32)
        np.bitwise_or(base, (w >> shift) & mask, out=idx[..., 0])
        np.bitwise_or(base, (w >> (16 + shift)) & mask, out=idx[..., 1])
        return vuy[idx]

    out = {}
    for name, fn in (("naive", naive), ("vuy", vuy_reads), ("vuy_paired", paired)):
        k = [0]

        def step(fn=fn):
            fn(frames[k[0] % len(frames)])
            k[0] += 1

        step()
        wall, cpu = _median_ms(step, repeats)
        out[name] = {"wall_ms": round(wall, 3), "cpu_ms": round(cpu, 3)}
    assert np.array_equal(naive(frames[0]), paired(frames[0])) and np.array_equal(vuy_reads(frames[0]), paired(frames[0]))
    base = out["naive"]["cpu_ms"]
    for name in out:
        out[name]["ratio"] = round(out[name]["cpu_ms"] / base, 3) if base > 0 else None
        out[name]["report_ms"] = REPORT_MS[name]
        out[name]["report_ratio"] = round(REPORT_MS[name] / REPORT_MS["naive"], 3)
    return out


def _in_view(truth, viewer) -> int:
    """Robots and ball within 4 m in front of a robot's camera (inside +-35 degrees of its gaze)."""
    gaze = viewer.theta + viewer.head_yaw
    n = 0
    points = [(r.x, r.y) for r in truth.robots if r is not viewer and r.active] + [(truth.ball_x, truth.ball_y)]
    for x, y in points:
        dx, dy = x - viewer.x, y - viewer.y
        d = math.hypot(dx, dy)
        if d < 4000.0 and abs(math.remainder(math.atan2(dy, dx) - gaze, 2 * math.pi)) < math.radians(35.0):
            n += 1
    return n


def _record_match(out: str, seed: int, half_seconds: float) -> str:
    """A short oracle match recorded into `out`; the path of its field log."""
    r = subprocess.run([sys.executable, "-m", "tools.cli", "match", "--json", "--halves", "1", "--half-seconds", str(half_seconds),
                        "--ready-seconds", "3", "--seed", str(seed), "--out", out, "--perception", "oracle", "--world-model", "simple"],
                       capture_output=True, text=True)
    if r.returncode not in (0, 3):
        raise RuntimeError(r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"spl match: exit {r.returncode}")
    return json.loads(r.stdout)["logs"]["field"]


def match_views(field_log: str, frames: int, rng: np.random.Generator) -> list[tuple[object, str, int]]:
    """`frames` crowded camera views of a recorded match (3 or more robots and ball in view), spread
    evenly over its truth frames: (scene, camera, objects in view)."""
    from field_server.rendering.scene import robot_calibration, robot_lighting, scene_from_ground_truth
    from logs.reader import read_records

    views = []
    for _, frame in read_records(field_log, "truth"):
        truth = frame.truth
        for r in truth.robots:
            if r.active and not r.penalized:
                views.append((_in_view(truth, r), frame.tick, str(r.team), r.player, truth, str(r.camera)))
    # crowded: at least 3 objects in view (or the most there are); spread evenly over the match
    most = max((v[0] for v in views), default=0)
    crowded = sorted((v for v in views if v[0] >= min(3, most)), key=lambda v: (v[1], v[2], v[3]))
    step = max(1, len(crowded) // max(1, frames))
    chosen = []
    for n, _, team, player, truth, camera in crowded[::step][:max(1, frames)]:
        scene = scene_from_ground_truth(truth, team, player, calibration=robot_calibration(rng), lighting=robot_lighting(rng))
        chosen.append((scene, camera if camera in ("top", "bottom") else "top", n))
    return chosen


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="spl bench vision")
    ap.add_argument("--frames", type=int, default=40, help="rendered scenes (default 40)")
    ap.add_argument("--repeats", type=int, default=60, help="repetitions per timing (default 60)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--scenes", choices=("random", "match"), default="random",
                    help="random scenes, or the most crowded views of a recorded match (default random)")
    ap.add_argument("--log", default="", help="with --scenes match: the field.mcap to take views from (default: record a short match)")
    ap.add_argument("--match-seconds", type=float, default=20.0, help="with --scenes match and no --log: the recorded half's length")
    args = ap.parse_args(argv)
    if args.scenes == "match":
        return run_match_scenes(args)

    from spl.camera import camera_in_ground
    from agent.vision.colortable import ColourTable
    from agent.vision.pipeline import VisionPipeline
    from field_server.rendering.fast import FastRenderer
    from field_server.rendering.scenarios import random_scene

    rng = np.random.default_rng(args.seed)
    renderer = FastRenderer()
    table = ColourTable.load()
    pipeline = VisionPipeline(table)
    scenes = [random_scene(rng) for _ in range(max(1, args.frames))]
    frames, cams = [], []
    render_wall, render_cpu, render_lab_wall = [], [], []
    for scene, camera in scenes:
        t0, c0 = time.perf_counter(), time.thread_time()
        yuyv, _ = renderer.render(scene, camera, rng, labels=False)
        render_wall.append((time.perf_counter() - t0) * 1000.0)
        render_cpu.append((time.thread_time() - c0) * 1000.0)
        t0 = time.perf_counter()
        renderer.render(scene, camera, rng, labels=True)
        render_lab_wall.append((time.perf_counter() - t0) * 1000.0)
        frames.append(np.ascontiguousarray(yuyv.reshape(480, 1280)))
        v = scene.robots[scene.viewer]
        cams.append(camera_in_ground(v.head_yaw, v.head_pitch, camera, v.torso_height))

    pipe_wall, pipe_cpu = [], []
    for frame, cam in zip(frames, cams):
        pipeline.process(frame, cam)
    for _ in range(max(1, args.repeats // 20)):
        for frame, cam in zip(frames, cams):
            t0, c0 = time.perf_counter(), time.thread_time()
            pipeline.process(frame, cam)
            pipe_wall.append((time.perf_counter() - t0) * 1000.0)
            pipe_cpu.append((time.thread_time() - c0) * 1000.0)

    big = np.random.default_rng(1).integers(0, 8, (128, 128, 128), dtype=np.uint8)
    return {
        "table1_64": _table1(frames, 6, args.repeats, table.vuy),
        "table1_128": _table1(frames, 7, args.repeats, big),
        "pipeline_ms": {"median_wall": round(float(np.median(pipe_wall)), 3),
                        "median_cpu": round(float(np.median(pipe_cpu)), 3),
                        "p90_cpu": round(float(np.percentile(pipe_cpu, 90)), 3), "frames": len(pipe_wall)},
        "fast_renderer_ms": {"median_wall": round(float(np.median(render_wall)), 3),
                             "median_cpu": round(float(np.median(render_cpu)), 3),
                             "median_wall_with_labels": round(float(np.median(render_lab_wall)), 3),
                             "frames": len(render_wall)},
        "note": "ratios use CPU time (thread_time); the machine is shared, wall times vary run to run",
    }


def _frame_costs(pairs, renderer, pipeline, rng, repeats: int) -> dict:
    """Render each (scene, camera) once per repeat and run the pipeline on it: CPU ms per frame."""
    from spl.camera import camera_in_ground

    render_cpu, pipe_cpu = [], []
    stages: dict[str, list[float]] = {}
    for _ in range(max(1, repeats)):
        for scene, camera in pairs:
            c0 = time.thread_time()
            yuyv, _ = renderer.render(scene, camera, rng, labels=False)
            render_cpu.append((time.thread_time() - c0) * 1000.0)
            frame = np.ascontiguousarray(yuyv.reshape(480, 1280))
            v = scene.robots[scene.viewer]
            cam = camera_in_ground(v.head_yaw, v.head_pitch, camera, v.torso_height)
            c0 = time.thread_time()
            res = pipeline.process(frame, cam)
            pipe_cpu.append((time.thread_time() - c0) * 1000.0)
            for name, ms in res.timings.items():
                stages.setdefault(name, []).append(ms)
    stat = lambda xs: {"median_cpu": round(float(np.median(xs)), 3), "p90_cpu": round(float(np.percentile(xs, 90)), 3), "frames": len(xs)}  # noqa: E731
    return {"render_ms": stat(render_cpu), "pipeline_ms": stat(pipe_cpu),
            "stage_median_wall_ms": {name: round(float(np.median(v)), 3) for name, v in stages.items()}}


def run_match_scenes(args) -> dict:
    from agent.vision.colortable import ColourTable
    from agent.vision.pipeline import VisionPipeline
    from field_server.rendering.fast import FastRenderer
    from field_server.rendering.scenarios import random_scene

    rng = np.random.default_rng(args.seed)
    renderer = FastRenderer()
    pipeline = VisionPipeline(ColourTable.load())
    with tempfile.TemporaryDirectory(prefix="spl-bench-vision-") as tmp:
        log = args.log or _record_match(tmp, args.seed, args.match_seconds)
        if os.path.isdir(log):
            found = [os.path.join(d, "field.mcap") for d, _, names in os.walk(log) if "field.mcap" in names]
            if not found:
                raise SystemExit(f"spl bench vision: no field.mcap under {log}")
            log = sorted(found)[0]
        views = match_views(log, args.frames, rng)
    repeats = max(1, args.repeats // 20)
    pairs = [(scene, camera) for scene, camera, _ in views]
    crowded = _frame_costs(pairs, renderer, pipeline, rng, repeats)
    randoms = [random_scene(rng) for _ in range(max(1, args.frames))]
    baseline = _frame_costs(randoms, renderer, pipeline, rng, repeats)
    counts = [n for _, _, n in views]
    return {
        "match": {**crowded, "views": len(views), "objects_in_view": {"median": float(np.median(counts)), "min": int(min(counts)), "max": int(max(counts))},
                  "log": args.log or "recorded (oracle, seed %d, %.0f s half)" % (args.seed, args.match_seconds)},
        "random": baseline,
        "note": "CPU time per frame (thread_time), render without the label map; the machine is shared",
    }
