"""The report's task hierarchy and the baseline behaviour built from it (report section 7)."""

import math

import numpy as np
import pytest

from agent.behaviour.basic_soccer import BasicSoccerBehaviour
from agent.behaviour.task import Context, Task
from agent.memory import Memory
from agent.memory.blocks import (
    BallModel,
    BehaviourTrace,
    FrameInfo,
    GameState,
    MotionRequest,
    RobotIdentity,
    RobotPose,
    SensorReadings,
    TeamInfo,
)
from spl.geometry import to_relative
from spl.rules import attack_sign, ready_position


class Counter(Task):
    def step(self, ctx):
        ctx.calls.append((self.name, self.params.get("n"), self.frames))


class Parent(Task):
    """Returns a sub-task only on the frames listed in `switch_on`."""

    def step(self, ctx):
        return ctx.plan.get(self.frames)


def run_parent(plan: dict, frames: int) -> list:
    parent = Parent()
    calls: list = []
    for _ in range(frames):
        parent.run(Context(plan=plan, calls=calls))
    return calls


def test_a_task_keeps_running_its_subtask_until_it_returns_another():
    calls = run_parent({1: Counter(n=1), 4: Counter(n=2)}, 6)
    assert [c[1] for c in calls] == [1, 1, 1, 2, 2, 2]
    # the first sub-task ran three frames in a row, then the new one started from frame 1
    assert [c[2] for c in calls] == [1, 2, 3, 1, 2, 3]


def test_returning_an_equal_subtask_keeps_its_state():
    calls = run_parent({1: Counter(n=1), 2: Counter(n=1), 3: Counter(n=1)}, 4)
    assert [c[2] for c in calls] == [1, 2, 3, 4]  # not restarted by an identical request


def test_the_trace_shows_the_tree_with_state_variables():
    parent = Parent()
    ctx = Context(plan={1: Counter(n=7)}, calls=[])
    parent.run(ctx)
    assert ctx.trace == ["Parent (frames=1)", "  Counter (n=7, frames=1)"]


class Phased(Task):
    """Shows its own state instead of the default one."""

    def state_vars(self):
        return {"phase": "align", "frames": self.frames}


def test_trace_lines_keep_the_format_over_frames_and_depths():
    """The default state's line (parameters, then the frame count) is the same whether a task runs
    for the first time, again, or at another depth; a task with its own state shows that."""
    task = Counter(x=1234.5678, y=-0.000123, mode="ready", n=3)
    plain, phased = Counter(), Phased(x=1.5)
    ctx = Context(calls=[])
    for depth in (0, 0, 2, 1):
        for t in (task, plain, phased):
            t.run(ctx, depth)
    pad = {0: "", 1: "  ", 2: "    "}
    expected = []
    for frame, depth in enumerate((0, 0, 2, 1), start=1):
        expected += [f"{pad[depth]}Counter (x=1.23e+03, y=-0.000123, mode=ready, n=3, frames={frame})",
                     f"{pad[depth]}Counter (frames={frame})",
                     f"{pad[depth]}Phased (phase=align, frames={frame})"]
    assert ctx.trace == expected


def memory_for(state: str, team: str = "blue", player: int = 4, pose=(0.0, 0.0, 0.0), ball=None,
               kicking: str = "blue", penalized: bool = False) -> Memory:
    m = Memory()
    m.set(FrameInfo(tick=100, sim_time=1.0, camera_frame=True, camera_index=30))
    m.set(RobotIdentity(team=team, player=player))
    penalties = [0, 0, 0, 0]
    if penalized:
        penalties[player - 1] = 2
    teams = [TeamInfo(team="blue", goal_colour="blue", penalties=penalties if team == "blue" else [0] * 4),
             TeamInfo(team="red", goal_colour="yellow", penalties=penalties if team == "red" else [0] * 4)]
    m.set(GameState(state=state, kicking_team=kicking, teams=teams))
    x, y, th = pose
    m.set(RobotPose(x=x, y=y, theta=th, valid=True))
    if ball is None:
        m.set(BallModel(valid=False))
    else:
        rx, ry = to_relative(pose, *ball)
        m.set(BallModel(x=ball[0], y=ball[1], rel_x=rx, rel_y=ry, age=0.1, valid=True))
    m.set(SensorReadings())
    return m


def behaviour(m: Memory) -> BasicSoccerBehaviour:
    return BasicSoccerBehaviour(m, np.random.default_rng(0))


@pytest.mark.parametrize("team, player, kicking", [("blue", 1, "blue"), ("blue", 4, "blue"), ("red", 4, "blue"), ("red", 2, "red")])
def test_ready_walks_to_the_legal_kickoff_position(team, player, kicking):
    m = memory_for("ready", team=team, player=player, kicking=kicking, pose=(0.0, 2000.0, 0.0))
    b = behaviour(m)
    b.update()
    gs = m.get(GameState)
    target = ready_position(player, kicking == team, attack_sign(gs, team))
    trace = m.get(BehaviourTrace).lines
    assert any(line.strip().startswith("GoToPosition") and f"x={target[0]:.3g}" in line for line in trace), trace
    req = m.get(MotionRequest)
    # the walk points at the target (robot frame: the target lies ahead-right/left as computed)
    rx, ry = to_relative((0.0, 2000.0, 0.0), target[0], target[1])
    assert not req.stand
    assert math.copysign(1.0, req.walk_vy) == math.copysign(1.0, ry)


def test_at_its_kickoff_position_a_robot_stands():
    target = ready_position(2, True, 1)
    m = memory_for("ready", team="blue", player=2, kicking="blue", pose=target)
    behaviour(m).update()
    assert m.get(MotionRequest).stand


def test_head_and_body_tasks_run_in_parallel():
    m = memory_for("playing", player=4, pose=(0.0, 0.0, 0.0), ball=(1500.0, 300.0))
    behaviour(m).update()
    lines = m.get(BehaviourTrace).lines
    roots = [line for line in lines if not line.startswith(" ")]
    assert [r.split(" ")[0] for r in roots] == ["PlaySoccer", "Head"]
    assert any("ApproachAndKick" in line for line in lines)
    assert any("TrackBall" in line for line in lines)
    req = m.get(MotionRequest)
    assert req.head_yaw == pytest.approx(math.atan2(300.0, 1500.0), abs=1e-6)
    assert req.walk_vx > 0.0  # the body walks to the ball while the head looks at it


def test_without_a_ball_the_striker_searches_and_the_head_scans():
    m = memory_for("playing", player=4)
    behaviour(m).update()
    lines = m.get(BehaviourTrace).lines
    assert any("SearchBall" in line for line in lines) and any("HeadScan" in line for line in lines)
    assert m.get(MotionRequest).walk_omega > 0.0


def test_a_penalized_robot_stands_still():
    m = memory_for("playing", player=3, ball=(500.0, 0.0), penalized=True)
    behaviour(m).update()
    req = m.get(MotionRequest)
    assert req.stand and req.walk_vx == 0.0 and not req.kick
    assert any("Stand (mode=penalized" in line for line in m.get(BehaviourTrace).lines)
