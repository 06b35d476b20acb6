"""The memory blocks of an agent.

Every block is a typed record (see `spl.records`): fields carry units and docs, and the same
definition gives the MCAP schema and the wire encoding. Robot-relative coordinates: x forward,
y left, from the point on the ground below the torso, in mm; angles in radians, counter-clockwise
positive. Field coordinates: see `spl.field`.

Blocks fall in three groups:
* percepts, written by the environment interface (simulator, log replay, tools): `FrameInfo`,
  `RobotIdentity`, `SensorReadings`, `GameState`, `TeamMessagesIn`, `GroundTruth` (simulation only);
* beliefs, written by logic modules: percepts from perception, world model, behaviour output;
* commands, written by logic modules and read by the interface: `MotionCommand`, `TeamMessageOut`.

The blocks other processes also use (sensor readings, commands, truth, game state, team
messages) are defined in `spl.messages`; they are imported here so that this module names every
block an agent's memory holds.
"""

from __future__ import annotations

from spl.messages import (  # noqa: F401 - blocks shared with the other processes, part of memory too
    SensorReadings,
    RobotState,
    GroundTruth,
    TeamInfo,
    GameState,
    MotionCommand,
    TrackedRobot,
    TeamMessageIn,
    TeamMessagesIn,
    TeamMessageOut,
)
from spl.enums import Camera, KickLeg, Role, TeamColour
from spl.records import flag, integer, nested, numbers, quantity, record, records, text

# ======================================================================== interface-written ===


@record
class FrameInfo:
    """Timing of the current frame."""

    tick: int = integer(0, "tick", "simulation tick number (10 ms per tick)")
    sim_time: float = quantity(0.0, "s", "simulated time of this frame")
    camera_frame: bool = flag(False, "true on ticks where a camera frame arrives (30 Hz)")
    camera_index: int = integer(0, "frame", "running number of camera frames")


@record
class RobotIdentity:
    """Who this robot is; written once at start-up."""

    team: TeamColour = text("blue", "team colour: blue or red")
    player: int = integer(1, "", "player number 1..4 (1 is the keeper)")
    team_number: int = integer(0, "", "GameController team number")



# ================================================================================ percepts ===


@record
class BallPercept:
    """The ball as seen in this camera frame."""

    seen: bool = flag(False, "a ball was detected in this frame")
    image_x: float = quantity(0.0, "px", "ball centre column in the camera image")
    image_y: float = quantity(0.0, "px", "ball centre row in the camera image")
    radius_px: float = quantity(0.0, "px", "ball radius in the image")
    rel_x: float = quantity(0.0, "mm", "ball position, robot-relative x")
    rel_y: float = quantity(0.0, "mm", "ball position, robot-relative y")
    distance: float = quantity(0.0, "mm", "ground distance to the ball")
    bearing: float = quantity(0.0, "rad", "bearing to the ball")
    distance_sigma: float = quantity(0.0, "mm", "standard deviation of the distance")
    bearing_sigma: float = quantity(0.0, "rad", "standard deviation of the bearing")
    confidence: float = quantity(0.0, "", "detection probability 0..1")


@record
class GoalPostPercept:
    """One goal post seen in this frame."""

    colour: str = text("yellow", "yellow or blue")
    side: str = text("unknown", "left, right or unknown (as seen facing the goal)")
    image_x: float = quantity(0.0, "px", "post column at its base")
    image_y: float = quantity(0.0, "px", "row of the post's base")
    rel_x: float = quantity(0.0, "mm", "post base, robot-relative x")
    rel_y: float = quantity(0.0, "mm", "post base, robot-relative y")
    distance: float = quantity(0.0, "mm", "ground distance")
    bearing: float = quantity(0.0, "rad", "bearing")
    distance_sigma: float = quantity(0.0, "mm", "standard deviation of the distance")
    bearing_sigma: float = quantity(0.0, "rad", "standard deviation of the bearing")


