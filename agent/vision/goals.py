"""Goal-post detection from vertical yellow and blue segments (report section 3.2.1).

Horizontal runs across a post merge into VerticalBlobs; Algorithm 1 chains them into vertical
segments. Segments of one colour that cover the same columns are one post region (a post split by
an occluder, or a near and a far post of one goal seen nearly in line). A region whose runs stick
out to one side, below the crossbar and over enough rows, holds two posts: the near one (the
columns of its lowest rows) and the far one (what sticks out, with its own base). The pipeline
hands this stage goal blue and robot-band blue as one colour: a post is told from a robot's band
by shape and context, not by shade. A post

* reaches above the horizon (posts are 800 mm tall, every camera is lower) while its base is below,
* is taller than wide, and
* has the width of a 100 mm post at the distance its base (or top) gives, and, when both ends
  are seen, the height of one.

Its position comes from the base on the ground plane when the base is seen against the field, else
from the top on the plane at the goal's height, else from the apparent width. Two posts of one
colour make a whole goal (left and right by image column); a lone post is left or right when the
crossbar leaves its top towards one side.
"""

from __future__ import annotations

import math

import numpy as np

from spl.camera import CameraModel
from agent.vision.blobs import Blobs
from agent.vision.colortable import Colour
from agent.vision.detections import PostDetection
from agent.vision.segments import LineSegment, PostSegmentParams, find_segments
from spl.records import integer, nested, quantity, record

GOAL_COLOURS = {Colour.YELLOW: "yellow", Colour.BLUE: "blue"}
COLOUR_FAMILY = {int(Colour.YELLOW): (int(Colour.YELLOW),), int(Colour.BLUE): (int(Colour.BLUE), int(Colour.ROBOT_BLUE))}
"""Classes a post of each colour may show (the table may class some of a blue post as band blue)."""


@record
class GoalParams:
    """Goal-post detection."""

    post_radius: float = quantity(50.0, "mm", "radius of a goal post")
    goal_height: float = quantity(800.0, "mm", "height of the crossbar")
    goal_width: float = quantity(1400.0, "mm", "distance between the posts' centres")
    min_height_px: float = quantity(10.0, "px", "shortest post in the image")
    min_elongation: float = quantity(1.5, "", "smallest height/width of a post in the image")
    horizon_slack_px: float = quantity(3.0, "px", "a post's top may lie this far below the horizon (camera height and pose errors)")
    width_ratio_min: float = quantity(0.4, "", "smallest accepted measured / expected width of a post at its distance")
    width_ratio_max: float = quantity(2.6, "", "largest accepted measured / expected width of a post at its distance")
    height_ratio_min: float = quantity(0.6, "", "lowest accepted post top above the ground / goal height (base and top seen)")
    height_ratio_max: float = quantity(1.35, "", "highest accepted post top above the ground / goal height (base and top seen)")
    max_distance: float = quantity(9000.0, "mm", "no post of the field is farther from a robot on its carpet (a farther one is noise)")
    top_row_error_px: float = quantity(2.0, "px", "row error of a post's top (scan rows, blur) in its range's sigma")
    top_height_error_bar: float = quantity(25.0, "mm", "height error of a post's top with the crossbar seen beside it")
    min_top_height: float = quantity(100.0, "mm", "least height of a post's top above the camera in a range's sigma")
    overlap_rows: int = integer(3, "rows", "rows a second post must stick out of a post region over to be split off")
    segment: PostSegmentParams = nested(PostSegmentParams, "Algorithm 1 over the posts' runs")


def post_segments(vertical_blobs: Blobs, p: GoalParams) -> list[LineSegment]:
    """Algorithm 1 over yellow and blue VerticalBlobs, one colour at a time."""
    out = []
    for colour in GOAL_COLOURS:
        idx = np.flatnonzero(vertical_blobs.colour == colour)
        if len(idx):
            out.extend(find_segments(vertical_blobs, idx, p.segment))
    return out


