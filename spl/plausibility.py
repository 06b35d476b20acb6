"""Plausibility of what a process receives, checked even when the sender is authenticated.

A message that decodes can still be impossible: a walk command beyond the robot's limits, a
tick that goes back or leaps ahead, a game state whose score jumps by nine or whose clock runs
backwards, a teammate's sequence number that runs ahead of every message it could have sent.
Each check raises `RecordError` with a reason to count it by ("out_of_range", "out_of_order",
"jump", "implausible"); the receiver refuses the message (`spl.intake.Rejections`) and never
acts on it.
"""

from __future__ import annotations

import math

from spl.enums import GameStateName
from spl.field import SPL_2011
from spl.messages import GameState, GroundTruth, MotionCommand, SensorReadings
from spl.penalties import PENALTY_CODES
from spl.nao import JOINT_LIMITS, JOINT_NAMES, WALK_MAX_OMEGA, WALK_MAX_VX, WALK_MAX_VX_BACK, WALK_MAX_VY
from spl.records import RecordError

TICK_SECONDS = 0.01
"""One simulation tick (the field server's step)."""
TIME_TOLERANCE = 1e-3
"""s: a frame's simulated time may differ this much from tick x TICK_SECONDS (float sums)."""
MAX_TICK = 100 * 3600 * 24
"""Highest tick any frame may carry (a day of simulated time)."""
MAX_TICK_JUMP = 1000
"""Ticks a realtime frame may skip ahead of the previous one (10 s)."""
WALK_TOLERANCE = 1e-6
"""Relative margin on the walk limits (rounding), beyond which a walk command is refused."""
JOINT_TOLERANCE = math.radians(1.0)
"""rad beyond a joint's limits that a target may lie (the field server clamps into the limits)."""
MAX_PLAYERS = 7
MAX_SEQUENCE_JUMP = 1000
"""Game-state sequence numbers a new state may skip ahead of the last accepted one."""
MAX_HALF_SECONDS = 3600.0
"""s: no half, ready or penalty count-down is longer."""
CLOCK_TOLERANCE = 1.0
"""s: how much a game state's clock may run ahead of the time that passed (publication delay)."""
FIELD_BOUND_MM = 6000.0
"""mm from the centre spot within which every position in a message must lie (the carpet ends at 3.7 m)."""
GC_SEQUENCE_SLACK = 16
"""Game-state packets a sensor frame's sequence may run ahead of one per exchange (10 ticks): the
game controller publishes once as it starts, and an external GameController on the wall clock
publishes at its own pace (changes and 2 Hz of wall time)."""
TEAM_MESSAGE_FUTURE_TICKS = 50
"""Ticks a team message's send tick may lie ahead of the receiver's (realtime agents drift)."""

TRANSITIONS: dict[str, frozenset[str]] = {
    GameStateName.INITIAL: frozenset({GameStateName.INITIAL, GameStateName.READY}),
    GameStateName.READY: frozenset({GameStateName.READY, GameStateName.SET}),
    GameStateName.SET: frozenset({GameStateName.SET, GameStateName.PLAYING}),
    GameStateName.PLAYING: frozenset({GameStateName.PLAYING, GameStateName.READY, GameStateName.FINISHED}),
    GameStateName.FINISHED: frozenset({GameStateName.FINISHED, GameStateName.INITIAL}),
}
"""The game states that may follow each one from one sequence number to the next (a goal sends
playing back to ready, a half ends in finished, the next half starts in initial)."""


def _fail(reason: str, what: str) -> RecordError:
    return RecordError(what, reason)


def _within(name: str, v: float, lo: float, hi: float) -> None:
    if not lo <= v <= hi:
        raise _fail("out_of_range", f"{name} {v!r} outside {lo:g}..{hi:g}")


def check_frame_time(tick: int, sim_time: float) -> None:
    """A frame's tick is in range and its simulated time is the tick's."""
    _within("tick", tick, 0, MAX_TICK)
    if abs(sim_time - tick * TICK_SECONDS) > TIME_TOLERANCE:
        raise _fail("implausible", f"simulated time {sim_time!r} s is not that of tick {tick}")


def check_tick_order(tick: int, last: int, lockstep: bool) -> None:
    """Ticks of one stream go forward: by one in lockstep, by at most `MAX_TICK_JUMP` in realtime
    (`last` < 0: no frame yet)."""
    if last < 0:
        return
    if tick <= last:
        raise _fail("out_of_order", f"tick {tick} after tick {last}")
    if lockstep and tick != last + 1:
        raise _fail("jump", f"tick {tick} after tick {last} (lockstep goes one tick at a time)")
    if tick - last > MAX_TICK_JUMP:
        raise _fail("jump", f"tick {tick} after tick {last}")


