"""The vision pipeline of report section 3: one YUYV frame and a camera pose in, detections out.

Stages (timed one by one): colour-table segmentation of the scan grid, run-lengths along the scan
lines, blob formation, goal posts, robots (blue band candidates on a post are that post; robot
bodies are kept out of the line search), ball (with the high-resolution re-scan), field lines /
centre circle / intersections.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from spl.camera import CameraModel
from agent.vision.ball import BallParams, detect_ball
from agent.vision.blobs import Blobs, Runs, form_blobs, scan_runs
from agent.vision.colortable import Colour, ColourTable, frame_words
from agent.vision.detections import (
    BallDetection,
    CircleDetection,
    IntersectionDetection,
    LineDetection,
    PostDetection,
    RobotDetection,
)
from agent.vision.features import FeatureParams, detect_field_features, line_run_mask
from agent.vision.goals import GoalParams, detect_posts
from agent.vision.robots import RobotParams, detect_robots
from agent.vision.segments import LineSegment
from spl.records import flag, nested, record

ROW_STEP = 2
COL_STEP = 4
OBJECT_COLOURS = (Colour.ORANGE, Colour.YELLOW, Colour.BLUE, Colour.PINK, Colour.ROBOT_BLUE)
IS_OBJECT = np.zeros(256, dtype=bool)
IS_OBJECT[list(OBJECT_COLOURS)] = True
IS_POST_OR_BALL = np.zeros(256, dtype=bool)
IS_POST_OR_BALL[[Colour.ORANGE, Colour.YELLOW, Colour.BLUE]] = True
"""Class lookups (np.isin by table) of the vertical and horizontal runs that form object blobs."""
ONE_BLUE = np.arange(256, dtype=np.uint8)
ONE_BLUE[Colour.ROBOT_BLUE] = Colour.BLUE
"""Class lookup for the horizontal runs (posts): goal blue and band blue are one colour there,
posts and bands are told apart by shape and context."""


@record
class VisionParams:
    """The vision pipeline's stages."""

    detect_lines: bool = flag(True, "detect field lines, the centre circle and intersections")
    ball: BallParams = nested(BallParams, "ball detection")
    goals: GoalParams = nested(GoalParams, "goal-post detection")
    robots: RobotParams = nested(RobotParams, "robot detection")
    features: FeatureParams = nested(FeatureParams, "field lines, centre circle, intersections")


@dataclass
class VisionResult:
    ball: BallDetection | None = None
    posts: list[PostDetection] = field(default_factory=list)
    whole_goal: str = ""
    lines: list[LineDetection] = field(default_factory=list)
    curves: list[LineDetection] = field(default_factory=list)
    circle: CircleDetection | None = None
    intersections: list[IntersectionDetection] = field(default_factory=list)
    robots: list[RobotDetection] = field(default_factory=list)
    ball_candidates: int = 0
    ball_rescan: bool = False
    timings: dict[str, float] = field(default_factory=dict)
    """Wall time per stage (ms)."""
    # intermediate products (for overlays and debugging)
    grid: np.ndarray | None = None
    vertical_runs: Runs | None = None
    horizontal_runs: Runs | None = None
    horizontal_blobs: Blobs | None = None
    vertical_blobs: Blobs | None = None
    line_segments: list[LineSegment] = field(default_factory=list)
    post_segments: list[LineSegment] = field(default_factory=list)

    @property
    def total_ms(self) -> float:
        return float(sum(self.timings.values()))

    @property
    def n_runs(self) -> int:
        return (len(self.vertical_runs) if self.vertical_runs is not None else 0) + (
            len(self.horizontal_runs) if self.horizontal_runs is not None else 0)

    @property
    def n_blobs(self) -> int:
        return (len(self.horizontal_blobs) if self.horizontal_blobs is not None else 0) + (
            len(self.vertical_blobs) if self.vertical_blobs is not None else 0)


class VisionPipeline:
    """Runs every stage on a frame; holds the colour table and the parameters."""

    def __init__(self, table: ColourTable, params: VisionParams | None = None):
        self.table = table
        self.params = params or VisionParams()

    def process(self, frame, camera: CameraModel) -> VisionResult:
        """Detections in `frame` (YUYV bytes or array) seen by `camera` (posed in the ground frame)."""
        p = self.params
        res = VisionResult()
        t = time.perf_counter()
        clock = [t]

        def lap(name: str) -> None:
            now = time.perf_counter()
            res.timings[name] = (now - clock[0]) * 1000.0
            clock[0] = now

        k = camera.intrinsics
        words = frame_words(frame, k.width, k.height)
        grid = self.table.segment_grid(words, ROW_STEP, COL_STEP)
        res.grid = grid
        lap("segmentation")
        v_runs, _ = scan_runs(grid, ROW_STEP, COL_STEP, horizontal=False)
        _, h_runs = scan_runs(ONE_BLUE[grid], ROW_STEP, COL_STEP, vertical=False)
        res.vertical_runs, res.horizontal_runs = v_runs, h_runs
        lap("runs")
        # object colours plus the white runs that can be field lines, one blob pass per direction
        v_keep = IS_OBJECT[v_runs.colour]
        h_keep = IS_POST_OR_BALL[h_runs.colour]
        if p.detect_lines:
            v_keep |= line_run_mask(v_runs, camera, p.features)
            h_keep |= line_run_mask(h_runs, camera, p.features)
        hb = form_blobs(v_runs.select(v_keep))
        vb = form_blobs(h_runs.select(h_keep))
        res.horizontal_blobs, res.vertical_blobs = hb, vb
        lap("blobs")
        res.posts, res.whole_goal, res.post_segments = detect_posts(camera, vb, hb, grid, ROW_STEP, COL_STEP, p.goals)
        lap("goals")
        res.robots = detect_robots(camera, hb, grid, ROW_STEP, COL_STEP, p.robots, res.posts)
        lap("robots")
        res.ball, res.ball_candidates, res.ball_rescan = detect_ball(words, self.table, camera, [hb, vb], grid,
                                                                     ROW_STEP, COL_STEP, p.ball)
        lap("ball")
        if p.detect_lines:
            exclude = [r.bbox for r in res.robots]
            for post in res.posts:
                w = max(post.width_px, 4.0)
                exclude.append((post.image_x - 1.5 * w, post.top_y - 4, post.image_x + 1.5 * w, post.image_y + 4))
            lines, curves, circle, inters, segs = detect_field_features(camera, [hb, vb], p.features, exclude)
            res.lines, res.curves, res.circle, res.intersections, res.line_segments = lines, curves, circle, inters, segs
        lap("lines")
        return res
