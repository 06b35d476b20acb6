"""The team message: round trip, size, schema, every rejection reason, fuzzing the decoder."""

from __future__ import annotations

import json
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agent.memory.blocks import TeamMessageIn, TeamMessageOut, TrackedRobot
from teamcomm import message as m
from teamcomm.message import RejectReason, TeamMessageDecoder

# ---- strategies ----------------------------------------------------------------------------------
coord = st.floats(-4900.0, 4900.0)
small = st.floats(0.0, 1.0)


@st.composite
def covariance2(draw, lo: float = 2.0, hi: float = 15000.0) -> list[float]:
    sx = draw(st.floats(lo, hi))
    sy = draw(st.floats(lo, hi))
    rho = draw(st.floats(-0.95, 0.95))
    cxy = rho * sx * sy
    return [sx * sx, cxy, cxy, sy * sy]


@st.composite
def tracked(draw) -> TrackedRobot:
    c2 = draw(covariance2())
    svx = draw(st.floats(2.0, 8000.0))
    svy = draw(st.floats(2.0, 8000.0))
    cov = [c2[0], c2[1], 0.0, 0.0, c2[2], c2[3], 0.0, 0.0, 0.0, 0.0, svx * svx, 0.0, 0.0, 0.0, 0.0, svy * svy]
    return TrackedRobot(
        x=draw(coord), y=draw(coord), vx=draw(st.floats(-2900, 2900)), vy=draw(st.floats(-2900, 2900)),
        covariance=cov, age=draw(st.floats(0.0, 6.0)),
    )


@st.composite
def messages_out(draw) -> TeamMessageOut:
    has_ball = draw(st.booleans())
    return TeamMessageOut(
        x=draw(coord),
        y=draw(coord),
        theta=draw(st.floats(-10.0, 10.0)),
        pose_sigma=draw(st.floats(2.0, 15000.0)),
        ball_x=draw(coord),
        ball_y=draw(coord),
        ball_vx=draw(st.floats(-4900, 4900)),
        ball_vy=draw(st.floats(-4900, 4900)),
        ball_covariance=draw(covariance2()),
        ball_age=draw(st.floats(0.0, 99.0)) if has_ball else 1e9,
        opponents=draw(st.lists(tracked(), max_size=m.MAX_OPPONENTS)),
        role=draw(st.sampled_from(m.ROLES[:-1])),
        fallen=draw(st.booleans()),
        penalized=draw(st.booleans()),
    )


