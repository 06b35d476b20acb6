"""`spl fuzz`: every receive path of every process against hostile input (hypothesis), figures as JSON.

Each receiver is the real code a process runs on what arrives (the field server's command and
reply handling, the game controller's clock handling, an agent's sensor-frame, truth, game-state
and team-message handling, the launcher's progress display, the log decoder), built on a
stand-in Zenoh session that delivers nothing by itself. Each case feeds it one message drawn from:

* random bytes, and random MessagePack trees (any nesting of any value);
* hand-made hostile encodings: nesting 100 000 deep, a 400-digit number, 64-bit extremes, bad
  UTF-8, MessagePack extension types;
* the valid message the receiver expects next, and field-level mutations of it (one field,
  anywhere in the tree, replaced by NaN, an infinity, a huge or negative number, a wrong type,
  a long string, a deep list ...), and byte-level mutations (flips, cuts, insertions);
* for team messages: the valid next message, bit flips with the CRC fixed up, every field code
  set to an arbitrary value with a valid CRC, cuts and extensions.

The property: the receiver never raises; whatever it accepts is finite and within the checks
of `spl.plausibility`. Figures: cases, accepted, refused (per reason), microseconds per case.
`spl fuzz` runs 10 000 cases per receiver (`--examples N` for another number, `--only NAME`
for one receiver); `tests/spine/test_hostile_input.py` runs the same receivers with fewer cases.
"""

from __future__ import annotations

import dataclasses
import struct

import io
import json
import math
import time
from collections import Counter
from typing import Any, Callable

import msgspec
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spl.cliutil import ArgumentParser, positive_int
from spl.intake import Rejections
from spl.messages import GameState, MotionCommand, SensorReadings, TeamInfo, TeamMessageOut
from spl.nao import JOINT_NAMES, WALK_MAX_OMEGA, WALK_MAX_VX, WALK_MAX_VY
from spl.plausibility import check_motion_command, check_truth
from spl.protocol import ClockFrame, CommandFrame, ControllerReply, MatchStatus, RefereeEvent, SensorFrame, TruthFrame
from spl.records import RecordError, decode, encode, non_finite_path, pack, unpack


# ---- a Zenoh session that delivers nothing ------------------------------------------------------
class _Entity:
    def undeclare(self) -> None:
        pass

    def put(self, *args: Any, **kwargs: Any) -> None:
        pass

    def try_recv(self) -> None:
        return None

    def recv(self) -> None:
        raise RuntimeError("the fuzz session delivers nothing by itself")


class _Liveliness:
    def declare_subscriber(self, *args: Any, **kwargs: Any) -> _Entity:
        return _Entity()

    def declare_token(self, *args: Any, **kwargs: Any) -> _Entity:
        return _Entity()


class FakeSession:
    """Enough of `zenoh.Session` for the processes' receive code to be built and fed by hand."""

    def declare_subscriber(self, *args: Any, **kwargs: Any) -> _Entity:
        return _Entity()

    def declare_publisher(self, *args: Any, **kwargs: Any) -> _Entity:
        return _Entity()

    def declare_queryable(self, *args: Any, **kwargs: Any) -> _Entity:
        return _Entity()

    def liveliness(self) -> _Liveliness:
        return _Liveliness()

    def put(self, *args: Any, **kwargs: Any) -> None:
        pass


class _Payload:
    def __init__(self, data: bytes) -> None:
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class FakeSample:
    """A received sample: key and payload."""

    def __init__(self, key: str, data: bytes) -> None:
        import zenoh

        self.key_expr = key
        self.payload = _Payload(data)
        self.kind = zenoh.SampleKind.PUT


class _NullRecorder:
    def write(self, topic: str, obj: Any, sim_time: float) -> None:
        pass


def _quiet(process: str) -> Rejections:
    return Rejections(process, sink=_NullRecorder(), stream=io.StringIO())


