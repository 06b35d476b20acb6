"""Role assignment from shared beliefs: keeper, chaser, supporter, defender (report section 7).

Every robot runs the same rule on what it knows: its own pose, the poses teammates sent, the
team's ball and the opponents. Each field player's time to reach the ball is estimated (walk to
the point behind the ball, turn, circle the ball when on its wrong side, an opponent nearer the
ball, lying on the ground); the fastest is the chaser, with hysteresis in favour of the robot that
already claims the role and ties broken by the lower player number. Of the others the one nearer
the own goal defends and the other supports. A teammate silent for longer than the timeout, or
penalized, is absent, so under message loss each robot still decides sensibly on its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from operator import attrgetter
from typing import Sequence

from agent.behaviour.parameters import SoccerParams
from spl.field import SPL_2011
from spl.geometry import wrap_angle

KEEPER, CHASER, SUPPORTER, DEFENDER = "keeper", "chaser", "supporter", "defender"
ALONE_POSTS = {2: DEFENDER, 3: SUPPORTER}
"""The post a field player holds when it hears no teammate (player 4, the kick-off striker, chases)."""


@dataclass
class Player:
    """What the deciding robot knows of one player of its team (attack frame, mm, rad)."""

    player: int
    x: float
    y: float
    theta: float
    fallen: bool = False
    penalized: bool = False
    claimed: str = ""
    """The role this player said it plays (its last message, or this robot's last choice)."""
    silent: float = 0.0
    """s since the last message from this player (0 for the deciding robot itself)."""


@dataclass
class Assignment:
    roles: dict[int, str]
    times: dict[int, float] = field(default_factory=dict)
    reason: str = ""


def time_to_ball(p: Player, ball: tuple[float, float], opponents: Sequence[tuple[float, float]], params: SoccerParams) -> float:
    """s: the estimated time for `p` to reach the ball ready to kick towards the opponent goal."""
    return _BallApproach(ball, opponents, params).time(p)


class _BallApproach:
    """What `time_to_ball` computes once per ball for every player: the point behind the ball on
    the line to the goal and the nearest opponent's distance to the ball."""

    __slots__ = ("bx", "by", "ax", "ay", "nearest_opponent", "params")

    def __init__(self, ball: tuple[float, float], opponents: Sequence[tuple[float, float]], params: SoccerParams) -> None:
        bx, by = ball
        aim = math.atan2(-by, SPL_2011.half_length - bx)
        self.bx, self.by = bx, by
        self.ax, self.ay = bx - params.approach_distance * math.cos(aim), by - params.approach_distance * math.sin(aim)
        hypot = math.hypot
        nearest = math.inf
        for ox, oy in opponents:
            d = hypot(bx - ox, by - oy)
            if d < nearest:
                nearest = d
        self.nearest_opponent = nearest
        self.params = params

    def time(self, p: Player) -> float:
        params = self.params
        bx, by = self.bx, self.by
        px, py = p.x, p.y
        d = math.hypot(self.ax - px, self.ay - py)
        turn = abs(wrap_angle(math.atan2(by - py, bx - px) - p.theta)) if d > 1.0 else 0.0
        t = d / max(params.walk_speed, 1.0) + math.degrees(turn) / max(params.turn_speed, 1.0)
        if px > bx + 100.0:
            # on the goal side of the ball: it must walk around it first
            t += params.wrong_side_time * min(1.0, (px - bx) / 600.0)
        if p.fallen:
            t += params.fallen_time
        # an opponent nearer the ball than this player
        if self.nearest_opponent < math.hypot(bx - px, by - py):
            t += params.opponent_near_time
        return t


_number = attrgetter("player")


def _fastest(field_players: Sequence[Player], adjusted: dict[int, float]) -> Player:
    """The player with the least adjusted time rounded to the microsecond, ties to the lower number
    (the first in `field_players`, sorted by number). Rounding is needed only between times within
    2 us of the least: a time farther above it rounds higher."""
    values = [adjusted[p.player] for p in field_players]
    least = min(values)
    near = [p for p, v in zip(field_players, values) if v - least < 2e-6]
    if len(near) == 1 and all(map(math.isfinite, values)):
        return near[0]
    return min(field_players, key=lambda p: (round(adjusted[p.player], 6), p.player))


def assign_roles(players: Sequence[Player], ball: tuple[float, float] | None, opponents: Sequence[tuple[float, float]],
                 params: SoccerParams, seen_teammates: Sequence[tuple[float, float]] = (),
                 penalized_numbers: Sequence[int] = ()) -> Assignment:
    """Roles for every present player (absent and penalized players get none). `seen_teammates`
    (attack frame, mm): where teammates were seen lately, and `penalized_numbers`: the teammates
    the game controller has penalized; both matter only to a robot that hears none of them."""
    present = [p for p in players if not p.penalized and p.silent <= params.teammate_timeout]
    roles: dict[int, str] = {}
    if any(p.player == 1 for p in present):
        roles[1] = KEEPER
    field_players = sorted([p for p in present if p.player != 1], key=_number)
    if not field_players:
        return Assignment(roles, {}, "no field player present")
    if ball is None:
        # no ball anywhere: the lowest-numbered field player searches as chaser, the others hold
        roles[field_players[0].player] = CHASER
        rest = field_players[1:]
        for p, r in zip(sorted(rest, key=lambda p: p.x), (DEFENDER, SUPPORTER)):
            roles[p.player] = r
        return Assignment(roles, {}, "no team ball: lowest number chases")
    if len(present) == 1:
        # hearing no teammate at all (team messages lost or off): the others are most likely on the
        # field unheard, and every field player chasing would crowd the ball and push each other
        # over. A teammate seen (band colour) nearer the ball and near enough that it chases
        # whatever its number takes the ball; otherwise players 2 and 3 hold their posts unless
        # the ball is near, and the highest-numbered field player the game controller has not
        # penalized (player 4 when all play) chases. The nearest robot within the chase distance
        # sees none nearer, so someone always chases.
        me = field_players[0]
        on_field = [n for n in (2, 3, 4) if n not in penalized_numbers or n == me.player]
        d = math.hypot(ball[0] - me.x, ball[1] - me.y)
        margin, near = params.seen_teammate_margin, params.alone_chase_distance
        if margin > 0.0:
            keeper_x = -SPL_2011.half_length + SPL_2011.penalty_area_depth + params.seen_keeper_margin
            keeper_y = SPL_2011.penalty_area_width / 2 + params.seen_keeper_margin
            for x, y in seen_teammates:
                if x < keeper_x and abs(y) < keeper_y:
                    continue  # the keeper, most likely (seen from afar a little outside its area): it clears only its own area
                dt = math.hypot(ball[0] - x, ball[1] - y)
                if dt < d - margin and dt <= near - margin:  # clearly within its own chase distance too
                    role = ALONE_POSTS.get(me.player, SUPPORTER)
                    roles[me.player] = role
                    return Assignment(roles, {}, f"no teammate heard: a teammate seen {dt / 1000.0:.1f} m from the ball, "
                                                 f"player {me.player} takes the {role} post")
        if me.player in ALONE_POSTS and d > near and me.player != max(on_field):
            roles[me.player] = ALONE_POSTS[me.player]
            return Assignment(roles, {}, f"no teammate heard: player {me.player} holds the {ALONE_POSTS[me.player]} post (ball {d / 1000.0:.1f} m away)")
    approach = _BallApproach(ball, opponents, params)
    times = {p.player: approach.time(p) for p in field_players}
    claimers = {p.player for p in field_players if p.claimed == CHASER}
    adjusted = {n: t - (params.chaser_hysteresis if n in claimers else 0.0) for n, t in times.items()}
    chaser = _fastest(field_players, adjusted)
    roles[chaser.player] = CHASER
    rest = [p for p in field_players if p is not chaser]
    if len(rest) == 1:
        roles[rest[0].player] = DEFENDER if ball[0] < 0.0 else SUPPORTER
    elif rest:
        by_depth = sorted(rest, key=lambda p: (p.x - (params.defender_hysteresis if p.claimed == DEFENDER else 0.0), p.player))
        roles[by_depth[0].player] = DEFENDER
        for p in by_depth[1:]:
            roles[p.player] = SUPPORTER
    reason = " ".join(f"{n}:{times[n]:.1f}s" + ("*" if n in claimers else "") for n in sorted(times))
    return Assignment(roles, times, reason)