@record
class GoalPercept:
    """Goal posts seen in this frame; `whole_goal` when both posts of one goal are seen."""

    posts: list[GoalPostPercept] = records("posts seen")
    whole_goal: str = text("", "colour of a goal whose both posts are seen, else empty")


@record
class FieldLinePercept:
    """A field line seen in this frame, in ground-plane coordinates (robot-relative, mm)."""

    x1: float = quantity(0.0, "mm", "first end, robot-relative x")
    y1: float = quantity(0.0, "mm", "first end, robot-relative y")
    x2: float = quantity(0.0, "mm", "second end, robot-relative x")
    y2: float = quantity(0.0, "mm", "second end, robot-relative y")
    sigma: float = quantity(0.0, "mm", "position uncertainty of the ends")


@record
class IntersectionPercept:
    """A line intersection (L, T or X) seen in this frame."""

    kind: str = text("L", "L, T or X")
    rel_x: float = quantity(0.0, "mm", "robot-relative x")
    rel_y: float = quantity(0.0, "mm", "robot-relative y")
    distance: float = quantity(0.0, "mm", "ground distance")
    bearing: float = quantity(0.0, "rad", "bearing")
    distance_sigma: float = quantity(0.0, "mm", "standard deviation of the distance")
    bearing_sigma: float = quantity(0.0, "rad", "standard deviation of the bearing")


@record
class FieldFeaturePercept:
    """Field lines, intersections and the centre circle seen in this frame."""

    lines: list[FieldLinePercept] = records("straight line segments")
    intersections: list[IntersectionPercept] = records("line intersections")
    centre_circle_seen: bool = flag(False, "the centre circle was recognized")
    centre_circle_x: float = quantity(0.0, "mm", "centre circle centre, robot-relative x")
    centre_circle_y: float = quantity(0.0, "mm", "centre circle centre, robot-relative y")
    centre_circle_sigma: float = quantity(0.0, "mm", "position uncertainty of the centre")


@record
class SeenRobot:
    """A robot seen in this frame."""

    team: str = text("unknown", "blue, red or unknown (band colour)")
    image_x: float = quantity(0.0, "px", "column of the robot's feet")
    image_y: float = quantity(0.0, "px", "row of the robot's feet")
    rel_x: float = quantity(0.0, "mm", "robot-relative x of its ground position")
    rel_y: float = quantity(0.0, "mm", "robot-relative y of its ground position")
    distance: float = quantity(0.0, "mm", "ground distance")
    bearing: float = quantity(0.0, "rad", "bearing")
    distance_sigma: float = quantity(0.0, "mm", "standard deviation of the distance")
    bearing_sigma: float = quantity(0.0, "rad", "standard deviation of the bearing")


@record
class RobotPercept:
    """Robots seen in this frame."""

    robots: list[SeenRobot] = records("robots seen")


# ============================================================================= world model ===


@record
class RobotPose:
    """The robot's belief of its own field pose."""

    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    theta: float = quantity(0.0, "rad", "heading")
    covariance: list[float] = numbers(9, "mm^2, mm*rad, rad^2", "3x3 row-major covariance of x, y, theta")
    valid: bool = flag(False, "the estimate is usable")
    models: int = integer(1, "", "number of hypotheses behind the estimate")


@record
class BallModel:
    """The robot's belief of the ball."""

    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    vx: float = quantity(0.0, "mm/s", "field velocity x")
    vy: float = quantity(0.0, "mm/s", "field velocity y")
    rel_x: float = quantity(0.0, "mm", "robot-relative x")
    rel_y: float = quantity(0.0, "mm", "robot-relative y")
    covariance: list[float] = numbers(4, "mm^2", "2x2 row-major covariance of x, y")
    age: float = quantity(1e9, "s", "time since the ball was last seen by this robot")
    valid: bool = flag(False, "the estimate is usable")


