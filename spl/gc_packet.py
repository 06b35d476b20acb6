"""The GameController's wire formats: the game state packet and the robots' status answer.

* `RGme` version 18 (118 bytes, UDP 3838, 2 Hz): what our game controller publishes on `gc/state`
  (exactly these bytes) and, with `--udp`, broadcasts; what `spl match --external-gc` follows.
* `RGme` version 7 (116 bytes): the 2011 layout, an alternative UDP output for tools of that era.
* `RGrt` version 4 (32 bytes, UDP 3939): a robot's status back to the GameController.

All little-endian, no padding. `unpack_*` raise `PacketError` whose `reason` is one of
`size`, `header`, `version`, `team` (`PacketFilter` counts them); they never raise anything
else for any input bytes.

Mapping to the game-state record (`spl.messages.GameState`): teams[0] of the packet is the team
that defends the blue goal (-x) in the first half and the yellow goal in the second (version 18
has no goal colour; version 7 carries it); the team colour comes from the field-player colour;
penalty codes are mapped between the 2011 codes of the record and the current codes
(`spl.penalties`); seconds are whole seconds on the wire; the record's `sequence` is the packet
number (0-255; the receiver unwraps it).
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from dataclasses import dataclass, field

from spl.messages import GameState, TeamInfo
from spl.penalties import CODE_2011_FROM_CURRENT, CURRENT_FROM_2011, MANUAL_PENALTY

GAMECONTROLLER_DATA_PORT = 3838
GAMECONTROLLER_RETURN_PORT = 3939
HEADER = b"RGme"
RETURN_HEADER = b"RGrt"
VERSION = 18
VERSION_2011 = 7
RETURN_VERSION = 4
MAX_NUM_PLAYERS = 20
MAX_NUM_PLAYERS_2011 = 11

_HEAD = struct.Struct("<4s10Bhh")
_TEAM = struct.Struct("<6BHH" + "2B" * MAX_NUM_PLAYERS)
PACKET = struct.Struct("<4s10Bhh" + ("6BHH" + "40B") * 2)
"""Version 18: 118 bytes."""
_HEAD7 = struct.Struct("<4sI6BHI")
_TEAM7 = struct.Struct("<4B" + "2H" * MAX_NUM_PLAYERS_2011)
PACKET_2011 = struct.Struct("<4sI6BHI" + ("4B" + "22H") * 2)
"""Version 7: 116 bytes."""
RETURN_PACKET = struct.Struct("<4s4B3ff2f")
"""Robot status, version 4: 32 bytes."""

STATE_CODES = {"initial": 0, "ready": 1, "set": 2, "playing": 3, "finished": 4, "standby": 5}
STATE_NAMES = {v: k for k, v in STATE_CODES.items()}
COLOUR_CODES = {"blue": 0, "red": 1, "yellow": 2, "black": 3, "white": 4, "green": 5, "orange": 6, "purple": 7, "brown": 8, "gray": 9}
COLOUR_NAMES = {v: k for k, v in COLOUR_CODES.items()}
GOAL_BLUE, GOAL_YELLOW = 0, 1
KICKING_NONE = 255
DROPBALL_2011 = 2


class PacketError(ValueError):
    """A packet that is not what it claims to be; `reason` says why (size, header, version, team)."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


# ---- the packets, field by field ---------------------------------------------------------------
@dataclass
class RobotInfo:
    penalty: int = 0
    secs_till_unpenalised: int = 0


@dataclass
class TeamData:
    """One team of a version 18 packet."""

    team_number: int = 0
    field_player_colour: int = 0
    goalkeeper_colour: int = 0
    goalkeeper: int = 1
    score: int = 0
    penalty_shot: int = 0
    single_shots: int = 0
    message_budget: int = 0
    players: list[RobotInfo] = field(default_factory=lambda: [RobotInfo() for _ in range(MAX_NUM_PLAYERS)])


