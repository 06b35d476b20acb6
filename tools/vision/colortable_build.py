"""`spl colortable build|show`: calibrate the colour table from labelled frames, and draw one.

`build` fits a table (64^3 uint8 `.npy` in VUY order, 256 KB, which `VisionPerception` loads)
from one of three sources:

* rendered frames (default): seeded random scenes rendered with the fast renderer under varied
  lighting, labelled by the renderer's label map (`--variation` renders them as a variation does);
* `--images DIR`: a team's own frames (`NAME.png` or `NAME.yuv`, 640x480). A frame with a label
  mask `NAME.labels.png` (one colour per class, as `tools.vision.labels.MASK_BGR`; black: not
  labelled) is taken as labelled; a frame with a pose file `NAME.pose.json` is labelled
  automatically from the field model (see `pose_objects`); other frames are skipped;
* `--log ROBOT.mcap` (repeatable: a team's logs): a robot's own log with raw camera images
  (`spl match --log-raw-images`). Its images are labelled automatically from its camera matrix at
  that frame (the last one it logged) and its field pose: the truth of `field.mcap` beside the log
  (or `--truth FILE`) when there is one, with the ball and the other robots; otherwise the robot's
  own pose estimate (only confident frames, wider margins, field model only).

Only pixels well inside each labelled region give samples (`--margin` px). The JSON summary
includes the overlap report of `ColourTableFitter.overlap_report`. `show` draws a table's Y slices.
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from agent.vision.colortable import COLOUR_DISPLAY_BGR, COLOUR_NAMES, DEFAULT_TABLE_PATH, SIZE, Colour, ColourTable
from tools.vision.colortable_fit import CALIBRATION_BRIGHTNESS, GROW, ColourTableFitter
from tools.vision.labels import STATIC_REGIONS, class_samples, read_label_mask, region_samples

FRAME_SUFFIXES = (".png", ".yuv", ".bmp", ".ppm")


class InputError(ValueError):
    """Bad command-line input; the message names the problem."""


@dataclass
class LabelledFrame:
    """A frame and what is known about its pixels: a class map (hand labels) or a region map."""

    name: str
    yuyv: np.ndarray
    classes: np.ndarray | None = None
    regions: np.ndarray | None = None
    margin: int = 2
    screen_static: bool = True
    """Screen the field model's regions for pixels whose colour is far from the rest of their
    region: objects the model does not know, and where the camera pose was a little off."""


def fit_frames(frames, fitter: ColourTableFitter | None = None, widen: bool = False) -> ColourTableFitter:
    """Samples of every labelled frame added to a fitter (a new one by default; `widen`: also at
    a little more and less light, for a handful of frames)."""
    if fitter is None:
        fitter = ColourTableFitter(CALIBRATION_BRIGHTNESS, GROW) if widen else ColourTableFitter()
    for f in frames:
        if f.classes is not None:
            fitter.add(*class_samples(f.yuyv, f.classes))
        else:
            fitter.add(*region_samples(f.yuyv, f.regions, f.margin, STATIC_REGIONS if f.screen_static else ()))
    return fitter


# ------------------------------------------------------------------------ rendered frames ---
def rendered_frames(frames: int, seed: int, variation: str = "default", progress: bool = False) -> Iterator[LabelledFrame]:
    """Seeded random scenes rendered (as `variation` shows them) with the renderer's label map."""
    from field_server.rendering.fast import FastRenderer
    from field_server.rendering.scenarios import SceneSpec, random_scene
    from field_server.rendering.variations import variation as get_variation

    var = get_variation(variation)
    rng = np.random.default_rng(seed)
    renderer = _renderer(var.renderer, FastRenderer)
    spec = SceneSpec(ball_in_view=0.9, lighting_sigma=0.06, noise_levels=(3, 7, 7))
    try:
        for i in range(frames):
            scene, camera = random_scene(rng, spec)
            yuyv, labels = _render(renderer, var.apply(scene), camera, rng)
            yield LabelledFrame(f"render-{i}", yuyv, regions=labels, margin=1, screen_static=False)
            if progress and (i + 1) % 50 == 0:
                print(f"  {i + 1}/{frames} frames", file=sys.stderr)
    finally:
        if hasattr(renderer, "close"):
            renderer.close()


