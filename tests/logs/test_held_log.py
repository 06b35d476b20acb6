"""A tick's log held while the agent answers and written afterwards is the same log."""

from __future__ import annotations

from mcap.reader import make_reader

from agent.config import AgentConfig
from agent.interfaces.log_view import AgentLog, LogPolicy
from agent.memory.blocks import FrameInfo, GameState, GroundTruth, RobotIdentity, RobotState, SensorReadings, TeamInfo, TeamMessagesIn
from agent.runtime import AgentRuntime
from logs.recorder import Recorder
from spl.rules import initial_position

TICKS = 300


def _run(path: str, held: bool) -> None:
    identity = RobotIdentity(team="blue", player=3, team_number=1)
    rec = Recorder(path, prefix="/blue/3", metadata={"team": "blue", "player": 3, "seed": 1})
    sink = AgentLog(rec, identity, LogPolicy())
    runtime = AgentRuntime(identity, AgentConfig(perception="oracle", world_model="simple"), seed=1, recorder=sink)
    robots = [RobotState(team=t, player=p, x=x * 0.5, y=y * 0.5, theta=th)
              for t, s in (("blue", 1), ("red", -1)) for p in (1, 2, 3, 4) for x, y, th in [initial_position(p, s)]]
    mem = runtime.memory
    mem.set(GameState(state="playing", kicking_team="blue", secs_remaining=500.0, sequence=3,
                      teams=[TeamInfo(team="blue", team_number=1, goal_colour="blue", penalties=[0] * 4, secs_till_unpenalised=[0] * 4),
                             TeamInfo(team="red", team_number=2, goal_colour="yellow", penalties=[0] * 4, secs_till_unpenalised=[0] * 4)]))
    for tick in range(TICKS):
        if held:
            sink.hold()
        t = tick * 0.01
        index = tick * 3 // 10
        camera = tick == 0 or index != (tick - 1) * 3 // 10
        mem.set(FrameInfo(tick=tick, sim_time=t, camera_frame=camera, camera_index=index))
        mem.set(SensorReadings(odometry_x=tick * 1.5, joint_angles=[0.001 * tick] * 26))
        if camera:
            mem.set(TeamMessagesIn())
            mem.set(GroundTruth(sim_time=t, ball_x=300.0 - tick, ball_y=150.0, ball_vx=-100.0, robots=robots))
        runtime.step()
        sink.frame_done(mem)
        if held:
            sink.release()
    if held:
        sink.hold()  # what is held when the log closes is written too
        sink.write("/SensorReadings", SensorReadings(odometry_x=-1.0), TICKS * 0.01)
    else:
        sink.write("/SensorReadings", SensorReadings(odometry_x=-1.0), TICKS * 0.01)
    sink.close()


def _messages(path: str) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as fh:
        return [(ch.topic, m.log_time, bytes(m.data)) for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]


def test_held_writes_make_the_same_log(tmp_path):
    plain, held = str(tmp_path / "plain.mcap"), str(tmp_path / "held.mcap")
    _run(plain, held=False)
    _run(held, held=True)
    a, b = _messages(plain), _messages(held)
    assert len(a) > TICKS
    assert a == b
