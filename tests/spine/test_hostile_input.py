"""Hostile input at every process boundary: refused, counted, never obeyed, and the process goes on.

The fuzz cases run each process's real receive code (on a stand-in session) with hypothesis;
`SPL_FUZZ_EXAMPLES` sets the cases per receiver (default 150 here; `spl fuzz` runs 10 000).
The named attacks are the ones a hostile tester used on the plain bus.
"""

from __future__ import annotations

import io
import math
import os

import msgspec
import pytest

from tools.fuzz import RECEIVERS, FakeSample, FakeSession, fuzz
from spl.intake import Rejections
from spl.messages import GameState, MotionCommand, TeamMessageOut
from spl.protocol import ClockFrame, CommandFrame, ControllerReply, RefereeEvent, SensorFrame
from spl.records import RecordError, pack, unpack

EXAMPLES = int(os.environ.get("SPL_FUZZ_EXAMPLES", "150"))


class Sink:
    def __init__(self):
        self.written = []

    def write(self, topic, obj, sim_time):
        self.written.append((topic, obj, sim_time))


# ---- fuzz ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(RECEIVERS))
def test_no_hostile_message_escapes_a_receiver(name):
    figures = fuzz(name, EXAMPLES)
    assert figures["cases"] == EXAMPLES
    # the property (never raises, accepts only finite, plausible messages) held for every case;
    # valid messages got through and hostile ones were refused
    assert figures["accepted"] > 0
    assert figures["refused"] > 0 and figures["refused_by_reason"]


# ---- the decoder -------------------------------------------------------------------------------
@pytest.mark.parametrize("data", [
    b"\x91" * 100_000 + b"\xc0",
    b"\x81\xa4tick\xcf" + b"\xff" * 8,
    b"\x81\xa4tick\xc7\x01\x05x",
    b"\xdf\xff\xff\xff\xff",
    b"",
])
def test_malformed_bytes_give_only_a_record_error(data):
    for cls in (SensorFrame, CommandFrame, ClockFrame, ControllerReply, GameState):
        if b"tick" in data and cls is GameState:
            continue  # a field it does not have is skipped
        with pytest.raises(RecordError) as err:
            unpack(cls, data)
        assert err.value.reason == "malformed"


def test_refusals_are_counted_per_key_and_reason_and_the_first_few_logged_verbatim():
    sink, stream = Sink(), io.StringIO()
    r = Rejections("spl test", sink=sink, stream=stream, verbatim=3)
    for i in range(10):
        r.refuse("spl/m/gc/state", RecordError("bad", "jump"), bytes([i]) * 10)
    r.refuse("spl/m/gc/state", "malformed", b"\x00")
    r.refuse("spl/m/gc/clock", "malformed", b"\x01")
    assert r.summary() == {"total": 12, "by_key": {"spl/m/gc/clock": {"malformed": 1}, "spl/m/gc/state": {"jump": 10, "malformed": 1}}}
    logged = [rec for topic, rec, _ in sink.written if topic == "/rejected"]
    assert [(x.key, x.reason, x.count) for x in logged] == [("spl/m/gc/state", "jump", 1), ("spl/m/gc/state", "jump", 2),
                                                            ("spl/m/gc/state", "jump", 3), ("spl/m/gc/state", "malformed", 1),
                                                            ("spl/m/gc/clock", "malformed", 1)]
    assert logged[1].data == bytes([1]) * 10
    assert len(stream.getvalue().splitlines()) == 5 and "0101010101" in stream.getvalue()


# ---- the field server --------------------------------------------------------------------------
@pytest.fixture
def server():
    from field_server.server import FieldServer, ServerConfig

    s = FieldServer(FakeSession(), ServerConfig(match_id="t"), Sink())
    s.rejections = Rejections("spl field-server", stream=io.StringIO())
    s.active = list(s.config.agents)
    yield s
    s.close()


def command_sample(server, cf, robot=("blue", 2)):
    return FakeSample(server.keys.command(*robot), pack(cf))


def test_a_nan_walk_command_never_reaches_the_physics(server):
    decoded = {}
    bad = CommandFrame(tick=0, command=MotionCommand(tick=0, walk_vx=math.nan, walk_omega=math.inf), team_sequence=0)
    server._take_command(command_sample(server, bad), decoded)
    assert server.rejections.count(reason="non_finite") == 1
    # the agent answered the tick (lockstep goes on), with a command the robot does not obey: it stands
    stand = decoded["blue-2"].command
    assert (stand.walk_vx, stand.walk_vy, stand.walk_omega, stand.joint_targets) == (0.0, 0.0, 0.0, [])
    c = stand
    server.world.set_command("blue-2", c.walk_vx, c.walk_vy, c.walk_omega, None, c.kick_active)
    for _ in range(50):
        server.world.step()
    assert all(math.isfinite(v) for v in server.world.robot_pose("blue-2"))


