"""The report's soccer behaviour (section 7): roles, the approach on an arc, the kick strategy.

PlaySoccer calls a task per game state. In playing, the roles are assigned from the team's shared
beliefs (`agent.behaviour.roles`): the keeper guards its goal and clears balls in its area, the
chaser approaches the ball on an arc so that it arrives facing the opponent goal and takes the
first kick the kick region allows (Algorithm 2, `agent.behaviour.strategy`), dribbling instead
when an opponent is at the ball, the supporter waits behind and beside the ball, the defender
stands between the ball and the own goal. Walking keeps clear of teammates and opponents, and a
robot that is not chasing backs away from the teammate that is. The head runs in parallel: it
follows the ball, looks for landmarks when the pose is uncertain, and scans when the ball is lost.

Every decision is in `BehaviourTrace`: the task tree, the role and why, the ball source, and at
the ball every kick evaluated with its verdict and the one taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from agent.behaviour import roles as R
from agent.behaviour.parameters import SoccerParams
from agent.behaviour.strategy import (
    AttackFrame,
    KickRegion,
    KickVerdict,
    end_point,
    evaluate_kicks,
    heading_error,
    kick_options,
    segment_distance,
)
from agent.behaviour.task import Context, Task
from agent.framework.module import COGNITION, Module
from agent.memory.blocks import (
    BallModel,
    BehaviourTrace,
    FrameInfo,
    GameState,
    KickOption,
    MotionRequest,
    OpponentModel,
    RobotIdentity,
    RobotPercept,
    RobotPose,
    SensorReadings,
    TeamBallModel,
    TeamMessagesIn,
)
from spl.field import SPL_2011
from spl.kick_reach import KickReach, KickStrength
from spl.geometry import to_field, to_relative, wrap_angle
from spl.nao import NAO, STAND_TORSO_HEIGHT, WALK_MAX_OMEGA, WALK_MAX_VX, WALK_MAX_VY
from spl.rules import attack_sign, ready_position

G = SPL_2011
KICK_PHASE_WAIT = 10
"""Frames to wait for the motion engine to report a requested kick before approaching again."""


@dataclass
class Obstacle:
    x: float
    y: float
    teammate: bool = False
    chasing: bool = False


@dataclass
class Soccer:
    """What the tasks share in one frame (attack frame values where named a_*)."""

    params: SoccerParams
    frame: AttackFrame
    reach: KickReach | None = None
    """the kick engine's reach (where the ball must lie for each kick)"""
    strength: KickStrength | None = None
    """the kick engine's strength over its reach (how far a kick from there rolls)"""
    obstacles: list[Obstacle] = field(default_factory=list)
    opponents_a: list[tuple[float, float]] = field(default_factory=list)
    role: str = ""
    kicks: list[KickVerdict] = field(default_factory=list)
    kick_choice: str = ""
    kick_reason: str = ""
    kickoff_wait: bool = False
    """the opponents' kick-off: the ball is not in play yet, the centre circle is theirs"""
    wing: bool = False
    """a supporter that hears no teammate and is not player 3 (player 4 leaving the ball to a
    teammate it sees): it takes the spot on the ball's outer side, not player 3's"""


# ======================================================================== motion helpers ===


def _lands_on_field(region: KickRegion, end: tuple[float, float], strip: float) -> bool:
    """A kick's end (attack frame) is on the field out of a `strip` along each sideline, short of
    the opponent goal line and farther than the own goal radius from the own goal."""
    return (abs(end[1]) <= region.field.half_width - strip and end[0] < region.goal_x
            and math.hypot(end[0] + region.goal_x, end[1]) > region.p.own_goal_radius)


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def walk_to(ctx: Context, x: float, y: float, theta: float | None, speed: float = 1.0, avoid: str = "all",
            clear_ball: bool = False) -> float:
    """Omnidirectional walk towards a field pose, pushed away from nearby robots (`avoid`: "all",
    "teammates" when contesting the ball with opponents, "none") and, with `clear_ball`, around the
    ball (a robot walking to its position does not cross the contest at the ball); the remaining
    distance (mm)."""
    pose = ctx.pose
    me = (pose.x, pose.y, pose.theta)
    rx, ry = to_relative(me, x, y)
    d = math.hypot(rx, ry)
    heading = math.atan2(ry, rx)
    if theta is None:
        face = heading if d > 150.0 else 0.0
    elif d > 600.0:
        face = heading
    else:
        face = wrap_angle(theta - pose.theta)
    scale = min(1.0, d / 300.0) * speed
    vx = WALK_MAX_VX * scale * math.cos(heading)
    vy = WALK_MAX_VY * scale * math.sin(heading)
    if abs(face) > 0.6 and d > 600.0:
        vx *= 0.3  # turn first, then walk
    if avoid != "none":
        vx, vy = _avoid(ctx, vx, vy, teammates_only=avoid == "teammates")
        if avoid == "teammates":
            vx, vy = _no_push(ctx, ctx.soccer, vx, vy)
    if clear_ball:
        ball, radius = ctx.ball, ctx.soccer.params.position_ball_clearance
        if ball.valid and radius > 0.0:
            bd = math.hypot(ball.rel_x, ball.rel_y)
            if 1.0 < bd < radius and bd < d:
                vx, vy = _push_away(vx, vy, ball.rel_x, ball.rel_y, bd, radius, ctx.soccer.params.avoid_gain)
    req = ctx.request
    req.walk_vx, req.walk_vy = _clamp(vx, -WALK_MAX_VX, WALK_MAX_VX), _clamp(vy, -WALK_MAX_VY, WALK_MAX_VY)
    req.walk_omega = _clamp(1.5 * face, -WALK_MAX_OMEGA, WALK_MAX_OMEGA)
    req.stand = d < 60.0 and abs(face) < 0.1 and abs(req.walk_vx) < 1.0 and abs(req.walk_vy) < 1.0
    return d