def angle_error(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def close_ratio(a: float, b: float, ratio: float) -> bool:
    return max(a, b) / min(a, b) <= ratio


def out_of(msg: TeamMessageIn) -> TeamMessageOut:
    return TeamMessageOut(
        x=msg.x, y=msg.y, theta=msg.theta, pose_sigma=msg.pose_sigma, ball_x=msg.ball_x, ball_y=msg.ball_y,
        ball_vx=msg.ball_vx, ball_vy=msg.ball_vy, ball_covariance=list(msg.ball_covariance), ball_age=msg.ball_age,
        opponents=list(msg.opponents), role=msg.role, fallen=msg.fallen, penalized=msg.penalized,
    )


def sample_out(opponents: int = 4) -> TeamMessageOut:
    opp = [
        TrackedRobot(x=300.0 * i, y=-200.0 * i, vx=100.0, vy=-50.0, covariance=[1e4, 50, 0, 0, 50, 2e4, 0, 0, 0, 0, 900, 0, 0, 0, 0, 400], age=0.2 * i)
        for i in range(opponents)
    ]
    return TeamMessageOut(
        x=1200.0, y=-800.0, theta=1.0, pose_sigma=120.0, ball_x=500.0, ball_y=250.0, ball_vx=800.0, ball_vy=-100.0,
        ball_covariance=[400.0, 30.0, 30.0, 900.0], ball_age=0.4, opponents=opp, role="chaser",
    )


def decode(data: bytes, team: str = "blue", player: int = 2, receiver_team: str = "blue"):
    return TeamMessageDecoder(receiver_team).decode(data, team, player, 1.0)


# ---- round trip ----------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(
    out=messages_out(),
    sequence=st.integers(1, (1 << 32) - 1),
    tick=st.integers(0, (1 << 28) - 1),
    sim_time=st.floats(0.0, 200000.0),
    player=st.integers(1, m.MAX_PLAYER),
    team=st.sampled_from(m.TEAMS),
)
def test_round_trip_within_quantization(out, sequence, tick, sim_time, player, team):
    data = m.encode(out, team, player, sequence, tick, sim_time)
    assert m.MIN_MESSAGE_BYTES <= len(data) <= m.MAX_MESSAGE_BYTES
    msg, reason = TeamMessageDecoder(team).decode(data, team, player, 5.0)
    assert reason is None, reason
    assert (msg.player, msg.sequence, msg.received_time) == (player, sequence, 5.0)
    assert abs(msg.sent_time - sim_time) <= 0.0005 + 1e-9
    assert abs(msg.x - out.x) <= 1.25 + 1e-6 and abs(msg.y - out.y) <= 1.25 + 1e-6
    assert angle_error(msg.theta, out.theta) <= math.pi / 1023 + 1e-9
    assert close_ratio(msg.pose_sigma, out.pose_sigma, 1.021)
    assert (msg.role, msg.fallen, msg.penalized) == (out.role, out.fallen, out.penalized)
    if out.ball_age <= m.BALL_AGE_LIMIT:
        assert abs(msg.ball_x - out.ball_x) <= 1.25 + 1e-6 and abs(msg.ball_y - out.ball_y) <= 1.25 + 1e-6
        assert abs(msg.ball_vx - out.ball_vx) <= 5 + 1e-6 and abs(msg.ball_vy - out.ball_vy) <= 5 + 1e-6
        assert abs(msg.ball_age - out.ball_age) <= 0.05 + 1e-9
        assert close_ratio(math.sqrt(msg.ball_covariance[0]), math.sqrt(out.ball_covariance[0]), 1.021)
        assert close_ratio(math.sqrt(msg.ball_covariance[3]), math.sqrt(out.ball_covariance[3]), 1.021)
        rho_in = out.ball_covariance[1] / math.sqrt(out.ball_covariance[0] * out.ball_covariance[3])
        rho_out = msg.ball_covariance[1] / math.sqrt(msg.ball_covariance[0] * msg.ball_covariance[3])
        assert abs(rho_in - rho_out) <= 1.0 / 126 + 1e-9
        assert msg.ball_covariance[1] == msg.ball_covariance[2]
    else:
        assert msg.ball_age == m.BALL_AGE_NEVER
    assert len(msg.opponents) == len(out.opponents)
    for got, want in zip(msg.opponents, out.opponents):
        assert abs(got.x - want.x) <= 2.5 + 1e-6 and abs(got.y - want.y) <= 2.5 + 1e-6
        assert abs(got.vx - want.vx) <= 12.5 + 1e-6 and abs(got.vy - want.vy) <= 12.5 + 1e-6
        assert abs(got.age - want.age) <= 0.05 + 1e-9
        assert len(got.covariance) == 16
        assert close_ratio(math.sqrt(got.covariance[0]), math.sqrt(want.covariance[0]), 1.085)
        assert close_ratio(math.sqrt(got.covariance[15]), math.sqrt(want.covariance[15]), 1.16)
        assert got.covariance[1] == got.covariance[4]


@settings(max_examples=200, deadline=None)
@given(out=messages_out(), sequence=st.integers(1, 10**6), sim_time=st.floats(0.0, 10000.0))
def test_reencoding_a_decoded_message_gives_the_same_bytes(out, sequence, sim_time):
    data = m.encode(out, "red", 3, sequence, 7, sim_time)
    msg, _ = TeamMessageDecoder("red").decode(data, "red", 3)
    assert m.encode(out_of(msg), "red", 3, sequence, 7, msg.sent_time) == data


@settings(max_examples=100, deadline=None)
@given(out=messages_out())
def test_field_codes_and_section_codecs_agree(out):
    """The per-field reference (`Field.encode/decode`) and the generated section code match."""
    data = m.encode(out, "blue", 1, 5, 9, 1.5)
    msg, _ = TeamMessageDecoder("blue").decode(data, "blue", 1)
    sections = m.unpack_codes(data)
    pose = {f.name: f.decode(c) for f, c in zip(m.POSE.fields, sections[1][1])}
    assert (pose["x"], pose["y"], pose["theta"], pose["pose_sigma"]) == (msg.x, msg.y, msg.theta, msg.pose_sigma)
    assert m.POSE.fields[0].encode(out.x) == sections[1][1][0]
    assert m.POSE.fields[2].encode(out.theta) == sections[1][1][2]
    assert m.pack_codes(sections) == data


def test_largest_message_fits_the_spl_limit():
    out = sample_out(opponents=m.MAX_OPPONENTS + 3)
    data = m.encode(out, "blue", 4, (1 << 32) - 1, (1 << 28) - 1, 1e9)
    assert len(data) == m.message_size(True, m.MAX_OPPONENTS) <= m.MAX_MESSAGE_BYTES
    msg, _ = TeamMessageDecoder("blue").decode(data, "blue", 4)
    assert len(msg.opponents) == m.MAX_OPPONENTS
    assert [o.age for o in msg.opponents] == sorted(o.age for o in msg.opponents)  # the youngest are kept
    assert m.message_size(False, 0) == m.MIN_MESSAGE_BYTES