# ---- hostile values and encodings --------------------------------------------------------------
HOSTILE_SCALARS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 2**63 - 1, -(2**63), 2**64 - 1, -1, 0, 10**9,
                   2**32 - 1, "", "x" * 5000, "\x00", True, False, None, b"\xff" * 40, [], {}, [[[[[]]]]], {"a": 1}]

_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=40), st.binary(max_size=40),
)
_trees = st.recursive(_scalars, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                       st.dictionaries(st.text(max_size=12), inner, max_size=6)), max_leaves=30)
_hostile_value = st.one_of(st.sampled_from(HOSTILE_SCALARS), _scalars, _trees)


def _deep(n: int) -> bytes:
    return b"\x91" * n + b"\xc0"


HANDMADE = [
    b"", b"\xc1", _deep(100_000), b"\x81\xa4tick" + _deep(50_000),
    b"\x81\xa4tick\xcf" + b"\xff" * 8,  # tick 2**64 - 1
    b"\x81\xa4tick\xd3" + b"\x80" + b"\x00" * 7,  # tick -2**63
    b'{"tick":' + b"9" * 400 + b"}",  # a 400-digit number (JSON)
    b"\x81\xa4tick\xc7\x01\x05x",  # an extension type
    b"\x81\xa2\xff\xfe\x01",  # a key that is not UTF-8
    b"\xdf\xff\xff\xff\xff",  # a map that claims 4 billion entries
    b"\xdd\xff\xff\xff\xff",  # an array that claims 4 billion items
]


# A mutation is planned with a fixed number of draws (a list of numbers, a hostile value, some
# bytes) and then applied to whatever the receiver expects next: the draws never depend on the
# receiver's state, so hypothesis can replay any case.
_plan = st.lists(st.integers(0, 2**31 - 1), min_size=12, max_size=12)


def _mutate_tree(tree: Any, plan: list[int], value: Any) -> Any:
    """`tree` (plain data) with one node, chosen by `plan`, replaced by `value` (or a key deleted)."""
    numbers = iter(plan)

    def walk(node: Any) -> Any:
        if next(numbers, 0) % 5 == 0 or not isinstance(node, (dict, list)) or not node:
            return value
        pick = next(numbers, 0)
        if isinstance(node, dict):
            key = sorted(node)[pick % len(node)]
            out = dict(node)
            if next(numbers, 0) % 10 == 0:
                del out[key]
            else:
                out[key] = walk(node[key])
            return out
        out = list(node)
        out[pick % len(node)] = walk(node[pick % len(node)])
        return out

    return walk(tree)


def _mutate_bytes(raw: bytes, plan: list[int], extra: bytes) -> bytes:
    kind = plan[0] % 4
    b = bytearray(raw)
    if kind == 0 and b:
        for k in range(1 + plan[1] % 4):
            b[plan[2 + k] % len(b)] ^= 1 << (plan[6 + k] % 8)
    elif kind == 1 and b:
        b = b[: plan[1] % len(b)]
    elif kind == 2:
        i = plan[1] % (len(b) + 1)
        b[i:i] = extra[:16]
    else:
        b += extra
    return bytes(b)


def _encode_tree(tree: Any) -> bytes:
    try:
        return msgspec.msgpack.encode(tree)
    except (OverflowError, TypeError, ValueError):
        return b"\xc1"


def message_bytes(valid: Callable[[st.DataObject], Any], data: st.DataObject) -> tuple[str, bytes]:
    """One hostile (or valid) message for a receiver whose next valid message `valid` builds."""
    kind = data.draw(st.sampled_from(["valid", "field", "field", "field", "bytes", "random", "tree", "handmade"]))
    if kind == "random":
        return kind, data.draw(st.binary(max_size=600))
    if kind == "tree":
        return kind, _encode_tree(data.draw(_trees))
    if kind == "handmade":
        return kind, data.draw(st.sampled_from(HANDMADE))
    base = valid(data)
    if kind == "valid":
        return kind, pack(base)
    if kind == "bytes":
        return kind, _mutate_bytes(pack(base), data.draw(_plan), data.draw(st.binary(min_size=1, max_size=64)))
    return kind, _encode_tree(_mutate_tree(msgspec.to_builtins(base), data.draw(_plan), data.draw(_hostile_value)))