def _avoid(ctx: Context, vx: float, vy: float, teammates_only: bool = False) -> tuple[float, float]:
    """Push the walk away from robots closer than `avoid_radius`; a robot that is not chasing
    gives way to the teammate that is (a larger radius)."""
    s: Soccer = ctx.soccer
    p = s.params
    pose = ctx.pose
    px, py = pose.x, pose.y
    c, sn = math.cos(pose.theta), math.sin(pose.theta)  # `to_relative`, written out
    avoid_radius, yield_radius = p.avoid_radius, p.yield_distance
    yields = s.role != R.CHASER
    for o in s.obstacles:
        if teammates_only and not o.teammate:
            continue
        dx, dy = o.x - px, o.y - py
        ox, oy = c * dx + sn * dy, -sn * dx + c * dy
        d = math.hypot(ox, oy)
        radius = yield_radius if (o.chasing and yields) else avoid_radius
        if d >= radius or d < 1.0:
            continue
        vx, vy = _push_away(vx, vy, ox, oy, d, radius, p.avoid_gain)
    return vx, vy


def _push_away(vx: float, vy: float, ox: float, oy: float, d: float, radius: float, gain: float) -> tuple[float, float]:
    """The walk (vx, vy) pushed away from something at (ox, oy) (robot frame, `d` mm away, inside
    `radius`): the part towards it removed and a step sideways around it."""
    push = gain * (radius - d) / radius
    ux, uy = -ox / d, -oy / d
    toward = (vx * ox + vy * oy) / d
    if toward > 0.0:
        vx -= toward * ox / d * min(1.0, 2.0 * push)
        vy -= toward * oy / d * min(1.0, 2.0 * push)
    vx += push * WALK_MAX_VX * ux
    # straight ahead: step to the side it is not on
    side = -math.copysign(1.0, oy) if oy != 0.0 else 1.0
    vy += push * WALK_MAX_VY * (uy if abs(uy) > 0.2 else 0.6 * side)
    return vx, vy


def _no_push(ctx: Context, s: "Soccer", vx: float, vy: float) -> tuple[float, float]:
    """Remove the part of the walk that goes towards an opponent nearer than `dribble_stop_distance`
    (walking into it would push it: a penalty, and both may fall)."""
    pose = ctx.pose
    me = (pose.x, pose.y, pose.theta)
    stop = s.params.dribble_stop_distance
    for o in s.obstacles:
        if o.teammate or abs(o.x - pose.x) > stop or abs(o.y - pose.y) > stop:
            continue
        ox, oy = to_relative(me, o.x, o.y)
        d = math.hypot(ox, oy)
        if 1.0 < d < stop:
            toward = (vx * ox + vy * oy) / d
            if toward > 0.0:
                vx -= toward * ox / d
                vy -= toward * oy / d
    return vx, vy


def look_at_ground(ctx: Context, rx: float, ry: float) -> None:
    """Point the head at a robot-relative ground point, choosing the camera by distance."""
    req = ctx.request
    d = max(50.0, math.hypot(rx, ry))
    req.head_yaw = _clamp(math.atan2(ry, rx), -2.0, 2.0)
    depression = math.atan2(STAND_TORSO_HEIGHT + NAO.neck_offset_z, d)
    if d < 1000.0:
        req.camera = "bottom"
        pitch = depression - NAO.bottom_camera_pitch
    else:
        req.camera = "top"
        pitch = depression - NAO.top_camera_pitch
    req.head_pitch = _clamp(pitch, math.radians(-38.0), math.radians(29.0))


# ===================================================================================== head ===


class HeadScan(Task):
    """Sweep near then far: the bottom camera looks at the feet, then the top camera at mid distance."""

    def step(self, ctx):
        period = 6.0
        phase = (ctx.frame.sim_time % period) / period
        req = ctx.request
        if phase < 1.0 / 3.0:
            req.camera = "bottom"
            req.head_pitch = math.radians(22.0)
            req.head_yaw = math.radians(60.0) * math.sin(2 * math.pi * 3.0 * phase)
        else:
            req.camera = "top"
            req.head_pitch = math.radians(16.0)
            req.head_yaw = math.radians(100.0) * math.sin(2 * math.pi * 1.5 * (phase - 1.0 / 3.0))


class TrackBall(Task):
    def step(self, ctx):
        look_at_ground(ctx, ctx.ball.rel_x, ctx.ball.rel_y)


class LookAtLandmark(Task):
    """Look at the goal (or, out of the head's reach, the other goal) to localize (report section 7)."""

    def step(self, ctx):
        pose = ctx.pose
        me = (pose.x, pose.y, pose.theta)
        for gx in (ctx.sign * G.half_length, -ctx.sign * G.half_length):
            rx, ry = to_relative(me, gx, 0.0)
            if abs(math.atan2(ry, rx)) < math.radians(110.0):
                look_at_ground(ctx, rx, ry)
                ctx.request.camera = "top"
                ctx.request.head_pitch = math.radians(5.0)
                return None
        return None


