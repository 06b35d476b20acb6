"""The simulated field: PyBullet world with the carpet, goals, ball and robots.

Physics model (chosen by measurement, see ARCHITECTURE.md): each robot's torso is held upright
by a force-limited constraint that is moved by the walk model every step, so robots push the
ball and block each other with bounded force instead of passing through; the legs, arms and head
are driven by position motors to the joint targets the agent's motion module sends, so legs swing
and a kicking foot strikes the ball with its real velocity. Feet and tibias collide with the ball
and with other robots but not with the carpet (the walk model carries the weight).

Units at this boundary: mm, rad, s (PyBullet works in metres internally).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import contextlib
import os
import sys

import numpy as np


@contextlib.contextmanager
def quiet_stdout():
    """PyBullet prints banners on the process's stdout from C; keep stdout clean for JSON output."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


with quiet_stdout():
    import pybullet
    from pybullet_utils import bullet_client

from spl.messages import GroundTruth, RobotState, SensorReadings
from field_server.referee import RefereeObservation, RobotObservation
from field_server.robot_model import urdf_path
from spl.field import SPL_2011, FieldGeometry
from spl.geometry import wrap_angle
from spl.nao import JOINT_LIMITS, JOINT_NAMES, STAND_TORSO_HEIGHT, stand_posture
from field_server.body_model import (  # noqa: F401 - TICK_SECONDS and WalkNoise are part of this module's interface
    BALL_RESTITUTION,
    BALL_ROLLING_FRICTION,
    BASE_MAX_FORCE,
    POST_RESTITUTION,
    ROBOT_RESTITUTION,
    MAX_TARGET_LAG,
    TICK_SECONDS,
    BalanceRule,
    PushHistory,
    WalkNoise,
    accelerate,
    clamp as _clamp,
    executed_speeds,
    integrate_odometry,
    limit_command,
)

class BoundClient:
    """A PyBullet client whose functions are bound to its physics server once: `BulletClient`
    makes a new partial on every attribute access (a lookup through `__getattr__` and
    `inspect.isbuiltin` per call); this keeps the first one."""

    def __init__(self, client: bullet_client.BulletClient):
        self._client = client

    def __getattr__(self, name: str):
        value = getattr(self._client, name)
        setattr(self, name, value)
        return value


_JOINT_RANGES = [JOINT_LIMITS[n] for n in JOINT_NAMES]
"""(lo, hi) rad of each joint, in joint order (the clamp of `set_command`, written out)."""

LYING_TORSO_HEIGHT = 0.06
"""m: torso centre above the carpet when the robot lies on it."""


@dataclass
class PhysicsSettings:
    substeps: int = 1
    """Physics steps per 10 ms tick."""
    solver_iterations: int = 10
    base_max_force: float = BASE_MAX_FORCE
    """N: force limit of the constraint carrying each torso (bounds pushing)."""
    joint_force: float = 30.0
    """N*m: position-motor force limit of the joints."""
    joint_max_velocity: float = 12.0
    """rad/s: joint speed limit of the position motors."""
    ball_rolling_friction: float = BALL_ROLLING_FRICTION
    ball_lateral_friction: float = 0.6
    ball_restitution: float = BALL_RESTITUTION
    ball_linear_damping: float = 0.0
    ball_angular_damping: float = 0.0
    balance: BalanceRule = field(default_factory=BalanceRule)
    """Falls from sustained pushing (shared with the light world)."""