# ---- the receivers -----------------------------------------------------------------------------
def _finite(obj: Any) -> None:
    path = non_finite_path(obj)
    assert path is None, f"a non-finite value got through at {path}"


def _walk(data: st.DataObject, limit: float) -> float:
    return data.draw(st.floats(-limit / 2, limit))


class Receiver:
    """One receive path: `feed(data)` hands it a message; it must never raise."""

    name = ""

    def __init__(self) -> None:
        self.rejections: Rejections | None = None
        self.accepted = 0

    def valid(self, data: st.DataObject) -> Any:
        raise NotImplementedError

    def feed(self, payload: bytes) -> None:
        raise NotImplementedError

    def payloads(self, data: st.DataObject) -> tuple[str, bytes]:
        return message_bytes(self.valid, data)

    def close(self) -> None:
        pass


class FieldServerCommands(Receiver):
    """`FieldServer._take_command`: an agent's command for the tick being collected."""

    name = "field-server: sim/<team>/<player>/command"

    def __init__(self) -> None:
        super().__init__()
        from field_server.server import FieldServer, ServerConfig

        self.server = FieldServer(FakeSession(), ServerConfig(match_id="fuzz"), _NullRecorder())
        self.server.rejections = self.rejections = _quiet("spl field-server")
        self.server.active = list(self.server.config.agents)
        self.key = self.server.keys.command("blue", 2)

    def valid(self, data: st.DataObject) -> CommandFrame:
        s = self.server
        joints = data.draw(st.booleans())
        cmd = MotionCommand(tick=s.tick, walk_vx=_walk(data, WALK_MAX_VX), walk_vy=_walk(data, WALK_MAX_VY) * 0.5,
                            walk_omega=_walk(data, WALK_MAX_OMEGA) * 0.5, joint_targets=[0.0] * len(JOINT_NAMES) if joints else [])
        return CommandFrame(tick=s.tick, command=cmd, team_sequence=s.team_sequences["blue-2"] + data.draw(st.integers(0, 1)))

    def feed(self, payload: bytes) -> None:
        decoded: dict[str, CommandFrame] = {}
        self.server._take_command(FakeSample(self.key, payload), decoded)
        for cf in decoded.values():
            _finite(cf)
            check_motion_command(cf.command)  # what reaches the physics is within the limits
            self.accepted += 1
            # the next tick: what the server does once every agent answered
            self.server.team_sequences["blue-2"] = cf.team_sequence
            self.server.command_ticks["blue-2"] = cf.tick
            self.server.tick += 1

    def close(self) -> None:
        self.server.close()


class FieldServerReplies(Receiver):
    """`FieldServer._decode_reply`: the game controller's answer to a clock frame."""

    name = "field-server: gc/reply"

    def __init__(self) -> None:
        super().__init__()
        from field_server.server import FieldServer, ServerConfig
        from gamecontroller.state_machine import GameController

        self.server = FieldServer(FakeSession(), ServerConfig(match_id="fuzz"), _NullRecorder())
        self.server.rejections = self.rejections = _quiet("spl field-server")
        self.gc = GameController()
        self.t = 0.0

    def valid(self, data: st.DataObject) -> ControllerReply:
        changed, placements = self.gc.step(self.t + 0.1, [])
        self.t += 0.1
        gc = self.gc
        return ControllerReply(tick=self.server.tick, sequence=gc.sequence, state=gc.state, placements=placements,
                               freeze_ball=gc.state.state != "playing", game_over=gc.game_over)

    def feed(self, payload: bytes) -> None:
        r = self.server._decode_reply(payload)
        if r is not None:
            _finite(r)
            self.accepted += 1
            self.server._apply_reply(r)

    def close(self) -> None:
        self.server.close()


