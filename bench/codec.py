"""`spl bench codec`: encode + decode time of the records, the former codec against msgspec.

Three workloads, each the same values in both codecs:
* a `SensorFrame` (field server -> agent, every tick),
* a `CommandFrame` (agent -> field server, every tick),
* one tick's logged blocks: every block an oracle agent (oracle perception, UKF world model,
  motion engine) writes to its log on a camera frame, taken from an agent run here on a
  kick-off scene.

The former codec (`bench.legacy_records`, JSON on the wire and in logs) works on dataclasses:
each record type gets a dataclass twin with the same fields. The new figures are MessagePack
(`pack`/`unpack`, the bus) and JSON (`encode`/`decode`, the logs). Microseconds per encode +
decode, the best of `--repeats` timing runs (the least disturbed by other processes, as timeit
advises).
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import time
import typing
from typing import Any, Callable

import msgspec

from bench import legacy_records as legacy
from spl.cliutil import ArgumentParser
from spl.records import decode, encode, is_record, pack, to_dict, unpack


# ---- the former codec's view of each record type --------------------------------------------------
_TWINS: dict[type, type] = {}


def _legacy_type(tp: Any) -> Any:
    if isinstance(tp, type) and issubclass(tp, enum.IntEnum):
        return int
    if isinstance(tp, type) and issubclass(tp, enum.StrEnum):
        return str
    if is_record(tp):
        return legacy_twin(tp)
    if typing.get_origin(tp) is typing.Annotated:
        return _legacy_type(typing.get_args(tp)[0])
    if typing.get_origin(tp) is list:
        return list[_legacy_type(typing.get_args(tp)[0])]
    return tp


def legacy_twin(cls: type) -> type:
    """A dataclass with the fields of record `cls`, as the former codec declared records."""
    twin = _TWINS.get(cls)
    if twin is None:
        spec = []
        for f in msgspec.structs.fields(cls):
            if f.default_factory is not msgspec.NODEFAULT:
                factory = legacy_twin(f.default_factory) if is_record(f.default_factory) else f.default_factory
                default = dataclasses.field(default_factory=factory)
            else:
                default = dataclasses.field(default=f.default.value if isinstance(f.default, enum.Enum) else f.default)
            spec.append((f.name, _legacy_type(f.type), default))
        twin = _TWINS[cls] = dataclasses.make_dataclass(cls.__name__, spec, slots=True)
    return twin


def as_legacy(obj: Any) -> Any:
    """The same values as an instance of the record's dataclass twin."""
    return legacy.from_dict(legacy_twin(type(obj)), to_dict(obj))


# ---- workloads ----------------------------------------------------------------------------------
def sample_frames() -> tuple[Any, Any]:
    from spl.messages import MotionCommand, SensorReadings
    from spl.nao import JOINT_NAMES, STAND_TORSO_HEIGHT, stand_posture
    from spl.protocol import CommandFrame, SensorFrame

    joints = [a + 0.001 * i for i, a in enumerate(stand_posture())]
    sensors = SensorReadings(joint_angles=joints, imu_roll=0.0123, imu_pitch=-0.0211, gyro_x=0.01, gyro_y=-0.02, gyro_z=0.3,
                             acc_x=0.12, acc_y=-0.05, acc_z=9.79, odometry_x=1523.25, odometry_y=-87.5, odometry_theta=0.412,
                             torso_height=STAND_TORSO_HEIGHT)
    sensor_frame = SensorFrame(tick=1234, sim_time=12.34, camera_frame=True, camera_index=370, sensors=sensors, gc_sequence=7,
                               team_sequences=[61, 60, 61, 59])
    command = MotionCommand(tick=1234, walk_vx=180.0, walk_vy=-12.5, walk_omega=0.21, joint_targets=[a * 1.01 for a in joints],
                            camera="bottom")
    assert len(joints) == len(JOINT_NAMES)
    return sensor_frame, CommandFrame(tick=1234, command=command, team_sequence=61)


class _Capture:
    """A block sink keeping what the runtime writes in its last frame."""

    def __init__(self) -> None:
        self.frame: list[Any] = []
        self._t: float | None = None

    def write(self, topic: str, record: Any, sim_time: float) -> None:
        if sim_time != self._t:
            self.frame, self._t = [], sim_time
        self.frame.append(msgspec.structs.replace(record))


