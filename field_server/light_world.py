"""The light world: the field of the PyBullet world without the physics engine, for headless games.

Robots are discs that walk omnidirectionally with the PyBullet world's walk limits, acceleration,
per-robot systematic error and noise (`field_server.body_model`, shared with `field_server.world`);
the ball is a disc that rolls with the same constant deceleration as the PyBullet ball. Robots
block each other: a robot walking into another does not move it; its walk target runs ahead of it
(up to `MAX_TARGET_LAG`, as in the PyBullet world), which presses both robots with a force up to
`BASE_MAX_FORCE`, and the fall rule of the PyBullet world (`BalanceRule`) turns a sustained push
into a fall, a lie and a get-up. A walking robot pushes the ball, and the ball bounces off robots and
posts; for the ball a robot is a box (its feet and legs, measured against the PyBullet NAO), so a
ball kicked into a robot's front stops there as in PyBullet rather than glancing off a round body.

Kicks: the light world swings no leg. A command with `kick_strike` (the light motion's contact
moment) kicks the ball when it lies in front of the robot's feet, with the kick engine's measured
result (`KickOutcome`, from `tools/sim/data/kick_outcome.json`): the requested distance within the
engine's reach times the engine's strength where the ball lies at the strike (`KickStrength`,
measured over the reach: full near the foot's spot, a third of it at the reach's far edge) plus a
normal relative error, in the requested direction within the leg's range plus the direction error
measured there and a normal one. Without a strength table: the strength at the foot's spot. A fast
kick (`kick_fast`) takes the fast kick's measured median distance and spreads.

The interface mirrors `FieldWorld` where the field server's officiating uses it (placing robots
and the ball, freezing the ball, poses, truth, who touched the ball). Units: mm, rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from field_server.body_model import (
    BALL_RESTITUTION,
    BALL_ROLLING_FRICTION,
    POST_RESTITUTION,
    ROBOT_RESTITUTION,
    bounce,
    BASE_MAX_FORCE,
    MAX_TARGET_LAG,
    TICK_SECONDS,
    BalanceRule,
    PushHistory,
    WalkNoise,
    accelerate,
    ball_rolling_deceleration,
    ball_speed_for_distance,
    clamp,
    executed_speeds,
    integrate_odometry,
    limit_command,
)
from field_server.referee import RefereeObservation, RobotObservation
from spl.field import SPL_2011, FieldGeometry
from spl.geometry import wrap_angle
from spl.kick_reach import KickStrength
from spl.messages import GroundTruth, RobotState, SensorReadings
from spl.nao import JOINT_INDEX, JOINT_NAMES, STAND_TORSO_HEIGHT, stand_posture

HEAD_YAW = JOINT_INDEX["HeadYaw"]
HEAD_PITCH = JOINT_INDEX["HeadPitch"]


@dataclass(frozen=True)
class KickOutcome:
    """What a kick of the kick engine does to the ball (measured in the PyBullet world)."""

    distance_bias: float = 0.0
    """Median relative error of the rolled distance."""
    distance_sigma: float = 0.0
    """Spread (robust standard deviation) of the relative distance error."""
    heading_bias: float = 0.0
    """rad: median direction error."""
    heading_sigma: float = 0.0
    """rad: spread of the direction error."""
    reach: tuple[float, float] = (394.4, 3792.7)
    """mm: shortest and longest distance the engine's interpolation times give."""
    angle_inside: float = math.radians(30.0)
    """rad: largest kick angle to the inside of the kicking leg."""
    angle_outside: float = math.radians(5.0)
    """rad: largest kick angle to the outside."""
    strength: KickStrength | None = None
    """The engine's strength and direction error by ball position; None: `1 + distance_bias` and
    `heading_bias` wherever the ball lies in front of the feet."""
    fast: KickOutcome | None = None
    """The fast kick's figures (`MotionRequest.kick_fast`; its biases and spreads), None: as the full kick."""

    @classmethod
    def from_dict(cls, d: dict, strength: KickStrength | None = None) -> KickOutcome:
        fast = d.get("fast_kick")
        return cls(strength=strength, distance_bias=float(d["distance_bias"]), distance_sigma=float(d["distance_sigma"]),
                   heading_bias=math.radians(float(d["heading_bias_deg"])), heading_sigma=math.radians(float(d["heading_sigma_deg"])),
                   reach=(float(d["reach_mm"][0]), float(d["reach_mm"][1])),
                   angle_inside=math.radians(float(d.get("angle_inside_deg", 30.0))),
                   angle_outside=math.radians(float(d.get("angle_outside_deg", 5.0))),
                   fast=cls(distance_bias=float(fast["distance_bias"]), distance_sigma=float(fast["distance_sigma"]),
                            heading_bias=math.radians(float(fast["heading_bias_deg"])),
                            heading_sigma=math.radians(float(fast["heading_sigma_deg"]))) if fast else None)

    def bounded_heading(self, leg: str, heading: float) -> float:
        if leg == "right":
            return clamp(heading, -self.angle_outside, self.angle_inside)
        return clamp(heading, -self.angle_inside, self.angle_outside)


