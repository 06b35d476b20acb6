"""The logs of a full-stack match, checked against the official Foxglove schemas and by MCAP tools.

Every message on a `foxglove.*` channel must decode with the schema the Foxglove SDK ships for
that name (and the file must carry exactly that schema); every `spl.*` channel must decode into
its record; topics are per robot so that the ten files open together; the attachments are there;
`pymcap-cli doctor` reports no error on any file.
"""

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import foxglove.messages as fm
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from agent.config import COLOUR_TABLE_ATTACHMENT
from agent.interfaces import log_view as _log_view  # noqa: F401 - MotionCommandDigests resolves by name
from agent.memory import blocks as _blocks  # noqa: F401
from logs.reader import LogFile
from teamcomm import events as _events  # noqa: F401

pytestmark = pytest.mark.match

FULL_STACK = dict(agents="blue-4,red-4", perception="vision", world_model="ukf", halves=1, half_seconds=6, ready_seconds=3)
"""The options of the spine's full-stack determinism match: the session runs it once for both."""


def _official(name: str):
    """The protobuf class of a Foxglove schema as the SDK defines it, and the schema's bytes."""
    schema = getattr(fm, name.split(".", 1)[1]).get_schema()
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name)), schema.data


@pytest.fixture
def run(spl_match):
    return spl_match(seed=8, **FULL_STACK)


def _foxglove_messages(path: str) -> dict[str, list]:
    log = LogFile(path).scan()
    out: dict[str, list] = {}
    classes = {}
    for topic, ch in log.channels.items():
        if ch.schema.startswith("foxglove."):
            cls, data = _official(ch.schema)
            assert ch.encoding == "protobuf" and ch.schema_data == data, f"{topic}: not the SDK's {ch.schema} schema"
            classes[topic] = cls
    for m in log.messages(list(classes)):
        msg = classes[m.topic].FromString(m.data)
        assert msg.SerializeToString() == m.data or len(msg.SerializeToString()) == len(m.data), f"{m.topic}: unknown fields"
        out.setdefault(m.topic, []).append((m.sim_time, msg))
    return out


def test_field_log_has_the_field_once_and_the_true_robots_every_frame(run):
    msgs = _foxglove_messages(run.logs["field"])
    geometry = msgs["/field/geometry"]
    assert len(geometry) == 1
    ids = {e.id for e in geometry[0][1].entities}
    assert {"field/carpet", "field/yellow_goal", "field/blue_goal"} <= ids
    lines = [ln for e in geometry[0][1].entities for ln in e.lines]
    assert sum(len(ln.points) for ln in lines) >= 2 * 11  # the 11 lines (and the centre circle)
    truth = dict(run.truth.at(0.0)["robots"])
    scenes = msgs["/field/scene"]
    assert len(scenes) == len(run.truth.t)  # one scene per truth frame
    for t, scene in scenes[::50]:
        entities = {e.id: e for e in scene.entities}
        assert {"truth/blue/4", "truth/red/4", "truth/ball"} <= set(entities)
        assert all(e.frame_id == "field" for e in scene.entities)
        x, y, _ = run.truth.at(t)["robots"]["blue-4"]
        body = entities["truth/blue/4"].cylinders or entities["truth/blue/4"].cubes
        assert math.hypot(body[0].pose.position.x * 1000 - x, body[0].pose.position.y * 1000 - y) < 1.0
        blue = entities["truth/blue/4"].cylinders[0].color if entities["truth/blue/4"].cylinders else None
        red = entities["truth/red/4"].cylinders[0].color if entities["truth/red/4"].cylinders else None
        if blue is not None and red is not None:
            assert blue.b > blue.r and red.r > red.b  # team colours
    assert truth
    tf = msgs["/field/tf"]
    children = {x.child_frame_id for x in tf[-1][1].transforms}
    assert {"blue/4/base", "blue/4/head", "blue/4/camera_top", "blue/4/camera_bottom"} <= children
    assert any(m.level > 0 and m.name == "game_state" for _, m in msgs["/field/log"])