class GameControllerClock(Receiver):
    """`ControllerNode.handle`: the field server's clock frame with the referee's events."""

    name = "gamecontroller: gc/clock"

    def __init__(self) -> None:
        super().__init__()
        from gamecontroller.process import ControllerNode
        from gamecontroller.state_machine import GameController, MatchRules
        from spl.bus import Keys

        self.node = ControllerNode(FakeSession(), Keys("fuzz"), GameController(MatchRules(half_seconds=30.0, ready_seconds=2.0)), _NullRecorder())
        self.node.rejections = self.rejections = _quiet("spl gamecontroller")

    def valid(self, data: st.DataObject) -> ClockFrame:
        tick = self.node.last_tick + 10 if self.node.last_tick >= 0 else 0
        t = tick * 0.01
        events = []
        if data.draw(st.booleans()):
            colour = data.draw(st.sampled_from(["yellow", "blue"]))
            events.append(RefereeEvent(kind="goal", goal_colour=colour, x=3100.0 if colour == "yellow" else -3100.0, y=0.0,
                                       last_touch_team="blue", last_touch_player=4, sim_time=t))
        return ClockFrame(tick=tick, sim_time=t, events=events)

    def feed(self, payload: bytes) -> None:
        if self.node.handle(payload):
            self.accepted += 1
            _finite(self.node.gc.state)


class _AgentReceiver(Receiver):
    def __init__(self) -> None:
        super().__init__()
        from agent.interfaces.simulator import SimulatorInterface, SimulatorLink
        from agent.memory.blocks import RobotIdentity
        from spl.bus import Keys

        self.rejections = _quiet("spl agent blue-2")
        self.keys = Keys("fuzz")
        self.link = SimulatorLink(FakeSession(), self.keys, RobotIdentity(team="blue", player=2), want_truth=True, rejections=self.rejections)
        self.memory: dict[type, Any] = {}
        runtime = type("Runtime", (), {"memory": type("Memory", (), {"set": lambda _, v: self.memory.__setitem__(type(v), v)})()})()
        self.interface = SimulatorInterface(runtime, self.link, mode="realtime")

    def close(self) -> None:
        self.link.close()


class AgentSensors(_AgentReceiver):
    """`SimulatorInterface._decode_frame`: the agent's sensor frame."""

    name = "agent: sim/<team>/<player>/sensors"

    def valid(self, data: st.DataObject) -> SensorFrame:
        last = self.interface.last_frame
        tick = self.interface.last_tick + data.draw(st.integers(1, 3))
        return SensorFrame(tick=tick, sim_time=tick * 0.01, sensors=SensorReadings(joint_angles=[0.1] * len(JOINT_NAMES)),
                           gc_sequence=last.gc_sequence if last else 0, team_sequences=list(last.team_sequences) if last else [0, 0, 0, 0])

    def feed(self, payload: bytes) -> None:
        frame = self.interface._decode_frame(payload)
        if frame is not None and frame.tick >= 0:
            _finite(frame)
            self.accepted += 1
            self.interface.last_tick, self.interface.last_frame = frame.tick, frame