class ActiveHead(Task):
    """The ball when the ball is uncertain, landmarks when the pose is, alternating by need."""

    def __init__(self, **params):
        super().__init__(**params)
        self.mode_since = 0.0
        self.mode = "ball"

    def state_vars(self):
        return {"mode": self.mode}

    def step(self, ctx):
        p: SoccerParams = ctx.soccer.params
        ball, pose, t = ctx.ball, ctx.pose, ctx.frame.sim_time
        if not ball.valid or ball.age > 1.5:
            self.mode = "scan"
            return HeadScan()
        cov = pose.covariance if len(pose.covariance) == 9 else [0.0] * 9
        sigma = math.sqrt(max(0.0, 0.5 * (cov[0] + cov[4])))
        close = math.hypot(ball.rel_x, ball.rel_y) < 700.0
        if sigma > p.pose_uncertain_sigma and not close:
            if self.mode == "ball" and t - self.mode_since > p.ball_look_time:
                self.mode, self.mode_since = "landmark", t
            elif self.mode == "landmark" and t - self.mode_since > p.landmark_look_time:
                self.mode, self.mode_since = "ball", t
            elif self.mode not in ("ball", "landmark"):
                self.mode, self.mode_since = "ball", t
        elif self.mode != "ball":
            self.mode, self.mode_since = "ball", t
        return LookAtLandmark() if self.mode == "landmark" else TrackBall()


# ===================================================================================== body ===


class Stand(Task):
    def step(self, ctx):
        ctx.request.stand = True
        ctx.request.walk_vx = ctx.request.walk_vy = ctx.request.walk_omega = 0.0


class GoToPosition(Task):
    """Walk to a position (supporter, defender, keeper, kick-off waits), around the ball."""

    def step(self, ctx):
        walk_to(ctx, self.params["x"], self.params["y"], self.params.get("theta"), clear_ball=True)


class SearchBall(Task):
    """Walk towards where the ball was last believed, turning while the head scans."""

    def step(self, ctx):
        ball = ctx.ball
        if ball.valid and math.hypot(ball.rel_x, ball.rel_y) > 500.0:
            walk_to(ctx, ball.x, ball.y, None, speed=0.7)
            return None
        req = ctx.request
        req.stand = False
        req.walk_vx = req.walk_vy = 0.0
        req.walk_omega = 0.5 * WALK_MAX_OMEGA


