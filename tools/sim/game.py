"""A headless 4-vs-4 game in one process: the report's behaviour simulation (§7.2).

Every robot's module graph is built by `AgentRuntime` from an `AgentConfig`, as in a match; its
memory is filled by the headless interface (`agent.interfaces.headless`); team messages go through
the real codec and the seeded radio (`teamcomm.local`); the light world (`field_server.light_world`)
moves robots and ball; the game controller's state machine (`gamecontroller.state_machine`) and the
automatic referee with its placements (`field_server.officiating.Officials`) run the game. Per 10 ms
tick, in the field server's order: every 10 ticks the clock goes to the game controller and its
reply is carried out; each robot's interface runs (modules on camera ticks); the commands are applied;
the world steps; the referee looks.

Deterministic per seed: the world, the walk noise and the kicks draw from the seed's generator, each
robot's modules from the runtime's per-robot streams, the radio's fates from the seed.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import hashlib
import json
import math
import os
import struct
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from agent.config import AgentConfig
from agent.parameters import parse_param_spec, provider_groups
from agent.interfaces.headless import HeadlessInterface
from agent.memory.blocks import BehaviourTrace, RobotIdentity
from agent.runtime import AgentRuntime
from field_server.body_model import TICK_SECONDS, WalkNoise, camera_due, count_fall_causes, fall_event_records
from field_server.light_world import KickOutcome, LightRobot, LightSettings, LightWorld
from field_server.officiating import Officials
from field_server.referee import RefereeParams
from gamecontroller.state_machine import GameController, MatchRules
from spl.enums import Penalty
from spl.kick_reach import KickStrength
from spl.messages import GameState
from spl.penalties import load_referee_config
from spl.protocol import RefereeEvent
from spl.records import decode, encode
from spl.rules import attack_sign, initial_position
from teamcomm.budget import make_policy
from teamcomm.local import LocalTeamAir, LocalTeamEndpoint
from teamcomm.radio import RadioConfig
from tools.roles import ChaserCount, chasers

ALL_AGENTS = [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]
KICK_OUTCOME_PATH = os.path.join(os.path.dirname(__file__), "data", "kick_outcome.json")
KICK_STRENGTH_PATH = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "agent", "motion", "data", "kick_strength.json"))
WORLD_MODELS = ("ground_truth", "simple", "ukf")
PENALTY_NAMES = {int(p): p.name.lower() for p in Penalty}
GC_PERIOD_TICKS = 10
"""Ticks between clock frames to the game controller (the field server's 100 ms)."""


COLLECTOR_FIRST_GENERATION = 100_000
"""Allocations between runs of the cyclic garbage collector's youngest generation during a game (Python's default: 700)."""


@contextlib.contextmanager
def fewer_collections():
    """A game builds many short-lived records every tick and keeps few (they are freed by reference
    counting, not by the cyclic collector): the collector's youngest generation runs every
    `COLLECTOR_FIRST_GENERATION` allocations, and what exists before the game is not scanned again
    (`gc.freeze`). Restored afterwards. Collection never changes what a game computes."""
    before = gc.get_threshold()
    gc.freeze()
    gc.set_threshold(COLLECTOR_FIRST_GENERATION, before[1], before[2])
    try:
        yield
    finally:
        gc.set_threshold(*before)
        gc.unfreeze()


def load_kick_outcome(path: str = KICK_OUTCOME_PATH, strength_path: str | None = KICK_STRENGTH_PATH) -> KickOutcome:
    """The kick engine's measured result, with its strength over the reach (`strength_path`; None: without)."""
    strength = None
    if strength_path is not None:
        with open(strength_path) as fh:
            strength = KickStrength.from_dict(json.load(fh))
    with open(path) as fh:
        return KickOutcome.from_dict(json.load(fh), strength)


@dataclass
class GameSettings:
    seed: int = 1
    half_seconds: float = 600.0
    halves: int = 2
    ready_seconds: float = 15.0
    world_model: str = "ground_truth"
    """ground_truth (the report's mode), or oracle percepts feeding simple or ukf."""
    team_policy: str = "rate"
    radio: RadioConfig | None = None
    blue: AgentConfig | None = None
    """Blue's configuration (providers and per-module parameters); None: the default for `world_model`."""
    red: AgentConfig | None = None
    agents: list[str] = field(default_factory=lambda: list(ALL_AGENTS))
    light: LightSettings = field(default_factory=LightSettings)
    kick_outcome: KickOutcome | None = None
    """None: the measured one (`tools/sim/data/kick_outcome.json`)."""
    max_sim_seconds: float = 7200.0
    referee: RefereeParams | None = None
    """The penalty rules' thresholds; None: `config/referee.toml`, as in a match."""

    def config_for(self, team: str) -> AgentConfig:
        given = self.blue if team == "blue" else self.red
        return given if given is not None else default_config(self.world_model)


def default_config(world_model: str = "ground_truth") -> AgentConfig:
    """The headless game's configuration: the match's modules, light motion, oracle percepts.

    With the ground-truth world model no module reads the ball, goal or field-feature percepts
    (only the soccer behaviour reads `RobotPercept`, for obstacles), so the oracle's robot
    percepts alone are provided (`oracle_robots`); a behaviour that read another percept would
    be refused at start-up for want of its provider."""
    if world_model not in WORLD_MODELS:
        raise ValueError(f"unknown world model {world_model!r} (choose from {', '.join(WORLD_MODELS)})")
    perception = "oracle_robots" if world_model == "ground_truth" else "oracle"
    return AgentConfig(perception=perception, world_model=world_model, motion="light")


@dataclass
class Robot:
    key: str
    team: str
    player: int
    interface: HeadlessInterface
    endpoint: LocalTeamEndpoint | None
    sensors: Callable
    """The robot's sensor readings from the world, when asked."""
    body: LightRobot
    """The robot in the light world."""


class HeadlessGame:
    """One headless game; `run()` plays it to the end and returns the summary."""

    def __init__(self, settings: GameSettings, match_id: str | None = None) -> None:
        s = settings
        self.settings = s
        self.match_id = match_id or f"sim{s.seed}"
        bad = [a for a in s.agents if a not in ALL_AGENTS]
        if bad:
            raise ValueError(f"unknown robot {bad[0]!r} (use blue-1..blue-4, red-1..red-4)")
        for team in ("blue", "red"):
            cfg = s.config_for(team)
            if cfg.motion != "light":
                raise ValueError(f"{team}: the light world carries out light motion only (motion {cfg.motion!r} given)")
        self.rng = np.random.default_rng(np.random.SeedSequence(s.seed, spawn_key=(100,)))
        self.world = LightWorld(self.rng, settings=s.light, kick=s.kick_outcome or load_kick_outcome())
        referee = s.referee or RefereeParams.from_config(load_referee_config())
        self.gc = GameController(MatchRules(half_seconds=s.half_seconds, halves=s.halves, ready_seconds=s.ready_seconds,
                                            removal_seconds=referee.penalty.removal_seconds))
        self.officials = Officials(self.world, referee)
        self.air = LocalTeamAir()
        radio = s.radio or RadioConfig(seed=s.seed)
        start = GameState()
        for team in ("blue", "red"):
            for player in (1, 2, 3, 4):
                x, y, th = initial_position(player, attack_sign(start, team))
                key = f"{team}-{player}"
                self.world.add_robot(team, player, x, y, th, WalkNoise.draw(self.rng))
                if key not in s.agents:
                    self.world.robots[key].active = False
                    self.world.remove_robot_from_field(key)
        self.robots: list[Robot] = []
        for key in s.agents:
            team, player = key.split("-")[0], int(key.split("-")[1])
            identity = RobotIdentity(team=team, player=player, team_number=1 if team == "blue" else 2)
            cfg = s.config_for(team)
            runtime = AgentRuntime(identity, cfg, s.seed)
            unknown = sorted({parse_param_spec(item)[0] for item in cfg.params} - set(runtime.module_names()))
            if unknown:
                raise ValueError(f"{team}: parameters name module(s) not in the configuration: {', '.join(unknown)} "
                                 f"(modules: {', '.join(runtime.module_names())})")
            endpoint = None
            if s.team_policy != "off":
                mates = [int(a.split("-")[1]) for a in s.agents if a.startswith(team + "-")]
                # a headless game writes no log: the sender's view of the radio (its log records) is left out;
                # every receiver computes the fates that decide what it gets, as in a match
                endpoint = LocalTeamEndpoint(self.air, self.match_id, team, player, radio=radio, policy=make_policy(s.team_policy),
                                             teammates=mates, sender_fates=False)
            self.robots.append(Robot(key, team, player, HeadlessInterface(runtime, endpoint), endpoint, functools.partial(self.world.sensors, key),
                                     self.world.robots[key]))
        self.tick = 0
        self.events_pending: list[RefereeEvent] = []
        self.game_over = False
        self.game_for_agents = self._copy_state()
        self.ball_hash = hashlib.sha256()
        self.wall_seconds = 0.0
        self.cpu_seconds = 0.0
        self.penalty_counts: dict[str, dict[str, int]] = {k: {} for k in s.agents}
        self._penalties_before = self._penalties()
        self.possession = {"blue": 0.0, "red": 0.0, "none": 0.0}
        self.ball_time: dict[str, dict[str, float]] = {}
        self.playing_seconds = 0.0
        self.chaser_count = ChaserCount()
        self._chasers_now = {"blue": 0, "red": 0}
        """per team: how many robots on the field chose to chase, as of the last camera tick"""
        self.on_frame: Callable[[HeadlessGame], None] | None = None
        """Called after every camera tick's modules ran (step-by-step pictures)."""
        self.on_tick: Callable[[HeadlessGame], bool] | None = None
        """Called after every tick; returning True ends the game (scenarios)."""

    # ---- setup helpers for scenarios --------------------------------------------------------
    def start_playing(self, kicking_team: str = "blue") -> None:
        """Skip initial, ready and set: the game is in playing from now (a scripted situation)."""
        gc = self.gc
        gc.state.state = "playing"
        gc.state.kicking_team = kicking_team
        gc.phase_start = self.world.sim_time
        gc.events.append((self.world.sim_time, "playing"))
        gc.sequence += 1
        gc.state.sequence = gc.sequence
        self.officials.apply_reply(gc.reply(self.tick, []))
        self.game_for_agents = self._copy_state()

    def robot(self, key: str) -> Robot:
        return next(r for r in self.robots if r.key == key)

    # ---- the tick ------------------------------------------------------------------------------
    def _copy_state(self) -> GameState:
        """The state as published at this moment (the game controller changes its own in place)."""
        return decode(GameState, encode(self.gc.state))

    def _penalties(self) -> dict[str, int]:
        return {f"{t.team}-{i + 1}": code for t in self.gc.state.teams for i, code in enumerate(t.penalties)}

    def _exchange_with_controller(self) -> None:
        gc = self.gc
        events, self.events_pending = self.events_pending, []
        changed, placements = gc.step(self.world.sim_time, events)
        reply = gc.reply(self.tick, placements)
        self.game_over = self.game_over or reply.game_over
        self.officials.apply_reply(reply)
        if changed:
            self.game_for_agents = self._copy_state()
            now = self._penalties()
            for key, code in now.items():
                if code and code != self._penalties_before.get(key) and key in self.penalty_counts:
                    name = PENALTY_NAMES.get(code, str(code))
                    self.penalty_counts[key][name] = self.penalty_counts[key].get(name, 0) + 1
            self._penalties_before = now

    def _statistics(self) -> None:
        game = self.officials.game
        if game.state != "playing" or self.world.ball_frozen_at is not None:
            return
        dt = TICK_SECONDS
        self.playing_seconds += dt
        team = self.officials.referee.last_touch_team
        self.possession[team if team in ("blue", "red") else "none"] += dt
        for t, n in self._chasers_now.items():
            self.chaser_count.add(t, n, dt)
        into_red = self.world.ball[0] * attack_sign(game, "blue")
        # the half the ball is in, named after the team that defends it; on the centre line (the
        # kick-off spot) half to each
        half = f"half_{self.gc.half}"
        per = self.ball_time.setdefault(half, {"blue_half": 0.0, "red_half": 0.0})
        if into_red < 0.0:
            per["blue_half"] += dt
        elif into_red > 0.0:
            per["red_half"] += dt
        else:
            per["blue_half"] += 0.5 * dt
            per["red_half"] += 0.5 * dt

    def _count_chasers(self) -> None:
        for team in self._chasers_now:
            self._chasers_now[team] = chasers(r.interface.memory.get(BehaviourTrace).role for r in self.robots
                                              if r.team == team and r.body.active and not r.body.penalized
                                              and r.interface.memory.has(BehaviourTrace))

    def step(self) -> None:
        w = self.world
        tick = self.tick
        if tick % GC_PERIOD_TICKS == 0:
            self._exchange_with_controller()
        t = w.sim_time
        cam, idx = camera_due(tick)
        truth = w.truth() if cam else None
        game = self.game_for_agents
        sequence = game.sequence
        for r in self.robots:
            if not r.body.active:
                continue
            iface = r.interface
            if iface.game_sequence != sequence:
                iface.set_game_state(game, tick)
            cmd = iface.tick(tick, t, cam, idx, r.sensors, truth)
            if cmd is not None:
                strike = (cmd.kick_leg, cmd.kick_heading, cmd.kick_distance, cmd.kick_fast) if cmd.kick_strike else None
                w.set_command(r.key, cmd.walk_vx, cmd.walk_vy, cmd.walk_omega, cmd.joint_targets, cmd.kick_active, cmd.camera, strike)
        if cam:
            self._count_chasers()
            if self.on_frame is not None:
                self.on_frame(self)
        w.step()
        self.events_pending.extend(self.officials.observe(w.sim_time, tick))
        self.officials.take_records()  # robots removed and returned: a headless game keeps no log
        bx, by = w.ball
        self.ball_hash.update(struct.pack("<2d", round(bx, 3), round(by, 3)))
        self._statistics()
        self.tick += 1

    def run(self) -> dict:
        wall0 = time.perf_counter()
        cpu0 = time.process_time()
        limit = self.settings.max_sim_seconds
        on_tick = self.on_tick
        with fewer_collections():
            while not self.game_over and self.world.sim_time < limit:
                self.step()
                if on_tick is not None and on_tick(self):
                    break
        self.wall_seconds = time.perf_counter() - wall0
        self.cpu_seconds = time.process_time() - cpu0
        return self.summary()

    # ---- results -------------------------------------------------------------------------------
    def score(self) -> dict[str, int]:
        return {"blue": self.gc.team("blue").score, "red": self.gc.team("red").score}

    def summary(self) -> dict:
        s = self.settings
        sim = round(self.world.sim_time, 3)
        wall = self.wall_seconds
        agents = {}
        for r in self.robots:
            body = self.world.robots[r.key]
            tc = r.endpoint.summary() if r.endpoint is not None else {}
            agents[r.key] = {"frames": r.interface.frames, "restarts": 0, "exit_code": 0, "falls": body.falls, "crashed": False,
                             "teamcomm": {k: int(tc.get(k, 0)) for k in ("sent", "delivered", "dropped", "rejected")},
                             "penalties": dict(sorted(self.penalty_counts.get(r.key, {}).items()))}
        blue_cfg, red_cfg = s.config_for("blue"), s.config_for("red")
        playing = self.playing_seconds
        return {
            "match_id": self.match_id, "seed": s.seed, "mode": "headless", "perception": blue_cfg.perception,
            "world_model": blue_cfg.world_model, "motion": blue_cfg.motion, "team_policy": s.team_policy,
            "score": self.score(), "goals": list(self.officials.goals), "sim_seconds": sim, "wall_seconds": round(wall, 3),
            "real_time_factor": round(sim / wall, 2) if wall > 0 else 0.0, "logs": {},
            "cpu_seconds": round(self.cpu_seconds, 3),
            "cpu_real_time_factor": round(sim / self.cpu_seconds, 2) if self.cpu_seconds > 0 else 0.0,
            "ball_trajectory_sha256": self.ball_hash.hexdigest(), "agents": agents, "game_over": bool(self.gc.game_over),
            "falls": sum(a["falls"] for a in agents.values()),
            "fall_events": (falls := fall_event_records(self.world.fall_events)),
            "falls_by_cause": count_fall_causes(falls),
            "penalties": sum(sum(a["penalties"].values()) for a in agents.values()),
            "playing_seconds": round(playing, 2),
            "possession": {k: round(v / playing, 4) if playing > 0 else 0.0 for k, v in self.possession.items()},
            "ball_time_per_half": {h: {k: round(v, 2) for k, v in d.items()} for h, d in sorted(self.ball_time.items())},
            "chasers": self.chaser_count.shares(),
            "kicks": self.world.kicks,
            "parameters": {t: {"team_config": c.team_config or "", "params": list(c.params)} for t, c in (("blue", blue_cfg), ("red", red_cfg))
                           if c.params or c.team_config},
            "behaviour": {"blue": blue_cfg.selection()["behaviour"], "red": red_cfg.selection()["behaviour"]},
        }


def play(settings: GameSettings) -> dict:
    """Play one headless game and return its summary."""
    return HeadlessGame(settings).run()


def goals_per_ten_minutes(summary: dict) -> float:
    playing = summary.get("playing_seconds") or summary.get("sim_seconds") or 0.0
    goals = summary["score"]["blue"] + summary["score"]["red"]
    return goals / playing * 600.0 if playing > 0 else math.nan
