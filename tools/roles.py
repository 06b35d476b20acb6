"""How well a team shared its roles: the share of playing time it had no chaser, exactly one, or two
or more (issue 10's role figure).

Each robot chooses its own role every cognition frame from what it knows (its world model and its
teammates' messages); nothing forces the choices to agree. Exactly one chaser is the aim: two
chase the same ball and meet there, none leaves the ball to the opponents. A robot counts as a
chaser when the role in its `BehaviourTrace` is `chaser` (the soccer behaviour) or `striker` (the
baseline, whose player 4 always goes to the ball); penalized and removed robots count for nothing.

`ChaserCount` gathers the figure in headless games (their summary's `chasers`); `spl roles RUN_DIR`
computes it from a match folder's agent logs, sampled at the cognition rate while the game
controller's log says playing.
"""

from __future__ import annotations

import math
import os
from typing import Iterable

from agent.behaviour.roles import CHASER
from agent.memory import blocks as _agent_blocks  # noqa: F401 - the agent's blocks resolve by schema name
from logs.reader import Held, LogError, read_records
from tools.accuracy import agent_logs, playing_intervals, run_folder_command

CHASING_ROLES = frozenset((CHASER, "striker"))
"""Roles that go to the ball: the soccer behaviour's chaser, the baseline's striker."""
COUNTS = ("none", "one", "two_or_more")
TEAMS = ("blue", "red")
SAMPLE_SECONDS = 1.0 / 30.0
"""s: the cognition period; match logs are sampled this often."""


def chasers(roles: Iterable[str]) -> int:
    """How many of `roles` go to the ball."""
    return sum(1 for r in roles if r in CHASING_ROLES)


class ChaserCount:
    """Seconds of playing time per team with 0, 1 and 2 or more chasers."""

    def __init__(self) -> None:
        self.seconds = {team: [0.0, 0.0, 0.0] for team in TEAMS}

    def add(self, team: str, n_chasers: int, dt: float) -> None:
        self.seconds[team][min(n_chasers, 2)] += dt

    def shares(self) -> dict[str, dict[str, float]]:
        """Per team: the share of the counted time with none, one, two or more chasers (zeros when
        nothing was counted)."""
        out = {}
        for team, secs in self.seconds.items():
            total = sum(secs)
            out[team] = {k: round(v / total, 4) if total > 0 else 0.0 for k, v in zip(COUNTS, secs)}
        return out


def match_chaser_shares(run_dir: str) -> dict:
    """The role figure of a recorded match: per team the shares of playing time with none, one,
    two or more chasers, the seconds counted, and the agents whose logs it rests on."""
    playing = playing_intervals(run_dir)
    if playing is None:
        raise LogError(f"{run_dir}: no gamecontroller.mcap (the playing time is unknown)")
    agents = agent_logs(run_dir)
    teams = [team for team in TEAMS if any(a.startswith(team + "-") for a in agents)]
    traces = {a: Held(read_records(os.path.join(run_dir, f"{a}.mcap"), "BehaviourTrace")) for a in agents}
    ends = [h.last_time for h in traces.values()]
    end = min(max(ends), max((b for _, b in playing), default=0.0))
    count = ChaserCount()
    for a, b in playing:
        for i in range(max(0, math.ceil((min(b, end) - a) / SAMPLE_SECONDS))):
            t = a + i * SAMPLE_SECONDS
            for team in teams:
                roles = [tr.role for name, h in traces.items() if name.startswith(team + "-")
                         and t <= h.last_time and (tr := h.at(t)) is not None]
                count.add(team, chasers(roles), SAMPLE_SECONDS)
    shares = count.shares()
    return {"run_dir": run_dir, "agents": agents, "playing_seconds": {team: round(sum(count.seconds[team]), 2) for team in teams},
            "chasers": {team: shares[team] for team in teams}}


def _show(out: dict) -> None:
    for team, s in out["chasers"].items():
        print(f"{team:4s} chasers over {out['playing_seconds'][team]:.0f} s of play: none {100 * s['none']:.1f} %  "
              f"one {100 * s['one']:.1f} %  two or more {100 * s['two_or_more']:.1f} %")


def command(argv: list[str]) -> int:
    return run_folder_command("spl roles", "Per team, the share of playing time with no chaser, one, two or more (from a match folder's agent logs).",
                              match_chaser_shares, _show, argv)
