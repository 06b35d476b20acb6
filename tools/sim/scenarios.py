"""Named situations played headless: each is a demo (`spl sim --scenario NAME`) and a test
(`tests/sim/test_scenarios.py`) with the same verdict.

A scenario sets up a headless game (which robots, where, the ball, straight into playing or from
the initial state), runs it until its outcome is decided or its time is up, and judges the outcome
from the game: the referee's goals and last touch, the ball's path, the robots' falls.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass, field
from typing import Callable

from spl.cliutil import fail
from spl.field import SPL_2011
from agent.config import AgentConfig
from tools.sim.game import GameSettings, HeadlessGame, default_config


@dataclass
class Scenario:
    name: str
    description: str
    agents: list[str]
    seconds: float
    """Longest simulated time the outcome may take (from the start of playing)."""
    setup: Callable[[HeadlessGame], None]
    done: Callable[[HeadlessGame, dict], bool]
    """Checked every tick with the scenario's notes; True ends the game early."""
    verdict: Callable[[HeadlessGame, dict], tuple[bool, str]]
    from_initial: bool = False
    """Play initial, ready and set first (the kick-off), instead of starting in playing."""
    ready_seconds: float = 15.0
    behaviour: str = "basic"
    """The behaviour provider set of both teams (config/providers.toml)."""


@dataclass
class Outcome:
    scenario: str
    passed: bool
    detail: str
    sim_seconds: float
    wall_seconds: float
    summary: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"scenario": self.scenario, "passed": self.passed, "detail": self.detail,
                "sim_seconds": round(self.sim_seconds, 2), "wall_seconds": round(self.wall_seconds, 3)}


G = SPL_2011


def _playing(game: HeadlessGame) -> bool:
    return game.officials.game.state == "playing"


# ---- kick-off taken ------------------------------------------------------------------------------
def _kickoff_done(game: HeadlessGame, notes: dict) -> bool:
    if not _playing(game):
        return False
    notes.setdefault("playing_since", game.world.sim_time)
    if "first_touch" not in notes and game.world.touched:
        notes["first_touch"] = game.world.robots[game.world.touched[0]].key
    bx, by = game.world.ball
    return math.hypot(bx, by) > G.centre_circle_radius


def _kickoff_verdict(game: HeadlessGame, notes: dict) -> tuple[bool, str]:
    bx, by = game.world.ball
    d = math.hypot(bx, by)
    first = notes.get("first_touch", "nobody")
    since = notes.get("playing_since")
    took = game.world.sim_time - since if since is not None else float("nan")
    ok = d > G.centre_circle_radius and first.startswith("blue")
    return ok, f"ball {d:.0f} mm from the centre {took:.1f} s after the kick-off, first touched by {first}"


# ---- the keeper clears -----------------------------------------------------------------------------
def _keeper_setup(game: HeadlessGame) -> None:
    w = game.world
    w.place_robot("blue-1", -G.half_length + 250.0, 0.0, 0.0)
    game.start_playing()
    w.place_ball(-G.half_length + 400.0, 350.0)


def _in_blue_area(x: float, y: float) -> bool:
    return x < -G.half_length + G.penalty_area_depth and abs(y) < G.penalty_area_width / 2.0


def _keeper_done(game: HeadlessGame, notes: dict) -> bool:
    bx, by = game.world.ball
    if "blue-1" in game.world.touched:
        notes["keeper_touched"] = True
    return bool(game.officials.goals) or (notes.get("keeper_touched") and bx > -G.half_length + 1500.0)


def _keeper_verdict(game: HeadlessGame, notes: dict) -> tuple[bool, str]:
    bx, by = game.world.ball
    own_goal = bool(game.officials.goals)
    ok = not own_goal and notes.get("keeper_touched", False) and not _in_blue_area(bx, by) and bx > -G.half_length + 1500.0
    return ok, (f"ball at ({bx:.0f}, {by:.0f}) mm after {game.world.sim_time:.1f} s, keeper touched it: "
                f"{notes.get('keeper_touched', False)}, own goal: {own_goal}")