class AgentTruth(_AgentReceiver):
    """`SimulatorInterface._take_truth` and `_truth_for`: the true world a camera renders from."""

    name = "agent: @truth/world"

    def __init__(self) -> None:
        super().__init__()
        from field_server.world import FieldWorld
        import numpy as np

        self.tick = 0
        world = FieldWorld(np.random.default_rng(0))
        for team in ("blue", "red"):
            for p in (1, 2, 3, 4):
                world.add_robot(team, p, -1000.0 * p, 300.0 * p * (1 if team == "blue" else -1), 0.0)
        self.template = world.truth()
        world.close()

    def valid(self, data: st.DataObject) -> TruthFrame:
        self.tick += data.draw(st.integers(0, 3))
        truth = msgspec.structs.replace(self.template, sim_time=self.tick * 0.01, ball_x=data.draw(st.floats(-3000, 3000)))
        return TruthFrame(tick=self.tick, truth=truth)

    def feed(self, payload: bytes) -> None:
        self.interface._take_truth(payload, self.tick)
        truth = self.interface._truth_for(self.tick)
        if truth is not None:
            _finite(truth)
            check_truth(truth)
            self.accepted += 1


class AgentGameState(_AgentReceiver):
    """`SimulatorLink._on_game_state` and `SimulatorInterface._game_state_for`: the referee's state."""

    name = "agent: gc/state"

    def __init__(self) -> None:
        super().__init__()
        from gamecontroller.state_machine import GameController, MatchRules

        self.gc = GameController(MatchRules(half_seconds=20.0, ready_seconds=1.0, set_seconds=1.0))
        self.packets = 0
        self.t = 0.0
        self.tick = 0

    def valid(self, data: st.DataObject) -> GameState:
        self.t += 0.1
        events = [RefereeEvent(kind="goal", goal_colour="yellow", x=3100.0, sim_time=self.t)] if data.draw(st.integers(0, 20)) == 0 else []
        self.gc.step(self.t, events)
        return self.gc.state

    def payloads(self, data: st.DataObject) -> tuple[str, bytes]:
        """The official packet (RGme), whole, with one field of its layout set to a hostile
        number, with bytes mutated, or random bytes."""
        from spl import gc_packet

        kind = data.draw(st.sampled_from(["valid", "field", "field", "field", "bytes", "random", "handmade"]))
        if kind == "random":
            return kind, data.draw(st.binary(max_size=600))
        if kind == "handmade":
            return kind, data.draw(st.sampled_from(HANDMADE))
        self.packets += 1
        gs = self.valid(data)
        if kind == "valid":
            return kind, gc_packet.encode_game_state(gs, self.packets)
        if kind == "bytes":
            return kind, _mutate_bytes(gc_packet.encode_game_state(gs, self.packets), data.draw(_plan), data.draw(st.binary(min_size=1, max_size=64)))
        packet = gc_packet.from_game_state(gs, self.packets)
        hostile = data.draw(st.one_of(st.integers(-2**40, 2**40), st.sampled_from([0, 1, 2, 3, 4, 5, 254, 255, 256, 65535, -1])))
        team = packet.teams[data.draw(st.integers(0, 1))]
        target = data.draw(st.sampled_from(["packet", "team", "player"]))
        if target == "packet":
            setattr(packet, data.draw(st.sampled_from([f.name for f in dataclasses.fields(packet) if f.name not in ("teams", "version")])), hostile)
        elif target == "team":
            setattr(team, data.draw(st.sampled_from([f.name for f in dataclasses.fields(team) if f.name != "players"])), hostile)
        else:
            player = team.players[data.draw(st.integers(0, len(team.players) - 1))]
            setattr(player, data.draw(st.sampled_from([f.name for f in dataclasses.fields(player)])), hostile)
        try:
            return kind, gc_packet.pack(packet)
        except (OverflowError, ValueError, TypeError, struct.error):
            return kind, b"\xc1"

    def feed(self, payload: bytes) -> None:
        self.tick += 10
        self.link._on_game_state(FakeSample(self.keys.game_state, payload))
        before = self.interface.game_state
        self.interface._game_state_for(self.link.latest_gc_seq, self.tick)
        gs = self.interface.game_state
        if gs is not before:
            _finite(gs)
            self.accepted += 1


