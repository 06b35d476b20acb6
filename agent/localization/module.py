"""`MultiModelLocalization`: the multi-model UKF as a cognition module.

Each camera frame: game-state driven resets, odometry time update, a kick split when a kick
starts, the percepts and teammates' balls as measurements, kidnap check, then the best model is
published as `RobotPose` + `BallModel` and every model is logged in `LocalizationModels`.

Kick trigger: the rising edge of `SensorReadings.kick_active` (the motion engine really started
a kick), applied `kick_contact_delay` seconds later (when the foot reaches the ball). Heading and
distance come from the latest `MotionRequest` that asked for a kick (`kick_heading`,
`kick_distance`); a kick without such a request uses heading 0 and `default_kick_distance`.
"""

from __future__ import annotations

import math

import numpy as np

from spl.rules import attack_sign, initial_position, ready_position, sideline_entry_position
from agent.framework.module import COGNITION, Module
from agent.localization.filter import FilterParams, MultiModelFilter
from agent.localization.measurements import BALL_VX, BALL_VY, BALL_X, BALL_Y, THETA, X, Y
from spl.geometry import wrap_angle
from agent.memory.blocks import (
    BallModel,
    BallPercept,
    FieldFeaturePercept,
    FrameInfo,
    GameState,
    GoalPercept,
    MotionRequest,
    RobotIdentity,
    RobotPercept,
    RobotPose,
    SensorReadings,
    TeamMessagesIn,
)
from agent.memory.localization_blocks import LocalizationHypothesis, LocalizationModels
from spl.records import integer, nested, quantity, record

@record
class LocalizationParams:
    """The multi-model UKF as a module: resets by game state and body events, per-frame caps, percept filters."""

    kick_contact_delay: float = quantity(0.3, "s", "a started kick is applied to the ball this long after it starts (foot contact)")
    pickup_time: float = quantity(0.5, "s", "both feet off the ground this long: the robot was picked up")
    fall_heading_sigma: float = quantity(0.3, "rad", "heading sigma added when the robot falls")
    initial_position_sigma: float = quantity(250.0, "mm", "position sigma of the start-up, sideline and kick-off hypotheses")
    initial_heading_sigma: float = quantity(0.2, "rad", "heading sigma of those hypotheses")
    initial_convention_weight: float = quantity(0.4, "", "start-up weight of the initial-position convention")
    initial_sideline_weight: float = quantity(0.4, "", "start-up weight of the sideline entries (shared between them)")
    initial_kickoff_weight: float = quantity(0.2, "", "start-up weight of the kick-off position")
    set_ball_sigma: float = quantity(150.0, "mm", "ball sigma at the centre mark in set")
    set_placement_weight: float = quantity(0.3, "", "weight of the hypothesis that the referee placed the robot in set")
    ball_valid_age: float = quantity(3.0, "s", "the ball is valid while seen (or shared) within this time")
    pose_valid_sigma: float = quantity(1000.0, "mm", "the pose is valid while its position sigma is below this")
    max_lines_per_frame: int = integer(4, "", "longest field lines used per frame (CPU bound)")
    max_intersections_per_frame: int = integer(3, "", "nearest intersections used per frame (CPU bound)")
    robot_line_clearance: float = quantity(350.0, "mm", "a line passing this close to a seen robot is not used (robots' white bodies)")
    robot_intersection_clearance: float = quantity(400.0, "mm", "an intersection this close to a seen robot is not used")
    circle_line_margin: float = quantity(250.0, "mm", "a line with both ends this close to the seen centre circle is not used (arcs)")
    contact_distance: float = quantity(400.0, "mm", "odometry is unreliable while another robot (seen, or a teammate by its message) is this close")
    contact_message_age: float = quantity(1.0, "s", "teammates' messages younger than this count for the contact test")
    robot_memory: float = quantity(1.5, "s", "a robot seen this recently still clears lines and intersections near where it was (its band may have left the image while its legs show)")
    robot_memory_interval: float = quantity(0.25, "s", "a seen robot is remembered on the field once per this interval")
    teammate_clearance_age: float = quantity(1.0, "s", "teammates' messages younger than this clear lines and intersections near their poses")
    filter: FilterParams = nested(FilterParams, "the multi-model filter")


