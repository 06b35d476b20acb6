"""A simple but real soccer player, built from tasks.

PlaySoccer calls a task per game state. Ready: walk to the legal kick-off position. Playing:
the keeper guards its goal and clears balls that come close; player 4 (striker) goes to the
ball and kicks it towards the opponent goal; players 2 and 3 defend their side of the own half
and take the ball when it is in their zone. The head tracks the ball when it is known and scans
otherwise, switching to the bottom camera for close balls.
"""

from __future__ import annotations

import math

from agent.behaviour.task import Context, Task
from spl.rules import attack_sign, ready_position
from agent.framework.module import COGNITION, Module
from agent.memory.blocks import (
    BallModel,
    BehaviourTrace,
    FrameInfo,
    GameState,
    MotionRequest,
    RobotIdentity,
    RobotPose,
    SensorReadings,
)
from spl.field import SPL_2011
from spl.nao import NAO, STAND_TORSO_HEIGHT, WALK_MAX_OMEGA, WALK_MAX_VX, WALK_MAX_VY
from spl import geometry
from spl.geometry import wrap_angle
from spl.records import integer, quantity, record

@record
class BasicSoccerParams:
    """The simple soccer player: walking to poses, pointing the head, approaching and kicking, the roles' positions."""

    face_walk_distance: float = quantity(600.0, "mm", "farther from a target pose than this the robot faces where it walks, nearer it turns to the target heading")
    face_walk_min_distance: float = quantity(150.0, "mm", "nearer than this to a target without heading the robot keeps its heading")
    slowdown_distance: float = quantity(300.0, "mm", "the walk slows down linearly within this distance of the target")
    turn_first_angle: float = quantity(0.6, "rad", "far from the target and turned more than this, the robot turns before it walks")
    turn_first_distance: float = quantity(600.0, "mm", "... far: farther than this")
    turn_first_speed_factor: float = quantity(0.3, "", "forward speed share while turning first")
    turn_gain: float = quantity(1.5, "1/s", "turn speed per rad of heading error")
    stand_distance: float = quantity(60.0, "mm", "nearer than this to the target pose (and within stand_angle) the robot stands")
    stand_angle: float = quantity(0.1, "rad", "heading error within which the robot stands at its target")
    look_min_distance: float = quantity(50.0, "mm", "ground points nearer than this are looked at as if at this distance")
    look_max_yaw: float = quantity(2.0, "rad", "largest head yaw when looking at a point")
    bottom_camera_distance: float = quantity(1000.0, "mm", "ground points nearer than this are looked at with the bottom camera")
    look_min_pitch: float = quantity(math.radians(-38.0), "rad", "smallest head pitch when looking at a point")
    look_max_pitch: float = quantity(math.radians(29.0), "rad", "largest head pitch when looking at a point")
    track_ball_max_age: float = quantity(1.5, "s", "the head tracks a ball seen within this time, and scans otherwise")
    scan_period: float = quantity(6.0, "s", "one head scan: near sweeps with the bottom camera, then far sweeps with the top camera")
    scan_near_share: float = quantity(1.0 / 3.0, "", "share of the scan period looking near")
    scan_near_pitch: float = quantity(math.radians(22.0), "rad", "head pitch of the near sweeps (bottom camera)")
    scan_near_yaw: float = quantity(math.radians(60.0), "rad", "head yaw amplitude of the near sweeps")
    scan_near_sweeps: float = quantity(3.0, "", "near sweeps (sine periods) per scan period")
    scan_far_pitch: float = quantity(math.radians(16.0), "rad", "head pitch of the far sweeps (top camera)")
    scan_far_yaw: float = quantity(math.radians(100.0), "rad", "head yaw amplitude of the far sweeps")
    scan_far_sweeps: float = quantity(1.5, "", "far sweeps (sine periods) per scan period")
    search_turn_share: float = quantity(0.5, "", "turn speed searching the ball, as a share of the walk's largest")
    approach_behind: float = quantity(250.0, "mm", "the approach walks to this point behind the ball on the line to the target")
    align_distance: float = quantity(450.0, "mm", "nearer than this to the ball and facing the target (align_heading) the robot lines up a foot")
    align_heading: float = quantity(0.35, "rad", "heading error to the target within which the robot lines up")
    align_leave_distance: float = quantity(650.0, "mm", "lining up stops when the ball is farther than this")
    align_leave_front: float = quantity(60.0, "mm", "... or less than this in front of the robot")
    align_leave_heading: float = quantity(0.6, "rad", "... or the heading error exceeds this")
    kick_spot_x: float = quantity(145.0, "mm", "ball distance in front of the torso where the kicking foot meets it")
    foot_y: float = quantity(50.0, "mm", "lateral offset of each foot's centre")
    kick_reach_x_min: float = quantity(120.0, "mm", "nearest ball distance in front of the torso the kick engine reaches")
    kick_reach_x_max: float = quantity(215.0, "mm", "farthest ball distance in front of the torso the kick engine reaches")
    kick_reach_y_min: float = quantity(15.0, "mm", "smallest ball offset to the side of the torso the kick engine reaches (either foot)")
    kick_reach_y_max: float = quantity(105.0, "mm", "largest ball offset to the side of the torso the kick engine reaches")
    kick_angle_inside: float = quantity(math.radians(-25.0), "rad", "a left-foot kick can go this far to the right (inside), mirrored for the right foot")
    kick_angle_outside: float = quantity(math.radians(4.0), "rad", "... and this far to the outside")
    kick_max_distance: float = quantity(3500.0, "mm", "longest kick requested")
    align_gain_x: float = quantity(1.2, "1/s", "forward speed per mm of foot-to-ball error while lining up")
    align_min_vx: float = quantity(-60.0, "mm/s", "slowest forward speed while lining up (backwards)")
    align_max_vx: float = quantity(120.0, "mm/s", "fastest forward speed while lining up")
    align_gain_y: float = quantity(1.5, "1/s", "sideways speed per mm of foot-to-ball error while lining up")
    align_max_vy: float = quantity(60.0, "mm/s", "fastest sideways speed while lining up")
    align_gain_turn: float = quantity(1.2, "1/s", "turn speed per rad of heading error while lining up")
    align_max_turn: float = quantity(0.5, "rad/s", "fastest turn while lining up")
    kick_wait_frames: int = integer(10, "", "frames to wait for the motion engine to start a requested kick")
    target_behind_goal_line: float = quantity(200.0, "mm", "the kick target lies this far behind the opponent goal line")
    striker_ball_max_age: float = quantity(3.0, "s", "the striker plays a ball seen within this time, and searches otherwise")
    defender_ball_max_age: float = quantity(4.0, "s", "defenders use a ball seen within this time")
    defender_line: float = quantity(1500.0, "mm", "defenders stand this far in front of the own goal line")
    defender_home_y: float = quantity(700.0, "mm", "a defender's side offset while the ball is unknown")
    defender_deep_x: float = quantity(-800.0, "mm", "a ball beyond this (towards the own goal, in attack direction) is deep in the own half")
    defender_take_deep_distance: float = quantity(1800.0, "mm", "a defender takes a deep ball on its side within this distance")
    defender_take_distance: float = quantity(500.0, "mm", "a defender takes any ball on its side within this distance")
    defender_follow_y: float = quantity(0.4, "", "share of the ball's y a defender follows")
    defender_side_y: float = quantity(600.0, "mm", "a defender's side offset from the followed y")
    defender_max_y: float = quantity(1600.0, "mm", "largest |y| of a defender's position")
    keeper_ball_max_age: float = quantity(3.0, "s", "the keeper uses a ball seen within this time")
    keeper_clear_distance: float = quantity(1300.0, "mm", "the keeper clears a ball this close to the goal centre")
    keeper_clear_y: float = quantity(1300.0, "mm", "... whose |y| is below this")
    keeper_radius: float = quantity(400.0, "mm", "the keeper stands this far out from the goal centre, towards the ball")


