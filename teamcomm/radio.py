"""A seeded radio between team-message publishers and subscribers.

Each directed link (sender robot -> receiver robot, robot ids like "blue/1") can lose messages
independently, lose them in bursts (a Gilbert-Elliott chain), delay them with jitter, duplicate,
reorder (hold a message back so later ones overtake it), corrupt bits, and cut robots off from
each other in scheduled partitions. Settings come from a `RadioConfig`: a default for every
link, rules that override settings on matching links (optionally only for a window of send time),
and partitions.

Determinism: the fate of message `sequence` on a link is a pure function of the match seed, the
link, the sequence number and the send time. Every random draw is a hash of (seed, link,
sequence); settings are looked up at the send time; the Gilbert-Elliott chain steps exactly once
per sequence number, in sequence order, whether or not the message arrives. So the sender and the
receiver, each with its own `Radio` built from the same config, compute the same fates without
talking to each other, and both can log them. A delivered copy is consumed at tick
`send_tick + max(1, ceil(delay / tick))`.
"""

from __future__ import annotations

import dataclasses
import enum
import fnmatch
import hashlib
import math
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import msgspec

MAX_FLIPPED_BIT = 128 * 8
"""Bit positions of corruption are drawn below this and taken modulo the message's length in bits."""
MAX_STEPPED_GAP = 100_000
"""A jump in sequence numbers larger than this resynchronizes the chain instead of stepping through it."""


def robot_id(team: str, player: int) -> str:
    """The name of a robot in radio configurations: "blue/1"."""
    return f"{team}/{player}"


class DropReason(str, enum.Enum):
    """Why a message did not reach a receiver."""

    PARTITION = "partition"
    BURST = "burst"
    LOSS = "loss"
    NOT_RECEIVED = "not_received"
    """The radio would have delivered it, but it never physically arrived (seen as a sequence gap)."""


@dataclass(frozen=True)
class GilbertElliott:
    """Bursty loss: a two-state Markov chain stepped once per message.

    In the good state a message is lost with `loss_good`, in the bad state with `loss_bad`.
    Before each message the chain moves good -> bad with `p_good_to_bad` and bad -> good with
    `p_bad_to_good`. The chain starts in the good state.
    """

    p_good_to_bad: float
    p_bad_to_good: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def validate(self) -> None:
        for name in ("p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
            _probability(name, getattr(self, name))
        if self.p_good_to_bad + self.p_bad_to_good <= 0:
            raise ValueError("burst: p_good_to_bad and p_bad_to_good cannot both be 0")

    @property
    def stationary_bad(self) -> float:
        """Long-run fraction of messages sent in the bad state."""
        return self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)

    @property
    def average_loss(self) -> float:
        pb = self.stationary_bad
        return pb * self.loss_bad + (1.0 - pb) * self.loss_good

    @property
    def mean_burst_length(self) -> float:
        """Mean number of consecutive messages sent in the bad state."""
        return math.inf if self.p_bad_to_good == 0 else 1.0 / self.p_bad_to_good


BURST_PRESETS: dict[str, GilbertElliott] = {
    "burst": GilbertElliott(p_good_to_bad=0.1, p_bad_to_good=0.1, loss_good=0.05, loss_bad=0.95),
    "mild": GilbertElliott(p_good_to_bad=0.02, p_bad_to_good=0.25, loss_good=0.01, loss_bad=0.8),
    "outage": GilbertElliott(p_good_to_bad=0.01, p_bad_to_good=0.04, loss_good=0.0, loss_bad=1.0),
}
"""Named burst models: "burst" averages 50 % loss in bursts of ~10 messages (2 s at 5 Hz);
"mild" averages ~8 %; "outage" loses everything for ~25 messages at a time, 20 % overall."""


