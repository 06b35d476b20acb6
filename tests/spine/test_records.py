import json
import math
import pickle

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agent.memory.blocks import ALL_BLOCKS, BehaviourTrace, GameState, MotionCommand, MotionRequest, SensorReadings, TeamInfo
from agent.memory.localization_blocks import LOCALIZATION_BLOCKS
from agent.memory.vision_blocks import VISION_BLOCKS, CameraImage
from bench import legacy_records as legacy
from bench.codec import as_legacy, legacy_twin
from spl.enums import Camera, GameStateName, KickLeg, Penalty, Role, TeamColour
from spl.protocol import ClockFrame, CommandFrame, ControllerReply, FrameTick, MatchStatus, SensorFrame, TruthFrame
from spl.records import RecordError, decode, encode, fields_of, from_dict, json_schema, pack, record_type, to_dict, unpack
from teamcomm.events import TeamCommEvent
from teamcomm.message import ROLES

EVERY_RECORD = (*ALL_BLOCKS, *VISION_BLOCKS, *LOCALIZATION_BLOCKS, SensorFrame, CommandFrame, TruthFrame, ClockFrame,
                ControllerReply, MatchStatus, FrameTick, TeamCommEvent)


def _sample(info, seed: int):
    """A value of the type `info` (msgspec.inspect) unlike its default: every field set."""
    while isinstance(info, msgspec.inspect.Metadata):
        info = info.type
    if isinstance(info, msgspec.inspect.FloatType):
        return 0.1 * seed - 3.25
    if isinstance(info, msgspec.inspect.BoolType):
        return seed % 2 == 0
    if isinstance(info, msgspec.inspect.IntType):
        return 1000 * seed - 7
    if isinstance(info, msgspec.inspect.StrType):
        return f"text {seed} é"
    if isinstance(info, msgspec.inspect.BytesType):
        return bytes((seed + i) % 256 for i in range(300))
    if isinstance(info, msgspec.inspect.EnumType):
        members = list(info.cls)
        return members[seed % len(members)]
    if isinstance(info, msgspec.inspect.ListType):
        return [_sample(info.item_type, seed + k) for k in range(3)]
    if isinstance(info, msgspec.inspect.StructType):
        return info.cls(**{f.name: _sample(f.type, seed + i + 1) for i, f in enumerate(info.fields)})
    raise AssertionError(f"no sample for {info!r}")


def sample(cls, seed: int = 1):
    return _sample(msgspec.inspect.type_info(cls), seed)


# ---- round trips -----------------------------------------------------------------------------------
@pytest.mark.parametrize("cls", EVERY_RECORD, ids=lambda c: c.__name__)
def test_every_record_round_trips_through_json_and_msgpack(cls):
    obj = sample(cls)
    assert obj != cls()
    assert decode(cls, encode(obj)) == obj
    assert unpack(cls, pack(obj)) == obj
    assert from_dict(cls, to_dict(obj)) == obj
    assert pickle.loads(pickle.dumps(obj)) == obj
    assert record_type(cls.__name__) is cls


@pytest.mark.parametrize("cls", EVERY_RECORD, ids=lambda c: c.__name__)
def test_logs_of_the_former_codec_and_of_this_one_read_each_other(cls):
    obj = sample(cls)
    old = as_legacy(obj)
    assert decode(cls, legacy.encode(old)) == obj
    assert legacy.decode(legacy_twin(cls), encode(obj)) == old


def test_round_trip_keeps_values_and_methods():
    gs = GameState(state="playing", kicking_team="red", secs_remaining=12.5, teams=[TeamInfo(team="blue", score=2, penalties=[0, 8, 0, 0])])
    back = decode(GameState, encode(gs))
    assert back == gs
    assert back.team_info("blue").penalties == [Penalty.NONE, Penalty.REQUEST_FOR_PICKUP, 0, 0]
    assert back.state is GameStateName.PLAYING and back.state == "playing"
    assert unpack(GameState, pack(gs)).team_info("blue").score == 2