def test_encoder_sanitizes_beliefs_and_refuses_a_bad_identity():
    out = sample_out(2)
    out.ball_x = math.nan
    out.opponents[1].vx = math.inf
    out.pose_sigma = math.nan
    out.role = "goalie-in-training"
    out.x = 1e7  # clamped to the field range
    msg, _ = decode(m.encode(out, "blue", 2, 1, 0, 0.0))
    assert msg.ball_age == m.BALL_AGE_NEVER
    assert len(msg.opponents) == 1
    assert msg.role == "other"
    assert msg.x == m.FIELD_RANGE_MM
    assert msg.pose_sigma == pytest.approx(20000.0)
    out.opponents[0].age = 30.0
    msg, _ = decode(m.encode(out, "blue", 2, 1, 0, 0.0))
    assert msg.opponents == []
    for bad in (dict(team="green"), dict(player=0), dict(player=8), dict(sequence=0), dict(tick=-1)):
        args = {"team": "blue", "player": 2, "sequence": 1, "tick": 0, **bad}
        with pytest.raises(m.EncodeError):
            m.encode(sample_out(), args["team"], args["player"], args["sequence"], args["tick"], 0.0)
    nan_pose = sample_out()
    nan_pose.theta = math.nan
    with pytest.raises(m.EncodeError):
        m.encode(nan_pose, "blue", 2, 1, 0, 0.0)


def test_schema_describes_every_field():
    schema = json.loads(m.message_schema_json())
    assert schema["version"] == m.VERSION and schema["max_bytes"] == 128
    sections = {s["name"]: s for s in schema["sections"]}
    assert set(sections) == {"header", "pose", "ball", "opponent"}
    for section in m.SECTIONS:
        described = sections[section.name]
        assert sum(f["bits"] for f in described["fields"]) == section.bits == described["bits"]
    xfield = next(f for f in sections["opponent"]["fields"] if f["name"] == "x")
    assert xfield["bits"] == 11 and xfield["unit"] == "mm"
    assert set(schema["reject_reasons"]) == {r.value for r in RejectReason}


def test_peek_reads_the_header():
    data = m.encode(sample_out(), "red", 3, 42, 1234, 12.345)
    assert m.peek(data) == m.Peek("red", 3, 42, 1234, 12345)
    assert m.send_time_ms(12.345) == 12345
    assert m.peek(data[:10]) == RejectReason.WRONG_SIZE


# ---- rejections ----------------------------------------------------------------------------------
def recode(data: bytes, section_name: str, field_name: str, code: int, index: int = 0) -> bytes:
    """`data` with one field's raw code replaced (and a valid CRC)."""
    sections = m.unpack_codes(data)
    hits = [codes for s, codes in sections if s.name == section_name]
    section = next(s for s in m.SECTIONS if s.name == section_name)
    hits[index][section.index(field_name)] = code
    return m.pack_codes(sections)