@dataclass
class GameControlData:
    """A version 18 packet (RoboCupGameControlData), every field."""

    packet_number: int = 0
    players_per_team: int = 4
    competition_phase: int = 0
    competition_type: int = 0
    game_phase: int = 0
    state: int = 0
    set_play: int = 0
    first_half: int = 1
    kicking_team: int = KICKING_NONE
    secs_remaining: int = 0
    secondary_time: int = 0
    teams: list[TeamData] = field(default_factory=lambda: [TeamData(), TeamData()])
    version: int = VERSION


@dataclass
class TeamData2011:
    team_number: int = 0
    team_colour: int = 0
    goal_colour: int = 0
    score: int = 0
    players: list[RobotInfo] = field(default_factory=lambda: [RobotInfo() for _ in range(MAX_NUM_PLAYERS_2011)])


@dataclass
class GameControlData2011:
    """A version 7 packet (the 2011 GameController), every field."""

    players_per_team: int = 4
    state: int = 0
    first_half: int = 1
    kick_off_team: int = 0
    secondary_state: int = 0
    drop_in_team: int = 0
    drop_in_time: int = 0xFFFF
    secs_remaining: int = 0
    teams: list[TeamData2011] = field(default_factory=lambda: [TeamData2011(), TeamData2011()])
    version: int = VERSION_2011


@dataclass
class RobotStatus:
    """RoboCupGameControlReturnData version 4: a robot's status."""

    player: int = 0
    team_number: int = 0
    fallen: int = 0
    x: float = 0.0
    """mm, field frame with +x towards the goal the robot attacks"""
    y: float = 0.0
    theta: float = 0.0
    ball_age: float = -1.0
    """s since the robot saw the ball, -1 never"""
    ball_x: float = 0.0
    """mm, robot-relative"""
    ball_y: float = 0.0
    version: int = RETURN_VERSION


def _u8(v: int) -> int:
    return max(0, min(255, int(v)))


def _u16(v: int) -> int:
    return max(0, min(0xFFFF, int(v)))


def _i16(v: int) -> int:
    return max(-0x8000, min(0x7FFF, int(v)))


def _check_teams(numbers: tuple[int, ...], expect_teams: tuple[int, ...] | None) -> None:
    if expect_teams:
        missing = [t for t in expect_teams if t not in numbers]
        if missing:
            raise PacketError("team", f"team number(s) {', '.join(map(str, missing))} not in the packet (it has {numbers[0]} and {numbers[1]})")


def pack(data: GameControlData) -> bytes:
    head = _HEAD.pack(HEADER, _u8(data.version), _u8(data.packet_number), _u8(data.players_per_team), _u8(data.competition_phase),
                      _u8(data.competition_type), _u8(data.game_phase), _u8(data.state), _u8(data.set_play), _u8(data.first_half),
                      _u8(data.kicking_team), _i16(data.secs_remaining), _i16(data.secondary_time))
    out = [head]
    for t in data.teams[:2]:
        players = (list(t.players) + [RobotInfo()] * MAX_NUM_PLAYERS)[:MAX_NUM_PLAYERS]
        flat = [x for p in players for x in (_u8(p.penalty), _u8(p.secs_till_unpenalised))]
        out.append(_TEAM.pack(_u8(t.team_number), _u8(t.field_player_colour), _u8(t.goalkeeper_colour), _u8(t.goalkeeper), _u8(t.score),
                              _u8(t.penalty_shot), _u16(t.single_shots), _u16(t.message_budget), *flat))
    return b"".join(out)


def unpack(data: bytes, expect_teams: tuple[int, ...] | None = None) -> GameControlData:
    """A version 18 packet; PacketError for anything else."""
    data = bytes(data)
    if len(data) != PACKET.size:
        raise PacketError("size", f"a version {VERSION} packet has {PACKET.size} bytes, got {len(data)}")
    if data[:4] != HEADER:
        raise PacketError("header", f"header {data[:4]!r} is not {HEADER!r}")
    if data[4] != VERSION:
        raise PacketError("version", f"version {data[4]} is not {VERSION}")
    h = _HEAD.unpack_from(data, 0)
    teams = []
    for i in range(2):
        v = _TEAM.unpack_from(data, _HEAD.size + i * _TEAM.size)
        players = [RobotInfo(v[8 + 2 * k], v[9 + 2 * k]) for k in range(MAX_NUM_PLAYERS)]
        teams.append(TeamData(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], players))
    _check_teams((teams[0].team_number, teams[1].team_number), expect_teams)
    return GameControlData(packet_number=h[2], players_per_team=h[3], competition_phase=h[4], competition_type=h[5], game_phase=h[6],
                           state=h[7], set_play=h[8], first_half=h[9], kicking_team=h[10], secs_remaining=h[11], secondary_time=h[12],
                           teams=teams, version=h[1])


