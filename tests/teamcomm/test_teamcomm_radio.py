"""The radio: statistics against the configuration, determinism, partitions, delivery ticks."""

from __future__ import annotations

import math
import statistics

import pytest

from teamcomm.radio import (
    BURST_PRESETS,
    DropReason,
    GilbertElliott,
    LinkImpairment,
    LinkRule,
    Partition,
    Radio,
    RadioConfig,
    flip_bits,
)

BLUE = [f"blue/{p}" for p in range(1, 5)]
TICKS_PER_MESSAGE = 20  # 5 Hz at 10 ms ticks


def run_link(radio: Radio, sender: str, receiver: str, n: int, start: int = 1) -> list:
    out = []
    for seq in range(start, start + n):
        tick = seq * TICKS_PER_MESSAGE
        out += radio.fates(sender, receiver, seq, tick, tick * 10)
    return out


def config(**settings) -> RadioConfig:
    return RadioConfig(seed=7, default=LinkImpairment(**settings))


def test_perfect_radio_delivers_everything_one_tick_later():
    radio = Radio(RadioConfig())
    assert radio.config.is_perfect
    fates = run_link(radio, "blue/1", "blue/2", 500)
    assert all(f.drop is None and len(f.deliveries) == 1 for f in fates)
    assert all(f.deliveries[0].delivery_tick == f.send_tick + 1 and not f.deliveries[0].flipped_bits for f in fates)


def test_independent_loss_matches_configuration():
    radio = Radio(config(loss=0.3))
    n = 20_000
    fates = run_link(radio, "blue/1", "blue/2", n)
    ratio = sum(f.delivered for f in fates) / n
    assert abs(ratio - 0.7) < 0.02
    stats = radio.stats[("blue/1", "blue/2")]
    assert stats.sent == n and stats.delivered + stats.dropped[DropReason.LOSS] == n
    assert radio.stats_dict()["total"]["delivery_ratio"] == pytest.approx(ratio)
    # losses are independent: P(lost | previous lost) ~ P(lost)
    lost = [not f.delivered for f in fates]
    after_loss = [b for a, b in zip(lost, lost[1:]) if a]
    assert abs(sum(after_loss) / len(after_loss) - 0.3) < 0.03


def test_gilbert_elliott_burst_matches_configuration():
    ge = BURST_PRESETS["burst"]
    assert ge.average_loss == pytest.approx(0.5)
    radio = Radio(config(burst=ge))
    n = 20_000
    fates = []
    for receiver in BLUE[1:]:
        fates += run_link(radio, "blue/1", receiver, n)
    bad = [f.burst_bad for f in fates]
    assert abs(sum(bad) / len(bad) - ge.stationary_bad) < 0.03
    in_bad = [f for f in fates if f.burst_bad]
    in_good = [f for f in fates if not f.burst_bad]
    assert abs(sum(not f.delivered for f in in_bad) / len(in_bad) - ge.loss_bad) < 0.02
    assert abs(sum(not f.delivered for f in in_good) / len(in_good) - ge.loss_good) < 0.02
    assert abs(sum(f.delivered for f in fates) / len(fates) - config(burst=ge).default.delivery_ratio) < 0.03
    # bursts: mean run length of the bad state ~ 1 / p_bad_to_good
    runs, current = [], 0
    for f in fates[:n]:
        if f.burst_bad:
            current += 1
        elif current:
            runs.append(current)
            current = 0
    assert abs(statistics.mean(runs) - ge.mean_burst_length) < 1.5
    assert all(f.drop in (None, DropReason.BURST) for f in fates)


def test_burst_and_independent_loss_combine():
    ge = GilbertElliott(p_good_to_bad=0.05, p_bad_to_good=0.2, loss_good=0.0, loss_bad=1.0)
    imp = LinkImpairment(loss=0.1, burst=ge)
    radio = Radio(RadioConfig(seed=1, default=imp))
    fates = run_link(radio, "blue/1", "blue/2", 20_000)
    assert abs(sum(f.delivered for f in fates) / len(fates) - imp.delivery_ratio) < 0.02
    reasons = {f.drop for f in fates}
    assert reasons == {None, DropReason.BURST, DropReason.LOSS}


