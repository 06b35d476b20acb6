"""`TeamEndpoint`: one robot's team communication through the seeded radio, without a transport.

The send policy, the encoder, the radio's fates on every teammate link, the schedule of deliveries
and the decoder live here; how the bytes travel is left to a subclass: `teamcomm.channel.TeamChannel`
publishes them over Zenoh, `teamcomm.local.LocalTeamEndpoint` hands them to teammates in the same
process (headless games). Both see the same messages at the same ticks.

Sending: `send(out, tick, sim_time)` asks the send policy, encodes, publishes every message it
decides to send (also those the radio will drop, so receivers see every sequence number), and
returns the events of the radio's fate on each teammate link as the sender computes it.

Receiving: the transport only appends (key, bytes) with `arrive`. `receive(tick, sim_time)`
drains what arrived, computes each message's fate on the link (the same fate the sender computed),
and hands every copy to the decoder at its delivery tick, after flipping the bits the radio
corrupts. Messages due at the same tick are consumed in (sender, sequence, copy) order, so in
lockstep each one is consumed at the same tick, in the same order, every run.

Lockstep: before consuming tick T, call `wait_for({player: seq, ...}, timeout)` with the
teammates' latest sent sequence numbers (after tick T-1); it returns once all of those messages
have physically arrived, so `receive(T, ...)` sees everything due by T.

Plausibility: a physically arrived message is refused before the radio sees it when its key,
team, header or body is malformed, when its send time is not that of its send tick, when it was
sent more than `TEAM_MESSAGE_FUTURE_TICKS` ahead of the receiver's tick, or when its sequence
number runs ahead of the one message per tick its sender could have sent since its last one (a
forged sequence number of 2**32 - 1 then changes nothing). Refusals are counted per reason and,
with a `Rejections`, per key with the first few logged verbatim.
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from spl.intake import Rejections
from spl.messages import TeamMessageIn, TeamMessageOut, TeamMessagesIn
from spl.plausibility import TEAM_MESSAGE_FUTURE_TICKS
from teamcomm.budget import FixedRatePolicy, SendPolicy
from teamcomm.events import CORRUPTED, DELIVERED, DROPPED, DUPLICATED, REJECTED, RX, SENT, TX, TeamCommEvent
from teamcomm.message import (
    MAX_PLAYER,
    EncodeError,
    Inspection,
    Peek,
    RejectReason,
    TeamMessageDecoder,
    encode,
    inspect,
    received_copy,
    send_time_ms,
)
from teamcomm.radio import Fate, Radio, RadioConfig, flip_bits, robot_id

DEFAULT_TEAMMATE_TIMEOUT_S = 5.0
_INSPECTIONS_KEPT = 64
"""bytes inspected and kept for the other receivers of a shared memo (then it starts over)"""
_PARSED_KEYS_KEPT = 64


def team_key(prefix: str, match: str, team: str, player: int | str) -> str:
    """The key a robot publishes its team messages on."""
    return f"{prefix}/{match}/team/{team}/{player}"


@dataclass(slots=True)
class _Due:
    """A copy (or a drop) waiting for its tick."""

    player: int
    sequence: int
    copy: int
    send_tick: int
    data: bytes
    fate: Fate
    flipped_bits: tuple[int, ...]
    message: TeamMessageIn | None = None
    """the body as decoded on arrival (intact copies are handed over as a `received_copy` of it)"""
    team: str = ""


class TeamEndpoint:
    """One robot's team messages: radio, send policy, encoder, decoder; the transport is `_publish`.

    `radio` is a `RadioConfig` (the channel builds its own `Radio`) or a `Radio` used by this
    channel alone. `teammates` are the player numbers whose links the sender logs (default
    1..players_per_team without this robot). A teammate with no accepted message for
    `teammate_timeout_s` of simulated time leaves `TeamMessagesIn.latest`.
    """

    def __init__(
        self,
        match: str,
        team: str,
        player: int,
        radio: Radio | RadioConfig | None = None,
        policy: SendPolicy | None = None,
        *,
        teammates: Iterable[int] | None = None,
        players_per_team: int = 4,
        teammate_timeout_s: float = DEFAULT_TEAMMATE_TIMEOUT_S,
        prefix: str = "spl",
        rejections: Rejections | None = None,
        sender_fates: bool = True,
    ):
        if not 1 <= player <= MAX_PLAYER:
            raise ValueError(f"player must be 1..{MAX_PLAYER}, got {player}")
        self.match, self.team, self.player, self.prefix = match, team, player, prefix
        self.robot = robot_id(team, player)
        self.radio = radio if isinstance(radio, Radio) else Radio(radio or RadioConfig())
        self.policy = policy or FixedRatePolicy()
        mates = range(1, players_per_team + 1) if teammates is None else teammates
        self.teammates = tuple(sorted({int(p) for p in mates} - {player}))
        self.teammate_timeout_s = teammate_timeout_s
        self.sender_fates = sender_fates
        """Whether `send` computes the radio's fate on every teammate link (the sender's log
        records and its radio statistics); receivers compute their own fates either way."""
        self.decoder = TeamMessageDecoder(team)
        self.key = team_key(prefix, match, team, player)
        self.subscription_key = team_key(prefix, match, team, "*")
        self._key_head = f"{prefix}/{match}/team/"

        self._seq = 0
        self._inbox: deque[tuple[str, bytes]] = deque()
        self._arrival = threading.Event()
        self._arrived: dict[int, tuple[int, int, int]] = {}  # player -> (highest sequence, its send time ms, its tick)
        self._now_tick: int | None = None
        """The receiver's current tick (from `receive` and `wait_for`), for the future-tick check."""
        self.rejections = rejections
        self._due: list[tuple[int, int, int, int, int, _Due]] = []
        self._order = itertools.count()
        self._immediate: list[TeamCommEvent] = []
        self._latest: dict[int, TeamMessageIn] = {}
        self._latest_sorted: list[TeamMessageIn] = []
        """`_latest` by player, as of the last change"""
        self._oldest_latest = 0.0
        """the earliest received_time in `_latest` (no teammate times out before it is too old)"""
        self.counters = {"sent": 0, "delivered": 0, "dropped": 0, "rejected": 0, "duplicated": 0, "corrupted": 0}
        self.last_wait_missing: dict[int, int] = {}
        self.inspections: dict[bytes, Inspection] | None = None
        """Inspections of arrived bytes shared by the receivers of one process (a transport that
        hands the same bytes to several endpoints sets it; `inspect` is a pure function)"""
        self._parsed_keys: dict[str, tuple[str, int] | None] = {}

    # -- transport ---------------------------------------------------------------------------------
    def _publish(self, data: bytes) -> None:
        """Send encoded bytes to the teammates (provided by the transport)."""
        raise NotImplementedError

    def arrive(self, key: str, data: bytes) -> None:
        """Bytes published on `key` reached this robot (the transport calls this; thread-safe)."""
        self._inbox.append((key, data))
        # already set: no waiter to wake. A `wait_for` clearing it after this check drains the inbox
        # after the clear, so it still finds this message
        if not self._arrival.is_set():
            self._arrival.set()

    def due_by(self, tick: int) -> bool:
        """Whether `receive(tick, ...)` has a message (or a drop) to hand over."""
        if self._inbox:
            self._drain()
        return bool(self._due) and self._due[0][0] <= tick

    # -- sending -----------------------------------------------------------------------------------
    @property
    def last_sent_seq(self) -> int:
        """Sequence number of the last message published (0 before the first)."""
        return self._seq

    def send(self, out: TeamMessageOut, tick: int, sim_time: float) -> list[TeamCommEvent]:
        """Publish `out` if the send policy says so; the events of the sender's side of the radio."""
        decision = self.policy.decide(out, tick, sim_time)
        if not decision.send:
            return []
        seq = self._seq + 1
        try:
            data = encode(out, self.team, self.player, seq, tick, sim_time)
        except EncodeError as exc:
            return [
                TeamCommEvent(kind=REJECTED, side=TX, reason=f"unencodable: {exc}", sender=self.robot, sequence=seq, tick=tick, send_tick=tick)
            ]
        self._publish(data)
        self._seq = seq
        self.policy.sent(out, tick, sim_time)
        self.counters["sent"] += 1
        t_ms = send_time_ms(sim_time)
        n = len(data)
        events = [TeamCommEvent(kind=SENT, side=TX, reason=decision.reason, sender=self.robot, sequence=seq, tick=tick, send_tick=tick, size=n)]
        if not self.sender_fates:
            return events
        for mate in self.teammates:
            for fate in self.radio.fates(self.robot, robot_id(self.team, mate), seq, tick, t_ms):
                events.extend(_fate_events(fate, TX, tick, n))
        return events

    # -- receiving ---------------------------------------------------------------------------------
    def _parse_key(self, key: str) -> tuple[str, int] | None:
        try:
            return self._parsed_keys[key]
        except KeyError:
            pass
        parsed = None
        if key.startswith(self._key_head):
            parts = key[len(self._key_head) :].split("/")
            if len(parts) == 2 and parts[1].isdigit():
                parsed = parts[0], int(parts[1])
        if len(self._parsed_keys) < _PARSED_KEYS_KEPT:
            self._parsed_keys[key] = parsed
        return parsed

    def _inspect(self, data: bytes) -> Inspection:
        memo = self.inspections
        if memo is None or type(data) is not bytes:
            return inspect(data)
        got = memo.get(data)
        if got is None:
            if len(memo) >= _INSPECTIONS_KEPT:
                memo.clear()
            got = memo[data] = inspect(data)
        return got

    def _reject_now(self, reason: RejectReason, sender: str, sequence: int = 0, size: int = 0, key: str = "", data: bytes = b"",
                    detail: str = "") -> None:
        self.decoder.reject(reason)
        self.counters["rejected"] += 1
        if self.rejections is not None:
            self.rejections.refuse(key or self.subscription_key, reason.value, data, detail or reason.value)
        self._immediate.append(
            TeamCommEvent(kind=REJECTED, side=RX, reason=reason.value, sender=sender, receiver=self.robot, sequence=sequence, size=size)
        )

    def _drain(self) -> None:
        """Move physically arrived messages into the schedule (fates computed now, consumed later)."""
        inbox = self._inbox
        while inbox:
            key, data = inbox.popleft()
            parsed = self._parse_key(key)
            if parsed is None:
                self._reject_now(RejectReason.BAD_KEY, key, size=len(data), key=key, data=data)
                continue
            key_team, key_player = parsed
            if key_team == self.team and key_player == self.player:
                continue  # our own message, echoed by the session
            sender = robot_id(key_team, key_player)
            if key_team != self.team:
                self._reject_now(RejectReason.WRONG_TEAM, sender, size=len(data), key=key, data=data)
                continue
            seen = self._inspect(data)
            pk = seen.peek
            if not isinstance(pk, Peek):
                self._reject_now(pk, sender, size=len(data), key=key, data=data)
                continue
            prev = self._arrived.get(key_player)
            implausible = self._implausible(pk, prev)
            if implausible is not None:
                reason, detail = implausible
                self._reject_now(reason, sender, pk.sequence, len(data), key=key, data=data, detail=detail)
                continue
            if seen.body_reject is not None:  # the body too, before the radio counts the message as sent
                self._reject_now(seen.body_reject, sender, pk.sequence, len(data), key=key, data=data)
                continue
            if prev is None or pk.sequence > prev[0] or pk.send_time_ms > prev[1]:
                self._arrived[key_player] = (pk.sequence, pk.send_time_ms, pk.tick)
            fates = self.radio.fates(sender, self.robot, pk.sequence, pk.tick, pk.send_time_ms, first_contact_silent=True)
            if not fates:
                self._reject_now(RejectReason.DUPLICATE_SEQUENCE, sender, pk.sequence, len(data))
                continue
            for fate in fates:
                if fate.drop is not None:
                    self._push(fate.send_tick + 1, _Due(key_player, fate.sequence, 0, fate.send_tick, b"", fate, ()))
                    continue
                for d in fate.deliveries:
                    self._push(d.delivery_tick, _Due(key_player, fate.sequence, d.copy, fate.send_tick, data, fate, d.flipped_bits,
                                                     seen.message, seen.team))

    def _implausible(self, pk: Peek, prev: tuple[int, int, int] | None) -> tuple[RejectReason, str] | None:
        """Why a physically arrived message cannot be its sender's, or None (see the module doc)."""
        if abs(pk.send_time_ms - pk.tick * 10) > 10:
            return RejectReason.IMPLAUSIBLE_TIME, f"send time {pk.send_time_ms} ms at tick {pk.tick}"
        if self._now_tick is not None and pk.tick > self._now_tick + TEAM_MESSAGE_FUTURE_TICKS:
            return RejectReason.FUTURE_TICK, f"sent at tick {pk.tick}, received at tick {self._now_tick}"
        if prev is None:
            if pk.sequence > pk.tick + 1:
                return RejectReason.SEQUENCE_JUMP, f"sequence {pk.sequence} by tick {pk.tick}"
        elif pk.sequence > prev[0] and pk.sequence - prev[0] > max(1, pk.tick - prev[2]):
            return RejectReason.SEQUENCE_JUMP, f"sequence {pk.sequence} at tick {pk.tick} after {prev[0]} at tick {prev[2]}"
        return None

    def _push(self, tick: int, due: _Due) -> None:
        heapq.heappush(self._due, (tick, due.player, due.sequence, due.copy, next(self._order), due))

    def receive(self, tick: int, sim_time: float) -> tuple[TeamMessagesIn, list[TeamCommEvent]]:
        """Messages consumed at this tick and the latest one per teammate; the receiver's events."""
        self._now_tick = tick
        self._drain()
        events = self._immediate
        for e in events:
            e.tick = tick
        self._immediate = []
        messages: list[TeamMessageIn] = []
        robot = self.robot
        due = self._due
        while due and due[0][0] <= tick:
            due_tick, _, _, _, _, item = heapq.heappop(due)
            fate = item.fate
            sender = fate.sender
            # positional: kind, side, reason, sender, receiver, sequence, copy, tick, send_tick, delivery_tick, size
            seq, copy, send_tick = item.sequence, item.copy, item.send_tick
            if fate.drop is not None:
                self.counters["dropped"] += 1
                events.append(TeamCommEvent(DROPPED, RX, fate.drop.value, sender, robot, seq, copy, tick, send_tick, -1, 0))
                continue
            size = len(item.data)
            if copy:
                self.counters["duplicated"] += 1
                events.append(TeamCommEvent(DUPLICATED, RX, "", sender, robot, seq, copy, tick, send_tick, due_tick, size))
            if item.flipped_bits:
                self.counters["corrupted"] += 1
                data = flip_bits(item.data, item.flipped_bits)
                events.append(TeamCommEvent(CORRUPTED, RX, _bits_reason(item.flipped_bits, size), sender, robot, seq, copy, tick, send_tick,
                                            due_tick, size))
                msg, reason = self.decoder.decode(data, self.team, item.player, sim_time)
            elif item.message is not None:
                # intact: the body decoded on arrival, so only the per-sender checks are left
                msg, reason = self.decoder.accept(received_copy(item.message, sim_time), item.team, self.team, item.player)
            else:
                msg, reason = self.decoder.decode(item.data, self.team, item.player, sim_time)
            if msg is None:
                self.counters["rejected"] += 1
                events.append(TeamCommEvent(REJECTED, RX, reason.value if reason else "", sender, robot, seq, copy, tick, send_tick, due_tick, size))
                continue
            self.counters["delivered"] += 1
            messages.append(msg)
            self._latest[item.player] = msg
            events.append(TeamCommEvent(DELIVERED, RX, "", sender, robot, seq, copy, tick, send_tick, due_tick, size))
        if messages or (self._latest and sim_time - self._oldest_latest > self.teammate_timeout_s):
            for p in [p for p, m in self._latest.items() if sim_time - m.received_time > self.teammate_timeout_s]:
                del self._latest[p]
            self._latest_sorted = [self._latest[p] for p in sorted(self._latest)]
            self._oldest_latest = min((m.received_time for m in self._latest_sorted), default=0.0)
        # nothing consumed and nobody timed out: the same teammates as last time (a new list)
        return TeamMessagesIn(messages=messages, latest=list(self._latest_sorted)), events

    # -- lockstep ----------------------------------------------------------------------------------
    def arrived_seq(self, player: int) -> int:
        """Highest sequence number physically arrived from this teammate (0 if none)."""
        self._drain()
        got = self._arrived.get(player)
        return got[0] if got else 0

    def wait_for(self, seqs_by_player: Mapping[int, int], timeout: float, tick: int | None = None) -> bool:
        """Wait (wall clock, at most `timeout` s) until every teammate message with a sequence
        number up to the given one per player has physically arrived. False on timeout, with
        `last_wait_missing` naming the players still short (player -> sequence awaited). `tick`
        is the receiver's tick (for the plausibility of what arrives meanwhile)."""
        if tick is not None:
            self._now_tick = tick
        deadline = time.monotonic() + timeout
        while True:
            self._arrival.clear()
            self._drain()
            missing = {
                p: s
                for p, s in seqs_by_player.items()
                if p != self.player and s > 0 and self._arrived.get(p, (0, 0))[0] < s
            }
            if not missing:
                self.last_wait_missing = {}
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                self.last_wait_missing = missing
                return False
            self._arrival.wait(left)

    def pending(self) -> int:
        """Copies and drops scheduled for later ticks."""
        self._drain()
        return len(self._due)

    # -- reporting ---------------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """Counts for the match summary: teamcomm {sent, delivered, dropped, rejected}, plus detail."""
        return {
            **{k: self.counters[k] for k in ("sent", "delivered", "dropped", "rejected")},
            "duplicated": self.counters["duplicated"],
            "corrupted": self.counters["corrupted"],
            "decoder": self.decoder.counts(),
            "radio": self.radio.stats_dict(),
            "policy": self.policy.summary(),
        }


