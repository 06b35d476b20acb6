"""What a process refuses at its boundary: counted per key and reason, the first few logged verbatim.

Every receive path of every process hands a message it cannot use (it does not decode, a float
is not finite, a value is out of range, a tick or sequence number is implausible) to its
`Rejections`, and carries on. Each (key, reason) pair is counted; the first `verbatim` of each
pair are written with their bytes to the process's MCAP log (`/rejected`, a `RejectedMessage`)
and as one line to its stderr (the process's `.log` in a match folder). `summary()` goes into
the process's summary JSON.
"""

from __future__ import annotations

import sys
import threading
from collections import Counter
from typing import Any, Callable, Protocol, TextIO

from spl.records import RecordError, blob, integer, record, text

VERBATIM_PER_REASON = 3
"""Refused messages logged in full per key and reason (the rest are only counted)."""
VERBATIM_BYTES = 512
"""Bytes of a refused message kept in the log."""
MAX_KEYS = 64
"""Distinct keys counted one by one; refusals on further keys count under `OTHER_KEYS`."""
OTHER_KEYS = "(other keys)"


@record
class RejectedMessage:
    """A message a process refused (one of the first few per key and reason)."""

    key: str = text("", "key expression the message arrived on")
    reason: str = text("", "malformed, non_finite, out_of_range, out_of_order, jump, ...")
    detail: str = text("", "what exactly was wrong (record, field path, values)")
    size: int = integer(0, "bytes", "size of the message")
    data: bytes = blob("the message's first bytes, as they arrived")
    count: int = integer(0, "", "refusals so far with this key and reason")


class _Sink(Protocol):
    def write(self, topic: str, obj: Any, sim_time: float) -> None: ...


class Rejections:
    """Counts of refused messages per key and reason, for one process (thread-safe)."""

    def __init__(self, process: str, sink: _Sink | None = None, clock: Callable[[], float] | None = None,
                 stream: TextIO | None = None, verbatim: int = VERBATIM_PER_REASON) -> None:
        self.process = process
        self.sink = sink
        self.clock = clock or (lambda: 0.0)
        self.stream = stream if stream is not None else sys.stderr
        self.verbatim = verbatim
        self._counts: dict[str, Counter[str]] = {}
        self._lock = threading.Lock()

    def refuse(self, key: str, reason: str | RecordError, data: bytes | bytearray | memoryview = b"", detail: str = "") -> None:
        """Count one refused message; log it verbatim if it is among the first of its kind."""
        if isinstance(reason, RecordError):
            detail = detail or str(reason)
            reason = reason.reason
        data = bytes(data)
        with self._lock:
            if key not in self._counts and len(self._counts) >= MAX_KEYS:
                key = OTHER_KEYS
            counter = self._counts.setdefault(key, Counter())
            counter[reason] += 1
            n = counter[reason]
        if n > self.verbatim:
            return
        try:
            print(f"{self.process}: refused a message on {key} ({reason}: {detail}; {len(data)} bytes: {data[:64].hex()}"
                  f"{'...' if len(data) > 64 else ''})", file=self.stream, flush=True)
        except (OSError, ValueError):
            pass
        if self.sink is not None:
            try:
                self.sink.write("/rejected", RejectedMessage(key=key, reason=reason, detail=detail[:1000], size=len(data),
                                                              data=data[:VERBATIM_BYTES], count=n), self.clock())
            except Exception:  # noqa: BLE001 - logging a refusal must never stop the process
                pass

    def count(self, key: str | None = None, reason: str | None = None) -> int:
        with self._lock:
            counters = [self._counts.get(key, Counter())] if key is not None else list(self._counts.values())
            return sum(c[reason] if reason is not None else sum(c.values()) for c in counters)

    def summary(self) -> dict[str, Any]:
        """{"total": n, "by_key": {key: {reason: n}}} for the process's summary JSON."""
        with self._lock:
            by_key = {k: dict(sorted(c.items())) for k, c in sorted(self._counts.items())}
        return {"total": sum(sum(c.values()) for c in by_key.values()), "by_key": by_key}
