"""TeamChannel over a real pair of Zenoh sessions (peer mode, explicit loopback endpoints)."""

from __future__ import annotations

import json
import socket
import time
from collections import Counter

import pytest
import zenoh

from agent.memory.blocks import TeamMessageOut
from teamcomm import events as ev
from teamcomm import message as m
from teamcomm.budget import FixedRatePolicy
from teamcomm.channel import TeamChannel, team_key
from teamcomm.radio import BURST_PRESETS, DropReason, LinkImpairment, Partition, RadioConfig

TICK_S = 0.01


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def zenoh_config(listen: str | None = None, connect: str | None = None) -> zenoh.Config:
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps([listen] if listen else []))
    c.insert_json5("connect/endpoints", json.dumps([connect] if connect else []))
    return c


@pytest.fixture
def sessions():
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    a = zenoh.open(zenoh_config(listen=endpoint))
    b = zenoh.open(zenoh_config(connect=endpoint))
    yield a, b
    b.close()
    a.close()


def out_for(player: int, tick: int) -> TeamMessageOut:
    return TeamMessageOut(x=5.0 * tick, y=100.0 * player, theta=0.1, ball_x=500.0, ball_y=-200.0, ball_age=0.1 * (tick % 7))


def run_lockstep(channels: list[TeamChannel], ticks: int, send_until: int | None = None):
    """The lockstep order per tick: wait for teammates' messages up to their last sequence, receive, send."""
    log: dict[int, list[ev.TeamCommEvent]] = {c.player: [] for c in channels}
    received: dict[int, list[tuple[int, int, int, float]]] = {c.player: [] for c in channels}
    for tick in range(ticks):
        for c in channels:
            seqs = {o.player: o.last_sent_seq for o in channels if o is not c}
            assert c.wait_for(seqs, 5.0), c.last_wait_missing
            block, events = c.receive(tick, tick * TICK_S)
            log[c.player] += events
            received[c.player] += [(tick, msg.player, msg.sequence, msg.x) for msg in block.messages]
        if send_until is None or tick < send_until:
            for c in channels:
                log[c.player] += c.send(out_for(c.player, tick), tick, tick * TICK_S)
    return log, received


def lossy_radio(seed: int = 17) -> RadioConfig:
    return RadioConfig(
        seed=seed,
        default=LinkImpairment(loss=0.3, delay_ms=30, jitter_ms=20, duplicate=0.05, reorder=0.05, reorder_ms=150, corrupt=0.05, corrupt_bits=2),
    )


def fate_view(events: list[ev.TeamCommEvent], sender: str, receiver: str, side: str) -> list[tuple]:
    """What the radio did per copy, comparable between the sender's and the receiver's log."""
    out = []
    for e in events:
        if e.side != side or e.sender != sender or e.receiver != receiver or e.kind == ev.SENT:
            continue
        kind = ev.DELIVERED if e.kind == ev.REJECTED else e.kind
        reason = e.reason if e.kind in (ev.DROPPED, ev.CORRUPTED) else ""
        out.append((e.sequence, e.copy, kind, reason, e.delivery_tick))
    return sorted(out)