def _bits_reason(bits: tuple[int, ...], size: int) -> str:
    n = size * 8 or 1
    return "bits " + ",".join(str(b % n) for b in bits)


def _fate_events(fate: Fate, side: str, tick: int, size: int) -> list[TeamCommEvent]:
    """The sender's view of one fate."""
    # positional: kind, side, reason, sender, receiver, sequence, copy, tick, send_tick, delivery_tick, size
    sender, receiver, seq, send_tick = fate.sender, fate.receiver, fate.sequence, fate.send_tick
    if fate.drop is not None:
        return [TeamCommEvent(DROPPED, side, fate.drop.value, sender, receiver, seq, 0, tick, send_tick, -1, size)]
    out = []
    for d in fate.deliveries:
        if d.copy:
            out.append(TeamCommEvent(DUPLICATED, side, "", sender, receiver, seq, d.copy, tick, send_tick, d.delivery_tick, size))
        if d.flipped_bits:
            out.append(TeamCommEvent(CORRUPTED, side, _bits_reason(d.flipped_bits, size), sender, receiver, seq, d.copy, tick, send_tick,
                                     d.delivery_tick, size))
        out.append(TeamCommEvent(DELIVERED, side, "reordered" if d.reordered else "", sender, receiver, seq, d.copy, tick, send_tick,
                                 d.delivery_tick, size))
    return out
