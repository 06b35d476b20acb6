"""Game facts every module may need: which way a team attacks, kick-off positions.

Positions are in the field frame (mm, rad); see `spl.field` for the frame.
"""

from __future__ import annotations

import math

from spl.messages import GameState
from spl.field import SPL_2011, FieldGeometry


def defended_goal(game_state: GameState, team: str) -> str:
    """Colour of the goal `team` defends; blue defends the blue goal in the first half by default."""
    for t in game_state.teams:
        if t.team == team and t.goal_colour in ("blue", "yellow"):
            return t.goal_colour
    first = game_state.first_half
    if team == "blue":
        return "blue" if first else "yellow"
    return "yellow" if first else "blue"


def attack_sign(game_state: GameState, team: str) -> int:
    """+1 when `team` attacks the yellow goal (+x), -1 when it attacks the blue goal."""
    return 1 if defended_goal(game_state, team) == "blue" else -1


# Kick-off positions in the attacking team's frame (x towards the opponent goal), mm and rad.
_KICKOFF_OWN = {
    1: (-2800.0, 0.0, 0.0),
    2: (-1500.0, 700.0, 0.0),
    3: (-1500.0, -700.0, 0.0),
    4: (-350.0, 0.0, 0.0),
}
_KICKOFF_OTHER = {
    1: (-2800.0, 0.0, 0.0),
    2: (-1500.0, 800.0, 0.0),
    3: (-1500.0, -800.0, 0.0),
    4: (-1000.0, 0.0, 0.0),
}


def ready_position(player: int, kicking: bool, sign: int, field: FieldGeometry = SPL_2011) -> tuple[float, float, float]:
    """Legal kick-off position of `player` (field frame). `sign` is the team's attack sign.

    The kicking team's striker stands just outside the centre circle; every robot of the team
    without kick-off stays in its own half outside the centre circle.
    """
    x, y, th = (_KICKOFF_OWN if kicking else _KICKOFF_OTHER)[player]
    x *= field.field_length / 6000.0
    if sign > 0:
        return (x, y, th)
    return (-x, -y, math.pi)


def sideline_entry_position(player: int, sign: int, field: FieldGeometry = SPL_2011) -> list[tuple[float, float, float]]:
    """Where a robot re-enters after a penalty: its own half at either sideline, facing the field."""
    x = -sign * field.field_length / 4.0
    return [(x, field.half_width, -math.pi / 2), (x, -field.half_width, math.pi / 2)]


def initial_position(player: int, sign: int, field: FieldGeometry = SPL_2011) -> tuple[float, float, float]:
    """Where `player` stands in the initial state: on the right sideline (seen from its own
    goal) in its own half, facing into the field. Every robot knows this convention."""
    x = -sign * (field.half_length - 600.0 * player)
    y = -sign * field.half_width
    return (x, y, sign * math.pi / 2)


THROW_IN_INSET = 400.0
"""mm: a ball out over a sideline is placed this far inside it."""
OUT_SETBACK = 1000.0
"""mm: ... and this far towards the goal of the team that kicked it out."""


def out_placement(out_side: str, x: float, y: float, kicker_goal: str, field: FieldGeometry = SPL_2011) -> tuple[float, float]:
    """Where a ball that left the field goes back (2011-style throw-in).

    `kicker_goal`: colour of the goal defended by the team that touched the ball last ("" unknown).
    """
    g = field
    towards = -1.0 if kicker_goal == "blue" else (1.0 if kicker_goal == "yellow" else 0.0)
    y_in = g.half_width - THROW_IN_INSET
    if out_side == "sideline":
        bx = x + towards * OUT_SETBACK
        bx = max(-g.half_length + OUT_SETBACK, min(g.half_length - OUT_SETBACK, bx))
        return bx, math.copysign(y_in, y)
    # over a goal line: kicked out by the defenders -> near the corner; by attackers -> half way
    goal_colour = "yellow" if x > 0 else "blue"
    if kicker_goal == goal_colour:
        return math.copysign(g.half_length - OUT_SETBACK, x), math.copysign(y_in, y)
    return 0.0, math.copysign(y_in, y)