@record
class OpponentModel:
    """Opponents the robot believes are on the field."""

    opponents: list[TrackedRobot] = records("one entry per tracked opponent")


# =============================================================================== behaviour ===


@record
class MotionRequest:
    """What behaviour asks of motion."""

    walk_vx: float = quantity(0.0, "mm/s", "forward walk speed")
    walk_vy: float = quantity(0.0, "mm/s", "sideways walk speed (left positive)")
    walk_omega: float = quantity(0.0, "rad/s", "turn rate")
    kick: bool = flag(False, "start a kick this frame")
    kick_leg: KickLeg = text("", "left, right or empty to let motion choose")
    kick_heading: float = quantity(0.0, "rad", "desired ball direction, robot-relative")
    kick_distance: float = quantity(0.0, "mm", "desired kick distance")
    head_yaw: float = quantity(0.0, "rad", "head yaw target")
    head_pitch: float = quantity(0.0, "rad", "head pitch target")
    camera: Camera = text("top", "top or bottom camera")
    stand: bool = flag(True, "stand still (ignore walk speeds)")
    # fields added later go last: other protobuf readers number the fields of a log's schema in order
    kick_fast: bool = flag(False, "the fast kick (short wind-up: the ball moves after about 0.5 s instead of 1.4 s)")


@record
class TeamBallModel:
    """The ball the team believes in: the robot's own estimate while it is fresh, else the best
    recent estimate a teammate shared (report section 4.3)."""

    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    vx: float = quantity(0.0, "mm/s", "field velocity x")
    vy: float = quantity(0.0, "mm/s", "field velocity y")
    rel_x: float = quantity(0.0, "mm", "robot-relative x")
    rel_y: float = quantity(0.0, "mm", "robot-relative y")
    age: float = quantity(1e9, "s", "time since the source last saw the ball (sending delay included)")
    source: str = text("none", "what the estimate rests on: own, teammate or none")
    source_player: int = integer(0, "", "teammate whose estimate is used (0 for own or none)")
    valid: bool = flag(False, "the estimate is usable")


@record
class KickOption:
    """One of the report's Table 4 kicks, evaluated against the kick region (Algorithm 2)."""

    name: str = text("", "kick name, e.g. long_straight, large_gap")
    distance: float = quantity(0.0, "mm", "intended kick distance")
    heading: float = quantity(0.0, "rad", "intended ball direction in the field frame")
    end_x: float = quantity(0.0, "mm", "predicted ball rest point, field x")
    end_y: float = quantity(0.0, "mm", "predicted ball rest point, field y")
    valid: bool = flag(False, "both heading-error extremes end in the kick region")
    reason: str = text("", "why the kick is invalid (region part or opponent), empty when valid")


@record
class BehaviourTrace:
    """The task tree run this frame: one line per task with its state (the report's behaviour log),
    the role, and at the ball the kick region's verdict on every kick and the one chosen."""

    lines: list[str] = records("indented task calls with their state variables")
    role: Role = text("", "role chosen: keeper, chaser, supporter, defender")
    role_reason: str = text("", "why: estimated times to the ball of the team, who claimed what")
    ball_source: str = text("", "the ball the decisions rest on: own, teammate N, none")
    kicks: list[KickOption] = records("the kicks evaluated this frame, in the order they were checked")
    kick_choice: str = text("", "the kick taken this frame, empty for none")
    kick_reason: str = text("", "why this kick (first valid in order, fallback, dribble)")


ALL_BLOCKS: tuple[type, ...] = (
    FrameInfo,
    RobotIdentity,
    SensorReadings,
    GroundTruth,
    GameState,
    TeamMessagesIn,
    BallPercept,
    GoalPercept,
    FieldFeaturePercept,
    RobotPercept,
    RobotPose,
    BallModel,
    OpponentModel,
    MotionRequest,
    TeamBallModel,
    BehaviourTrace,
    MotionCommand,
    TeamMessageOut,
)
"""Every memory block type, in documentation order."""