def _renderer(kind: str, fast_cls):
    if kind == "reference":
        from field_server.rendering.reference import ReferenceRenderer

        return ReferenceRenderer()
    return fast_cls()


def _render(renderer, scene, camera: str, rng):
    from field_server.rendering.reference import ReferenceRenderer

    if isinstance(renderer, ReferenceRenderer):
        return renderer.render(scene, camera, labels=True)
    return renderer.render(scene, camera, rng, labels=True)


# ---------------------------------------------------------------------- a team's own images ---
def pose_objects(d: dict, where: str):
    """(field-frame camera, FieldObjects) of a pose file's JSON object.

    {"camera_pose": {...as `spl vision --camera-pose`...}, "robot": {"x": mm, "y": mm, "theta": rad},
     "ball": {"x": mm, "y": mm}, "robots": [{"team": "red", "x": .., "y": .., "theta": .., "fallen": false}]};
    "ball" and "robots" (the robots whose places are known) are optional.
    """
    from tools.vision.autolabel import FieldObjects, KnownRobot
    from tools.vision.frame import InputError as FrameInputError, parse_pose

    if not isinstance(d, dict):
        raise InputError(f"{where}: a pose file holds a JSON object")
    unknown = set(d) - {"camera_pose", "robot", "ball", "robots"}
    if unknown:
        raise InputError(f"{where}: unknown key(s) {sorted(unknown)}")
    if "robot" not in d:
        raise InputError(f"{where}: \"robot\" (the robot's field pose x, y, theta) is missing")
    try:
        camera = parse_pose(json.dumps(d.get("camera_pose", {})))
        robot = d["robot"]
        x, y, theta = float(robot["x"]), float(robot["y"]), float(robot.get("theta", 0.0))
        ball = None
        if d.get("ball") is not None:
            ball = (float(d["ball"]["x"]), float(d["ball"]["y"]))
        robots = [KnownRobot(str(r.get("team", "blue")), float(r["x"]), float(r["y"]), float(r.get("theta", 0.0)),
                             bool(r.get("fallen", False))) for r in d.get("robots", [])]
    except FrameInputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise InputError(f"{where}: robot, ball and robots need numbers x, y (and theta): {exc}") from None
    return camera.in_field(x, y, theta), FieldObjects(ball=ball, robots=robots)


def image_frames(folder: str, margin: int) -> tuple[list[LabelledFrame], list[str]]:
    """Labelled frames of a folder, and the names of frames without mask or pose."""
    from tools.vision.autolabel import auto_label
    from tools.vision.frame import InputError as FrameInputError, load_frame

    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"--images {folder} is not a folder")
    frames, skipped = [], []
    for p in sorted(root.iterdir()):
        if p.suffix.lower() not in FRAME_SUFFIXES or p.name.endswith(".labels.png"):
            continue
        stem = p.name[: -len(p.suffix)]
        mask, pose = root / f"{stem}.labels.png", root / f"{stem}.pose.json"
        if not mask.exists() and not pose.exists():
            skipped.append(p.name)
            continue
        try:
            yuyv, _ = load_frame(str(p))
        except FrameInputError as exc:
            raise InputError(str(exc)) from None
        if mask.exists():
            try:
                classes = read_label_mask(mask)
            except ValueError as exc:
                raise InputError(str(exc)) from None
            frames.append(LabelledFrame(p.name, yuyv, classes=classes))
        else:
            try:
                d = json.loads(pose.read_text())
            except ValueError as exc:
                raise InputError(f"{pose}: not valid JSON ({exc})") from None
            camera, objects = pose_objects(d, str(pose))
            frames.append(LabelledFrame(p.name, yuyv, regions=auto_label(camera, objects), margin=margin))
    return frames, skipped