@dataclass
class LightSettings:
    """The light world's own parameters (what has no PyBullet counterpart to share)."""

    robot_radius: float = 60.0
    """mm: robots are discs of this radius for each other and the posts. Measured against the PyBullet
    world: its legs yield to a push, so a push builds up when the 80 x 110 mm torsos meet, about
    85 mm (front to front) to 130 mm (side by side) between centres."""
    ball_contact_front: float = 108.5
    """mm: the robot's body, for the ball, is the box from `-ball_contact_back` to this (forward, from
    its centre) by `2 * ball_contact_side` wide (the feet and legs). Measured in the PyBullet world
    (a ball rolled at a standing robot stops with its centre 141 mm in front of it, 85 mm behind,
    127 mm beside; one 90 mm off-centre still stops in front, one 100 mm off glances off): a ball
    kicked into a robot's front stops there, as in PyBullet, instead of glancing off a round body."""
    ball_contact_back: float = 52.5
    ball_contact_side: float = 94.5
    ball_robot_restitution: float = bounce(BALL_RESTITUTION, ROBOT_RESTITUTION)
    """Part of the ball's speed towards a robot that it keeps bouncing off (as Bullet combines the PyBullet world's)."""
    ball_post_restitution: float = bounce(BALL_RESTITUTION, POST_RESTITUTION)
    ball_rolling_friction: float = BALL_ROLLING_FRICTION
    """Same coefficient as the PyBullet ball: the same deceleration."""
    push_saturation_lag: float = 10.0
    """mm of walk target run ahead of a blocked robot at which the push reaches `BASE_MAX_FORCE`."""
    lag_recovery: float = 400.0
    """mm/s: how fast the run-ahead shrinks when the robot is no longer blocked."""
    kick_reach_x: tuple[float, float] = (60.0, 260.0)
    """mm: ball distances in front of the robot's centre a kick meets."""
    kick_reach_y: float = 140.0
    """mm: largest sideways ball offset a kick meets."""
    balance: BalanceRule = field(default_factory=BalanceRule)