def to_relative(pose: RobotPose, x: float, y: float) -> tuple[float, float]:
    return geometry.to_relative((pose.x, pose.y, pose.theta), x, y)


def walk_to(ctx: Context, x: float, y: float, theta: float | None, speed: float = 1.0) -> float:
    """Omnidirectional walk towards a field pose; returns the remaining distance (mm)."""
    p = ctx.params
    pose = ctx.pose
    rx, ry = to_relative(pose, x, y)
    d = math.hypot(rx, ry)
    heading = math.atan2(ry, rx)
    if theta is None or d > p.face_walk_distance:
        face = heading if d > p.face_walk_min_distance else 0.0
        if theta is not None and d <= p.face_walk_distance:
            face = wrap_angle(theta - pose.theta)
    else:
        face = wrap_angle(theta - pose.theta)
    req = ctx.request
    scale = min(1.0, d / p.slowdown_distance) * speed
    vx = WALK_MAX_VX * scale * math.cos(heading)
    vy = WALK_MAX_VY * scale * math.sin(heading)
    if abs(face) > p.turn_first_angle and d > p.turn_first_distance:
        vx *= p.turn_first_speed_factor  # turn first, then walk
    req.walk_vx, req.walk_vy = vx, vy
    req.walk_omega = max(-WALK_MAX_OMEGA, min(WALK_MAX_OMEGA, p.turn_gain * face))
    req.stand = d < p.stand_distance and abs(face) < p.stand_angle
    return d