# ---- commands -----------------------------------------------------------------------------------
_TARGET_RANGES = [(JOINT_LIMITS[n][0] - JOINT_TOLERANCE, JOINT_LIMITS[n][1] + JOINT_TOLERANCE) for n in JOINT_NAMES]
"""The accepted range of each joint target, in joint order."""


def check_motion_command(c: MotionCommand) -> None:
    """A body command within the robot's walk limits and joint ranges (floats already finite)."""
    tol = 1.0 + WALK_TOLERANCE
    _within("walk_vx", c.walk_vx, -WALK_MAX_VX_BACK * tol, WALK_MAX_VX * tol)
    _within("walk_vy", c.walk_vy, -WALK_MAX_VY * tol, WALK_MAX_VY * tol)
    _within("walk_omega", c.walk_omega, -WALK_MAX_OMEGA * tol, WALK_MAX_OMEGA * tol)
    targets = c.joint_targets
    if targets:
        if len(targets) != len(JOINT_NAMES):
            raise _fail("out_of_range", f"{len(targets)} joint targets (expected {len(JOINT_NAMES)} or none)")
        for q, (lo, hi) in zip(targets, _TARGET_RANGES):
            if not lo <= q <= hi:
                for name, q in zip(JOINT_NAMES, targets):
                    lo, hi = JOINT_LIMITS[name]
                    _within(f"joint target {name}", q, lo - JOINT_TOLERANCE, hi + JOINT_TOLERANCE)


def check_team_sequence(seq: int, last_seq: int, tick: int, last_tick: int) -> None:
    """A robot's team-message sequence, as its command reports it: it never goes back and grows by
    at most one message per tick since the last accepted command (`last_tick` < 0: none yet)."""
    if seq < last_seq:
        raise _fail("out_of_order", f"team sequence {seq} after {last_seq}")
    allowed = (tick - last_tick) if last_tick >= 0 else tick + 1
    if seq - last_seq > max(0, allowed):
        raise _fail("jump", f"team sequence {seq} after {last_seq} within {allowed} tick(s)")


# ---- sensor frames ------------------------------------------------------------------------------
def check_sensor_readings(s: SensorReadings) -> None:
    if s.joint_angles and len(s.joint_angles) != len(JOINT_NAMES):
        raise _fail("out_of_range", f"{len(s.joint_angles)} joint angles (expected {len(JOINT_NAMES)})")
    lo, hi = -2 * math.pi, 2 * math.pi
    for q in s.joint_angles:
        if not lo <= q <= hi:
            _within("joint angle", q, lo, hi)
    # the IMU's angles carry noise: a robot lying on its back reads a little beyond pi
    _within("imu_roll", s.imu_roll, -2 * math.pi, 2 * math.pi)
    _within("imu_pitch", s.imu_pitch, -2 * math.pi, 2 * math.pi)
    _within("torso_height", s.torso_height, -1000.0, 1000.0)


def check_frame_sequences(gc_sequence: int, team_sequences: list[int], tick: int,
                          last_gc: int, last_team: list[int] | None, last_tick: int) -> None:
    """The game state and teammates' sequence numbers a sensor frame names: the game state one
    goes forward by at most one per game-controller exchange (10 ticks) plus `GC_SEQUENCE_SLACK`
    (an external GameController on the wall clock publishes at its own pace), a teammate's by at
    most one message per tick (it may fall back to 0: a restarted teammate)."""
    if len(team_sequences) > MAX_PLAYERS:
        raise _fail("out_of_range", f"{len(team_sequences)} team sequences")
    if gc_sequence < 0 or any(s < 0 for s in team_sequences):
        raise _fail("out_of_range", "negative sequence number")
    elapsed = tick - last_tick if last_tick >= 0 else tick + 1
    if last_gc >= 0:
        if gc_sequence < last_gc:
            raise _fail("out_of_order", f"game state sequence {gc_sequence} after {last_gc}")
        if gc_sequence - last_gc > GC_SEQUENCE_SLACK + elapsed // 10:
            raise _fail("jump", f"game state sequence {gc_sequence} after {last_gc} within {elapsed} tick(s)")
    elif gc_sequence > GC_SEQUENCE_SLACK + elapsed // 10:
        # the game controller publishes once as it starts, then at most once per exchange
        raise _fail("jump", f"game state sequence {gc_sequence} at tick {tick}")
    for i, s in enumerate(team_sequences):
        before = last_team[i] if last_team is not None and i < len(last_team) else 0
        if s > before + max(1, elapsed):
            raise _fail("jump", f"team sequence {s} of player {i + 1} after {before} within {elapsed} tick(s)")


