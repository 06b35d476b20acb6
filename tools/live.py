"""The live view of `spl match --live [PORT]`: the match over the Foxglove WebSocket protocol.

The field server and every agent started with `--live` publish what they log for the view
(`logs.live`: the field, the true robots and ball, frame transforms, referee and game-state
lines, every robot's belief scene and behaviour and team-comm lines, one robot's camera with its
detections). `LiveServer` receives them from the bus and serves them with the Foxglove SDK's
WebSocket server on the loopback address, on the same topics and schemas as the logs, so the
layout in `foxglove/match-layout.json` shows a live match as it shows a recorded one. Open
Foxglove, "Open connection", Foxglove WebSocket, `ws://127.0.0.1:PORT`.
"""

from __future__ import annotations

import threading
import time

import foxglove
import foxglove.messages as fm
import zenoh

from logs import codec
from logs.live import LiveMessage, live_key
from spl.records import RecordError, record_type, unpack

DEFAULT_PORT = 8765
LATCHED = ("/field/geometry",)
"""Topics written once: sent again every `relatch_period` s, for viewers that connect later."""


def _schema(name: str, encoding: str) -> foxglove.Schema | None:
    """The schema a message names: a Foxglove one from the SDK, or a project record's protobuf."""
    package, _, short = name.partition(".")
    if package == "foxglove" and hasattr(fm, short):
        return getattr(fm, short).get_schema()
    if package == codec.PACKAGE and encoding == "protobuf":
        try:
            cls = record_type(short)
        except RecordError:
            return None
        return foxglove.Schema(name=name, encoding="protobuf", data=codec.schema(cls))
    return None


class LiveServer:
    """Forwards the match's live messages from Zenoh to a Foxglove WebSocket server."""

    def __init__(self, session: zenoh.Session, match_id: str, port: int = DEFAULT_PORT, relatch_period: float = 2.0) -> None:
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name=f"spl match {match_id}", host="127.0.0.1", port=port, context=self.context)
        self.port = self.server.port
        self._channels: dict[str, foxglove.Channel] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._lock = threading.Lock()
        self.received = 0
        self.bad = 0
        self._sub = session.declare_subscriber(live_key(match_id), self._on_message)
        self._stop = threading.Event()
        self._relatch = threading.Thread(target=self._relatch_loop, args=(relatch_period,), daemon=True)
        self._relatch.start()

    def _on_message(self, sample: zenoh.Sample) -> None:
        try:
            m = unpack(LiveMessage, sample.payload.to_bytes())
        except RecordError:
            with self._lock:
                self.bad += 1
            return
        with self._lock:
            ch = self._channels.get(m.topic)
            if ch is None:
                schema = _schema(m.schema, m.encoding)
                if schema is None:
                    self.bad += 1
                    return
                ch = self._channels[m.topic] = foxglove.Channel(m.topic, schema=schema, message_encoding="protobuf", context=self.context)
            if m.topic in LATCHED:
                self._latched[m.topic] = (m.data, m.log_time)
            self.received += 1
        ch.log(m.data, log_time=m.log_time)

    def _relatch_loop(self, period: float) -> None:
        while not self._stop.wait(period):
            with self._lock:
                latched = [(self._channels[t], d, lt) for t, (d, lt) in self._latched.items()]
            for ch, data, log_time in latched:
                ch.log(data, log_time=log_time)

    def close(self) -> None:
        self._stop.set()
        try:
            self._sub.undeclare()
        except Exception:
            pass
        self.server.stop()


def wait_listening(port: int, timeout: float = 5.0) -> bool:
    import socket

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return True
        except OSError:
            time.sleep(0.05)
    return False
