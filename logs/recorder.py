"""MCAP recording: typed records as protobuf channels, Foxglove messages, attachments.

One `Recorder` writes one file with the Foxglove SDK's MCAP writer (zstd chunks, chunk CRCs,
summary with chunk, attachment and metadata indexes). Every topic is prefixed with the
recorder's `prefix` (`/blue/1`, `/field`, `/gc`), so the files of one match open together in
Foxglove without their channels merging. Callers name topics relative to the prefix
(`write("RobotPose", pose, t)` writes `/blue/1/RobotPose`; a leading slash is ignored).

* `write(name, record, t)`: a typed record (`spl.records`) in protobuf (`logs.codec`), schema
  `spl.<RecordName>`; with `changes_only=True` a record equal to the last one on its topic is
  not written again (readers hold the last value).
* `write_message(name, message, t)`: a Foxglove message (`foxglove.messages.SceneUpdate`, `Log`,
  `CompressedImage`, ...) with the SDK's own schema, so Foxglove's 3D, Image and Log panels show it.
* `attach(name, media_type, data)`, `add_metadata(name, dict)`.

Log time is simulated time (ns). The chunk in progress is written out at least every
`flush_seconds` of wall time (on the next write), so a killed process leaves a readable prefix
of its log, however quiet the writer; `close()` finishes the file (summary and indexes) and is
called on normal exit, on Ctrl-C and on SIGTERM (see `install_shutdown`); `logs.reader` reads
a killed writer's chunks back with a warning.

A `tap` (a callable) sees every message of the topics it selects as it is written: the live
view forwards them over the bus.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

import foxglove
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from logs import codec

CHUNK_SIZE = 256 * 1024
"""bytes of messages per chunk (before compression): about a second of a robot's log, so a
killed writer loses about that much, while zstd still sees enough to compress well."""
FLUSH_SECONDS = 2.0
"""Wall s after which the next write also writes out the chunk in progress (a quiet writer, such
as the game controller's, would otherwise keep everything in memory until it closes)."""


@dataclass(frozen=True)
class TapMessage:
    """One message as written, for a tap: topic, schema name and encoding, log time, bytes."""

    topic: str
    schema: str
    encoding: str
    log_time: int
    data: bytes


Tap = Callable[[TapMessage], None]


def _ns(sim_time: float) -> int:
    return max(0, int(round(sim_time * 1e9)))


class Recorder:
    """Writes one MCAP file; topics are `prefix + "/" + name`."""

    def __init__(self, path: str, metadata: dict[str, Any] | None = None, prefix: str = "",
                 chunk_size: int = CHUNK_SIZE, tap: Tap | None = None, tap_topics: Callable[[str], bool] | None = None,
                 flush_seconds: float = FLUSH_SECONDS) -> None:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self.path = path
        self.prefix = "/" + prefix.strip("/") if prefix.strip("/") else ""
        self._context = foxglove.Context()
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, chunk_size=chunk_size, compression_threads=0, profile="")
        self._writer = foxglove.open_mcap(path, allow_overwrite=True, context=self._context, writer_options=options)
        self._channels: dict[str, foxglove.Channel] = {}
        self._schemas: dict[str, tuple[str, str]] = {}
        self._routes: dict[str, tuple[str, Callable[..., None]]] = {}
        """Record name as callers write it -> (topic, the native log function of its channel)."""
        self._last: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._tap = tap
        self._tap_topics = tap_topics
        self._tapped: dict[str, bool] = {}
        self.closed = False
        self.messages = 0
        self.attachments: list[str] = []
        self._writer.write_metadata("spl", {"prefix": self.prefix})
        self.flush_seconds = flush_seconds
        if metadata:
            self.add_metadata("match", metadata)
        self._writer.flush()
        self._last_flush = time.monotonic()

    def topic(self, name: str) -> str:
        """The full topic of a name relative to the prefix."""
        return f"{self.prefix}/{name.lstrip('/')}"

    def _channel(self, topic: str, schema: str, encoding: str, data: Callable[[], bytes]) -> foxglove.Channel:
        ch = self._channels.get(topic)
        if ch is None:
            ch = foxglove.Channel(topic, schema=foxglove.Schema(name=schema, encoding=encoding, data=data()),
                                  message_encoding="protobuf", context=self._context)
            self._channels[topic] = ch
            self._schemas[topic] = (schema, encoding)
        return ch

    def set_tap(self, tap: Tap | None, topics: Callable[[str], bool] | None = None) -> None:
        """From now on, hand every message of the topics `topics` selects (all without it) to `tap`."""
        with self._lock:
            self._tap, self._tap_topics, self._tapped = tap, topics, {}

    def _to_tap(self, topic: str, schema: str, encoding: str, t: int, data: bytes) -> None:
        wanted = self._tapped.get(topic)
        if wanted is None:
            wanted = self._tapped[topic] = self._tap_topics is None or self._tap_topics(topic)
        if wanted:
            self._tap(TapMessage(topic, schema, encoding, t, data))

    def _log(self, topic: str, channel: foxglove.Channel, data: bytes, sim_time: float) -> None:
        self._log_to(topic, channel.base.log, data, sim_time)

    def _log_to(self, topic: str, log: Callable[..., None], data: bytes, sim_time: float) -> None:
        """Log `data` with the channel's native `log` (bytes, log time, sink: what
        `foxglove.Channel.log` calls for a binary message)."""
        t = _ns(sim_time)
        log(data, t, None)
        self.messages += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_seconds:
            self._writer.flush()
            self._last_flush = now
        if self._tap is not None:
            schema, encoding = self._schemas[topic]
            self._to_tap(topic, schema, encoding, t, data)

    def publish(self, name: str, message: Any, sim_time: float) -> None:
        """Hand a Foxglove message to the tap only (the live view), without writing it."""
        with self._lock:
            if self._tap is not None and not self.closed:
                s = type(message).get_schema()
                self._to_tap(self.topic(name), s.name, s.encoding, _ns(sim_time), message.encode())

    def write(self, name: str, record: Any, sim_time: float, changes_only: bool = False) -> bool:
        """Write a typed record at simulated time `sim_time` (s); False when skipped (closed, or
        `changes_only` and equal to the last record on this topic)."""
        data = codec.encode(record)
        with self._lock:
            if self.closed:
                return False
            route = self._routes.get(name)
            if route is None:
                topic = self.topic(name)
                cls = type(record)
                ch = self._channel(topic, codec.full_name(cls), "protobuf", lambda: codec.schema(cls))
                route = self._routes[name] = (topic, ch.base.log)
            topic, log = route
            if changes_only and self._last.get(topic) == data:
                return False
            self._last[topic] = data
            self._log_to(topic, log, data, sim_time)
        return True

    def write_message(self, name: str, message: Any, sim_time: float) -> None:
        """Write a Foxglove message (`foxglove.messages.*`) with the SDK's schema for its type."""
        data = message.encode()
        topic = self.topic(name)
        with self._lock:
            if self.closed:
                return
            cls = type(message)
            ch = self._channels.get(topic)
            if ch is None:
                s = cls.get_schema()
                ch = self._channel(topic, s.name, s.encoding, lambda: s.data)
            self._log(topic, ch, data, sim_time)

    def attach(self, name: str, media_type: str, data: bytes, sim_time: float = 0.0) -> None:
        """An attachment (a configuration file, a table): stored whole, listed in the summary."""
        with self._lock:
            if self.closed:
                return
            self._writer.attach(log_time=_ns(sim_time), create_time=time.time_ns(), name=name, media_type=media_type, data=bytes(data))
            self.attachments.append(name)

    def add_metadata(self, name: str, data: dict[str, Any]) -> None:
        with self._lock:
            if not self.closed:
                self._writer.write_metadata(name, {str(k): str(v) for k, v in data.items()})

    def close(self) -> None:
        with self._lock:
            if self.closed:
                return
            self.closed = True
            self._writer.close()


class Shutdown(Exception):
    """Raised in the main thread when SIGTERM arrives, so `finally` blocks finish the logs."""


def install_shutdown() -> None:
    """Turn SIGTERM into a `Shutdown` exception (and keep Ctrl-C as KeyboardInterrupt)."""

    raised = []

    def handler(signum, frame):  # noqa: ARG001
        # Once only: a child of a multi-threaded launcher that dies gets one SIGTERM per thread it is
        # handed to on the way (PR_SET_PDEATHSIG fires again each time its parent thread exits).
        if not raised:
            raised.append(signum)
            raise Shutdown(f"signal {signum}")

    signal.signal(signal.SIGTERM, handler)


def finishing() -> None:
    """Called by a process's `finally` once it starts finishing its logs: from then on SIGTERM and
    Ctrl-C are ignored. A process often gets two stop signals (its own, and the end of the server it
    talks to); a second `Shutdown` raised inside the cleanup would leave a log unfinished and a
    Zenoh session open, and the process would never exit. The cleanup is bounded; SIGKILL still
    works."""
    try:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:
        pass  # not the main thread: signals are not delivered here anyway
