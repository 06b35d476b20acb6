"""The GameController wire formats: packets built here with `struct` from the official layout."""

import math
import struct

import pytest
from hypothesis import given, settings, strategies as st

from spl import gc_packet as gp
from spl.messages import GameState, TeamInfo

# the official layouts, written out here independently of the codec
V18 = "<4s10Bhh" + ("6BHH" + "40B") * 2
V7 = "<4sI6BHI" + ("4B" + "22H") * 2
RGRT = "<4s4B3ff2f"


def test_layout_sizes_are_the_official_ones():
    assert struct.calcsize(V18) == 118 == gp.PACKET.size
    assert struct.calcsize(V7) == 116 == gp.PACKET_2011.size
    assert struct.calcsize(RGRT) == 32 == gp.RETURN_PACKET.size


def official_v18(packet_number=7, state=3, first_half=1, kicking=2, secs=-5, secondary=12):
    blue = [1, 0, 0, 1, 2, 0, 0, 1111] + [0, 0] * 20
    blue[8 + 2 * 2], blue[9 + 2 * 2] = 2, 25  # player 3 pushing, 25 s left
    red = [2, 1, 1, 1, 0, 3, 5, 987] + [0, 0] * 20
    red[8 + 2 * 0], red[9 + 2 * 0] = 7, 0  # player 1 request for pickup
    return struct.pack(V18, b"RGme", 18, packet_number, 4, 1, 0, 0, state, 0, first_half, kicking, secs, secondary, *blue, *red)


def test_an_official_packet_decodes_field_by_field():
    d = gp.unpack(official_v18())
    assert (d.version, d.packet_number, d.players_per_team, d.competition_phase, d.state, d.first_half, d.kicking_team) == (18, 7, 4, 1, 3, 1, 2)
    assert (d.secs_remaining, d.secondary_time) == (-5, 12)
    b, r = d.teams
    assert (b.team_number, b.field_player_colour, b.goalkeeper, b.score, b.message_budget) == (1, 0, 1, 2, 1111)
    assert (r.team_number, r.field_player_colour, r.goalkeeper_colour, r.penalty_shot, r.single_shots, r.message_budget) == (2, 1, 1, 3, 5, 987)
    assert (b.players[2].penalty, b.players[2].secs_till_unpenalised) == (2, 25)
    gs = gp.decode_game_state(official_v18())
    assert gs.state == "playing" and gs.first_half and gs.kicking_team == "red" and gs.secs_remaining == -5.0
    blue, red = gs.teams
    assert (blue.team, blue.goal_colour, blue.score, blue.message_budget) == ("blue", "blue", 2, 1111)
    assert blue.penalties == [0, 0, 2, 0] and blue.secs_till_unpenalised == [0, 0, 25, 0]
    assert (red.team, red.goal_colour) == ("red", "yellow")
    assert red.penalties == [8, 0, 0, 0]  # current REQUEST_FOR_PICKUP (7) is the 2011 code 8
    second = gp.decode_game_state(official_v18(first_half=0, kicking=255))
    assert second.teams[0].goal_colour == "yellow" and second.kicking_team == ""


def test_an_official_2011_packet_decodes():
    blue = [1, 0, 1, 3] + [0, 0] * 11
    red = [2, 1, 0, 1] + [0, 0] * 11
    red[4 + 2 * 3], red[5 + 2 * 3] = 5, 17  # player 4 illegal defender
    data = struct.pack(V7, b"RGme", 7, 4, 2, 0, 1, 0, 0, 0xFFFF, 300, *blue, *red)
    gs = gp.decode_game_state(data)
    assert gs.state == "set" and not gs.first_half and gs.kicking_team == "red" and gs.secs_remaining == 300
    assert gs.teams[0].goal_colour == "yellow" and gs.teams[1].goal_colour == "blue"
    assert gs.teams[1].penalties == [0, 0, 0, 5] and gs.teams[1].secs_till_unpenalised == [0, 0, 0, 17]


def test_a_status_packet_decodes():
    data = struct.pack(RGRT, b"RGrt", 4, 3, 2, 1, 1500.0, -200.0, 0.5, 1.25, 300.0, -40.0)
    s = gp.unpack_status(data)
    assert (s.player, s.team_number, s.fallen) == (3, 2, 1)
    assert (s.x, s.y, s.theta, s.ball_age, s.ball_x, s.ball_y) == (1500.0, -200.0, 0.5, 1.25, 300.0, -40.0)
    assert gp.pack_status(s) == data


u8 = st.integers(0, 255)
u16 = st.integers(0, 0xFFFF)


@st.composite
def v18_packets(draw):
    teams = [gp.TeamData(*[draw(u8) for _ in range(6)], draw(u16), draw(u16), [gp.RobotInfo(draw(u8), draw(u8)) for _ in range(20)])
             for _ in range(2)]
    return gp.GameControlData(*[draw(u8) for _ in range(9)], draw(st.integers(-0x8000, 0x7FFF)), draw(st.integers(-0x8000, 0x7FFF)), teams)


@given(v18_packets())
@settings(max_examples=200, deadline=None)
def test_every_field_of_the_current_packet_round_trips(d):
    data = gp.pack(d)
    assert len(data) == 118
    assert gp.unpack(data) == d
    assert struct.unpack(V18, data)[1] == 18