class AgentTeamMessages(Receiver):
    """`TeamChannel` receive path: a teammate's message, through the radio and the decoder."""

    name = "agent: team/<team>/<player>"

    def __init__(self) -> None:
        super().__init__()
        from teamcomm.channel import TeamChannel

        self.rejections = _quiet("spl agent blue-1")
        self.channel = TeamChannel(FakeSession(), "fuzz", "blue", 1, rejections=self.rejections)
        self.key = self.channel.key.rsplit("/", 1)[0] + "/2"
        self.seq = 0
        self.tick = 0

    def valid(self, data: st.DataObject) -> bytes:
        from teamcomm.message import encode as encode_team

        self.tick += data.draw(st.integers(1, 20))
        self.seq += 1
        out = TeamMessageOut(x=data.draw(st.floats(-4000, 4000)), y=data.draw(st.floats(-3000, 3000)), ball_x=100.0, ball_y=0.0, ball_age=0.5)
        return encode_team(out, "blue", 2, self.seq, self.tick, self.tick * 0.01)

    def payloads(self, data: st.DataObject) -> tuple[str, bytes]:
        from teamcomm.message import pack_codes, unpack_codes, with_crc

        kind = data.draw(st.sampled_from(["valid", "codes", "codes", "flip", "cut", "random"]))
        if kind == "random":
            return kind, data.draw(st.binary(max_size=200))
        raw = self.valid(data)
        if kind == "valid":
            return kind, raw
        plan = data.draw(_plan)
        if kind == "flip":
            flipped = _mutate_bytes(raw, plan, data.draw(st.binary(min_size=1, max_size=64)))
            return kind, with_crc(flipped + b"\x00" * 4) if plan[11] % 2 else flipped
        if kind == "cut":
            return kind, raw[: plan[0] % (len(raw) + 1)]
        sections = unpack_codes(raw)
        s_index = plan[0] % len(sections)
        section, codes = sections[s_index]
        codes = list(codes)
        f_index = plan[1] % len(codes)
        codes[f_index] = plan[2] % (1 << section.fields[f_index].bits)
        sections[s_index] = (section, codes)
        return kind, pack_codes(sections)

    def feed(self, payload: bytes) -> None:
        self.channel._on_sample(FakeSample(self.key, payload))
        received, _ = self.channel.receive(self.tick + 5, (self.tick + 5) * 0.01)
        for m in received.messages:
            _finite(m)
            self.accepted += 1

    def close(self) -> None:
        self.channel.close()


class LauncherProgress(Receiver):
    """`Launcher._on_status` and `_on_game_state`: what the progress line shows."""

    name = "launcher: status, gc/state"

    def __init__(self) -> None:
        super().__init__()
        from tools.launcher import Launcher, parser

        self.launcher = Launcher(parser().parse_args([]))
        self.launcher.rejections = self.rejections = _quiet("spl match")
        self.tick = 0

    def valid(self, data: st.DataObject) -> Any:
        self.tick += 100
        if data.draw(st.booleans()):
            return MatchStatus(tick=self.tick, sim_time=self.tick * 0.01, wall_time=1.0)
        return GameState(teams=[TeamInfo(team="blue", goal_colour="blue"), TeamInfo(team="red", goal_colour="yellow")])

    def feed(self, payload: bytes) -> None:
        before = (self.launcher.status, self.launcher.game_state)
        self.launcher._on_status(FakeSample("spl/fuzz/status", payload))
        self.launcher._on_game_state(FakeSample("spl/fuzz/gc/state", payload))
        if (self.launcher.status, self.launcher.game_state) != before:
            self.accepted += 1
            self.launcher._progress() if self.launcher.status is not None else None


