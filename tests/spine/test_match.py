"""Whole matches across real processes (field server, game controller, agents over Zenoh)."""

import json
import os

import pytest
from mcap.reader import make_reader

from logs.reader import read_records

pytestmark = pytest.mark.match

FAST = dict(perception="oracle", world_model="simple")
"""The spine's matches are fast games: oracle percepts and the simple filter."""
SHORT = dict(half_seconds=20, ready_seconds=5)


def match(spl_match, seed, repeat=0, **options):
    """The summary of a match (the plugin runs each set of options once per session; `repeat`
    names another independent run of the same options)."""
    stack = {} if "perception" in options else FAST
    return spl_match(seed=seed, repeat=repeat, **stack, **options).summary


@pytest.fixture
def matches(spl_match):
    a = match(spl_match, 11, **SHORT)
    b = match(spl_match, 11, repeat=1, **SHORT)
    c = match(spl_match, 12, **SHORT)
    return a, b, c


def deterministic_part(s):
    return {k: v for k, v in s.items() if k not in ("match_id", "wall_seconds", "real_time_factor", "cpu", "logs")}


def test_all_ten_processes_ran_and_logged_the_whole_match(matches):
    s = matches[0]
    assert set(s["logs"]) == {f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)} | {"field", "gamecontroller"}
    assert s["game_over"]
    # two halves of 20 s plus initial/ready/set phases and the half-time break
    assert s["sim_seconds"] > 2 * (20 + 5 + 3)
    ticks = round(s["sim_seconds"] / 0.01)
    # every fall is counted once by what pressed on the robot, and named by robot
    assert sum(s["falls_by_cause"].values()) == sum(a["falls"] for a in s["agents"].values()) == len(s["fall_events"])
    assert all(e["robot"] in s["agents"] and e["cause"] in s["falls_by_cause"] for e in s["fall_events"])
    for name, agent in s["agents"].items():
        assert not agent["crashed"], name
        assert agent["frames"] == ticks, name
        path = s["logs"][name]
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()  # finished files have a summary
            assert summary is not None and summary.statistics.message_count > 0
            team, player = name.split("-")
            times = [m.log_time for _, _, m in reader.iter_messages(topics=[f"/{team}/{player}/FrameInfo"])]
        assert times == sorted(times)
        assert len(times) == ticks
        assert times[0] == 0 and abs(times[-1] / 1e9 - (ticks - 1) * 0.01) < 1e-6  # simulated, not wall, time
    frames = read_records(s["logs"]["blue-1"], "FrameInfo")
    assert [f.tick for _, f in frames[:5]] == [0, 1, 2, 3, 4]
    assert all(abs(t - f.sim_time) < 1e-9 for t, f in frames[::97])


def test_score_equals_the_goals_the_referee_logged(matches):
    for s in matches:
        goals = [r for _, r in read_records(s["logs"]["field"], "referee") if r.kind == "goal"]
        assert len(goals) == s["score"]["blue"] + s["score"]["red"] == len(s["goals"])
        states = read_records(s["logs"]["gamecontroller"], "game_state")
        final = states[-1][1]
        assert {t.team: t.score for t in final.teams} == s["score"]
        assert final.state == "finished"


def test_same_seed_same_match_other_seed_other_match(matches):
    a, b, c = matches
    assert deterministic_part(a) == deterministic_part(b)
    assert a["ball_trajectory_sha256"] == b["ball_trajectory_sha256"]
    assert a["ball_trajectory_sha256"] != c["ball_trajectory_sha256"]


def test_agent_logs_hold_the_pipeline_blocks(matches):
    s = matches[0]
    for block in ("SensorReadings", "BallPercept", "RobotPose", "BallModel", "MotionRequest", "MotionCommand", "BehaviourTrace", "GameState"):
        assert read_records(s["logs"]["red-4"], block), block
    # ground truth stays in the field server's log
    with open(s["logs"]["red-4"], "rb") as fh:
        topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    assert topics and all(t.startswith("/red/4/") for t in topics)  # topics are per robot: ten logs open together
    assert not any(t.endswith(("/GroundTruth", "/truth")) for t in topics)