# ---- a lone striker scores -----------------------------------------------------------------------
def _striker_setup(game: HeadlessGame) -> None:
    w = game.world
    w.place_robot("blue-4", -400.0, -300.0, 0.0)
    game.start_playing()
    w.place_ball(0.0, 0.0)


def _striker_done(game: HeadlessGame, notes: dict) -> bool:
    return sum(game.score().values()) > 0  # the game controller counted it


def _striker_verdict(game: HeadlessGame, notes: dict) -> tuple[bool, str]:
    goals = game.officials.goals
    ok = bool(goals) and goals[0]["team"] == "blue" and goals[0]["player"] == 4
    return ok, (f"goal by {goals[0]['team']}-{goals[0]['player']} at {goals[0]['sim_time']:.1f} s" if goals
                else f"no goal in {game.world.sim_time:.1f} s; ball at ({game.world.ball[0]:.0f}, {game.world.ball[1]:.0f})")


# ---- two defenders do not push each other over ------------------------------------------------------
def _defenders_setup(game: HeadlessGame) -> None:
    w = game.world
    w.place_robot("blue-2", -1600.0, 700.0, 0.0)
    w.place_robot("blue-3", -1600.0, -700.0, 0.0)
    game.start_playing()
    # a ball rolling across the long axis between them, towards the own goal
    w.place_ball(-900.0, 600.0)
    w.ball_vel[:] = (-250.0, -600.0)


def _defenders_done(game: HeadlessGame, notes: dict) -> bool:
    return any(game.world.robots[k].falls for k in ("blue-2", "blue-3"))


def _defenders_verdict(game: HeadlessGame, notes: dict) -> tuple[bool, str]:
    falls = {k: game.world.robots[k].falls for k in ("blue-2", "blue-3")}
    touched = game.officials.referee.last_touch_team
    d = math.hypot(game.world.robots["blue-2"].x - game.world.robots["blue-3"].x, game.world.robots["blue-2"].y - game.world.robots["blue-3"].y)
    ok = not any(falls.values()) and touched == "blue"
    return ok, f"falls {falls} in {game.world.sim_time:.1f} s; last touch {touched or 'nobody'}; defenders {d:.0f} mm apart at the end"


# ---- two strikers of the soccer behaviour share the ball ------------------------------------------
def _two_strikers_setup(game: HeadlessGame) -> None:
    w = game.world
    # both about as near the ball, on either side of it
    w.place_robot("blue-3", -500.0, 450.0, 0.0)
    w.place_robot("blue-4", -500.0, -450.0, 0.0)
    game.start_playing()
    w.place_ball(0.0, 0.0)


def _two_strikers_done(game: HeadlessGame, notes: dict) -> bool:
    w = game.world
    a, b = w.robots["blue-3"], w.robots["blue-4"]
    d = math.hypot(a.x - b.x, a.y - b.y)
    notes["closest"] = min(notes.get("closest", 1e9), d)
    for k in w.touched:
        notes.setdefault("touched_by", set()).add(k)
    if w.contacts:
        notes["contacts"] = notes.get("contacts", 0) + sum(1 for pair in w.contacts if set(pair) == {"blue-3", "blue-4"})
    return sum(game.score().values()) > 0 or a.falls + b.falls > 0


