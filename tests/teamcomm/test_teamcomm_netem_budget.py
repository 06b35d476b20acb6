"""Netem files and radio options; the send policies."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import pytest

from agent.memory.blocks import TeamMessageOut
from teamcomm import budget, netem
from teamcomm.radio import BURST_PRESETS, DropReason, GilbertElliott, Radio

README = Path(__file__).resolve().parents[2] / "teamcomm" / "README.md"


# ---- netem ---------------------------------------------------------------------------------------
def readme_examples() -> list[str]:
    return re.findall(r"```toml\n(.*?)```", README.read_text(), re.S)


def test_every_readme_example_parses():
    examples = readme_examples()
    assert len(examples) >= 4
    for text in examples:
        cfg = netem.parse_netem(text, seed=1, source="README")
        Radio(cfg).fates("blue/1", "blue/2", 1, 0, 0)


def test_netem_file_settings_rules_and_partitions(tmp_path):
    path = tmp_path / "wifi.toml"
    path.write_text(
        """
[default]
loss = 0.1
delay_ms = 20
burst = "mild"

[[link]]
from = "blue/1"
to = ["blue/3", "blue/4"]
start_s = 30
end_s = 45
loss = 0.8
burst = false

[[partition]]
start_s = 60
end_s = 90
groups = [["blue/1", "blue/2"], ["blue/3", "blue/4"]]
"""
    )
    cfg = netem.load_netem(path, seed=42)
    assert cfg.seed == 42
    assert cfg.default.loss == 0.1 and cfg.default.delay_ms == 20.0 and cfg.default.burst == BURST_PRESETS["mild"]
    inside = cfg.impairment("blue/1", "blue/3", 30_000)
    assert inside.loss == 0.8 and inside.burst is None and inside.delay_ms == 20.0
    assert cfg.impairment("blue/1", "blue/3", 45_000).loss == 0.1
    assert cfg.impairment("blue/1", "blue/2", 35_000).loss == 0.1
    assert cfg.partitioned("blue/2", "blue/4", 60_000) and not cfg.partitioned("blue/2", "blue/1", 60_000)
    assert not cfg.partitioned("blue/2", "blue/4", 90_000)
    fates = Radio(cfg).fates("blue/2", "blue/4", 1, 6000, 60_000)
    assert fates[0].drop == DropReason.PARTITION


@pytest.mark.parametrize(
    "text, words",
    [
        ("[default]\nlos = 0.1\n", "unknown setting"),
        ("[default]\nloss = 1.5\n", "probability"),
        ("[default]\nloss = 'high'\n", "expected a number"),
        ("[defaults]\nloss = 0.1\n", "unknown section"),
        ("[default]\nburst = 'hurricane'\n", "unknown burst preset"),
        ("[default.burst]\np_good_to_bad = 0.1\n", "missing p_bad_to_good"),
        ("[default.burst]\np_good_to_bad = 0.1\np_bad_to_good = 0.1\nloss_bad = 2\n", "probability"),
        ("[[link]]\nfrom = 'blue/1'\nstart_s = 50\nend_s = 40\nloss = 0.2\n", "end_s"),
        ("[[link]]\nfrom = 3\nloss = 0.2\n", "robot pattern"),
        ("[[partition]]\nstart_s = 1\nend_s = 2\n", "groups"),
        ("[[partition]]\nstart_s = 1\nend_s = 2\ngroups = [['blue/1']]\nwho = 1\n", "unknown key"),
        ("[default\nloss = 0.1\n", "not valid TOML"),
    ],
)
def test_netem_errors_name_the_problem(text, words):
    with pytest.raises(netem.NetemError, match=words):
        netem.parse_netem(text)


def test_missing_netem_file(tmp_path):
    with pytest.raises(netem.NetemError, match="--netem"):
        netem.load_netem(tmp_path / "nope.toml")


def test_cli_options_build_the_radio_and_override_the_file(tmp_path):
    parser = argparse.ArgumentParser()
    netem.add_radio_arguments(parser)
    args = parser.parse_args(["--loss", "0.3", "--burst", "--delay-ms", "80", "--jitter-ms", "40"])
    cfg = netem.radio_config_from_args(args, seed=9)
    assert (cfg.seed, cfg.default.loss, cfg.default.delay_ms, cfg.default.jitter_ms) == (9, 0.3, 80.0, 40.0)
    assert cfg.default.burst == BURST_PRESETS["burst"] and cfg.default.burst.average_loss == pytest.approx(0.5)
    assert netem.radio_config_from_args(parser.parse_args(["--burst", "mild"])).default.burst == BURST_PRESETS["mild"]
    assert netem.radio_config_from_args(parser.parse_args([])).is_perfect
    path = tmp_path / "n.toml"
    path.write_text("[default]\nloss = 0.2\nduplicate = 0.1\n[[partition]]\nstart_s = 0\nend_s = 5\ngroups = [['red/1']]\n")
    cfg = netem.radio_config_from_options(3, loss=0.05, netem=path)
    assert cfg.default.loss == 0.05 and cfg.default.duplicate == 0.1 and len(cfg.partitions) == 1
    with pytest.raises(netem.NetemError):
        netem.radio_config_from_options(loss=2.0)
    with pytest.raises(netem.NetemError):
        netem.radio_config_from_options(burst="nope")
    assert isinstance(netem.burst_model({"p_good_to_bad": 0.1, "p_bad_to_good": 0.3}), GilbertElliott)


# ---- send policies -------------------------------------------------------------------------------
def test_fixed_rate_sends_every_200_ms_without_drift():
    policy = budget.FixedRatePolicy(5.0)
    sent_ticks = []
    for tick in range(1000):
        out = TeamMessageOut()
        if policy.decide(out, tick, tick * 0.01).send:
            policy.sent(out, tick, tick * 0.01)
            sent_ticks.append(tick)
    assert sent_ticks == list(range(0, 1000, 20))
    assert budget.make_policy("rate", rate_hz=10).period_ms == 100
    with pytest.raises(ValueError):
        budget.make_policy("sometimes")


def test_spl_budget_rule():
    assert budget.spl_team_budget() == 1200
    assert budget.spl_team_budget(extra_minutes=5) == 1500
    p = budget.BudgetPolicy(extra_minutes=2, players=4)
    assert p.share == 330 and p.game_seconds == 1320.0


def simulate(policy: budget.BudgetPolicy, seconds: float, moving: bool, step: float = 0.02) -> list[tuple[float, str]]:
    """A robot walking figure eights at 250 mm/s with a rolling ball (or standing still)."""
    sent = []
    for i in range(int(seconds / step)):
        t = i * step
        out = TeamMessageOut(ball_age=0.1)
        if moving:
            out.x, out.y = 2000 * math.sin(t / 8), 1000 * math.sin(t / 4)
            out.theta = t / 5
            out.ball_x, out.ball_y = 1500 * math.cos(t / 3), 900 * math.sin(t / 2)
        decision = policy.decide(out, i, t)
        if decision.send:
            policy.sent(out, i, t)
            sent.append((t, decision.reason))
    return sent


def test_budget_lasts_the_game_when_the_robot_is_always_busy():
    policy = budget.BudgetPolicy(players=4)
    sent = simulate(policy, 1200.0 + 60.0, moving=True)
    assert len(sent) <= policy.share == 300
    assert policy.summary()["sent"] == len(sent)
    times = [t for t, _ in sent]
    assert times[-1] > 1190.0  # still talking at the end of the game
    assert max(b - a for a, b in zip(times, times[1:])) < 8.0
    # paced: never ahead of the pacing line
    for k, t in enumerate(times, start=1):
        assert k <= policy.allowance(t) + 1e-9 or k == 1
    reasons = {r for _, r in sent}
    assert {"pose", "first"} <= reasons and "hold_pacing" in policy.summary()["held"]


def test_budget_sends_heartbeats_when_nothing_changes_and_reacts_to_change():
    policy = budget.BudgetPolicy(players=4, heartbeat_s=4.0)
    sent = simulate(policy, 120.0, moving=False)
    gaps = [b - a for (a, _), (b, _) in zip(sent, sent[1:])]
    assert all(r in ("first", "heartbeat") for _, r in sent)
    assert gaps and all(4.0 <= g < 6.0 for g in gaps)
    # a fall is sent at once (the budget allows it after a quiet period)
    t = 121.0
    out = TeamMessageOut(ball_age=0.1, fallen=True)
    decision = policy.decide(out, 0, t)
    assert decision.send and decision.reason == "status"


def test_budget_is_never_exceeded_and_respects_the_game_controller_count():
    policy = budget.BudgetPolicy(team_budget=40, players=4, game_seconds=60.0, burst=2, reserve=2)
    sent = simulate(policy, 300.0, moving=True)
    assert len(sent) == policy.share == 10
    assert policy.decide(TeamMessageOut(x=5000), 0, 301.0).reason == "hold_exhausted"
    gc = budget.BudgetPolicy(players=4)
    gc.observe_team_budget(8, players=4)
    sent = simulate(gc, 1200.0, moving=True)
    assert len(sent) == 2