def look_at_ground(ctx: Context, rx: float, ry: float) -> None:
    """Point the head at a robot-relative ground point, choosing the camera by distance."""
    p = ctx.params
    req = ctx.request
    d = max(p.look_min_distance, math.hypot(rx, ry))
    req.head_yaw = max(-p.look_max_yaw, min(p.look_max_yaw, math.atan2(ry, rx)))
    cam_h = STAND_TORSO_HEIGHT + NAO.neck_offset_z
    depression = math.atan2(cam_h, d)
    if d < p.bottom_camera_distance:
        req.camera = "bottom"
        pitch = depression - NAO.bottom_camera_pitch
    else:
        req.camera = "top"
        pitch = depression - NAO.top_camera_pitch
    req.head_pitch = max(p.look_min_pitch, min(p.look_max_pitch, pitch))


class Stand(Task):
    def step(self, ctx):
        ctx.request.stand = True
        ctx.request.walk_vx = ctx.request.walk_vy = ctx.request.walk_omega = 0.0


class HeadScan(Task):
    """Sweep near then far: the bottom camera looks at the feet, then the top camera at mid distance."""

    def step(self, ctx):
        p = ctx.params
        period = p.scan_period
        phase = (ctx.frame.sim_time % period) / period
        req = ctx.request
        if phase < p.scan_near_share:
            req.camera = "bottom"
            req.head_pitch = p.scan_near_pitch
            req.head_yaw = p.scan_near_yaw * math.sin(2 * math.pi * p.scan_near_sweeps * phase)
        else:
            req.camera = "top"
            req.head_pitch = p.scan_far_pitch
            req.head_yaw = p.scan_far_yaw * math.sin(2 * math.pi * p.scan_far_sweeps * (phase - p.scan_near_share))


class TrackBall(Task):
    def step(self, ctx):
        look_at_ground(ctx, ctx.ball.rel_x, ctx.ball.rel_y)


class Head(Task):
    """Head control: track a recently seen ball, scan otherwise."""

    def step(self, ctx):
        if ctx.ball.valid and ctx.ball.age < ctx.params.track_ball_max_age:
            return TrackBall()
        return HeadScan()


class GoToPosition(Task):
    def step(self, ctx):
        walk_to(ctx, self.params["x"], self.params["y"], self.params.get("theta"))


class SearchBall(Task):
    """Turn on the spot while the head scans."""

    def step(self, ctx):
        ctx.request.stand = False
        ctx.request.walk_vx = ctx.request.walk_vy = 0.0
        ctx.request.walk_omega = ctx.params.search_turn_share * WALK_MAX_OMEGA