class LogDecoder(Receiver):
    """`spl.records.decode`: a JSON log message read back (any record type of the bus)."""

    name = "logs: JSON decode"
    TYPES = (SensorFrame, CommandFrame, TruthFrame, ClockFrame, ControllerReply, GameState)

    def __init__(self) -> None:
        super().__init__()
        self.rejections = _quiet("spl log")
        self.cls = SensorFrame

    def valid(self, data: st.DataObject) -> Any:
        self.cls = data.draw(st.sampled_from(self.TYPES))
        return self.cls()

    def payloads(self, data: st.DataObject) -> tuple[str, bytes]:
        kind = data.draw(st.sampled_from(["valid", "field", "bytes", "random", "handmade"]))
        base = self.valid(data)
        if kind == "random":
            return kind, data.draw(st.binary(max_size=400))
        if kind == "handmade":
            return kind, data.draw(st.sampled_from([b"[" * 100_000, b'{"tick":' + b"9" * 400 + b"}", b'{"tick":1e999}', b"\xff\xfe"]))
        if kind == "valid":
            return kind, encode(base)
        if kind == "bytes":
            return kind, _mutate_bytes(encode(base), data.draw(_plan), data.draw(st.binary(min_size=1, max_size=64)))
        tree = _mutate_tree(msgspec.to_builtins(base), data.draw(_plan), data.draw(_hostile_value))
        try:
            return kind, msgspec.json.encode(tree)
        except (TypeError, ValueError, OverflowError):
            return kind, b"{"

    def feed(self, payload: bytes) -> None:
        try:
            decode(self.cls, payload)
            self.accepted += 1
        except RecordError as exc:
            self.rejections.refuse("log", exc, payload)


RECEIVERS: dict[str, Callable[[], Receiver]] = {
    "field_server_commands": FieldServerCommands,
    "field_server_replies": FieldServerReplies,
    "gamecontroller_clock": GameControllerClock,
    "agent_sensors": AgentSensors,
    "agent_truth": AgentTruth,
    "agent_game_state": AgentGameState,
    "agent_team_messages": AgentTeamMessages,
    "launcher_progress": LauncherProgress,
    "log_decoder": LogDecoder,
}


def fuzz(name: str, examples: int, seed: int | None = 0) -> dict[str, Any]:
    """Run `examples` hypothesis cases against one receiver; its figures (raises on a failure)."""
    receiver = RECEIVERS[name]()
    kinds: Counter[str] = Counter()
    elapsed = [0.0]

    @settings(max_examples=examples, deadline=None, database=None, derandomize=seed is not None,
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def case(data: st.DataObject) -> None:
        kind, payload = receiver.payloads(data)
        kinds[kind] += 1
        t0 = time.perf_counter()
        receiver.feed(payload)
        elapsed[0] += time.perf_counter() - t0

    try:
        case()
    finally:
        receiver.close()
    cases = sum(kinds.values())
    refusals = receiver.rejections.summary() if receiver.rejections else {"total": 0, "by_key": {}}
    reasons: Counter[str] = Counter()
    for per_key in refusals["by_key"].values():
        reasons.update(per_key)
    return {"receiver": receiver.name, "cases": cases, "accepted": receiver.accepted, "refused": refusals["total"],
            "refused_by_reason": dict(sorted(reasons.items())), "cases_by_kind": dict(sorted(kinds.items())),
            "us_per_case": round(elapsed[0] / max(1, cases) * 1e6, 1)}


def command(argv: list[str]) -> int:
    p = ArgumentParser(prog="spl fuzz", description="Hostile input against every receive path of every process (hypothesis).")
    p.add_argument("--examples", type=positive_int, default=10_000, help="cases per receiver (default 10 000)")
    p.add_argument("--only", choices=sorted(RECEIVERS), action="append", help="fuzz only these receivers (repeatable)")
    args = p.parse_args(argv)
    out: dict[str, Any] = {}
    t0 = time.monotonic()
    for name in args.only or RECEIVERS:
        out[name] = fuzz(name, args.examples)
    out["wall_seconds"] = round(time.monotonic() - t0, 1)
    print(json.dumps(out, indent=1))
    return 0


__all__ = ["command", "fuzz", "RECEIVERS", "FakeSession", "FakeSample"]