# ---------------------------------------------------------------------------- a robot's log ---
MAX_HEAD_RATE = 1.5
"""rad/s: frames taken while the head turns or nods faster are blurred and left out."""
MAX_POSE_SIGMA = (60.0, math.radians(2.0))
"""(mm, rad): without the truth, frames whose own pose estimate is less certain are left out."""


def log_frames(path: str, truth_path: str | None, margin: int, max_frames: int | None = None) -> tuple[list[LabelledFrame], dict]:
    """Auto-labelled camera images of a robot's log, and counts of what was used and left out."""
    import agent.memory.blocks  # noqa: F401 - the blocks resolve by schema name
    import agent.memory.vision_blocks  # noqa: F401
    from agent.vision.camera_matrix import camera_model_from_block
    from logs.reader import Held, LogError, read_metadata, read_records
    from tools.vision.autolabel import FieldObjects, KnownRobot, auto_label

    if not os.path.isfile(path):
        raise InputError(f"log {path} does not exist")
    try:
        meta = read_metadata(path).get("match", {})
        images = read_records(path, "CameraImage")
        # robots log these blocks when they change (and the camera matrix on sampled frames):
        # the value at an image's time is the last one logged by then
        matrices = Held(read_records(path, "CameraMatrix"))
        poses = Held(read_records(path, "RobotPose"))
    except LogError as exc:
        raise InputError(str(exc)) from None
    if not images:
        raise InputError(f"log {path} holds no raw camera images (agents log them with --log-images N --log-raw-images)")
    team, player = meta.get("team"), int(meta.get("player", "0") or 0)
    if truth_path is None:
        beside = os.path.join(os.path.dirname(os.path.abspath(path)), "field.mcap")
        truth_path = beside if os.path.isfile(beside) else None
    truth = {}
    if truth_path is not None:
        if not os.path.isfile(truth_path):
            raise InputError(f"truth log {truth_path} does not exist")
        try:
            truth = {round(t, 3): f.truth for t, f in read_records(truth_path, "truth")}
        except LogError as exc:
            raise InputError(str(exc)) from None
    truth_times = sorted(truth)
    counts = {"images": len(images), "used": 0, "no_camera_matrix": 0, "head_turning": 0, "fallen": 0,
              "pose_uncertain": 0, "pose_from": "truth" if truth else "own estimate"}
    if max_frames is not None and len(images) > max_frames:
        pick = np.linspace(0, len(images) - 1, max_frames).round().astype(int)
        images = [images[i] for i in sorted(set(pick.tolist()))]
    frames = []
    for t, image in images:
        key = round(t, 3)
        k = bisect.bisect_right(matrices.times, t + 1e-6) - 1
        m = matrices.values[k] if k >= 0 else None
        if m is None or not m.valid or len(image.data) != image.width * image.height * 2:
            counts["no_camera_matrix"] += 1
            continue
        if k > 0 and matrices.times[k] > t - 1e-6:
            # the matrix changed at this frame: the head's rate since the one logged before
            prev_t = matrices.times[k - 1]
            prev = matrices.values[k - 1]
            rate = math.hypot(m.head_yaw - prev.head_yaw, m.head_pitch - prev.head_pitch) / max(t - prev_t, 1e-3)
            if rate > MAX_HEAD_RATE:
                counts["head_turning"] += 1
                continue
        camera = camera_model_from_block(m)
        yuyv = np.frombuffer(image.data, dtype=np.uint8).reshape(image.height, image.width, 2)
        gt = truth.get(key)
        if truth:
            if gt is None:
                counts["no_camera_matrix"] += 1
                continue
            me = next((r for r in gt.robots if r.team == team and r.player == player), None)
            if me is None or me.fallen or not me.active:
                counts["fallen"] += 1
                continue
            # the head's rate at this frame from the truth's frame before (the camera matrices are
            # logged on sampled frames only): a nodding or turning head blurs the image
            j = bisect.bisect_left(truth_times, key) - 1
            before = truth[truth_times[j]] if j >= 0 else None
            was = next((r for r in before.robots if r.team == team and r.player == player), None) if before else None
            if was is not None and key > truth_times[j]:
                rate = math.hypot(me.head_yaw - was.head_yaw, me.head_pitch - was.head_pitch) / (key - truth_times[j])
                if rate > MAX_HEAD_RATE:
                    counts["head_turning"] += 1
                    continue
            others = [KnownRobot(r.team, r.x, r.y, r.theta, r.fallen) for r in gt.robots
                      if r.active and not (r.team == team and r.player == player)]
            objects = FieldObjects(ball=(gt.ball_x, gt.ball_y), robots=others)
            field_camera = camera.in_field(me.x, me.y, me.theta)
            frames.append(LabelledFrame(f"{t:.3f}", yuyv, regions=auto_label(field_camera, objects), margin=margin))
        else:
            pose = poses.at(t)
            cov = np.array(pose.covariance, dtype=float).reshape(3, 3) if pose is not None and len(pose.covariance) == 9 else None
            if pose is None or not pose.valid or cov is None or math.sqrt(max(cov[0, 0], cov[1, 1])) > MAX_POSE_SIGMA[0] \
                    or math.sqrt(cov[2, 2]) > MAX_POSE_SIGMA[1]:
                counts["pose_uncertain"] += 1
                continue
            field_camera = camera.in_field(pose.x, pose.y, pose.theta)
            frames.append(LabelledFrame(f"{t:.3f}", yuyv, regions=auto_label(field_camera, FieldObjects()),
                                        margin=margin + 2))
        counts["used"] += 1
    return frames, counts