def pack_2011(data: GameControlData2011) -> bytes:
    head = _HEAD7.pack(HEADER, max(0, int(data.version)), _u8(data.players_per_team), _u8(data.state), _u8(data.first_half),
                       _u8(data.kick_off_team), _u8(data.secondary_state), _u8(data.drop_in_team), _u16(data.drop_in_time),
                       max(0, min(0xFFFFFFFF, int(data.secs_remaining))))
    out = [head]
    for t in data.teams[:2]:
        players = (list(t.players) + [RobotInfo()] * MAX_NUM_PLAYERS_2011)[:MAX_NUM_PLAYERS_2011]
        flat = [x for p in players for x in (_u16(p.penalty), _u16(p.secs_till_unpenalised))]
        out.append(_TEAM7.pack(_u8(t.team_number), _u8(t.team_colour), _u8(t.goal_colour), _u8(t.score), *flat))
    return b"".join(out)


def unpack_2011(data: bytes, expect_teams: tuple[int, ...] | None = None) -> GameControlData2011:
    """A version 7 packet; PacketError for anything else."""
    data = bytes(data)
    if len(data) != PACKET_2011.size:
        raise PacketError("size", f"a version {VERSION_2011} packet has {PACKET_2011.size} bytes, got {len(data)}")
    if data[:4] != HEADER:
        raise PacketError("header", f"header {data[:4]!r} is not {HEADER!r}")
    h = _HEAD7.unpack_from(data, 0)
    if h[1] != VERSION_2011:
        raise PacketError("version", f"version {h[1]} is not {VERSION_2011}")
    teams = []
    for i in range(2):
        v = _TEAM7.unpack_from(data, _HEAD7.size + i * _TEAM7.size)
        players = [RobotInfo(v[4 + 2 * k], v[5 + 2 * k]) for k in range(MAX_NUM_PLAYERS_2011)]
        teams.append(TeamData2011(v[0], v[1], v[2], v[3], players))
    _check_teams((teams[0].team_number, teams[1].team_number), expect_teams)
    return GameControlData2011(players_per_team=h[2], state=h[3], first_half=h[4], kick_off_team=h[5], secondary_state=h[6],
                               drop_in_team=h[7], drop_in_time=h[8], secs_remaining=h[9], teams=teams, version=h[1])


def pack_status(s: RobotStatus) -> bytes:
    vals = [float(v) if math.isfinite(v) else 0.0 for v in (s.x, s.y, s.theta, s.ball_age, s.ball_x, s.ball_y)]
    return RETURN_PACKET.pack(RETURN_HEADER, _u8(s.version), _u8(s.player), _u8(s.team_number), _u8(s.fallen), *vals)


def unpack_status(data: bytes, expect_teams: tuple[int, ...] | None = None) -> RobotStatus:
    data = bytes(data)
    if len(data) != RETURN_PACKET.size:
        raise PacketError("size", f"a status packet has {RETURN_PACKET.size} bytes, got {len(data)}")
    if data[:4] != RETURN_HEADER:
        raise PacketError("header", f"header {data[:4]!r} is not {RETURN_HEADER!r}")
    v = RETURN_PACKET.unpack(data)
    if v[1] != RETURN_VERSION:
        raise PacketError("version", f"status version {v[1]} is not {RETURN_VERSION}")
    if expect_teams and v[3] not in expect_teams:
        raise PacketError("team", f"status from team {v[3]}, expected {' or '.join(map(str, expect_teams))}")
    return RobotStatus(player=v[2], team_number=v[3], fallen=v[4], x=v[5], y=v[6], theta=v[7], ball_age=v[8], ball_x=v[9], ball_y=v[10], version=v[1])


