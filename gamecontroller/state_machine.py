"""The referee's game state machine, driven by simulated time.

initial -> ready -> set -> playing -> finished, two halves (configurable), kick-off alternating
between halves, a goal sends the game back to ready with the kick-off to the team that conceded,
a ball that left the field is placed back, sides swap at half time. Penalties use the 2011 codes
(`spl.penalties.PENALTY_CODES`): the automatic referee's calls and the manual referee's
(`RefereeCommand`) take a robot out for the removal time (counted down in ready, set and playing),
after which it is released; half time releases everyone; a robot whose process stopped is marked
REQUEST_FOR_PICKUP until it comes back. The team message budget counts down with the messages the
field server saw the teams send. RULES.md describes the rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from spl.enums import Penalty
from spl.messages import GameState, TeamInfo
from spl.field import SPL_2011, FieldGeometry
from spl.penalties import penalty_code, penalty_name
from spl.protocol import ControllerReply, PlacementCommand, RefereeCommand, RefereeEvent
from spl.rules import out_placement

STATES = ("initial", "ready", "set", "playing", "finished")
PENALTY_CLOCK_STATES = ("ready", "set", "playing")
"""States in which a penalty's removal time counts down."""
MANUAL_TRANSITIONS = {"ready": ("initial",), "set": ("ready",), "playing": ("set",), "finished": ("ready", "set", "playing"),
                      "initial": ("finished",)}
"""state -> the states the manual referee may move to it from."""


@dataclass
class MatchRules:
    half_seconds: float = 120.0
    """s of playing time per half."""
    halves: int = 2
    initial_seconds: float = 1.0
    """s spent in initial before the referee calls ready."""
    ready_seconds: float = 15.0
    """s robots get to walk to their kick-off positions."""
    set_seconds: float = 3.0
    """s in set before play starts."""
    half_time_seconds: float = 2.0
    """s of finished between halves."""
    first_kickoff: str = "blue"
    """team with the kick-off of the first half."""
    players_per_team: int = 4
    publish_period: float = 0.5
    """s between periodic game state publications (2 Hz)."""
    removal_seconds: float = 30.0
    """s a penalized robot stays out (config/referee.toml [penalty] removal_seconds)."""
    message_budget: int = 1200
    """team messages per team per game (current rules)."""

    def check(self) -> None:
        if not (self.half_seconds > 0 and math.isfinite(self.half_seconds)):
            raise ValueError(f"half length must be a positive number of seconds, got {self.half_seconds}")
        if self.halves not in (1, 2):
            raise ValueError(f"halves must be 1 or 2, got {self.halves}")
        for name in ("initial_seconds", "ready_seconds", "set_seconds", "half_time_seconds"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name.replace('_', ' ')} must be >= 0, got {v}")
        if self.first_kickoff not in ("blue", "red"):
            raise ValueError(f"first kick-off team must be blue or red, got {self.first_kickoff!r}")


@dataclass
class GoalRecord:
    team: str
    player: int
    sim_time: float
    half: int