def test_non_finite_floats_are_null_in_json_and_read_back_as_nan():
    sf = SensorFrame(tick=7, sensors=SensorReadings(joint_angles=[0.1, math.nan, -math.inf], odometry_x=math.inf, odometry_y=math.nan))
    d = json.loads(encode(sf))
    assert d["sensors"]["odometry_x"] is None and d["sensors"]["joint_angles"] == [0.1, None, None]
    assert to_dict(sf) == d
    for back in (decode(SensorFrame, encode(sf)), from_dict(SensorFrame, d)):
        assert math.isnan(back.sensors.odometry_x) and math.isnan(back.sensors.odometry_y)
        assert back.sensors.joint_angles[0] == 0.1 and all(math.isnan(v) for v in back.sensors.joint_angles[1:])
        assert back.tick == 7
    # on the bus (MessagePack) they are refused at the receiver, naming the first one
    with pytest.raises(RecordError, match=r"not a finite number at `\$\.sensors\.joint_angles\[1\]`") as err:
        unpack(SensorFrame, pack(sf))
    assert err.value.reason == "non_finite"
    with pytest.raises(RecordError, match=r"\$\.sensors\.odometry_x"):
        unpack(SensorFrame, pack(SensorFrame(sensors=SensorReadings(odometry_x=-math.inf))))


def test_null_in_nested_lists_of_records_is_nan():
    data = b'{"truth":{"robots":[{"x":null,"y":2.5}],"ball_vx":null},"tick":3}'
    tf = decode(TruthFrame, data)
    assert tf.tick == 3 and math.isnan(tf.truth.ball_vx) and math.isnan(tf.truth.robots[0].x) and tf.truth.robots[0].y == 2.5


def test_null_outside_a_float_is_still_an_error():
    with pytest.raises(RecordError, match=r"\$\.tick"):
        decode(SensorFrame, b'{"sim_time":null,"tick":null}')
    with pytest.raises(RecordError, match=r"\$\.teams\[0\]\.team"):
        from_dict(GameState, {"secs_remaining": None, "teams": [{"team": None}]})


def test_frame_tick_reads_the_tick_of_any_frame():
    for frame in (SensorFrame(tick=41), CommandFrame(tick=42), TruthFrame(tick=43, truth=sample(TruthFrame).truth), ControllerReply(tick=-2)):
        assert unpack(FrameTick, pack(frame)).tick == frame.tick


def test_enum_defaults_are_members():
    assert GameState().state is GameStateName.INITIAL
    assert MotionCommand().camera is Camera.TOP
    assert MotionRequest().kick_leg is KickLeg.ANY
    assert BehaviourTrace().role is Role.NONE
    assert TeamInfo().team is TeamColour.BLUE


def test_every_team_message_role_is_a_role():
    assert set(ROLES) == {r.value for r in Role}


def test_records_are_structs_with_their_docs():
    assert issubclass(SensorFrame, msgspec.Struct)
    assert SensorFrame.__module__ == "spl.protocol"
    assert "what the robot senses" in SensorFrame.__doc__
    changed = msgspec.structs.replace(MotionCommand(walk_vx=5.0), walk_vy=3.0)
    assert (changed.walk_vx, changed.walk_vy) == (5.0, 3.0)
    assert ("walk_vx", "mm/s", "forward walk speed") in fields_of(MotionCommand)