class ApproachAndKick(Task):
    """Walk behind the ball on the line to the target, line up a foot, kick."""

    def __init__(self, **params):
        super().__init__(**params)
        self.phase = "approach"
        self.wait = 0

    def state_vars(self):
        return {"phase": self.phase, "frames": self.frames}

    def step(self, ctx):
        p = ctx.params
        pose, ball = ctx.pose, ctx.ball
        tx, ty = ctx.target
        bx, by = ball.x, ball.y
        aim = math.atan2(ty - by, tx - bx)
        # the point behind the ball
        behind = p.approach_behind
        px, py = bx - behind * math.cos(aim), by - behind * math.sin(aim)
        rbx, rby = ball.rel_x, ball.rel_y
        dist = math.hypot(rbx, rby)
        heading_err = wrap_angle(aim - pose.theta)
        req = ctx.request
        req.stand = False
        if self.phase == "approach":
            if dist < p.align_distance and abs(heading_err) < p.align_heading and rbx > 0:
                self.phase = "align"
            else:
                # swing around the ball when we are on its wrong side
                rx, ry = to_relative(pose, px, py)
                walk_to(ctx, px, py, aim)
                return None
        if self.phase == "align":
            if dist > p.align_leave_distance or rbx < p.align_leave_front or abs(heading_err) > p.align_leave_heading:
                self.phase = "approach"
                return None
            foot = p.foot_y if rby > 0 else -p.foot_y
            ex, ey = rbx - p.kick_spot_x, rby - foot
            # the kick engine takes the ball anywhere in front of a foot and kicks 30 deg inside to
            # 5 deg outside of the kicking leg: take the first kick that points at the target
            leg = "left" if foot > 0 else "right"
            lo, hi = (p.kick_angle_inside, p.kick_angle_outside) if leg == "left" else (-p.kick_angle_outside, -p.kick_angle_inside)
            in_reach = p.kick_reach_x_min <= rbx <= p.kick_reach_x_max and p.kick_reach_y_min <= abs(rby) <= p.kick_reach_y_max
            if in_reach and lo <= heading_err <= hi:
                req.kick = True
                req.kick_leg = leg
                req.kick_heading = heading_err
                req.kick_distance = min(p.kick_max_distance, math.hypot(tx - bx, ty - by))
                req.walk_vx = req.walk_vy = req.walk_omega = 0.0
                self.phase = "kick"
                return None
            req.walk_vx = max(p.align_min_vx, min(p.align_max_vx, p.align_gain_x * ex))
            req.walk_vy = max(-p.align_max_vy, min(p.align_max_vy, p.align_gain_y * ey))
            req.walk_omega = max(-p.align_max_turn, min(p.align_max_turn, p.align_gain_turn * heading_err))
            return None
        if self.phase == "kick":
            # wait for the motion engine to report the kick; give up after a short while
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            self.wait += 1
            if ctx.sensors.kick_active:
                self.phase, self.wait = "kicking", 0
            elif self.wait > p.kick_wait_frames:
                self.phase, self.wait = "approach", 0
            return None
        if self.phase == "kicking":
            req.walk_vx = req.walk_vy = req.walk_omega = 0.0
            if not ctx.sensors.kick_active:
                self.phase = "approach"
        return None


class Striker(Task):
    def step(self, ctx):
        if not ctx.ball.valid or ctx.ball.age > ctx.params.striker_ball_max_age:
            return SearchBall()
        return ApproachAndKick()


