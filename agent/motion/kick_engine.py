"""The parameterized kick engine of the 2011 report (§6.1), as pure logic.

A kick runs through the states of the report's Table 2:

    Check Ball -> Shift Weight -> Align 1 -> Align 2 -> Kick -> Move Foot Back
    -> Place Foot Down -> Shift Weight Back

* Check Ball holds a standard posture with the head fixed, averages the ball position of the next
  few camera frames (robot-relative, as perception computed it from the image), picks the leg
  when the request leaves it open, and aborts when the ball is out of reach.
* Shift Weight moves the torso over the stance foot (in the simulator the torso is carried, so
  this is a posture change of both legs); Align 1 lifts the swing foot to a ball-independent
  point; Align 2 moves it to the back point of the kick line; Kick drives it along a spline through
  the ball to the forward point of the line in the interpolation time; Move Foot Back brings it in
  line with the stance foot, Place Foot Down lowers it, Shift Weight Back returns to both feet.
* Only Align 2 and Kick depend on the ball position, the kick angle and the distance. The kick
  line passes through the ball at the requested angle with the ball centred on the foot's toe;
  the side offset and the back/forward distances are bounded (report Figure 8) and the
  back/forward distances shrink until the whole path is inside the legs' workspace.
* Distance control: the Kick state's interpolation time t = a·ln(d) + b (d in mm), bounded to
  0.17–0.4 s, from the calibrated model file (`spl calibrate-kick`).
* A fast kick (`KickRequest.fast`) runs the same states and foot path with short wind-up and
  follow-through durations (`fast_kick_timing`): the ball moves after about 0.5 s instead of 1.4 s,
  for a ball an opponent is about to reach.

Every foot target is turned into joint angles by the analytic leg inverse kinematics.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from agent.motion.kinematics import (
    FootPose,
    clamp_to_limits,
    foot_rotation,
    get_leg,
    leg_forward,
    leg_inverse_free_roll,
    set_leg,
    side_sign,
)
from spl.nao import NAO, STAND_TORSO_HEIGHT, stand_posture
from spl.records import integer, quantity, record

KICK_STATES: tuple[str, ...] = (
    "check_ball", "shift_weight", "align_1", "align_2", "kick",
    "move_foot_back", "place_foot_down", "shift_weight_back",
)
"""The states of the report's Table 2, in execution order."""

DEFAULT_MODEL_PATH = os.path.join(os.path.dirname(__file__), "data", "kick_model.json")
"""The calibrated distance model shipped with the package."""

TOE_REACH = NAO.foot_forward + NAO.foot_length / 2.0
"""mm from the ankle joint to the middle of the toe face (along the foot)."""


# ============================================================================ distance model ===


@dataclass(frozen=True)
class KickDistanceModel:
    """t = a·ln(d) + b: Kick-state interpolation time (s) for a desired distance d (mm)."""

    a: float = -0.1334
    b: float = 1.2767
    t_min: float = 0.17
    t_max: float = 0.40

    def interpolation_time(self, distance_mm: float) -> float:
        d = max(1.0, float(distance_mm))
        t = self.a * math.log(d) + self.b
        return min(self.t_max, max(self.t_min, t))

    def expected_distance(self, interpolation_time: float) -> float:
        """Distance (mm) the model predicts for an interpolation time (inverse of the fit)."""
        return math.exp((interpolation_time - self.b) / self.a)

    @classmethod
    def from_dict(cls, data: dict) -> KickDistanceModel:
        """The model from the contents of its JSON file (`a`, `b`, optional `t_min`, `t_max`)."""
        try:
            return cls(a=float(data["a"]), b=float(data["b"]), t_min=float(data.get("t_min", 0.17)), t_max=float(data.get("t_max", 0.40)))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"not a kick distance model (needs numbers a and b): {exc}") from None

    @classmethod
    def load(cls, path: str = DEFAULT_MODEL_PATH) -> KickDistanceModel:
        """Read a model file (for tools; the motion engine gets the file's contents from the configuration)."""
        with open(path) as fh:
            return cls.from_dict(json.load(fh))


# ============================================================================== kick geometry ===


PATH_SHRINK_FACTORS: tuple[float, ...] = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)
"""Factors tried on the back/forward distances until the whole kick path is reachable."""