def test_commands_beyond_the_limits_and_team_sequence_jumps_are_refused(server):
    decoded = {}
    fast = CommandFrame(tick=0, command=MotionCommand(walk_vx=5000.0))
    server._take_command(command_sample(server, fast), decoded)
    assert server.rejections.count(reason="out_of_range") == 1 and decoded["blue-2"].command.walk_vx == 0.0
    decoded = {}
    jump = CommandFrame(tick=0, command=MotionCommand(walk_vx=100.0), team_sequence=10**9)
    server._take_command(command_sample(server, jump, ("red", 3)), decoded)
    assert server.rejections.count(reason="jump") == 1
    assert decoded["red-3"].team_sequence == 0  # the teammates are never told to wait for message 10^9
    ok = CommandFrame(tick=0, command=MotionCommand(walk_vx=150.0), team_sequence=1)
    decoded = {}
    server._take_command(command_sample(server, ok, ("red", 3)), decoded)
    assert decoded["red-3"].command.walk_vx == 150.0 and decoded["red-3"].team_sequence == 1
    # a command for another tick, or for a robot not in the match, is refused too
    server._take_command(command_sample(server, CommandFrame(tick=7)), {})
    server._take_command(FakeSample("spl/t/sim/green/9/command", pack(CommandFrame(tick=0))), {})
    assert server.rejections.count(reason="out_of_order") == 1 and server.rejections.count(reason="unknown_key") == 1


def test_implausible_controller_replies_are_refused(server):
    from gamecontroller.state_machine import GameController

    gc = GameController()
    real = ControllerReply(tick=0, sequence=0, state=gc.state, freeze_ball=True)
    assert server._decode_reply(pack(real)) is not None
    server._apply_reply(real)
    over = msgspec.structs.replace(real, game_over=True)
    forged = msgspec.structs.replace(gc.state, state="finished", sequence=1)
    forged.teams = [msgspec.structs.replace(t, score=9 if t.team == "blue" else 0) for t in forged.teams]
    for bad in (over, ControllerReply(tick=0, sequence=1, state=forged, freeze_ball=True, game_over=True)):
        assert server._decode_reply(pack(bad)) is None
    assert server.rejections.count() == 2 and not server.game_over


# ---- the game controller -----------------------------------------------------------------------
@pytest.fixture
def node():
    from gamecontroller.process import ControllerNode
    from gamecontroller.state_machine import GameController, MatchRules
    from spl.bus import Keys

    n = ControllerNode(FakeSession(), Keys("t"), GameController(MatchRules(half_seconds=60.0, ready_seconds=1.0, set_seconds=1.0)), Sink())
    n.rejections = Rejections("spl gamecontroller", stream=io.StringIO())
    return n


def play(node, until_tick):
    t = node.last_tick + 10 if node.last_tick >= 0 else 0
    while t <= until_tick:
        assert node.handle(pack(ClockFrame(tick=t, sim_time=t * 0.01)))
        t += 10


def test_clock_frames_out_of_order_or_leaping_ahead_are_refused(node):
    play(node, 400)
    assert node.gc.state.state == "playing"
    for bad in (ClockFrame(tick=410, sim_time=10_000.0), ClockFrame(tick=100_000, sim_time=1000.0), ClockFrame(tick=400, sim_time=4.0),
                ClockFrame(tick=-5, sim_time=0.0)):
        assert not node.handle(pack(bad))
    assert node.gc.state.state == "playing" and not node.gc.game_over  # the time jump did not end the match
    reasons = node.rejections.summary()["by_key"]["spl/t/gc/clock"]
    assert reasons == {"implausible": 1, "jump": 1, "out_of_order": 1, "out_of_range": 1}
    play(node, 450)  # the real frames go on being answered


def test_a_goal_the_ball_never_reached_is_refused(node):
    play(node, 400)
    fake = RefereeEvent(kind="goal", goal_colour="yellow", x=0.0, y=0.0, last_touch_team="blue", sim_time=4.1)
    assert not node.handle(pack(ClockFrame(tick=410, sim_time=4.1, events=[fake])))
    assert node.gc.score() == {"blue": 0, "red": 0}
    real = RefereeEvent(kind="goal", goal_colour="yellow", x=3150.0, y=100.0, last_touch_team="blue", last_touch_player=4, sim_time=4.1)
    assert node.handle(pack(ClockFrame(tick=410, sim_time=4.1, events=[real])))
    assert node.gc.score() == {"blue": 1, "red": 0}


# ---- an agent ----------------------------------------------------------------------------------
@pytest.fixture
def agent():
    from tools.fuzz import AgentGameState

    a = AgentGameState()
    a.interface.mode = "lockstep"
    yield a
    a.close()