def test_the_role_figure_is_read_from_the_agents_logs(matches):
    from tools.roles import match_chaser_shares

    s = matches[0]
    r = match_chaser_shares(os.path.dirname(s["logs"]["field"]))
    assert r["agents"] == [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]
    for team in ("blue", "red"):
        # two halves of 20 s, less the stoppages after goals, sampled at the cognition rate
        assert 25.0 < r["playing_seconds"][team] <= 40.1
        shares = r["chasers"][team]
        assert sum(shares.values()) == pytest.approx(1.0, abs=1e-3)
        # the baseline's only robot going to the ball is its striker (player 4; none while it is
        # penalized): never two in a team, so a role of the other team is never counted in this one
        assert shares["two_or_more"] == 0.0 and shares["one"] > 0.5


def test_a_lone_striker_scores_and_the_summary_records_it(spl_match):
    s = match(spl_match, 5, agents="blue-4", halves=1, half_seconds=45, ready_seconds=5)
    assert s["score"]["blue"] >= 1 and s["score"]["red"] == 0
    assert all(g["team"] == "blue" and g["player"] == 4 for g in s["goals"])
    goals = [r for _, r in read_records(s["logs"]["field"], "referee") if r.kind == "goal"]
    assert len(goals) == s["score"]["blue"]
    assert all(r.goal_colour == "yellow" for r in goals)  # blue attacks the yellow goal in the first half


def test_spl_kicks_finds_the_kicks_that_scored(spl_match):
    from tools.kicks import match_kicks

    s = match(spl_match, 5, agents="blue-4", halves=1, half_seconds=45, ready_seconds=5)  # the lone striker's match
    out = match_kicks(os.path.dirname(s["logs"]["field"]))
    kicks = out["kicks"]
    assert s["goals"] and kicks and all(k["agent"] == "blue-4" and k["nearest_opponent"] is None for k in kicks)  # nobody else plays
    for goal in s["goals"]:
        # a kick a few seconds before each goal sent the ball on its way
        before = [k for k in kicks if goal["sim_time"] - 8.0 <= k["time"] < goal["sim_time"]]
        assert any(k["moved"] and k["travel"] >= 500 for k in before), (goal, kicks)
    summary = out["summary"]
    assert summary["all"]["kicks"] == len(kicks) == summary["full"]["kicks"] + summary["fast"]["kicks"]
    assert summary["all"]["moved"] == pytest.approx(sum(k["moved"] for k in kicks) / len(kicks), abs=1e-3)


def test_spl_kicks_names_what_is_missing(tmp_path):
    import subprocess
    import sys

    def spl_kicks(*args):
        return subprocess.run([sys.executable, "-m", "tools.cli", "kicks", *args], capture_output=True, text=True)

    r = spl_kicks(str(tmp_path / "nonexistent"))
    assert r.returncode != 0 and "no such folder" in r.stderr
    r = spl_kicks(str(tmp_path))  # a folder, but not a match folder
    assert r.returncode != 0 and "gamecontroller.mcap" in r.stderr


def test_a_crashed_agent_does_not_stop_the_match(spl_match):
    s = match(spl_match, 2, agents="blue-4,red-1,red-3", halves=1, half_seconds=10, ready_seconds=3, crash_agent=["red-3@600"])
    assert s["game_over"]
    assert s["agents"]["red-3"]["crashed"] and not s["agents"]["blue-4"]["crashed"]
    # ticks 0..600 were processed; the command of the last one may die with the process
    assert s["agents"]["red-3"]["frames"] in (600, 601)
    # its log up to the crash stays readable
    assert len(read_records(s["logs"]["red-3"], "FrameInfo")) == 601
    # the referee removed it: the game controller penalized it for pickup
    final = read_records(s["logs"]["gamecontroller"], "game_state")[-1][1]
    assert final.team_info("red").penalties[2] == 8