class Defender(Task):
    """Hold a spot between the ball and the own goal on one side; take balls in the zone."""

    def step(self, ctx):
        p = ctx.params
        sign, side = ctx.sign, self.params["side"]
        g = SPL_2011
        own_goal_x = -sign * g.half_length
        if not ctx.ball.valid or ctx.ball.age > p.defender_ball_max_age:
            return GoToPosition(x=own_goal_x + sign * p.defender_line, y=side * p.defender_home_y, theta=0.0 if sign > 0 else math.pi)
        bx, by = ctx.ball.x, ctx.ball.y
        deep = (bx * sign) < p.defender_deep_x  # well inside the own half
        # the two defenders split the field at its long axis, so they do not fight each other for the ball
        on_my_side = by * side > 0.0
        dist = math.hypot(ctx.ball.rel_x, ctx.ball.rel_y)
        if on_my_side and ((deep and dist < p.defender_take_deep_distance) or dist < p.defender_take_distance):
            return ApproachAndKick()
        # between ball and goal, in front of the goal, shifted to the own side
        x = own_goal_x + sign * p.defender_line
        y = p.defender_follow_y * by + side * p.defender_side_y
        return GoToPosition(x=round(x, -1), y=round(max(-p.defender_max_y, min(p.defender_max_y, y)), -1), theta=None)


class Keeper(Task):
    def step(self, ctx):
        p = ctx.params
        sign = ctx.sign
        g = SPL_2011
        gx = -sign * g.half_length
        if ctx.ball.valid and ctx.ball.age < p.keeper_ball_max_age:
            bx, by = ctx.ball.x, ctx.ball.y
            near = math.hypot(bx - gx, by) < p.keeper_clear_distance and abs(by) < p.keeper_clear_y
            if near:
                return ApproachAndKick()
            # on the line from the goal centre to the ball, keeper_radius out
            ang = math.atan2(by, bx - gx)
            x, y = gx + p.keeper_radius * math.cos(ang), p.keeper_radius * math.sin(ang)
            return GoToPosition(x=round(x, -1), y=round(y, -1), theta=round(ang, 1))
        return GoToPosition(x=gx + sign * p.keeper_radius, y=0.0, theta=0.0 if sign > 0 else math.pi)


class Playing(Task):
    def step(self, ctx):
        p = ctx.ident.player
        if p == 1:
            return Keeper()
        if p == 4:
            return Striker()
        return Defender(side=1 if p == 2 else -1)


class Ready(Task):
    def step(self, ctx):
        x, y, th = ready_position(ctx.ident.player, ctx.game.kicking_team == ctx.ident.team, ctx.sign)
        return GoToPosition(x=x, y=y, theta=th)


class PlaySoccer(Task):
    def step(self, ctx):
        state = ctx.game.state
        penalized = False
        ti = ctx.game.team_info(ctx.ident.team)
        if ti.penalized(ctx.ident.player):
            penalized = True
        if penalized:
            return Stand(mode="penalized")
        if state == "ready":
            return Ready()
        if state == "playing":
            return Playing()
        return Stand(mode=state)


_ROLE_NAMES = {1: "keeper", 4: "striker"}


class BasicSoccerBehaviour(Module):
    """Behaviour provider: the task hierarchy above, plus head control in parallel."""

    requires = (FrameInfo, GameState, RobotIdentity, RobotPose, BallModel)
    uses = (SensorReadings,)
    provides = (MotionRequest, BehaviourTrace)
    thread = COGNITION
    Params = BasicSoccerParams

    def __init__(self, memory, rng, params=None):
        super().__init__(memory, rng, params)
        self.root = PlaySoccer()
        self.head = Head()

    def update(self) -> None:
        m = self.memory
        gs = m.get(GameState)
        ident = m.get(RobotIdentity)
        sign = attack_sign(gs, ident.team)
        g = SPL_2011
        ctx = Context(
            frame=m.get(FrameInfo), game=gs, ident=ident, pose=m.get(RobotPose), ball=m.get(BallModel),
            sensors=m.get(SensorReadings), sign=sign, target=(sign * (g.half_length + self.params.target_behind_goal_line), 0.0),
            request=MotionRequest(), params=self.params,
        )
        self.root.run(ctx)
        self.head.run(ctx)
        m.set(ctx.request)
        role = _ROLE_NAMES.get(ident.player, "defender")
        m.set(BehaviourTrace(lines=ctx.trace, role=role))
