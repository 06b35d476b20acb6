"""MCAP recording of typed records: one channel per topic, a JSON Schema per record type.

Log time is simulated time (ns). Chunks are small, and the chunk in progress is written out at
least every `flush_seconds` of wall time (on the next write), so a killed process leaves a
readable prefix of its log; `close()` writes the summary and is called on normal exit, on Ctrl-C
and on SIGTERM (see `install_shutdown`).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any

from mcap.writer import CompressionType, Writer

from spl.records import encode, json_schema

CHUNK_SIZE = 64 * 1024
"""bytes: small chunks, so a killed writer loses at most about this much."""
FLUSH_SECONDS = 2.0
"""Wall s after which the next write also writes out the chunk in progress (a quiet writer, such
as the game controller's, would otherwise keep everything in memory until it closes)."""


class Recorder:
    """Writes records to one MCAP file."""

    def __init__(self, path: str, metadata: dict[str, str] | None = None, profile: str = "spl",
                 flush_seconds: float = FLUSH_SECONDS) -> None:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self.path = path
        self._fh = open(path, "wb")
        self._writer = Writer(self._fh, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._writer.start(profile=profile, library="spl-stack")
        self._schemas: dict[type, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._lock = threading.Lock()
        self.closed = False
        self.messages = 0
        self.flush_seconds = flush_seconds
        if metadata:
            self._writer.add_metadata("match", {k: str(v) for k, v in metadata.items()})
        self._writer.flush()
        self._last_flush = time.monotonic()

    def channel(self, topic: str, record_type: type) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(record_type)
            if sid is None:
                sid = self._writer.register_schema(record_type.__name__, "jsonschema", json_schema(record_type).encode())
                self._schemas[record_type] = sid
            cid = self._writer.register_channel(topic, "json", sid)
            self._channels[topic] = cid
            self._seq[topic] = 0
        return cid

    def write(self, topic: str, obj: Any, sim_time: float) -> None:
        """Write a record on `topic` at simulated time `sim_time` (s)."""
        self.write_raw(topic, type(obj), encode(obj), sim_time)

    def write_raw(self, topic: str, record_type: type, data: bytes, sim_time: float) -> None:
        with self._lock:
            if self.closed:
                return
            cid = self.channel(topic, record_type)
            t = int(round(sim_time * 1e9))
            self._seq[topic] += 1
            self._writer.add_message(cid, log_time=t, data=data, publish_time=t, sequence=self._seq[topic])
            self.messages += 1
            now = time.monotonic()
            if now - self._last_flush >= self.flush_seconds:
                self._writer.flush()
                self._last_flush = now

    def add_metadata(self, name: str, data: dict[str, Any]) -> None:
        with self._lock:
            if not self.closed:
                self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})

    def close(self) -> None:
        with self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                self._writer.finish()
            finally:
                self._fh.close()


class Shutdown(Exception):
    """Raised in the main thread when SIGTERM arrives, so `finally` blocks finish the logs."""


def install_shutdown() -> None:
    """Turn SIGTERM into a `Shutdown` exception (and keep Ctrl-C as KeyboardInterrupt)."""

    def handler(signum, frame):  # noqa: ARG001
        raise Shutdown(f"signal {signum}")

    signal.signal(signal.SIGTERM, handler)
