"""The report's kick strategy (section 7.1): the kick region, the eleven kicks, Algorithm 2.

Everything here is geometry on the team's *attack frame*: x towards the opponent goal (the goal
line at x = L), y to the left when facing it. `AttackFrame` converts field coordinates (the
blue goal at -x) for either team and half.

* `KickRegion.check(start, end)` says whether a ball kicked from `start` that comes to rest at
  `end` lands in the valid kick region of Table 3 and Figure 10: not in the sideline strips
  (Edge Buffer), inside the funnel that narrows towards the goal (Post Angle, ending Inside Post
  Buffer inside each post), forward enough from the ball (Opening Angle), never in front of the
  own goal (Own Goal Radius); inside the Shooting Radius only a kick that scores is valid; from a
  corner the area in front of the goal is valid as well (Figure 10c). A kick that crosses the goal
  line between the posts (inside the buffer) is a goal and always valid. Kicks that pass through
  or stop near an opponent are invalid (section 7.1.2).
* `kick_options` builds Table 4: the large-gap and small-gap kicks towards the gaps beside the
  keeper, then long, medium and short kicks straight, leftward and rightward of the robot's heading.
* `choose_kick` is Algorithm 2: each kick, in order, is checked at both extremes of the expected
  heading error (localization uncertainty plus the kick's own spread); the first kick valid at
  both is taken.

Parameters (distances in mm, angles in degrees) come from `SoccerParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from agent.behaviour.parameters import SoccerParams
from spl.field import SPL_2011, FieldGeometry
from spl.geometry import wrap_angle


@dataclass(frozen=True)
class AttackFrame:
    """Field frame <-> attack frame of a team (`sign` +1: attacking +x, -1: attacking -x)."""

    sign: int

    def point(self, x: float, y: float) -> tuple[float, float]:
        return (self.sign * x, self.sign * y)

    def angle(self, theta: float) -> float:
        return theta if self.sign > 0 else wrap_angle(theta + math.pi)

    def field_point(self, ax: float, ay: float) -> tuple[float, float]:
        return (self.sign * ax, self.sign * ay)

    def field_angle(self, alpha: float) -> float:
        return alpha if self.sign > 0 else wrap_angle(alpha + math.pi)


@dataclass(frozen=True)
class Verdict:
    valid: bool
    reason: str = ""


_VALID = Verdict(True)


class KickRegion:
    """The valid kick region for the ball at `start` (attack frame)."""

    def __init__(self, params: SoccerParams, field: FieldGeometry = SPL_2011,
                 opponents: Iterable[tuple[float, float]] = ()) -> None:
        self.p = params
        self.field = field
        self.goal_x = field.half_length
        self.post_y = field.goal_width / 2.0
        self.mouth_y = self.post_y - params.inside_post_buffer
        self.opponents = list(opponents)
        self._post_slope = math.tan(math.radians(params.post_angle))
        self._opening_slope = math.tan(math.radians(params.opening_angle))

    # ---------------------------------------------------------------- region shape
    def funnel_half_width(self, x: float) -> float:
        """Half width of the funnel at attack-frame x: the inside-post line opened by Post Angle,
        capped by the sideline strips."""
        w = self.mouth_y + max(0.0, self.goal_x - x) * self._post_slope
        return min(w, self.field.half_width - self.p.edge_buffer)

    def in_shooting_radius(self, start: tuple[float, float]) -> bool:
        return math.hypot(start[0] - self.goal_x, start[1]) <= self.p.shooting_radius and start[0] < self.goal_x

    def in_corner(self, start: tuple[float, float]) -> bool:
        return start[0] >= self.goal_x - self.p.corner_depth and abs(start[1]) > self.funnel_half_width(start[0])

    def scores(self, start: tuple[float, float], end: tuple[float, float]) -> bool:
        """The straight path crosses the goal line between the posts, inside the post buffer."""
        (sx, sy), (ex, ey) = start, end
        if ex < self.goal_x or sx >= self.goal_x:
            return False
        t = (self.goal_x - sx) / (ex - sx)
        y = sy + t * (ey - sy)
        return abs(y) <= self.mouth_y

    def shape(self, start: tuple[float, float], end: tuple[float, float]) -> Verdict:
        """Whether `end` is in the region for a ball at `start`, ignoring opponents."""
        p, f = self.p, self.field
        if self.scores(start, end):
            return _VALID
        if self.in_shooting_radius(start):
            return Verdict(False, "inside the shooting radius only a goal is valid")
        ex, ey = end
        if math.hypot(ex + self.goal_x, ey) <= p.own_goal_radius:
            return Verdict(False, "ends in front of the own goal")
        if ex >= self.goal_x:
            return Verdict(False, "over the goal line beside the goal")
        if abs(ey) > f.half_width - p.edge_buffer:
            return Verdict(False, "into the sideline strip")
        if self.in_corner(start) and ex >= self.goal_x - p.corner_area_depth and abs(ey) <= self.post_y:
            return _VALID
        dx, dy = ex - start[0], ey - start[1]
        if dx <= 0.0 or dx < abs(dy) * self._opening_slope:
            return Verdict(False, "not forward enough (opening angle)")
        if abs(ey) > self.funnel_half_width(ex):
            return Verdict(False, "outside the funnel towards the goal")
        return _VALID

    def blocked_by(self, start: tuple[float, float], end: tuple[float, float]) -> tuple[float, float] | None:
        """The first opponent the path passes, or stops, within the clearance of. The first
        `opponent_ignore_near` of the path are not checked: a robot beside the ball does not stop
        a kick away from it (one in front of it is met further along the path)."""
        d = math.hypot(end[0] - start[0], end[1] - start[1])
        skip = min(self.p.opponent_ignore_near, 0.5 * d)
        if d > 0.0:
            start = (start[0] + skip * (end[0] - start[0]) / d, start[1] + skip * (end[1] - start[1]) / d)
        for o in self.opponents:
            if segment_distance(o, start, end) < self.p.opponent_clearance:
                return o
        return None

    def check(self, start: tuple[float, float], end: tuple[float, float]) -> Verdict:
        v = self.shape(start, end)
        if not v.valid:
            return v
        if self.blocked_by(start, end) is not None:
            return Verdict(False, "towards an opponent")
        return v


def segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0.0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L2))
    return math.hypot(p[0] - (ax + t * dx), p[1] - (ay + t * dy))


# ==================================================================================== kicks ===


@dataclass(frozen=True)
class Kick:
    name: str
    distance: float
    heading: float
    """Ball direction in the attack frame (rad)."""


KICK_NAMES = (
    "large_gap", "small_gap",
    "long_straight", "long_leftward", "long_rightward",
    "medium_straight", "medium_leftward", "medium_rightward",
    "short_straight", "short_leftward", "short_rightward",
)
"""Table 4, in the order Algorithm 2 checks them."""


def goal_gaps(start: tuple[float, float], opponents: Sequence[tuple[float, float]], kp: SoccerParams,
              region: KickRegion) -> tuple[float, float]:
    """Directions (attack frame, rad) of the large and the small gap beside the keeper (7.1.2).

    The gaps are measured in bearing from the ball between each post (less the inside post buffer)
    and the opponent between the posts nearest the goal line (its width `robot_radius` either side); with no opponent there the
    large-gap kick goes to the goal centre and the small-gap kick just inside the near post.
    """
    sx, sy = start
    gx = region.goal_x
    left = math.atan2(region.mouth_y - sy, gx - sx)
    right = math.atan2(-region.mouth_y - sy, gx - sx)
    between = []
    for ox, oy in opponents:
        if sx < ox <= gx + 100.0:
            b = math.atan2(oy - sy, ox - sx)
            if right < b < left:
                between.append((gx - ox, b, math.hypot(ox - sx, oy - sy)))
    if not between:
        centre = math.atan2(-sy, gx - sx)
        near_y = region.mouth_y if sy >= 0.0 else -region.mouth_y
        return centre, math.atan2(near_y - sy, gx - sx)
    _, b, d = min(between)
    half = math.asin(min(1.0, kp.robot_radius / max(d, kp.robot_radius)))
    gaps = [(left - (b + half), 0.5 * (left + b + half)), ((b - half) - right, 0.5 * (b - half + right))]
    gaps.sort(key=lambda g: -g[0])
    return gaps[0][1], gaps[1][1]


def gap_kick_distance(start: tuple[float, float], heading: float, kp: SoccerParams, region: KickRegion) -> float:
    """mm: a gap kick goes the long distance, or farther (up to `kick_max_distance`) when that is
    needed to carry the ball `gap_kick_overshoot` over the goal line."""
    c = math.cos(heading)
    if c <= 1e-6:
        return kp.long_distance
    to_line = (region.goal_x - start[0]) / c
    return min(kp.kick_max_distance, max(kp.long_distance, to_line + kp.gap_kick_overshoot))


def kick_options(start: tuple[float, float], robot_heading: float, opponents: Sequence[tuple[float, float]],
                 kp: SoccerParams, region: KickRegion) -> list[Kick]:
    """Table 4 for a ball at `start` and a robot facing `robot_heading` (attack frame)."""
    large, small = goal_gaps(start, opponents, kp, region)
    side = math.radians(kp.side_heading)
    out = [Kick("large_gap", gap_kick_distance(start, large, kp, region), large),
           Kick("small_gap", gap_kick_distance(start, small, kp, region), small)]
    for prefix, d in (("long", kp.long_distance), ("medium", kp.medium_distance), ("short", kp.short_distance)):
        out += [Kick(f"{prefix}_straight", d, robot_heading), Kick(f"{prefix}_leftward", d, wrap_angle(robot_heading + side)),
                Kick(f"{prefix}_rightward", d, wrap_angle(robot_heading - side))]
    return out


def end_point(start: tuple[float, float], heading: float, distance: float) -> tuple[float, float]:
    return (start[0] + distance * math.cos(heading), start[1] + distance * math.sin(heading))


@dataclass(frozen=True)
class KickVerdict:
    kick: Kick
    end: tuple[float, float]
    valid: bool
    reason: str


def evaluate_kicks(start: tuple[float, float], kicks: Sequence[Kick], heading_error: float,
                   region: KickRegion, stop_at_first: bool = True) -> list[KickVerdict]:
    """Algorithm 2's loop: each kick checked at +heading_error and -heading_error (and on its
    intended line); with
    `stop_at_first` the loop ends at the first kick valid at both (later kicks are not evaluated)."""
    out = []
    for k in kicks:
        # the two extremes, and the intended line between them (an opponent can stand between the extremes)
        # checked in order up to the first invalid one (the checks are pure: the rest cannot change the verdict)
        ok, reason = True, ""
        for e in (heading_error, -heading_error, 0.0):
            c = region.check(start, end_point(start, k.heading + e, k.distance))
            if not c.valid:
                ok, reason = False, c.reason
                break
        out.append(KickVerdict(k, end_point(start, k.heading, k.distance), ok, reason))
        if ok and stop_at_first:
            break
    return out


def heading_error(theta_variance: float, kp: SoccerParams) -> float:
    """rad: the heading error both extremes are checked at (localization sigma + kick spread)."""
    return math.sqrt(max(0.0, theta_variance)) + math.radians(kp.kick_heading_sigma)


def choose_kick(verdicts: Sequence[KickVerdict]) -> KickVerdict | None:
    """The first kick valid at both heading extremes, in Table 4's order; None when none is."""
    return next((v for v in verdicts if v.valid), None)
