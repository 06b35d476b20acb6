"""Robot detection (report section 3.2.3).

Pink and blue HorizontalBlobs are the candidate waist bands (a blue band may be classed goal blue
or band blue: the two are one family here). Nearby blobs of one family are merged. A candidate is a
robot by shape and context, not by the shade of its body:

* the band lies wholly below the horizon (it is 300 mm high, every camera is higher; posts and
  crossbars reach above it), and has the height and width of a waist band at the distance it
  gives on the plane at band height;
* a body stands above and below it: the field does not show through the band's columns there
  (the torso above, the hips and legs below) - whatever shade the white has - or, as the report
  has it, there is white above and below.

Its ground position comes from the green found below the robot in the segmented grid: the lowest
point of the robot is where the field starts again under its feet.
"""

from __future__ import annotations

import math

import numpy as np

from spl.camera import CameraModel
from agent.vision.blobs import Blobs
from agent.vision.colortable import Colour
from agent.vision.detections import RobotDetection
from spl.records import quantity, record

BAND_COLOURS = {Colour.PINK: "red", Colour.ROBOT_BLUE: "blue", Colour.BLUE: "blue"}
"""Band classes and the team they mean; goal blue counts too (shades of one family)."""


@record
class RobotParams:
    """Robot detection from the waist bands."""

    min_area: float = quantity(24.0, "px^2", "smallest band (the area of merged blobs)")
    merge_gap: float = quantity(10.0, "px", "band blobs of one colour this close are merged")
    min_white_above: float = quantity(0.2, "", "share of white (torso) needed above the band")
    min_white_below: float = quantity(0.1, "", "share of white (legs) needed below the band")
    min_body_above: float = quantity(0.45, "", "share of the samples above the band (up the torso) that are not field")
    min_body_below: float = quantity(0.35, "", "share of the samples below the band (down to the feet) that are not field")
    band_height: float = quantity(300.0, "mm", "height of the band's centre above the ground, used when the feet are not seen")
    band_height_min: float = quantity(12.0, "mm", "smallest accepted band height at its distance")
    band_height_max: float = quantity(120.0, "mm", "largest accepted band height at its distance")
    band_width_min: float = quantity(45.0, "mm", "smallest accepted band width at its distance")
    band_width_max: float = quantity(420.0, "mm", "largest accepted band width at its distance")
    horizon_slack_px: float = quantity(2.0, "px", "a band may lie this far above the horizon")
    torso_above_band: float = quantity(150.0, "mm", "torso above the band")
    body_depth: float = quantity(90.0, "mm", "from the visible front of the feet to the robot's centre")


_GREEN = int(Colour.GREEN)
_WHITE = int(Colour.WHITE)
_FAMILY = {int(Colour.PINK): 0, int(Colour.ROBOT_BLUE): 1, int(Colour.BLUE): 1}


def _merge_boxes(boxes: list[list], p: RobotParams) -> list[list]:
    merged = True
    while merged and len(boxes) > 1:
        merged = False
        for a in range(len(boxes)):
            for b in range(a + 1, len(boxes)):
                A, B = boxes[a], boxes[b]
                if _FAMILY[A[4]] != _FAMILY[B[4]]:
                    continue
                gap = max(p.merge_gap, 1.5 * max(A[3] - A[1], B[3] - B[1]))
                if A[0] - gap <= B[2] and B[0] - gap <= A[2] and A[1] - gap <= B[3] and B[1] - gap <= A[3]:
                    colour = A[4] if A[5] >= B[5] else B[4]
                    boxes[a] = [min(A[0], B[0]), min(A[1], B[1]), max(A[2], B[2]), max(A[3], B[3]), colour, A[5] + B[5]]
                    del boxes[b]
                    merged = True
                    break
            if merged:
                break
    return boxes


def _row_of(camera: CameraModel, point: np.ndarray) -> float | None:
    uv, depth = camera.project(point[None])
    if not np.isfinite(uv).all() or depth[0] <= 0:
        return None
    return float(uv[0, 1])