# ------------------------------------------------------------------------------------ show ---
def draw_table(table: ColourTable, slices: int = 16, scale: int = 4) -> np.ndarray:
    """A mosaic of Y slices of the table (U across, V down), one colour per class, with a legend."""
    step = max(1, SIZE // slices)
    cols = 4
    tile = SIZE * scale
    pad, head = 8, 18
    n = len(range(0, SIZE, step))
    rows = (n + cols - 1) // cols
    legend_h = 24
    img = np.full((rows * (tile + head + pad) + pad + legend_h, cols * (tile + pad) + pad, 3), 32, np.uint8)
    lut = np.zeros((256, 3), np.uint8)
    for c, bgr in COLOUR_DISPLAY_BGR.items():
        lut[int(c)] = bgr
    for k, yb in enumerate(range(0, SIZE, step)):
        r, c = divmod(k, cols)
        x0 = pad + c * (tile + pad)
        y0 = pad + r * (tile + head + pad) + head
        sl = table.vuy[:, :, yb]  # (v, u)
        img[y0:y0 + tile, x0:x0 + tile] = cv2.resize(lut[sl], (tile, tile), interpolation=cv2.INTER_NEAREST)
        cv2.putText(img, f"Y {yb << 2}-{(yb << 2) + 3}  (U ->, V down)", (x0, y0 - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (220, 220, 220), 1)
    x = pad
    y = img.shape[0] - 8
    for c in Colour:
        cv2.rectangle(img, (x, y - 10), (x + 10, y), COLOUR_DISPLAY_BGR[c], -1)
        cv2.putText(img, COLOUR_NAMES[c], (x + 14, y), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (220, 220, 220), 1)
        x += 24 + 8 * len(COLOUR_NAMES[c])
    return img


# --------------------------------------------------------------------------------- command ---
def _build(args) -> int:
    out = Path(args.out)
    if out.suffix != ".npy":
        raise InputError(f"output {out} must end in .npy")
    if args.margin < 0:
        raise InputError("--margin must be 0 or more")
    sources = [s for s in (args.images, args.log) if s]
    if len(sources) > 1:
        raise InputError("give one of --images and --log")
    t0 = time.perf_counter()
    info: dict = {"out": str(out)}
    if args.images:
        frames, skipped = image_frames(args.images, args.margin)
        if not frames:
            raise InputError(f"--images {args.images}: no frame has a label mask (NAME.labels.png) or a pose (NAME.pose.json)")
        fitter = fit_frames(frames, widen=not args.no_widen)
        info.update(source="images", frames=len(frames), skipped_without_labels=len(skipped),
                    hand_labelled=sum(1 for f in frames if f.classes is not None))
    elif args.log:
        frames, counts = [], {}
        for path in args.log:
            got, counts[path] = log_frames(path, args.truth, args.margin, args.max_frames)
            frames.extend(got)
        if not frames:
            raise InputError(f"--log: no camera image could be labelled ({json.dumps(counts)})")
        fitter = fit_frames(frames, widen=not args.no_widen)
        info.update(source="log", frames=len(frames), log=counts)
    else:
        if args.frames <= 0:
            raise InputError("--frames must be positive")
        try:
            fitter = fit_frames(rendered_frames(args.frames, args.seed, args.variation, progress=True))
        except ValueError as exc:
            raise InputError(str(exc)) from None
        info.update(source="rendered", frames=args.frames, seed=args.seed, variation=args.variation)
    table = fitter.table()
    table.save(out)
    report = fitter.overlap_report(table)
    info.update(samples=fitter.samples, table_bins={COLOUR_NAMES[c]: int((table.vuy == c).sum()) for c in range(len(COLOUR_NAMES))},
                overlap=report["pairs"], seconds=round(time.perf_counter() - t0, 1))
    if args.report:
        info["classes"] = report["classes"]
    print(json.dumps(info, indent=2))
    return 0


def _show(args) -> int:
    try:
        table = ColourTable.load(args.table)
    except (OSError, ValueError) as exc:
        raise InputError(f"colour table: {exc}") from None
    if not args.out.lower().endswith(".png"):
        raise InputError(f"output {args.out} must end in .png")
    if not cv2.imwrite(args.out, draw_table(table, args.slices)):
        raise InputError(f"cannot write {args.out}")
    print(json.dumps({"table": args.table, "out": args.out,
                      "bins": {COLOUR_NAMES[c]: int((table.vuy == c).sum()) for c in range(len(COLOUR_NAMES))}}, indent=2))
    return 0


def command(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="spl colortable", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="action")
    b = sub.add_parser("build", help="fit a colour table from labelled frames")
    b.add_argument("--frames", type=int, default=300, help="rendered frames (default 300)")
    b.add_argument("--seed", type=int, default=2011, help="random seed of the rendered scenes (default 2011)")
    b.add_argument("--variation", default="default", help="render the frames as this variation shows them")
    b.add_argument("--images", help="folder of frames with label masks (NAME.labels.png) or poses (NAME.pose.json)")
    b.add_argument("--log", action="append", help="a robot's MCAP log with raw camera images (spl match --log-raw-images; repeatable: a team's logs)")
    b.add_argument("--truth", help="field server log with the truth of that match (default: field.mcap beside the log)")
    b.add_argument("--max-frames", type=int, default=None, help="use at most this many of the log's images")
    b.add_argument("--margin", type=int, default=2, help="px kept clear of region boundaries when auto labelling")
    b.add_argument("--report", action="store_true", help="also report where each class's samples landed")
    b.add_argument("--no-widen", action="store_true",
                   help="fit a team's frames as they are (by default each sample also counts at up to +-15 %% "
                        "light and classes reach a few bins into unseen colours)")
    b.add_argument("--out", default=str(DEFAULT_TABLE_PATH), help="output .npy (default: the shipped table)")
    s = sub.add_parser("show", help="draw a colour table's Y slices as a PNG")
    s.add_argument("table", help="colour table .npy")
    s.add_argument("--out", required=True, help="output .png")
    s.add_argument("--slices", type=int, default=16, help="Y slices drawn (default 16)")
    args = ap.parse_args(argv)
    if args.action not in ("build", "show"):
        ap.print_help()
        return 2
    try:
        return _build(args) if args.action == "build" else _show(args)
    except InputError as exc:
        print(f"spl colortable: {exc}", file=sys.stderr)
        return 2
