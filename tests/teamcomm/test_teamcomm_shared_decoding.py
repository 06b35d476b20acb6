"""Cheaper team-message handling gives the same messages: shared inspections, bodies decoded on
arrival, the radio's draw-free fates of unimpaired links, senders without their side's fates."""

from __future__ import annotations

import hashlib

import pytest

from spl.messages import TeamMessageOut, TrackedRobot
from teamcomm.budget import make_policy
from teamcomm.local import LocalTeamAir, LocalTeamEndpoint
from teamcomm.message import RejectReason, TeamMessageDecoder, decode_unchecked, encode, inspect, received_copy
from teamcomm.radio import LinkImpairment, Radio, RadioConfig


def _out(i: int) -> TeamMessageOut:
    opponents = [TrackedRobot(x=100.0 * k + i, y=-50.0 * k, vx=10.0, vy=-5.0,
                              covariance=[400.0, 0, 0, 0, 0, 900.0, 0, 0, 0, 0, 100.0, 0, 0, 0, 0, 100.0], age=0.1 * k)
                 for k in range(3)]
    return TeamMessageOut(x=10.0 * i, y=-20.0 * i, theta=0.01 * i, pose_sigma=30.0, ball_x=500.0 - i, ball_y=200.0, ball_vx=-100.0,
                          ball_covariance=[100.0, 10.0, 10.0, 400.0], ball_age=0.3, opponents=opponents, role="chaser")


def _traffic(radio: RadioConfig, share: bool, sender_fates: bool = True, ticks: int = 1500):
    """Four robots of one team send at 5 Hz and receive on every third tick; what each receives."""
    air = LocalTeamAir()
    eps = [LocalTeamEndpoint(air, "m", "blue", p, radio=radio, policy=make_policy("rate"), sender_fates=sender_fates) for p in (1, 2, 3, 4)]
    if not share:
        for ep in eps:
            ep.inspections = None  # every receiver inspects the bytes itself
    got = {ep.player: [] for ep in eps}
    rx_events = {ep.player: [] for ep in eps}
    for tick in range(1, ticks):
        t = tick * 0.01
        for ep in eps:
            if ep.policy.may_send_at(t):
                ep.send(_out(tick), tick, t)
        for ep in eps:
            if tick % 3 == 0 or ep.due_by(tick):
                msgs, events = ep.receive(tick, t)
                got[ep.player] += msgs.messages
                rx_events[ep.player] += events
    return eps, got, rx_events


@pytest.mark.parametrize("impairment", [LinkImpairment(), LinkImpairment(loss=0.2, duplicate=0.2, corrupt=0.3, jitter_ms=20.0, reorder=0.1)])
def test_shared_inspection_gives_every_receiver_what_it_decodes_alone(impairment):
    radio = RadioConfig(seed=3, default=impairment)
    eps_a, shared, events_a = _traffic(radio, share=True)
    eps_b, alone, events_b = _traffic(radio, share=False)
    assert sum(len(v) for v in shared.values()) > 300
    assert shared == alone
    assert events_a == events_b
    assert [ep.counters for ep in eps_a] == [ep.counters for ep in eps_b]
    if impairment.corrupt:
        assert sum(ep.counters["corrupted"] for ep in eps_a) > 10  # corrupted copies took the full decode
        assert sum(ep.decoder.rejected[RejectReason.BAD_CRC] for ep in eps_a) > 10


def test_receivers_own_their_messages():
    _, got, _ = _traffic(RadioConfig(seed=1), share=True, ticks=200)
    first = got[2][0]
    same_bytes = next(m for m in got[3] if m.player == first.player and m.sequence == first.sequence)
    assert first == same_bytes and first is not same_bytes
    assert first.opponents[0] is not same_bytes.opponents[0]
    first.opponents[0].covariance[0] = -1.0
    first.ball_covariance[0] = -1.0
    assert same_bytes.opponents[0].covariance[0] > 0 and same_bytes.ball_covariance[0] > 0


def test_senders_without_their_fates_change_nothing_the_receivers_get():
    radio = RadioConfig(seed=5, default=LinkImpairment(loss=0.3, duplicate=0.1))
    eps_a, with_fates, _ = _traffic(radio, share=True, sender_fates=True)
    eps_b, without, _ = _traffic(radio, share=True, sender_fates=False)
    assert with_fates == without
    assert [ep.counters for ep in eps_a] == [ep.counters for ep in eps_b]
    assert eps_a[0].radio.stats and not eps_b[0].radio.stats.get(("blue/1", "blue/2"))
    ep = eps_b[0]
    events = ep.send(_out(1), 10_000, 100.0)
    assert [e.kind for e in events] == ["sent"]


def test_inspection_and_accept_agree_with_decode():
    data = encode(_out(7), "blue", 2, 41, 700, 7.0)
    seen = inspect(data)
    assert seen.body_reject is None and seen.team == "blue" and seen.peek.sequence == 41
    msg, team = decode_unchecked(data, 7.5)
    assert received_copy(seen.message, 7.5) == msg and team == "blue"
    a, b = TeamMessageDecoder("blue"), TeamMessageDecoder("blue")
    for key_player in (2, 2, 3):  # accepted, then a duplicate, then a sender mismatch
        assert a.decode(data, "blue", key_player, 7.5) == b.accept(received_copy(seen.message, 7.5), seen.team, "blue", key_player)
    assert a.counts() == b.counts() == {"accepted": 1, "duplicate_sequence": 1, "sender_mismatch": 1}
    bad = bytearray(data)
    bad[-1] ^= 1
    assert inspect(bytes(bad)).peek is RejectReason.BAD_CRC
    truncated_body = data[:3] + b"\xff" * (len(data) - 3)
    assert inspect(truncated_body).message is None


def test_unimpaired_links_give_the_fates_the_draws_would_give():
    """A link with no impairment skips its draws; a link whose probabilities are too small to ever
    win a draw takes them: both give the same fates (delays, ticks, gaps, restarts)."""
    plain = Radio(RadioConfig(seed=9, default=LinkImpairment(delay_ms=35.0)))
    drawn = Radio(RadioConfig(seed=9, default=LinkImpairment(delay_ms=35.0, loss=1e-300, duplicate=1e-300)))
    seqs = [1, 2, 3, 5, 9, 10, 11, 3, 4]  # gaps, and a restart (a lower sequence sent later)
    out = []
    for radio in (plain, drawn):
        fates = []
        for i, seq in enumerate(seqs):
            tick = 20 * (i + 1)
            fates += radio.fates("blue/1", "blue/2", seq, tick, tick * 10)
        out.append(fates)
    assert len(out[0]) > len(seqs) and out[0] == out[1]
    assert not plain._hashers and drawn._hashers  # one link drew nothing, the other drew for every message
    assert plain.stats_dict() == drawn.stats_dict()


def test_radio_draws_equal_one_keyed_hash_of_link_purpose_and_sequence():
    radio = Radio(RadioConfig(seed=12345))
    for seq in (1, 2, 77, 2**40):
        for purpose in (b"m", b"x"):
            digest = hashlib.blake2b(b"blue/1>blue/3" + purpose + seq.to_bytes(8, "little"), digest_size=64,
                                     key=(12345).to_bytes(8, "little")).digest()
            words = [int.from_bytes(digest[8 * i: 8 * i + 8], "little") for i in range(8)]
            assert radio._draws(b"blue/1>blue/3", seq, purpose) == [(w >> 11) / 2**53 for w in words]
