"""Headless games (`spl sim`): real-time factor of a 4-vs-4 game in one process, and where the time goes.

    spl bench sim [--half-seconds S] [--halves N] [--seed N] [--games ground_truth,simple,ground_truth:soccer]

Each game (a world model, optionally `:behaviour`; default the three the issue sets targets for:
ground truth and oracle + simple filter with the basic behaviour, ground truth with the soccer
behaviour) is played in a fresh process (one core), default two halves of 120 s with ready and
set; the result gives its wall and CPU real-time factors. A second run of the same game (same
seed: the same game) with `--timing` splits its CPU time into each module's updates (summed over
the eight robots), the team messages, the light world and the rest. Results are keyed by world
model, `:soccer` appended for the soccer behaviour (`--world-models A,B` is `--games A,B`).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys


def _sim(argv: list[str]) -> dict:
    p = subprocess.run([sys.executable, "-m", "tools.cli", "sim", "--json", *argv], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"spl sim failed: {p.stderr.strip()}")
    return json.loads(p.stdout)


def run(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="spl bench sim")
    ap.add_argument("--half-seconds", default="120")
    ap.add_argument("--halves", default="2")
    ap.add_argument("--seed", default="1")
    ap.add_argument("--games", default="ground_truth,simple,ground_truth:soccer", help="world model[:behaviour], comma-separated")
    ap.add_argument("--world-models", default=None, help="the same as --games")
    ap.add_argument("--no-breakdown", action="store_true")
    args = ap.parse_args(argv)
    out: dict = {"half_seconds": float(args.half_seconds), "halves": int(args.halves), "seed": int(args.seed)}
    for game in [g.strip() for g in (args.world_models or args.games).split(",") if g.strip()]:
        wm, _, behaviour = game.partition(":")
        behaviour = behaviour or "basic"
        common = ["--seed", args.seed, "--half-seconds", args.half_seconds, "--halves", args.halves, "--world-model", wm,
                  "--behaviour", behaviour]
        s = _sim(common)
        res = {k: s[k] for k in ("sim_seconds", "wall_seconds", "real_time_factor", "cpu_seconds", "cpu_real_time_factor", "score",
                                 "ball_trajectory_sha256")}
        if not args.no_breakdown:
            t = _sim([*common, "--timing"])
            res["same_game_when_timed"] = t["ball_trajectory_sha256"] == s["ball_trajectory_sha256"]
            res["timing"] = t["timing"]
        out[wm if behaviour == "basic" else f"{wm}:{behaviour}"] = res
    return out
