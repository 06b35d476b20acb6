"""A simple world model: odometry dead reckoning corrected by matched landmarks.

Pose: each frame the odometry increment moves the estimate; landmarks seen this frame (goal
posts, line intersections, the centre circle) are matched to the nearest field landmark of the
same kind within a gate; with two or more matches a least-squares rigid fit gives a pose
measurement that is blended in, with one match only the position is nudged. The game state sets
the belief where the rules put the robot (start on the sideline, placement in set, back from a
penalty at one of the two sideline entry spots: the one whose view matches the landmarks seen).
Ball: a constant-gain filter in field coordinates with rolling friction. Opponents: last seen
positions, merged when close, forgotten after a while.

This is the fast, predictable provider; the multi-model UKF replaces it by configuration.
"""

from __future__ import annotations

import math

from spl.rules import attack_sign, initial_position, ready_position, sideline_entry_position
from agent.framework.module import COGNITION, Module
from agent.memory.blocks import (
    BallModel,
    BallPercept,
    FieldFeaturePercept,
    FrameInfo,
    GameState,
    GoalPercept,
    OpponentModel,
    RobotIdentity,
    RobotPercept,
    RobotPose,
    SensorReadings,
    TrackedRobot,
)
from spl.field import SPL_2011
from spl.geometry import wrap_angle
from spl.records import quantity, record


@record
class SimpleWorldModelParams:
    """Landmark matching gains, the ball filter and the opponent memory of the simple world model."""

    gate: float = quantity(700.0, "mm", "a seen landmark matches the nearest field landmark of its kind within this distance")
    fit_gain: float = quantity(0.35, "", "blend of a pose fitted to two or more matched landmarks")
    pair_tolerance: float = quantity(150.0, "mm", "two matches whose sightings lie farther apart or nearer than their landmarks by more than this (plus the fraction below) contradict each other")
    pair_tolerance_fraction: float = quantity(0.25, "", "... plus this fraction of the landmarks' distance (sightings' errors grow with range)")
    single_gain: float = quantity(0.12, "", "blend of the position correction from a single matched landmark")
    fit_sigma: float = quantity(80.0, "mm", "position sigma a pose fit pulls the estimate towards")
    fit_min_sigma: float = quantity(60.0, "mm", "smallest position sigma after a pose fit")
    single_min_sigma: float = quantity(80.0, "mm", "smallest position sigma after a single-landmark correction")
    odometry_sigma_per_m: float = quantity(60.0, "mm/m", "position uncertainty added per metre walked")
    max_sigma: float = quantity(2000.0, "mm", "largest position sigma")
    unknown_sigma: float = quantity(500.0, "mm", "position sigma before the first game state")
    initial_sigma: float = quantity(150.0, "mm", "position sigma at the initial position")
    placed_sigma: float = quantity(200.0, "mm", "position sigma after the referee's placement in set")
    placement_distance: float = quantity(400.0, "mm", "in set, a belief this far from the kick-off position is replaced by it")
    entry_decision_time: float = quantity(5.0, "s", "back from a penalty, the two sideline entry spots are both followed until the landmarks tell them apart, or this long")
    heading_sigma: float = quantity(math.radians(5.0), "rad", "heading sigma reported at zero position sigma")
    position_sigma_per_heading_sigma: float = quantity(5000.0, "mm/rad", "the reported heading sigma grows by 1 rad per this much position sigma")
    ball_gain: float = quantity(0.5, "", "blend of a seen ball into the ball estimate")
    ball_velocity_gain: float = quantity(0.3, "", "share of the ball correction (per frame time) added to its velocity")
    ball_min_dt: float = quantity(0.03, "s", "smallest frame time for the ball velocity correction")
    ball_reset_time: float = quantity(1.0, "s", "a ball seen after this long unseen replaces the estimate")
    ball_deceleration: float = quantity(900.0, "mm/s^2", "rolling friction of the ball")
    ball_sigma: float = quantity(50.0, "mm", "ball sigma at zero distance, just seen")
    ball_sigma_per_mm: float = quantity(0.05, "", "ball sigma added per mm of distance")
    ball_sigma_per_s: float = quantity(300.0, "mm/s", "ball sigma added per second unseen")
    ball_sigma_max_age: float = quantity(5.0, "s", "the ball sigma grows for this long unseen")
    ball_valid_age: float = quantity(5.0, "s", "the ball is valid while seen within this time")
    opponent_merge_distance: float = quantity(500.0, "mm", "a seen opponent this close to a remembered one updates it")
    opponent_blend: float = quantity(0.5, "", "blend of a seen opponent into the remembered position")
    opponent_memory: float = quantity(4.0, "s", "opponents are forgotten after this long unseen")
    opponent_sigma: float = quantity(250.0, "mm", "position sigma of a remembered opponent")
    opponent_velocity_variance: float = quantity(1e4, "mm^2/s^2", "velocity variance of a remembered opponent")



