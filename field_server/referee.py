"""The automatic referee: goals, balls out and the 2011 penalties.

`AutoReferee` watches the ball and reports each goal and each ball out once; after that it stays
quiet until the ball has been placed back on the field (the game controller decides where).
`PenaltyReferee` calls penalties from per-tick observations (rules: gamecontroller/RULES.md,
thresholds: config/referee.toml).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from spl.field import SPL_2011, FieldGeometry
from spl.protocol import RefereeEvent


@dataclass
class AutoReferee:
    geometry: FieldGeometry = SPL_2011
    last_touch_team: str = ""
    last_touch_player: int = 0
    _waiting_for_placement: bool = False

    def touched(self, team: str, player: int) -> None:
        self.last_touch_team, self.last_touch_player = team, player

    def ball_placed(self) -> None:
        """The ball was put back on the field: watch again, nobody touched it yet."""
        self._waiting_for_placement = False
        self.last_touch_team, self.last_touch_player = "", 0

    def observe(self, x: float, y: float, sim_time: float) -> list[RefereeEvent]:
        """Look at the ball (field mm) and report what happened."""
        if self._waiting_for_placement:
            return []
        g = self.geometry
        goal = g.ball_in_goal(x, y)
        if goal is not None:
            self._waiting_for_placement = True
            return [RefereeEvent(kind="goal", goal_colour=goal, x=x, y=y, last_touch_team=self.last_touch_team,
                                 last_touch_player=self.last_touch_player, sim_time=sim_time)]
        out = g.ball_out(x, y)
        if out is not None:
            self._waiting_for_placement = True
            return [RefereeEvent(kind="ball_out", out_side=out, x=x, y=y, last_touch_team=self.last_touch_team,
                                 last_touch_player=self.last_touch_player, sim_time=sim_time)]
        return []


# ---- penalties -------------------------------------------------------------------------------------
# The rules are pure: they see one `RefereeObservation` per tick (poses, velocities, fallen flags,
# contacts, the ball) and never a physics engine, so the PyBullet field server and a headless
# simulator call the same code with their own observations. gamecontroller/RULES.md describes
# every rule; config/referee.toml holds the thresholds.


@dataclass
class RobotObservation:
    """One robot as the referee sees it on one tick (field frame: mm, rad, s)."""

    team: str
    player: int
    x: float
    y: float
    theta: float = 0.0
    vx: float = 0.0
    """mm/s: measured torso velocity"""
    vy: float = 0.0
    walk_vx: float = 0.0
    """mm/s: the velocity the walk is carrying the robot with (its intent), field frame"""
    walk_vy: float = 0.0
    omega: float = 0.0
    """rad/s: turn rate"""
    push_force: float = 0.0
    """N: horizontal force the walk applies to the torso (large when the robot is blocked)"""
    fallen: bool = False
    getting_up: bool = False
    kicking: bool = False
    penalized: bool = False
    active: bool = True
    falls: int = 0
    """falls so far (a running count)"""
    key: str = field(default="", init=False, repr=False, compare=False)
    """team-player, e.g. blue-1 (the rules key their state by it)"""

    def __post_init__(self) -> None:
        self.key = f"{self.team}-{self.player}"


@dataclass
class RefereeObservation:
    """Everything the penalty rules look at on one tick."""

    sim_time: float
    state: str
    ball_x: float
    ball_y: float
    ball_vx: float = 0.0
    ball_vy: float = 0.0
    robots: list[RobotObservation] = field(default_factory=list)
    contacts: list[tuple[str, str]] = field(default_factory=list)
    """pairs of robot keys ("blue-2", "red-3") touching each other this tick"""
    ball_contacts: list[str] = field(default_factory=list)
    """robots touching the ball this tick"""
    defended_goal: dict[str, str] = field(default_factory=dict)
    """team -> colour of the goal it defends ("blue": -x, "yellow": +x)"""


@dataclass
class PenaltyCall:
    """A penalty the referee calls, with its evidence."""

    penalty: str
    team: str
    player: int
    sim_time: float
    x: float
    y: float
    duration: float
    """s the offending condition held"""
    value: float = 0.0
    """the rule's measured figure (N of push, mm outside, mm to the ball, ...)"""
    other_team: str = ""
    other_player: int = 0
    other_x: float = 0.0
    other_y: float = 0.0
    evidence: str = ""