# ---- the game-state record <-> packets -----------------------------------------------------------
def _ordered_teams(gs: GameState) -> list[TeamInfo]:
    """teams[0]: the team that defends the blue goal in the first half (the yellow one in the second)."""
    teams = list(gs.teams)[:2]
    while len(teams) < 2:
        teams.append(TeamInfo(team="red" if teams and teams[0].team == "blue" else "blue"))
    home_goal = "blue" if gs.first_half else "yellow"
    if teams[1].goal_colour == home_goal and teams[0].goal_colour != home_goal:
        teams.reverse()
    return teams


def _players(ti: TeamInfo, n: int) -> list[tuple[int, int]]:
    pen = list(ti.penalties) + [0] * n
    secs = list(ti.secs_till_unpenalised) + [0] * n
    return [(int(pen[i]), int(secs[i])) for i in range(n)]


def from_game_state(gs: GameState, packet_number: int, players_per_team: int = 4) -> GameControlData:
    teams = []
    numbers = {}
    for ti in _ordered_teams(gs):
        colour = COLOUR_CODES.get(ti.team, 0)
        numbers[ti.team] = ti.team_number
        players = [RobotInfo(CURRENT_FROM_2011.get(p, MANUAL_PENALTY), min(255, max(0, s))) for p, s in _players(ti, players_per_team)]
        teams.append(TeamData(team_number=ti.team_number, field_player_colour=colour, goalkeeper_colour=colour, goalkeeper=1,
                              score=ti.score, message_budget=ti.message_budget, players=players))
    return GameControlData(
        packet_number=packet_number % 256, players_per_team=players_per_team, state=STATE_CODES.get(gs.state, 0),
        first_half=1 if gs.first_half else 0, kicking_team=numbers.get(gs.kicking_team, KICKING_NONE) if gs.kicking_team else KICKING_NONE,
        secs_remaining=round(gs.secs_remaining), secondary_time=round(gs.secondary_time), teams=teams,
    )


def to_game_state(d: GameControlData) -> GameState:
    n = max(0, min(MAX_NUM_PLAYERS, d.players_per_team))
    first = bool(d.first_half)
    teams = []
    for i, t in enumerate(d.teams):
        defends_blue = (i == 0) == first
        teams.append(TeamInfo(
            team=COLOUR_NAMES.get(t.field_player_colour, f"colour_{t.field_player_colour}"), team_number=t.team_number, score=t.score,
            goal_colour="blue" if defends_blue else "yellow",
            penalties=[CODE_2011_FROM_CURRENT.get(p.penalty, MANUAL_PENALTY) for p in t.players[:n]],
            secs_till_unpenalised=[p.secs_till_unpenalised for p in t.players[:n]], message_budget=t.message_budget,
        ))
    kicking = next((t.team for t in teams if t.team_number == d.kicking_team), "") if d.kicking_team != KICKING_NONE else ""
    return GameState(state=STATE_NAMES.get(d.state, f"state_{d.state}"), first_half=first, kicking_team=kicking,
                     secs_remaining=float(d.secs_remaining), secondary_time=float(d.secondary_time), teams=teams, sequence=d.packet_number)


def from_game_state_2011(gs: GameState, players_per_team: int = 4) -> GameControlData2011:
    teams = []
    for ti in _ordered_teams(gs):
        players = [RobotInfo(p, s) for p, s in _players(ti, players_per_team)]
        teams.append(TeamData2011(team_number=ti.team_number, team_colour=0 if ti.team == "blue" else 1,
                                  goal_colour=GOAL_BLUE if ti.goal_colour == "blue" else GOAL_YELLOW, score=ti.score, players=players))
    kick = {"blue": 0, "red": 1}.get(gs.kicking_team, DROPBALL_2011)
    state = STATE_CODES.get(gs.state, 0)
    return GameControlData2011(players_per_team=players_per_team, state=state if state <= 4 else 0, first_half=1 if gs.first_half else 0,
                               kick_off_team=kick, secs_remaining=max(0, round(gs.secs_remaining)), teams=teams)