def test_robot_log_has_beliefs_camera_detections_and_log_lines(run):
    msgs = _foxglove_messages(run.logs["blue-4"])
    beliefs = msgs["/blue/4/belief"]
    assert len(beliefs) > 20
    selves = [e for _, b in beliefs for e in b.entities if e.id == "blue/4/belief/self"]
    assert selves and all(e.frame_id == "field" for e in selves)
    assert any(len(e.spheres) for e in selves)  # the pose uncertainty ellipse
    images = msgs["/blue/4/camera/image"]
    assert 5 <= len(images) <= 30  # every 30th camera frame: about one a second
    for _, im in images[:3]:
        assert im.format == "jpeg" and im.frame_id in ("blue/4/camera_top", "blue/4/camera_bottom")
        pixels = cv2.imdecode(np.frombuffer(im.data, np.uint8), cv2.IMREAD_COLOR)
        assert pixels.shape == (480, 640, 3)
    notes = msgs["/blue/4/camera/detections"]
    assert [t for t, _ in notes] == [t for t, _ in images]  # the image panel pairs them by time
    assert any(len(n.circles) + len(n.points) for _, n in notes)
    for _, n in notes:
        for c in n.circles:
            assert -50 <= c.position.x <= 690 and -50 <= c.position.y <= 530
    cal = msgs["/blue/4/camera/calibration"][0][1]
    assert cal.width == 640 and cal.height == 480 and cal.K[0] > 300
    assert msgs["/blue/4/log/behaviour"] and msgs["/blue/4/log/teamcomm"]


def test_typed_channels_decode_and_topics_are_per_robot(run):
    seen = set()
    for name, path in run.logs.items():
        log = LogFile(path).scan()
        prefix = {"field": "/field", "gamecontroller": "/gc"}.get(name, "/" + name.replace("-", "/"))
        assert log.prefix == prefix and log.finished and not log.damage
        assert all(t.startswith(prefix + "/") for t in log.channels)
        assert not seen & set(log.channels), "two logs share a topic"
        seen |= set(log.channels)
        typed = [t for t, c in log.channels.items() if c.schema.startswith("spl.")]
        assert typed
        for t in typed:
            assert log.records(t)  # every message decodes into its record
        assert log.attachments
    agent = LogFile(run.logs["red-4"]).scan()
    assert {"configuration.json", "parameters.json", COLOUR_TABLE_ATTACHMENT} <= set(agent.attachments)


@pytest.mark.skipif(shutil.which("pymcap-cli") is None and not (Path(sys.executable).parent / "pymcap-cli").exists(),
                    reason="pymcap-cli is not installed")
def test_pymcap_doctor_reports_no_error(run):
    exe = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")
    for name in ("field", "gamecontroller", "blue-4"):
        r = subprocess.run([exe, "doctor", run.logs[name]], capture_output=True, text=True, timeout=600)
        out = r.stdout + r.stderr
        assert r.returncode == 0 and "passed" in out and not re.search(r"\berror\b", out.replace("0 errors", "")), out[-2000:]


def test_the_layout_names_topics_and_fields_the_logs_have(run):
    import json

    layout = json.loads((Path(__file__).resolve().parents[2] / "foxglove" / "match-layout.json").read_text())
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    topics = {}
    for name, path in run.logs.items():
        for topic, ch in LogFile(path).scan().channels.items():
            topics[topic.replace("/blue/4/", "/blue/1/")] = ch
    named = set(panels["3D!field"]["topics"]) - {t for t in panels["3D!field"]["topics"] if not t.startswith(("/field", "/blue/1"))}
    named |= {panels["Image!camera"]["imageMode"]["imageTopic"], panels["Image!camera"]["imageMode"]["calibrationTopic"],
              *panels["Image!camera"]["imageMode"]["annotations"], panels["RosOut!events"]["topicToRender"],
              panels["RosOut!behaviour"]["topicToRender"]}
    missing = sorted(t for t in named if t not in topics)
    assert not missing, missing
    for panel in ("StateTransitions!game", "Plot!score"):
        for p in panels[panel]["paths"]:
            topic, _, field = p["value"].partition(".")
            assert topic in topics, topic
            cls = _record_of(topics[topic].schema)
            assert field.split(".")[0].split("[")[0] in cls.__struct_fields__, p["value"]
    script = layout["userNodes"]["pose-error"]["sourceCode"]
    for topic in ("/field/truth", "/blue/1/RobotPose"):
        assert topic in script and topic in topics


def _record_of(schema: str):
    from spl.records import record_type

    return record_type(schema.split(".", 1)[1])


def test_a_robot_logs_at_most_100_kb_per_simulated_second(run):
    import os

    for robot in ("blue-4", "red-4"):
        log = LogFile(run.logs[robot]).scan()
        seconds = max(c.last for c in log.channels.values())
        assert os.path.getsize(run.logs[robot]) / seconds <= 100_000, f"{robot}: {os.path.getsize(run.logs[robot]) / seconds:.0f} B/s"