def logged_blocks(ticks: int = 60) -> list[Any]:
    """The blocks an oracle agent logs on a camera frame after `ticks` ticks from kick-off."""
    from agent.config import AgentConfig
    from agent.memory.blocks import FrameInfo, GameState, GroundTruth, RobotIdentity, RobotState, TeamInfo, TeamMessagesIn
    from agent.runtime import AgentRuntime
    from spl.rules import initial_position

    sensor_frame, _ = sample_frames()
    robots = []
    for team, sign in (("blue", 1), ("red", -1)):
        for player in (1, 2, 3, 4):
            x, y, th = initial_position(player, sign)
            robots.append(RobotState(team=team, player=player, x=x * 0.5, y=y * 0.5, theta=th))
    game = GameState(state="playing", kicking_team="blue", secs_remaining=500.0, sequence=3,
                     teams=[TeamInfo(team="blue", team_number=1, goal_colour="blue", penalties=[0] * 4, secs_till_unpenalised=[0] * 4),
                            TeamInfo(team="red", team_number=2, goal_colour="yellow", penalties=[0] * 4, secs_till_unpenalised=[0] * 4)])
    sink = _Capture()
    runtime = AgentRuntime(RobotIdentity(team="blue", player=3, team_number=1), AgentConfig(perception="oracle", world_model="ukf"), seed=1, recorder=sink)
    mem = runtime.memory
    mem.set(game)
    for tick in itertools.count():
        t = tick * 0.01
        index = tick * 3 // 10  # 30 Hz camera frames on 10 ms ticks, as the field server schedules them
        camera = tick == 0 or index != (tick - 1) * 3 // 10
        mem.set(FrameInfo(tick=tick, sim_time=t, camera_frame=camera, camera_index=index))
        mem.set(sensor_frame.sensors)
        if camera:
            mem.set(TeamMessagesIn())
            mem.set(GroundTruth(sim_time=t, ball_x=300.0 - tick, ball_y=150.0, ball_vx=-100.0, robots=robots))
        runtime.step()
        if camera and tick >= ticks:
            return sink.frame


# ---- timing -------------------------------------------------------------------------------------
def _time_us(fn: Callable[[], Any], number: int, repeats: int) -> float:
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return round(min(runs), 2)


def _figures(objs: list[Any], number: int, repeats: int) -> dict:
    olds = [as_legacy(o) for o in objs]
    pairs = [(type(o), type(x)) for o, x in zip(objs, olds)]

    def old_json():
        for x, (_, twin) in zip(olds, pairs):
            legacy.decode(twin, legacy.encode(x))

    def new_json():
        for o, (cls, _) in zip(objs, pairs):
            decode(cls, encode(o))

    def new_msgpack():
        for o, (cls, _) in zip(objs, pairs):
            unpack(cls, pack(o))

    for o, x, (cls, twin) in zip(objs, olds, pairs):  # the same values in all three
        assert to_dict(decode(cls, encode(o))) == to_dict(unpack(cls, pack(o))) == legacy.to_dict(legacy.decode(twin, legacy.encode(x)))
    out = {
        "records": len(objs),
        "bytes": {"legacy_json": sum(len(legacy.encode(x)) for x in olds), "json": sum(len(encode(o)) for o in objs),
                  "msgpack": sum(len(pack(o)) for o in objs)},
        "legacy_json_us": _time_us(old_json, number, repeats),
        "json_us": _time_us(new_json, number, repeats),
        "msgpack_us": _time_us(new_msgpack, number, repeats),
    }
    out["speedup_json"] = round(out["legacy_json_us"] / out["json_us"], 1)
    out["speedup_msgpack"] = round(out["legacy_json_us"] / out["msgpack_us"], 1)
    return out


def run(argv: list[str]) -> dict:
    p = ArgumentParser(prog="spl bench codec", description="Encode + decode time of the records, former codec against msgspec.")
    p.add_argument("--number", type=int, default=200, help="encode+decode rounds per timing run")
    p.add_argument("--repeats", type=int, default=50, help="timing runs (the best is reported)")
    args = p.parse_args(argv)
    if args.number < 1 or args.repeats < 1:
        p.error("--number and --repeats must be at least 1")
    sensor_frame, command_frame = sample_frames()
    blocks = logged_blocks()
    return {
        "unit": "microseconds per encode + decode (best of runs)",
        "sensor_frame": _figures([sensor_frame], args.number, args.repeats),
        "command_frame": _figures([command_frame], args.number, args.repeats),
        "logged_blocks_one_tick": {"blocks": sorted(type(b).__name__ for b in blocks), **_figures(blocks, max(1, args.number // 10), args.repeats)},
    }
