"""Field geometry as data.

All lengths are millimetres, all angles radians. The global field frame has its origin at the
centre spot, x along the long axis towards the yellow goal, y to the left seen from the blue goal,
z up. Lines are measured to their centres.

The 2011 SPL field is the default (`SPL_2011`); other fields are other instances of
`FieldGeometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property


@dataclass(frozen=True)
class LineSegment:
    """A straight field line between two points (mm, field frame)."""

    name: str
    x1: float
    y1: float
    x2: float
    y2: float

    @property
    def length(self) -> float:
        return math.hypot(self.x2 - self.x1, self.y2 - self.y1)


@dataclass(frozen=True)
class Intersection:
    """A point where field lines meet: kind is "L", "T" or "X" (mm, field frame)."""

    name: str
    kind: str
    x: float
    y: float


@dataclass(frozen=True)
class GoalPost:
    """One goal post: colour "yellow" or "blue"; side "left"/"right" as seen from the field (mm)."""

    colour: str
    side: str
    x: float
    y: float


@dataclass(frozen=True)
class FieldGeometry:
    field_length: float = 6000.0
    """Goal line to goal line, between line centres (mm)."""
    field_width: float = 4000.0
    """Sideline to sideline, between line centres (mm)."""
    border: float = 700.0
    """Carpet beyond the outer lines (mm)."""
    line_width: float = 50.0
    """Width of every painted line (mm)."""
    penalty_area_depth: float = 600.0
    """Goal line to penalty-area front line (mm)."""
    penalty_area_width: float = 2200.0
    """Between the penalty-area side lines (mm)."""
    penalty_mark_distance: float = 1800.0
    """Goal line to penalty mark (mm)."""
    centre_circle_radius: float = 600.0
    """Radius of the centre circle (mm)."""
    goal_width: float = 1400.0
    """Between the goal posts' centres (mm)."""
    goal_post_radius: float = 50.0
    """Radius of a goal post (mm)."""
    goal_height: float = 800.0
    """Height of the posts and the crossbar (mm)."""
    goal_depth: float = 500.0
    """Depth of the goal net behind the goal line (mm)."""
    ball_radius: float = 32.5
    """Ball radius (mm)."""
    ball_mass: float = 0.055
    """Ball mass (kg)."""

    # ---- derived geometry (computed once: the dimensions are frozen, and these are read every frame) ----
    @cached_property
    def half_length(self) -> float:
        return self.field_length / 2.0

    @cached_property
    def half_width(self) -> float:
        return self.field_width / 2.0

    @cached_property
    def carpet_length(self) -> float:
        return self.field_length + 2 * self.border

    @cached_property
    def carpet_width(self) -> float:
        return self.field_width + 2 * self.border

    def goal_x(self, colour: str) -> float:
        """x of the goal line in front of the goal of this colour (mm)."""
        if colour == "yellow":
            return self.half_length
        if colour == "blue":
            return -self.half_length
        raise ValueError(f"unknown goal colour {colour!r}")

    @cached_property
    def lines(self) -> tuple[LineSegment, ...]:
        """The 11 straight lines of the field (the centre circle is separate)."""
        hl, hw = self.half_length, self.half_width
        px = hl - self.penalty_area_depth
        pw = self.penalty_area_width / 2.0
        return (
            LineSegment("yellow_goal_line", hl, -hw, hl, hw),
            LineSegment("blue_goal_line", -hl, -hw, -hl, hw),
            LineSegment("left_sideline", -hl, hw, hl, hw),
            LineSegment("right_sideline", -hl, -hw, hl, -hw),
            LineSegment("centre_line", 0.0, -hw, 0.0, hw),
            LineSegment("yellow_penalty_front", px, -pw, px, pw),
            LineSegment("blue_penalty_front", -px, -pw, -px, pw),
            LineSegment("yellow_penalty_left", px, pw, hl, pw),
            LineSegment("yellow_penalty_right", px, -pw, hl, -pw),
            LineSegment("blue_penalty_left", -hl, pw, -px, pw),
            LineSegment("blue_penalty_right", -hl, -pw, -px, -pw),
        )

    @cached_property
    def intersections(self) -> tuple[Intersection, ...]:
        """The 16 line intersections: 8 L, 6 T, 2 X (centre line with the centre circle)."""
        hl, hw = self.half_length, self.half_width
        px = hl - self.penalty_area_depth
        pw = self.penalty_area_width / 2.0
        r = self.centre_circle_radius
        out = []
        for sx, colour in ((1, "yellow"), (-1, "blue")):
            out.append(Intersection(f"{colour}_corner_left", "L", sx * hl, hw))
            out.append(Intersection(f"{colour}_corner_right", "L", sx * hl, -hw))
            out.append(Intersection(f"{colour}_goal_line_t_left", "T", sx * hl, pw))
            out.append(Intersection(f"{colour}_goal_line_t_right", "T", sx * hl, -pw))
            out.append(Intersection(f"{colour}_penalty_l_left", "L", sx * px, pw))
            out.append(Intersection(f"{colour}_penalty_l_right", "L", sx * px, -pw))
        out.append(Intersection("centre_t_left", "T", 0.0, hw))
        out.append(Intersection("centre_t_right", "T", 0.0, -hw))
        out.append(Intersection("centre_circle_x_left", "X", 0.0, r))
        out.append(Intersection("centre_circle_x_right", "X", 0.0, -r))
        return tuple(out)

    @cached_property
    def goal_posts(self) -> tuple[GoalPost, ...]:
        """The four posts. "left"/"right" as seen by a robot facing the goal from the field."""
        hg = self.goal_width / 2.0
        gx = self.half_length + self.goal_post_radius  # posts stand just behind the goal line
        return (
            GoalPost("yellow", "left", gx, hg),
            GoalPost("yellow", "right", gx, -hg),
            GoalPost("blue", "left", -gx, -hg),
            GoalPost("blue", "right", -gx, hg),
        )

    def posts_of(self, colour: str) -> tuple[GoalPost, GoalPost]:
        left = next(p for p in self.goal_posts if p.colour == colour and p.side == "left")
        right = next(p for p in self.goal_posts if p.colour == colour and p.side == "right")
        return left, right

    def penalty_mark(self, colour: str) -> tuple[float, float]:
        """Penalty mark in front of the goal of this colour (mm)."""
        gx = self.goal_x(colour)
        return (gx - math.copysign(self.penalty_mark_distance, gx), 0.0)

    # ---- predicates ---------------------------------------------------------------------------
    def ball_in_goal(self, x: float, y: float) -> str | None:
        """Colour of the goal the ball is in: fully over the goal line, between the posts."""
        r = self.ball_radius
        inner = self.goal_width / 2.0 - self.goal_post_radius
        if abs(y) >= inner:
            return None
        over = self.half_length + self.line_width / 2.0 + r
        if x > over and x < self.half_length + self.goal_depth:
            return "yellow"
        if x < -over and x > -self.half_length - self.goal_depth:
            return "blue"
        return None

    def ball_out(self, x: float, y: float) -> str | None:
        """Where the ball left the field, if it did: "sideline" or "goal_line" (mm).

        Out means entirely beyond the outer edge of a line; a ball in a goal is not out.
        """
        margin = self.line_width / 2.0 + self.ball_radius
        if self.ball_in_goal(x, y) is not None:
            return None
        if abs(y) > self.half_width + margin:
            return "sideline"
        if abs(x) > self.half_length + margin:
            return "goal_line"
        return None

    def inside_carpet(self, x: float, y: float) -> bool:
        return abs(x) <= self.carpet_length / 2.0 and abs(y) <= self.carpet_width / 2.0


SPL_2011 = FieldGeometry()
"""The 2011 SPL field: 6 x 4 m inside the lines, yellow and blue goals."""
