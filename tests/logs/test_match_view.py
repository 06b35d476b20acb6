"""`spl view RUNDIR`: a match from above as a picture and as a video, from a match's logs."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from logs.scene import COLOURS

pytestmark = pytest.mark.match

FAST = dict(perception="oracle", world_model="simple", agents="blue-4,red-1", halves=1, half_seconds=8, ready_seconds=3)


@pytest.fixture
def run(spl_match):
    return spl_match(seed=21, **FAST)


def _spl(*args):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, timeout=600)


def _share(img: np.ndarray, name: str, tol: int = 30) -> float:
    bgr = np.array([c * 255 for c in COLOURS[name]][::-1])
    return float(np.mean(np.all(np.abs(img.astype(int) - bgr) < tol, axis=2)))


def test_a_picture_shows_the_robots_the_ball_and_the_score(run, tmp_path):
    out = tmp_path / "frame.png"
    r = _spl("view", run.run_dir, "--at", "9.0", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["robots"] == ["blue-4", "red-1"]
    img = cv2.imread(str(out))
    assert img.shape[1] == 1280 and img.shape[0] > 900
    assert _share(img, "carpet") > 0.5
    for colour in ("blue", "red", "ball"):
        assert _share(img, colour) > 1e-4, colour  # both robots and the ball are drawn


def test_a_video_has_one_frame_per_step_and_shows_the_match_moving(run, tmp_path):
    out = tmp_path / "match.mp4"
    r = _spl("view", run.run_dir, "--out", str(out), "--from", "6", "--to", "10", "--fps", "5", "--no-progress")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["frames"] == 21
    cap = cv2.VideoCapture(str(out))
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    assert len(frames) == 21
    assert np.mean(np.abs(frames[0].astype(int) - frames[-1].astype(int))) > 0.01  # things moved


def test_bad_requests_get_one_line(run, tmp_path):
    for args in (["view", str(tmp_path / "nowhere"), "--out", "x.mp4"],
                 ["view", run.run_dir, "--out", str(tmp_path / "f.png")],
                 ["view", run.run_dir, "--at", "1e9", "--out", str(tmp_path / "f.png")],
                 ["view", run.run_dir, "--out", str(tmp_path / "f.gif")]):
        r = _spl(*args)
        assert r.returncode != 0 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, (args, r.stderr)
    r = _spl("view", "kick-region", "--x", "1600", "--y", "300", "--out", str(tmp_path / "k.png"))
    assert r.returncode == 0 and (tmp_path / "k.png").exists()
