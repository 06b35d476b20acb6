"""A simple world model: odometry dead reckoning corrected by matched landmarks.

Pose: each frame the odometry increment moves the estimate; landmarks seen this frame (goal
posts, line intersections, the centre circle) are matched to the nearest field landmark of the
same kind within a gate; with two or more matches a least-squares rigid fit gives a pose
measurement that is blended in, with one match only the position is nudged. The game state sets
the belief where the rules put the robot (start on the sideline, placement in set).
Ball: a constant-gain filter in field coordinates with rolling friction. Opponents: last seen
positions, merged when close, forgotten after a while.

This is the fast, predictable provider; the multi-model UKF replaces it by configuration.
"""

from __future__ import annotations

import math

from spl.rules import attack_sign, initial_position, ready_position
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
    parameters = {
        "gate": 700.0,  # mm: landmark match gate
        "fit_gain": 0.35,  # blend of a multi-landmark pose fit
        "single_gain": 0.12,  # blend of a single landmark position correction
        "ball_gain": 0.5,
        "ball_deceleration": 900.0,  # mm/s^2, rolling friction
        "opponent_memory": 4.0,  # s
        "odometry_sigma_per_m": 60.0,  # mm of position uncertainty added per metre walked
    }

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
        self.sigma = 500.0
        self.last_odo = None
        self.last_state = ""
        self.last_half = True
        self.ball = [0.0, 0.0, 0.0, 0.0]  # x, y, vx, vy
        self.ball_seen_time = -1e9
        self.last_time = None
        self.opponents: list[list[float]] = []  # x, y, last_seen

    # ---- pose -------------------------------------------------------------------------------
    def _reset_for_game_state(self, gs: GameState, ident: RobotIdentity) -> None:
        sign = attack_sign(gs, ident.team)
        if self.pose is None or (gs.state == "initial" and (self.last_state != "initial" or gs.first_half != self.last_half)):
            self.pose = [float(v) for v in initial_position(ident.player, sign)]
            self.sigma = 150.0
        elif gs.state == "set" and self.last_state != "set":
            rx, ry, rth = ready_position(ident.player, gs.kicking_team == ident.team, sign)
            if math.hypot(self.pose[0] - rx, self.pose[1] - ry) > 400.0:
                # the referee placed the robot at its kick-off spot
                self.pose = [rx, ry, rth]
                self.sigma = 200.0
        self.last_state = gs.state
        self.last_half = gs.first_half

    def _odometry(self, sensors: SensorReadings) -> None:
        odo = (sensors.odometry_x, sensors.odometry_y, sensors.odometry_theta)
        if self.last_odo is not None:
            last = self.last_odo
            d = (odo[0] - last[0], odo[1] - last[1], odo[2] - last[2])
            c, s = math.cos(-last[2]), math.sin(-last[2])
            dx, dy = c * d[0] - s * d[1], s * d[0] + c * d[1]  # increment in the robot frame
            c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
            self.pose[0] += c * dx - s * dy
            self.pose[1] += s * dx + c * dy
            self.pose[2] = wrap_angle(self.pose[2] + wrap_angle(d[2]))
            self.sigma = min(2000.0, self.sigma + self.params["odometry_sigma_per_m"] * math.hypot(dx, dy) / 1000.0)
        self.last_odo = odo

    def _to_field(self, rx: float, ry: float) -> tuple[float, float]:
        c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
        return self.pose[0] + c * rx - s * ry, self.pose[1] + s * rx + c * ry

    def _landmarks(self, goals: GoalPercept, feats: FieldFeaturePercept) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        pairs = []
        gate = self.params["gate"]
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

    def _correct(self, pairs) -> None:
        p = self.params
        if len(pairs) >= 2:
            fx, fy, fth = rigid_fit([a for a, _ in pairs], [b for _, b in pairs])
            g = p["fit_gain"]
            self.pose[0] += g * (fx - self.pose[0])
            self.pose[1] += g * (fy - self.pose[1])
            self.pose[2] = wrap_angle(self.pose[2] + g * wrap_angle(fth - self.pose[2]))
            self.sigma = max(60.0, self.sigma * (1 - g) + 80.0 * g)
        elif len(pairs) == 1:
            (lx, ly), (rx, ry) = pairs[0]
            c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
            ex = lx - (self.pose[0] + c * rx - s * ry)
            ey = ly - (self.pose[1] + s * rx + c * ry)
            g = p["single_gain"]
            self.pose[0] += g * ex
            self.pose[1] += g * ey
            self.sigma = max(80.0, self.sigma * (1 - g / 2))

    # ---- ball and opponents -------------------------------------------------------------------
    def _ball(self, percept: BallPercept, t: float, dt: float) -> None:
        x, y, vx, vy = self.ball
        speed = math.hypot(vx, vy)
        if speed > 0:
            dec = min(speed, self.params["ball_deceleration"] * dt)
            vx -= vx / speed * dec
            vy -= vy / speed * dec
        x += vx * dt
        y += vy * dt
        if percept.seen:
            mx, my = self._to_field(percept.rel_x, percept.rel_y)
            g = self.params["ball_gain"]
            if t - self.ball_seen_time > 1.0:
                x, y, vx, vy = mx, my, 0.0, 0.0
            else:
                ex, ey = mx - x, my - y
                x += g * ex
                y += g * ey
                if dt > 0:
                    vx += 0.3 * g * ex / max(dt, 0.03)
                    vy += 0.3 * g * ey / max(dt, 0.03)
            self.ball_seen_time = t
        self.ball = [x, y, vx, vy]

    def _opponents(self, percept: RobotPercept, ident: RobotIdentity, t: float) -> None:
        for r in percept.robots:
            if r.team == ident.team:
                continue
            fx, fy = self._to_field(r.rel_x, r.rel_y)
            for o in self.opponents:
                if math.hypot(o[0] - fx, o[1] - fy) < 500.0:
                    o[0] += 0.5 * (fx - o[0])
                    o[1] += 0.5 * (fy - o[1])
                    o[2] = t
                    break
            else:
                self.opponents.append([fx, fy, t])
        self.opponents = [o for o in self.opponents if t - o[2] < self.params["opponent_memory"]]

    def update(self) -> None:
        m = self.memory
        frame = m.get(FrameInfo)
        gs = m.get(GameState)
        ident = m.get(RobotIdentity)
        t = frame.sim_time
        dt = 0.0 if self.last_time is None else max(0.0, t - self.last_time)
        self.last_time = t
        self._reset_for_game_state(gs, ident)
        self._odometry(m.get(SensorReadings))
        self._correct(self._landmarks(m.get(GoalPercept), m.get(FieldFeaturePercept)))
        self._ball(m.get(BallPercept), t, dt)
        self._opponents(m.get(RobotPercept), ident, t)

        s2 = self.sigma ** 2
        m.set(RobotPose(x=float(self.pose[0]), y=float(self.pose[1]), theta=float(self.pose[2]),
                        covariance=[s2, 0, 0, 0, s2, 0, 0, 0, (math.radians(5) + self.sigma / 5000.0) ** 2], valid=True, models=1))
        bx, by, bvx, bvy = (float(v) for v in self.ball)
        c, s = math.cos(-self.pose[2]), math.sin(-self.pose[2])
        dx, dy = bx - self.pose[0], by - self.pose[1]
        age = t - self.ball_seen_time
        bs2 = (50.0 + 0.05 * math.hypot(dx, dy) + 300.0 * min(age, 5.0)) ** 2
        m.set(BallModel(x=bx, y=by, vx=bvx, vy=bvy, rel_x=c * dx - s * dy, rel_y=s * dx + c * dy,
                        covariance=[bs2, 0, 0, bs2], age=age, valid=age < 5.0))
        m.set(OpponentModel(opponents=[TrackedRobot(x=o[0], y=o[1], covariance=[250.0 ** 2, 0, 0, 0, 0, 250.0 ** 2, 0, 0, 0, 0, 1e4, 0, 0, 0, 0, 1e4], age=t - o[2]) for o in self.opponents]))