def test_delay_jitter_duplication_reordering_corruption():
    imp = LinkImpairment(delay_ms=80, jitter_ms=20, duplicate=0.1, reorder=0.05, reorder_ms=300, corrupt=0.02, corrupt_bits=3)
    radio = Radio(RadioConfig(seed=11, default=imp))
    n = 20_000
    fates = run_link(radio, "blue/2", "blue/3", n)
    copies = [d for f in fates for d in f.deliveries]
    plain = [d.delay_us / 1000 for d in copies if not d.reordered]
    assert abs(statistics.mean(plain) - 80) < 1.0
    assert abs(statistics.pstdev(plain) - 20) < 1.0
    dup = sum(len(f.deliveries) - 1 for f in fates) / n
    assert abs(dup - 0.1) < 0.01
    reordered = [d for d in copies if d.reordered]
    assert abs(len(reordered) / n - 0.05) < 0.008
    assert abs(statistics.mean(d.delay_us / 1000 for d in reordered) - 380) < 5
    corrupted = [d for d in copies if d.flipped_bits]
    assert abs(len(corrupted) / len(copies) - 0.02) < 0.005
    assert all(len(d.flipped_bits) == 3 for d in corrupted)
    stats = radio.stats[("blue/2", "blue/3")]
    assert (stats.duplicated, stats.corrupted, stats.reordered) == (
        sum(len(f.deliveries) - 1 for f in fates),
        len(corrupted),
        len(reordered),
    )
    # every copy is consumed at send_tick + max(1, ceil(delay / 10 ms))
    for f in fates:
        for d in f.deliveries:
            assert d.delivery_tick == f.send_tick + max(1, math.ceil(d.delay_us / 10_000))


def test_delivery_tick_rule():
    radio = Radio(RadioConfig(tick_ms=10))
    assert [radio.delivery_tick(100, us) for us in (0, 1, 10_000, 10_001, 25_000, 80_000)] == [101, 101, 101, 102, 103, 108]
    coarse = Radio(RadioConfig(tick_ms=20))
    assert coarse.delivery_tick(0, 30_000) == 2


def test_same_seed_same_fates_other_seed_other_fates():
    imp = LinkImpairment(loss=0.2, burst=BURST_PRESETS["mild"], delay_ms=30, jitter_ms=15, duplicate=0.05, corrupt=0.05)
    a = run_link(Radio(RadioConfig(seed=5, default=imp)), "red/1", "red/2", 2000)
    b = run_link(Radio(RadioConfig(seed=5, default=imp)), "red/1", "red/2", 2000)
    c = run_link(Radio(RadioConfig(seed=6, default=imp)), "red/1", "red/2", 2000)
    assert a == b
    assert a != c
    # links are independent streams
    d = run_link(Radio(RadioConfig(seed=5, default=imp)), "red/1", "red/3", 2000)
    assert [f.drop for f in a] != [f.drop for f in d]


def test_sender_and_receiver_agree_even_when_messages_never_arrive():
    imp = LinkImpairment(loss=0.1, burst=BURST_PRESETS["burst"], delay_ms=20, jitter_ms=10, duplicate=0.05, corrupt=0.05)
    cfg = RadioConfig(seed=99, default=imp)
    sender, receiver = Radio(cfg), Radio(cfg)
    sent = {}
    for seq in range(1, 3001):
        (f,) = sender.fates("blue/1", "blue/4", seq, seq * 20, seq * 200)
        sent[seq] = f
    # the receiver physically gets only every message but those with seq % 7 == 3
    for seq in range(1, 3001):
        if seq % 7 == 3:
            continue
        fates = receiver.fates("blue/1", "blue/4", seq, seq * 20, seq * 200)
        mine = fates[-1]
        assert mine == sent[seq]
        for gap in fates[:-1]:
            assert gap.gap and gap.sequence % 7 == 3
            assert gap.burst_bad == sent[gap.sequence].burst_bad
            assert gap.drop == (sent[gap.sequence].drop or DropReason.NOT_RECEIVED)
    stats = receiver.stats[("blue/1", "blue/4")]
    assert stats.sent == 3000
    assert stats.dropped[DropReason.NOT_RECEIVED] == sum(1 for s, f in sent.items() if s % 7 == 3 and f.delivered)