# ---- schema ---------------------------------------------------------------------------------------
def test_every_block_has_a_schema_with_units():
    for block in ALL_BLOCKS:
        schema = json.loads(json_schema(block))
        assert schema["title"] == block.__name__
        assert schema["type"] == "object"
        assert "$ref" not in json_schema(block)
        for name, unit, doc in fields_of(block):
            prop = schema["properties"][name]
            assert prop.get("unit", "") == unit
            if unit:
                assert f"[{unit}]" in prop["description"]
    cmd = json.loads(json_schema(MotionCommand))
    assert cmd["properties"]["walk_vx"]["unit"] == "mm/s"
    assert "[mm/s]" in cmd["properties"]["walk_vx"]["description"]
    assert cmd["properties"]["walk_vx"]["type"] == ["number", "null"]
    assert cmd["properties"]["camera"]["enum"] == ["bottom", "top"]
    frame = json.loads(json_schema(SensorFrame))
    assert frame["properties"]["sensors"]["properties"]["joint_angles"]["unit"] == "rad"
    assert frame["properties"]["sensors"]["properties"]["joint_angles"]["items"]["type"] == ["number", "null"]
    gs = json.loads(json_schema(GameState))
    assert gs["properties"]["teams"]["items"]["properties"]["penalties"]["items"]["enum"] == list(range(9))
    assert json_schema(GameState) == json_schema(GameState)


def test_schema_text_is_stable_across_processes():
    import subprocess
    import sys

    code = "from spl.records import json_schema; from spl.protocol import SensorFrame; print(json_schema(SensorFrame))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == json_schema(SensorFrame)


# ---- bad input ------------------------------------------------------------------------------------
@pytest.mark.parametrize("data, where", [
    (b'{"tick": "7"}', "$.tick"),
    (b'{"command": {"walk_vx": "fast"}}', "$.command.walk_vx"),
    (b'{"command": {"joint_targets": 3}}', "$.command.joint_targets"),
    (b'{"command": {"joint_targets": [1.0, "x"]}}', "$.command.joint_targets[1]"),
    (b'{"command": {"kick_active": 1}}', "$.command.kick_active"),
    (b'{"command": {"camera": "left"}}', "$.command.camera"),
    (b'[1, 2]', "CommandFrame"),
    (b'{"tick": 1', "CommandFrame"),
])
def test_malformed_input_names_the_record_and_the_field(data, where):
    with pytest.raises(RecordError) as err:
        decode(CommandFrame, data)
    assert str(err.value).startswith("CommandFrame: ")
    assert where in str(err.value)


@pytest.mark.parametrize("cls, data, where", [
    (GameState, {"state": "halftime"}, "$.state"),
    (GameState, {"teams": [{"team": "green"}]}, "$.teams[0].team"),
    (GameState, {"teams": [{"penalties": [0, 9]}]}, "$.teams[0].penalties[1]"),
    (MotionCommand, {"camera": "left"}, "$.camera"),
    (MotionRequest, {"kick_leg": "both"}, "$.kick_leg"),
    (BehaviourTrace, {"role": "goalie"}, "$.role"),
    (CameraImage, {"camera": "front"}, "$.camera"),
])
def test_enum_fields_reject_unknown_values_naming_the_field(cls, data, where):
    for attempt in (lambda: from_dict(cls, data), lambda: decode(cls, json.dumps(data)), lambda: unpack(cls, msgspec.msgpack.encode(data))):
        with pytest.raises(RecordError) as err:
            attempt()
        assert str(err.value).startswith(f"{cls.__name__}: ") and where in str(err.value) and "enum" in str(err.value)


def test_bytes_fields_reject_bad_base64():
    with pytest.raises(RecordError, match=r"CameraImage: .*\$\.data"):
        decode(CameraImage, b'{"data": "not base64!!"}')


DEEP = 100_000