class ApproachAndKick(Task):
    """The report's "approach ball arc to goal" with Algorithm 2 at the ball.

    Phases: `approach` walks an arc around the ball to its back side (as seen from the opponent
    goal) and then to the point behind it, facing the goal; `align` (within kick evaluation range)
    checks the eleven kicks every frame and takes the first valid one as soon as the ball is in the
    kick engine's reach for the chosen leg, or dribbles when an opponent is at the ball; after
    `approach_timeout` the short kick is taken; `kick`/`kicking` wait for the motion engine.
    """

    def __init__(self, **params):
        super().__init__(**params)
        self.phase = "approach"
        self.wait = 0
        self.started = None
        self.dribble_since: float | None = None
        self.pause_until = -1.0
        self.aim = 0.0
        """rad, attack frame: the direction the approach faces"""
        self.contest_side = 0.0
        """+1 / -1: the side of the goal direction the approach aims past an opponent at the ball"""

    def state_vars(self):
        return {"phase": self.phase, "aim": round(math.degrees(self.aim))}

    def step(self, ctx):
        s: Soccer = ctx.soccer
        p = s.params
        req = ctx.request
        req.stand = False
        t = ctx.frame.sim_time
        if self.started is None:
            self.started = t
        if self.phase == "kick":
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            self.wait += 1
            if ctx.sensors.kick_active:
                self.phase, self.wait = "kicking", 0
            elif self.wait > KICK_PHASE_WAIT:
                self.phase, self.wait = "approach", 0
            return None
        if self.phase == "kicking":
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            if not ctx.sensors.kick_active:
                self.phase, self.started = "approach", t
            return None

        f = s.frame
        ball, pose = ctx.ball, ctx.pose
        a_ball = f.point(ball.x, ball.y)
        a_robot = f.point(pose.x, pose.y)
        a_theta = f.angle(pose.theta)
        region = KickRegion(p, opponents=s.opponents_a)
        kicks = kick_options(a_ball, a_theta, s.opponents_a, p, region)
        aim = self.aim = self._aim(s, region, a_ball, kicks[0].heading)
        dist = math.hypot(ball.rel_x, ball.rel_y)
        # the ball touching a walking robot for 3 s is ball holding: time the contact, whatever the
        # phase, and break it by standing still for a moment
        if dist > p.ball_contact_distance:
            self.dribble_since = None
        elif self.dribble_since is None:
            self.dribble_since = t
        if t < self.pause_until:
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            s.kick_reason = "paused at the ball (ball holding rule)"
            return None
        if self.dribble_since is not None and t - self.dribble_since > p.dribble_burst:
            self.pause_until, self.dribble_since = t + p.dribble_pause, None
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            s.kick_reason = "paused at the ball (ball holding rule)"
            return None
        # Algorithm 2 runs once the ball is near enough to kick after a short final alignment
        if dist < p.kick_evaluation_range and ball.rel_x > 0.0 \
                and abs(math.atan2(ball.rel_y, ball.rel_x)) <= math.radians(p.align_ball_bearing):
            self.phase = "align"
            if self._kick_or_align(ctx, s, region, kicks, a_ball, a_theta, t):
                return None
        else:
            self.phase = "approach"
        self._approach(ctx, s, a_ball, a_robot, aim)
        return None

    def _aim(self, s: Soccer, region: KickRegion, a_ball, goal_dir: float) -> float:
        """The direction the approach faces (attack frame): towards the large gap, or, when an
        opponent at the ball stands on that line, the nearest direction a medium kick passes it.

        Two chasers that both come from behind the ball meet face to face, and every kick of either
        then hits the other's legs; aiming past the opponent makes the approach arrive at an angle
        to it. The side chosen is kept while it stays free, so the approach does not swing between
        the two sides of the opponent."""
        p = s.params
        near = [o for o in s.opponents_a if math.hypot(o[0] - a_ball[0], o[1] - a_ball[1]) < p.contest_aim_distance]
        if not near:
            self.contest_side = 0.0
            return goal_dir
        contested = KickRegion(p, opponents=near)

        def free(heading: float) -> bool:
            # what a quick kick asks of its end: it scores, or stays on the field, out of the
            # sideline strips, short of the goal line and away from the own goal
            end = end_point(a_ball, heading, p.medium_distance)
            if contested.blocked_by(a_ball, end) is not None:
                return False
            return region.scores(a_ball, end) or _lands_on_field(region, end, p.edge_buffer)

        if free(goal_dir):
            self.contest_side = 0.0
            return goal_dir
        # the side of the opponent (nearest the ball) a heading passes on
        ox, oy = min(near, key=lambda o: math.hypot(o[0] - a_ball[0], o[1] - a_ball[1]))
        bearing = math.atan2(oy - a_ball[1], ox - a_ball[0])
        step, widest = math.radians(p.contest_aim_step), math.radians(p.contest_aim_max)
        n = int(widest / step + 1e-9)
        candidates = [wrap_angle(goal_dir + sign * k * step) for k in range(1, n + 1) for sign in (1.0, -1.0)]
        if self.contest_side:
            # keep passing on the side chosen before while a heading there is free
            candidates.sort(key=lambda h: math.copysign(1.0, wrap_angle(h - bearing)) != self.contest_side)
        for heading in candidates:
            if free(heading):
                self.contest_side = math.copysign(1.0, wrap_angle(heading - bearing))
                return heading
        self.contest_side = 0.0
        return goal_dir

    # ---- at the ball
    def _kick_or_align(self, ctx, s: Soccer, region: KickRegion, kicks, a_ball, a_theta, t) -> bool:
        p = s.params
        cov = ctx.pose.covariance if len(ctx.pose.covariance) == 9 else [0.0] * 9
        err = heading_error(cov[8], p)
        limit = math.radians(p.kick_angle_inside)
        # kicks the kick engine cannot turn that far from the robot's heading are not options now
        doable = [k for k in kicks if abs(wrap_angle(k.heading - a_theta)) <= limit]
        verdicts = evaluate_kicks(a_ball, doable, err, region)
        s.kicks = verdicts
        chosen = next((v for v in verdicts if v.valid), None)
        req = ctx.request
        ball = ctx.ball
        timed_out = t - self.started > p.approach_timeout
        far_enough = chosen is not None and (chosen.kick.distance > p.short_distance or region.scores(a_ball, chosen.end))
        if not far_enough:
            # no kick longer than the short one: carry the ball on at walking speed instead, along the
            # free line nearest the goal direction (a short kick stands 2.6 s for 0.85 m)
            line = self._dribble_line(ctx, s, region, kicks[0].heading, a_ball, a_theta)
            if line is not None and (chosen is None or p.dribble_over_short_kick):
                why = "no valid kick" if chosen is None else f"only {chosen.kick.name} valid"
                s.kick_choice = "dribble"
                self._dribble(ctx, s, line, a_theta)
                s.kick_reason = f"{why}: dribble {math.degrees(wrap_angle(line - kicks[0].heading)):.0f} deg off the goal line"
                self.phase = "dribble"
                return True
        if chosen is None and any(math.hypot(ox - a_ball[0], oy - a_ball[1]) < p.quick_kick_opponent_distance
                                  for ox, oy in s.opponents_a):
            # an opponent at the ball and nothing valid: no time to circle; the first kick that no
            # opponent stands in the way of and that stays on the field and away from the own goal
            chosen = self._quick_kick(region, doable, a_ball, kicks[0].heading)
            if chosen is not None:
                s.kick_reason = "quick kick: opponent at the ball"
        if chosen is None and timed_out:
            # the short kick: straight, or to a side, one that keeps the ball on the field and away
            # from the own goal, preferably where no opponent stands in the way; none such: circle on
            shorts = [(k, end_point(a_ball, k.heading, k.distance)) for k in kicks
                      if k.name in ("short_straight", "short_leftward", "short_rightward")]
            stays = [(k, end) for k, end in shorts if region.scores(a_ball, end) or _lands_on_field(region, end, 0.5 * p.edge_buffer)]
            free = [(k, end) for k, end in stays if region.blocked_by(a_ball, end) is None]
            if free or stays:
                short, end = (free or stays)[0]
                chosen = KickVerdict(short, end, False, "fallback")
                s.kick_reason = f"approach timed out: {short.name}"
        if chosen is None:
            # no valid kick from here: keep circling towards the goal direction
            return False
        rel_heading = wrap_angle(chosen.kick.heading - a_theta)
        five = math.radians(p.kick_angle_outside)
        if rel_heading > five:
            leg = "right"
        elif rel_heading < -five:
            leg = "left"
        else:
            leg = "left" if ball.rel_y >= 0.0 else "right"
        reach = s.reach
        if ball.age > p.kick_ball_age:
            # the ball at the feet is an old belief: stand and look before swinging at it
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            s.kick_reason = f"ball not seen for {ball.age:.1f} s: looking before the kick"
            return True
        speed = math.hypot(ball.vx, ball.vy)
        if speed > p.kick_ball_speed:
            # a rolling ball is gone from the spot by the time the foot gets there
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            s.kick_reason = f"ball rolling at {speed:.0f} mm/s: waiting before the kick"
            return True
        if reach.reachable(leg, rel_heading, ball.rel_x, ball.rel_y, p.kick_reach_margin) \
                and s.strength.at(leg, rel_heading, chosen.kick.distance, ball.rel_x, ball.rel_y)[0] >= p.kick_min_strength:
            req.kick, req.kick_leg = True, leg
            req.kick_heading, req.kick_distance = rel_heading, chosen.kick.distance
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            s.kick_choice = chosen.kick.name
            if not s.kick_reason:
                s.kick_reason = "first valid kick in order" if chosen.valid else s.kick_reason
            # an opponent that reaches the ball before the full kick's foot does (1.4 s) blocks it:
            # the fast kick's foot meets the ball after 0.5 s
            near = min([math.hypot(ox - a_ball[0], oy - a_ball[1]) for ox, oy in s.opponents_a], default=math.inf)
            if near < p.fast_kick_opponent_distance:
                req.kick_fast = True
                s.kick_reason += f" (fast kick: an opponent {near / 1000.0:.2f} m from the ball)"
            self.phase, self.wait = "kick", 0
            return True
        # a valid kick exists: step the ball onto the kicking foot, to the spot deepest inside the kick
        # engine's reach for this direction, without turning away (inside the reach but where the
        # foot meets it weakly, e.g. at the reach's far edge, the kick would roll a third as far)
        spot_x, spot_y = reach.spot(leg, rel_heading)
        ex, ey = ball.rel_x - spot_x, ball.rel_y - spot_y
        vx, vy = _no_push(ctx, s, _clamp(p.align_gain * ex, -60.0, p.align_max_vx), _clamp(p.align_gain * 1.25 * ey, -p.align_max_vy, p.align_max_vy))
        req.walk_vx, req.walk_vy = vx, vy
        req.walk_omega = 0.0
        s.kick_reason = f"aligning for {chosen.kick.name}" + (f" ({s.kick_reason})" if s.kick_reason else "")
        return True

    def _quick_kick(self, region: KickRegion, kicks, a_ball, goal_dir: float) -> KickVerdict | None:
        """The first kick whose intended line no opponent blocks, that ends on the field (out of the
        sideline strips) or scores, at most `quick_kick_goal_angle` off the goal direction and away
        from the own goal (the heading extremes are not checked: no time to line up)."""
        p = region.p
        for k in kicks:
            end = end_point(a_ball, k.heading, k.distance)
            if not region.scores(a_ball, end) and (abs(wrap_angle(k.heading - goal_dir)) > math.radians(p.quick_kick_goal_angle)
                                                   or not _lands_on_field(region, end, p.edge_buffer)):
                continue
            if region.blocked_by(a_ball, end) is None:
                return KickVerdict(k, end, False, "quick")
        return None

    def _dribble_line(self, ctx, s: Soccer, region: KickRegion, goal_dir: float, a_ball, a_theta) -> float | None:
        """The dribble direction (attack frame): of the lines within `dribble_max_turn` of the robot's
        heading, the one nearest the goal direction that no opponent stands near and that keeps the
        ball on the field; None when the ball is not in front of the robot or no line is free."""
        p = s.params
        ball = ctx.ball
        if ball.rel_x <= 0.0 or abs(math.atan2(ball.rel_y, ball.rel_x)) > math.radians(p.dribble_ball_bearing):
            return None
        turn = math.radians(p.dribble_max_turn)
        want = wrap_angle(goal_dir - a_theta)
        first = _clamp(want, -turn, turn)
        candidates = [first] + sorted((k * turn / 2.0 for k in (-2, -1, 0, 1, 2)), key=lambda e: abs(e - want))
        half_width = region.field.half_width - 0.5 * p.edge_buffer
        off_goal = math.radians(p.dribble_goal_angle)
        for e in candidates:
            heading = a_theta + e
            if abs(wrap_angle(heading - goal_dir)) > off_goal:
                continue
            ahead = end_point(a_ball, heading, p.dribble_look_ahead)
            if ahead[0] <= a_ball[0] - 100.0 or abs(ahead[1]) > half_width:
                continue
            if ahead[0] >= region.goal_x and abs(ahead[1]) > region.post_y and not region.scores(a_ball, ahead):
                continue
            if all(segment_distance(o, a_ball, ahead) > p.dribble_clearance for o in s.opponents_a):
                return wrap_angle(heading)
        return None

    def _dribble(self, ctx, s: Soccer, line: float, a_theta: float) -> None:
        """Walk the ball along `line` (attack frame): keep it centred in front and turn onto the line;
        never walk into an opponent (that would push it)."""
        p = s.params
        ball = ctx.ball
        req = ctx.request
        e = wrap_angle(line - a_theta)
        c, sn = math.cos(e), math.sin(e)
        across = -ball.rel_x * sn + ball.rel_y * c  # the ball's offset from the robot's line along `line`
        along_speed = p.dribble_speed * (1.0 if abs(across) < 50.0 else 0.5)
        across_speed = _clamp(2.0 * across, -WALK_MAX_VY, WALK_MAX_VY)
        vx = along_speed * c - across_speed * sn
        vy = along_speed * sn + across_speed * c
        vx, vy = _no_push(ctx, s, *_avoid(ctx, vx, vy, teammates_only=True))
        req.walk_vx = _clamp(vx, -WALK_MAX_VX, WALK_MAX_VX)
        req.walk_vy = _clamp(vy, -WALK_MAX_VY, WALK_MAX_VY)
        req.walk_omega = _clamp(1.5 * e, -0.6, 0.6)

    # ---- on the way
    def _approach(self, ctx, s: Soccer, a_ball, a_robot, aim: float) -> None:
        p = s.params
        f = s.frame
        bx, by = a_ball
        around = math.atan2(a_robot[1] - by, a_robot[0] - bx)  # where the robot is, seen from the ball
        behind = wrap_angle(aim + math.pi)
        off = wrap_angle(around - behind)
        r = math.hypot(a_robot[0] - bx, a_robot[1] - by)
        # near the ball the chaser contests it: it keeps clear of teammates only
        near = "teammates" if r < p.contest_distance else "all"
        if abs(off) > math.radians(50.0) and r < 2.0 * p.circle_radius + 400.0:
            # on the arc: step round the ball towards its back side, facing the ball
            step = -math.copysign(math.radians(40.0), off)
            ang = around + step
            tx, ty = bx + p.circle_radius * math.cos(ang), by + p.circle_radius * math.sin(ang)
            face = math.atan2(by - ty, bx - tx)
            fx, fy = f.field_point(tx, ty)
            walk_to(ctx, fx, fy, f.field_angle(face), avoid=near)
            return
        tx, ty = bx - p.approach_distance * math.cos(aim), by - p.approach_distance * math.sin(aim)
        if r > 2.0 * p.circle_radius + 400.0 and abs(off) > math.radians(50.0):
            # far away on the wrong side: walk to a point beside the ball first, not through it
            side = math.copysign(1.0, off)
            tx, ty = bx + p.circle_radius * 1.5 * math.cos(behind + side * math.radians(80.0)), by + p.circle_radius * 1.5 * math.sin(behind + side * math.radians(80.0))
        fx, fy = f.field_point(tx, ty)
        walk_to(ctx, fx, fy, f.field_angle(aim), avoid=near)


