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
"""

from __future__ import annotations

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

    team: str = text("blue", "team colour: blue or red")
    player: int = integer(1, "", "player number 1..4 (1 is the keeper)")
    team_number: int = integer(0, "", "GameController team number")


@record
class SensorReadings:
    """What the robot's own sensors report this tick (never its true field pose).

    Joint lists are ordered as `spl.nao.JOINT_NAMES`.
    """

    joint_angles: list[float] = numbers(0, "rad", "measured joint angles, ordered as spl.nao.JOINT_NAMES")
    imu_roll: float = quantity(0.0, "rad", "torso roll from the inertial unit")
    imu_pitch: float = quantity(0.0, "rad", "torso pitch from the inertial unit")
    gyro_x: float = quantity(0.0, "rad/s", "angular rate about the torso x axis")
    gyro_y: float = quantity(0.0, "rad/s", "angular rate about the torso y axis")
    gyro_z: float = quantity(0.0, "rad/s", "angular rate about the torso z axis")
    acc_x: float = quantity(0.0, "m/s^2", "accelerometer x")
    acc_y: float = quantity(0.0, "m/s^2", "accelerometer y")
    acc_z: float = quantity(9.81, "m/s^2", "accelerometer z")
    foot_contact_left: bool = flag(True, "left foot touches the ground")
    foot_contact_right: bool = flag(True, "right foot touches the ground")
    odometry_x: float = quantity(0.0, "mm", "accumulated walk odometry, x in the odometry frame")
    odometry_y: float = quantity(0.0, "mm", "accumulated walk odometry, y in the odometry frame")
    odometry_theta: float = quantity(0.0, "rad", "accumulated walk odometry heading")
    torso_height: float = quantity(0.0, "mm", "torso origin above the ground, from leg kinematics")
    kick_active: bool = flag(False, "the motion engine is executing a kick")
    fallen: bool = flag(False, "the robot lies on the ground")


@record
class RobotState:
    """True state of one robot (ground truth, simulation only)."""

    team: str = text("blue", "team colour")
    player: int = integer(1, "", "player number")
    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    theta: float = quantity(0.0, "rad", "heading")
    head_yaw: float = quantity(0.0, "rad", "head yaw joint")
    head_pitch: float = quantity(0.0, "rad", "head pitch joint")
    fallen: bool = flag(False, "lying on the ground")
    penalized: bool = flag(False, "removed from play by the referee")
    active: bool = flag(True, "the robot's process is running")


@record
class GroundTruth:
    """The true world (simulation only; read by oracle and ground-truth providers, never behaviour)."""

    sim_time: float = quantity(0.0, "s", "simulated time")
    ball_x: float = quantity(0.0, "mm", "ball field x")
    ball_y: float = quantity(0.0, "mm", "ball field y")
    ball_vx: float = quantity(0.0, "mm/s", "ball velocity x")
    ball_vy: float = quantity(0.0, "mm/s", "ball velocity y")
    robots: list[RobotState] = records("every robot on the field")


@record
class TeamInfo:
    """One team's entry in the game state."""

    team: str = text("blue", "team colour: blue or red")
    team_number: int = integer(0, "", "GameController team number")
    score: int = integer(0, "goals", "goals scored")
    goal_colour: str = text("blue", "colour of the goal this team defends")
    penalties: list[int] = records("penalty code per player 1..N (0 none)")
    secs_till_unpenalised: list[int] = records("seconds left per player penalty")


@record
class GameState:
    """The referee's game state, as last received from the game controller."""

    state: str = text("initial", "initial, ready, set, playing, finished")
    first_half: bool = flag(True, "true in the first half")
    kicking_team: str = text("", "team with the kick-off or the set play, empty for none")
    secs_remaining: float = quantity(0.0, "s", "time left in the half")
    secondary_time: float = quantity(0.0, "s", "time left in a secondary count-down (ready)")
    teams: list[TeamInfo] = records("both teams")
    sequence: int = integer(0, "", "game controller message sequence number")
    received_tick: int = integer(-1, "tick", "tick at which this state was received")

    def team_info(self, team: str) -> TeamInfo:
        for t in self.teams:
            if t.team == team:
                return t
        return TeamInfo(team=team)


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
class TrackedRobot:
    """One tracked robot (field frame)."""

    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    vx: float = quantity(0.0, "mm/s", "field velocity x")
    vy: float = quantity(0.0, "mm/s", "field velocity y")
    covariance: list[float] = numbers(16, "mm^2, mm^2/s, mm^2/s^2", "4x4 row-major covariance")
    age: float = quantity(0.0, "s", "time since last update")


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
    kick_leg: str = text("", "left, right or empty to let motion choose")
    kick_heading: float = quantity(0.0, "rad", "desired ball direction, robot-relative")
    kick_distance: float = quantity(0.0, "mm", "desired kick distance")
    head_yaw: float = quantity(0.0, "rad", "head yaw target")
    head_pitch: float = quantity(0.0, "rad", "head pitch target")
    camera: str = text("top", "top or bottom camera")
    stand: bool = flag(True, "stand still (ignore walk speeds)")