def test_a_forged_game_state_is_refused_and_the_real_one_used(agent):
    from gamecontroller.state_machine import GameController, MatchRules
    from spl.gc_packet import encode_game_state

    gc = GameController(MatchRules(half_seconds=20.0, ready_seconds=1.0, set_seconds=1.0))
    link, iface = agent.link, agent.interface
    key = agent.keys.game_state
    link._on_game_state(FakeSample(key, encode_game_state(gc.state, 1)))
    iface._game_state_for(1, 0)
    assert iface.game_state.state == "initial" and iface.game_state.sequence == 1
    t = 0.0
    while gc.state.state != "ready":
        t += 0.1
        gc.step(t, [])
    # "finished, blue 9:0" under the next packet number arrives first, then the real state
    forged = msgspec.structs.replace(gc.state, state="finished")
    forged.teams = [msgspec.structs.replace(x, score=9 if x.team == "blue" else 0) for x in gc.state.teams]
    link._on_game_state(FakeSample(key, encode_game_state(forged, 2)))
    link._on_game_state(FakeSample(key, encode_game_state(gc.state, 2)))
    iface._game_state_for(2, 110)
    assert iface.game_state.state == "ready" and iface.game_state.team_info("blue").score == 0
    assert link.rejections.count() == link.rejections.count(reason="jump") == 1  # nine goals in one state change
    # a flood of packets under one number is not kept
    for score in range(1, 6):
        flood = msgspec.structs.replace(gc.state, teams=[msgspec.structs.replace(x, score=score) for x in gc.state.teams])
        link._on_game_state(FakeSample(key, encode_game_state(flood, 3)))
    assert link.rejections.count(reason="flood") == 1 and len(link.game_states[3]) == 4
    # nor what is no packet at all
    link._on_game_state(FakeSample(key, pack(gc.state)))
    assert link.rejections.count(reason="malformed") == 1


def test_sensor_frames_that_go_back_or_leap_ahead_are_refused():
    from tools.fuzz import AgentSensors

    a = AgentSensors()
    a.interface.mode = "lockstep"
    try:
        iface = a.interface
        for tick in range(3):
            a.feed(pack(SensorFrame(tick=tick, sim_time=tick * 0.01, team_sequences=[0, 0, 0, 0])))
        for bad in (SensorFrame(tick=1, sim_time=0.01), SensorFrame(tick=900, sim_time=9.0),
                    SensorFrame(tick=3, sim_time=0.03, team_sequences=[0, 10**9, 0, 0]), SensorFrame(tick=3, sim_time=5.0),
                    SensorFrame(tick=3, sim_time=0.03, gc_sequence=40)):
            assert iface._decode_frame(pack(bad)) is None
        assert iface.last_tick == 2
        assert a.rejections.summary()["by_key"]["spl/fuzz/sim/blue/2/sensors"] == {"implausible": 1, "jump": 3, "out_of_order": 1}
    finally:
        a.close()


def test_a_stop_frame_while_the_field_server_stays_is_refused():
    from agent.interfaces.simulator import STOP_TICK
    from tools.fuzz import AgentSensors
    import agent.interfaces.simulator as sim

    a = AgentSensors()
    try:
        a.link.server_seen = a.link.server_alive = True
        old, sim.STOP_CONFIRM_SECONDS = sim.STOP_CONFIRM_SECONDS, 0.05
        try:
            assert not a.interface._stop_confirmed()
            a.link.server_alive = False
            assert a.interface._stop_confirmed()
        finally:
            sim.STOP_CONFIRM_SECONDS = old
        assert a.rejections.count(reason="implausible") == 1
        assert unpack(SensorFrame, pack(SensorFrame(tick=STOP_TICK))).tick == STOP_TICK
    finally:
        a.close()


def test_a_forged_team_sequence_of_two_to_the_32_does_not_silence_a_teammate():
    from teamcomm.channel import TeamChannel
    from teamcomm.message import encode

    ch = TeamChannel(FakeSession(), "t", "blue", 1, rejections=Rejections("spl agent", stream=io.StringIO()))
    key = "spl/t/team/blue/2"
    out = TeamMessageOut(x=100.0, y=0.0)
    ch._on_sample(FakeSample(key, encode(out, "blue", 2, 1, 10, 0.10)))
    ch._on_sample(FakeSample(key, encode(out, "blue", 2, 2**32 - 1, 12, 0.12)))
    ch._on_sample(FakeSample(key, encode(out, "blue", 2, 5, 10**6, 10**6 / 100)))  # sent hours ahead
    delivered = 0
    for i in range(2, 87):
        tick = 10 + 10 * i
        ch._on_sample(FakeSample(key, encode(out, "blue", 2, i, tick, tick / 100)))
        received, _ = ch.receive(tick + 5, (tick + 5) / 100)
        delivered += len(received.messages)
    assert delivered == 86  # the first and all 85 after the forgery
    assert ch.rejections.summary()["by_key"][key] == {"future_tick": 1, "sequence_jump": 1}
    ch.close()