@record
class KickGeometry:
    """Where the swing foot goes; the left leg's view (mirrored for the right)."""

    ball_radius: float = quantity(32.5, "mm", "radius of the ball")
    contact_lift: float = quantity(12.0, "mm", "sole above the ground when the toe meets the ball")
    back_distance_fast: float = quantity(165.0, "mm", "ankle behind the contact point at the back point, for the shortest interpolation time")
    back_distance_slow: float = quantity(85.0, "mm", "... for the longest interpolation time (shorter wind-up for soft kicks)")
    back_lift_fast: float = quantity(95.0, "mm", "sole height at the back point, shortest interpolation time")
    back_lift_slow: float = quantity(40.0, "mm", "sole height at the back point, longest interpolation time")
    back_pitch_fast: float = quantity(0.50, "rad", "foot pitch (toes down) at the back point, shortest interpolation time")
    back_pitch_slow: float = quantity(0.30, "rad", "foot pitch at the back point, longest interpolation time")
    forward_distance_fast: float = quantity(130.0, "mm", "ankle beyond the contact point at the forward point, for the shortest interpolation time")
    forward_distance_slow: float = quantity(100.0, "mm", "... for the longest interpolation time")
    forward_lift_fast: float = quantity(85.0, "mm", "sole height at the forward point, shortest interpolation time")
    forward_lift_slow: float = quantity(60.0, "mm", "sole height at the forward point, longest interpolation time")
    wind_up_time_fast: float = quantity(0.17, "s", "interpolation time that gets the *_fast wind-up (the sizes interpolate linearly in time)")
    wind_up_time_slow: float = quantity(0.40, "s", "interpolation time that gets the *_slow wind-up")
    forward_pitch: float = quantity(-0.10, "rad", "foot pitch at the forward point")
    contact_speed_factor: float = quantity(1.3, "", "spline tangent at contact relative to the path's chord length (1: natural; more: faster through the ball)")
    side_inward: float = quantity(20.0, "mm", "largest inward shift (towards the stance foot) of the swing foot's line from its hip line")
    side_outward: float = quantity(65.0, "mm", "largest outward shift of the swing foot's line from its hip line")
    contact_x_min: float = quantity(-45.0, "mm", "smallest x of the ankle at contact (torso frame)")
    contact_x_max: float = quantity(75.0, "mm", "largest x of the ankle at contact (torso frame)")
    reach_margin: float = quantity(30.0, "mm", "how far bounding may move the kick line before the ball counts as out of reach")
    angle_outside: float = quantity(math.radians(5.0), "rad", "largest kick angle to the outside of the kicking leg")
    angle_inside: float = quantity(math.radians(30.0), "rad", "largest kick angle to the inside of the kicking leg")
    weight_shift: float = quantity(15.0, "mm", "lateral shift of the torso over the stance foot (posture)")
    align_1_lift: float = quantity(35.0, "mm", "swing sole height at the end of Align 1")
    align_1_back: float = quantity(40.0, "mm", "ankle behind its standing position at the end of Align 1")
    foot_back_lift: float = quantity(30.0, "mm", "swing sole height after Move Foot Back")


@record
class KickTiming:
    """State durations; the Kick state's comes from the distance model."""

    head_settle: float = quantity(0.20, "s", "Check Ball: time for the fixed head to settle before percepts count")
    check_ball_max: float = quantity(0.70, "s", "Check Ball gives up (no ball seen) after this long")
    ball_frames: int = integer(3, "", "camera frames averaged for the ball position")
    shift_weight: float = quantity(0.40, "s", "Shift Weight")
    align_1: float = quantity(0.30, "s", "Align 1")
    align_2: float = quantity(0.30, "s", "Align 2")
    hold_after_kick: float = quantity(0.05, "s", "the Kick state holds the forward point this long")
    move_foot_back: float = quantity(0.35, "s", "Move Foot Back")
    place_foot_down: float = quantity(0.30, "s", "Place Foot Down")
    shift_weight_back: float = quantity(0.40, "s", "Shift Weight Back")