@dataclass
class GameController:
    rules: MatchRules = field(default_factory=MatchRules)
    geometry: FieldGeometry = SPL_2011
    team_numbers: tuple[int, int] = (1, 2)

    def __post_init__(self) -> None:
        self.rules.check()
        n = self.rules.players_per_team
        self.state = GameState(
            state="initial", first_half=True, kicking_team=self.rules.first_kickoff,
            secs_remaining=self.rules.half_seconds, secondary_time=0.0,
            teams=[
                TeamInfo(team="blue", team_number=self.team_numbers[0], goal_colour="blue", penalties=[0] * n, secs_till_unpenalised=[0] * n,
                         message_budget=self.rules.message_budget),
                TeamInfo(team="red", team_number=self.team_numbers[1], goal_colour="yellow", penalties=[0] * n, secs_till_unpenalised=[0] * n,
                         message_budget=self.rules.message_budget),
            ],
        )
        self.half = 1
        self.phase_start = 0.0
        self.last_time = 0.0
        self.goals: list[GoalRecord] = []
        self.events: list[tuple[float, str]] = []
        self.game_over = False
        self.sequence = 0
        self.penalty_left: dict[tuple[str, int], float] = {}
        """(team, player) -> s of removal time left, for timed penalties"""
        self.penalty_log: list[tuple[float, str, int, str, str]] = []
        """(time, team, player, penalty name, by: referee or manual)"""
        self.commands: list[RefereeCommand] = []
        """manual referee commands waiting for the next step"""
        self.answers: list[tuple[RefereeCommand, str]] = []
        """(command, why it was refused or "") for the commands carried out"""

    # ---- helpers ------------------------------------------------------------------------------
    def team(self, colour: str) -> TeamInfo:
        return next(t for t in self.state.teams if t.team == colour)

    def defender_of(self, goal_colour: str) -> str:
        return next(t.team for t in self.state.teams if t.goal_colour == goal_colour)

    @staticmethod
    def other(team: str) -> str:
        return "red" if team == "blue" else "blue"

    def _enter(self, state: str, t: float) -> None:
        self.state.state = state
        self.phase_start = t
        self.events.append((t, state))

    def score(self) -> dict[str, int]:
        return {t.team: t.score for t in self.state.teams}

    # ---- the machine ------------------------------------------------------------------------
    def step(self, t: float, events: list[RefereeEvent], team_messages: dict[str, int] | None = None) -> tuple[bool, list[PlacementCommand]]:
        """Advance to simulated time `t` with the referee's observations, carrying out the queued
        manual commands (their answers go to `answers`); `team_messages`: messages each team sent so far.

        Returns whether the published state changed and the placements to carry out.
        """
        before = (self.state.state, self.state.kicking_team, self.score(), self.state.first_half,
                  tuple(tuple(x.penalties) for x in self.state.teams))
        placements: list[PlacementCommand] = []
        dt = max(0.0, t - self.last_time)
        self.last_time = t
        s = self.state
        r = self.rules
        commands, self.commands = self.commands, []
        for cmd in commands:
            self.answers.append((cmd, self.apply(cmd, t, placements)))
        if team_messages:
            for ti in s.teams:
                if ti.team in team_messages:
                    ti.message_budget = max(0, r.message_budget - int(team_messages[ti.team]))
        elapsed = t - self.phase_start
        self._count_down_penalties(dt)

        for ev in events:
            if ev.kind in ("robot_inactive", "robot_active") and ev.team in ("blue", "red") and 1 <= ev.player <= r.players_per_team:
                code = Penalty.REQUEST_FOR_PICKUP if ev.kind == "robot_inactive" else Penalty.NONE
                self.team(ev.team).penalties[ev.player - 1] = code
                self.team(ev.team).secs_till_unpenalised[ev.player - 1] = 0
                self.penalty_left.pop((ev.team, ev.player), None)
            elif ev.kind == "penalty" and ev.team in ("blue", "red") and 1 <= ev.player <= r.players_per_team:
                if self.team(ev.team).penalties[ev.player - 1] == 0 and not self.game_over:
                    seconds = ev.penalty_seconds if ev.penalty_seconds > 0 else r.removal_seconds
                    self.penalize(ev.team, ev.player, penalty_code(ev.penalty), seconds, t, "referee")

        if s.state == "initial":
            if elapsed >= r.initial_seconds and not self.game_over:
                self._enter("ready", t)
                s.secondary_time = r.ready_seconds
        elif s.state == "ready":
            s.secondary_time = max(0.0, r.ready_seconds - elapsed)
            if elapsed >= r.ready_seconds:
                self._start_set(t, placements)
        elif s.state == "set":
            if elapsed >= r.set_seconds:
                self._enter("playing", t)
        elif s.state == "playing":
            s.secs_remaining = max(0.0, s.secs_remaining - dt)
            for ev in events:
                if ev.kind == "goal" and ev.goal_colour in ("yellow", "blue"):
                    conceding = self.defender_of(ev.goal_colour)
                    scorer = self.other(conceding)
                    self._goal(scorer, ev.last_touch_player if ev.last_touch_team == scorer else 0, ev.sim_time, t, placements)
                    break
                if ev.kind == "ball_out":
                    x, y = self.out_placement(ev)
                    placements.append(PlacementCommand(kind="ball", x=x, y=y))
            if s.state == "playing" and s.secs_remaining <= 0.0:
                self._enter("finished", t)
                if self.half >= r.halves:
                    self.game_over = True
        elif s.state == "finished":
            if not self.game_over and elapsed >= r.half_time_seconds:
                self._next_half(t, placements)

        after = (s.state, s.kicking_team, self.score(), s.first_half, tuple(tuple(x.penalties) for x in s.teams))
        changed = before != after
        if changed:
            self.sequence += 1
            s.sequence = self.sequence
        return changed, placements

    def reply(self, tick: int, placements: list[PlacementCommand]) -> ControllerReply:
        """The answer to the field server's clock frame of `tick`, after `step`; its sequence is the
        published state's (the game controller process numbers its packets there)."""
        return ControllerReply(tick=tick, sequence=self.state.sequence, state=self.state, placements=placements,
                               freeze_ball=self.state.state != "playing", game_over=self.game_over)

    def out_placement(self, ev: RefereeEvent) -> tuple[float, float]:
        """Where a ball that left the field goes back (2011-style throw-in)."""
        team = ev.last_touch_team or ""
        own_goal = self.team(team).goal_colour if team in ("blue", "red") else ""
        return out_placement(ev.out_side, ev.x, ev.y, own_goal, self.geometry)

    # ---- goals, halves, penalties ---------------------------------------------------------------
    def _goal(self, scorer: str, player: int, when: float, t: float, placements: list[PlacementCommand]) -> None:
        s = self.state
        self.team(scorer).score += 1
        self.goals.append(GoalRecord(scorer, player, when, self.half))
        s.kicking_team = self.other(scorer)
        self._enter("ready", t)
        s.secondary_time = self.rules.ready_seconds
        placements.append(PlacementCommand(kind="ball", x=0.0, y=0.0))

    def _next_half(self, t: float, placements: list[PlacementCommand]) -> None:
        s, r = self.state, self.rules
        self.half += 1
        s.first_half = False
        s.secs_remaining = r.half_seconds
        s.kicking_team = self.other(r.first_kickoff)
        for ti in s.teams:
            ti.goal_colour = "yellow" if ti.goal_colour == "blue" else "blue"
        # half time ends every timed penalty
        for team, player in list(self.penalty_left):
            self.unpenalize(team, player)
        placements.append(PlacementCommand(kind="ball", x=0.0, y=0.0))
        placements.append(PlacementCommand(kind="sideline_positions"))
        self._enter("initial", t)

    def _start_set(self, t: float, placements: list[PlacementCommand]) -> None:
        self._enter("set", t)
        self.state.secondary_time = 0.0
        placements.append(PlacementCommand(kind="ball", x=0.0, y=0.0))
        placements.append(PlacementCommand(kind="kickoff_positions", team=self.state.kicking_team))

    def penalize(self, team: str, player: int, code: int, seconds: float, t: float, by: str) -> None:
        ti = self.team(team)
        ti.penalties[player - 1] = code
        ti.secs_till_unpenalised[player - 1] = math.ceil(seconds)
        self.penalty_left[(team, player)] = seconds
        self.penalty_log.append((t, team, player, penalty_name(code), by))

    def unpenalize(self, team: str, player: int) -> None:
        ti = self.team(team)
        ti.penalties[player - 1] = 0
        ti.secs_till_unpenalised[player - 1] = 0
        self.penalty_left.pop((team, player), None)

    def _count_down_penalties(self, dt: float) -> None:
        if self.state.state not in PENALTY_CLOCK_STATES:
            return
        for (team, player), left in list(self.penalty_left.items()):
            left -= dt
            if left <= 1e-9:
                self.unpenalize(team, player)
            else:
                self.penalty_left[(team, player)] = left
                self.team(team).secs_till_unpenalised[player - 1] = math.ceil(left - 1e-9)

    # ---- the manual referee ---------------------------------------------------------------------
    def check(self, cmd: RefereeCommand) -> str:
        """Why the command is illegal now ("" when it is legal)."""
        s, n = self.state, self.rules.players_per_team
        teams = ("blue", "red")
        if cmd.kind in ("penalize", "unpenalize"):
            if cmd.team not in teams or not 1 <= cmd.player <= n:
                return f"unknown robot {cmd.team}-{cmd.player} (blue or red, players 1..{n})"
            code = self.team(cmd.team).penalties[cmd.player - 1]
            if cmd.kind == "penalize":
                try:
                    penalty_code(cmd.penalty)
                except ValueError as exc:
                    return str(exc)
                if code != 0:
                    return f"{cmd.team}-{cmd.player} is already penalized ({penalty_name(code)})"
                if self.game_over:
                    return "the game is over"
            elif code == 0:
                return f"{cmd.team}-{cmd.player} is not penalized"
            return ""
        if cmd.kind == "goal":
            if cmd.team not in teams:
                return f"unknown team {cmd.team!r} (blue or red)"
            if s.state != "playing":
                return f"a goal counts only while playing (the game is in {s.state})"
            return ""
        if cmd.kind == "kickoff":
            if cmd.team not in teams:
                return f"unknown team {cmd.team!r} (blue or red)"
            if s.state not in ("initial", "ready", "set"):
                return f"the kick-off team can only change before play starts (the game is in {s.state})"
            return ""
        if cmd.kind == "state":
            if cmd.state not in MANUAL_TRANSITIONS:
                return f"unknown state {cmd.state!r} (initial, ready, set, playing, finished)"
            if s.state not in MANUAL_TRANSITIONS[cmd.state]:
                return f"cannot go from {s.state} to {cmd.state}"
            if cmd.state == "initial" and self.game_over:
                return "the game is over"
            return ""
        return f"unknown command {cmd.kind!r} (penalize, unpenalize, goal, state, kickoff)"

    def apply(self, cmd: RefereeCommand, t: float, placements: list[PlacementCommand]) -> str:
        """Carry out a legal command now; returns why it was refused ("" when done)."""
        why = self.check(cmd)
        if why:
            return why
        s, r = self.state, self.rules
        if cmd.kind == "penalize":
            seconds = cmd.seconds if cmd.seconds > 0 else r.removal_seconds
            self.penalize(cmd.team, cmd.player, penalty_code(cmd.penalty), seconds, t, "manual")
        elif cmd.kind == "unpenalize":
            self.unpenalize(cmd.team, cmd.player)
        elif cmd.kind == "goal":
            self._goal(cmd.team, 0, t, t, placements)
        elif cmd.kind == "kickoff":
            s.kicking_team = cmd.team
        elif cmd.kind == "state":
            if cmd.state == "ready":
                self._enter("ready", t)
                s.secondary_time = r.ready_seconds
            elif cmd.state == "set":
                self._start_set(t, placements)
            elif cmd.state == "playing":
                self._enter("playing", t)
            elif cmd.state == "finished":
                self._enter("finished", t)
                if self.half >= r.halves:
                    self.game_over = True
            elif cmd.state == "initial":
                self._next_half(t, placements)
        return ""

    def secs_remaining_total(self) -> float:
        return self.state.secs_remaining + (self.rules.halves - self.half) * self.rules.half_seconds