@dataclass
class LightRobot:
    team: str
    player: int
    x: float
    y: float
    theta: float
    noise: WalkNoise
    vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Executed walk speeds (vx mm/s, vy mm/s, omega rad/s) after the acceleration limits."""
    command: tuple[float, float, float] = (0.0, 0.0, 0.0)
    odometry: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    joint_angles: list[float] = field(default_factory=stand_posture)
    kick_active: bool = False
    strike: tuple | None = None
    """(leg, heading, distance[, fast]) of a kick whose foot meets the ball on the next step."""
    camera: str = "top"
    penalized: bool = False
    active: bool = True
    fallen: bool = False
    lag: float = 0.0
    """mm the walk target has run ahead of the blocked robot."""
    push: float = 0.0
    """N: horizontal push on the torso this tick."""
    push_load: float = 0.0
    fall_time: float = 0.0
    falls: int = 0
    pushed: PushHistory = field(default_factory=PushHistory, repr=False, compare=False)
    """Robots pressing on this one while its balance load builds up (the cause of a fall)."""
    touching: list = field(default_factory=list, repr=False, compare=False)
    """(key, 1.0) of the robots in contact that pass a push on this tick."""
    moved: tuple[float, float] = (0.0, 0.0)
    """mm/s: how fast the robot actually moved in the last step (field frame), collisions included."""
    key: str = field(init=False, repr=False, compare=False)
    """team-player, e.g. blue-1"""

    def __post_init__(self) -> None:
        self.key = f"{self.team}-{self.player}"


class LightWorld:
    """Discs on the SPL field, stepped every 10 ms tick."""

    def __init__(self, rng: np.random.Generator, geometry: FieldGeometry = SPL_2011, settings: LightSettings | None = None,
                 kick: KickOutcome | None = None):
        self.geometry = geometry
        self.settings = settings or LightSettings()
        self.kick = kick or KickOutcome()
        self.rng = rng
        self.robots: dict[str, LightRobot] = {}
        self._order: list[LightRobot] = []
        self.ball = [0.0, 0.0]
        self.ball_vel = [0.0, 0.0]
        self.ball_frozen_at: tuple[float, float] | None = None
        self.sim_time = 0.0
        self.deceleration = ball_rolling_deceleration(self.settings.ball_rolling_friction, geometry.ball_radius)
        self.posts = [(p.x, p.y) for p in geometry.goal_posts]
        self.touched: list[str] = []
        """Robots that touched the ball in the last step (keys)."""
        self.contacts: list[tuple[str, str]] = []
        """Pairs of robots in contact in the last step (keys)."""
        self.kicks = 0
        self.fall_events: list[tuple[float, str, str]] = []
        """(s, fallen robot's key, key of the robot that pressed on it most or "") per fall."""
        self._normals = np.empty(0)
        self._next_normal = 0

    # ---- random numbers ------------------------------------------------------------------
    def _z3(self) -> tuple[float, float, float]:
        """Three standard normals from the world's generator (drawn in blocks, same order every run)."""
        i = self._next_normal
        if i + 3 > len(self._normals):
            self._normals = self.rng.standard_normal(6000).tolist()
            i = 0
        self._next_normal = i + 3
        z = self._normals
        return z[i], z[i + 1], z[i + 2]

    # ---- construction and placement ---------------------------------------------------------
    def add_robot(self, team: str, player: int, x: float, y: float, theta: float, noise: WalkNoise | None = None) -> LightRobot:
        r = LightRobot(team, player, x, y, theta, noise or WalkNoise())
        self.robots[r.key] = r
        self._order.append(r)
        return r

    def set_command(self, key: str, vx: float, vy: float, omega: float, joint_targets: list[float] | None, kick_active: bool,
                    camera: str = "top", strike: tuple | None = None) -> None:
        r = self.robots[key]
        r.command = limit_command(vx, vy, omega)
        if joint_targets:
            r.joint_angles = joint_targets
        r.kick_active = kick_active
        r.camera = camera
        if strike is not None:
            r.strike = strike

    def stop_robot(self, key: str) -> None:
        r = self.robots[key]
        r.command = (0.0, 0.0, 0.0)
        r.vel[:] = (0.0, 0.0, 0.0)

    def place_robot(self, key: str, x: float, y: float, theta: float) -> None:
        r = self.robots[key]
        r.x, r.y, r.theta = x, y, theta
        r.vel[:] = (0.0, 0.0, 0.0)
        r.fallen = False  # the referee puts robots down standing
        r.push_load = 0.0
        r.pushed.clear()
        r.lag = 0.0

    def remove_robot_from_field(self, key: str) -> None:
        """Move a robot off the carpet (a penalized or crashed robot), out of play."""
        r = self.robots[key]
        idx = int(r.player) + (0 if r.team == "blue" else 4)
        self.place_robot(key, -3000.0 + idx * 700.0, self.geometry.carpet_width / 2 + 800.0, -math.pi / 2)
        self.stop_robot(key)

    def place_ball(self, x: float, y: float) -> None:
        self.ball[:] = (x, y)
        self.ball_vel[:] = (0.0, 0.0)

    def freeze_ball(self, at: tuple[float, float] | None) -> None:
        """Hold the ball at a spot (ready/set: nobody may move it), or release it with None."""
        self.ball_frozen_at = at
        if at is not None:
            self.place_ball(*at)

    # ---- stepping --------------------------------------------------------------------------
    def _walk(self, r: LightRobot, dt: float) -> tuple[float, float]:
        """Advance one robot's walk; returns the displacement it wants this tick (mm)."""
        halted = r.kick_active or r.fallen or r.penalized
        moving = accelerate(r.vel, (0.0, 0.0, 0.0) if halted else r.command, dt)
        if r.fallen:
            r.fall_time += dt
            if r.fall_time >= self.settings.balance.down_seconds:
                r.fallen = False
                r.push_load = 0.0
        if not moving:
            return 0.0, 0.0
        n = r.noise
        ex, ey, eo = executed_speeds(r.vel, n, self._z3())
        integrate_odometry(r.odometry, r.vel, n, self._z3(), dt)
        th = wrap_angle(r.theta + eo * dt)
        r.theta = th
        c, s = math.cos(th), math.sin(th)
        return (c * ex - s * ey) * dt, (s * ex + c * ey) * dt

    def _collide_robots(self, robots: list[LightRobot], want: list[tuple[float, float]]) -> None:
        """Move robots by what they want, blocked by each other and by the posts; set pushes and lags."""
        st = self.settings
        d2 = 2.0 * st.robot_radius
        n = len(robots)
        blocked = [0.0] * n
        for i, r in enumerate(robots):
            r.x += want[i][0]
            r.y += want[i][1]
        for i in range(n):
            a = robots[i]
            for j in range(i + 1, n):
                b = robots[j]
                dx = b.x - a.x
                if dx >= d2 or dx <= -d2:
                    continue
                dy = b.y - a.y
                if dy >= d2 or dy <= -d2:
                    continue
                dist = math.hypot(dx, dy)
                if dist >= d2:
                    continue
                if dist < 1e-6:
                    dx, dy, dist = 1.0, 0.0, 1.0
                ux, uy = dx / dist, dy / dist
                overlap = d2 - dist
                # how far each walked into the other this tick: that part is blocked
                ia = max(0.0, want[i][0] * ux + want[i][1] * uy)
                ib = max(0.0, -(want[j][0] * ux + want[j][1] * uy))
                total = ia + ib
                share_a = ia / total if total > 1e-9 else 0.5
                push_a = overlap * share_a
                push_b = overlap - push_a
                a.x -= ux * push_a
                a.y -= uy * push_a
                b.x += ux * push_b
                b.y += uy * push_b
                blocked[i] += ia
                blocked[j] += ib
                self.contacts.append((a.key, b.key))
        pr = st.robot_radius + self.geometry.goal_post_radius
        for r in robots:
            for px, py in self.posts:
                dx, dy = r.x - px, r.y - py
                if dx >= pr or dx <= -pr or dy >= pr or dy <= -pr:
                    continue
                dist = math.hypot(dx, dy)
                if dist < pr and dist > 1e-6:
                    r.x += dx / dist * (pr - dist)
                    r.y += dy / dist * (pr - dist)
        for i, r in enumerate(robots):
            if blocked[i] > 0.0:
                r.lag = min(MAX_TARGET_LAG, r.lag + blocked[i])
            elif r.lag > 0.0:
                r.lag = max(0.0, r.lag - st.lag_recovery * TICK_SECONDS)

    def _pushes(self, robots: list[LightRobot]) -> None:
        """The horizontal force on each torso: the strongest press of a robot it is in contact with."""
        st = self.settings
        d2 = 2.0 * st.robot_radius + 1.0
        for r in robots:
            r.push = BASE_MAX_FORCE * min(1.0, r.lag / st.push_saturation_lag) if r.lag > 0.0 else 0.0
            if r.touching:
                r.touching = []
        n = len(robots)
        for i in range(n):
            a = robots[i]
            for j in range(i + 1, n):
                b = robots[j]
                if a.lag <= 0.0 and b.lag <= 0.0:
                    continue
                dx, dy = b.x - a.x, b.y - a.y
                if dx * dx + dy * dy <= d2 * d2:
                    f = max(a.push, b.push)
                    a.push = b.push = f
                    a.touching.append((b.key, 1.0))
                    b.touching.append((a.key, 1.0))

    def _balance(self, robots: list[LightRobot], dt: float) -> None:
        rule = self.settings.balance
        # no push and nothing accumulated: the load stays 0 and nobody falls (`accumulate` with force 0)
        idle = rule.force >= 0.0 and rule.load > 0.0 and rule.recovery >= 0.0
        for r in robots:
            if r.fallen or (idle and r.push == 0.0 and r.push_load == 0.0):
                continue
            if r.push > rule.force:
                r.pushed.add(r.touching, (r.push - rule.force) * dt)
            r.push_load, falls = rule.accumulate(r.push_load, r.push, dt)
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
                r.strike = None
                r.lag = 0.0

    def _strike(self, r: LightRobot) -> None:
        leg, heading, distance, *fast = r.strike
        fast = bool(fast and fast[0])
        r.strike = None
        if r.fallen or self.ball_frozen_at is not None:
            return
        st, k = self.settings, self.kick
        c, s = math.cos(r.theta), math.sin(r.theta)
        dx, dy = self.ball[0] - r.x, self.ball[1] - r.y
        rx, ry = c * dx + s * dy, -s * dx + c * dy
        if not (st.kick_reach_x[0] <= rx <= st.kick_reach_x[1] and abs(ry) <= st.kick_reach_y):
            return  # the foot swings past the ball
        bounded = k.bounded_heading(leg, heading)
        if k.strength is not None:
            ratio, error = k.strength.at(leg, bounded, distance, rx, ry)
            if ratio <= 0.0:
                return  # where the engine's foot does not move the ball
        else:
            ratio, error = 1.0 + k.distance_bias, k.heading_bias
        distance_sigma, heading_sigma = k.distance_sigma, k.heading_sigma
        if fast and k.fast is not None:
            # the fast kick: the full kick's strength scaled by the two kicks' measured median
            # distances, the fast kick's own spread
            f = k.fast
            ratio *= (1.0 + f.distance_bias) / (1.0 + k.distance_bias)
            error += f.heading_bias - k.heading_bias
            distance_sigma, heading_sigma = f.distance_sigma, f.heading_sigma
        z = self._z3()
        d = clamp(distance, k.reach[0], k.reach[1]) * max(0.0, ratio + distance_sigma * z[0])
        direction = r.theta + bounded + error + heading_sigma * z[1]
        v = ball_speed_for_distance(d, self.deceleration)
        self.ball_vel[:] = (v * math.cos(direction), v * math.sin(direction))
        self.kicks += 1
        self.touched.append(r.key)

    def _ball(self, robots: list[LightRobot], dt: float) -> None:
        st, g = self.settings, self.geometry
        bx, by = self.ball
        vx, vy = self.ball_vel
        speed = math.hypot(vx, vy)
        if speed > 0.0:
            slower = max(0.0, speed - self.deceleration * dt)
            # constant deceleration: the distance of this tick is the mean of both speeds
            f = 0.5 * (speed + slower) / speed * dt
            bx += vx * f
            by += vy * f
            vx *= slower / speed
            vy *= slower / speed
        front, back, side, radius = st.ball_contact_front, st.ball_contact_back, st.ball_contact_side, g.ball_radius
        reach = math.hypot(max(front, back), side) + radius
        for r in robots:
            dx, dy = bx - r.x, by - r.y
            if dx >= reach or dx <= -reach or dy >= reach or dy <= -reach:
                continue
            # the ball against the robot's box (its frame): the nearest point of the box, and the normal
            c, s = math.cos(r.theta), math.sin(r.theta)
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            qx = -back if lx < -back else front if lx > front else lx
            qy = -side if ly < -side else side if ly > side else ly
            nx, ny = lx - qx, ly - qy
            dist = math.hypot(nx, ny)
            if dist >= radius:
                continue
            if dist > 1e-6:
                nx, ny = nx / dist, ny / dist
                lx, ly = qx + nx * radius, qy + ny * radius
            else:
                # the centre inside the box: out over the nearest face
                gaps = ((front - lx, 1.0, 0.0), (lx + back, -1.0, 0.0), (side - ly, 0.0, 1.0), (ly + side, 0.0, -1.0))
                _, nx, ny = min(gaps)
                lx = front + radius if nx > 0 else -back - radius if nx < 0 else lx
                ly = side + radius if ny > 0 else -side - radius if ny < 0 else ly
            ux, uy = c * nx - s * ny, s * nx + c * ny
            bx, by = r.x + c * lx - s * ly, r.y + s * lx + c * ly
            # the robot's own speed along the normal (a walking robot pushes the ball)
            rvx, rvy = c * r.vel[0] - s * r.vel[1], s * r.vel[0] + c * r.vel[1]
            rn = rvx * ux + rvy * uy
            vn = vx * ux + vy * uy
            rel = vn - rn
            if rel < 0.0:
                vn_new = rn - st.ball_robot_restitution * rel
                vx += (vn_new - vn) * ux
                vy += (vn_new - vn) * uy
            self.touched.append(r.key)
        pr = g.ball_radius + g.goal_post_radius
        for px, py in self.posts:
            dx, dy = bx - px, by - py
            if dx >= pr or dx <= -pr or dy >= pr or dy <= -pr:
                continue
            dist = math.hypot(dx, dy)
            if dist < pr and dist > 1e-6:
                ux, uy = dx / dist, dy / dist
                bx, by = px + ux * pr, py + uy * pr
                vn = vx * ux + vy * uy
                if vn < 0.0:
                    vx -= (1.0 + st.ball_post_restitution) * vn * ux
                    vy -= (1.0 + st.ball_post_restitution) * vn * uy
        self.ball[0], self.ball[1] = bx, by
        self.ball_vel[0], self.ball_vel[1] = vx, vy

    def step(self) -> None:
        """Advance one 10 ms tick."""
        dt = TICK_SECONDS
        robots = [r for r in self._order if r.active]
        start = [(r.x, r.y) for r in robots]
        self.touched = []
        self.contacts = []
        want = [self._walk(r, dt) for r in robots]
        self._collide_robots(robots, want)
        self._pushes(robots)
        self._balance(robots, dt)
        if self.ball_frozen_at is not None:
            self.place_ball(*self.ball_frozen_at)
        else:
            for r in robots:
                if r.strike is not None:
                    self._strike(r)
            self._ball(robots, dt)
        hl = self.geometry.carpet_length / 2.0 + 1500.0
        hw = self.geometry.carpet_width / 2.0 + 1500.0
        for r, (x0, y0) in zip(robots, start):
            x, y = r.x, r.y  # clamped to the carpet and its surroundings (`clamp`, written out)
            r.x = x = -hl if x < -hl else hl if x > hl else x
            r.y = y = -hw if y < -hw else hw if y > hw else y
            r.moved = ((x - x0) / dt, (y - y0) / dt)
        self.sim_time += dt

    # ---- reading ------------------------------------------------------------------------------
    def ball_state(self) -> tuple[float, float, float, float]:
        return self.ball[0], self.ball[1], self.ball_vel[0], self.ball_vel[1]

    def robot_pose(self, key: str) -> tuple[float, float, float]:
        r = self.robots[key]
        return r.x, r.y, r.theta

    def ball_touchers(self) -> list[str]:
        """Robots that touched the ball in the last step."""
        return self.touched

    def robot_contacts(self) -> list[tuple[str, str]]:
        """Pairs of robots in contact in the last step, with the push on each (`robots[key].push`, N)."""
        return self.contacts

    def referee_observation(self, state: str, defended_goal: dict[str, str]) -> RefereeObservation:
        """What the penalty rules look at on this tick (as `FieldWorld.referee_observation`)."""
        lying = self.settings.balance.lying_seconds
        robots = []
        for r in self._order:
            c, s = math.cos(r.theta), math.sin(r.theta)
            robots.append(RobotObservation(
                team=r.team, player=r.player, x=r.x, y=r.y, theta=r.theta, vx=r.moved[0], vy=r.moved[1],
                walk_vx=c * r.vel[0] - s * r.vel[1], walk_vy=s * r.vel[0] + c * r.vel[1], omega=r.vel[2], push_force=r.push,
                fallen=r.fallen, getting_up=r.fallen and r.fall_time >= lying, kicking=r.kick_active,
                penalized=r.penalized, active=r.active, falls=r.falls,
            ))
        bx, by, bvx, bvy = self.ball_state()
        return RefereeObservation(sim_time=self.sim_time, state=state, ball_x=bx, ball_y=by, ball_vx=bvx, ball_vy=bvy, robots=robots,
                                  contacts=list(self.contacts), ball_contacts=sorted(set(self.touched)), defended_goal=defended_goal)

    def sensors(self, key: str) -> SensorReadings:
        """What the robot's own sensors report (no field pose)."""
        r = self.robots[key]
        down = r.fallen
        return SensorReadings(
            joint_angles=r.joint_angles, imu_pitch=math.pi / 2 if down else 0.0, foot_contact_left=not down,
            foot_contact_right=not down, odometry_x=r.odometry[0], odometry_y=r.odometry[1], odometry_theta=r.odometry[2],
            torso_height=STAND_TORSO_HEIGHT, kick_active=r.kick_active, fallen=down,
        )

    def truth(self) -> GroundTruth:
        robots = []
        for r in self._order:
            q = r.joint_angles
            robots.append(RobotState(team=r.team, player=r.player, x=r.x, y=r.y, theta=r.theta,
                                     head_yaw=q[HEAD_YAW] if len(q) == len(JOINT_NAMES) else 0.0,
                                     head_pitch=q[HEAD_PITCH] if len(q) == len(JOINT_NAMES) else 0.0,
                                     fallen=r.fallen, penalized=r.penalized, active=r.active, camera=r.camera))
        return GroundTruth(sim_time=self.sim_time, ball_x=self.ball[0], ball_y=self.ball[1], ball_vx=self.ball_vel[0],
                           ball_vy=self.ball_vel[1], robots=robots)

    def close(self) -> None:
        """Nothing to release (the field server's world interface)."""