def fast_kick_timing() -> KickTiming:
    """The fast kick's state durations: the same states and foot path with short wind-up and
    follow-through (one camera frame in Check Ball). Measured in the PyBullet world
    (`python -m tools.sim.kick_outcome`): the ball moves 0.52 s after the request instead of
    1.44 s, the kick takes 1.2 s instead of 2.6 s, with the same distance and direction."""
    return KickTiming(head_settle=0.05, ball_frames=1, shift_weight=0.10, align_1=0.08, align_2=0.10, hold_after_kick=0.05,
                      move_foot_back=0.20, place_foot_down=0.15, shift_weight_back=0.20)


@dataclass(frozen=True)
class KickRequest:
    leg: str = ""
    """"left", "right" or "" to choose in Check Ball."""
    heading: float = 0.0
    """Desired ball direction, robot-relative (rad)."""
    distance: float = 2000.0
    """Desired kick distance (mm)."""
    fast: bool = False
    """The fast kick's timing (short wind-up), e.g. with an opponent at the ball."""


def _hermite(p0: np.ndarray, m0: np.ndarray, p1: np.ndarray, m1: np.ndarray, t: float) -> np.ndarray:
    t2, t3 = t * t, t * t * t
    return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * m1


def minimum_jerk(s: float) -> float:
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def smooth_step(s: float) -> float:
    s = min(1.0, max(0.0, s))
    return s * s * (3.0 - 2.0 * s)


@dataclass
class KickPath:
    """The Kick state's foot path: a C1 cubic Hermite spline back point -> contact -> forward point.

    Knots are (x, y, z, pitch) of the sole point in the torso frame; the foot's yaw is the kick
    angle throughout. The contact knot sits at u = 0.5, where a minimum-jerk timing peaks.
    """

    knots: np.ndarray
    """3 x 4: back point, contact, forward point."""
    yaw: float
    contact_speed_factor: float = 1.0

    def __post_init__(self) -> None:
        p0, p1, p2 = self.knots
        direction = np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0, 0.0])
        chord = float(np.linalg.norm(p1[:3] - p0[:3]) + np.linalg.norm(p2[:3] - p1[:3]))
        m1 = direction * 0.5 * chord * self.contact_speed_factor
        m1[3] = 0.5 * (p2[3] - p0[3])
        m0 = np.zeros(4)
        m0[:2] = (p1 - p0)[:2]
        m2 = np.zeros(4)
        m2[:2] = (p2 - p1)[:2]
        self._tangents = (m0, m1, m2)
        self.length = chord

    def point(self, u: float) -> np.ndarray:
        p0, p1, p2 = self.knots
        m0, m1, m2 = self._tangents
        u = min(1.0, max(0.0, u))
        if u < 0.5:
            return _hermite(p0, m0, p1, m1, 2.0 * u)
        return _hermite(p1, m1, p2, m2, 2.0 * u - 1.0)

    def pose(self, u: float) -> FootPose:
        x, y, z, pitch = self.point(u)
        return FootPose(np.array([x, y, z]), foot_rotation(self.yaw, pitch, 0.0))


@dataclass
class KickPlan:
    """Everything Align 2 and Kick need, decided at the end of Check Ball."""

    leg: str
    """"left" or "right"."""
    heading: float
    """Kick angle actually used (rad, after bounding to the leg's range)."""
    distance: float
    interpolation_time: float
    ball: tuple[float, float]
    """Ball position stored by Check Ball (mm, robot-relative)."""
    path: KickPath
    shrink: float
    """Factor applied to the back/forward distances to stay reachable."""
    side_shift: float
    """mm the kick line was moved sideways by bounding (0 when the ball is centred)."""

    @property
    def side(self) -> str:
        return "L" if self.leg == "left" else "R"


def choose_leg(ball_y: float) -> str:
    return "left" if ball_y >= 0.0 else "right"


def bounded_heading(leg: str, heading: float, geometry: KickGeometry) -> float:
    """The kick angle inside the leg's range: 5° outside to 30° inside (left: outside is +y)."""
    s = 1.0 if leg == "left" else -1.0
    lo, hi = (-geometry.angle_inside, geometry.angle_outside) if s > 0 else (-geometry.angle_outside, geometry.angle_inside)
    return min(hi, max(lo, heading))


