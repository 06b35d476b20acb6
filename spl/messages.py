"""Records that cross a process or package boundary.

What the field server senses for a robot (`SensorReadings`) and the command it carries out
(`MotionCommand`), the true world (`GroundTruth`, `RobotState`), the referee's game state
(`GameState`, `TeamInfo`) and what teammates tell each other (`TeamMessageOut`, `TeamMessageIn`,
`TeamMessagesIn`, `TrackedRobot`). They are memory blocks of an agent as well (`agent.memory.blocks`
lists them with the others); they live here because the field server, the game controller, team
communication and the logs use them too and import nothing of the agent.

Robot-relative coordinates: x forward, y left, from the point on the ground below the torso, in mm;
angles in radians, counter-clockwise positive. Field coordinates: see `spl.field`.
"""

from __future__ import annotations

from spl.enums import Camera, GameStateName, KickLeg, Penalty, Role, TeamColour
from spl.records import flag, integer, numbers, quantity, record, records, text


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

    team: TeamColour = text("blue", "team colour")
    player: int = integer(1, "", "player number")
    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    theta: float = quantity(0.0, "rad", "heading")
    head_yaw: float = quantity(0.0, "rad", "head yaw joint")
    head_pitch: float = quantity(0.0, "rad", "head pitch joint")
    fallen: bool = flag(False, "lying on the ground")
    penalized: bool = flag(False, "removed from play by the referee")
    active: bool = flag(True, "the robot's process is running")
    camera: Camera = text("top", "camera the robot streams: top or bottom (as last commanded)")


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

    team: TeamColour = text("blue", "team colour: blue or red")
    team_number: int = integer(0, "", "GameController team number")
    score: int = integer(0, "goals", "goals scored")
    goal_colour: str = text("blue", "colour of the goal this team defends")
    penalties: list[Penalty] = records("penalty code per player 1..N (0 none)")
    secs_till_unpenalised: list[int] = records("seconds left per player penalty")
    message_budget: int = integer(0, "messages", "team messages the team may still send this game (GameController)")

    def penalized(self, player: int) -> bool:
        """Whether the game controller has `player` (1..N) penalized."""
        return 0 < player <= len(self.penalties) and self.penalties[player - 1] != 0

    def penalized_players(self) -> list[int]:
        """The numbers of the players the game controller has penalized."""
        return [n for n, code in enumerate(self.penalties, 1) if code != 0]


@record
class GameState:
    """The referee's game state, as last received from the game controller."""

    state: GameStateName = text("initial", "initial, ready, set, playing, finished")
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
class MotionCommand:
    """The command sent to the robot's body this tick."""

    tick: int = integer(0, "tick", "tick this command answers")
    walk_vx: float = quantity(0.0, "mm/s", "forward walk speed")
    walk_vy: float = quantity(0.0, "mm/s", "sideways walk speed")
    walk_omega: float = quantity(0.0, "rad/s", "turn rate")
    joint_targets: list[float] = numbers(0, "rad", "joint position targets, ordered as spl.nao.JOINT_NAMES (empty: hold)")
    kick_active: bool = flag(False, "a kick is being executed")
    camera: Camera = text("top", "camera to stream: top or bottom")
    kick_strike: bool = flag(False, "light motion only: the kicking foot meets the ball this frame (the light world kicks it)")
    kick_leg: KickLeg = text("", "light motion only: the kicking leg, left or right")
    kick_heading: float = quantity(0.0, "rad", "light motion only: requested ball direction, robot-relative")
    kick_distance: float = quantity(0.0, "mm", "light motion only: requested kick distance")
    kick_fast: bool = flag(False, "light motion only: the striking kick is the fast kick (its own measured spread)")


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
    role: Role = text("", "sender's role")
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
    role: Role = text("", "role")
    fallen: bool = flag(False, "fallen")
    penalized: bool = flag(False, "penalized")