@dataclass
class SimRobot:
    team: str
    player: int
    body: int
    constraint: int
    noise: WalkNoise
    vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Walk speeds being executed (vx mm/s, vy mm/s, omega rad/s), after acceleration limits."""
    command: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    joint_targets: list[float] = field(default_factory=stand_posture)
    odometry: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    kick_active: bool = False
    camera: str = "top"
    """camera streamed, as last commanded"""
    penalized: bool = False
    active: bool = True
    fallen: bool = False
    yaw: float = 0.0
    """Heading the walk is carrying the torso to (rad)."""
    target: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """Position the walk is carrying the torso to (m, PyBullet units)."""
    push_load: float = 0.0
    """N*s of accumulated push beyond the balance limit."""
    fall_time: float = 0.0
    """s since the robot fell (while fallen)."""
    fall_pitch: float = 0.0
    """rad: +pi/2 fell forwards, -pi/2 backwards."""
    falls: int = 0
    push_force: float = 0.0
    """N: horizontal force the torso constraint applied on the last step (the walk's load)."""
    pushed: PushHistory = field(default_factory=PushHistory, repr=False, compare=False)
    """Robots pressing on this one while its balance load builds up (the cause of a fall)."""

    @property
    def key(self) -> str:
        return f"{self.team}-{self.player}"


class FieldWorld:
    """The PyBullet world of one match."""

    def __init__(self, rng: np.random.Generator, geometry: FieldGeometry = SPL_2011, settings: PhysicsSettings | None = None):
        self.geometry = geometry
        self.settings = settings or PhysicsSettings()
        self.rng = rng
        with quiet_stdout():
            self.p = BoundClient(bullet_client.BulletClient(connection_mode=pybullet.DIRECT))
        p = self.p
        p.setGravity(0, 0, -9.81)
        p.setPhysicsEngineParameter(
            fixedTimeStep=TICK_SECONDS / self.settings.substeps,
            numSolverIterations=self.settings.solver_iterations,
            deterministicOverlappingPairs=1,
        )
        self.robots: dict[str, SimRobot] = {}
        self._joint_ids = list(range(len(JOINT_NAMES)))
        self._lying_posture = [0.0] * len(JOINT_NAMES)
        self._joint_forces = [self.settings.joint_force] * len(JOINT_NAMES)
        self._joint_gains = [0.3] * len(JOINT_NAMES)
        self._head_joints = [0, 1]
        self._stand_z = STAND_TORSO_HEIGHT / 1000.0 + 0.002
        self._max_lag = MAX_TARGET_LAG / 1000.0
        self._half_l = self.geometry.carpet_length / 2000.0 + 1.5
        self._half_w = self.geometry.carpet_width / 2000.0 + 1.5
        self._build_field()
        self.ball = self._build_ball()
        self.sim_time = 0.0
        self.ball_frozen_at: tuple[float, float] | None = None
        self.fall_events: list[tuple[float, str, str]] = []
        """(s, fallen robot's key, key of the robot that pressed on it most or "") per fall."""

    # ---- construction -------------------------------------------------------------------
    def _static_box(self, half: tuple[float, float, float], pos: tuple[float, float, float], rgba) -> int:
        p = self.p
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
        return p.createMultiBody(0, col, vis, basePosition=pos)

    def _build_field(self) -> None:
        p, g = self.p, self.geometry
        col = p.createCollisionShape(p.GEOM_PLANE)
        self.carpet = p.createMultiBody(0, col, -1, basePosition=(0, 0, 0))
        p.changeDynamics(self.carpet, -1, lateralFriction=0.8, rollingFriction=0.0, restitution=0.3)
        for colour in ("yellow", "blue"):
            rgba = (0.95, 0.85, 0.1, 1) if colour == "yellow" else (0.1, 0.3, 0.95, 1)
            sign = 1.0 if colour == "yellow" else -1.0
            r = g.goal_post_radius / 1000.0
            h = g.goal_height / 1000.0
            for post in g.posts_of(colour):
                c = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h)
                v = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=h, rgbaColor=rgba)
                b = p.createMultiBody(0, c, v, basePosition=(post.x / 1000.0, post.y / 1000.0, h / 2))
                p.changeDynamics(b, -1, restitution=POST_RESTITUTION)
            gx = (g.half_length + g.goal_post_radius) / 1000.0 * sign
            hw = g.goal_width / 2000.0
            depth = g.goal_depth / 1000.0
            self._static_box((r, hw, r), (gx, 0, h), rgba)  # crossbar
            net = (0.5, 0.5, 0.5, 1)
            back = gx + sign * depth
            self._static_box((0.01, hw, h / 2), (back, 0, h / 2), net)
            for sy in (1, -1):
                self._static_box((depth / 2, 0.01, h / 2), (gx + sign * depth / 2, sy * hw, h / 2), net)

    def _build_ball(self) -> int:
        p, g, s = self.p, self.geometry, self.settings
        r = g.ball_radius / 1000.0
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=r)
        vis = p.createVisualShape(p.GEOM_SPHERE, radius=r, rgbaColor=(1.0, 0.45, 0.0, 1))
        ball = p.createMultiBody(g.ball_mass, col, vis, basePosition=(0, 0, r))
        p.changeDynamics(
            ball, -1,
            rollingFriction=s.ball_rolling_friction, spinningFriction=0.0005,
            lateralFriction=s.ball_lateral_friction, restitution=s.ball_restitution,
            linearDamping=s.ball_linear_damping, angularDamping=s.ball_angular_damping,
        )
        return ball

    def add_robot(self, team: str, player: int, x: float, y: float, theta: float, noise: WalkNoise | None = None) -> SimRobot:
        p = self.p
        z = STAND_TORSO_HEIGHT / 1000.0 + 0.002
        orn = p.getQuaternionFromEuler((0, 0, theta))
        body = p.loadURDF(urdf_path(team), basePosition=(x / 1000.0, y / 1000.0, z), baseOrientation=orn, flags=p.URDF_USE_INERTIA_FROM_FILE)
        assert p.getNumJoints(body) == len(JOINT_NAMES)
        for j in range(p.getNumJoints(body)):
            name = p.getJointInfo(body, j)[1].decode()
            assert name == JOINT_NAMES[j], (name, JOINT_NAMES[j])
            p.changeDynamics(body, j, lateralFriction=0.6, restitution=ROBOT_RESTITUTION)
        p.setCollisionFilterPair(body, self.carpet, -1, -1, 0)
        for j in range(p.getNumJoints(body)):
            p.setCollisionFilterPair(body, self.carpet, j, -1, 0)
        for j, q in enumerate(stand_posture()):
            p.resetJointState(body, j, q)
        cid = p.createConstraint(body, -1, -1, -1, p.JOINT_FIXED, (0, 0, 0), (0, 0, 0), (x / 1000.0, y / 1000.0, z), childFrameOrientation=orn)
        p.changeConstraint(cid, maxForce=self.settings.base_max_force)
        robot = SimRobot(team, player, body, cid, noise or WalkNoise(), yaw=theta, target=[x / 1000.0, y / 1000.0])
        self.robots[robot.key] = robot
        return robot

    # ---- commands -------------------------------------------------------------------------
    def set_command(self, key: str, vx: float, vy: float, omega: float, joint_targets: list[float] | None, kick_active: bool,
                    camera: str = "top") -> None:
        r = self.robots[key]
        r.command[:] = limit_command(vx, vy, omega)
        if joint_targets is not None and len(joint_targets) == len(JOINT_NAMES):
            r.joint_targets = [lo if q < lo else hi if q > hi else q for q, (lo, hi) in zip(joint_targets, _JOINT_RANGES)]
        r.kick_active = kick_active
        r.camera = camera

    def stop_robot(self, key: str) -> None:
        r = self.robots[key]
        r.command[:] = (0.0, 0.0, 0.0)
        r.vel[:] = (0.0, 0.0, 0.0)

    def place_robot(self, key: str, x: float, y: float, theta: float) -> None:
        r = self.robots[key]
        p = self.p
        z = STAND_TORSO_HEIGHT / 1000.0 + 0.002
        orn = p.getQuaternionFromEuler((0, 0, theta))
        p.resetBasePositionAndOrientation(r.body, (x / 1000.0, y / 1000.0, z), orn)
        p.resetBaseVelocity(r.body, (0, 0, 0), (0, 0, 0))
        p.changeConstraint(r.constraint, (x / 1000.0, y / 1000.0, z), jointChildFrameOrientation=orn, maxForce=self.settings.base_max_force)
        r.yaw = theta
        r.target[:] = (x / 1000.0, y / 1000.0)
        r.vel[:] = (0.0, 0.0, 0.0)
        r.fallen = False  # the referee puts robots down standing
        r.push_load = 0.0
        r.pushed.clear()

    def remove_robot_from_field(self, key: str) -> None:
        """Move a robot off the carpet (a penalized or crashed robot), out of play."""
        r = self.robots[key]
        idx = int(r.player) + (0 if r.team == "blue" else 4)
        self.place_robot(key, -3000.0 + idx * 700.0, self.geometry.carpet_width / 2 + 800.0, -math.pi / 2)
        self.stop_robot(key)

    def place_ball(self, x: float, y: float) -> None:
        r = self.geometry.ball_radius / 1000.0
        self.p.resetBasePositionAndOrientation(self.ball, (x / 1000.0, y / 1000.0, r), (0, 0, 0, 1))
        self.p.resetBaseVelocity(self.ball, (0, 0, 0), (0, 0, 0))

    def freeze_ball(self, at: tuple[float, float] | None) -> None:
        """Hold the ball at a spot (ready/set: nobody may move it), or release it with None."""
        self.ball_frozen_at = at
        if at is not None:
            self.place_ball(*at)

    # ---- stepping -------------------------------------------------------------------------
    def _accelerate(self, r: SimRobot, dt: float) -> bool:
        """The executed walk speeds after this tick's acceleration limits; True when moving."""
        target = r.command if not (r.kick_active or r.fallen or r.penalized) else (0.0, 0.0, 0.0)
        return accelerate(r.vel, target, dt)

    def _walk(self, r: SimRobot, dt: float, z: list[float] | None) -> None:
        """Noise (`z`: six standard normals of a moving robot, the executed speeds' then the
        odometry's; None when it stands), and the constraint target for this tick."""
        p = self.p
        n = r.noise
        ex, ey, eo = executed_speeds(r.vel, n, z)
        if z is not None:
            integrate_odometry(r.odometry, r.vel, n, z[3:], dt)
        pos, _ = p.getBasePositionAndOrientation(r.body)
        yaw = r.yaw + eo * dt
        c, s = math.cos(yaw), math.sin(yaw)
        tx = r.target[0] + (c * ex - s * ey) * dt / 1000.0
        ty = r.target[1] + (s * ex + c * ey) * dt / 1000.0
        # a blocked robot does not wind up: the target stays within a few cm of the torso
        dx, dy = tx - pos[0], ty - pos[1]
        lag = math.hypot(dx, dy)
        max_lag = self._max_lag
        if lag > max_lag:
            tx, ty = pos[0] + dx * max_lag / lag, pos[1] + dy * max_lag / lag
        half_l, half_w = self._half_l, self._half_w
        r.target[:] = (_clamp(tx, -half_l, half_l), _clamp(ty, -half_w, half_w))
        r.yaw = wrap_angle(yaw)
        z = self._stand_z
        pitch = 0.0
        if r.fallen:
            # lying: torso flat on the carpet; getting up: back to standing over the get-up time
            st = self.settings.balance
            up = _clamp((r.fall_time - st.lying_seconds) / st.getup_seconds, 0.0, 1.0)
            fall = _clamp(r.fall_time / 0.5, 0.0, 1.0) * (1.0 - up)
            pitch = r.fall_pitch * fall
            z = LYING_TORSO_HEIGHT + (z - LYING_TORSO_HEIGHT) * (1.0 - fall)
        p.changeConstraint(r.constraint, (r.target[0], r.target[1], z), jointChildFrameOrientation=p.getQuaternionFromEuler((0, pitch, r.yaw)), maxForce=self.settings.base_max_force)

    def _balance(self, r: SimRobot, dt: float) -> None:
        """Falls: a torso pushed hard for long enough goes down; a fallen robot gets up again."""
        rule = self.settings.balance
        if r.fallen:
            r.push_force = 0.0
            r.fall_time += dt
            if r.fall_time >= rule.down_seconds:
                r.fallen = False
                r.push_load = 0.0
            return
        fx, fy = self.p.getConstraintState(r.constraint)[:2]
        force = math.hypot(fx, fy)
        r.push_force = force
        if force > rule.force:
            r.pushed.add(self._robots_touching(r), (force - rule.force) * dt)
        r.push_load, falls = rule.accumulate(r.push_load, force, dt)
        if r.push_load == 0.0:
            r.pushed.clear()
        if falls:
            self.fall_events.append((round(self.sim_time + dt, 3), r.key, r.pushed.cause()))
            r.pushed.clear()
            r.fallen = True
            r.falls += 1
            r.fall_time = 0.0
            r.vel[:] = (0.0, 0.0, 0.0)
            r.kick_active = False
            # the constraint pulls against the push: the robot falls the way it is pushed
            c, s = math.cos(r.yaw), math.sin(r.yaw)
            along = -(c * fx + s * fy)
            r.fall_pitch = math.pi / 2 if along >= 0 else -math.pi / 2

    def _robots_touching(self, r: SimRobot) -> list[tuple[str, float]]:
        """Robots on the field in contact with `r` now and their normal forces (N), summed over contact points."""
        keys = {o.body: o.key for o in self.robots.values() if o.active and o is not r}
        out: dict[str, float] = {}
        for c in self.p.getContactPoints(bodyA=r.body):
            other = keys.get(c[2])
            if other is not None:
                out[other] = out.get(other, 0.0) + max(c[9], 1e-3)
        return list(out.items())

    def step(self) -> None:
        """Advance one 10 ms tick."""
        p, s = self.p, self.settings
        dt = TICK_SECONDS
        active = [r for r in self.robots.values() if r.active]
        moving = [self._accelerate(r, dt) for r in active]
        # the walk noise of every moving robot in one draw: six normals each, in robot order (the
        # values of one draw of three for the speeds and one for the odometry, robot after robot)
        count = sum(moving)
        noise = self.rng.normal(0, 1, 6 * count).tolist() if count else []
        at = 0
        for r, moves in zip(active, moving):
            if moves:
                self._walk(r, dt, noise[at:at + 6])
                at += 6
            else:
                self._walk(r, dt, None)
            p.setJointMotorControlArray(
                r.body, self._joint_ids, p.POSITION_CONTROL,
                targetPositions=self._lying_posture if r.fallen else r.joint_targets,
                forces=self._joint_forces,
                positionGains=self._joint_gains,
            )
        if self.ball_frozen_at is not None:
            self.place_ball(*self.ball_frozen_at)
        for _ in range(s.substeps):
            p.stepSimulation()
        for r in self.robots.values():
            if r.active:
                self._balance(r, dt)
        self.sim_time += dt

    # ---- reading ----------------------------------------------------------------------------
    def ball_state(self) -> tuple[float, float, float, float]:
        pos, _ = self.p.getBasePositionAndOrientation(self.ball)
        vel, _ = self.p.getBaseVelocity(self.ball)
        return pos[0] * 1000.0, pos[1] * 1000.0, vel[0] * 1000.0, vel[1] * 1000.0

    def ball_touchers(self) -> list[str]:
        """Robots on the field whose bodies touch the ball now (keys)."""
        keys = {r.body: r.key for r in self.robots.values() if r.active}
        return [keys[c[2]] for c in self.p.getContactPoints(bodyA=self.ball) if c[2] in keys]

    def robot_contacts(self) -> list[tuple[str, str]]:
        """Pairs of robots on the field whose bodies touch now (keys)."""
        keys = {r.body: r.key for r in self.robots.values() if r.active}
        pairs = set()
        for r in self.robots.values():
            if not r.active:
                continue
            for c in self.p.getContactPoints(bodyA=r.body):
                other = keys.get(c[2])
                if other is not None and other != r.key:
                    pairs.add(tuple(sorted((r.key, other))))
        return sorted(pairs)

    def robot_pose(self, key: str) -> tuple[float, float, float]:
        r = self.robots[key]
        pos, orn = self.p.getBasePositionAndOrientation(r.body)
        yaw = self.p.getEulerFromQuaternion(orn)[2]
        return pos[0] * 1000.0, pos[1] * 1000.0, yaw

    def sensors(self, key: str) -> SensorReadings:
        """What the robot's own sensors report (no field pose)."""
        return self.sensors_of([key])[0]

    def sensors_of(self, keys: list[str]) -> list[SensorReadings]:
        """`sensors(key)` of each robot in `keys`, in that order, with the noise of all of them drawn
        at once: per robot five normals (IMU, gyro) then one per joint, the values and order of one
        `sensors` call after the other."""
        p = self.p
        joints = self._joint_ids
        per_robot = 5 + len(joints)
        noise = self.rng.normal(0, 1, per_robot * len(keys)).tolist()  # Python floats: no numpy scalars to encode
        out = []
        at = 0
        for key in keys:
            r = self.robots[key]
            body = r.body
            states = p.getJointStates(body, joints)
            _, orn = p.getBasePositionAndOrientation(body)
            roll, pitch, _ = p.getEulerFromQuaternion(orn)
            _, ang = p.getBaseVelocity(body)
            n = noise[at:at + 5]
            odometry = r.odometry
            out.append(SensorReadings(
                joint_angles=[s[0] + 0.001 * k for s, k in zip(states, noise[at + 5:at + per_robot])],
                imu_roll=roll + 0.002 * n[0],
                imu_pitch=pitch + 0.002 * n[1],
                gyro_x=ang[0] + 0.01 * n[2],
                gyro_y=ang[1] + 0.01 * n[3],
                gyro_z=ang[2] + 0.01 * n[4],
                foot_contact_left=not r.fallen,
                foot_contact_right=not r.fallen,
                odometry_x=odometry[0],
                odometry_y=odometry[1],
                odometry_theta=odometry[2],
                torso_height=STAND_TORSO_HEIGHT,
                kick_active=r.kick_active,
                fallen=r.fallen,
            ))
            at += per_robot
        return out

    def referee_observation(self, state: str, defended_goal: dict[str, str]) -> RefereeObservation:
        """What the penalty rules look at on this tick (see field_server.referee)."""
        p = self.p
        robots = []
        for r in self.robots.values():
            pos, orn = p.getBasePositionAndOrientation(r.body)
            lin, ang = p.getBaseVelocity(r.body)
            yaw = p.getEulerFromQuaternion(orn)[2]
            c, s = math.cos(r.yaw), math.sin(r.yaw)
            robots.append(RobotObservation(
                team=r.team, player=r.player, x=pos[0] * 1000.0, y=pos[1] * 1000.0, theta=yaw, vx=lin[0] * 1000.0, vy=lin[1] * 1000.0,
                walk_vx=c * r.vel[0] - s * r.vel[1], walk_vy=s * r.vel[0] + c * r.vel[1], omega=ang[2], push_force=r.push_force,
                fallen=r.fallen, getting_up=r.fallen and r.fall_time >= self.settings.balance.lying_seconds, kicking=r.kick_active,
                penalized=r.penalized, active=r.active, falls=r.falls,
            ))
        bx, by, bvx, bvy = self.ball_state()
        return RefereeObservation(sim_time=self.sim_time, state=state, ball_x=bx, ball_y=by, ball_vx=bvx, ball_vy=bvy, robots=robots,
                                  contacts=self.robot_contacts(), ball_contacts=sorted(set(self.ball_touchers())), defended_goal=defended_goal)

    def truth(self) -> GroundTruth:
        bx, by, bvx, bvy = self.ball_state()
        robots = []
        p = self.p
        head = self._head_joints
        for r in self.robots.values():
            pos, orn = p.getBasePositionAndOrientation(r.body)
            head_yaw, head_pitch = p.getJointStates(r.body, head)
            robots.append(RobotState(
                team=r.team, player=r.player, x=pos[0] * 1000.0, y=pos[1] * 1000.0, theta=p.getEulerFromQuaternion(orn)[2],
                head_yaw=head_yaw[0], head_pitch=head_pitch[0],
                fallen=r.fallen, penalized=r.penalized, active=r.active, camera=r.camera,
            ))
        return GroundTruth(sim_time=self.sim_time, ball_x=bx, ball_y=by, ball_vx=bvx, ball_vy=bvy, robots=robots)

    def close(self) -> None:
        try:
            self.p.disconnect()
        except pybullet.error:
            pass