@dataclass(frozen=True)
class WindUp:
    """Sizes of one kick line (mm, rad): back/forward distances of the ankle from the contact point."""

    back: float
    back_lift: float
    back_pitch: float
    forward: float
    forward_lift: float


def kick_path(contact: np.ndarray, heading: float, shrink: float, wind_up: WindUp, geometry: KickGeometry) -> KickPath:
    """The spline through the back point, the contact point and the forward point of a kick line."""
    g, w = geometry, wind_up
    d = np.array([math.cos(heading), math.sin(heading)])
    ground = -STAND_TORSO_HEIGHT
    b_pt = contact - shrink * w.back * d
    f_pt = contact + shrink * w.forward * d
    knots = np.array([
        [b_pt[0], b_pt[1], ground + w.back_lift * shrink, w.back_pitch * shrink],
        [contact[0], contact[1], ground + g.contact_lift, 0.0],
        [f_pt[0], f_pt[1], ground + w.forward_lift * shrink, g.forward_pitch],
    ])
    return KickPath(knots, heading, g.contact_speed_factor)


def path_reachable(side: str, path: KickPath, samples: int = 41) -> bool:
    return all(leg_inverse_free_roll(side, path.pose(u))[0].valid for u in np.linspace(0.0, 1.0, samples))


def plan_kick(ball_x: float, ball_y: float, leg: str, heading: float, distance: float, interpolation_time: float,
              model: KickDistanceModel, geometry: KickGeometry = KickGeometry()) -> tuple[KickPlan | None, str]:
    """The kick line for a ball at (ball_x, ball_y) (mm, robot-relative); (None, reason) when out of reach."""
    g = geometry
    side = "L" if leg == "left" else "R"
    s = side_sign(side)
    heading = bounded_heading(leg, heading, g)
    d = np.array([math.cos(heading), math.sin(heading)])
    ball = np.array([ball_x, ball_y])
    # ankle when the middle of the toe face touches the ball, the ball centred on the foot
    ideal = ball - (g.ball_radius + TOE_REACH) * d
    hip_y = s * NAO.hip_offset_y
    lo_y, hi_y = (hip_y - g.side_inward, hip_y + g.side_outward) if s > 0 else (hip_y - g.side_outward, hip_y + g.side_inward)
    contact = np.array([min(g.contact_x_max, max(g.contact_x_min, ideal[0])), min(hi_y, max(lo_y, ideal[1]))])
    moved = contact - ideal
    # how far the ball ends up from the foot's centre line, and along it
    normal = np.array([-d[1], d[0]])
    side_shift = float(moved @ normal)
    along_shift = float(moved @ d)
    if abs(side_shift) > g.reach_margin or abs(along_shift) > g.reach_margin:
        return None, f"ball out of reach (line moved {side_shift:+.0f} mm sideways, {along_shift:+.0f} mm along)"
    span = max(1e-6, g.wind_up_time_slow - g.wind_up_time_fast)
    slow = min(1.0, max(0.0, (interpolation_time - g.wind_up_time_fast) / span))
    wind_up = WindUp(
        back=g.back_distance_fast + slow * (g.back_distance_slow - g.back_distance_fast),
        back_lift=g.back_lift_fast + slow * (g.back_lift_slow - g.back_lift_fast),
        back_pitch=g.back_pitch_fast + slow * (g.back_pitch_slow - g.back_pitch_fast),
        forward=g.forward_distance_fast + slow * (g.forward_distance_slow - g.forward_distance_fast),
        forward_lift=g.forward_lift_fast + slow * (g.forward_lift_slow - g.forward_lift_fast),
    )
    for k in PATH_SHRINK_FACTORS:
        path = kick_path(contact, heading, k, wind_up, g)
        if path_reachable(side, path):
            # a shrunken path keeps its foot speed with a proportionally shorter swing (within the bounds)
            t_kick = min(model.t_max, max(model.t_min, interpolation_time * k))
            return KickPlan(leg, heading, distance, t_kick, (ball_x, ball_y), path, k, side_shift), ""
    return None, "ball out of reach (no reachable kick path)"


# ============================================================================ state machine ===


