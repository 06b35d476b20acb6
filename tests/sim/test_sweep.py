"""Sweeps: the statistics, and the same table from the local pool and from a Dask cluster."""

import json
import math
import subprocess
import sys

import pytest

from tools.sim import sweep as sw

SMALL = ["--games", "2", "--param", "blue:LightMotion.strike_delay=1.44,0.9", "--half-seconds", "8", "--halves", "1",
         "--ready-seconds", "1", "--quiet", "--json"]


def run(argv):
    p = subprocess.run([sys.executable, "-m", "tools.cli", "sweep", *argv], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_wilson_interval_known_values():
    lo, hi = sw.wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = sw.wilson(5, 10)
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    m, lo, hi = sw.mean_interval([1.0, -1.0, 1.0, -1.0])
    assert m == 0.0 and hi == pytest.approx(1.96 * math.sqrt(4 / 3) / 2, rel=1e-3) and lo == -hi


def test_axes_make_a_grid_and_single_values_stay_fixed():
    axes, fixed = sw.parse_axes(["blue:A.x=1,2", "red:B.y=a,b,c", "C.z=5"])
    grid = sw.settings_grid(axes)
    assert len(grid) == 6 and grid[0] == {"blue:A.x": 1, "red:B.y": "a"} and fixed == ["C.z=5"]
    with pytest.raises(ValueError):
        sw.parse_axes(["A.x=1,2"])  # an axis names its team


def test_the_table_counts_wins_draws_and_losses():
    results = [{"setting": 0, "game": i, "score": s, "falls": 0, "penalties": 0, "falls_by_cause": {"teammate": i}, "territory": 0.5 + 0.1 * i,
                "chasers": {"blue": {"none": 0.0, "one": 1.0 - 0.1 * i, "two_or_more": 0.1 * i}}}
               for i, s in
               enumerate([{"blue": 2, "red": 0}, {"blue": 0, "red": 0}, {"blue": 0, "red": 1}, {"blue": 1, "red": 0}])]
    row = sw.table([{}], results)[0]
    assert row["teammate_falls_per_game"] == pytest.approx(1.5)
    assert row["blue_territory"] == pytest.approx(0.65) and row["blue_territory_ci95"][0] < 0.65 < row["blue_territory_ci95"][1]
    assert row["blue_one_chaser"] == pytest.approx(0.85)
    old = [{k: v for k, v in r.items() if k not in ("territory", "falls_by_cause", "chasers")} for r in results]  # logged by an older sweep
    row = sw.table([{}], old)[0]
    assert row["blue_territory"] is None and row["teammate_falls_per_game"] is None and row["wins"] == 2
    assert row["blue_one_chaser"] is None
    assert (row["wins"], row["draws"], row["losses"]) == (2, 1, 1)
    assert row["goal_difference"] == pytest.approx(0.5) and row["goals_per_game"] == pytest.approx(1.0)


def test_the_table_is_the_same_whatever_the_workers_and_the_engine():
    from distributed import LocalCluster

    one = run([*SMALL, "--workers", "1"])
    two = run([*SMALL, "--workers", "2"])
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", host="127.0.0.1") as cluster:
        dask = run([*SMALL, "--engine", "dask", "--address", cluster.scheduler_address])
    assert one["table"] == two["table"] == dask["table"]
    assert len(one["table"]) == 2 and all(r["games"] == 2 for r in one["table"])


def test_bad_sweeps_get_one_line():
    for argv in (["--param", "blue:Nope.x=1,2"], ["--param", "A.x=1,2"], ["--address", "tcp://127.0.0.1:1"], ["--games", "0"]):
        p = subprocess.run([sys.executable, "-m", "tools.cli", "sweep", "--half-seconds", "1", "--quiet", *argv],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode != 0 and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, (argv, p.stderr)


def test_a_stopped_sweep_resumes_from_its_games_log(tmp_path):
    log = tmp_path / "games.jsonl"
    first = run([*SMALL, "--games", "1", "--workers", "2", "--games-log", str(log)])
    lines = log.read_text().splitlines()
    assert first["games_played"] == 2 and len(lines) == 2 and {json.loads(x)["seed"] for x in lines} == {1}
    log.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # stopped while writing the second game
    run([*SMALL, "--workers", "2", "--games-log", str(log), "--resume", "--out", str(tmp_path / "resumed.json")])
    run([*SMALL, "--workers", "1", "--out", str(tmp_path / "fresh.json")])
    resumed, fresh = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("resumed", "fresh"))
    assert (resumed["games_from_log"], resumed["games_played"]) == (1, 3)
    assert resumed["table"] == fresh["table"]
    assert [g["ball_trajectory_sha256"] for g in resumed["games"]] == [g["ball_trajectory_sha256"] for g in fresh["games"]]
    assert len(log.read_text().splitlines()) == 4
    again = run([*SMALL, "--workers", "1", "--games-log", str(log), "--resume"])
    assert again["games_played"] == 0 and again["table"] == fresh["table"]


def test_a_games_log_is_not_overwritten_or_misread(tmp_path):
    log = tmp_path / "games.jsonl"
    log.write_text('{"job": "x", "score": {"blue": 1, "red": 0}}\nnot a record\n{"job": "y", "score": {"blue": 0, "red": 0}}\n')
    for extra, words in ((["--games-log", str(log)], "--resume"), (["--games-log", str(log), "--resume"], "line 2"),
                         (["--resume"], "--games-log")):
        p = subprocess.run([sys.executable, "-m", "tools.cli", "sweep", *SMALL, *extra], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and words in p.stderr and "Traceback" not in p.stderr, (extra, p.stderr)
    assert log.read_text().count("\n") == 3


def test_the_code_version_follows_the_files_that_decide_a_game(tmp_path):
    from tools.sim.sweep import code_version

    (tmp_path / "agent").mkdir()
    (tmp_path / "config").mkdir()
    (tmp_path / "agent" / "logic.py").write_text("SPEED = 1\n")
    (tmp_path / "config" / "Module.toml").write_text("x = 1\n")
    first = code_version(str(tmp_path))
    (tmp_path / "agent" / "notes.md").write_text("not code\n")
    (tmp_path / "agent" / "__pycache__").mkdir()
    (tmp_path / "agent" / "__pycache__" / "logic.py").write_text("compiled\n")
    assert code_version(str(tmp_path)) == first  # documents and caches do not decide play
    (tmp_path / "config" / "Module.toml").write_text("x = 2\n")
    second = code_version(str(tmp_path))
    assert second != first
    (tmp_path / "config" / "Module.toml").rename(tmp_path / "config" / "Other.toml")
    assert code_version(str(tmp_path)) not in (first, second)  # a renamed file is another version


def test_a_resumed_sweep_plays_again_the_games_of_other_code(tmp_path):
    log = tmp_path / "games.jsonl"
    first = run([*SMALL, "--games", "1", "--workers", "1", "--games-log", str(log)])
    records = [json.loads(x) for x in log.read_text().splitlines()]
    assert [r["code"] for r in records] == [first["code"]] * 2
    records[1]["code"] = "0123456789abcdef"  # as if played before an edit of the team
    log.write_text("".join(json.dumps(r) + "\n" for r in records))
    other = tmp_path / "other.jsonl"
    other.write_text(log.read_text())
    argv = [sys.executable, "-m", "tools.cli", "sweep", *SMALL, "--games", "1", "--workers", "1", "--resume"]
    p = subprocess.run([*argv, "--games-log", str(log)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    again = json.loads(p.stdout)
    assert (again["games_from_log"], again["games_played"]) == (1, 1)
    assert "1 games of this sweep in the log were played by other code (1 by 0123456789abcdef" in p.stderr
    assert again["table"] == first["table"]  # the same code plays the same game again
    # the change is known not to alter play: count the game of the other version
    p = subprocess.run([*argv, "--any-code", "--games-log", str(other)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["games_played"] == 0 and "other code" not in p.stderr
