"""Headless games: the match's module graphs and team messages, deterministic per seed."""

import gc
import json
import subprocess
import sys

import pytest

from agent.memory.blocks import BallModel, GameState, RobotPose, TeamMessagesIn
from teamcomm.radio import LinkImpairment, RadioConfig
from tools.sim.game import GameSettings, HeadlessGame, play

SHORT = dict(half_seconds=20.0, halves=1, ready_seconds=2.0)
MATCH_KEYS = {"match_id", "seed", "mode", "perception", "world_model", "motion", "team_policy", "score", "goals", "sim_seconds",
              "wall_seconds", "real_time_factor", "logs", "ball_trajectory_sha256", "agents", "game_over", "falls_by_cause", "fall_events"}


def test_same_seed_same_game_other_seed_other_game():
    a, b, c = play(GameSettings(seed=4, **SHORT)), play(GameSettings(seed=4, **SHORT)), play(GameSettings(seed=5, **SHORT))
    assert a["ball_trajectory_sha256"] == b["ball_trajectory_sha256"] and a["agents"] == b["agents"]
    assert a["ball_trajectory_sha256"] != c["ball_trajectory_sha256"]


def test_the_collector_setting_changes_nothing_and_is_restored():
    threshold, frozen = gc.get_threshold(), gc.get_freeze_count()
    a = play(GameSettings(seed=2, **SHORT))
    assert gc.get_threshold() == threshold and gc.get_freeze_count() == frozen
    game = HeadlessGame(GameSettings(seed=2, **SHORT))
    while not game.game_over:  # stepped by hand: the collector as it was
        game.step()
    assert game.ball_hash.hexdigest() == a["ball_trajectory_sha256"]


def test_the_summary_has_the_match_keys_and_the_game_statistics():
    s = play(GameSettings(seed=1, **SHORT))
    assert MATCH_KEYS <= set(s)
    assert s["game_over"] and s["sim_seconds"] == pytest.approx(1 + 2 + 3 + 20, abs=0.35)  # the game controller steps every 0.1 s
    assert s["playing_seconds"] == pytest.approx(20.0, abs=0.05)
    assert sum(s["possession"].values()) == pytest.approx(1.0, abs=1e-3)
    assert sum(s["ball_time_per_half"]["half_1"].values()) == pytest.approx(20.0, abs=0.05)
    for name, a in s["agents"].items():
        assert a["frames"] == pytest.approx(30 * s["sim_seconds"], abs=2)  # cognition at 30 Hz
        assert a["teamcomm"]["sent"] == pytest.approx(5 * s["sim_seconds"], abs=2)  # 5 Hz rate policy
        assert a["teamcomm"]["delivered"] == pytest.approx(3 * a["teamcomm"]["sent"], rel=0.05)


def test_falls_are_put_down_to_who_pressed():
    from tools.sim.game import default_config
    from tools.sim.params import agent_config

    # the baseline's defenders have fixed field sides and meet head-on (a known defect of `basic`)
    basic = agent_config(default_config(), {"team_config": None, "params": []}, "basic")
    s = play(GameSettings(seed=1, half_seconds=120.0, halves=1, ready_seconds=5.0, blue=basic, red=basic))
    assert s["falls"] == len(s["fall_events"]) == sum(s["falls_by_cause"].values()) > 0
    assert s["falls_by_cause"]["teammate"] > 0
    for e in s["fall_events"]:
        same_team = e["pressed_by"].split("-")[0] == e["robot"].split("-")[0]
        assert e["cause"] == ("none" if not e["pressed_by"] else "teammate" if same_team else "opponent")
    assert [e["time"] for e in s["fall_events"]] == sorted(e["time"] for e in s["fall_events"])


def test_memory_is_filled_as_in_a_match():
    game = HeadlessGame(GameSettings(seed=1, **SHORT))
    seen = {}

    def look(g):
        if g.officials.game.state == "playing" and "pose" not in seen:
            m = g.robot("blue-2").interface.memory
            seen["pose"], seen["ball"], seen["gs"], seen["team"] = m.get(RobotPose), m.get(BallModel), m.get(GameState), m.get(TeamMessagesIn)
            seen["truth"] = (g.world.robots["blue-2"].x, g.world.robots["blue-2"].y, g.world.ball[:])

    game.on_frame = look
    game.run()
    x, y, ball = seen["truth"]
    assert seen["pose"].valid and abs(seen["pose"].x - x) < 30.0 and abs(seen["pose"].y - y) < 30.0  # truth of this tick
    assert seen["gs"].state == "playing" and seen["gs"].received_tick > 0
    latest = {m.player for m in seen["team"].latest}
    assert latest == {1, 3, 4}  # every teammate, decoded from its team message


def test_the_radio_decides_what_arrives():
    lossy = RadioConfig(seed=1, default=LinkImpairment(loss=1.0))
    s = play(GameSettings(seed=1, radio=lossy, **SHORT))
    assert all(a["teamcomm"]["delivered"] == 0 and a["teamcomm"]["dropped"] > 0 for a in s["agents"].values())
    off = play(GameSettings(seed=1, team_policy="off", **SHORT))
    assert all(a["teamcomm"]["sent"] == 0 for a in off["agents"].values())


def test_oracle_percepts_and_the_simple_filter_play_too():
    s = play(GameSettings(seed=2, world_model="simple", half_seconds=8.0, halves=1, ready_seconds=2.0))
    assert s["world_model"] == "simple" and s["perception"] == "oracle" and s["game_over"]
    assert s["kicks"] > 0


def test_bad_input_gets_one_line_and_a_non_zero_exit():
    for argv in (["--agents", "green-1"], ["--param", "Nope.x=1"], ["--param", "LightMotion.nope=1"], ["--param", "purple:LightMotion.x=1"],
                 ["--blue-config", "/no/such/folder"], ["--scenario", "nope"], ["--loss", "2"]):
        p = subprocess.run([sys.executable, "-m", "tools.cli", "sim", "--half-seconds", "1", *argv], capture_output=True, text=True)
        assert p.returncode != 0, argv
        assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, (argv, p.stderr)


def test_spl_sim_json_prints_one_summary(tmp_path):
    p = subprocess.run([sys.executable, "-m", "tools.cli", "sim", "--seed", "3", "--half-seconds", "10", "--halves", "1",
                        "--ready-seconds", "2", "--json"], capture_output=True, text=True, check=True)
    s = json.loads(p.stdout)
    assert MATCH_KEYS <= set(s) and s["seed"] == 3


def test_a_trace_file_that_cannot_be_written_is_named_before_the_game(capsys, tmp_path):
    from tools.sim import cli

    assert cli.command(["--trace", str(tmp_path / "game.txt"), "--half-seconds", "1"]) != 0
    assert "trace file must end in .npz" in capsys.readouterr().err
    assert cli.command(["--trace", str(tmp_path / "missing" / "game.npz"), "--half-seconds", "1"]) != 0
    assert "no folder" in capsys.readouterr().err