def test_late_receiver_steps_silently_and_restart_starts_over():
    cfg = RadioConfig(seed=3, default=LinkImpairment(burst=BURST_PRESETS["burst"]))
    sender, late = Radio(cfg), Radio(cfg)
    sent = [sender.fates("blue/1", "blue/2", s, s, s * 10)[0] for s in range(1, 201)]
    assert late.fates("blue/1", "blue/2", 150, 150, 1500, first_contact_silent=True) == [sent[149]]
    assert late.stats[("blue/1", "blue/2")].sent == 1
    assert late.fates("blue/1", "blue/2", 150, 150, 1500) == []  # already evaluated
    again = late.fates("blue/1", "blue/2", 1, 5000, 50_000)  # lower sequence, later time: restart
    assert len(again) == 1 and again[0].sequence == 1 and again[0].burst_bad == sent[0].burst_bad


def test_scheduled_rule_and_partition():
    cfg = RadioConfig(
        seed=2,
        rules=(LinkRule("blue/1", "blue/2", 10.0, 20.0, (("loss", 1.0),)),),
        partitions=(Partition(60.0, 90.0, (("blue/1", "blue/2"), ("blue/3", "blue/4"))),),
    )
    radio = Radio(cfg)
    by_link: dict[tuple[str, str], list] = {}
    for seq in range(1, 121 * 5):  # 5 Hz for 120 s
        t_ms = seq * 200
        for s in BLUE:
            for r in BLUE:
                if s != r:
                    by_link.setdefault((s, r), []).extend(radio.fates(s, r, seq, t_ms // 10, t_ms))
    for (s, r), fates in by_link.items():
        for f in fates:
            t = f.send_time_ms / 1000
            cross = (s in BLUE[:2]) != (r in BLUE[:2])
            if 60 <= t < 90 and cross:
                assert f.drop == DropReason.PARTITION
            elif 10 <= t < 20 and (s, r) == ("blue/1", "blue/2"):
                assert f.drop == DropReason.LOSS
            else:
                assert f.drop is None, (s, r, t)
    assert radio.stats[("blue/1", "blue/3")].dropped[DropReason.PARTITION] == 150
    assert radio.stats[("blue/1", "blue/2")].dropped[DropReason.LOSS] == 50
    # a single group is cut off from everyone else
    alone = Partition(0.0, 1.0, (("blue/3",),))
    assert alone.separates("blue/3", "blue/1", 500) and not alone.separates("blue/1", "blue/2", 500)
    assert not alone.separates("blue/3", "blue/1", 1000)


def test_later_rules_override_earlier_ones_and_patterns_match():
    cfg = RadioConfig(
        default=LinkImpairment(loss=0.1, delay_ms=5),
        rules=(
            LinkRule("blue/*", "*", settings=(("loss", 0.5),)),
            LinkRule(("blue/1", "blue/2"), "blue/[34]", settings=(("loss", 0.9), ("delay_ms", 50.0))),
        ),
    )
    assert cfg.impairment("red/1", "red/2", 0).loss == 0.1
    assert cfg.impairment("blue/3", "blue/1", 0).loss == 0.5
    imp = cfg.impairment("blue/2", "blue/4", 0)
    assert (imp.loss, imp.delay_ms) == (0.9, 50.0)


def test_invalid_configurations_are_refused():
    with pytest.raises(ValueError):
        RadioConfig(default=LinkImpairment(loss=1.5))
    with pytest.raises(ValueError):
        RadioConfig(default=LinkImpairment(jitter_ms=-1))
    with pytest.raises(ValueError):
        RadioConfig(default=LinkImpairment(burst=GilbertElliott(0.0, 0.0)))
    with pytest.raises(ValueError):
        LinkRule(settings=(("lossy", 0.1),))
    with pytest.raises(ValueError):
        RadioConfig(rules=(LinkRule(settings=(("duplicate", 2.0),)),))
    with pytest.raises(ValueError):
        Partition(10.0, 5.0, (("blue/1",),))
    with pytest.raises(ValueError):
        RadioConfig(tick_ms=0)


def test_flip_bits():
    data = bytes(range(16))
    assert flip_bits(data, ()) == data
    assert flip_bits(data, (0,))[0] == 0x80
    assert flip_bits(data, (15,))[1] == 0x01 ^ 0x01
    assert flip_bits(data, (5, 5)) == data
    assert flip_bits(data, (128 + 7,)) == flip_bits(data, (7,))  # modulo the length in bits