# ==================================================================================== roles ===


class Chaser(Task):
    def step(self, ctx):
        ball = ctx.ball
        if not ball.valid or ball.age > 3.0:
            return SearchBall()
        s: Soccer = ctx.soccer
        a_ball = s.frame.point(ball.x, ball.y)
        if s.kickoff_wait:
            # the opponents' kick-off: wait outside the centre circle, on the own half, facing the ball
            ax, ay = s.frame.point(ctx.pose.x, ctx.pose.y)
            around = math.atan2(ay, ax)
            if abs(around) < math.pi / 2:
                around = math.copysign(math.pi / 2, around)
            r = G.centre_circle_radius + s.params.kickoff_circle_margin
            fx, fy = s.frame.field_point(r * math.cos(around), r * math.sin(around))
            return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=round(s.frame.field_angle(around + math.pi), 1))
        if _in_own_penalty_area(a_ball, margin=0.0):
            # the keeper's ball: wait at the edge of the area (a field player in it is an illegal defender)
            ex = -G.half_length + G.penalty_area_depth + 250.0
            fx, fy = s.frame.field_point(ex, _clamp(a_ball[1], -G.penalty_area_width / 2, G.penalty_area_width / 2))
            return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=None)
        return ApproachAndKick()


class Supporter(Task):
    """Beside the ball (`supporter_back` behind it; by default a little ahead), towards the
    field's centre: ready for rebounds and loose balls, and for the ball the chaser's kick sends
    forward.
    A wing supporter (two supporters, each hearing no teammate) takes the ball's outer side, so
    the two do not walk to one spot and push each other over."""

    def step(self, ctx):
        s: Soccer = ctx.soccer
        p = s.params
        ball = ctx.ball
        wing = self.params.get("wing", False)
        if not ball.valid or ball.age > 4.0:
            fx, fy = s.frame.field_point(-500.0, -p.supporter_side if wing else 0.0)
            return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=None)
        bx, by = s.frame.point(ball.x, ball.y)
        side = -1.0 if by > 0 else 1.0
        if wing:
            side = -side
        x = _clamp(bx - p.supporter_back, -G.half_length + G.penalty_area_depth + 300.0, G.half_length - 800.0)
        y = _clamp(by + side * p.supporter_side, -G.half_width + 400.0, G.half_width - 400.0)
        fx, fy = s.frame.field_point(x, y)
        face = math.atan2(ball.y - fy, ball.x - fx)
        return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=round(face, 1))