def _two_strikers_verdict(game: HeadlessGame, notes: dict) -> tuple[bool, str]:
    goals = game.officials.goals
    falls = {k: game.world.robots[k].falls for k in ("blue-3", "blue-4")}
    ok = bool(goals) and goals[0]["team"] == "blue" and not any(falls.values()) and notes.get("contacts", 0) == 0
    return ok, (f"{'goal by ' + goals[0]['team'] + '-' + str(goals[0]['player']) if goals else 'no goal'} after {game.world.sim_time:.1f} s; "
                f"falls {falls}; teammate contacts {notes.get('contacts', 0)}; closest {notes.get('closest', 0):.0f} mm; "
                f"touched by {sorted(notes.get('touched_by', ()))}")


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("kickoff", "From the initial state: ready, set, and blue's kick-off moves the ball out of the centre circle "
             "(the soccer behaviour: red waits outside the circle until the ball is in play, as the rules say; the basic "
             "baseline's red striker walks in and stands in front of the ball).",
             [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)], 15.0, lambda game: None, _kickoff_done, _kickoff_verdict,
             from_initial=True, ready_seconds=3.0, behaviour="soccer"),
    Scenario("keeper-clears", "The ball lies in blue's penalty area; the keeper walks to it and kicks it out of the area.",
             ["blue-1"], 30.0, _keeper_setup, _keeper_done, _keeper_verdict),
    Scenario("lone-striker", "Blue's striker alone with the ball on the centre spot scores in the yellow goal.",
             ["blue-4"], 60.0, _striker_setup, _striker_done, _striker_verdict),
    Scenario("defenders-no-push", "A ball rolls across the field between blue's two defenders; neither pushes the other over.",
             ["blue-2", "blue-3"], 25.0, _defenders_setup, _defenders_done, _defenders_verdict),
    Scenario("soccer-lone-striker", "The soccer behaviour's striker alone with the ball on the centre spot scores in the yellow goal.",
             ["blue-4"], 45.0, _striker_setup, _striker_done, _striker_verdict, behaviour="soccer"),
    Scenario("soccer-two-strikers", "Two soccer strikers as near the ball on the centre spot: one takes it, the other keeps clear; they score without touching.",
             ["blue-3", "blue-4"], 45.0, _two_strikers_setup, _two_strikers_done, _two_strikers_verdict, behaviour="soccer"),
)}


def build(name: str, seed: int = 1) -> tuple[HeadlessGame, Scenario, dict]:
    sc = SCENARIOS[name]
    pre = 1.0 + sc.ready_seconds + 3.0 if sc.from_initial else 0.0
    base = default_config()
    config = AgentConfig(perception=base.perception, world_model=base.world_model, motion=base.motion, behaviour=sc.behaviour)
    game = HeadlessGame(GameSettings(seed=seed, half_seconds=sc.seconds, halves=1, ready_seconds=sc.ready_seconds, agents=sc.agents,
                                     max_sim_seconds=pre + sc.seconds, blue=config, red=config), match_id=f"scenario-{name}")
    sc.setup(game)
    notes: dict = {}
    game.on_tick = lambda g: sc.done(g, notes)
    return game, sc, notes


def play(name: str, seed: int = 1, on_frame=None) -> Outcome:
    game, sc, notes = build(name, seed)
    game.on_frame = on_frame
    summary = game.run()
    passed, detail = sc.verdict(game, notes)
    return Outcome(name, bool(passed), detail, game.world.sim_time, game.wall_seconds, summary)


def command(args: argparse.Namespace) -> int:
    """`spl sim --scenario NAME` (with the sim's --seed, --json, --video/--frames)."""
    if args.scenario == "list":
        for sc in SCENARIOS.values():
            print(f"{sc.name:18s} {sc.description}")
        return 0
    if args.scenario not in SCENARIOS:
        return fail("spl sim", f"unknown scenario {args.scenario!r} (choose from {', '.join(SCENARIOS)}, or list)")
    drawer = None
    if args.video or args.frames:
        from tools.sim.pictures import FrameDrawer, PictureError

        try:
            drawer = FrameDrawer(video=args.video, frames_dir=args.frames, t_from=args.t_from,
                                 t_to=args.t_to if args.t_to is not None else 1e9, every=args.every)
        except PictureError as exc:
            return fail("spl sim", str(exc))
    try:
        out = play(args.scenario, args.seed, on_frame=drawer)
    finally:
        if drawer is not None:
            drawer.close()
    if args.json:
        print(json.dumps(out.as_dict()))
    else:
        print(f"scenario {out.scenario}: {'passed' if out.passed else 'FAILED'} - {out.detail} "
              f"({out.sim_seconds:.1f} s simulated in {out.wall_seconds:.2f} s)")
        if drawer is not None:
            print(f"  drew {drawer.report()['frames']} frames -> {drawer.report()['output']}")
    return 0 if out.passed else 1
