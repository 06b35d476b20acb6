"""Team-communication event records: what the radio and the decoder did with each message.

These are what an agent writes to its MCAP log (schema from `spl.records.json_schema`), so that
a user can reconcile every message a sender published with what each receiver made of it.

Sender side ("tx"), at the send tick:
* `sent` once per published message (receiver empty);
* per teammate link, the fate the radio decided: `dropped` (reason partition, burst or loss),
  or `delivered` with the tick at which the receiver will consume it, plus `duplicated` for an
  extra copy and `corrupted` for a copy with flipped bits.

Receiver side ("rx"), at the tick the copy is consumed:
* `dropped` (the radio's reason, or not_received for a message that never physically arrived);
* `duplicated` / `corrupted` before the copy concerned is handed to the decoder;
* `delivered` when the decoder accepted the copy, `rejected` (with the decoder's reason) otherwise.
"""

from __future__ import annotations

from spl.records import integer, record, text

SENT = "sent"
DELIVERED = "delivered"
DROPPED = "dropped"
REJECTED = "rejected"
DUPLICATED = "duplicated"
CORRUPTED = "corrupted"
KINDS = (SENT, DELIVERED, DROPPED, REJECTED, DUPLICATED, CORRUPTED)

TX = "tx"
RX = "rx"


@record
class TeamCommEvent:
    """One thing that happened to one team message on one link."""

    kind: str = text(SENT, "sent, delivered, dropped, rejected, duplicated or corrupted")
    side: str = text(TX, "tx: logged by the sender, rx: logged by the receiver")
    reason: str = text("", "why it was dropped or rejected (or what was done to it); empty otherwise")
    sender: str = text("", "sending robot, e.g. blue/1")
    receiver: str = text("", "receiving robot, e.g. blue/2 (empty for the sender's sent record)")
    sequence: int = integer(0, "", "sender's sequence number (0 when unreadable)")
    copy: int = integer(0, "", "0 for the original, 1 for a duplicate copy")
    tick: int = integer(0, "tick", "tick at which this record was made")
    send_tick: int = integer(0, "tick", "tick at which the message was sent")
    delivery_tick: int = integer(-1, "tick", "tick at which the copy is (or was) consumed, -1 if none")
    size: int = integer(0, "bytes", "message size on the wire")


def counts(events: list[TeamCommEvent], side: str | None = None) -> dict[str, int]:
    """How many events of each kind (optionally on one side): the per-agent summary."""
    out = {k: 0 for k in KINDS}
    for e in events:
        if side is None or e.side == side:
            out[e.kind] = out.get(e.kind, 0) + 1
    return out