def test_every_rejection_reason():
    good = m.encode(sample_out(), "blue", 2, 10, 100, 1.0)
    assert decode(good)[1] is None
    cases = {
        RejectReason.WRONG_SIZE: [good[:2], m.with_crc(good[:-6] + good[-4:]), m.with_crc(good + bytes(3)), good + bytes(100)],
        RejectReason.WRONG_MAGIC: [b"XX" + good[2:]],
        RejectReason.WRONG_VERSION: [good[:2] + bytes((m.VERSION + 1,)) + good[3:]],
        RejectReason.BAD_CRC: [good[:-1] + bytes(((good[-1] ^ 1),)), good[:20] + bytes((good[20] ^ 0x10,)) + good[21:]],
        RejectReason.OUT_OF_RANGE: [
            recode(good, "header", "player", 0),
            recode(good, "header", "team", 3),
            recode(good, "header", "role", 15),
            recode(good, "header", "sequence", 0),
            recode(good, "pose", "x", m.POSE.fields[0].max_code + 1),
            recode(good, "opponent", "x", m.OPPONENT.fields[0].max_code + 1, index=2),
            m.with_crc(good[:-5] + bytes((good[-5] | 0x01,)) + good[-4:]),  # padding bit set
        ],
        RejectReason.NAN_VALUE: [
            recode(good, "pose", "theta", m.POSE.fields[2].nan_code),
            recode(good, "ball", "vx", m.BALL.fields[2].nan_code),
            recode(good, "opponent", "sigma_x", m.OPPONENT.fields[4].nan_code, index=1),
            recode(good, "header", "send_time", m.HEADER.fields[4].nan_code),
        ],
    }
    # the padding case relies on the sample having padding bits in its last body byte
    assert (m.body_bits(True, 4) % 8) != 0
    for reason, samples in cases.items():
        for data in samples:
            assert decode(data)[1] == reason, (reason, data.hex())
    assert decode(good, team="blue", player=3)[1] == RejectReason.SENDER_MISMATCH
    assert decode(good, team="red", player=2)[1] == RejectReason.SENDER_MISMATCH
    red = m.encode(sample_out(), "red", 2, 10, 100, 1.0)
    assert decode(red, team="red", player=2, receiver_team="blue")[1] == RejectReason.WRONG_TEAM

    decoder = TeamMessageDecoder("blue")
    first = m.encode(sample_out(), "blue", 2, 10, 100, 1.0)
    later = m.encode(sample_out(), "blue", 2, 11, 120, 1.2)
    assert decoder.decode(first, "blue", 2)[1] is None
    assert decoder.decode(first, "blue", 2)[1] == RejectReason.DUPLICATE_SEQUENCE
    assert decoder.decode(later, "blue", 2)[1] is None
    assert decoder.decode(first, "blue", 2)[1] == RejectReason.STALE_SEQUENCE
    restarted = m.encode(sample_out(), "blue", 2, 1, 500, 5.0)  # lower sequence, later send time
    assert decoder.decode(restarted, "blue", 2)[1] is None
    assert decoder.decode(first, "blue", 3)[1] == RejectReason.SENDER_MISMATCH
    counts = decoder.counts()
    assert counts["accepted"] == 3 and counts["duplicate_sequence"] == 1 and counts["stale_sequence"] == 1
    # another sender's state is separate
    assert decoder.decode(m.encode(sample_out(), "blue", 4, 10, 100, 1.0), "blue", 4)[1] is None


def test_decoder_never_raises_on_random_and_mutated_bytes():
    rng = random.Random(20240601)
    decoder = TeamMessageDecoder("blue")
    valid = [m.encode(sample_out(k), "blue", 2, 100 + k, 10 * k, 1.0 + k) for k in range(0, m.MAX_OPPONENTS + 1)]
    outcomes: dict[str, int] = {}
    for i in range(10_000):
        base = rng.choice(valid)
        kind = i % 5
        if kind == 0:
            data = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 140)))
        elif kind == 1:
            data = bytearray(base)
            for _ in range(rng.randrange(1, 6)):
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            data = bytes(data)
        elif kind == 2:  # mutated body with a valid CRC: exercises the checks after the CRC
            data = bytearray(base)
            for _ in range(rng.randrange(1, 4)):
                data[rng.randrange(3, len(data) - 4)] = rng.getrandbits(8)
            data = m.with_crc(bytes(data))
        elif kind == 3:  # truncated or extended, CRC fixed up
            cut = rng.randrange(0, len(base) + 20)
            data = m.with_crc(base[:cut] + bytes(rng.getrandbits(8) for _ in range(max(0, cut - len(base)))) + bytes(4)) if cut >= 4 else base[:cut]
        else:  # random codes in every field, valid CRC
            sections = [(m.HEADER, [rng.getrandbits(f.bits) for f in m.HEADER.fields])]
            sections.append((m.POSE, [rng.getrandbits(f.bits) for f in m.POSE.fields]))
            for s in [m.BALL] * rng.randrange(0, 2) + [m.OPPONENT] * rng.randrange(0, 9):
                sections.append((s, [rng.getrandbits(f.bits) for f in s.fields]))
            data = m.pack_codes(sections)
        assert isinstance(m.peek(data), (m.Peek, RejectReason))
        msg, reason = decoder.decode(data, "blue", rng.randrange(1, 8), 0.0)
        assert (msg is None) != (reason is None)
        if msg is not None:
            values = [msg.x, msg.y, msg.theta, msg.pose_sigma, msg.ball_x, msg.ball_y, msg.ball_age, *msg.ball_covariance]
            assert all(math.isfinite(v) for v in values)
            assert all(math.isfinite(v) for o in msg.opponents for v in (o.x, o.y, o.vx, o.vy, o.age, *o.covariance))
        key = "accepted" if reason is None else reason.value
        outcomes[key] = outcomes.get(key, 0) + 1
    assert decoder.decode("not bytes", "blue", 2)[1] is not None  # type: ignore[arg-type]
    assert decoder.decode(None, "blue", 2)[1] is not None  # type: ignore[arg-type]
    assert {"bad_crc", "wrong_size", "out_of_range", "nan_value", "wrong_magic"} <= set(outcomes)
