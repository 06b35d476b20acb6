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


def test_a_team_that_hears_itself_has_one_chaser_and_a_deaf_team_crowds_the_ball():
    # soccer against soccer; red's team messages never arrive (every red -> red link loses all)
    soccer = agent_config(default_config(), {"team_config": None, "params": []}, "soccer")
    radio = load_netem(os.path.join(ROOT, "bench", "results", "netem_red_team_silent.toml"), seed=3)
    s = play(GameSettings(seed=3, half_seconds=40.0, halves=1, ready_seconds=3.0, blue=soccer, red=soccer, radio=radio))
    blue, red = s["chasers"]["blue"], s["chasers"]["red"]
    for shares in (blue, red):
        assert sum(shares.values()) == pytest.approx(1.0, abs=1e-3)
    # the shared ball and the shared roles: one chaser nearly all the time
    assert blue["one"] > 0.9
    # each deaf field player decides alone: the ball near two of them draws both
    assert red["two_or_more"] > 0.3 and red["two_or_more"] > 5 * blue["two_or_more"]


def test_spl_roles_names_what_is_missing():
    def spl_roles(*args):
        return subprocess.run([sys.executable, "-m", "tools.cli", "roles", *args], capture_output=True, text=True, cwd=ROOT)

    r = spl_roles("/nonexistent/run")
    assert r.returncode != 0 and "no such folder" in r.stderr
    r = spl_roles(ROOT)  # a folder, but not a match folder
    assert r.returncode != 0 and "gamecontroller.mcap" in r.stderr