@dataclass
class BallObservation:
    """One camera frame's ball position (mm, robot-relative)."""

    x: float
    y: float


@dataclass
class KickOutput:
    """What the engine wants this tick."""

    active: bool
    state: str
    joint_targets: list[float] | None
    """Full joint list (legs set, head and arms at the stand posture), None when idle."""
    head_fixed: tuple[float, float] | None
    """Head yaw/pitch the engine holds (Check Ball), None to let the request steer the head."""
    camera: str | None = None


@dataclass
class KickRecord:
    """The finished or aborted kick (for tests, logs and calibration)."""

    plan: KickPlan | None
    aborted: str
    """Empty when the kick ran to the end."""
    state_log: list[tuple[str, float]] = field(default_factory=list)
    """(state, time it was entered) in order."""
    duration: float = 0.0
    """s from Check Ball to the end of Shift Weight Back (or to the abort)."""


def _lerp_pose(a: FootPose, b: FootPose, s: float) -> FootPose:
    pos = a.position + (b.position - a.position) * s
    # yaw and pitch interpolation of flat-ish feet (roll stays zero)
    ya, yb = a.yaw, b.yaw
    pa = math.atan2(-a.rotation[2, 0], math.hypot(a.rotation[0, 0], a.rotation[1, 0]))
    pb = math.atan2(-b.rotation[2, 0], math.hypot(b.rotation[0, 0], b.rotation[1, 0]))
    return FootPose(pos, foot_rotation(ya + (yb - ya) * s, pa + (pb - pa) * s, 0.0))