class Defender(Task):
    """Between the ball and the own goal, outside the own penalty area."""

    def step(self, ctx):
        s: Soccer = ctx.soccer
        p = s.params
        ball = ctx.ball
        gx = -G.half_length
        if not ball.valid or ball.age > 4.0:
            bx, by = 0.0, 0.0
        else:
            bx, by = s.frame.point(ball.x, ball.y)
        ang = math.atan2(by, bx - gx)
        x = gx + p.defender_distance * math.cos(ang)
        y = p.defender_distance * math.sin(ang)
        x = max(x, -G.half_length + G.penalty_area_depth + 250.0)
        y = _clamp(y, -G.half_width + 300.0, G.half_width - 300.0)
        fx, fy = s.frame.field_point(x, y)
        face = math.atan2(ball.y - fy, ball.x - fx) if ball.valid else s.frame.field_angle(0.0)
        return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=round(face, 1))


class Keeper(Task):
    """On the line from the goal centre to the ball; clears balls in (or just outside) its area,
    but does not leave the area to fight a teammate for the ball."""

    def step(self, ctx):
        s: Soccer = ctx.soccer
        p = s.params
        ball = ctx.ball
        gx = -G.half_length
        if ball.valid and ball.age < 3.0:
            bx, by = s.frame.point(ball.x, ball.y)
            if _in_own_penalty_area((bx, by), margin=p.keeper_clear_margin):
                teammate_at_ball = any(o.teammate and math.hypot(*_diff(s.frame.point(o.x, o.y), (bx, by))) < 350.0
                                       for o in s.obstacles)
                if not (teammate_at_ball and not _in_own_penalty_area((bx, by), margin=0.0)):
                    return ApproachAndKick()
            ang = math.atan2(by, bx - gx)
            x, y = gx + p.keeper_distance * math.cos(ang), p.keeper_distance * math.sin(ang)
            fx, fy = s.frame.field_point(x, y)
            return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=round(s.frame.field_angle(ang), 1))
        fx, fy = s.frame.field_point(gx + p.keeper_distance, 0.0)
        return GoToPosition(x=round(fx, -1), y=round(fy, -1), theta=round(s.frame.field_angle(0.0), 1))


