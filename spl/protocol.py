"""Messages exchanged between the processes of a match (all typed records, MessagePack on the wire).

Lockstep protocol, per 10 ms tick T:
1. the field server publishes `TruthFrame(T)` on the `@truth` key and one `SensorFrame(T)` per
   agent; every `gc_period` ticks it also sends the game controller a `ClockFrame(T)` with the
   referee's observations and waits for its `ControllerReply(T)`;
2. each agent waits for its `SensorFrame(T)` and for everything the frame says must have
   arrived (the game state with sequence `gc_sequence`, teammates' messages up to
   `team_sequences`), runs its logic and answers with `CommandFrame(T)`;
3. when every active agent has answered, the server steps physics and T advances.
In realtime mode nobody waits: the server paces to the wall clock and applies the latest commands.
"""

from __future__ import annotations

from spl.messages import GameState, GroundTruth, MotionCommand, SensorReadings
from spl.records import flag, integer, nested, quantity, record, records, text

GC_PERIOD_TICKS = 10
"""Ticks between the field server's clock frames to the game controller (100 ms)."""


@record
class FrameTick:
    """The tick of any frame (sensor, command, truth, clock, reply): read alone, the other fields skipped."""

    tick: int = integer(0, "tick", "simulation tick")


@record
class SensorFrame:
    """Field server -> agent: what the robot senses on tick `tick`."""

    tick: int = integer(0, "tick", "simulation tick")
    sim_time: float = quantity(0.0, "s", "simulated time")
    camera_frame: bool = flag(False, "a camera frame is due this tick (30 Hz)")
    camera_index: int = integer(0, "frame", "running camera frame number")
    sensors: SensorReadings = nested(SensorReadings, "the robot's sensor readings")
    gc_sequence: int = integer(0, "", "the game state the agent must have before acting")
    team_sequences: list[int] = records("latest team message sequence sent by players 1..4 of the team")


@record
class CommandFrame:
    """Agent -> field server: the body command answering tick `tick`."""

    tick: int = integer(0, "tick", "tick answered")
    command: MotionCommand = nested(MotionCommand, "body command")
    team_sequence: int = integer(0, "", "sequence number of the last team message this agent sent")


@record
class TruthFrame:
    """Field server -> simulator interfaces that ask for it: the true world on tick `tick`."""

    tick: int = integer(0, "tick", "simulation tick")
    truth: GroundTruth = nested(GroundTruth, "true world")


@record
class RefereeEvent:
    """Something the automatic referee saw on the field."""

    kind: str = text("", "goal, ball_out, robot_inactive, robot_active, penalty, robot_removed, robot_returned")
    goal_colour: str = text("", "goal: colour of the goal the ball entered")
    out_side: str = text("", "ball_out: sideline or goal_line")
    x: float = quantity(0.0, "mm", "where it happened, field x")
    y: float = quantity(0.0, "mm", "where it happened, field y")
    last_touch_team: str = text("", "team that touched the ball last")
    last_touch_player: int = integer(0, "", "player that touched the ball last")
    team: str = text("", "robot events: the robot's team")
    player: int = integer(0, "", "robot events: the robot's player number")
    sim_time: float = quantity(0.0, "s", "simulated time")
    penalty: str = text("", "penalty: its name (spl.penalties.PENALTY_CODES)")
    penalty_seconds: float = quantity(0.0, "s", "penalty: removal time")
    other_team: str = text("", "penalty: the other robot involved (pushing)")
    other_player: int = integer(0, "", "penalty: the other robot's player number")
    other_x: float = quantity(0.0, "mm", "penalty: the other robot's field x")
    other_y: float = quantity(0.0, "mm", "penalty: the other robot's field y")
    duration: float = quantity(0.0, "s", "penalty: how long the offending condition held (contact time, time inside, ...)")
    value: float = quantity(0.0, "", "penalty: the rule's measured figure (N of push, mm outside, mm to the ball, falls)")
    evidence: str = text("", "penalty: what the referee saw, in words")
    advisory: bool = flag(False, "penalty: seen but not called (an external GameController decides)")


@record
class ClockFrame:
    """Field server -> game controller: simulated time and the referee's observations."""

    tick: int = integer(0, "tick", "simulation tick")
    sim_time: float = quantity(0.0, "s", "simulated time")
    events: list[RefereeEvent] = records("observations since the previous clock frame")
    team_messages: list[int] = records("team messages sent so far by blue and red (the message budget)")


@record
class RefereeCommand:
    """`spl gc` -> game controller: a manual referee decision (answered with one line)."""

    kind: str = text("", "penalize, unpenalize, goal, state, kickoff")
    team: str = text("", "penalize, unpenalize, goal, kickoff: the team")
    player: int = integer(0, "", "penalize, unpenalize: the player number")
    penalty: str = text("", "penalize: the penalty name")
    seconds: float = quantity(0.0, "s", "penalize: removal time (0: the rules' removal time)")
    state: str = text("", "state: the state to go to")


@record
class PlacementCommand:
    """Game controller -> field server: move the ball or a robot."""

    kind: str = text("", "ball, robot, remove_robot, return_robot")
    team: str = text("", "robot: team")
    player: int = integer(0, "", "robot: player number")
    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    theta: float = quantity(0.0, "rad", "heading")


@record
class ControllerReply:
    """Game controller -> field server: answer to a clock frame."""

    tick: int = integer(0, "tick", "clock frame answered")
    sequence: int = integer(0, "", "sequence of the latest published game state")
    state: GameState = nested(GameState, "current game state")
    placements: list[PlacementCommand] = records("placements to carry out now")
    freeze_ball: bool = flag(False, "hold the ball still (not playing)")
    game_over: bool = flag(False, "the last half has ended")


@record
class MatchStatus:
    """Field server -> launcher: progress, about once per simulated second."""

    tick: int = integer(0, "tick", "simulation tick")
    sim_time: float = quantity(0.0, "s", "simulated time")
    wall_time: float = quantity(0.0, "s", "wall seconds since kick-off")
    finished: bool = flag(False, "the match is over")
    active_agents: list[str] = records("agents taking part (team-player)")
    lost_agents: list[str] = records("agents that stopped during the match")