def _segment_runs(s: LineSegment, blobs: Blobs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, first column, last column) of every horizontal run of a post segment."""
    r = blobs.runs
    sl = np.concatenate([np.arange(blobs.offsets[b], blobs.offsets[b + 1]) for b in s.blobs])
    ss = r.sample_step
    return ((r.line[sl] * r.line_step).astype(float), (r.start[sl] * ss).astype(float),
            (r.end[sl] * ss + ss - 1).astype(float))


def _median(a: np.ndarray) -> float:
    """`np.median` of a short 1-D array (the same value: the middle element, or the mean of the two)."""
    n = len(a)
    if n == 0:
        return math.nan
    srt = np.sort(a)
    h = n // 2
    return srt[h] if n % 2 else (srt[h - 1] + srt[h]) / 2


def _at(fit: np.ndarray, x):
    """The line `fit` ([k, d]) at x (what `np.polyval` gives for a line)."""
    return fit[0] * x + fit[1]


def _new_group(colour: int, v, u0, u1) -> dict:
    return {"colour": colour, "v": v, "u0": u0, "u1": u1}


def _finish(g: dict, row_step: int) -> dict:
    """Centres, extent, width and axis fit of a group from its runs."""
    v, u0, u1 = g["v"], g["u0"], g["u1"]
    g["u"] = (u0 + u1) / 2.0
    g["top"], g["bottom"] = float(v.min()) - row_step / 2, float(v.max()) + row_step / 2
    g["width"] = float(_median(u1 - u0 + 1.0))
    g["fit"] = np.polyfit(v, g["u"], 1) if np.ptp(v) > 0 else np.array([0.0, float(np.mean(g["u"]))])
    return g


def _split_overlap(g: dict, row_step: int, col_step: int, p: GoalParams) -> list[dict]:
    """A post region as one post, or as a near post and the far post sticking out beside it."""
    v, u0, u1 = g["v"], g["u0"], g["u1"]
    if len(v) < 8 or np.ptp(v) < 6 * row_step:
        return [g]
    order = np.argsort(v)
    v, u0, u1 = v[order], u0[order], u1[order]
    # the near post alone: the lowest quarter of the rows (nearer posts stand lower in the image)
    low = v >= v.max() - 0.25 * np.ptp(v)
    fit_l = np.polyfit(v[low], u0[low], 1) if np.ptp(v[low]) > 0 else np.array([0.0, float(_median(u0[low]))])
    fit_r = np.polyfit(v[low], u1[low], 1) if np.ptp(v[low]) > 0 else np.array([0.0, float(_median(u1[low]))])
    w_near = float(_median(u1[low] - u0[low] + 1.0))
    if low.sum() < 3 or (_at(fit_r, v) - _at(fit_l, v) < 0.5 * w_near).any():
        return [g]
    margin = max(2.0 * col_step, 0.3 * w_near)
    for side, ext in (("left", _at(fit_l, v) - u0), ("right", u1 - _at(fit_r, v))):
        out = ext > margin
        if out.sum() < p.overlap_rows:
            continue
        # below the crossbar (as thick as the post) and over enough rows: a second post
        v_far_base = float(v[out].max())
        if v_far_base < v.min() + 2.5 * w_near:
            continue
        near = _new_group(g["colour"], v, np.maximum(u0, _at(fit_l, v)), np.minimum(u1, _at(fit_r, v)))
        if side == "left":
            far = _new_group(g["colour"], v[out], u0[out], _at(fit_l, v[out]) - 1.0)
        else:
            far = _new_group(g["colour"], v[out], _at(fit_r, v[out]) + 1.0, u1[out])
        far["hidden_side"] = "right" if side == "left" else "left"
        return [_finish(near, row_step), _finish(far, row_step)]
    return [g]


def detect_posts(camera: CameraModel, vertical_blobs: Blobs, horizontal_blobs: Blobs, grid: np.ndarray,
                 row_step: int, col_step: int, p: GoalParams) -> tuple[list[PostDetection], str, list[LineSegment]]:
    """(posts, colour of a whole goal or "", the vertical segments)."""
    segs = post_segments(vertical_blobs, p)
    height = camera.intrinsics.height
    f = camera.intrinsics.fx
    # post regions: segments of one colour sharing columns (a post split by an occluder, or two
    # posts nearly in line)
    groups: list[dict] = []
    for s in segs:
        v, u0, u1 = _segment_runs(s, vertical_blobs)
        thick = float(_median(u1 - u0 + 1.0))
        top, bottom = float(v.min()) - row_step / 2, float(v.max()) + row_step / 2
        if bottom - top < thick and top > row_step and bottom < height - row_step:
            continue  # wider than tall: a crossbar, not a post
        c = (u0 + u1) / 2.0
        fit = np.polyfit(v, c, 1) if np.ptp(v) > 0 else np.array([0.0, float(np.mean(c))])
        for g in groups:
            if g["colour"] != s.colour:
                continue
            # compare the two pieces' columns at the rows between them
            row = (max(top, g["top"]) + min(bottom, g["bottom"])) / 2.0
            if abs(_at(fit, row) - _at(g["fit"], row)) < 0.75 * max(thick, g["width"]) + 2.0:
                g["v"] = np.concatenate([g["v"], v])
                g["u0"] = np.concatenate([g["u0"], u0])
                g["u1"] = np.concatenate([g["u1"], u1])
                _finish(g, row_step)
                break
        else:
            groups.append(_finish(_new_group(s.colour, v, u0, u1), row_step))
    regions = []
    for g in groups:
        regions.extend(_split_overlap(g, row_step, col_step, p))
    posts: list[PostDetection] = []
    bar_sides: list[str] = []
    for g in regions:
        # keep the rows on the post's axis (drop a crossbar the region may have run into)
        if len(g["v"]) >= 4:
            low = g["v"] >= _median(g["v"])
            axis = np.polyfit(g["v"][low], g["u"][low], 1) if np.ptp(g["v"][low]) > 0 else g["fit"]
            on_axis = np.abs(g["u"] - _at(axis, g["v"])) <= max(g["width"], 4.0)
            if on_axis.sum() >= 2:
                # the post goes on where a crossbar joins it (its rows widened, dropped here or
                # taken by the bar's segment): its top is where its colour ends up its axis, the
                # bar's top edge there, the goal's top
                top = _axis_top(grid, COLOUR_FAMILY[int(g["colour"])], axis, float(g["v"][on_axis].min()), row_step, col_step)
                g["u"], g["v"], g["u0"], g["u1"] = g["u"][on_axis], g["v"][on_axis], g["u0"][on_axis], g["u1"][on_axis]
                g["top"] = top - row_step / 2
                g["bottom"] = float(g["v"].max()) + row_step / 2
        span = g["bottom"] - g["top"]
        w = g["width"]
        cut_top = g["top"] <= row_step
        cut_bottom = g["bottom"] >= height - row_step
        # the top rows at the image's left or right border: the post leaves the image there
        top_rows = g["v"] <= g["top"] + 2 * row_step
        cut_side = bool(top_rows.any() and ((g["u0"][top_rows] <= col_step).any()
                                            or (g["u1"][top_rows] >= camera.intrinsics.width - 1 - col_step).any()))
        if span < p.min_height_px:
            continue
        if span < p.min_elongation * w and not (cut_top or cut_bottom):
            continue
        order = np.argsort(g["v"])
        v_sorted = g["v"][order]
        u_sorted = g["u"][order]
        n_tail = max(2, len(v_sorted) // 5)
        base_u = float(_median(u_sorted[-n_tail:]))
        top_u = float(_median(u_sorted[:n_tail]))
        base_v = g["bottom"]
        if camera.above_horizon(np.array([[base_u, base_v]]))[0] and not cut_bottom:
            continue
        # context: a post reaches above the horizon (a band, a ball or a highlight stays below it)
        if not (cut_top or cut_side) and not camera.above_horizon(np.array([[top_u, g["top"] + p.horizon_slack_px]]))[0]:
            continue
        # base seen against the field: green or white grid samples just below it (a line under
        # the base may be unclassified: a few rows are looked at)
        gr, gc = int(base_v // row_step) + 1, int(round(base_u / col_step))
        below = grid[gr: gr + 5, max(0, gc - 1): gc + 2] if gr < grid.shape[0] else grid[:0]
        base_visible = (not cut_bottom) and below.size > 0 and bool(
            np.isin(below, (Colour.GREEN, Colour.WHITE)).mean() >= 0.4)
        bar_side, bar_top, bar_bottom = _crossbar_side(top_u, g["top"], w, horizontal_blobs, int(g["colour"]))
        # the post's visible top is the goal's top, or the crossbar's lower edge when the bar's
        # own rows were not taken as the post's
        top_height = p.goal_height
        if bar_side != "none" and abs(g["top"] - bar_bottom) < abs(g["top"] - bar_top):
            top_height -= 2.0 * p.post_radius
        method = "width"
        rel = None
        if base_visible:
            xy, ok = camera.image_to_plane(np.array([[base_u, base_v]]), 0.0)
            if ok[0]:
                rel, method = xy[0], "base"
        if rel is None and not cut_top:
            xy, ok = camera.image_to_plane(np.array([[top_u, g["top"]]]), top_height)
            if ok[0]:
                rel, method = xy[0], "top"
        if rel is None:
            # the apparent width gives the range to the post's axis along the ray
            ray = camera.rays(np.array([[base_u, (g["top"] + g["bottom"]) / 2]]))[0]
            rel = camera.position[:2] + ray[:2] * (p.post_radius * 2.0 * f / max(w, 1.0))
        # shape at that distance: the width of a post, and its height when both ends are seen
        ground = float(np.hypot(*(rel - camera.position[:2])))
        if ground > p.max_distance:
            continue
        # a post leaving the image at a side, or the far one of two in line, shows less than its width
        partly = "hidden_side" in g or bool((g["u0"] <= col_step).any()
                                            or (g["u1"] >= camera.intrinsics.width - 1 - col_step).any())
        if method != "width":
            expected = 2.0 * p.post_radius * f / max(math.hypot(ground, camera.position[2]), 1.0)
            measured = max(w, expected) if partly else w
            if not (p.width_ratio_min * expected <= measured <= p.width_ratio_max * expected + 2.0):
                continue
        if method == "base" and not (cut_top or cut_side):
            ray = camera.rays(np.array([[top_u, g["top"]]]))[0]
            z_top = camera.position[2] + ground * ray[2] / max(math.hypot(ray[0], ray[1]), 1e-9)
            if not (p.height_ratio_min * p.goal_height <= z_top <= p.height_ratio_max * p.goal_height):
                continue
        if "hidden_side" in g:
            # the far post's axis lies half a post width in from its visible outer edge
            expected = 2.0 * p.post_radius * f / max(math.hypot(ground, camera.position[2]), 1.0)
            outer = float(_median(g["u0"])) if g["hidden_side"] == "right" else float(_median(g["u1"]))
            base_u = outer + expected / 2.0 if g["hidden_side"] == "right" else outer - expected / 2.0
            xy, ok = camera.image_to_plane(np.array([[base_u, base_v]]), 0.0)
            if method == "base" and ok[0]:
                rel = xy[0]
        # the base and top points are on the post's near surface: move to its axis
        d_vec = rel - camera.position[:2]
        n = float(np.linalg.norm(d_vec))
        if n > 1e-6 and method != "width":
            rel = rel + d_vec / n * p.post_radius
        dist = float(np.hypot(*rel))
        if method == "top":
            # the top is a little above the camera: a row off, or a top at the crossbar's lower
            # edge taken for the goal's top (a bar the table did not class, a blurred one), moves
            # the range in proportion to the distance over that height
            above = max(top_height - camera.position[2], p.min_top_height)
            height_error = (p.top_height_error_bar if bar_side != "none" else 2.0 * p.post_radius)
            sigma = 0.02 * dist + 30.0 + dist * (dist * p.top_row_error_px / f + height_error) / above
        else:
            sigma = {"base": 0.04 * dist + dist * dist / max(camera.position[2], 100.0) / f,
                     "width": (0.4 if partly else 0.2) * dist + 50.0}[method]
        posts.append(PostDetection(
            colour=GOAL_COLOURS[Colour(g["colour"])], side="unknown", image_x=base_u, image_y=base_v,
            top_y=g["top"], width_px=w, rel_x=float(rel[0]), rel_y=float(rel[1]),
            distance_sigma=float(sigma), bearing_sigma=float(max(w, 2.0) / f * 0.5 + 0.01),
            base_visible=base_visible, method=method,
        ))
        bar_sides.append(bar_side)
    whole = ""
    for colour in ("yellow", "blue"):
        same = [k for k, q in enumerate(posts) if q.colour == colour]
        best = None
        for i in same:
            for j in same:
                if posts[i].image_x >= posts[j].image_x:
                    continue
                a, b = posts[i], posts[j]
                sep = math.hypot(a.rel_x - b.rel_x, a.rel_y - b.rel_y)
                err = abs(sep - p.goal_width) / p.goal_width
                if "width" in (a.method, b.method):
                    err = min(err, 0.5)
                if err < 0.5 and (best is None or err < best[0]):
                    best = (err, i, j)
        if best is not None:
            posts[best[1]].side, posts[best[2]].side = "left", "right"
            whole = whole or colour
        for k in same:
            if posts[k].side == "unknown" and bar_sides[k] in ("left", "right"):
                posts[k].side = bar_sides[k]
    return posts, whole, segs


def _axis_top(grid: np.ndarray, colours: tuple[int, ...], axis: np.ndarray, top: float, row_step: int,
              col_step: int) -> float:
    """The row where the post's colour ends going up its axis from `top` in the colour grid (one
    sample of another colour is skipped): a post goes on where a crossbar joins it, whichever
    segment took those rows."""
    row = int(top // row_step)
    gap = 0
    best = row
    while row > 0 and gap <= 1:
        row -= 1
        col = int(round(_at(axis, row * row_step) / col_step))
        if not 0 <= col < grid.shape[1]:
            break
        if grid[row, col] in colours:
            best, gap = row, 0
        else:
            gap += 1
    return float(best * row_step)


def _crossbar_side(top_u: float, top_v: float, width: float, horizontal_blobs: Blobs,
                   colour: int) -> tuple[str, float, float]:
    """Where a crossbar leaves the post's top - "left" post (bar to the right), "right", or "none" -
    and the rows of the bar's top and bottom edges there."""
    reach = width + 2.0 * horizontal_blobs.runs.line_step  # blob columns lie on the scan lines
    for i in np.flatnonzero(np.isin(horizontal_blobs.colour, COLOUR_FAMILY[colour])):
        u0, v0, u1, v1 = horizontal_blobs.bbox_image(int(i))
        if u1 - u0 < 3 * width:
            continue
        if v1 < top_v - 2 * width - 6 or v0 > top_v + 6:
            continue
        if u0 > top_u + reach or u1 < top_u - reach:
            continue
        mid = (u0 + u1) / 2
        # the bar's edges where it meets the post (a receding bar slopes across the image)
        runs = horizontal_blobs.runs
        sl = horizontal_blobs.run_slice(int(i))
        near = np.abs(runs.x[sl] - top_u) <= reach
        if near.any():
            v0, v1 = float(runs.y_start[sl][near].min()), float(runs.y_end[sl][near].max())
        return ("left" if mid > top_u else "right"), float(v0), float(v1)
    return "none", 0.0, 0.0