def _keep_out_of_own_penalty_area(ctx: Context, margin: float) -> None:
    """A field player in its own penalty area is an illegal defender: within `margin` of the area
    the part of any walk that goes into it is removed, and from inside the robot walks out over the
    nearer edge (the front or the side)."""
    if margin <= 0.0:
        return
    s: Soccer = ctx.soccer
    pose, req = ctx.pose, ctx.request
    ax, ay = s.frame.point(pose.x, pose.y)
    out_front = ax - (-G.half_length + G.penalty_area_depth)  # > 0: in front of the area
    out_side = abs(ay) - G.penalty_area_width / 2  # > 0: beside it
    if out_front > margin or out_side > margin:
        return
    th = s.frame.angle(pose.theta)
    c, sn = math.cos(th), math.sin(th)
    wx, wy = c * req.walk_vx - sn * req.walk_vy, sn * req.walk_vx + c * req.walk_vy  # attack frame
    side = 1.0 if ay >= 0.0 else -1.0
    if out_front >= out_side:
        wx = max(wx, 0.0 if out_front > 0.0 else 0.6 * WALK_MAX_VX)
    else:
        wy = side * max(side * wy, 0.0 if out_side > 0.0 else 0.6 * WALK_MAX_VY)
    if req.kick and max(out_front, out_side) < 0.0:
        req.kick = False  # no kick from inside: walk out first
    req.walk_vx, req.walk_vy = c * wx + sn * wy, -sn * wx + c * wy
    req.stand = False if (req.walk_vx or req.walk_vy) else req.stand
    ctx.trace.append(f"own penalty area: {'inside' if max(out_front, out_side) < 0 else 'at its edge'}, not walking in")


def _diff(a, b):
    return (a[0] - b[0], a[1] - b[1])


def _in_own_penalty_area(a: tuple[float, float], margin: float) -> bool:
    return a[0] <= -G.half_length + G.penalty_area_depth + margin and abs(a[1]) <= G.penalty_area_width / 2 + margin


class Playing(Task):
    def step(self, ctx):
        role = ctx.soccer.role
        if role == R.KEEPER:
            return Keeper()
        if role == R.CHASER:
            return Chaser()
        if role == R.SUPPORTER:
            return Supporter(wing=True) if ctx.soccer.wing else Supporter()
        return Defender()


class Ready(Task):
    def step(self, ctx):
        x, y, th = ready_position(ctx.ident.player, ctx.game.kicking_team == ctx.ident.team, ctx.sign)
        return GoToPosition(x=x, y=y, theta=th)


class PlaySoccer(Task):
    def step(self, ctx):
        if ctx.penalized:
            return Stand(mode="penalized")
        state = ctx.game.state
        if state == "ready":
            return Ready()
        if state == "playing":
            return Playing()
        return Stand(mode=state)


# =================================================================================== module ===


def _add_unless_near(obstacles: list[Obstacle], x: float, y: float, radius: float, teammate: bool = False) -> None:
    """Append an obstacle at (x, y) (field, mm) unless one is already within `radius` of it."""
    hypot = math.hypot
    for o in obstacles:
        if hypot(x - o.x, y - o.y) < radius:
            return
    obstacles.append(Obstacle(x, y, teammate))


