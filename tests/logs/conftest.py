"""A real agent log for the log tests: an oracle agent run tick by tick, logged as in a match."""

import pytest

from agent.config import AgentConfig
from agent.interfaces.log_view import AgentLog, LogPolicy
from agent.memory.blocks import FrameInfo, GameState, GroundTruth, RobotIdentity, RobotState, SensorReadings, TeamInfo, TeamMessagesIn
from agent.runtime import AgentRuntime
from logs.recorder import Recorder
from spl.rules import initial_position


def record_agent_log(path: str, ticks: int, chunk_size: int | None = None, held: bool = False, closing_write: bool = False) -> int:
    """Runs blue-3 (oracle percepts, simple world model) for `ticks` 10 ms ticks and logs it to
    `path`; with `held`, each tick's writes are held while it runs and released after it (as a match
    agent does while it answers); with `closing_write`, one more reading is written just before the
    log closes (held, when `held`). Returns the number of messages written."""
    identity = RobotIdentity(team="blue", player=3, team_number=1)
    options = {"chunk_size": chunk_size} if chunk_size else {}
    rec = Recorder(path, prefix="/blue/3", **options,
                   metadata={"team": "blue", "player": 3, "seed": 1, "perception": "oracle", "world_model": "simple", "motion": "engine"})
    sink = AgentLog(rec, identity, LogPolicy())
    runtime = AgentRuntime(identity, AgentConfig(perception="oracle", world_model="simple"), seed=1, recorder=sink)
    robots = [RobotState(team=t, player=p, x=x * 0.5, y=y * 0.5, theta=th)
              for t, s in (("blue", 1), ("red", -1)) for p in (1, 2, 3, 4) for x, y, th in [initial_position(p, s)]]
    mem = runtime.memory
    mem.set(GameState(state="playing", kicking_team="blue", secs_remaining=500.0, sequence=3,
                      teams=[TeamInfo(team="blue", team_number=1, goal_colour="blue", penalties=[0] * 4, secs_till_unpenalised=[0] * 4),
                             TeamInfo(team="red", team_number=2, goal_colour="yellow", penalties=[0] * 4, secs_till_unpenalised=[0] * 4)]))
    for tick in range(ticks):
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
    if closing_write:
        if held:
            sink.hold()  # what is held when the log closes is written too
        sink.write("/SensorReadings", SensorReadings(odometry_x=-1.0), ticks * 0.01)
    sink.close()
    return rec.messages


@pytest.fixture(scope="session")
def agent_log():
    """`record_agent_log`, for the tests and their fixtures."""
    return record_agent_log
