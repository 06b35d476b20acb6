"""Fidelity: do headless games and PyBullet oracle matches play the same game, statistically?

    python -m tools.sim.fidelity --games 20 --half-seconds 120 [--behaviour soccer] --matches runs/fid1 runs/fid2 ...

Headless games (`spl sim`, ground-truth world model by default, or `--world-model simple` for the
same modules as the oracle matches) with seeds 1..N, and the match folders of
`spl match --perception oracle --world-model simple --half-seconds 120 --halves 1 --seed K` runs, are
reduced to the same per-game figures: goals per 10 minutes of playing time, the share of playing time
the ball spent in each team's half and within 0.5 m of the centre line, falls and penalties per 10 minutes. Each figure
is given as its value over all the games with a 95 % interval, so the two sources can be compared
figure by figure:

- a share (of playing time): the mean over the games, Student's t interval (games are independent;
  a handful of matches needs t, not the normal 1.96), kept within [0, 1];
- a rate (goals, falls, penalties per 10 minutes): the events of all games over their playing time,
  with the wider of the exact Poisson interval of that count (never below 0; a figure with no event
  still has an upper bound) and Student's t interval of the per-game rates, kept at 0 or above
  (events that come in bunches, such as falls in a pushing fight, vary from game to game more than
  Poisson says).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

import math

from scipy import stats

from agent.parameters import provider_groups
from tools.sim.sweep import mean_interval

FIGURES = ("goals_per_10min", "ball_in_blue_half", "falls_per_10min", "penalties_per_10min", "ball_within_500mm_of_centre_line")
RATES = {"goals_per_10min": "goals", "falls_per_10min": "falls", "penalties_per_10min": "penalties"}
"""The rates, each with the count it is made of (a row's field)."""
LEVEL = 0.95


def share_interval(values: list[float], level: float = LEVEL) -> tuple[float, float, float]:
    """Mean of per-game shares and its Student's t interval, within [0, 1]."""
    m, lo, hi = mean_interval(values, _t(len(values), level))
    return (m, max(0.0, lo), min(1.0, hi)) if len(values) >= 2 else (m, lo, hi)


def _t(n: int, level: float) -> float:
    """Student's t critical value of a mean of `n` values (nan below 2)."""
    return float(stats.t.ppf(0.5 + level / 2, n - 1)) if n >= 2 else math.nan


def rate_interval(counts: list[int], seconds: list[float], per: float = 600.0, level: float = LEVEL) -> tuple[float, float, float]:
    """Events per `per` seconds over all games (`counts[i]` events in `seconds[i]`), with the wider of
    the exact (Garwood) Poisson interval of the total and Student's t interval of the per-game rates."""
    total, time = sum(counts), sum(seconds)
    if time <= 0.0:
        return (math.nan, math.nan, math.nan)
    k = per / time
    alpha = 1.0 - level
    lo = 0.0 if total == 0 else stats.chi2.ppf(alpha / 2, 2 * total) / 2
    hi = stats.chi2.ppf(1.0 - alpha / 2, 2 * total + 2) / 2
    rate, lo, hi = total * k, lo * k, hi * k
    rates = [c / s * per for c, s in zip(counts, seconds) if s > 0.0]
    if len(rates) >= 2:
        _, t_lo, t_hi = mean_interval(rates, _t(len(rates), level))
        half = 0.5 * (t_hi - t_lo)  # around the pooled rate, not the mean of the per-game rates
        lo, hi = min(lo, max(0.0, rate - half)), max(hi, rate + half)
    return (rate, lo, hi)


def headless_figures(summary: dict, centre_share: float) -> dict:
    playing = summary["playing_seconds"]
    halves = summary["ball_time_per_half"]
    blue = sum(d["blue_half"] for d in halves.values())
    total = sum(d["blue_half"] + d["red_half"] for d in halves.values())
    goals = summary["score"]["blue"] + summary["score"]["red"]
    return {"goals_per_10min": goals / playing * 600.0, "ball_in_blue_half": blue / total if total else 0.5,
            "falls_per_10min": summary["falls"] / playing * 600.0, "penalties_per_10min": summary["penalties"] / playing * 600.0,
            "ball_within_500mm_of_centre_line": centre_share, "goals": goals, "falls": summary["falls"],
            "penalties": summary["penalties"], "playing_seconds": playing}


def match_figures(run_dir: str) -> dict:
    """The same figures from a match folder: `field.mcap` (truth at 30 Hz, game states) and the summaries."""
    from logs.reader import read_records
    from spl.protocol import TruthFrame  # the record types of the field log
    from spl.rules import attack_sign

    field_log = os.path.join(run_dir, "field.mcap")
    states = read_records(field_log, "game_state")
    truths = [(t, tf) for t, tf in read_records(field_log, "truth") if isinstance(tf, TruthFrame)]
    with open(os.path.join(run_dir, "field.summary.json")) as fh:
        fs = json.load(fh)
    with open(os.path.join(run_dir, "gamecontroller.summary.json")) as fh:
        gcs = json.load(fh)
    k = 0
    game = None
    playing = blue_time = centre = 0.0
    prev_t = None
    for t, tf in truths:
        while k < len(states) and states[k][0] <= t:
            game = states[k][1]
            k += 1
        if game is not None and game.state == "playing" and prev_t is not None:
            dt = t - prev_t
            bx = tf.truth.ball_x
            playing += dt
            into_red = bx * attack_sign(game, "blue")
            if into_red < 0:
                blue_time += dt
            elif into_red == 0:  # on the centre line (the kick-off spot): half to each, as headless games count it
                blue_time += 0.5 * dt
            if abs(bx) < 500.0:
                centre += dt
        prev_t = t
    falls = sum(int(v) for v in fs.get("falls", {}).values())
    penalties = 0  # transitions into a penalty code in the logged game states
    before: dict = {}
    for _, gs in states:
        for ti in gs.teams:
            for i, code in enumerate(ti.penalties):
                key = (ti.team, i)
                if code and code != before.get(key, 0):
                    penalties += 1
                before[key] = code
    score = gcs.get("score", {"blue": 0, "red": 0})
    goals = int(score.get("blue", 0)) + int(score.get("red", 0))
    return {"goals_per_10min": goals / playing * 600.0 if playing else 0.0, "ball_in_blue_half": blue_time / playing if playing else 0.5,
            "falls_per_10min": falls / playing * 600.0 if playing else 0.0, "penalties_per_10min": penalties / playing * 600.0 if playing else 0.0,
            "ball_within_500mm_of_centre_line": centre / playing if playing else 0.0, "playing_seconds": playing,
            "goals": goals, "falls": falls, "penalties": penalties}


def play_headless(seeds: list[int], half_seconds: float, world_model: str, behaviour: str | None = None) -> list[dict]:
    """Headless games of `behaviour` against itself (None: the default behaviour)."""
    from tools.sim.game import GameSettings, HeadlessGame, default_config

    teams = {}
    if behaviour is not None:
        config = dataclasses.replace(default_config(world_model), behaviour=behaviour)
        teams = {"blue": config, "red": config}
    out = []
    for seed in seeds:
        game = HeadlessGame(GameSettings(seed=seed, half_seconds=half_seconds, halves=1, world_model=world_model, **teams))
        centre = [0.0]

        def watch(g, centre=centre):
            if g.officials.game.state == "playing" and g.world.ball_frozen_at is None and abs(g.world.ball[0]) < 500.0:
                centre[0] += 0.01
            return False

        game.on_tick = watch
        s = game.run()
        # the game's own playing time, not the summary's rounded one: the share stays within [0, 1]
        out.append(headless_figures(s, centre[0] / game.playing_seconds if game.playing_seconds else 0.0))
    return out


def aggregate(rows: list[dict]) -> dict:
    out = {"games": len(rows)}
    for f in FIGURES:
        if f in RATES:
            m, lo, hi = rate_interval([r[RATES[f]] for r in rows], [r["playing_seconds"] for r in rows])
        else:
            m, lo, hi = share_interval([r[f] for r in rows])
        out[f] = {"mean": round(m, 3), "ci95": [round(lo, 3), round(hi, 3)]}
    return out


def command(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.sim.fidelity", description=__doc__.splitlines()[0])
    ap.add_argument("--games", type=int, default=20)
    ap.add_argument("--half-seconds", type=float, default=120.0)
    ap.add_argument("--world-model", default="simple")
    ap.add_argument("--behaviour", choices=sorted(provider_groups()["behaviour"].sets), default=None,
                    help="behaviour of both teams in the headless games (the matches' `spl match --behaviour`; default: the default set)")
    ap.add_argument("--matches", nargs="*", default=[], help="match folders (runs/<match-id>)")
    args = ap.parse_args(argv)
    result = {"headless": aggregate(play_headless(list(range(1, args.games + 1)), args.half_seconds, args.world_model, args.behaviour)),
              "world_model": args.world_model, "behaviour": args.behaviour or provider_groups()["behaviour"].default}
    if args.matches:
        rows = [match_figures(d) for d in args.matches]
        result["pybullet_oracle_matches"] = aggregate(rows)
        result["per_match"] = rows
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(command(sys.argv[1:]))