@record
class BehaviourTrace:
    """The task tree run this frame: one line per task with its state (the report's behaviour log)."""

    lines: list[str] = records("indented task calls with their state variables")
    role: str = text("", "role chosen: keeper, chaser, supporter, defender")


# ================================================================================= motion ===


@record
class MotionCommand:
    """The command sent to the robot's body this tick."""

    tick: int = integer(0, "tick", "tick this command answers")
    walk_vx: float = quantity(0.0, "mm/s", "forward walk speed")
    walk_vy: float = quantity(0.0, "mm/s", "sideways walk speed")
    walk_omega: float = quantity(0.0, "rad/s", "turn rate")
    joint_targets: list[float] = numbers(0, "rad", "joint position targets, ordered as spl.nao.JOINT_NAMES (empty: hold)")
    kick_active: bool = flag(False, "a kick is being executed")
    camera: str = text("top", "camera to stream: top or bottom")


@record
class TeamMessageIn:
    """One message received from a teammate (decoded)."""

    player: int = integer(0, "", "sender player number")
    sequence: int = integer(0, "", "sender sequence number")
    sent_time: float = quantity(0.0, "s", "simulated send time")
    received_time: float = quantity(0.0, "s", "simulated receive time")
    x: float = quantity(0.0, "mm", "sender pose x")
    y: float = quantity(0.0, "mm", "sender pose y")
    theta: float = quantity(0.0, "rad", "sender heading")
    pose_sigma: float = quantity(0.0, "mm", "sender position standard deviation")
    ball_x: float = quantity(0.0, "mm", "sender's ball field x")
    ball_y: float = quantity(0.0, "mm", "sender's ball field y")
    ball_vx: float = quantity(0.0, "mm/s", "ball velocity x")
    ball_vy: float = quantity(0.0, "mm/s", "ball velocity y")
    ball_covariance: list[float] = numbers(4, "mm^2", "2x2 ball position covariance")
    ball_age: float = quantity(1e9, "s", "time since the sender saw the ball")
    opponents: list[TrackedRobot] = records("sender's recently updated opponent models")
    role: str = text("", "sender's role")
    fallen: bool = flag(False, "sender is fallen")
    penalized: bool = flag(False, "sender is penalized")


@record
class TeamMessagesIn:
    """Team messages received since the previous frame, and the latest one per teammate."""

    messages: list[TeamMessageIn] = records("messages received this frame")
    latest: list[TeamMessageIn] = records("latest message per teammate (any age)")


@record
class TeamMessageOut:
    """What this robot wants to tell its teammates (the interface decides when to send)."""

    x: float = quantity(0.0, "mm", "pose x")
    y: float = quantity(0.0, "mm", "pose y")
    theta: float = quantity(0.0, "rad", "heading")
    pose_sigma: float = quantity(0.0, "mm", "position standard deviation")
    ball_x: float = quantity(0.0, "mm", "ball field x")
    ball_y: float = quantity(0.0, "mm", "ball field y")
    ball_vx: float = quantity(0.0, "mm/s", "ball velocity x")
    ball_vy: float = quantity(0.0, "mm/s", "ball velocity y")
    ball_covariance: list[float] = numbers(4, "mm^2", "2x2 ball position covariance")
    ball_age: float = quantity(1e9, "s", "time since this robot saw the ball")
    opponents: list[TrackedRobot] = records("recently updated opponent models")
    role: str = text("", "role")
    fallen: bool = flag(False, "fallen")
    penalized: bool = flag(False, "penalized")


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
    BehaviourTrace,
    MotionCommand,
    TeamMessageOut,
)
"""Every memory block type, in documentation order."""