class KickEngine:
    """Runs one kick at a time through the Table 2 states; call `step` every tick."""

    def __init__(self, model: KickDistanceModel, geometry: KickGeometry = KickGeometry(), timing: KickTiming = KickTiming(),
                 check_ball_head: tuple[float, float] = (0.0, math.radians(22.0)), fast_timing: KickTiming | None = None):
        self.model = model
        self.geometry = geometry
        self.timing = timing
        self.fast_timing = fast_timing if fast_timing is not None else fast_kick_timing()
        self._timing = timing
        """the running kick's durations (`timing`, or `fast_timing` for a fast request)"""
        self.check_ball_head = check_ball_head
        self.stand = stand_posture()
        self.stand_feet = {s: leg_forward(s, get_leg(self.stand, s)) for s in ("L", "R")}
        self.state = ""
        self.request: KickRequest | None = None
        self.plan: KickPlan | None = None
        self.t_state = 0.0
        self.t_total = 0.0
        self.observations: list[BallObservation] = []
        self.log: list[tuple[str, float]] = []
        self.last_record: KickRecord | None = None
        self._from: dict[str, FootPose] = {}
        self._feet: dict[str, FootPose] = dict(self.stand_feet)
        self._leg = ""

    @property
    def active(self) -> bool:
        return self.state != ""

    def start(self, request: KickRequest) -> bool:
        """Begin a kick; refused (False) while one is running."""
        if self.active:
            return False
        self.request = request
        self._timing = self.fast_timing if request.fast else self.timing
        self.plan = None
        self.observations = []
        self.log = []
        self.t_total = 0.0
        self._feet = dict(self.stand_feet)
        self._enter("check_ball")
        return True

    def abort(self, reason: str) -> None:
        if self.active:
            self._finish(reason)

    # ---- internals -------------------------------------------------------------------------
    def _enter(self, state: str) -> None:
        self.state = state
        self.t_state = 0.0
        self.log.append((state, self.t_total))
        self._from = dict(self._feet)

    def _finish(self, aborted: str) -> None:
        self.last_record = KickRecord(self.plan, aborted, list(self.log), self.t_total)
        self.state = ""
        self._feet = dict(self.stand_feet)

    def _duration(self, state: str) -> float:
        tm = self._timing
        if state == "kick":
            return self.plan.interpolation_time if self.plan else 0.3
        return {
            "shift_weight": tm.shift_weight, "align_1": tm.align_1, "align_2": tm.align_2,
            "move_foot_back": tm.move_foot_back, "place_foot_down": tm.place_foot_down,
            "shift_weight_back": tm.shift_weight_back,
        }[state]

    def _targets_for(self, state: str) -> dict[str, FootPose]:
        """End poses of both feet for a state (the Kick state is handled by its spline)."""
        g = self.geometry
        plan = self.plan
        assert plan is not None
        swing = plan.side
        stance = "R" if swing == "L" else "L"
        s = side_sign(swing)
        # torso over the stance foot: both feet move towards the swing side in the torso frame
        shift = np.array([0.0, s * g.weight_shift, 0.0])
        stance_pose = FootPose(self.stand_feet[stance].position + shift, self.stand_feet[stance].rotation)
        swing_stand = FootPose(self.stand_feet[swing].position + shift, self.stand_feet[swing].rotation)
        if state == "shift_weight":
            return {stance: stance_pose, swing: swing_stand}
        if state == "align_1":
            p = swing_stand.position + np.array([-g.align_1_back, 0.0, g.align_1_lift])
            return {stance: stance_pose, swing: FootPose(p, foot_rotation(0.5 * plan.heading, 0.5 * plan.path.knots[0, 3], 0.0))}
        if state == "align_2":
            return {stance: stance_pose, swing: plan.path.pose(0.0)}
        if state == "move_foot_back":
            p = np.array([stance_pose.position[0], swing_stand.position[1], swing_stand.position[2] + g.foot_back_lift])
            return {stance: stance_pose, swing: FootPose(p, swing_stand.rotation)}
        if state == "place_foot_down":
            return {stance: stance_pose, swing: swing_stand}
        if state == "shift_weight_back":
            return dict(self.stand_feet)
        raise ValueError(state)

    def _joint_targets(self) -> list[float]:
        q = list(self.stand)
        for side, pose in self._feet.items():
            sol, _ = leg_inverse_free_roll(side, pose)
            set_leg(q, side, clamp_to_limits(side, sol.angles))
        return q

    def _check_ball(self, ball: BallObservation | None) -> str:
        """Check Ball; returns "" to stay, "go" to continue, or an abort reason."""
        tm, req = self._timing, self.request
        assert req is not None
        if self.t_state >= tm.head_settle and ball is not None:
            self.observations.append(ball)
        if len(self.observations) >= tm.ball_frames or (self.t_state >= tm.check_ball_max and self.observations):
            bx = float(np.mean([o.x for o in self.observations]))
            by = float(np.mean([o.y for o in self.observations]))
            leg = req.leg if req.leg in ("left", "right") else choose_leg(by)
            t_kick = self.model.interpolation_time(req.distance)
            plan, reason = plan_kick(bx, by, leg, req.heading, req.distance, t_kick, self.model, self.geometry)
            if plan is None:
                return reason
            self.plan = plan
            return "go"
        if self.t_state >= tm.check_ball_max:
            return "no ball seen in Check Ball"
        return ""

    def step(self, dt: float, ball: BallObservation | None = None) -> KickOutput:
        """Advance by dt; `ball` is this tick's fresh camera-frame ball position, if any."""
        if not self.active:
            return KickOutput(False, "", None, None)
        self.t_state += dt
        self.t_total += dt
        if self.state == "check_ball":
            verdict = self._check_ball(ball)
            if verdict == "go":
                self._enter("shift_weight")
            elif verdict:
                self._finish(verdict)
                return KickOutput(False, "", None, None)
            else:
                return KickOutput(True, "check_ball", self._joint_targets(), self.check_ball_head, "bottom")
        plan = self.plan
        assert plan is not None
        duration = self._duration(self.state)
        if self.state == "kick":
            s = minimum_jerk(self.t_state / duration)
            self._feet[plan.side] = plan.path.pose(s)
            if self.t_state >= duration + self._timing.hold_after_kick:
                self._enter("move_foot_back")
        else:
            ends = self._targets_for(self.state)
            a = smooth_step(self.t_state / duration)
            for side, end in ends.items():
                self._feet[side] = _lerp_pose(self._from[side], end, a)
            if self.t_state >= duration:
                nxt = KICK_STATES.index(self.state) + 1
                if nxt >= len(KICK_STATES):
                    q = self._joint_targets()
                    self._finish("")
                    return KickOutput(False, "", q, None)
                self._enter(KICK_STATES[nxt])
        return KickOutput(True, self.state, self._joint_targets(), None)