def test_channel_with_loss_delivers_and_its_logs_reconcile(sessions):
    a_session, b_session = sessions
    radio = lossy_radio()
    a = TeamChannel(a_session, "t1", "blue", 1, radio, FixedRatePolicy(50.0), teammates=[2])
    b = TeamChannel(b_session, "t1", "blue", 2, radio, FixedRatePolicy(50.0), teammates=[1])
    try:
        assert a.wait_for_teammates(timeout=5.0) and b.wait_for_teammates(timeout=5.0)
        assert a.key == team_key("spl", "t1", "blue", 1) and b.subscription_key == "spl/t1/team/blue/*"
        log, received = run_lockstep([a, b], ticks=700, send_until=600)
        assert a.pending() == 0 and b.pending() == 0
        for tx, rx in ((a, b), (b, a)):
            events = log[tx.player] + log[rx.player]
            # the sender's fates and the receiver's agree copy by copy
            view = fate_view(events, tx.robot, rx.robot, ev.TX)
            assert len(view) > 250 and view == fate_view(events, tx.robot, rx.robot, ev.RX)
            stats = rx.radio.stats[(tx.robot, rx.robot)]
            assert stats == tx.radio.stats[(tx.robot, rx.robot)]
            rx_events = [e for e in log[rx.player] if e.side == ev.RX and e.sender == tx.robot]
            kinds = Counter(e.kind for e in rx_events)
            assert stats.sent == tx.last_sent_seq == 300
            dropped = Counter(e.reason for e in rx_events if e.kind == ev.DROPPED)
            assert dropped == Counter({r.value: n for r, n in stats.dropped.items()})
            assert set(dropped) <= {DropReason.LOSS.value}
            assert kinds[ev.DUPLICATED] == stats.duplicated > 0
            assert kinds[ev.CORRUPTED] == stats.corrupted > 0
            assert kinds[ev.DELIVERED] + kinds[ev.REJECTED] == stats.delivered + stats.duplicated
            assert 0.6 < stats.delivered / stats.sent < 0.8
            # corrupted copies never get through; duplicates are refused by sequence number
            results = {(e.sequence, e.copy): e for e in rx_events if e.kind in (ev.DELIVERED, ev.REJECTED)}
            for e in rx_events:
                if e.kind == ev.CORRUPTED:
                    assert results[(e.sequence, e.copy)].kind == ev.REJECTED
            reasons = Counter(e.reason for e in rx_events if e.kind == ev.REJECTED)
            assert set(reasons) <= {"bad_crc", "wrong_size", "wrong_magic", "wrong_version", "out_of_range", "nan_value",
                                    "sender_mismatch", "duplicate_sequence", "stale_sequence"}
            assert rx.decoder.accepted == kinds[ev.DELIVERED] == len(received[rx.player])
            # every accepted message carries what the sender sent at its send tick, consumed at its delivery tick
            delivered_at = {e.sequence: e for e in rx_events if e.kind == ev.DELIVERED}
            for tick, player, seq, x in received[rx.player]:
                e = delivered_at[seq]
                assert player == tx.player and tick == e.tick >= e.delivery_tick
                assert x == pytest.approx(5.0 * e.send_tick, abs=1.25)
            summary = rx.summary()
            assert summary["delivered"] == kinds[ev.DELIVERED] and summary["dropped"] == kinds[ev.DROPPED]
            assert summary["radio"][f"{tx.robot}>{rx.robot}"]["sent"] == 300
            assert ev.counts(log[tx.player], ev.TX)[ev.SENT] == 300
    finally:
        a.close()
        b.close()


def test_lockstep_runs_are_identical_for_the_same_seed():
    def one_run(seed: int):
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        sa = zenoh.open(zenoh_config(listen=endpoint))
        sb = zenoh.open(zenoh_config(connect=endpoint))
        radio = RadioConfig(seed=seed, default=LinkImpairment(loss=0.2, burst=BURST_PRESETS["mild"], delay_ms=40, jitter_ms=30, duplicate=0.1))
        a = TeamChannel(sa, "t2", "red", 3, radio, FixedRatePolicy(25.0), teammates=[4])
        b = TeamChannel(sb, "t2", "red", 4, radio, FixedRatePolicy(25.0), teammates=[3])
        try:
            assert a.wait_for_teammates(timeout=5.0) and b.wait_for_teammates(timeout=5.0)
            log, received = run_lockstep([a, b], ticks=300)
            rx = [(e.kind, e.reason, e.sender, e.sequence, e.copy, e.tick) for p in (3, 4) for e in log[p] if e.side == ev.RX]
            return rx, received
        finally:
            a.close()
            b.close()
            sb.close()
            sa.close()

    first = one_run(5)
    assert first == one_run(5)
    assert first != one_run(6)


def test_silent_teammate_leaves_latest_and_wait_for_times_out(sessions):
    a_session, b_session = sessions
    a = TeamChannel(a_session, "t3", "blue", 1, RadioConfig(), FixedRatePolicy(5.0), teammates=[2])
    b = TeamChannel(b_session, "t3", "blue", 2, RadioConfig(), FixedRatePolicy(5.0), teammates=[1], teammate_timeout_s=0.5)
    try:
        assert a.wait_for_teammates([2], timeout=5.0)  # the sender waits: then it knows b's subscriber
        a.send(out_for(1, 0), 0, 0.0)
        assert b.wait_for({1: 1}, 5.0)
        block, _ = b.receive(1, 0.01)
        assert [msg.player for msg in block.messages] == [1] and [msg.player for msg in block.latest] == [1]
        block, _ = b.receive(40, 0.40)
        assert block.messages == [] and [msg.player for msg in block.latest] == [1]
        block, _ = b.receive(60, 0.60)
        assert block.latest == []
        assert not b.wait_for({1: 2, 3: 1}, 0.05)
        assert b.last_wait_missing == {1: 2, 3: 1}
        assert b.wait_for({1: 1, 2: 99, 3: 0}, 0.05)  # own number and zero are not waited for
        assert b.arrived_seq(1) == 1 and b.arrived_seq(3) == 0
    finally:
        a.close()
        b.close()