def _inside_post(box, posts) -> bool:
    """Whether most of a blue band candidate's box lies on a blue post's image region."""
    u0, v0, u1, v1 = box[:4]
    area = max((u1 - u0 + 1) * (v1 - v0 + 1), 1.0)
    for q in posts:
        if q.colour != "blue":
            continue
        half = max(q.width_px, 4.0) * 0.75
        w = min(u1, q.image_x + half) - max(u0, q.image_x - half)
        h = min(v1, q.image_y) - max(v0, q.top_y)
        if w > 0 and h > 0 and w * h >= 0.5 * area:
            return True
    return False


def detect_robots(camera: CameraModel, horizontal_blobs: Blobs, grid: np.ndarray, row_step: int, col_step: int,
                  p: RobotParams, posts=()) -> list[RobotDetection]:
    """Robots from their bands; blue candidates on a detected blue post (`posts`) are that post."""
    boxes: list[list] = []
    ha, hb, hc = (float(x) for x in camera.horizon())

    def above_horizon(u: float, v: float) -> bool:  # camera.above_horizon of one pixel
        return ha * u + hb * v + hc > 0

    blobs = horizontal_blobs
    cand = np.flatnonzero(np.isin(blobs.colour, list(BAND_COLOURS)) & ~(blobs.area < p.min_area / 2))
    for i in cand.tolist():
        box = [*blobs.bbox_image(i), int(blobs.colour[i]), float(blobs.area[i])]
        # pieces of posts (above the horizon, or on a detected post) are not merged into bands
        if above_horizon((box[0] + box[2]) / 2.0, box[1] - p.horizon_slack_px):
            continue
        if _FAMILY[box[4]] == 1 and _inside_post(box, posts):
            continue
        boxes.append(box)
    boxes = _merge_boxes(boxes, p)
    out = []
    n_rows, n_cols = grid.shape
    f = camera.intrinsics.fx
    cam_xy = camera.position[:2]
    for u0, v0, u1, v1, colour, area in boxes:
        if area < p.min_area:
            continue
        if _FAMILY[colour] == 1 and _inside_post((u0, v0, u1, v1), posts):
            continue
        u = (u0 + u1) / 2.0
        # wholly below the horizon: posts and crossbars reach above it, bands never do
        if above_horizon(u, v0 - p.horizon_slack_px):
            continue
        band_h = max(v1 - v0 + 1, 2 * row_step)
        band_xy, band_ok = camera.image_to_plane(np.array([[u, (v0 + v1) / 2.0]]), p.band_height)
        if not band_ok[0]:
            continue
        band_range = math.hypot(float(np.hypot(*(band_xy[0] - cam_xy))), camera.position[2] - p.band_height)
        h_mm, w_mm = band_h * band_range / f, (u1 - u0 + 1) * band_range / f
        c0, c1 = max(0, int(u0 // col_step)), min(n_cols, int(u1 // col_step) + 1)
        r_top, r_bot = int(v0 // row_step), int(v1 // row_step) + 1
        cut_top = r_top <= 1
        cut_bottom = r_bot >= n_rows - 1
        cut_side = c0 == 0 or c1 >= n_cols
        h_lo, h_hi, w_lo, w_hi = p.band_height_min, p.band_height_max, p.band_width_min, p.band_width_max
        if not (h_mm <= h_hi and w_mm <= w_hi and (h_mm >= h_lo or cut_top or cut_bottom)
                and (w_mm >= w_lo or cut_side)):
            continue
        # rows of the torso top and of the feet, from the band's place on the field
        band_point = np.array([band_xy[0][0], band_xy[0][1], p.band_height])
        top_row = _row_of(camera, band_point + np.array([0.0, 0.0, p.torso_above_band]))
        feet_row = _row_of(camera, np.array([band_point[0], band_point[1], 0.0]))
        r_torso = r_top - max(2, int(round(1.5 * band_h / row_step)))
        if top_row is not None:
            r_torso = min(r_torso, int(top_row // row_step))
        r_feet = r_bot + max(2, int(round(1.5 * band_h / row_step)))
        if feet_row is not None:
            r_feet = max(r_feet, int(feet_row // row_step))
        above = grid[max(0, r_torso): r_top, c0:c1]
        below = grid[r_bot: min(n_rows, r_bot + max(2, int(0.8 * (r_feet - r_bot)))), c0:c1]
        # shares of samples (np.mean of the masks: counts over sizes)
        body_above = np.count_nonzero(above != _GREEN) / above.size if above.size else 0.0
        body_below = np.count_nonzero(below != _GREEN) / below.size if below.size else 0.0
        h_rows = max(2, int(round(1.5 * band_h / row_step)))
        near_above = grid[max(0, r_top - h_rows): r_top, c0:c1]
        near_below = grid[r_bot: r_bot + h_rows, c0:c1]
        white_above = np.count_nonzero(near_above == _WHITE) / near_above.size if near_above.size else 0.0
        white_below = np.count_nonzero(near_below == _WHITE) / near_below.size if near_below.size else 0.0
        white = (white_above >= p.min_white_above or cut_top) and (white_below >= p.min_white_below or cut_bottom)
        body = (body_above >= p.min_body_above or cut_top) and (body_below >= p.min_body_below or cut_bottom)
        if not body:
            continue
        # feet: per column, the lowest non-green sample before the green resumes under the robot
        max_rows = max(int(round(9 * band_h / row_step)) + 4, int(1.4 * (r_feet - r_bot)) + 4)
        feet_r = -1
        feet_cut = False
        win = grid[r_bot: min(n_rows, r_bot + max_rows), c0:c1]  # all columns at once
        if len(win) >= 3 and win.shape[1] > 0:
            green = win == _GREEN
            body_before = np.cumsum(~green, axis=0) > 0
            resume = green[1:-1] & green[2:] & body_before[:-2]  # row i + 1 resumes the green
            has = resume.any(axis=0)
            # a body column running out of the image: the feet are below it, not seen
            feet_cut = r_bot + len(win) >= n_rows and bool((~has & ~green[-1]).any())
            if has.any() and not feet_cut:
                first = np.argmax(resume, axis=0) + 1  # first resuming row per column
                rows = np.arange(len(win))[:, None]
                lowest = np.where(~green & (rows < first[None, :]), rows, -1).max(axis=0)
                lowest = lowest[has]
                if (lowest >= 0).any():
                    feet_r = r_bot + int(lowest.max())
        feet = False
        if feet_r >= 0:
            v = feet_r * row_step + row_step
            xy, ok = camera.image_to_plane(np.array([[u, v]]), 0.0)
            feet = bool(ok[0])
            if feet:
                d_feet = float(np.hypot(*(xy[0] - cam_xy)))
                d_band = float(np.hypot(*(band_xy[0] - cam_xy)))
                feet = 0.75 < d_feet / max(d_band, 1.0) < 1.33
        if not feet and not white and not cut_bottom and not feet_cut:
            continue  # neither the report's white body nor the field resuming under the feet
        if not feet:
            v = (v0 + v1) / 2.0
            xy = band_xy
        rel = xy[0]
        d_vec = rel - cam_xy
        n = float(np.linalg.norm(d_vec))
        if n > 1e-6:
            rel = rel + d_vec / n * p.body_depth
        dist = float(np.hypot(*rel))
        sigma = (0.06 * dist + 40.0) if feet else (0.15 * dist + 80.0)
        out.append(RobotDetection(
            team=BAND_COLOURS[Colour(colour)], image_x=float(u), image_y=float(v), rel_x=float(rel[0]),
            rel_y=float(rel[1]), distance_sigma=float(sigma), bearing_sigma=float((u1 - u0) / f * 0.3 + 0.02),
            bbox=(float(u0), float(v0 - 1.5 * band_h), float(u1), float(v if feet else v1 + 6 * band_h)),
            feet_found=feet,
        ))
    return out