@pytest.mark.parametrize("data", [
    b'{"teams": ' + b"[" * DEEP + b"]" * DEEP + b"}",
    # a null sends the decoder down the slow path, which parses without a type first
    b'{"secs_remaining": null, "teams": ' + b"[" * DEEP + b"]" * DEEP + b"}",
    b'{"secs_remaining": null, "x": ' + b'{"a":' * DEEP + b"1" + b"}" * DEEP + b"}",
    b'{"sequence": ' + b"9" * 400 + b"}",
    b'{"secs_remaining": ' + b"9" * 400 + b"}",
    b'{"secs_remaining": 1' + b"0" * 400 + b".5e400}",
    b'{"secs_remaining": null, "sequence": -' + b"9" * 400 + b"}",
    b'{"teams": [{"secs_till_unpenalised": [1, ' + b"9" * 400 + b"]}]}",
    b'{"state": "\xff\xfe"}',
    b'{"state": "\\ud800"}',
    b"\x00\x01",
    b"",
    b"null",
])
def test_malformed_json_raises_record_error_only(data):
    with pytest.raises(RecordError, match="^GameState: "):
        decode(GameState, data)


def test_malformed_plain_data_raises_record_error_only():
    deep: list = []
    for _ in range(DEEP):
        deep = [deep]
    for d in ({"teams": deep}, {"secs_remaining": None, "teams": deep}, {"sequence": 10**400}, {"secs_remaining": 10**400},
              {"secs_remaining": None, "sequence": 10**400}, [1, 2], None, "x"):
        with pytest.raises(RecordError, match="^GameState: "):
            from_dict(GameState, d)


def test_truncated_frames_raise_record_error_only():
    gs = sample(GameState)
    for encoded, read in ((pack(gs), unpack), (encode(gs), decode)):
        for n in range(len(encoded)):
            with pytest.raises(RecordError):
                read(GameState, encoded[:n])


def test_wrong_types_and_deep_msgpack_raise_record_error_only():
    for bad in ({"tick": "7"}, {"tick": 2**64 - 1}, {"tick": 1.5}, {"sensors": {"joint_angles": [[1.0]]}}, {"sensors": [1]},
                {"team_sequences": [None]}, {"camera_frame": 0}):
        with pytest.raises(RecordError, match="^SensorFrame: .*\\$\\."):
            unpack(SensorFrame, msgspec.msgpack.encode(bad))
    deep = b"\x81\xa7sensors" + b"\x91" * DEEP + b"\x90"
    with pytest.raises(RecordError):
        unpack(SensorFrame, deep)
    with pytest.raises(RecordError):
        unpack(SensorFrame, b"\xdd\xff\xff\xff\xff")  # an array that claims 4 G items
    with pytest.raises(RecordError):
        unpack(SensorFrame, b'{"tick": 1}')  # JSON is not MessagePack


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_decode_or_raise_record_error(data):
    for read in (decode, unpack):
        try:
            read(ControllerReply, data)
        except RecordError:
            pass


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_damaged_frames_decode_or_raise_record_error(data):
    frame = sample(SensorFrame)
    for encoded, read in ((bytearray(pack(frame)), unpack), (bytearray(encode(frame)), decode)):
        for _ in range(data.draw(st.integers(1, 4))):
            i = data.draw(st.integers(0, len(encoded) - 1))
            encoded[i] = data.draw(st.integers(0, 255))
        try:
            read(SensorFrame, bytes(encoded))
        except RecordError:
            pass


def test_a_log_with_non_finite_floats_reads_back(tmp_path):
    from logs.reader import read_records
    from logs.recorder import Recorder

    path = str(tmp_path / "nan.mcap")
    rec = Recorder(path)
    rec.write("/SensorReadings", SensorReadings(odometry_x=math.nan, joint_angles=[1.0, math.inf]), 0.01)
    rec.write("/SensorReadings", SensorReadings(odometry_x=2.0), 0.02)
    rec.close()
    (t1, first), (t2, second) = read_records(path, "/SensorReadings")
    assert (t1, t2) == (0.01, 0.02)
    # the log's protobuf keeps every double as it was: NaN stays NaN, infinity stays infinity
    assert math.isnan(first.odometry_x) and first.joint_angles == [1.0, math.inf]
    assert second == SensorReadings(odometry_x=2.0)