def _probability(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")


def _non_negative(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (value >= 0 and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class LinkImpairment:
    """What the radio does to messages on one link."""

    loss: float = 0.0
    """probability of losing a message, independently of every other"""
    burst: GilbertElliott | None = None
    """bursty loss on top of `loss`"""
    delay_ms: float = 0.0
    """mean delivery delay (simulated time)"""
    jitter_ms: float = 0.0
    """standard deviation of the delay (normal, clipped at 0)"""
    duplicate: float = 0.0
    """probability of delivering a second copy (with its own delay and corruption)"""
    reorder: float = 0.0
    """probability of holding a message back by `reorder_ms` so that later ones overtake it"""
    reorder_ms: float = 300.0
    """extra delay of a reordered message"""
    corrupt: float = 0.0
    """probability that a delivered copy has `corrupt_bits` bits flipped"""
    corrupt_bits: int = 1

    def validate(self) -> None:
        for name in ("loss", "duplicate", "reorder", "corrupt"):
            _probability(name, getattr(self, name))
        for name in ("delay_ms", "jitter_ms", "reorder_ms"):
            _non_negative(name, getattr(self, name))
        if isinstance(self.corrupt_bits, bool) or not isinstance(self.corrupt_bits, int) or not 1 <= self.corrupt_bits <= 32:
            raise ValueError(f"corrupt_bits must be an integer 1..32, got {self.corrupt_bits!r}")
        if self.burst is not None:
            if not isinstance(self.burst, GilbertElliott):
                raise ValueError(f"burst must be a GilbertElliott model, got {self.burst!r}")
            self.burst.validate()

    @property
    def delivery_ratio(self) -> float:
        """Expected long-run fraction of messages delivered (at least once)."""
        burst = self.burst.average_loss if self.burst is not None else 0.0
        return (1.0 - self.loss) * (1.0 - burst)


LINK_SETTINGS = tuple(f.name for f in dataclasses.fields(LinkImpairment))


def _patterns(value: Any, what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = (value,)
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{what}: expected a robot pattern or a list of them (e.g. \"blue/1\", \"blue/*\"), got {value!r}")
    out = tuple(value)
    if not out or not all(isinstance(p, str) and p for p in out):
        raise ValueError(f"{what}: expected a robot pattern or a list of them (e.g. \"blue/1\", \"blue/*\")")
    return out


def _matches(robot: str, patterns: tuple[str, ...]) -> bool:
    return any(fnmatch.fnmatchcase(robot, p) for p in patterns)


def _ms(seconds: float) -> int | None:
    return None if seconds == math.inf else round(seconds * 1000.0)


@dataclass(frozen=True)
class LinkRule:
    """Override settings on the links from `senders` to `receivers` (fnmatch patterns over robot
    ids such as "blue/1", "blue/*", "*"), for messages sent in [start_s, end_s)."""

    senders: tuple[str, ...] = ("*",)
    receivers: tuple[str, ...] = ("*",)
    start_s: float = 0.0
    end_s: float = math.inf
    settings: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "senders", _patterns(self.senders, "link rule senders"))
        object.__setattr__(self, "receivers", _patterns(self.receivers, "link rule receivers"))
        unknown = [k for k, _ in self.settings if k not in LINK_SETTINGS]
        if unknown:
            raise ValueError(f"link rule: unknown setting(s) {unknown} (known: {', '.join(LINK_SETTINGS)})")
        if not (self.end_s > self.start_s):
            raise ValueError(f"link rule: end_s ({self.end_s}) must be after start_s ({self.start_s})")

    def applies(self, sender: str, receiver: str, send_time_ms: int) -> bool:
        end = _ms(self.end_s)
        return (
            _ms(self.start_s) <= send_time_ms
            and (end is None or send_time_ms < end)
            and _matches(sender, self.senders)
            and _matches(receiver, self.receivers)
        )


@dataclass(frozen=True)
class Partition:
    """Between start_s and end_s (send time), robots in different groups cannot hear each other.

    Groups are lists of robot patterns; a robot in no group belongs to an implicit group of all
    the others, so `[["blue/3"]]` cuts blue 3 off from everyone and
    `[["blue/1", "blue/2"], ["blue/3", "blue/4"]]` splits a team in two.
    """

    start_s: float
    end_s: float
    groups: tuple[tuple[str, ...], ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "groups", tuple(_patterns(g, "partition group") for g in self.groups))
        if not self.groups:
            raise ValueError("partition: needs at least one group")
        if not (self.end_s > self.start_s):
            raise ValueError(f"partition: end_s ({self.end_s}) must be after start_s ({self.start_s})")

    def group_of(self, robot: str) -> int:
        for i, g in enumerate(self.groups):
            if _matches(robot, g):
                return i
        return -1

    def separates(self, sender: str, receiver: str, send_time_ms: int) -> bool:
        end = _ms(self.end_s)
        if send_time_ms < _ms(self.start_s) or (end is not None and send_time_ms >= end):
            return False
        return self.group_of(sender) != self.group_of(receiver)


@dataclass(frozen=True)
class RadioConfig:
    """The radio of one match."""

    seed: int = 0
    default: LinkImpairment = field(default_factory=LinkImpairment)
    rules: tuple[LinkRule, ...] = ()
    partitions: tuple[Partition, ...] = ()
    tick_ms: int = 10
    """simulation tick; a delivered copy is consumed at send_tick + max(1, ceil(delay / tick))"""

    def __post_init__(self) -> None:
        self.default.validate()
        if isinstance(self.tick_ms, bool) or not isinstance(self.tick_ms, int) or self.tick_ms <= 0:
            raise ValueError(f"tick_ms must be a positive integer, got {self.tick_ms!r}")
        for rule in self.rules:
            _resolve(self.default, (rule,)).validate()

    def impairment(self, sender: str, receiver: str, send_time_ms: int) -> LinkImpairment:
        """Settings for a message on this link sent at this time (default, then matching rules in order)."""
        if not self.rules:
            return self.default
        active = tuple(r for r in self.rules if r.applies(sender, receiver, send_time_ms))
        return _resolve(self.default, active)

    def partitioned(self, sender: str, receiver: str, send_time_ms: int) -> bool:
        return any(p.separates(sender, receiver, send_time_ms) for p in self.partitions)

    @property
    def is_perfect(self) -> bool:
        """True when no setting anywhere impairs any message."""
        return not self.rules and not self.partitions and self.default == LinkImpairment()


def _resolve(default: LinkImpairment, rules: tuple[LinkRule, ...]) -> LinkImpairment:
    if not rules:
        return default
    changes: dict[str, Any] = {}
    for r in rules:
        changes.update(r.settings)
    return dataclasses.replace(default, **changes)


# ---- fates ---------------------------------------------------------------------------------------
# Fates and deliveries are immutable records made for every message on every link: msgspec's
# frozen structs build in a tenth of a frozen dataclass's time.
class Delivery(msgspec.Struct, frozen=True):
    """One copy of a message that reaches the receiver."""

    copy: int
    """0 for the original, 1 for a duplicate"""
    delay_us: int
    delivery_tick: int
    flipped_bits: tuple[int, ...] = ()
    """bit positions to flip (taken modulo the message length in bits); empty when intact"""
    reordered: bool = False


class Fate(msgspec.Struct, frozen=True):
    """What the radio does with one message on one link."""

    sender: str
    receiver: str
    sequence: int
    send_tick: int
    send_time_ms: int
    drop: DropReason | None
    burst_bad: bool
    """the Gilbert-Elliott chain was in its bad state for this message"""
    deliveries: tuple[Delivery, ...]
    gap: bool = False
    """computed while stepping over a sequence number that never physically arrived"""

    @property
    def delivered(self) -> bool:
        return self.drop is None


def flip_bits(data: bytes, positions: tuple[int, ...]) -> bytes:
    """`data` with the given bits flipped (positions modulo its length in bits, MSB first per byte)."""
    if not positions or not data:
        return bytes(data)
    out = bytearray(data)
    nbits = len(out) * 8
    for p in positions:
        p %= nbits
        out[p >> 3] ^= 0x80 >> (p & 7)
    return bytes(out)


_U53 = 1.0 / (1 << 53)


_EIGHT_WORDS = struct.Struct("<8Q")


def _uniforms(digest: bytes) -> list[float]:
    return [(w >> 11) * _U53 for w in _EIGHT_WORDS.unpack(digest)]


def _normal(u1: float, u2: float) -> float:
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@dataclass
class LinkStats:
    """What the radio did on one link."""

    sent: int = 0
    delivered: int = 0
    """messages reaching the receiver at least once"""
    dropped: Counter = field(default_factory=Counter)
    duplicated: int = 0
    """extra copies delivered"""
    corrupted: int = 0
    """delivered copies with flipped bits"""
    reordered: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {
            "sent": self.sent,
            "delivered": self.delivered,
            "dropped": {k.value if isinstance(k, enum.Enum) else k: v for k, v in sorted(self.dropped.items())},
            "duplicated": self.duplicated,
            "corrupted": self.corrupted,
            "reordered": self.reordered,
            "delivery_ratio": self.delivered / self.sent if self.sent else None,
        }


@dataclass
class _Chain:
    last_sequence: int = 0
    last_time_ms: int = -1
    bad: bool = False


class Radio:
    """Computes fates from a `RadioConfig`, keeps each link's chain and statistics.

    Build one per process side that needs it (a sender and a receiver each have their own);
    `fates` must be called in increasing sequence order per link.
    """

    def __init__(self, config: RadioConfig):
        self.config = config
        self._key = (config.seed % (1 << 64)).to_bytes(8, "little")
        self._chains: dict[tuple[str, str], _Chain] = {}
        self.stats: dict[tuple[str, str], LinkStats] = {}
        self._tick_us = config.tick_ms * 1000
        self._links: dict[tuple[str, str], bytes] = {}
        self._hashers: dict[tuple[bytes, bytes], Any] = {}

    def delivery_tick(self, send_tick: int, delay_us: int) -> int:
        return send_tick + max(1, -(-delay_us // self._tick_us))

    def _draws(self, link: bytes, sequence: int, purpose: bytes) -> list[float]:
        # keyed BLAKE2b of link + purpose + sequence: the keyed state after link + purpose is kept
        # per link and purpose and copied (the same digest as hashing the whole input at once)
        start = self._hashers.get((link, purpose))
        if start is None:
            start = self._hashers[(link, purpose)] = hashlib.blake2b(link + purpose, digest_size=64, key=self._key)
        h = start.copy()
        h.update(sequence.to_bytes(8, "little"))
        return _uniforms(h.digest())

    def _fate(
        self, sender: str, receiver: str, link: bytes, chain: _Chain, sequence: int, send_tick: int, send_time_ms: int, gap: bool
    ) -> Fate:
        cfg = self.config
        imp = cfg.impairment(sender, receiver, send_time_ms)
        ge = imp.burst
        if ge is None and imp.loss <= 0.0 and imp.duplicate <= 0.0 and imp.corrupt <= 0.0 and imp.reorder <= 0.0 and imp.jitter_ms <= 0.0:
            # an unimpaired link: no draw could change the fate (each is compared with a zero
            # probability), so none is made; the fate is the one the draws would give
            chain.bad = False
            drop: DropReason | None = None
            if cfg.partitions and cfg.partitioned(sender, receiver, send_time_ms):
                drop = DropReason.PARTITION
            elif gap:
                drop = DropReason.NOT_RECEIVED
            deliveries: tuple[Delivery, ...] = ()
            if drop is None:
                delay_us = max(0, round(imp.delay_ms * 1000.0))
                deliveries = (Delivery(0, delay_us, self.delivery_tick(send_tick, delay_us), (), False),)
            return Fate(sender, receiver, sequence, send_tick, send_time_ms, drop, False, deliveries, gap)
        u = self._draws(link, sequence, b"m")
        if ge is None:
            chain.bad = False
        elif chain.bad:
            chain.bad = not (u[0] < ge.p_bad_to_good)
        else:
            chain.bad = u[0] < ge.p_good_to_bad
        drop = None
        if cfg.partitions and cfg.partitioned(sender, receiver, send_time_ms):
            drop = DropReason.PARTITION
        elif ge is not None and u[1] < (ge.loss_bad if chain.bad else ge.loss_good):
            drop = DropReason.BURST
        elif u[2] < imp.loss:
            drop = DropReason.LOSS
        elif gap:
            drop = DropReason.NOT_RECEIVED
        deliveries = ()
        if drop is None:
            extra = self._draws(link, sequence, b"x") if (u[3] < imp.duplicate or u[5] < imp.corrupt) else None
            reordered = u[4] < imp.reorder
            first = self._copy(imp, send_tick, 0, u[6], u[7], u[5], reordered, extra, 0)
            deliveries = (first,)
            if u[3] < imp.duplicate:
                assert extra is not None
                deliveries += (self._copy(imp, send_tick, 1, extra[0], extra[1], extra[2], False, extra, 1),)
        return Fate(sender, receiver, sequence, send_tick, send_time_ms, drop, chain.bad, deliveries, gap)

    def _copy(
        self, imp: LinkImpairment, send_tick: int, copy: int, ua: float, ub: float, uc: float, reordered: bool, extra: list[float] | None, slot: int
    ) -> Delivery:
        delay_ms = imp.delay_ms + (imp.jitter_ms * _normal(ua, ub) if imp.jitter_ms > 0 else 0.0)
        if reordered:
            delay_ms += imp.reorder_ms
        delay_us = max(0, round(delay_ms * 1000.0))
        flips: tuple[int, ...] = ()
        if uc < imp.corrupt and extra is not None:
            # Bit positions: 10-bit slices of the extra draws (slot 0 uses draws 3..5, slot 1 draws 6..7).
            words = [int(x * (1 << 53)) for x in (extra[3:6] if slot == 0 else extra[6:8])]
            pool = []
            for w in words:
                for _ in range(5):
                    pool.append(w % MAX_FLIPPED_BIT)
                    w //= MAX_FLIPPED_BIT
            flips = tuple(pool[: imp.corrupt_bits])
            if len(flips) < imp.corrupt_bits:
                flips += tuple((flips[-1] + 8 * k + 3) % MAX_FLIPPED_BIT for k in range(1, imp.corrupt_bits - len(flips) + 1))
        return Delivery(copy, delay_us, self.delivery_tick(send_tick, delay_us), flips, reordered)

    def fates(self, sender: str, receiver: str, sequence: int, send_tick: int, send_time_ms: int, *, first_contact_silent: bool = False) -> list[Fate]:
        """Fates of every sequence number on the link from the last one evaluated up to `sequence`.

        Usually one fate. When sequence numbers were skipped (messages that never physically
        arrived) the chain steps through them and their fates come first, marked `gap` (with the
        time and tick of `sequence`, and `NOT_RECEIVED` where the radio itself would have
        delivered). With `first_contact_silent`, the gap before the first message ever seen on
        the link is stepped without being returned or counted (a receiver that started late). A
        sequence number at or below the last one evaluated gives `[]`, unless its send time is
        later (the sender restarted): then the chain starts over.
        """
        key = (sender, receiver)
        chain = self._chains.get(key)
        first = chain is None
        if chain is None:
            chain = self._chains[key] = _Chain()
        if sequence <= chain.last_sequence:
            if send_time_ms <= chain.last_time_ms:
                return []
            chain.last_sequence, chain.bad = 0, False
        link = self._links.get(key)
        if link is None:
            link = self._links[key] = f"{sender}>{receiver}".encode()
        out: list[Fate] = []
        gap = sequence - chain.last_sequence - 1
        if gap > MAX_STEPPED_GAP:
            chain.last_sequence, chain.bad = sequence - 1, False
        else:
            silent = first and first_contact_silent
            for s in range(chain.last_sequence + 1, sequence):
                f = self._fate(sender, receiver, link, chain, s, send_tick, send_time_ms, True)
                if not silent:
                    out.append(f)
        out.append(self._fate(sender, receiver, link, chain, sequence, send_tick, send_time_ms, False))
        chain.last_sequence, chain.last_time_ms = sequence, send_time_ms
        stats = self.stats.get(key)
        if stats is None:
            stats = self.stats[key] = LinkStats()
        for f in out:
            stats.sent += 1
            if f.drop is not None:
                stats.dropped[f.drop] += 1
                continue
            stats.delivered += 1
            stats.duplicated += len(f.deliveries) - 1
            for d in f.deliveries:
                if d.flipped_bits:
                    stats.corrupted += 1
                if d.reordered:
                    stats.reordered += 1
        return out

    def stats_dict(self) -> dict[str, dict[str, Any]]:
        """Per-link statistics keyed "sender>receiver", plus "total"."""
        out = {f"{s}>{r}": st.as_dict() for (s, r), st in sorted(self.stats.items())}
        total = LinkStats()
        for st in self.stats.values():
            total.sent += st.sent
            total.delivered += st.delivered
            total.dropped.update(st.dropped)
            total.duplicated += st.duplicated
            total.corrupted += st.corrupted
            total.reordered += st.reordered
        out["total"] = total.as_dict()
        return out
