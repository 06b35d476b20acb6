"""The live view's side of the logs: what each process forwards over the bus as it writes.

A process started with `--live` gives its `Recorder` a `LiveTap`: every message of the chosen
topics (the scenes, transforms, log lines, game states and one robot's camera) is published as
it is written, under `spl/<match>/live/<topic>`, as a `LiveMessage` (MessagePack). The live
server (`tools.live`, in `spl match --live`) forwards them to Foxglove over its WebSocket
protocol with the same topics and schemas as the files, so the same layout shows both.
Publishing never waits (congestion control drops): the live view cannot slow or change a match.
"""

from __future__ import annotations

from typing import Callable

import zenoh

from logs.recorder import TapMessage
from spl.records import blob, integer, pack, record, text


@record
class LiveMessage:
    """One log message forwarded to the live view."""

    topic: str = text("", "the message's topic in the logs, e.g. /blue/1/belief")
    schema: str = text("", "schema name, e.g. foxglove.SceneUpdate or spl.GameState")
    encoding: str = text("", "schema encoding: protobuf")
    log_time: int = integer(0, "ns", "simulated time")
    data: bytes = blob("the encoded message")


def live_key(match_id: str, topic: str = "**") -> str:
    return f"spl/{match_id}/live/{topic.strip('/')}"


FIELD_TOPICS = ("/field/geometry", "/field/scene", "/field/tf", "/field/log", "/field/game_state")
ROBOT_TOPICS = ("belief", "log/behaviour", "log/teamcomm")
CAMERA_TOPICS = ("camera/image", "camera/detections", "camera/calibration")


def live_topics(prefix: str, camera: bool) -> Callable[[str], bool]:
    """Which of a process's topics go to the live view (`camera`: this robot's camera too)."""
    if prefix == "/field":
        wanted = set(FIELD_TOPICS)
    else:
        wanted = {f"{prefix}/{t}" for t in ROBOT_TOPICS + (CAMERA_TOPICS if camera else ())}
    return lambda topic: topic in wanted


class LiveTap:
    """Publishes tapped messages on the bus (one publisher per topic, never blocking)."""

    def __init__(self, session: zenoh.Session, match_id: str) -> None:
        self.session = session
        self.match_id = match_id
        self._pubs: dict[str, zenoh.Publisher] = {}
        self.sent = 0

    def __call__(self, m: TapMessage) -> None:
        pub = self._pubs.get(m.topic)
        if pub is None:
            pub = self._pubs[m.topic] = self.session.declare_publisher(live_key(self.match_id, m.topic),
                                                                       congestion_control=zenoh.CongestionControl.DROP)
        pub.put(pack(LiveMessage(topic=m.topic, schema=m.schema, encoding=m.encoding, log_time=m.log_time, data=m.data)))
        self.sent += 1

    def close(self) -> None:
        for p in self._pubs.values():
            try:
                p.undeclare()
            except Exception:
                pass
        self._pubs.clear()