def test_foreign_and_malformed_traffic_is_rejected_and_logged(sessions):
    a_session, b_session = sessions
    b = TeamChannel(b_session, "t4", "blue", 2, RadioConfig(), FixedRatePolicy(5.0), teammates=[1, 3, 4])
    try:
        assert b.wait_for_teammates([], timeout=1.0)
        valid_from_3 = m.encode(out_for(3, 0), "blue", 3, 1, 0, 0.0)
        puts = [
            ("spl/t4/team/blue/1", b"\x00" * 40),  # wrong magic
            ("spl/t4/team/blue/4", valid_from_3),  # a message claiming blue 3 on blue 4's key
            ("spl/t4/team/blue/x", valid_from_3),  # not a player key
            ("spl/t4/team/blue/3", valid_from_3[:-1] + bytes((valid_from_3[-1] ^ 0xFF,))),  # bad CRC
            ("spl/t4/team/blue/3", valid_from_3),  # fine
            ("spl/t4/team/blue/3", valid_from_3),  # the same message again
        ]
        probe = a_session.declare_publisher("spl/t4/team/blue/3")
        deadline = time.monotonic() + 5.0
        while not probe.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.005)
        probe.undeclare()
        for key, data in puts:
            a_session.put(key, data)
        events: list[ev.TeamCommEvent] = []
        block_messages = []
        while len(events) < len(puts) and time.monotonic() < deadline + 5.0:
            time.sleep(0.01)
            block, new = b.receive(5, 0.05)
            events += new
            block_messages += block.messages
        reasons = [(e.kind, e.reason, e.sender) for e in events]
        assert (ev.REJECTED, "wrong_magic", "blue/1") in reasons
        assert (ev.REJECTED, "sender_mismatch", "blue/4") in reasons
        assert (ev.REJECTED, "bad_key", "spl/t4/team/blue/x") in reasons
        assert (ev.REJECTED, "bad_crc", "blue/3") in reasons
        assert (ev.DELIVERED, "", "blue/3") in reasons
        assert (ev.REJECTED, "duplicate_sequence", "blue/3") in reasons
        assert [msg.player for msg in block_messages] == [3]
        counts = b.decoder.counts()
        assert counts["accepted"] == 1 and counts["bad_crc"] == 1 and counts["sender_mismatch"] == 1
    finally:
        b.close()


def test_partition_splits_a_team_of_four_and_heals():
    """Four robots, four sessions in a full mesh; blue 1-2 cannot hear blue 3-4 from 2 s to 3 s."""
    ports = [free_port() for _ in range(4)]
    sessions_ = []
    for i, port in enumerate(ports):
        c = zenoh_config(listen=f"tcp/127.0.0.1:{port}")
        c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in ports[:i]]))
        sessions_.append(zenoh.open(c))
    radio = RadioConfig(seed=4, partitions=(Partition(2.0, 3.0, (("blue/1", "blue/2"), ("blue/3", "blue/4"))),))
    channels = [
        TeamChannel(s, "t5", "blue", p, radio, FixedRatePolicy(10.0), teammate_timeout_s=0.5) for p, s in zip(range(1, 5), sessions_)
    ]
    try:
        assert all(c.wait_for_teammates(timeout=5.0) for c in channels)
        heard: dict[int, list[tuple[int, set[int]]]] = {c.player: [] for c in channels}
        log: dict[int, list[ev.TeamCommEvent]] = {c.player: [] for c in channels}
        for tick in range(450):
            for c in channels:
                assert c.wait_for({o.player: o.last_sent_seq for o in channels if o is not c}, 5.0)
                block, events = c.receive(tick, tick * TICK_S)
                log[c.player] += events
                heard[c.player].append((tick, {msg.player for msg in block.latest}))
            for c in channels:
                log[c.player] += c.send(out_for(c.player, tick), tick, tick * TICK_S)
        side = {1: {1, 2}, 2: {1, 2}, 3: {3, 4}, 4: {3, 4}}
        for player, seen in heard.items():
            mates = {1, 2, 3, 4} - {player}
            for tick, latest in seen:
                if 150 <= tick < 200 or 360 <= tick:
                    assert latest == mates, (player, tick, latest)
                if 260 <= tick < 300:  # 0.5 s after the cut, the other side has timed out
                    assert latest == side[player] - {player}, (player, tick, latest)
            rx = log[player]
            cut = [e for e in rx if e.side == ev.RX and e.kind == ev.DROPPED]
            assert cut and all(e.reason == "partition" and side[int(e.sender[-1])] != side[player] for e in cut)
            assert all(200 <= e.send_tick < 300 for e in cut)
            assert len(cut) == 2 * 10  # two robots on the other side, 10 messages each in the window
    finally:
        for c in channels:
            c.close()
        for s in sessions_:
            s.close()
