"""The public match API (tools.matches) and the pytest plugin (tools.pytest_plugin)."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from tools.matches import MatchOptionError, Series, command_argv, run_match

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ["-q", "-p", "no:cacheprovider", "-c", str(ROOT / "pyproject.toml"), "--rootdir", str(ROOT)]
"""Test files outside the project still get its pytest configuration (and so the plugin)."""


def test_options_become_the_commands_flags():
    argv = command_argv("match", dict(seed=3, half_seconds=30, halves=1, perception="oracle", burst=True,
                                      agent_param=["blue-4:OraclePerception.robot_rate=0"], restart_crashed=True))
    assert argv == ["--seed", "3", "--half-seconds", "30", "--halves", "1", "--perception", "oracle", "--burst",
                    "--agent-param", "blue-4:OraclePerception.robot_rate=0", "--restart-crashed"]


@pytest.mark.parametrize("options, needle", [
    (dict(seeed=3), "unknown option 'seeed'"),
    (dict(half_seconds=-5), "positive number"),
    (dict(perception="sonar"), "invalid choice: 'sonar'"),
    (dict(restart_crashed="yes"), "takes True or False"),
])
def test_bad_options_raise_one_clear_error_before_anything_starts(options, needle, tmp_path):
    with pytest.raises(MatchOptionError, match=needle):
        run_match(out=str(tmp_path), **options)
    assert not any(tmp_path.iterdir())  # nothing started, nothing written


def test_series_reductions_and_windows():
    s = Series(np.array([0.0, 1.0, 2.0, 3.0]), np.array([5.0, 1.0, 3.0, 7.0]))
    assert s.median() == 4.0 and s.max() == 7.0 and s.min() == 1.0
    assert s.window(after=1.5).values.tolist() == [3.0, 7.0]
    assert s.at(1.9) == 1.0
    with pytest.raises(ValueError, match="empty"):
        s.window(after=10).median()


def pytest_in(path, *args, timeout=900):
    return subprocess.run([sys.executable, "-m", "pytest", *CONFIG, *args, str(path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout)


@pytest.mark.match
def test_the_examples_pass():
    r = pytest_in(ROOT / "examples")
    assert r.returncode == 0, r.stdout[-3000:]
    assert "3 passed" in r.stdout


PARALLEL = '''
import json, os

def _record(m, name):
    path = os.environ["SPL_RESULTS"]
    with open(os.path.join(path, name + ".json"), "w") as fh:
        json.dump({"id": m.summary["match_id"], "hash": m.ball_trajectory_sha256, "score": m.summary["score"],
                   "worker": os.environ.get("PYTEST_XDIST_WORKER", "")}, fh)

OPTS = dict(half_seconds=5, halves=1, ready_seconds=3, perception="oracle", world_model="simple", agents="blue-4,red-4")

def test_a(spl_match):
    _record(spl_match(seed=31, **OPTS), "a")

def test_b(spl_match):
    _record(spl_match(seed=32, **OPTS), "b")
'''


@pytest.mark.match
def test_two_matches_in_parallel_under_xdist_equal_the_same_matches_alone(tmp_path):
    (tmp_path / "test_parallel.py").write_text(PARALLEL)
    results = tmp_path / "results"
    results.mkdir()
    r = subprocess.run([sys.executable, "-m", "pytest", *CONFIG, "-n", "2", str(tmp_path / "test_parallel.py")],
                       capture_output=True, text=True, cwd=ROOT, timeout=900, env={**__import__("os").environ, "SPL_RESULTS": str(results)})
    assert r.returncode == 0, r.stdout[-3000:]
    a, b = (json.loads((results / f"{n}.json").read_text()) for n in ("a", "b"))
    assert a["id"] != b["id"] and {a["worker"], b["worker"]} == {"gw0", "gw1"}
    opts = dict(half_seconds=5, halves=1, ready_seconds=3, perception="oracle", world_model="simple", agents="blue-4,red-4")
    alone_a = run_match(out=str(tmp_path / "alone"), seed=31, **opts)
    alone_b = run_match(out=str(tmp_path / "alone"), seed=32, **opts)
    assert (a["hash"], a["score"]) == (alone_a.ball_trajectory_sha256, alone_a.summary["score"])
    assert (b["hash"], b["score"]) == (alone_b.ball_trajectory_sha256, alone_b.summary["score"])
    assert a["hash"] != b["hash"]


FAILING = '''
def test_expects_the_impossible(spl_match):
    m = spl_match(seed=7, half_seconds=3, halves=1, ready_seconds=2, perception="oracle", world_model="simple", agents="blue-4")
    assert m.score.blue == 99
'''


@pytest.mark.match
def test_a_failing_match_test_reports_its_run_folder_and_how_to_reproduce_it(tmp_path):
    (tmp_path / "test_failing.py").write_text(FAILING)
    r = pytest_in(tmp_path / "test_failing.py", "--basetemp", str(tmp_path / "base"))
    assert r.returncode == 1
    out = r.stdout
    assert "spl matches" in out and "run folder: " in out and "reproduce:  " in out
    folder = out.split("run folder: ", 1)[1].split()[0]
    assert (Path(folder) / "field.mcap").exists()  # a failing test keeps its run
    command = out.split("reproduce:  ", 1)[1].splitlines()[0]
    assert "-m tools.cli match" in command and "--seed 7" in command and "--json" in command


def test_a_headless_game_through_the_fixture_is_deterministic(spl_game):
    a = spl_game(seed=5, half_seconds=20, halves=1, ready_seconds=3)
    b = spl_game(seed=5, half_seconds=20, halves=1, ready_seconds=3, repeat=1)
    assert a.summary["game_over"] and a.sim_seconds >= 20.0
    assert (a.ball_trajectory_sha256, a.score) == (b.ball_trajectory_sha256, b.score)
    with pytest.raises(MatchOptionError, match="unknown option 'seeed'"):
        spl_game(seeed=5)


def test_a_headless_game_answers_the_same_questions_as_a_match(spl_game):
    g = spl_game(seed=4, half_seconds=20, halves=1, ready_seconds=3, world_model="simple", behaviour="soccer")
    truth = g.truth
    # one truth sample per camera frame of the game
    assert abs(len(truth.t) - g.sim_seconds * 30) <= 2
    assert truth.robots() == [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]
    # the ball starts on the centre spot and the kick-off moves it
    assert abs(truth.ball_x(before=1.0).values[0]) < 1.0
    assert truth.ball_speed(after=3.5).max() > 100.0
    # the simple filter on oracle percepts knows where the robot is, not exactly
    err = g.beliefs("blue-3").pose_error()
    assert len(err) > 300 and 0.0 < err.median() < 250.0
    assert g.beliefs("red-4").ball_error().median() < 300.0
    roles = {r for _, r in g.beliefs("blue-4").roles()}
    assert roles and roles <= {"keeper", "chaser", "supporter", "defender", "striker"}
    with pytest.raises(KeyError, match="no robot 'blue-9'"):
        g.beliefs("blue-9")
