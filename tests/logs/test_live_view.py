"""`spl match --live PORT`: a WebSocket client subscribes and receives the match as it is played."""

import base64
import json
import struct
import subprocess
import sys
import time

import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from spl.bus import free_port

pytestmark = pytest.mark.match

websockets_sync = pytest.importorskip("websockets.sync.client")


def _message_class(channel: dict):
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"])).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def _connect(port: int, proc: subprocess.Popen, timeout: float = 90.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"spl match ended before the live view answered: {proc.stderr.read()}")
        try:
            return websockets_sync.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                                           open_timeout=2, max_size=None)
        except OSError:
            time.sleep(0.2)
    raise AssertionError("the live view never listened")


def test_a_websocket_client_receives_the_scenes_of_a_running_match(tmp_path):
    port = free_port()
    cmd = [sys.executable, "-m", "tools.cli", "match", "--seed", "4", "--perception", "oracle", "--world-model", "simple",
           "--agents", "blue-4,red-4", "--halves", "1", "--half-seconds", "8", "--ready-seconds", "2", "--mode", "realtime",
           "--live", str(port), "--json", "--out", str(tmp_path), "--match-id", "live-test"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ws = _connect(port, proc)
        channels: dict[int, dict] = {}
        subscribed: dict[int, dict] = {}
        received: dict[str, list] = {}
        deadline = time.monotonic() + 60.0
        with ws:
            while time.monotonic() < deadline and not (len(received.get("/field/scene", [])) >= 20 and received.get("/blue/4/belief")):
                try:
                    msg = ws.recv(timeout=2.0)
                except TimeoutError:
                    continue
                if isinstance(msg, str):
                    op = json.loads(msg)
                    if op.get("op") == "advertise":
                        new = []
                        for ch in op["channels"]:
                            channels[ch["id"]] = ch
                            if ch["topic"] in ("/field/scene", "/field/geometry", "/blue/4/belief", "/field/tf"):
                                sid = len(subscribed) + 1
                                subscribed[sid] = ch
                                new.append({"id": sid, "channelId": ch["id"]})
                        if new:
                            ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    continue
                if msg[0] != 0x01:
                    continue
                sid, log_time = struct.unpack_from("<IQ", msg, 1)
                ch = subscribed[sid]
                received.setdefault(ch["topic"], []).append((log_time, _message_class(ch).FromString(msg[13:])))
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
    assert channels, "no channel was advertised"
    assert all(ch["encoding"] == "protobuf" for ch in channels.values())
    assert {ch["schemaName"] for ch in channels.values() if ch["topic"] == "/field/scene"} == {"foxglove.SceneUpdate"}
    scenes = received.get("/field/scene", [])
    assert len(scenes) >= 20, f"only {len(scenes)} truth scenes arrived"
    times = [t for t, _ in scenes]
    assert times == sorted(times) and times[-1] > times[0]  # simulated time goes on while the client watches
    last = scenes[-1][1]
    ids = {e.id for e in last.entities}
    assert {"truth/blue/4", "truth/red/4", "truth/ball"} <= ids
    for e in last.entities:
        for c in e.cylinders:
            assert abs(c.pose.position.x) <= 3.7 and abs(c.pose.position.y) <= 2.7  # on the carpet (m)
    beliefs = received.get("/blue/4/belief", [])
    assert beliefs and any(e.id == "blue/4/belief/self" for _, b in beliefs for e in b.entities)