# ---- truth --------------------------------------------------------------------------------------
def check_truth(truth: GroundTruth) -> None:
    _within("ball_x", truth.ball_x, -FIELD_BOUND_MM, FIELD_BOUND_MM)
    _within("ball_y", truth.ball_y, -FIELD_BOUND_MM, FIELD_BOUND_MM)
    if len(truth.robots) > 2 * MAX_PLAYERS:
        raise _fail("out_of_range", f"{len(truth.robots)} robots")
    seen = set()
    for r in truth.robots:
        _within("robot player", r.player, 1, MAX_PLAYERS)
        if (r.team, r.player) in seen:
            raise _fail("implausible", f"robot {r.team}-{r.player} twice")
        seen.add((r.team, r.player))
        _within("robot x", r.x, -FIELD_BOUND_MM, FIELD_BOUND_MM)
        _within("robot y", r.y, -FIELD_BOUND_MM, FIELD_BOUND_MM)


# ---- game state ---------------------------------------------------------------------------------
def _essentials(gs: GameState) -> tuple:
    return (gs.state, gs.first_half, gs.kicking_team, tuple((t.team, t.score, tuple(t.penalties)) for t in gs.teams))


def check_game_state(gs: GameState) -> None:
    """One game state on its own: both teams once, counts and clocks in range."""
    teams = sorted(t.team for t in gs.teams)
    if teams != ["blue", "red"]:
        raise _fail("out_of_range", f"teams {teams} (expected blue and red)")
    if gs.kicking_team not in ("", "blue", "red"):
        raise _fail("out_of_range", f"kicking team {gs.kicking_team!r}")
    _within("secs_remaining", gs.secs_remaining, 0.0, MAX_HALF_SECONDS)
    _within("secondary_time", gs.secondary_time, 0.0, MAX_HALF_SECONDS)
    _within("sequence", gs.sequence, 0, 2**31)
    colours = sorted(t.goal_colour for t in gs.teams)
    if colours != ["blue", "yellow"]:
        raise _fail("out_of_range", f"goal colours {colours} (expected blue and yellow)")
    for t in gs.teams:
        _within(f"{t.team} score", t.score, 0, 255)
        if len(t.penalties) > MAX_PLAYERS or len(t.secs_till_unpenalised) > MAX_PLAYERS:
            raise _fail("out_of_range", f"{t.team}: more than {MAX_PLAYERS} players")
        for s in t.secs_till_unpenalised:
            _within("secs_till_unpenalised", s, 0, 255)


def check_game_state_step(prev: GameState | None, new: GameState, elapsed: float | None = None) -> None:
    """`new` after `prev` (the last accepted state; None for the first): sequence numbers go
    forward within `MAX_SEQUENCE_JUMP`, a state republished under its sequence number says the
    same, scores grow by at most one goal per sequence number, game states follow `TRANSITIONS`,
    the clock does not run backwards within a half nor faster than `elapsed` (s of simulated
    time since `prev`, when known)."""
    check_game_state(new)
    if prev is None or not prev.teams:
        if new.sequence > MAX_SEQUENCE_JUMP:
            raise _fail("jump", f"first game state has sequence {new.sequence}")
        return
    gap = new.sequence - prev.sequence
    if gap < 0:
        raise _fail("out_of_order", f"game state sequence {new.sequence} after {prev.sequence}")
    if gap == 0:
        if _essentials(new) != _essentials(prev):
            raise _fail("implausible", f"game state {new.sequence} differs from the one received under that sequence")
    if gap > MAX_SEQUENCE_JUMP:
        raise _fail("jump", f"game state sequence {new.sequence} after {prev.sequence}")
    if prev.first_half is False and new.first_half is True:
        raise _fail("jump", "the game went back to the first half")
    gained = 0
    for t in new.teams:
        before = prev.team_info(t.team).score
        if t.score < before or t.score - before > max(gap, 0):
            raise _fail("jump", f"{t.team} score {before} -> {t.score} within {gap} state change(s)")
        gained += t.score - before
    if gained > gap:
        raise _fail("jump", f"{gained} goals within {gap} state change(s)")
    if gap == 1:
        if new.state not in TRANSITIONS.get(prev.state, frozenset()):
            raise _fail("implausible", f"game state {prev.state} -> {new.state}")
        if gained and not (prev.state == GameStateName.PLAYING and new.state == GameStateName.READY):
            raise _fail("implausible", f"a goal without play stopping ({prev.state} -> {new.state})")
        if prev.state == GameStateName.PLAYING and new.state == GameStateName.FINISHED and new.secs_remaining > CLOCK_TOLERANCE:
            raise _fail("implausible", f"the half finished with {new.secs_remaining:.1f} s to play")
    if new.first_half == prev.first_half:
        if new.secs_remaining > prev.secs_remaining + CLOCK_TOLERANCE:
            raise _fail("jump", f"time left went up from {prev.secs_remaining:.1f} to {new.secs_remaining:.1f} s")
        if elapsed is not None and prev.secs_remaining - new.secs_remaining > elapsed + CLOCK_TOLERANCE:
            raise _fail("jump", f"time left fell from {prev.secs_remaining:.1f} to {new.secs_remaining:.1f} s in {elapsed:.1f} s")