def _section(cls):
    return dataclass(cls)


@_section
class PenaltyParams:
    removal_seconds: float = 30.0
    goalkeeper: int = 1
    call_only_in: tuple = ("playing",)
    repeat_guard_seconds: float = 5.0
    observe_every_ticks: int = 5


@_section
class ContactParams:
    gap_seconds: float = 0.2


@_section
class PushingParams:
    enabled: bool = True
    min_walk_speed: float = 50.0
    min_force: float = 60.0
    mutual_speed_margin: float = 50.0
    seconds: float = 2.0
    pushed_over_seconds: float = 0.3


@_section
class IllegalDefenderParams:
    enabled: bool = True
    margin: float = 0.0
    seconds: float = 0.5


@_section
class LeavingParams:
    enabled: bool = True
    robot_radius: float = 100.0
    margin: float = 150.0
    seconds: float = 0.3


@_section
class BallHoldingParams:
    enabled: bool = True
    seconds: float = 3.0
    zone_back: float = -60.0
    zone_front: float = 100.0
    zone_half_width: float = 60.0
    contact_counts: bool = True
    contact_walk_speed: float = 50.0
    goalkeeper_exempt: bool = True


@_section
class InactiveParams:
    enabled: bool = True
    fallen_seconds: float = 10.0
    still_seconds: float = 15.0
    still_speed: float = 20.0
    still_turn: float = 0.1
    ball_distance: float = 1000.0


@_section
class PickupParams:
    enabled: bool = True
    falls: int = 3
    window_seconds: float = 30.0


_SECTIONS = {
    "penalty": PenaltyParams, "contact": ContactParams, "player_pushing": PushingParams, "illegal_defender": IllegalDefenderParams,
    "leaving_the_field": LeavingParams, "ball_holding": BallHoldingParams, "inactive_player": InactiveParams,
    "request_for_pickup": PickupParams,
}


@dataclass
class RefereeParams:
    """The thresholds of every rule (config/referee.toml)."""

    penalty: PenaltyParams = field(default_factory=PenaltyParams)
    contact: ContactParams = field(default_factory=ContactParams)
    player_pushing: PushingParams = field(default_factory=PushingParams)
    illegal_defender: IllegalDefenderParams = field(default_factory=IllegalDefenderParams)
    leaving_the_field: LeavingParams = field(default_factory=LeavingParams)
    ball_holding: BallHoldingParams = field(default_factory=BallHoldingParams)
    inactive_player: InactiveParams = field(default_factory=InactiveParams)
    request_for_pickup: PickupParams = field(default_factory=PickupParams)

    @classmethod
    def from_config(cls, data: dict) -> "RefereeParams":
        """From the parsed TOML; ValueError naming an unknown section, key or a wrong type."""
        out = cls()
        for name, values in data.items():
            if name not in _SECTIONS:
                raise ValueError(f"unknown referee section [{name}] (known: {', '.join(_SECTIONS)})")
            sec = getattr(out, name)
            for key, v in values.items():
                if not hasattr(sec, key):
                    raise ValueError(f"unknown referee parameter {name}.{key}")
                default = getattr(sec, key)
                if isinstance(default, bool):
                    if not isinstance(v, bool):
                        raise ValueError(f"referee parameter {name}.{key} must be true or false, got {v!r}")
                elif isinstance(default, (int, float)):
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 and key not in ("zone_back",):
                        raise ValueError(f"referee parameter {name}.{key} must be a non-negative number, got {v!r}")
                    v = type(default)(v)
                elif isinstance(default, tuple):
                    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                        raise ValueError(f"referee parameter {name}.{key} must be a list of game states, got {v!r}")
                    v = tuple(v)
                setattr(sec, key, v)
        return out


