"""`spl colortable build --images/--log`, `spl colortable show`, the colour table as a module
parameter loaded by the configuration, and the table recorded in a robot's log."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from agent.config import COLOUR_TABLE_ATTACHMENT, AgentConfig
from agent.memory import Memory
from agent.memory.blocks import RobotIdentity
from agent.memory.vision_blocks import CameraImage
from agent.runtime import AgentRuntime
from agent.vision.camera_matrix import camera_matrix_block
from agent.vision.colortable import DEFAULT_TABLE_PATH, Colour, ColourTable
from agent.vision.module import VisionPerception
from field_server.rendering.fast import yuyv_to_bgr
from field_server.rendering.geometry import Label
from field_server.rendering.scene import Scene, SceneRobot
from logs.reader import read_attachments
from logs.recorder import Recorder
from spl.camera import camera_in_ground
from spl.messages import GroundTruth, RobotState
from spl.protocol import TruthFrame
from tools.vision import colortable_build
from tools.vision.autolabel import FieldObjects, KnownRobot, auto_label
from tools.vision.labels import IGNORE, erode_regions, region_class_lut, write_label_mask

VIEWS = [  # viewer x, y, theta, head pitch; ball; another robot
    ((-1500.0, 0.0, 0.0, 0.15), (-700.0, 150.0), ("red", -600.0, -450.0, 2.0)),
    ((1500.0, 300.0, math.pi, 0.15), (700.0, 100.0), ("blue", 500.0, 600.0, -1.0)),
]


def _view(renderer, k: int):
    (x, y, theta, pitch), ball, (team, rx, ry, rt) = VIEWS[k]
    scene = Scene(ball_x=ball[0], ball_y=ball[1], robots=[SceneRobot("blue", 1, x, y, theta, 0.0, pitch),
                                                          SceneRobot(team, 2, rx, ry, rt)], viewer=0)
    yuyv, labels = renderer.render(scene, "top", np.random.default_rng(k), labels=True)
    return scene, yuyv, labels


def _pose_json(scene: Scene) -> dict:
    v, other = scene.robots
    return {"camera_pose": {"camera": "top", "head_pitch": v.head_pitch}, "robot": {"x": v.x, "y": v.y, "theta": v.theta},
            "ball": {"x": scene.ball_x, "y": scene.ball_y},
            "robots": [{"team": other.team, "x": other.x, "y": other.y, "theta": other.theta}]}


def _classes_agree(table: ColourTable, yuyv: np.ndarray, labels: np.ndarray) -> dict[int, float]:
    """Share of the (inner) pixels of the field, lines, ball and goals that the table classes right."""
    full = table.segment_paired(yuyv.reshape(480, 1280).view("<u4"))
    inner = erode_regions(labels, 2)
    out = {}
    for region, c in ((Label.CARPET, Colour.GREEN), (Label.LINE, Colour.WHITE), (Label.BALL, Colour.ORANGE),
                      (Label.GOAL_YELLOW, Colour.YELLOW), (Label.GOAL_BLUE, Colour.BLUE)):
        if (inner == region).sum() > 50:
            out[int(c)] = float((full[inner == region] == c).mean())
    return out


def test_build_from_images_with_a_pose_file_and_a_label_mask(renderer, tmp_path, capsys):
    scene0, yuyv0, labels0 = _view(renderer, 0)
    scene1, yuyv1, labels1 = _view(renderer, 1)
    cv2.imwrite(str(tmp_path / "a.png"), yuyv_to_bgr(yuyv0))
    (tmp_path / "a.pose.json").write_text(json.dumps(_pose_json(scene0)))
    (tmp_path / "b.yuv").write_bytes(yuyv1.tobytes())
    write_label_mask(tmp_path / "b.labels.png", region_class_lut()[erode_regions(labels1, 1)])
    cv2.imwrite(str(tmp_path / "c.png"), yuyv_to_bgr(yuyv1))  # neither mask nor pose: skipped
    out = tmp_path / "t.npy"
    assert colortable_build.command(["build", "--images", str(tmp_path), "--out", str(out), "--report"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == 2 and info["hand_labelled"] == 1 and info["skipped_without_labels"] == 1
    assert info["samples"]["orange"] > 100 and info["samples"]["yellow"] > 100 and info["samples"]["blue"] > 100
    assert "classes" in info and isinstance(info["overlap"], list)
    table = ColourTable.load(out)
    for frame, labels in ((yuyv0, labels0), (yuyv1, labels1)):
        for c, share in _classes_agree(table, frame, labels).items():
            assert share > 0.9, (Colour(c), share)


def test_build_from_images_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert colortable_build.command(["build", "--images", str(tmp_path / "none")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert colortable_build.command(["build", "--images", str(tmp_path), "--out", str(tmp_path / "t.npy")]) == 2
    assert "no frame has a label mask" in capsys.readouterr().err
    (tmp_path / "a.yuv").write_bytes(b"\x00" * 614400)
    (tmp_path / "a.pose.json").write_text('{"robot": {"x": "left"}}')
    assert colortable_build.command(["build", "--images", str(tmp_path), "--out", str(tmp_path / "t.npy")]) == 2
    err = capsys.readouterr().err
    assert "a.pose.json" in err and err.count("\n") == 1
    (tmp_path / "a.pose.json").write_text('{"camera_pose": {"camera": "top"}}')
    assert colortable_build.command(["build", "--images", str(tmp_path), "--out", str(tmp_path / "t.npy")]) == 2
    assert '"robot"' in capsys.readouterr().err


def _write_robot_log(renderer, path, field_path):
    """A robot's log with camera images and camera matrices, and the field server's truth log."""
    rec = Recorder(str(path), metadata={"team": "blue", "player": 1})
    truth_rec = Recorder(str(field_path))
    for k, ((x, y, theta, pitch), ball, (team, rx, ry, rt)) in enumerate(VIEWS):
        t = 1.0 + k
        scene, yuyv, _ = _view(renderer, k)
        rec.write("/CameraImage", CameraImage(camera="top", data=yuyv.tobytes(), frame_index=k, sim_time=t), t)
        rec.write("/CameraMatrix", camera_matrix_block(camera_in_ground(0.0, pitch, "top"), "top", 0.0, pitch), t)
        truth = GroundTruth(sim_time=t, ball_x=ball[0], ball_y=ball[1], robots=[
            RobotState(team="blue", player=1, x=x, y=y, theta=theta, head_pitch=pitch),
            RobotState(team=team, player=2, x=rx, y=ry, theta=rt)])
        truth_rec.write("/truth", TruthFrame(tick=k, truth=truth), t)
    rec.close()
    truth_rec.close()


def test_build_from_a_robot_log_labels_its_images_with_the_match_truth(renderer, tmp_path, capsys):
    _write_robot_log(renderer, tmp_path / "blue-1.mcap", tmp_path / "field.mcap")
    out = tmp_path / "t.npy"
    assert colortable_build.command(["build", "--log", str(tmp_path / "blue-1.mcap"), "--out", str(out)]) == 0
    info = json.loads(capsys.readouterr().out)
    counts = info["log"][str(tmp_path / "blue-1.mcap")]
    assert counts["used"] == 2 and counts["pose_from"] == "truth"
    assert info["samples"]["pink"] > 50 and info["samples"]["robot_blue"] > 20
    table = ColourTable.load(out)
    _, yuyv, labels = _view(renderer, 0)
    for c, share in _classes_agree(table, yuyv, labels).items():
        assert share > 0.9, (Colour(c), share)
    assert colortable_build.command(["build", "--log", str(tmp_path / "missing.mcap")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_show_draws_the_slices_of_a_table(tmp_path, capsys):
    out = tmp_path / "t.png"
    assert colortable_build.command(["show", str(DEFAULT_TABLE_PATH), "--out", str(out)]) == 0
    info = json.loads(capsys.readouterr().out)
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 1000 and img.shape[1] > 1000
    assert info["bins"]["orange"] > 0
    # the slices show the classes in their display colours
    assert (img == np.array([0, 128, 255], np.uint8)).all(axis=2).sum() > 100  # orange
    assert colortable_build.command(["show", str(tmp_path / "none.npy"), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_table_attached_to_a_log_reads_back(tmp_path):
    table = ColourTable.load()
    rec = Recorder(str(tmp_path / "a.mcap"))
    rec.attach(COLOUR_TABLE_ATTACHMENT, "application/x-npz", table.to_bytes(compressed=True))
    rec.close()
    attached = read_attachments(str(tmp_path / "a.mcap"))[COLOUR_TABLE_ATTACHMENT]
    assert len(attached) < len(table.to_bytes()) / 10  # compressed: a few KB of the 256 KB table
    back = ColourTable.from_bytes(attached)
    assert np.array_equal(back.vuy, table.vuy)
    assert np.array_equal(ColourTable.from_bytes(table.to_bytes()).vuy, table.vuy)  # a plain .npy file too
    with pytest.raises(ValueError, match="not a colour table"):
        ColourTable.from_bytes(b"nonsense")


def test_auto_labels_of_a_robot_left_out_where_it_is_unknown(renderer):
    # a robot left out of the known objects: the field model alone calls it carpet, the screen drops it
    scene, yuyv, labels = _view(renderer, 0)
    regions = auto_label(scene.camera("top"), FieldObjects(ball=(scene.ball_x, scene.ball_y)))
    from tools.vision.labels import STATIC_REGIONS, robust_region_filter

    screened = robust_region_filter(yuyv, erode_regions(regions, 2), STATIC_REGIONS)
    robot = np.isin(labels, (6, 7, 8, 9))
    assert (erode_regions(regions, 2)[robot] == 1).mean() > 0.5  # the field model alone calls it carpet
    assert ((screened[robot] == 1).mean()) < 0.05  # the screen drops it
    kept = (screened == 1) & (labels == 1)
    assert kept.sum() > 0.9 * ((erode_regions(regions, 2) == 1) & (labels == 1)).sum()
    listed = auto_label(scene.camera("top"), FieldObjects(robots=[KnownRobot("red", -600.0, -450.0, 2.0)]))
    assert (listed[robot] == 1).mean() < 0.01 and (listed[robot] != IGNORE).any()