# ---- referee events and placements ------------------------------------------------------------
EVENT_KINDS = frozenset({"goal", "ball_out", "robot_inactive", "robot_active", "penalty", "robot_removed", "robot_returned"})
ROBOT_EVENT_KINDS = frozenset({"robot_inactive", "robot_active", "penalty", "robot_removed", "robot_returned"})
PLACEMENT_KINDS = frozenset({"ball", "robot", "remove_robot", "return_robot", "kickoff_positions", "sideline_positions"})


def check_referee_event(ev, clock_time: float, last_clock_time: float) -> None:
    if ev.kind not in EVENT_KINDS:
        raise _fail("out_of_range", f"referee event {ev.kind!r}")
    if ev.team not in ("", "blue", "red") or ev.last_touch_team not in ("", "blue", "red"):
        raise _fail("out_of_range", "referee event names an unknown team")
    _within("event player", ev.player, 0, MAX_PLAYERS)
    _within("event last touch player", ev.last_touch_player, 0, MAX_PLAYERS)
    _within("event x", ev.x, -FIELD_BOUND_MM, FIELD_BOUND_MM)
    _within("event y", ev.y, -FIELD_BOUND_MM, FIELD_BOUND_MM)
    if not last_clock_time - TIME_TOLERANCE - TICK_SECONDS * 20 <= ev.sim_time <= clock_time + TIME_TOLERANCE:
        raise _fail("implausible", f"event at {ev.sim_time:.3f} s in a clock frame of {clock_time:.3f} s")
    g = SPL_2011
    if ev.kind == "goal":
        if ev.goal_colour not in ("blue", "yellow"):
            raise _fail("out_of_range", f"goal colour {ev.goal_colour!r}")
        if g.ball_in_goal(ev.x, ev.y) != ev.goal_colour:
            raise _fail("implausible", f"a goal in the {ev.goal_colour} goal at ({ev.x:.0f}, {ev.y:.0f}) mm, not inside it")
    elif ev.kind == "ball_out" and ev.out_side not in ("sideline", "goal_line"):
        raise _fail("out_of_range", f"ball out over {ev.out_side!r}")
    elif ev.kind in ROBOT_EVENT_KINDS and (ev.team not in ("blue", "red") or ev.player < 1):
        raise _fail("out_of_range", f"{ev.kind} of robot {ev.team}-{ev.player}")
    if ev.kind == "penalty" and ev.penalty not in PENALTY_CODES:
        raise _fail("out_of_range", f"penalty {ev.penalty!r}")
    if ev.other_team not in ("", "blue", "red"):
        raise _fail("out_of_range", f"penalty's other team {ev.other_team!r}")
    _within("event other player", ev.other_player, 0, MAX_PLAYERS)
    _within("penalty seconds", ev.penalty_seconds, 0.0, MAX_HALF_SECONDS)


def check_placement(pc) -> None:
    if pc.kind not in PLACEMENT_KINDS:
        raise _fail("out_of_range", f"placement {pc.kind!r}")
    _within("placement x", pc.x, -FIELD_BOUND_MM, FIELD_BOUND_MM)
    _within("placement y", pc.y, -FIELD_BOUND_MM, FIELD_BOUND_MM)
    if pc.kind == "robot" and (pc.team not in ("blue", "red") or not 1 <= pc.player <= MAX_PLAYERS):
        raise _fail("out_of_range", f"placement of robot {pc.team}-{pc.player}")
    if pc.team not in ("", "blue", "red"):
        raise _fail("out_of_range", f"placement team {pc.team!r}")