def to_game_state_2011(d: GameControlData2011) -> GameState:
    n = max(0, min(MAX_NUM_PLAYERS_2011, d.players_per_team))
    teams = [TeamInfo(team={0: "blue", 1: "red"}.get(t.team_colour, f"colour_{t.team_colour}"), team_number=t.team_number, score=t.score,
                      goal_colour="blue" if t.goal_colour == GOAL_BLUE else "yellow",
                      penalties=[p.penalty for p in t.players[:n]], secs_till_unpenalised=[p.secs_till_unpenalised for p in t.players[:n]])
             for t in d.teams]
    kicking = {0: "blue", 1: "red"}.get(d.kick_off_team, "")
    return GameState(state=STATE_NAMES.get(d.state, f"state_{d.state}"), first_half=bool(d.first_half), kicking_team=kicking,
                     secs_remaining=float(d.secs_remaining), teams=teams)


def encode_game_state(gs: GameState, packet_number: int, version: int = VERSION, players_per_team: int = 4) -> bytes:
    """The packet for a game state, in the current (18) or the 2011 (7) layout."""
    if version == VERSION:
        return pack(from_game_state(gs, packet_number, players_per_team))
    if version == VERSION_2011:
        return pack_2011(from_game_state_2011(gs, players_per_team))
    raise ValueError(f"GameController packet version must be {VERSION} or {VERSION_2011}, got {version}")


def decode_game_state(data: bytes, expect_teams: tuple[int, ...] | None = None) -> GameState:
    """A game state from a version 18 or version 7 packet; PacketError for anything else."""
    data = bytes(data)
    if len(data) == PACKET_2011.size and data[:4] == HEADER:
        return to_game_state_2011(unpack_2011(data, expect_teams))
    return to_game_state(unpack(data, expect_teams))


def parse_team_numbers(text: str) -> tuple[int, int]:
    """"BLUE,RED" -> two different team numbers 1..255; ValueError with one line otherwise."""
    try:
        a, b = (int(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"--team-numbers must be two numbers BLUE,RED, got {text!r}") from None
    if not (0 < a < 256 and 0 < b < 256) or a == b:
        raise ValueError(f"--team-numbers must be two different numbers 1..255, got {text!r}")
    return a, b


class PacketFilter:
    """Decodes game-state packets, counting the accepted ones and the rejected ones by reason."""

    def __init__(self, expect_teams: tuple[int, ...] | None = None) -> None:
        self.expect_teams = expect_teams
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.last_error = ""

    def decode(self, data: bytes) -> GameState | None:
        """The game state, or None (counted, `last_error` says why)."""
        try:
            gs = decode_game_state(data, self.expect_teams)
        except PacketError as exc:
            self.rejected[exc.reason] += 1
            self.last_error = f"{exc.reason}: {exc}"
            return None
        self.accepted += 1
        return gs

    def decode_status(self, data: bytes) -> RobotStatus | None:
        try:
            st = unpack_status(data, self.expect_teams)
        except PacketError as exc:
            self.rejected[exc.reason] += 1
            self.last_error = f"{exc.reason}: {exc}"
            return None
        self.accepted += 1
        return st

    def summary(self) -> dict:
        return {"accepted": self.accepted, "rejected": dict(sorted(self.rejected.items()))}


class SequenceUnwrapper:
    """Turns 8-bit packet numbers received in order into a running count."""

    def __init__(self) -> None:
        self.last: int | None = None

    def unwrap(self, number: int, hint: int = 0) -> int:
        """`hint`: the running count expected near this packet (used for the first one)."""
        number &= 0xFF
        if self.last is None:
            full = number
            if hint > 0:
                full = hint - (hint % 256) + number
                if full - hint > 128:
                    full -= 256
                elif hint - full > 128:
                    full += 256
            self.last = full
        else:
            self.last = self.last + ((number - self.last) % 256)
        return self.last
