"""A log written before a record changed (fields added, removed, reordered) still reads: the
protobuf messages decode by the schema stored in the log, fields matched by name."""

import msgspec
import pytest
from mcap.writer import Writer

from agent.memory.blocks import MotionRequest
from logs import codec
from logs.reader import read_records
from spl.records import RecordError

# MotionRequest as an older version declared it: another order, a field since removed
# (`retired_gain`), and none of the fields added since (`stand`, `kick_fast`, ...)
OldMotionRequest = msgspec.defstruct("MotionRequest", [
    ("kick", bool, False), ("walk_vx", float, 0.0), ("retired_gain", float, 0.0), ("camera", str, "top"),
    ("kick_distance", float, 0.0), ("head_pitch", float, 0.0),
])
OLD = OldMotionRequest(kick=True, walk_vx=120.0, retired_gain=7.0, camera="bottom", kick_distance=1750.0, head_pitch=0.35)


def _expected() -> MotionRequest:
    return MotionRequest(kick=True, walk_vx=120.0, camera="bottom", kick_distance=1750.0, head_pitch=0.35)


def test_a_record_decodes_by_the_schema_it_was_written_with():
    data = codec.encode(OLD)
    assert codec.decode(MotionRequest, data, codec.schema(OldMotionRequest)) == _expected()
    # the record's own schema numbers the fields otherwise: read by it, the old bytes are garbage
    try:
        misread = codec.decode(MotionRequest, data)
    except RecordError:
        misread = None
    assert misread != _expected()
    # the record's own schema given as the stored one: the usual path, same result
    now = MotionRequest(kick=True, kick_fast=True, walk_vx=50.0)
    assert codec.decode(MotionRequest, codec.encode(now), codec.schema(MotionRequest)) == now


def test_a_field_whose_type_changed_is_an_error_naming_the_record():
    Changed = msgspec.defstruct("MotionRequest", [("walk_vx", str, "")])
    with pytest.raises(RecordError, match="MotionRequest"):
        codec.decode(MotionRequest, codec.encode(Changed(walk_vx="fast")), codec.schema(Changed))


def test_an_old_agent_log_reads_with_todays_records(tmp_path):
    path = tmp_path / "blue-4.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        schema_id = w.register_schema(name=codec.full_name(OldMotionRequest), encoding="protobuf", data=codec.schema(OldMotionRequest))
        channel = w.register_channel(topic="/blue/4/MotionRequest", message_encoding="protobuf", schema_id=schema_id)
        for i in range(3):
            w.add_message(channel, log_time=i * 33_000_000, data=codec.encode(OLD), publish_time=i * 33_000_000)
        w.finish()
    records = read_records(str(path), "/blue/4/MotionRequest")
    assert len(records) == 3 and all(r == _expected() for _, r in records)
    assert records[0][1].stand and not records[0][1].kick_fast  # added since: the record's defaults
