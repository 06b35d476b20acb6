import json
import math

import pytest

from agent.memory.blocks import ALL_BLOCKS, GameState, MotionCommand, SensorReadings, TeamInfo
from spl.protocol import CommandFrame, SensorFrame
from spl.records import RecordError, decode, encode, from_dict, from_dict_generic, json_schema, to_dict, to_dict_generic


def test_round_trip_keeps_values():
    gs = GameState(state="playing", kicking_team="red", secs_remaining=12.5, teams=[TeamInfo(team="blue", score=2, penalties=[0, 8, 0, 0])])
    back = decode(GameState, encode(gs))
    assert back == gs
    assert back.team_info("blue").penalties == [0, 8, 0, 0]


def test_compiled_converters_agree_with_generic_ones():
    sf = SensorFrame(tick=7, sim_time=0.07, sensors=SensorReadings(joint_angles=[0.1, -0.2], odometry_x=math.nan), team_sequences=[1, 2, 3, 4])
    assert to_dict(sf) == to_dict_generic(sf)
    d = json.loads(encode(sf))
    assert from_dict(SensorFrame, d).sensors.joint_angles == from_dict_generic(SensorFrame, d).sensors.joint_angles
    assert d["sensors"]["odometry_x"] is None  # NaN travels as null


@pytest.mark.parametrize("data, field", [
    (b'{"tick": "7"}', "CommandFrame.tick"),
    (b'{"command": {"walk_vx": "fast"}}', "MotionCommand.walk_vx"),
    (b'{"command": {"joint_targets": 3}}', "MotionCommand.joint_targets"),
    (b'{"command": {"kick_active": 1}}', "MotionCommand.kick_active"),
    (b'[1, 2]', "CommandFrame"),
    (b'{"tick": 1', "CommandFrame"),
])
def test_malformed_input_names_the_field(data, field):
    with pytest.raises(RecordError) as err:
        decode(CommandFrame, data)
    assert field in str(err.value)


def test_every_block_has_a_schema_with_units():
    for block in ALL_BLOCKS:
        schema = json.loads(json_schema(block))
        assert schema["title"] == block.__name__
        assert schema["type"] == "object"
    cmd = json.loads(json_schema(MotionCommand))
    assert cmd["properties"]["walk_vx"]["unit"] == "mm/s"
    assert "[mm/s]" in cmd["properties"]["walk_vx"]["description"]