def test_replaying_a_log_through_the_logic_reproduces_the_commands(matches):
    from agent.interfaces.replay import replay

    s = matches[0]
    report = replay(s["logs"]["blue-4"])
    ticks = round(s["sim_seconds"] / 0.01)
    assert report.ticks == ticks
    assert report.compared == ticks and report.identical == ticks, report.first_difference


def test_replay_with_another_world_model_shows_the_difference(matches, tmp_path):
    from logs.reader import summarize
    from agent.interfaces.replay import replay

    out = tmp_path / "replayed.mcap"
    report = replay(matches[0]["logs"]["red-4"], overrides={"world_model": "ukf"}, out=str(out))
    assert "MultiModelLocalization" in report.modules
    assert report.identical < report.compared  # other beliefs, other commands
    info = summarize(str(out))
    assert info["finished"] and "/red/4/LocalizationModels" in info["channels"]


def test_replay_refuses_what_is_not_an_agent_log(matches, tmp_path):
    import subprocess
    import sys

    bad = tmp_path / "junk.mcap"
    bad.write_bytes(b"not an mcap file at all")
    for path in (matches[0]["logs"]["field"], str(bad), str(tmp_path / "missing.mcap")):
        r = subprocess.run([sys.executable, "-m", "tools.cli", "replay", path], capture_output=True, text=True)
        assert r.returncode == 1 and "spl replay: error:" in r.stderr and "Traceback" not in r.stderr


def test_a_crashed_agent_can_be_restarted_and_rejoins(spl_match):
    s = match(spl_match, 2, agents="blue-4,red-1,red-3", halves=1, half_seconds=10, ready_seconds=3, crash_agent=["red-3@600"],
              restart_crashed=True)
    assert s["game_over"]
    red3 = s["agents"]["red-3"]
    assert red3["restarts"] == 1
    ticks = round(s["sim_seconds"] / 0.01)
    assert 601 + 100 < red3["frames"] < ticks  # it answered again after the restart
    restarted = read_records(s["logs"]["red-3-restart1"], "FrameInfo")
    assert restarted and restarted[0][1].tick > 600
    # the referee put it back on the field: its truth is active again at the end
    last = read_records(s["logs"]["field"], "truth")[-1][1].truth
    assert next(r for r in last.robots if r.team == "red" and r.player == 3).active
    final = read_records(s["logs"]["gamecontroller"], "game_state")[-1][1]
    assert final.team_info("red").penalties[2] == 0


def test_the_full_stack_is_deterministic_too(spl_match):
    args = dict(agents="blue-4,red-4", perception="vision", world_model="ukf", halves=1, half_seconds=6, ready_seconds=3)
    a = match(spl_match, 8, **args)
    b = match(spl_match, 8, repeat=1, **args)
    assert deterministic_part(a) == deterministic_part(b)
    pa = [(t, p.seen, p.rel_x, p.rel_y) for t, p in read_records(a["logs"]["red-4"], "BallPercept")]
    pb = [(t, p.seen, p.rel_x, p.rel_y) for t, p in read_records(b["logs"]["red-4"], "BallPercept")]
    assert pa == pb and any(seen for _, seen, _, _ in pa)


def test_ticks_sent_again_change_nothing(spl_match, tmp_path):
    # every tick an agent has not answered within 0.5 ms goes again (truth and sensor frame): the
    # agents answer a repeated tick with the same command, and the game is the same
    plain = match(spl_match, 5, agents="blue-4,red-2", halves=1, half_seconds=8, ready_seconds=3)
    resent = match(spl_match, 5, agents="blue-4,red-2", halves=1, half_seconds=8, ready_seconds=3, resend_seconds=0.0005)
    assert resent["game_over"] and plain["game_over"]
    assert resent["ball_trajectory_sha256"] == plain["ball_trajectory_sha256"]
    assert deterministic_part(resent) == deterministic_part(plain)
    field = json.load(open(os.path.join(os.path.dirname(resent["logs"]["field"]), "field.summary.json")))
    assert field["frames_resent"] > 0