class _Held:
    """How long a condition has held, per key, allowing breaks up to `gap` seconds."""

    def __init__(self, gap: float) -> None:
        self.gap = gap
        self.since: dict = {}
        self.last: dict = {}

    def update(self, key, cond: bool, t: float) -> float:
        """Seconds the condition has held (breaks shorter than the gap included), -1 when it does not hold."""
        if cond:
            if key not in self.since or t - self.last[key] > self.gap + 1e-9:
                self.since[key] = t
            self.last[key] = t
            return t - self.since[key]
        if key in self.since:
            if t - self.last[key] <= self.gap + 1e-9:
                return t - self.since[key]
            del self.since[key], self.last[key]
        return -1.0

    def forget(self, robot: str) -> None:
        if not self.since:
            return
        for k in [k for k in self.since if robot in (k if isinstance(k, tuple) else (k,))]:
            del self.since[k], self.last[k]


class PenaltyReferee:
    """Calls the 2011 penalties from per-tick observations (see gamecontroller/RULES.md)."""

    RULES = ("player_pushing", "illegal_defender", "leaving_the_field", "ball_holding", "inactive_player", "request_for_pickup")

    def __init__(self, params: RefereeParams | None = None, geometry: FieldGeometry = SPL_2011) -> None:
        self.params = params or RefereeParams()
        self.geometry = geometry
        gap = self.params.contact.gap_seconds
        self._held = {rule: _Held(gap) for rule in self.RULES + ("contact", "still", "lying")}
        self._fallen_before: dict[str, bool] = {}
        self._fall_times: dict[str, list[float]] = {}
        self._falls_seen: dict[str, int] = {}
        self._last_call: dict[str, float] = {}
        self._push_seen: dict[tuple[str, str], tuple[float, float]] = {}
        """(pusher, pushed) -> (walk speed into it, force) while pushing"""

    def _forget(self, key: str) -> None:
        for h in self._held.values():
            if h.since:
                h.forget(key)
        self._fall_times.pop(key, None)

    # -- geometry --------------------------------------------------------------------------------
    def in_own_penalty_area(self, r: RobotObservation, goal: str, margin: float) -> bool:
        g = self.geometry
        sign = -1.0 if goal == "blue" else 1.0
        depth_x = r.x * sign
        return (g.half_length - g.penalty_area_depth - margin <= depth_x <= g.half_length + margin
                and abs(r.y) <= g.penalty_area_width / 2.0 + margin)

    def outside_field(self, r: RobotObservation) -> float:
        """mm the torso point is beyond the outer edge of the field lines (negative inside)."""
        g = self.geometry
        edge = g.line_width / 2.0
        return max(abs(r.x) - (g.half_length + edge), abs(r.y) - (g.half_width + edge))

    # -- the rules -------------------------------------------------------------------------------
    def observe(self, obs: RefereeObservation) -> list[PenaltyCall]:
        p = self.params
        t = obs.sim_time
        robots = {r.key: r for r in obs.robots}
        for r in obs.robots:
            if r.penalized or not r.active:
                self._forget(r.key)
        if obs.state not in p.penalty.call_only_in:
            for r in obs.robots:
                self._forget(r.key)
                self._fallen_before[r.key] = r.fallen
                self._falls_seen[r.key] = r.falls
            return []
        live = {k: r for k, r in robots.items() if r.active and not r.penalized}
        calls: list[PenaltyCall] = []
        calls += self._pushing(obs, live)
        calls += self._illegal_defender(obs, live)
        calls += self._leaving(obs, live)
        calls += self._ball_holding(obs, live)
        calls += self._inactive(obs, live)
        calls += self._pickup(obs, live)
        for r in obs.robots:
            self._fallen_before[r.key] = r.fallen
        out, seen = [], set()
        for c in calls:
            key = f"{c.team}-{c.player}"
            if key in seen or t - self._last_call.get(key, -1e9) < p.penalty.repeat_guard_seconds:
                continue
            seen.add(key)
            self._last_call[key] = t
            self._forget(key)
            out.append(c)
        return out

    def _pushing(self, obs: RefereeObservation, live: dict[str, RobotObservation]) -> list[PenaltyCall]:
        pp = self.params.player_pushing
        t = obs.sim_time
        touching = set()
        for a, b in obs.contacts:
            touching.add((a, b))
            touching.add((b, a))
        contact = self._held["contact"]
        held = self._held["player_pushing"]
        calls = []
        pairs = [(a, b) for a in live for b in live if a != b and live[a].team != live[b].team]
        # a pair out of contact with no contact or push held: both timers stay unset and nothing is called
        idle_pairs_quiet = pp.pushed_over_seconds > 0.0
        for a, b in pairs:
            if idle_pairs_quiet and (a, b) not in touching and (a, b) not in contact.since and (a, b) not in held.since:
                continue
            ra, rb = live[a], live[b]
            in_contact = contact.update((a, b), (a, b) in touching, t) >= 0.0
            dx, dy = rb.x - ra.x, rb.y - ra.y
            d = math.hypot(dx, dy) or 1.0
            ux, uy = dx / d, dy / d
            a_speed = ra.walk_vx * ux + ra.walk_vy * uy
            b_speed = -(rb.walk_vx * ux + rb.walk_vy * uy)
            mutual = b_speed >= pp.min_walk_speed and a_speed - b_speed < pp.mutual_speed_margin
            pushing = (pp.enabled and in_contact and not ra.fallen and a_speed >= pp.min_walk_speed
                       and ra.push_force >= pp.min_force and not mutual)
            before = held.since.get((a, b))
            before = t - before if before is not None else 0.0
            dur = held.update((a, b), pushing, t)
            if pushing:
                self._push_seen[(a, b)] = (a_speed, ra.push_force)
            fell_now = rb.fallen and not self._fallen_before.get(b, False)
            pushed_over = fell_now and max(before, dur) >= pp.pushed_over_seconds
            if dur >= pp.seconds or pushed_over:
                how = "pushed it over" if pushed_over and dur < pp.seconds else "pushed"
                speed, force = self._push_seen.get((a, b), (a_speed, ra.push_force))
                calls.append(PenaltyCall(
                    "player_pushing", ra.team, ra.player, t, ra.x, ra.y, round(max(before, dur), 3), round(force, 1),
                    rb.team, rb.player, rb.x, rb.y,
                    f"{a} walked into {b} at {speed:.0f} mm/s with {force:.0f} N for {max(before, dur):.2f} s and {how}"))
        return calls

    def _illegal_defender(self, obs: RefereeObservation, live: dict[str, RobotObservation]) -> list[PenaltyCall]:
        pp = self.params.illegal_defender
        held = self._held["illegal_defender"]
        calls = []
        for k, r in live.items():
            goal = obs.defended_goal.get(r.team, "")
            inside = (pp.enabled and goal in ("blue", "yellow") and r.player != self.params.penalty.goalkeeper
                      and self.in_own_penalty_area(r, goal, pp.margin))
            dur = held.update(k, inside, obs.sim_time)
            if inside and dur >= pp.seconds:
                calls.append(PenaltyCall("illegal_defender", r.team, r.player, obs.sim_time, r.x, r.y, round(dur, 3), 0.0,
                                         evidence=f"{k} (a field player) in its own penalty area ({goal} goal) for {dur:.2f} s"))
        return calls

    def _leaving(self, obs: RefereeObservation, live: dict[str, RobotObservation]) -> list[PenaltyCall]:
        pp = self.params.leaving_the_field
        held = self._held["leaving_the_field"]
        calls = []
        for k, r in live.items():
            out = self.outside_field(r)
            beyond = pp.enabled and out > pp.robot_radius + pp.margin
            dur = held.update(k, beyond, obs.sim_time)
            if beyond and dur >= pp.seconds:
                calls.append(PenaltyCall("leaving_the_field", r.team, r.player, obs.sim_time, r.x, r.y, round(dur, 3), round(out, 1),
                                         evidence=f"{k} {out:.0f} mm beyond the field lines for {dur:.2f} s"))
        return calls

    def _ball_holding(self, obs: RefereeObservation, live: dict[str, RobotObservation]) -> list[PenaltyCall]:
        pp = self.params.ball_holding
        held = self._held["ball_holding"]
        touching = set(obs.ball_contacts)
        calls = []
        for k, r in live.items():
            c, s = math.cos(r.theta), math.sin(r.theta)
            dx, dy = obs.ball_x - r.x, obs.ball_y - r.y
            rel_x, rel_y = c * dx + s * dy, -s * dx + c * dy
            in_zone = pp.zone_back <= rel_x <= pp.zone_front and abs(rel_y) <= pp.zone_half_width
            walking = math.hypot(r.walk_vx, r.walk_vy) >= pp.contact_walk_speed
            kept = in_zone or (pp.contact_counts and walking and k in touching)
            goal = obs.defended_goal.get(r.team, "")
            exempt = pp.goalkeeper_exempt and r.player == self.params.penalty.goalkeeper and goal and self.in_own_penalty_area(r, goal, 0.0)
            cond = pp.enabled and kept and not exempt and not r.fallen
            dur = held.update(k, cond, obs.sim_time)
            if cond and dur >= pp.seconds:
                how = "between its legs" if in_zone else "against it"
                calls.append(PenaltyCall("ball_holding", r.team, r.player, obs.sim_time, r.x, r.y, round(dur, 3), round(math.hypot(rel_x, rel_y), 1),
                                         evidence=f"{k} kept the ball {how} ({rel_x:.0f}, {rel_y:.0f} mm) for {dur:.2f} s"))
        return calls

    def _inactive(self, obs: RefereeObservation, live: dict[str, RobotObservation]) -> list[PenaltyCall]:
        pp = self.params.inactive_player
        lying, still = self._held["lying"], self._held["still"]
        calls = []
        for k, r in live.items():
            lie = pp.enabled and r.fallen and not r.getting_up
            lie_dur = lying.update(k, lie, obs.sim_time)
            dist = math.hypot(obs.ball_x - r.x, obs.ball_y - r.y)
            idle = (pp.enabled and not r.fallen and not r.kicking and dist <= pp.ball_distance
                    and math.hypot(r.vx, r.vy) < pp.still_speed and abs(r.omega) < pp.still_turn)
            still_dur = still.update(k, idle, obs.sim_time)
            if lie and lie_dur >= pp.fallen_seconds:
                calls.append(PenaltyCall("inactive_player", r.team, r.player, obs.sim_time, r.x, r.y, round(lie_dur, 3), 0.0,
                                         evidence=f"{k} lay fallen without getting up for {lie_dur:.2f} s"))
            elif idle and still_dur >= pp.still_seconds:
                calls.append(PenaltyCall("inactive_player", r.team, r.player, obs.sim_time, r.x, r.y, round(still_dur, 3), round(dist, 1),
                                         evidence=f"{k} did not move for {still_dur:.2f} s with the ball {dist:.0f} mm away"))
        return calls

    def _pickup(self, obs: RefereeObservation, live: dict[str, RobotObservation]) -> list[PenaltyCall]:
        pp = self.params.request_for_pickup
        calls = []
        t = obs.sim_time
        falls_seen, fall_times = self._falls_seen, self._fall_times
        quiet = pp.falls > 0  # no recent fall and none new: nothing changes, nothing is called
        for k, r in live.items():
            seen = falls_seen.get(k, r.falls)
            if quiet and seen == r.falls and not fall_times.get(k):
                falls_seen[k] = seen
                continue
            times = fall_times.setdefault(k, [])
            times.extend([t] * max(0, r.falls - seen))
            self._falls_seen[k] = r.falls
            times[:] = [x for x in times if t - x <= pp.window_seconds]
            if pp.enabled and len(times) >= pp.falls:
                calls.append(PenaltyCall("request_for_pickup", r.team, r.player, t, r.x, r.y, round(t - times[0], 3), float(len(times)),
                                         evidence=f"{k} fell {len(times)} times in {t - times[0]:.1f} s: it cannot stand"))
        return calls