class MultiModelLocalization(Module):
    requires = (FrameInfo, SensorReadings, GameState, RobotIdentity, BallPercept, GoalPercept, FieldFeaturePercept)
    uses = (TeamMessagesIn, MotionRequest, RobotPercept)
    provides = (RobotPose, BallModel, LocalizationModels)
    thread = COGNITION
    Params = LocalizationParams

    def __init__(self, memory, rng, params=None):
        super().__init__(memory, rng, params)
        self.filter = MultiModelFilter(self.params.filter)
        self._started = False
        self._last_time = 0.0
        self._last_odometry = (0.0, 0.0, 0.0)
        self._last_state = ""
        self._last_first_half = True
        self._was_penalized = False
        self._airborne = 0.0
        self._picked_up = False
        self._was_fallen = False
        self._was_kicking = False
        self._pending_kick: float | None = None
        self._kick_request = (0.0, 0.0)
        self._ball_seen_time = -1e9
        self._remembered_robots: list[tuple[float, float, float]] = []  # (time, field x, field y)
        self._shared_ball_time = -1e9

    # ------------------------------------------------------------------------ beliefs ---
    def _pose_sigma(self):
        return (self.params.initial_position_sigma, self.params.initial_position_sigma, self.params.initial_heading_sigma)

    def _sideline_hypotheses(self, gs: GameState, ident: RobotIdentity, total: float, origin: str):
        sign = attack_sign(gs, ident.team)
        entries = sideline_entry_position(ident.player, sign, self.filter.field)
        return [(e, self._pose_sigma(), total / len(entries), origin) for e in entries]

    def _ready_hypothesis(self, gs: GameState, ident: RobotIdentity, weight: float, origin: str):
        sign = attack_sign(gs, ident.team)
        kicking = gs.kicking_team == ident.team
        player = min(max(ident.player, 1), 4)
        return (ready_position(player, kicking, sign, self.filter.field), self._pose_sigma(), weight, origin)

    def _initial_hypotheses(self, gs: GameState, ident: RobotIdentity, weight: float) -> list:
        """The initial-state position convention (spl.rules.initial_position), if defined."""
        sign = attack_sign(gs, ident.team)
        return [(initial_position(min(max(ident.player, 1), 4), sign, self.filter.field), self._pose_sigma(), weight, "init:initial")]

    def _initial_belief(self, gs: GameState, ident: RobotIdentity) -> None:
        """Start-up belief: in initial/ready the robot stands where robots are put at the start
        (the initial-position convention, either sideline entry) or already at its kick-off
        position; in set at its kick-off position; otherwise anywhere (the spread grid)."""
        f = self.filter
        if gs.state in ("initial", "ready", "finished"):
            hyps = (
                self._initial_hypotheses(gs, ident, self.params.initial_convention_weight)
                + self._sideline_hypotheses(gs, ident, self.params.initial_sideline_weight, "init:sideline")
                + [self._ready_hypothesis(gs, ident, self.params.initial_kickoff_weight, "init:kickoff")]
            )
            f.reset(hyps, ball=(0.0, 0.0), ball_sigma=f.p.ball_lost_sigma, event="reset:initial")
        elif gs.state == "set":
            f.reset([self._ready_hypothesis(gs, ident, 1.0, "init:kickoff")], ball=(0.0, 0.0),
                    ball_sigma=self.params.set_ball_sigma, event="reset:set")
        else:
            f.reset(f.spread_hypotheses(), ball=(0.0, 0.0), ball_sigma=f.p.ball_lost_sigma, event="reset:unknown")

    def _game_state_events(self, gs: GameState, ident: RobotIdentity, penalized: bool) -> None:
        f = self.filter
        if gs.first_half != self._last_first_half:
            # the next half: the teams have changed sides and every robot is put back on the sideline
            # (or its initial spot); the belief of the half before is where it was, not where it is
            self._initial_belief(gs, ident)
        elif self._was_penalized and not penalized:
            f.reset(self._sideline_hypotheses(gs, ident, 1.0, "reenter:sideline"), event="reset:unpenalized")
        elif gs.state == "set" and self._last_state != "set" and not penalized:
            # the referee may have placed the robot at its kick-off position; the ball is at the centre mark
            f.add([self._ready_hypothesis(gs, ident, self.params.set_placement_weight, "placed:kickoff")], event="set:placement")
            bs = self.params.set_ball_sigma ** 2
            f.means[:, BALL_X:] = 0.0
            f.covs[:, BALL_X:, :] = 0.0
            f.covs[:, :, BALL_X:] = 0.0
            f.covs[:, BALL_X, BALL_X] = f.covs[:, BALL_Y, BALL_Y] = bs
            f.covs[:, BALL_VX, BALL_VX] = f.covs[:, BALL_VY, BALL_VY] = 1.0
        self._last_state = gs.state
        self._last_first_half = gs.first_half

    def _body_events(self, sensors: SensorReadings, dt: float, penalized: bool) -> None:
        f = self.filter
        if not sensors.foot_contact_left and not sensors.foot_contact_right and not sensors.fallen:
            self._airborne += dt
            if self._airborne >= self.params.pickup_time:
                self._picked_up = True
        else:
            self._airborne = 0.0
            if self._picked_up:
                self._picked_up = False
                if not penalized:
                    f.reset(f.spread_hypotheses(), event="reset:pickup")
        if sensors.fallen and not self._was_fallen and f.count:
            f.covs[:, THETA, THETA] += self.params.fall_heading_sigma ** 2
            f.events.append("fallen")
        self._was_fallen = sensors.fallen

    # ----------------------------------------------------------------------- update ---
    def update(self) -> None:
        mem = self.memory
        frame = mem.get(FrameInfo)
        sensors = mem.get(SensorReadings)
        gs = mem.get(GameState)
        ident = mem.get(RobotIdentity)
        f = self.filter
        f.begin_frame()
        now = frame.sim_time
        odo = (sensors.odometry_x, sensors.odometry_y, sensors.odometry_theta)
        penalized = gs.team_info(ident.team).penalized(ident.player)

        if not self._started:
            self._started = True
            self._last_time = now
            self._last_odometry = odo
            self._last_state = gs.state
            self._last_first_half = gs.first_half
            self._initial_belief(gs, ident)
        dt = max(now - self._last_time, 0.0)
        self._last_time = now

        # odometry delta in the robot frame of the previous frame
        ddx, ddy = odo[0] - self._last_odometry[0], odo[1] - self._last_odometry[1]
        c, s = math.cos(self._last_odometry[2]), math.sin(self._last_odometry[2])
        dx, dy = c * ddx + s * ddy, -s * ddx + c * ddy
        dth = float(wrap_angle(odo[2] - self._last_odometry[2]))
        self._last_odometry = odo

        self._game_state_events(gs, ident, penalized)
        self._body_events(sensors, dt, penalized)
        self._was_penalized = penalized
        if not penalized and not self._picked_up:
            f.predict(dx, dy, dth, dt, contact=self._in_contact(ident, now))
            self._kicks(sensors, now)
            if not sensors.fallen:
                # a lying robot's camera looks along the carpet from an unknown height and angle:
                # its percepts are not trusted until it stands again
                self._percepts(now)
                self._shared_balls(ident, now)
            f.check_kidnap()
        self._publish(now)

    def _kicks(self, sensors: SensorReadings, now: float) -> None:
        req = self.memory.get(MotionRequest)
        if req.kick:
            self._kick_request = (req.kick_heading, req.kick_distance)
        if sensors.kick_active and not self._was_kicking:
            self._pending_kick = now + self.params.kick_contact_delay
        self._was_kicking = sensors.kick_active
        if self._pending_kick is not None and now + 1e-9 >= self._pending_kick:
            self._pending_kick = None
            self.filter.kick(*self._kick_request)
            self._kick_request = (0.0, 0.0)

    def _percepts(self, now: float) -> None:
        f = self.filter
        ball = self.memory.get(BallPercept)
        if ball.seen:
            d, b = ball.distance, ball.bearing
            if d <= 0.0:
                d, b = math.hypot(ball.rel_x, ball.rel_y), math.atan2(ball.rel_y, ball.rel_x)
            f.observe_ball(d, b, ball.distance_sigma, ball.bearing_sigma)
            self._ball_seen_time = now
        goal = self.memory.get(GoalPercept)
        singles = list(goal.posts)
        if goal.whole_goal in ("yellow", "blue"):
            mine = [p for p in goal.posts if p.colour == goal.whole_goal]
            if len(mine) >= 2:
                mine.sort(key=lambda p: p.bearing)
                right, left = mine[0], mine[-1]
                f.observe_whole_goal(
                    goal.whole_goal,
                    (left.distance, left.bearing, left.distance_sigma, left.bearing_sigma),
                    (right.distance, right.bearing, right.distance_sigma, right.bearing_sigma),
                )
                singles = [p for p in goal.posts if p.colour != goal.whole_goal]
        for p in singles:
            if p.colour in ("yellow", "blue"):
                f.observe_post(p.colour, p.side, p.distance, p.bearing, p.distance_sigma, p.bearing_sigma)
        feats = self.memory.get(FieldFeaturePercept)
        if feats.centre_circle_seen:
            f.observe_centre_circle(feats.centre_circle_x, feats.centre_circle_y, feats.centre_circle_sigma)
        robots = self._robots_around(now)
        ri = self.params.robot_intersection_clearance
        inters = [i for i in feats.intersections if not any(math.hypot(i.rel_x - x, i.rel_y - y) < ri for x, y in robots)]
        inters = sorted(inters, key=lambda i: i.distance if i.distance > 0 else math.hypot(i.rel_x, i.rel_y))
        for it in inters[: self.params.max_intersections_per_frame]:
            d, b = it.distance, it.bearing
            if d <= 0.0:
                d, b = math.hypot(it.rel_x, it.rel_y), math.atan2(it.rel_y, it.rel_x)
            f.observe_intersection(it.kind, d, b, it.distance_sigma, it.bearing_sigma)
        lines = [ln for ln in feats.lines if not self._spurious_line(ln, robots, feats)]
        lines = sorted(lines, key=lambda ln: -math.hypot(ln.x2 - ln.x1, ln.y2 - ln.y1))
        for ln in lines[: self.params.max_lines_per_frame]:
            f.observe_line(ln.x1, ln.y1, ln.x2, ln.y2, ln.sigma)

    def _robots_around(self, now: float) -> list[tuple[float, float]]:
        """Robot-relative places of robots whose white bodies can give false lines: the robots seen
        now, those seen within `robot_memory` (a robot close by may show only its legs once its band
        leaves the image) and the teammates by their messages."""
        seen = [(r.rel_x, r.rel_y) for r in self.memory.get(RobotPercept).robots]
        b = self.filter.best()
        if b < 0:
            return seen
        x, y, th = (float(self.filter.means[b, k]) for k in (X, Y, THETA))
        c, s = math.cos(th), math.sin(th)
        p = self.params
        kept = [e for e in self._remembered_robots if now - e[0] <= p.robot_memory]
        if seen and (not kept or now - kept[-1][0] >= p.robot_memory_interval - 1e-9):
            kept.extend((now, x + c * rx - s * ry, y + s * rx + c * ry) for rx, ry in seen)
        self._remembered_robots = kept
        ident = self.memory.get(RobotIdentity)
        places = [(fx, fy) for t, fx, fy in kept if t < now]
        places += [(m.x, m.y) for m in self.memory.get(TeamMessagesIn).latest
                   if m.player != ident.player and not m.penalized and now - m.sent_time <= p.teammate_clearance_age]
        return seen + [(c * (fx - x) + s * (fy - y), -s * (fx - x) + c * (fy - y)) for fx, fy in places]

    def _in_contact(self, ident: RobotIdentity, now: float) -> bool:
        """Another robot within `contact_distance`: a teammate by its last message, or any seen robot."""
        d = self.params.contact_distance
        if any(math.hypot(r.rel_x, r.rel_y) < d for r in self.memory.get(RobotPercept).robots):
            return True
        b = self.filter.best()
        if b < 0:
            return False
        x, y = self.filter.means[b, X], self.filter.means[b, Y]
        for m in self.memory.get(TeamMessagesIn).latest:
            if m.player == ident.player or m.penalized or now - m.sent_time > self.params.contact_message_age:
                continue
            if math.hypot(m.x - x, m.y - y) < d:
                return True
        return False

    def _spurious_line(self, ln, robots, feats: FieldFeaturePercept) -> bool:
        """A seen line passing next to a seen robot, or lying on the seen centre circle."""
        clear = self.params.robot_line_clearance
        ex, ey = ln.x2 - ln.x1, ln.y2 - ln.y1
        l2 = ex * ex + ey * ey
        for x, y in robots:
            t = 0.0 if l2 <= 0.0 else min(max(((x - ln.x1) * ex + (y - ln.y1) * ey) / l2, 0.0), 1.0)
            if math.hypot(ln.x1 + t * ex - x, ln.y1 + t * ey - y) < clear:
                return True
        if feats.centre_circle_seen:
            cx, cy = feats.centre_circle_x, feats.centre_circle_y
            r = self.filter.field.centre_circle_radius
            m = self.params.circle_line_margin
            if abs(math.hypot(ln.x1 - cx, ln.y1 - cy) - r) < m and abs(math.hypot(ln.x2 - cx, ln.y2 - cy) - r) < m:
                return True
        return False

    def _shared_balls(self, ident: RobotIdentity, now: float) -> None:
        msgs = self.memory.get(TeamMessagesIn).messages
        decel = self.filter.p.ball_friction_deceleration
        for m in msgs:
            if m.player == ident.player or m.penalized or m.ball_age > self.params.filter.shared_ball_max_age:
                continue
            if len(m.ball_covariance) < 4:
                continue
            cov = np.array(m.ball_covariance[:4], dtype=float).reshape(2, 2)
            if not np.all(np.isfinite(cov)) or cov[0, 0] <= 0 or cov[1, 1] <= 0:
                continue
            # bring the estimate from its send time to now under the rolling-friction model
            dt = max(now - m.sent_time, 0.0)
            speed = math.hypot(m.ball_vx, m.ball_vy)
            x, y = m.ball_x, m.ball_y
            if speed > 1e-6:
                t = min(dt, speed / decel) if decel > 0 else dt
                travel = speed * t - 0.5 * decel * t * t
                x += m.ball_vx / speed * travel
                y += m.ball_vy / speed * travel
            cov = cov + np.eye(2) * (self.filter.p.ball_position_noise ** 2 * dt + (0.5 * speed * dt) ** 2)
            self.filter.observe_shared_ball(x, y, cov)
            self._shared_ball_time = now

    # ---------------------------------------------------------------------- publish ---
    def _publish(self, now: float) -> None:
        f = self.filter
        mem = self.memory
        b = f.best()
        if b < 0:
            mem.set(RobotPose())
            mem.set(BallModel())
            mem.set(LocalizationModels(events=list(f.events)))
            return
        m, c = f.means[b], f.covs[b]
        a, cc, bb = c[X, X], c[Y, Y], c[X, Y]
        pos_sigma = math.sqrt(0.5 * (a + cc) + math.sqrt(0.25 * (a - cc) ** 2 + bb * bb))
        mem.set(RobotPose(
            x=float(m[X]), y=float(m[Y]), theta=float(m[THETA]),
            covariance=[float(v) for v in c[:3, :3].ravel()],
            valid=pos_sigma < self.params.pose_valid_sigma, models=f.count,
        ))
        dx, dy = m[BALL_X] - m[X], m[BALL_Y] - m[Y]
        cs, sn = math.cos(m[THETA]), math.sin(m[THETA])
        age = now - self._ball_seen_time
        shared_age = now - self._shared_ball_time
        mem.set(BallModel(
            x=float(m[BALL_X]), y=float(m[BALL_Y]), vx=float(m[BALL_VX]), vy=float(m[BALL_VY]),
            rel_x=float(cs * dx + sn * dy), rel_y=float(-sn * dx + cs * dy),
            covariance=[float(v) for v in c[BALL_X:BALL_Y + 1, BALL_X:BALL_Y + 1].ravel()],
            age=float(age), valid=min(age, shared_age) < self.params.ball_valid_age,
        ))
        order = np.argsort(-f.weights, kind="stable")
        hyps = [
            LocalizationHypothesis(
                x=float(f.means[i, X]), y=float(f.means[i, Y]), theta=float(f.means[i, THETA]),
                ball_x=float(f.means[i, BALL_X]), ball_y=float(f.means[i, BALL_Y]),
                ball_vx=float(f.means[i, BALL_VX]), ball_vy=float(f.means[i, BALL_VY]),
                covariance=[float(v) for v in f.covs[i].ravel()], weight=float(f.weights[i]), origin=f.origins[i],
            )
            for i in order
        ]
        mem.set(LocalizationModels(
            hypotheses=hyps, best=0, observations_used=f.used, observations_rejected=f.rejected,
            consistency=float(f.consistency), lost=f.lost, events=list(f.events),
        ))