def rigid_fit(field_pts, rel_pts) -> tuple[float, float, float]:
    """Pose (x, y, theta) that maps robot-relative points onto field points (least squares).

    Points are sequences of (x, y); plain floats (a few points per frame, for every robot)."""
    n = len(field_pts)
    mfx = sum(p[0] for p in field_pts) / n
    mfy = sum(p[1] for p in field_pts) / n
    mrx = sum(p[0] for p in rel_pts) / n
    mry = sum(p[1] for p in rel_pts) / n
    s_cos = s_sin = 0.0
    for (fx, fy), (rx, ry) in zip(field_pts, rel_pts):
        ax, ay, bx, by = rx - mrx, ry - mry, fx - mfx, fy - mfy
        s_cos += ax * bx + ay * by
        s_sin += ax * by - ay * bx
    th = math.atan2(s_sin, s_cos)
    c, s = math.cos(th), math.sin(th)
    tx = mfx - (c * mrx - s * mry)
    ty = mfy - (s * mrx + c * mry)
    return tx, ty, th


class SimpleWorldModel(Module):
    requires = (FrameInfo, SensorReadings, GameState, RobotIdentity, BallPercept, GoalPercept, FieldFeaturePercept, RobotPercept)
    provides = (RobotPose, BallModel, OpponentModel)
    thread = COGNITION
    Params = SimpleWorldModelParams

    def __init__(self, memory, rng, params=None):
        super().__init__(memory, rng, params)
        self.field = SPL_2011
        # match candidates per percept kind, built once
        self._post_candidates = {
            (colour, side): [(f"{p.colour}-{p.side}", p.x, p.y) for p in self.field.goal_posts
                             if p.colour == colour and (side == "unknown" or p.side == side)]
            for colour in ("yellow", "blue") for side in ("left", "right", "unknown")}
        self._intersection_candidates: dict[str, list[tuple[str, float, float]]] = {}
        for i in self.field.intersections:
            self._intersection_candidates.setdefault(i.kind, []).append((i.name, i.x, i.y))
        self.pose = None  # [x, y, theta]
        self.sigma = self.params.unknown_sigma
        self.last_odo = None
        self.last_state = ""
        self.last_half = True
        self.was_penalized = False
        self.entries: list[list[float]] = []
        """Back from a penalty and not yet told apart: both sideline entry poses (`pose` is one of them)."""
        self.entries_until = 0.0
        self.ball = [0.0, 0.0, 0.0, 0.0]  # x, y, vx, vy
        self.ball_seen_time = -1e9
        self.last_time = None
        self.opponents: list[list[float]] = []  # x, y, last_seen

    # ---- pose -------------------------------------------------------------------------------
    def _reset_for_game_state(self, gs: GameState, ident: RobotIdentity) -> None:
        p = self.params
        sign = attack_sign(gs, ident.team)
        if self.pose is None or (gs.state == "initial" and (self.last_state != "initial" or gs.first_half != self.last_half)):
            self.pose = [float(v) for v in initial_position(ident.player, sign)]
            self.sigma = p.initial_sigma
        elif gs.state == "set" and self.last_state != "set":
            rx, ry, rth = ready_position(ident.player, gs.kicking_team == ident.team, sign)
            if math.hypot(self.pose[0] - rx, self.pose[1] - ry) > p.placement_distance:
                # the referee placed the robot at its kick-off spot
                self.pose = [rx, ry, rth]
                self.sigma = p.placed_sigma
        self.last_state = gs.state
        self.last_half = gs.first_half

    def _penalty_events(self, gs: GameState, ident: RobotIdentity, t: float) -> None:
        """Back from a penalty the robot stands at one of the two sideline entry spots of its own
        half (the rules); both are followed until the landmarks tell which (`_choose_entry`)."""
        penalized = gs.team_info(ident.team).penalized(ident.player)
        if self.was_penalized and not penalized:
            self.entries = [list(e) for e in sideline_entry_position(ident.player, attack_sign(gs, ident.team), self.field)]
            self.pose = self.entries[0]
            self.sigma = self.params.placed_sigma
            self.entries_until = t + self.params.entry_decision_time
        self.was_penalized = penalized

    def _choose_entry(self, goals: GoalPercept, feats: FieldFeaturePercept, t: float) -> None:
        """Of the entry poses, the one under which more of this frame's landmarks match; decided
        once one matches more than the other (or the time is up)."""
        scores = []
        for e in self.entries:
            self.pose = e
            pairs = self._landmarks(goals, feats)
            scores.append(len(self._consistent(pairs)) if len(pairs) >= 2 else len(pairs))
        best = max(range(len(scores)), key=scores.__getitem__)
        self.pose = self.entries[best]
        if (scores[best] > 0 and scores.count(scores[best]) == 1) or t >= self.entries_until:
            self.entries = []

    def _odometry(self, sensors: SensorReadings) -> None:
        odo = (sensors.odometry_x, sensors.odometry_y, sensors.odometry_theta)
        if self.last_odo is not None:
            last = self.last_odo
            d = (odo[0] - last[0], odo[1] - last[1], odo[2] - last[2])
            c, s = math.cos(-last[2]), math.sin(-last[2])
            dx, dy = c * d[0] - s * d[1], s * d[0] + c * d[1]  # increment in the robot frame
            for pose in self.entries or (self.pose,):
                c, s = math.cos(pose[2]), math.sin(pose[2])
                pose[0] += c * dx - s * dy
                pose[1] += s * dx + c * dy
                pose[2] = wrap_angle(pose[2] + wrap_angle(d[2]))
            self.sigma = min(self.params.max_sigma, self.sigma + self.params.odometry_sigma_per_m * math.hypot(dx, dy) / 1000.0)
        self.last_odo = odo

    def _to_field(self, rx: float, ry: float) -> tuple[float, float]:
        c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
        return self.pose[0] + c * rx - s * ry, self.pose[1] + s * rx + c * ry

    def _landmarks(self, goals: GoalPercept, feats: FieldFeaturePercept) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        pairs = []
        gate = self.params.gate
        used: set = set()

        def match(rel: tuple[float, float], candidates: list[tuple[str, float, float]]) -> None:
            fx, fy = self._to_field(*rel)
            best, bd = None, gate
            for name, x, y in candidates:
                d = math.hypot(fx - x, fy - y)
                if d < bd and name not in used:
                    best, bd = (name, x, y), d
            if best is not None:
                used.add(best[0])
                pairs.append(((best[1], best[2]), rel))

        for post in goals.posts:
            match((post.rel_x, post.rel_y), self._post_candidates.get((post.colour, post.side), []))
        for it in feats.intersections:
            match((it.rel_x, it.rel_y), self._intersection_candidates.get(it.kind, []))
        if feats.centre_circle_seen:
            match((feats.centre_circle_x, feats.centre_circle_y), [("centre", 0.0, 0.0)])
        return pairs

    def _consistent(self, pairs):
        """The matches whose sightings keep their landmarks' distances: a rigid motion keeps every
        distance, so two matches whose sightings lie much nearer or farther apart than their
        landmarks cannot both be right (two corners 600 mm apart matched to sightings 85 mm apart
        would turn the pose by tens of degrees). The matches contradicting most others go (all of
        them when tied: nothing tells which is wrong), until none contradict."""
        p = self.params
        pairs = list(pairs)
        while len(pairs) >= 2:
            bad = [0] * len(pairs)
            for i in range(len(pairs)):
                (lx, ly), (rx, ry) = pairs[i]
                for j in range(i + 1, len(pairs)):
                    (mx, my), (sx, sy) = pairs[j]
                    d_field = math.hypot(lx - mx, ly - my)
                    if abs(d_field - math.hypot(rx - sx, ry - sy)) > p.pair_tolerance + p.pair_tolerance_fraction * d_field:
                        bad[i] += 1
                        bad[j] += 1
            most = max(bad)
            if most == 0:
                break
            pairs = [pair for pair, b in zip(pairs, bad) if b < most]
        return pairs

    def _correct(self, pairs) -> None:
        p = self.params
        if len(pairs) >= 2:
            pairs = self._consistent(pairs)
        if len(pairs) >= 2:
            fx, fy, fth = rigid_fit([a for a, _ in pairs], [b for _, b in pairs])
            g = p.fit_gain
            self.pose[0] += g * (fx - self.pose[0])
            self.pose[1] += g * (fy - self.pose[1])
            self.pose[2] = wrap_angle(self.pose[2] + g * wrap_angle(fth - self.pose[2]))
            self.sigma = max(p.fit_min_sigma, self.sigma * (1 - g) + p.fit_sigma * g)
        elif len(pairs) == 1:
            (lx, ly), (rx, ry) = pairs[0]
            c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
            ex = lx - (self.pose[0] + c * rx - s * ry)
            ey = ly - (self.pose[1] + s * rx + c * ry)
            g = p.single_gain
            self.pose[0] += g * ex
            self.pose[1] += g * ey
            self.sigma = max(p.single_min_sigma, self.sigma * (1 - g / 2))

    # ---- ball and opponents -------------------------------------------------------------------
    def _ball(self, percept: BallPercept, t: float, dt: float) -> None:
        p = self.params
        x, y, vx, vy = self.ball
        speed = math.hypot(vx, vy)
        if speed > 0:
            dec = min(speed, p.ball_deceleration * dt)
            vx -= vx / speed * dec
            vy -= vy / speed * dec
        x += vx * dt
        y += vy * dt
        if percept.seen:
            mx, my = self._to_field(percept.rel_x, percept.rel_y)
            g = p.ball_gain
            if t - self.ball_seen_time > p.ball_reset_time:
                x, y, vx, vy = mx, my, 0.0, 0.0
            else:
                ex, ey = mx - x, my - y
                x += g * ex
                y += g * ey
                if dt > 0:
                    vx += p.ball_velocity_gain * g * ex / max(dt, p.ball_min_dt)
                    vy += p.ball_velocity_gain * g * ey / max(dt, p.ball_min_dt)
            self.ball_seen_time = t
        self.ball = [x, y, vx, vy]

    def _opponents(self, percept: RobotPercept, ident: RobotIdentity, t: float) -> None:
        p = self.params
        for r in percept.robots:
            if r.team == ident.team:
                continue
            fx, fy = self._to_field(r.rel_x, r.rel_y)
            for o in self.opponents:
                if math.hypot(o[0] - fx, o[1] - fy) < p.opponent_merge_distance:
                    o[0] += p.opponent_blend * (fx - o[0])
                    o[1] += p.opponent_blend * (fy - o[1])
                    o[2] = t
                    break
            else:
                self.opponents.append([fx, fy, t])
        self.opponents = [o for o in self.opponents if t - o[2] < p.opponent_memory]

    def update(self) -> None:
        m = self.memory
        frame = m.get(FrameInfo)
        gs = m.get(GameState)
        ident = m.get(RobotIdentity)
        t = frame.sim_time
        dt = 0.0 if self.last_time is None else max(0.0, t - self.last_time)
        self.last_time = t
        self._reset_for_game_state(gs, ident)
        self._penalty_events(gs, ident, t)
        if self.entries and self.pose is not self.entries[0] and self.pose is not self.entries[-1]:
            self.entries = []  # the game state placed the robot meanwhile
        self._odometry(m.get(SensorReadings))
        goals, feats = m.get(GoalPercept), m.get(FieldFeaturePercept)
        if self.entries:
            self._choose_entry(goals, feats, t)
        self._correct(self._landmarks(goals, feats))
        self._ball(m.get(BallPercept), t, dt)
        self._opponents(m.get(RobotPercept), ident, t)

        p = self.params
        s2 = self.sigma ** 2
        m.set(RobotPose(x=float(self.pose[0]), y=float(self.pose[1]), theta=float(self.pose[2]),
                        covariance=[s2, 0, 0, 0, s2, 0, 0, 0, (p.heading_sigma + self.sigma / p.position_sigma_per_heading_sigma) ** 2], valid=True, models=1))
        bx, by, bvx, bvy = (float(v) for v in self.ball)
        c, s = math.cos(-self.pose[2]), math.sin(-self.pose[2])
        dx, dy = bx - self.pose[0], by - self.pose[1]
        age = t - self.ball_seen_time
        bs2 = (p.ball_sigma + p.ball_sigma_per_mm * math.hypot(dx, dy) + p.ball_sigma_per_s * min(age, p.ball_sigma_max_age)) ** 2
        m.set(BallModel(x=bx, y=by, vx=bvx, vy=bvy, rel_x=c * dx - s * dy, rel_y=s * dx + c * dy,
                        covariance=[bs2, 0, 0, bs2], age=age, valid=age < p.ball_valid_age))
        os2, ov = p.opponent_sigma ** 2, p.opponent_velocity_variance
        m.set(OpponentModel(opponents=[TrackedRobot(x=o[0], y=o[1], covariance=[os2, 0, 0, 0, 0, os2, 0, 0, 0, 0, ov, 0, 0, 0, 0, ov], age=t - o[2]) for o in self.opponents]))
