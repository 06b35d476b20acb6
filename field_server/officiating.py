"""The referee's part of every tick, for any world: the field server's PyBullet world and the light world.

`Officials` is the one boundary through which a match and a headless game use the automatic referee
(`field_server.referee.AutoReferee`) and carry out the game controller's placements, so whatever the
referee calls in a match it calls in a headless game too. Per tick:

1. `apply_reply(reply)`: the game controller's answer - the ball frozen outside play, placements
   (the ball, one robot, kick-off positions, sideline positions);
2. the world steps;
3. `observe(sim_time, tick)`: who touched the ball, the penalty referee's look at the robots
   (`field_server.referee.PenaltyReferee`, every `observe_every_ticks`), then the ball referee's look
   at the field while playing; returns the events for the game controller and keeps the goals.

The game state's penalties are carried out here too: a newly penalized robot is carried off the
field, a released one walks back in from its own half's sideline (`apply_penalties`). With an
external GameController (`advisory`) the penalty calls are only recorded, the game state comes from
its packets (`follow`), and a ball out is put back by the same rule as ours. Events meant only for
the log (robots removed and returned, advisory calls) wait in `take_records()`.

A world offers: `robots` (key -> robot with `team`, `player`, `active`, `penalized`, `fallen`),
`robot_pose(key)`, `ball_state()`, `ball_touchers()`, `robot_contacts()`, `truth()`, `place_robot`,
`remove_robot_from_field`, `place_ball`, `freeze_ball`, `ball_frozen_at`, `geometry`,
`set_command`, and `referee_observation(state, defended_goal)`: what the penalty rules (pushing,
illegal defender, leaving the field, ball holding, inactive player, pickup) read, in both worlds. A
call added to `observe` is made in matches and in headless games alike.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from field_server.referee import AutoReferee, PenaltyCall, PenaltyReferee, RefereeParams
from spl.messages import GameState
from spl.penalties import penalty_name
from spl.protocol import ControllerReply, PlacementCommand, RefereeEvent
from spl.rules import attack_sign, defended_goal, initial_position, out_placement, ready_position, sideline_entry_position


class Officials:
    def __init__(self, world: Any, params: RefereeParams | None = None, advisory: bool = False) -> None:
        self.world = world
        self.params = params or RefereeParams()
        self.advisory = advisory
        """True when an external GameController decides: penalty calls are recorded, not sent."""
        self.referee = AutoReferee(world.geometry)
        self.penalty_referee = PenaltyReferee(self.params, world.geometry)
        self.game = GameState()
        self.goals: list[dict] = []
        """Goals seen: team, player (0 when not the scorer's), sim_time."""
        self.penalty_codes: dict[str, int] = {}
        """robot -> penalty code in the latest game state"""
        self.penalty_counts: dict[str, Counter] = {f"{t}-{p}": Counter() for t in ("blue", "red") for p in (1, 2, 3, 4)}
        """robot -> penalty name -> times the game state penalized it"""
        self.penalty_calls: list[dict] = []
        """The penalty referee's calls: sim_time, robot, penalty, evidence."""
        self._records: list[RefereeEvent] = []

    def take_records(self) -> list[RefereeEvent]:
        """Events for the log only (robots removed and returned, advisory penalty calls), since the last call."""
        out, self._records = self._records, []
        return out

    # ---- the game controller's side --------------------------------------------------------------
    def apply_reply(self, reply: ControllerReply) -> list[PlacementCommand]:
        """Take the game controller's state, carry out its penalties and placements; returns the placements."""
        self.game = reply.state
        w = self.world
        if not reply.freeze_ball:
            w.freeze_ball(None)
        elif w.ball_frozen_at is None:
            w.freeze_ball((0.0, 0.0))  # outside play the ball waits on the kick-off spot
        self.apply_penalties(self.game)
        for pc in reply.placements:
            self.place(pc)
        return list(reply.placements)

    def follow(self, gs: GameState) -> list[PlacementCommand]:
        """What the human referees do for an external GameController's new state: place the ball
        and robots, carry off and bring back penalized robots; returns the placements."""
        prev = self.game
        w = self.world
        placements: list[PlacementCommand] = []
        if gs.state == "set" and prev.state != "set":
            placements += [PlacementCommand(kind="ball", x=0.0, y=0.0), PlacementCommand(kind="kickoff_positions", team=gs.kicking_team)]
        elif gs.state == "ready" and prev.state == "playing":
            placements.append(PlacementCommand(kind="ball", x=0.0, y=0.0))
        if prev.teams and gs.first_half != prev.first_half:
            placements += [PlacementCommand(kind="ball", x=0.0, y=0.0), PlacementCommand(kind="sideline_positions")]
        self.game = gs
        if gs.state == "playing":
            w.freeze_ball(None)
        elif w.ball_frozen_at is None:
            w.freeze_ball((0.0, 0.0))
        self.apply_penalties(gs)
        for pc in placements:
            self.place(pc)
        return placements

    def place(self, pc: PlacementCommand) -> None:
        w = self.world
        if pc.kind == "ball":
            if w.ball_frozen_at is not None:
                w.freeze_ball((pc.x, pc.y))
            else:
                w.place_ball(pc.x, pc.y)
            self.referee.ball_placed()
        elif pc.kind == "robot":
            key = f"{pc.team}-{pc.player}"
            if key in w.robots and w.robots[key].active and not w.robots[key].penalized:
                w.place_robot(key, pc.x, pc.y, pc.theta)
        elif pc.kind == "kickoff_positions":
            # the referees' manual placement: robots far from a legal kick-off spot are put there
            for key, r in w.robots.items():
                if not r.active or r.penalized:
                    continue
                sign = attack_sign(self.game, r.team)
                rx, ry, rth = ready_position(r.player, r.team == pc.team, sign)
                x, y, th = w.robot_pose(key)
                in_own_half = x * sign <= 0.0
                in_circle = math.hypot(x, y) < w.geometry.centre_circle_radius + 100.0 and r.team != pc.team
                if not in_own_half or in_circle or math.hypot(x - rx, y - ry) > 700.0:
                    w.place_robot(key, rx, ry, rth)
        elif pc.kind == "sideline_positions":
            for key, r in w.robots.items():
                if r.active and not r.penalized:
                    x, y, th = initial_position(r.player, attack_sign(self.game, r.team))
                    w.place_robot(key, x, y, th)

    # ---- penalties -----------------------------------------------------------------------------------
    def _robot_event(self, kind: str, key: str, penalty: str = "") -> None:
        w = self.world
        r = w.robots[key]
        x, y, _ = w.robot_pose(key)
        self._records.append(RefereeEvent(kind=kind, team=r.team, player=r.player, x=x, y=y, penalty=penalty, sim_time=w.sim_time))

    def apply_penalties(self, gs: GameState) -> None:
        """Carry off the robots the game state penalizes; a released robot walks back in from its sideline."""
        w = self.world
        for ti in gs.teams:
            for i, code in enumerate(ti.penalties):
                key = f"{ti.team}-{i + 1}"
                if key not in w.robots:
                    continue
                prev = self.penalty_codes.get(key, 0)
                self.penalty_codes[key] = code
                if code != 0 and code != prev:
                    self.penalty_counts[key][penalty_name(code)] += 1
                r = w.robots[key]
                if code != 0 and r.active and not r.penalized:
                    self._robot_event("robot_removed", key, penalty_name(code))
                    r.penalized = True
                    w.remove_robot_from_field(key)
                elif code == 0 and r.penalized:
                    r.penalized = False
                    if r.active:
                        x, y, th = self.entry_point(key, gs)
                        w.place_robot(key, x, y, th)
                        w.set_command(key, 0.0, 0.0, 0.0, None, False)
                        self._robot_event("robot_returned", key)

    def entry_point(self, key: str, gs: GameState) -> tuple[float, float, float]:
        """Where a released robot comes back: its own half's sideline farther from the ball, or the
        other one (or further towards its goal) when a robot stands there."""
        w = self.world
        r = w.robots[key]
        bx, by, _, _ = w.ball_state()
        sign = attack_sign(gs, r.team)
        others = [w.robot_pose(k)[:2] for k, o in w.robots.items() if k != key and o.active and not o.penalized]
        entries = sorted(sideline_entry_position(r.player, sign, w.geometry), key=lambda e: -math.hypot(e[0] - bx, e[1] - by))
        for step in range(4):
            for x, y, th in entries:
                x -= sign * 500.0 * step
                if all(math.hypot(x - ox, y - oy) > 400.0 for ox, oy in others):
                    return x, y, th
        return entries[0]

    def _call_penalties(self) -> list[RefereeEvent]:
        """The penalty referee's calls on this tick, as events."""
        gs = self.game
        goals = {team: defended_goal(gs, team) for team in ("blue", "red")}
        obs = self.world.referee_observation(gs.state, goals)
        events = []
        for call in self.penalty_referee.observe(obs):
            ev = self._penalty_event(call)
            (self._records if self.advisory else events).append(ev)
            self.penalty_calls.append({"sim_time": round(call.sim_time, 3), "robot": f"{call.team}-{call.player}", "penalty": call.penalty,
                                       "evidence": call.evidence})
        return events

    def _penalty_event(self, c: PenaltyCall) -> RefereeEvent:
        return RefereeEvent(kind="penalty", penalty=c.penalty, team=c.team, player=c.player, x=c.x, y=c.y, sim_time=c.sim_time,
                            penalty_seconds=self.params.penalty.removal_seconds, other_team=c.other_team,
                            other_player=c.other_player, other_x=c.other_x, other_y=c.other_y, duration=c.duration, value=c.value,
                            evidence=c.evidence, advisory=self.advisory)

    # ---- every tick ------------------------------------------------------------------------------------
    def observe(self, sim_time: float, tick: int) -> list[RefereeEvent]:
        """After a world step of `tick`: the last touch, the penalty calls, and while playing the
        ball referee's calls; returns the events for the game controller."""
        w = self.world
        for key in w.ball_touchers():
            r = w.robots[key]
            self.referee.touched(r.team, r.player)
        events: list[RefereeEvent] = []
        if tick % max(1, self.params.penalty.observe_every_ticks) == 0:
            events += self._call_penalties()
        if self.game.state != "playing" or w.ball_frozen_at is not None:
            return events
        bx, by, _, _ = w.ball_state()
        for ev in self.referee.observe(bx, by, sim_time):
            events.append(ev)
            if ev.kind == "ball_out" and self.advisory:
                # no game controller of ours places it: the referee puts it back by the same rule
                goal = defended_goal(self.game, ev.last_touch_team) if ev.last_touch_team else ""
                x, y = out_placement(ev.out_side, ev.x, ev.y, goal, w.geometry)
                self.place(PlacementCommand(kind="ball", x=x, y=y))
            if ev.kind == "goal":
                defender = next((t.team for t in self.game.teams if t.goal_colour == ev.goal_colour), "blue")
                scorer = "red" if defender == "blue" else "blue"
                self.goals.append({"team": scorer, "player": ev.last_touch_player if ev.last_touch_team == scorer else 0,
                                   "sim_time": round(ev.sim_time, 3)})
        return events
