"""The role figure (issue 10): per team, the share of playing time with no chaser, one, two or more."""

import os
import subprocess
import sys

import pytest

from teamcomm.netem import load_netem
from tools.roles import ChaserCount, chasers
from tools.sim.game import GameSettings, default_config, play
from tools.sim.params import agent_config

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_chasers_are_counted_per_role_and_shares_add_up():
    assert chasers(["keeper", "chaser", "supporter", "defender"]) == 1
    assert chasers(["chaser", "chaser", "striker", ""]) == 3  # the baseline's striker goes to the ball too
    c = ChaserCount()
    c.add("blue", 1, 3.0)
    c.add("blue", 0, 1.0)
    c.add("blue", 4, 1.0)
    assert c.shares()["blue"] == {"none": 0.2, "one": 0.6, "two_or_more": 0.2}
    assert c.shares()["red"] == {"none": 0.0, "one": 0.0, "two_or_more": 0.0}  # nothing counted


def test_a_team_that_hears_itself_has_one_chaser_and_a_deaf_team_leaves_the_ball_to_a_teammate_it_sees():
    # soccer against soccer; red's team messages never arrive (every red -> red link loses all)
    def games(*params):
        soccer = agent_config(default_config(), {"team_config": None, "params": list(params)}, "soccer")
        out = []
        for seed in (1, 2, 3):
            radio = load_netem(os.path.join(ROOT, "bench", "results", "netem_red_team_silent.toml"), seed=seed)
            out.append(play(GameSettings(seed=seed, half_seconds=60.0, halves=1, ready_seconds=3.0, blue=soccer, red=soccer,
                                         radio=radio))["chasers"])
        return out

    seeing, blind = games(), games("SoccerBehaviour.seen_teammate_margin=0")
    for game in seeing + blind:
        for shares in game.values():
            assert sum(shares.values()) == pytest.approx(1.0, abs=1e-3)
        # the shared ball and the shared roles: one chaser nearly all the time
        assert game["blue"]["one"] > 0.9

    def red(games, key):
        return sum(g["red"][key] for g in games) / len(games)

    # deaf field players deciding alone: the ball near two of them draws both, unless the farther
    # one leaves it to the teammate it sees nearer (and somebody still chases)
    assert red(blind, "two_or_more") > 0.3
    assert red(seeing, "two_or_more") < 0.6 * red(blind, "two_or_more")
    assert red(seeing, "none") <= red(blind, "none") + 0.02


def test_spl_roles_names_what_is_missing():
    def spl_roles(*args):
        return subprocess.run([sys.executable, "-m", "tools.cli", "roles", *args], capture_output=True, text=True, cwd=ROOT)

    r = spl_roles("/nonexistent/run")
    assert r.returncode != 0 and "no such folder" in r.stderr
    r = spl_roles(ROOT)  # a folder, but not a match folder
    assert r.returncode != 0 and "gamecontroller.mcap" in r.stderr
