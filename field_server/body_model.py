"""What both simulated worlds share: the walk's limits, acceleration and noise, the fall rule, the
ball's rolling deceleration.

The PyBullet world (`field_server.world`) and the light world (`field_server.light_world`) both
take these definitions from here, so a change to the walk, the noise or the fall rule changes
both. Units: mm, rad, s (forces in N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from spl.geometry import wrap_angle
from spl.nao import (
    WALK_ACC_OMEGA,
    WALK_ACC_X,
    WALK_ACC_Y,
    WALK_MAX_OMEGA,
    WALK_MAX_VX,
    WALK_MAX_VX_BACK,
    WALK_MAX_VY,
)

TICK_SECONDS = 0.01
"""One simulation tick (the report's 100 Hz motion rate)."""
CAMERA_HZ = 30.0
"""Camera frames per second (cognition runs on them)."""
MAX_TARGET_LAG = 40.0
"""mm: how far the walk target may run ahead of a blocked torso."""
BASE_MAX_FORCE = 250.0
"""N: the largest horizontal force the walk exerts on (or takes from) a torso; bounds pushing."""
WALK_ACCELERATION = (WALK_ACC_X, WALK_ACC_Y, WALK_ACC_OMEGA)
"""mm/s^2, mm/s^2, rad/s^2: acceleration limits of the executed walk."""
WALK_BIAS_SIGMA = 0.04
"""Standard deviation of each robot's systematic relative walk error (per axis), drawn once per match."""

BALL_ROLLING_FRICTION = 0.005
"""Rolling friction coefficient of the ball on the carpet (PyBullet's `rollingFriction`)."""
BALL_RESTITUTION = 0.45
"""Restitution of the ball."""
ROBOT_RESTITUTION = 0.2
"""Restitution of the robots' bodies."""
POST_RESTITUTION = 0.5
"""Restitution of the goal posts."""
GRAVITY = 9810.0
"""mm/s^2."""
ROLLING_DECELERATION_FACTOR = 4.0 / 7.0
"""Measured: PyBullet decelerates a ball rolling without slipping at 4/7 * mu_r * g / r
(`tests/sim/test_light_world.py` checks it against the PyBullet world)."""


def camera_due(tick: int) -> tuple[bool, int]:
    """Whether a 30 Hz camera frame falls on this 10 ms tick, and its running number."""
    idx = math.floor(tick * TICK_SECONDS * CAMERA_HZ + 1e-9)
    prev = math.floor((tick - 1) * TICK_SECONDS * CAMERA_HZ + 1e-9) if tick > 0 else -1
    return idx != prev, idx


def ball_rolling_deceleration(rolling_friction: float = BALL_ROLLING_FRICTION, radius: float = 32.5) -> float:
    """mm/s^2: constant deceleration of the rolling ball (65 mm ball, 0.005: ~ 860 mm/s^2).

    Bullet's rolling friction coefficient is a length in its units (m): the resisting torque is
    `rolling_friction` times the normal force."""
    return ROLLING_DECELERATION_FACTOR * (rolling_friction * 1000.0) * GRAVITY / radius


def bounce(restitution_a: float, restitution_b: float) -> float:
    """Restitution of a contact between two bodies: the product, as Bullet combines them."""
    return restitution_a * restitution_b


def ball_roll_distance(speed: float, deceleration: float) -> float:
    """mm a ball rolling at `speed` (mm/s) travels before it stops."""
    return speed * speed / (2.0 * deceleration)


def ball_speed_for_distance(distance: float, deceleration: float) -> float:
    """mm/s a ball must roll at to stop after `distance` mm."""
    return math.sqrt(max(0.0, 2.0 * deceleration * distance))


@dataclass
class WalkNoise:
    """Per-robot systematic walk error and random noise (drawn from the match seed)."""

    bias_x: float = 0.0
    """Relative error of executed forward speed (e.g. 0.05 = 5 % faster)."""
    bias_y: float = 0.0
    bias_omega: float = 0.0
    sigma_v: float = 10.0
    """mm/s: random noise of executed speeds."""
    sigma_omega: float = 0.02
    """rad/s: random noise of executed turn rate."""
    odometry_sigma: float = 0.01
    """Relative noise of reported odometry increments."""

    @classmethod
    def draw(cls, rng: np.random.Generator) -> WalkNoise:
        """A robot's systematic errors, as the field server draws them at the start of a match."""
        return cls(bias_x=float(rng.normal(0, WALK_BIAS_SIGMA)), bias_y=float(rng.normal(0, WALK_BIAS_SIGMA)),
                   bias_omega=float(rng.normal(0, WALK_BIAS_SIGMA)))


def clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def limit_command(vx: float, vy: float, omega: float) -> tuple[float, float, float]:
    """Walk speeds inside the walk's limits."""
    return (clamp(vx, -WALK_MAX_VX_BACK, WALK_MAX_VX), clamp(vy, -WALK_MAX_VY, WALK_MAX_VY),
            clamp(omega, -WALK_MAX_OMEGA, WALK_MAX_OMEGA))


def accelerate(vel, target: Sequence[float], dt: float) -> bool:
    """Move the executed walk speeds `vel` (3 values, changed in place) towards `target` within the
    acceleration limits; True when the robot is moving afterwards."""
    # the same step on each axis, written out (this runs for every robot on every tick)
    tx, ty, to = target
    a = _ACC_X * dt
    v = vel[0]
    dv = tx - v
    v += a if dv > a else -a if dv < -a else dv
    vel[0] = vx = v
    a = _ACC_Y * dt
    v = vel[1]
    dv = ty - v
    v += a if dv > a else -a if dv < -a else dv
    vel[1] = vy = v
    a = _ACC_OMEGA * dt
    v = vel[2]
    dv = to - v
    v += a if dv > a else -a if dv < -a else dv
    vel[2] = v
    return vx > 1e-6 or vx < -1e-6 or vy > 1e-6 or vy < -1e-6 or v > 1e-6 or v < -1e-6


_ACC_X, _ACC_Y, _ACC_OMEGA = WALK_ACCELERATION


def executed_speeds(vel: Sequence[float], noise: WalkNoise, z: Sequence[float] | None) -> tuple[float, float, float]:
    """What the body really does for executed walk speeds `vel`: its bias, plus random noise from the
    three standard normals `z` (None when the robot stands: no noise)."""
    ex = vel[0] * (1 + noise.bias_x)
    ey = vel[1] * (1 + noise.bias_y)
    eo = vel[2] * (1 + noise.bias_omega)
    if z is not None:
        ex += noise.sigma_v * z[0]
        ey += noise.sigma_v * z[1]
        eo += noise.sigma_omega * z[2]
    return ex, ey, eo


def integrate_odometry(odometry, vel: Sequence[float], noise: WalkNoise, z: Sequence[float], dt: float) -> None:
    """What the walk believes it did this tick, with relative noise from three standard normals
    `z`, added to `odometry` (x mm, y mm, theta rad; changed in place)."""
    s = noise.odometry_sigma
    dx = vel[0] * dt * (1 + s * z[0])
    dy = vel[1] * dt * (1 + s * z[1])
    dth = vel[2] * dt * (1 + s * z[2])
    c, sn = math.cos(odometry[2]), math.sin(odometry[2])
    odometry[0] += c * dx - sn * dy
    odometry[1] += sn * dx + c * dy
    odometry[2] = wrap_angle(odometry[2] + dth)


@dataclass(frozen=True)
class BalanceRule:
    """Falls from sustained pushing: a horizontal push on the torso above `force` accumulates; at
    `load` N*s the robot falls the way it is pushed, lies `lying_seconds`, then gets up over
    `getup_seconds`; the accumulated push fades at `recovery` N*s per s when the push stops."""

    force: float = 120.0
    """N: horizontal push on a torso above which the robot starts losing its balance."""
    load: float = 80.0
    """N*s: accumulated push beyond `force` that makes it fall (~0.6 s of a saturated push)."""
    recovery: float = 60.0
    """N*s per s: how fast the accumulated push fades when the push stops."""
    lying_seconds: float = 2.0
    """s a fallen robot lies on the ground before it starts to get up."""
    getup_seconds: float = 4.0
    """s the get-up motion takes (the NAO's stand-up motions take about 4-8 s)."""

    def accumulate(self, push_load: float, force: float, dt: float) -> tuple[float, bool]:
        """The accumulated push after a tick with this horizontal force, and whether the robot falls."""
        if force > self.force:
            push_load += (force - self.force) * dt
        else:
            push_load = max(0.0, push_load - self.recovery * dt)
        return push_load, push_load >= self.load

    @property
    def down_seconds(self) -> float:
        """s from the fall until the robot stands again."""
        return self.lying_seconds + self.getup_seconds


class PushHistory:
    """Who pressed on a robot while its balance load built up: partner key -> N*s of the load.

    Both worlds feed it each tick the robot's push exceeds the balance limit, with the robots it is
    in contact with and their shares of the contact; it empties when the load has faded to zero.
    At a fall, `cause` is the partner that contributed most ("" when no robot did: a post, the
    field's edge). `FALL_CAUSES` classifies it against the fallen robot's team."""

    __slots__ = ("by",)

    def __init__(self) -> None:
        self.by: dict[str, float] = {}

    def add(self, partners: Sequence[tuple[str, float]], excess: float) -> None:
        """`excess` N*s of load this tick, shared among `partners` ((key, weight), weights > 0)."""
        total = sum(w for _, w in partners)
        if total <= 0.0:
            return
        by = self.by
        for key, w in partners:
            by[key] = by.get(key, 0.0) + excess * w / total

    def cause(self) -> str:
        return max(self.by, key=self.by.__getitem__) if self.by else ""

    def clear(self) -> None:
        if self.by:
            self.by.clear()


FALL_CAUSES = ("teammate", "opponent", "none")
"""What made robots fall: pressed mostly by a teammate, by an opponent, or by no robot."""


def fall_cause(key: str, cause: str) -> str:
    """The kind of a fall of robot `key` ("team-player") pressed mostly by `cause` (a key or "")."""
    if not cause:
        return "none"
    return "teammate" if cause.split("-")[0] == key.split("-")[0] else "opponent"


def count_fall_causes(records: Sequence[dict]) -> dict[str, int]:
    """Fall records (`fall_event_records`) counted by kind."""
    out = dict.fromkeys(FALL_CAUSES, 0)
    for e in records:
        out[e["cause"]] += 1
    return out


def fall_event_records(events: Sequence[tuple[float, str, str]]) -> list[dict]:
    """A world's `fall_events` for a summary: time (s), the fallen robot, who pressed on it most, the kind."""
    return [{"time": t, "robot": key, "pressed_by": cause, "cause": fall_cause(key, cause)} for t, key, cause in events]