@given(st.lists(st.tuples(u8, u8, u8, u8, st.lists(st.tuples(u16, u16), min_size=11, max_size=11)), min_size=2, max_size=2),
       st.tuples(u8, u8, u8, u8, u8, u8, u16, st.integers(0, 0xFFFFFFFF)))
@settings(max_examples=200, deadline=None)
def test_every_field_of_the_2011_packet_round_trips(teams, head):
    d = gp.GameControlData2011(*head, teams=[gp.TeamData2011(*t[:4], [gp.RobotInfo(*p) for p in t[4]]) for t in teams])
    assert gp.unpack_2011(gp.pack_2011(d)) == d


finite = st.floats(allow_nan=False, allow_infinity=False, width=32)


@given(u8, u8, u8, finite, finite, finite, finite, finite, finite)
@settings(max_examples=200, deadline=None)
def test_every_field_of_the_status_packet_round_trips(player, team, fallen, x, y, th, age, bx, by):
    s = gp.RobotStatus(player, team, fallen, x, y, th, age, bx, by)
    assert gp.unpack_status(gp.pack_status(s)) == s


@given(st.binary(max_size=300))
@settings(max_examples=500, deadline=None)
def test_fuzzed_bytes_never_crash_the_decoders(data):
    for decode in (gp.decode_game_state, gp.unpack_status):
        try:
            decode(data)
        except gp.PacketError as exc:
            assert exc.reason in ("size", "header", "version", "team")


@given(st.binary(min_size=113, max_size=113), st.binary(min_size=108, max_size=108))
@settings(max_examples=300, deadline=None)
def test_fuzzed_bodies_behind_valid_headers_decode_or_are_refused(body18, body7):
    for data in (b"RGme" + bytes([18]) + body18, b"RGme" + struct.pack("<I", 7) + body7):
        try:
            gs = gp.decode_game_state(data)
        except gp.PacketError as exc:
            assert exc.reason in ("team",)
        else:
            assert isinstance(gs, GameState) and len(gs.teams) == 2


@pytest.mark.parametrize("data, reason", [
    (official_v18()[:-1], "size"),
    (b"RGmx" + official_v18()[4:], "header"),
    (official_v18()[:4] + bytes([17]) + official_v18()[5:], "version"),
    (b"", "size"),
])
def test_bad_packets_are_refused_with_the_reason(data, reason):
    with pytest.raises(gp.PacketError) as exc:
        gp.decode_game_state(data)
    assert exc.value.reason == reason


def test_a_packet_of_other_teams_is_refused_and_counted():
    f = gp.PacketFilter(expect_teams=(1, 2))
    assert f.decode(official_v18()) is not None
    other = bytearray(official_v18())
    other[gp._HEAD.size] = 9  # teams[0].teamNumber
    assert f.decode(bytes(other)) is None
    assert f.decode(b"junk") is None
    assert f.summary() == {"accepted": 1, "rejected": {"size": 1, "team": 1}}
    assert "team" in f.last_error or "size" in f.last_error


def game_state(**kw):
    gs = GameState(state="playing", first_half=False, kicking_team="blue", secs_remaining=73.6, secondary_time=4.2, teams=[
        TeamInfo(team="blue", team_number=1, goal_colour="yellow", score=3, penalties=[0, 2, 0, 8], secs_till_unpenalised=[0, 17, 0, 0], message_budget=1150),
        TeamInfo(team="red", team_number=2, goal_colour="blue", score=1, penalties=[5, 0, 6, 4], secs_till_unpenalised=[30, 0, 2, 9], message_budget=1200),
    ])
    for k, v in kw.items():
        setattr(gs, k, v)
    return gs


@pytest.mark.parametrize("version", [18, 7])
def test_a_game_state_survives_both_layouts(version):
    gs = game_state()
    back = gp.decode_game_state(gp.encode_game_state(gs, 300, version))
    assert back.state == gs.state and back.first_half == gs.first_half and back.kicking_team == "blue"
    assert back.secs_remaining == 74.0
    by_team = {t.team: t for t in back.teams}
    for t in gs.teams:
        b = by_team[t.team]
        assert (b.team_number, b.goal_colour, b.score, b.penalties, b.secs_till_unpenalised) == (
            t.team_number, t.goal_colour, t.score, t.penalties, t.secs_till_unpenalised)
        if version == 18:
            assert b.message_budget == t.message_budget
    if version == 18:
        assert back.sequence == 300 % 256 and back.secondary_time == 4.0


def test_the_2011_codes_the_referee_calls_survive_the_current_layout():
    for code in (1, 2, 4, 5, 6, 8, 14, 15):
        gs = game_state()
        gs.teams[0].penalties = [code, 0, 0, 0]
        assert gp.decode_game_state(gp.encode_game_state(gs, 1)).teams[0].penalties[0] == code


def test_packet_numbers_unwrap_in_order():
    u = gp.SequenceUnwrapper()
    seen = [u.unwrap(n % 256) for n in range(1, 700)]
    assert seen == list(range(1, 700))
    late = gp.SequenceUnwrapper()
    assert late.unwrap(600 % 256, hint=598) == 600
    assert late.unwrap(601 % 256) == 601
    assert math.isclose(gp.SequenceUnwrapper().unwrap(3, hint=0), 3)
