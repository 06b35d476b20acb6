"""Calibration from a team's own frames and detection that does not rest on one shade.

Auto labelling against the renderer's truth; a table recalibrated from a handful of auto-labelled
frames of a changed-lighting variation against held-out frames of it; goal posts told from robot
bands by shape when the table cannot tell their blues apart; overlapping near/far posts; a ball
whose highlight the table calls yellow; robots whose white is too dark for the white class.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.vision.colortable import SIZE, Colour, ColourTable
from agent.vision.pipeline import VisionPipeline
from field_server.rendering.geometry import Label
from field_server.rendering.scene import Lighting, Scene, SceneRobot
from field_server.rendering.variations import VARIATIONS
from spl.camera import camera_in_ground
from tools.vision.autolabel import FieldObjects, KnownRobot, auto_label
from tools.vision.evaluation import evaluate
from tools.vision.labels import IGNORE, erode_regions, region_class_lut
from tools.vision.variation_eval import TARGETS, calibrate, figures, misses


def _rel(scene: Scene, x: float, y: float) -> tuple[float, float]:
    v = scene.robots[scene.viewer]
    c, s = math.cos(v.theta), math.sin(v.theta)
    return c * (x - v.x) + s * (y - v.y), -s * (x - v.x) + c * (y - v.y)


def _see(renderer, pipeline, scene, camera="top", seed=0):
    yuyv, labels = renderer.render(scene, camera, np.random.default_rng(seed), labels=True)
    v = scene.robots[scene.viewer]
    return pipeline.process(yuyv, camera_in_ground(v.head_yaw, v.head_pitch, camera, v.torso_height)), labels


def _recoloured(table: ColourTable, mapping: dict[Colour, Colour], y_min: int = 0) -> ColourTable:
    """The table with the classes of `mapping` replaced (in the bins from luma `y_min` up)."""
    vuy = table.vuy.copy()
    part = vuy[:, :, y_min >> 2:]
    for a, b in mapping.items():
        part[part == a] = b
    return ColourTable(vuy)


@pytest.mark.parametrize("theta", [0.0, 1.2, 2.6])
def test_auto_labels_agree_with_the_rendered_truth(renderer, theta):
    robots = [SceneRobot("blue", 1, -2000.0, 0.0, 0.0, 0.0, 0.15), SceneRobot("red", 2, -800.0, 450.0, theta),
              SceneRobot("blue", 3, -500.0, -600.0, theta + 1.0)]
    scene = Scene(ball_x=-1100.0, ball_y=-150.0, robots=robots, viewer=0)
    _, labels = renderer.render(scene, "top", None, labels=True)
    others = [KnownRobot(r.team, r.x, r.y, r.theta) for r in robots[1:]]
    regions = auto_label(scene.camera("top"), FieldObjects(ball=(scene.ball_x, scene.ball_y), robots=others))
    lut = region_class_lut()
    mine = lut[erode_regions(regions, 2)]
    truth = lut[labels]
    labelled = mine != IGNORE
    assert (mine[labelled] == truth[labelled]).mean() > 0.998
    for c in (Colour.GREEN, Colour.WHITE, Colour.ORANGE, Colour.YELLOW, Colour.PINK, Colour.ROBOT_BLUE):
        ours = mine == c
        assert ours.sum() >= 30, c
        assert (truth[ours] == c).mean() > 0.97, c
    # every object gets a good share of its pixels labelled (not just a few safe ones)
    for lab in (Label.BALL, Label.BAND_RED, Label.BAND_BLUE, Label.GOAL_YELLOW):
        assert ((regions == lab) & (labels == lab)).sum() > 0.5 * (labels == lab).sum(), lab


@pytest.mark.parametrize("camera, distance, side, turn, pitch", [
    ("top", 250.0, 0.0, 0.0, 0.4), ("top", 300.0, 120.0, 1.0, 0.3), ("top", 350.0, -150.0, 2.5, 0.2),
    ("top", 450.0, 0.0, 0.5, 0.4), ("top", 600.0, 200.0, 2.0, 0.0), ("bottom", 300.0, 120.0, 1.0, 0.3),
    ("bottom", 600.0, 200.0, 2.0, 0.0)])
def test_auto_labels_of_a_robot_close_by_seen_from_above_give_band_samples_only_on_the_band(renderer, camera, distance,
                                                                                             side, turn, pitch):
    # a teammate pressing against the viewer: the camera looks down onto its torso, which hides the
    # band's top and is wider than the labelled torso core
    mate = SceneRobot("red", 2, distance, side, turn)
    scene = Scene(ball_x=-2000.0, ball_y=-1500.0, robots=[SceneRobot("red", 1, 0.0, 0.0, 0.0, 0.0, pitch), mate], viewer=0)
    _, labels = renderer.render(scene, camera, None, labels=True)
    regions = auto_label(scene.camera(camera), FieldObjects(robots=[KnownRobot("red", mate.x, mate.y, mate.theta)]))
    lut = region_class_lut()
    mine, truth = lut[erode_regions(regions, 2)], lut[labels]
    for c in (Colour.PINK, Colour.WHITE):
        ours = mine == c
        if ours.any():
            assert (truth[ours] == c).mean() > 0.99, (c, int(ours.sum()), float((truth[ours] == c).mean()))
    # the band's sides still give samples where they show (a 2 px erosion takes much of a thin band)
    shown = (labels == Label.BAND_RED).sum()
    if shown > 1000:
        assert (mine == Colour.PINK).sum() > 0.15 * shown, float((mine == Colour.PINK).sum() / shown)


def test_a_table_from_a_handful_of_auto_labelled_dark_frames_meets_the_targets_on_held_out_frames():
    table, fitter = calibrate("dark", n_frames=8, seed=2011)
    assert set(fitter.samples) >= {"green", "white", "orange", "yellow", "blue", "pink", "robot_blue"}
    held_out = figures(evaluate(60, seed=77, table=table, variation="dark"))
    assert not misses(held_out), held_out
    assert held_out["ball_recall_4m"] >= TARGETS["ball_recall_4m"] and held_out["robots_recall"] >= TARGETS["robots_recall"]
    # the recalibration is what makes it: the shipped table misses targets on the same frames
    shipped = figures(evaluate(60, seed=77, table=ColourTable.load(), variation="dark"))
    assert misses(shipped), shipped


def test_blue_posts_are_not_taken_for_robot_bands_when_the_table_cannot_tell_their_blues_apart(renderer, table):
    # the blue goal ahead, a blue robot before its left post and a red one in the middle
    robots = [SceneRobot("red", 1, -500.0, 0.0, math.pi, 0.0, 0.0),
              SceneRobot("blue", 2, -2500.0, -450.0, 0.3), SceneRobot("red", 3, -1800.0, 250.0, -0.4)]
    scene = Scene(ball_x=-1800.0, ball_y=0.0, robots=robots, viewer=0)
    for mapping in ({Colour.BLUE: Colour.ROBOT_BLUE}, {Colour.ROBOT_BLUE: Colour.BLUE}):
        res, _ = _see(renderer, VisionPipeline(_recoloured(table, mapping)), scene)
        sides = {p.side: p for p in res.posts if p.colour == "blue"}
        assert res.whole_goal == "blue" and set(sides) == {"left", "right"}, mapping
        for post in renderer.field.posts_of("blue"):
            tx, ty = _rel(scene, post.x, post.y)
            assert math.hypot(sides[post.side].rel_x - tx, sides[post.side].rel_y - ty) < 0.08 * math.hypot(tx, ty)
        assert sorted(r.team for r in res.robots) == ["blue", "red"], mapping
        for r in res.robots:
            truth = robots[1] if r.team == "blue" else robots[2]
            tx, ty = _rel(scene, truth.x, truth.y)
            assert math.hypot(r.rel_x - tx, r.rel_y - ty) < max(300.0, 0.2 * math.hypot(tx, ty)), mapping


@pytest.mark.parametrize("x", [2925.0, 2935.0])
def test_overlapping_near_and_far_posts_are_kept_apart(renderer, pipeline, x):
    # standing beside the yellow goal, looking along its goal line: the far post shows beside the near one
    scene = Scene(ball_x=0.0, ball_y=0.0, robots=[SceneRobot("blue", 1, x, 1800.0, -math.pi / 2, 0.0, 0.0)], viewer=0)
    res, labels = _see(renderer, pipeline, scene)
    yellow = [p for p in res.posts if p.colour == "yellow"]
    assert len(yellow) == 2 and res.whole_goal == "yellow"
    for post in renderer.field.posts_of("yellow"):
        tx, ty = _rel(scene, post.x, post.y)
        d = math.hypot(tx, ty)
        assert min(math.hypot(p.rel_x - tx, p.rel_y - ty) for p in yellow) < 0.08 * d


@pytest.mark.parametrize("x, y, theta", [(2499.0, 1474.0, -1.38), (2512.0, 1410.0, -1.37), (2526.0, 1344.0, -1.37)])
def test_a_near_post_joined_by_its_crossbar_at_the_image_top_is_not_ranged_from_the_join(renderer, pipeline, x, y, theta):
    # a keeper walking back to its goal: the near post leaves the image at the bottom and, at the
    # top, runs into the crossbar's rows (another segment); its top is not in view
    scene = Scene(ball_x=0.0, ball_y=0.0, robots=[SceneRobot("red", 1, x, y, theta, 0.25, 0.11)], viewer=0)
    res, _ = _see(renderer, pipeline, scene)
    yellow = [p for p in res.posts if p.colour == "yellow"]
    assert len(yellow) == 2
    truth = [_rel(scene, post.x, post.y) for post in renderer.field.posts_of("yellow")]
    for p in yellow:
        tx, ty = min(truth, key=lambda t: abs(math.remainder(math.atan2(t[1], t[0]) - math.atan2(p.rel_y, p.rel_x), 2 * math.pi)))
        d = math.hypot(tx, ty)
        assert abs(math.hypot(p.rel_x, p.rel_y) - d) < 0.15 * d, (p.method, math.hypot(p.rel_x, p.rel_y), d)


def test_a_far_post_ranged_from_its_top_has_a_sigma_that_covers_a_top_taken_at_the_crossbar(renderer, pipeline):
    # a keeper's frame of a match: the far goal behind robots (no base in view), its crossbar not
    # classed blue in the blur of a nodding head; the posts' blue ends between the bar's lower edge and the goal's top
    from spl.camera import CameraCalibration

    calibration = CameraCalibration(-0.00669, 0.00957, 0.00371)
    robots = [SceneRobot("red", 1, 2600.0, 300.0, -3.05, 0.013, 0.0), SceneRobot("blue", 2, -1501.0, 670.0, 0.002, -0.157, 0.126),
              SceneRobot("blue", 4, 1274.0, 130.0, 0.085, 0.223, 0.445), SceneRobot("red", 2, 1790.0, 225.0, 2.194, 0.904, 0.279)]
    scene = Scene(ball_x=1469.0, ball_y=192.0, robots=robots, viewer=0, calibration=calibration, head_yaw_rate=0.03, head_pitch_rate=3.0,
                  lighting=Lighting(brightness=1.024, cast=(0.922, 1.060, 1.035)))
    yuyv, _ = renderer.render(scene, "top", np.random.default_rng(0))
    v = robots[0]
    res = pipeline.process(yuyv, camera_in_ground(v.head_yaw, v.head_pitch, "top", None, calibration=calibration))
    from_top = [p for p in res.posts if p.colour == "blue" and p.method == "top"]
    assert from_top, res.posts
    truth = [_rel(scene, post.x, post.y) for post in renderer.field.posts_of("blue")]
    for p in from_top:
        tx, ty = min(truth, key=lambda t: abs(math.remainder(math.atan2(t[1], t[0]) - math.atan2(p.rel_y, p.rel_x), 2 * math.pi)))
        assert abs(math.hypot(p.rel_x, p.rel_y) - math.hypot(tx, ty)) < 2.0 * p.distance_sigma, (p, math.hypot(tx, ty))


@pytest.mark.parametrize("distance, pitch, light", [(500.0, 0.4, (1.0, 0.0, 0.0)), (700.0, 0.35, (1.0, 0.0, 0.0)),
                                                   (1000.0, 0.3, (1.0, 0.0, 0.0)), (500.0, 0.4, (0.0, 1.0, 0.3))])
def test_a_ball_highlight_classed_yellow_is_ball_not_a_post(renderer, table, distance, pitch, light):
    # looking away from both goals, light from the side; the table calls the ball's brighter part yellow
    bright_yellow = _recoloured(table, {Colour.ORANGE: Colour.YELLOW}, y_min=112)
    viewer = SceneRobot("blue", 1, 0.0, -1200.0, -math.pi / 2 + 0.3, 0.0, pitch)
    scene = Scene(ball_x=distance * math.cos(viewer.theta), ball_y=viewer.y + distance * math.sin(viewer.theta),
                  robots=[viewer], viewer=0, lighting=Lighting(light_direction=light))
    res, labels = _see(renderer, VisionPipeline(bright_yellow), scene)
    yuyv, _ = renderer.render(scene, "top", np.random.default_rng(0))
    full = bright_yellow.segment_paired(yuyv.reshape(480, 1280).view("<u4"))
    assert (full[labels == Label.BALL] == Colour.YELLOW).mean() > 0.03  # the highlight really is yellow here
    assert res.posts == []
    assert res.ball is not None
    tx, ty = _rel(scene, scene.ball_x, scene.ball_y)
    assert math.hypot(res.ball.rel_x - tx, res.ball.rel_y - ty) < 0.05 * distance


def test_a_robot_whose_white_is_too_dark_for_the_white_class_is_found_by_band_and_body(renderer, table):
    grey = VARIATIONS["grey_robots"]
    robots = [SceneRobot("blue", 1, 0.0, 0.0, 0.0, 0.0, 0.15), SceneRobot("red", 2, 1600.0, 300.0, 2.5),
              SceneRobot("blue", 3, 2400.0, -700.0, 0.5)]
    scene = grey.apply(Scene(ball_x=-2000.0, ball_y=-1500.0, robots=robots, viewer=0))
    res, labels = _see(renderer, VisionPipeline(table), scene)
    body = labels == Label.ROBOT_BODY
    assert (res.grid[body[::2, ::4]] == Colour.WHITE).mean() < 0.1  # the shipped table sees no white body
    assert sorted(r.team for r in res.robots) == ["blue", "red"]
    for r in res.robots:
        truth = robots[1] if r.team == "red" else robots[2]
        assert math.hypot(r.rel_x - truth.x, r.rel_y - truth.y) < 0.15 * math.hypot(truth.x, truth.y)


def test_overlap_report_names_the_pair_that_shares_colours():
    from tools.vision.colortable_fit import ColourTableFitter

    fit = ColourTableFitter()
    rng = np.random.default_rng(0)
    n = 4000
    fit.add(rng.integers(80, 100, n), rng.integers(150, 170, n), rng.integers(100, 120, n), np.full(n, Colour.BLUE))
    fit.add(rng.integers(70, 90, n // 2), rng.integers(150, 170, n // 2), rng.integers(100, 120, n // 2),
            np.full(n // 2, Colour.ROBOT_BLUE))
    fit.add(rng.integers(100, 120, n), rng.integers(60, 80, n), rng.integers(60, 80, n), np.full(n, Colour.GREEN))
    table = fit.table()
    report = fit.overlap_report(table)
    pairs = {p["pair"]: p for p in report["pairs"]}
    assert set(pairs) == {"blue/robot_blue"} and pairs["blue/robot_blue"]["overlap"] > 0.3
    assert pairs["blue/robot_blue"]["shared_bins"] == "majority"
    # the shared bins went to the blue with more samples, not to UNKNOWN
    assert table.classify(85, 160, 110) == Colour.BLUE
    assert report["classes"]["green"]["classed_as"]["green"] > 0.95
    assert table.vuy.shape == (SIZE,) * 3