class SoccerBehaviour(Module):
    """Behaviour provider: the report's soccer (roles, kick region, kick selection, active head)."""

    requires = (FrameInfo, GameState, RobotIdentity, RobotPose, TeamBallModel)
    uses = (SensorReadings, OpponentModel, TeamMessagesIn, RobotPercept)
    provides = (MotionRequest, BehaviourTrace)
    thread = COGNITION
    Params = SoccerParams
    data_files = {"kick_reach": "json", "kick_strength": "json"}

    def __init__(self, memory, rng, params=None, data=None):
        super().__init__(memory, rng, params, data)
        self.reach = KickReach.from_dict(self.data["kick_reach"])
        self.strength = KickStrength.from_dict(self.data["kick_strength"])
        self.root = PlaySoccer()
        self.head = ActiveHead()
        self.role = ""
        self.playing_since = -1.0
        """s: when the game state last turned to playing"""
        self.state = ""
        self.seen_mates: list[tuple[float, float, float]] = []
        """(s, field x, y mm): teammates seen lately (band colour), for a robot that hears none"""

    def update(self) -> None:
        m = self.memory
        p: SoccerParams = self.params
        gs = m.get(GameState)
        ident = m.get(RobotIdentity)
        pose = m.get(RobotPose)
        ball = m.get(TeamBallModel)
        frame = m.get(FrameInfo)
        sign = attack_sign(gs, ident.team)
        f = AttackFrame(sign)
        ti = gs.team_info(ident.team)
        penalized = ti.penalized(ident.player)
        soccer = Soccer(params=p, frame=f, reach=self.reach, strength=self.strength)
        if gs.state == "playing" and self.state != "playing":
            self.playing_since = frame.sim_time
        self.state = gs.state
        soccer.kickoff_wait = (gs.state == "playing" and gs.kicking_team not in ("", ident.team)
                               and frame.sim_time - self.playing_since < p.kickoff_wait
                               and ball.valid and math.hypot(ball.x, ball.y) < p.kickoff_ball_moved)
        players, soccer.obstacles = self._team(m, ident, pose, frame.sim_time, f, penalized)
        opponents = [(o.x, o.y) for o in m.get(OpponentModel).opponents]
        soccer.opponents_a = [f.point(x, y) for x, y in opponents]
        me_pose = (pose.x, pose.y, pose.theta)
        soccer.obstacles += [Obstacle(x, y) for x, y in opponents]
        obstacles = soccer.obstacles
        now = frame.sim_time
        memory = p.seen_teammate_memory
        mates = self.seen_mates = [s for s in self.seen_mates if now - s[0] <= memory]
        for r in m.get(RobotPercept).robots:
            x, y = to_field(me_pose, r.rel_x, r.rel_y)
            if r.team == ident.team:
                mates.append((now, x, y))
            _add_unless_near(obstacles, x, y, 400.0)
        a_ball = f.point(ball.x, ball.y) if ball.valid else None
        timeout = p.teammate_timeout
        heard = any(pl.silent <= timeout and not pl.penalized for pl in players[1:])
        if not heard:
            # no teammate's pose by message: the teammates seen lately, where they were last seen,
            # are walked around too (one behind the robot, or beside it out of the camera's view,
            # is still there); the newest sighting of each, older ones farther than 250 mm from it
            for _, x, y in reversed(mates):  # newest first: a teammate's older sightings fall near it
                _add_unless_near(obstacles, x, y, 250.0, teammate=True)
        seen, benched = ((), ()) if heard else ([f.point(x, y) for _, x, y in mates], ti.penalized_players())
        assignment = R.assign_roles(players, a_ball, soccer.opponents_a, p, seen, benched)
        self.role = "" if penalized else assignment.roles.get(ident.player, R.DEFENDER)
        soccer.role = self.role
        soccer.wing = not heard and self.role == R.SUPPORTER and ident.player != 3
        ctx = Context(frame=frame, game=gs, ident=ident, pose=pose, ball=ball, sensors=m.get(SensorReadings),
                      sign=sign, penalized=penalized, soccer=soccer, request=MotionRequest())
        self.root.run(ctx)
        if self.role not in ("", R.KEEPER) and gs.state == "playing":
            _keep_out_of_own_penalty_area(ctx, p.own_area_margin)
        self.head.run(ctx)
        m.set(ctx.request)
        src = ball.source if ball.source != "teammate" else f"teammate {ball.source_player}"
        m.set(BehaviourTrace(
            lines=ctx.trace, role=self.role, role_reason=assignment.reason, ball_source=src,
            kicks=[KickOption(name=v.kick.name, distance=v.kick.distance, heading=f.field_angle(v.kick.heading),
                              end_x=f.sign * v.end[0], end_y=f.sign * v.end[1], valid=v.valid, reason=v.reason)
                   for v in soccer.kicks],
            kick_choice=soccer.kick_choice, kick_reason=soccer.kick_reason,
        ))

    def _team(self, m, ident, pose, now: float, f: AttackFrame, penalized: bool):
        """The team as this robot knows it (attack frame) and the teammates as obstacles (field frame)."""
        ax, ay = f.point(pose.x, pose.y)
        players = [R.Player(ident.player, ax, ay, f.angle(pose.theta), fallen=m.get(SensorReadings).fallen,
                            penalized=penalized, claimed=self.role)]
        obstacles = []
        me, sign, angle, timeout = ident.player, f.sign, f.angle, self.params.teammate_timeout
        for msg in m.get(TeamMessagesIn).latest:
            if msg.player == me:
                continue
            silent = max(0.0, now - msg.sent_time)
            # (number, attack-frame x, y, theta, fallen, penalized, claimed role, silent)
            players.append(R.Player(msg.player, sign * msg.x, sign * msg.y, angle(msg.theta), msg.fallen, msg.penalized, msg.role, silent))
            if silent <= timeout and not msg.penalized:
                obstacles.append(Obstacle(msg.x, msg.y, True, msg.role == R.CHASER))
        return players, obstacles
