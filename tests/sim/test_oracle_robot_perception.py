"""The oracle's robot percepts alone (`OracleRobotPerception`): what ground-truth headless games provide."""

import math

import numpy as np
import pytest

from agent.memory import Memory
from agent.memory.blocks import FrameInfo, GroundTruth, MotionCommand, RobotIdentity, RobotPercept, SensorReadings
from agent.perception.oracle import OracleParams, OraclePerception, OracleRobotParams, OracleRobotPerception
from spl.messages import RobotState
from spl.nao import JOINT_INDEX, JOINT_NAMES
from tools.sim.game import GameSettings, HeadlessGame, default_config
from tools.sim.params import agent_config


def _frame(g: np.random.Generator):
    robots = [RobotState(team=t, player=k, x=float(g.uniform(-4500, 4500)), y=float(g.uniform(-3000, 3000)),
                         theta=float(g.uniform(-math.pi, math.pi)), active=bool(g.random() > 0.1))
              for t in ("blue", "red") for k in (1, 2, 3, 4)]
    q = [0.0] * len(JOINT_NAMES)
    q[JOINT_INDEX["HeadYaw"]] = float(g.uniform(-1.5, 1.5))
    q[JOINT_INDEX["HeadPitch"]] = float(g.uniform(-0.5, 0.5))
    return (GroundTruth(ball_x=float(g.uniform(-4500, 4500)), robots=robots), RobotIdentity(team="blue", player=int(g.integers(1, 5))),
            SensorReadings(joint_angles=q, torso_height=320.0), MotionCommand(camera="bottom" if g.random() < 0.3 else "top"), FrameInfo())


def test_it_sees_the_robots_the_full_oracle_sees():
    # with every robot in view recognised and no noise both draw nothing random: the same robots, the same positions
    exact = dict(robot_rate=1.0, distance_noise=0.0, distance_noise_min=0.0, bearing_noise=0.0)
    full_mem, robots_mem = Memory(), Memory()
    full = OraclePerception(full_mem, np.random.default_rng(1), OracleParams(ball_rate=0.0, post_rate=0.0, intersection_rate=0.0,
                                                                            line_rate=0.0, circle_rate=0.0, **exact))
    robots_only = OracleRobotPerception(robots_mem, np.random.default_rng(2), OracleRobotParams(**exact))
    g = np.random.default_rng(3)
    seen = 0
    for _ in range(500):
        blocks = _frame(g)
        for mem in (full_mem, robots_mem):
            for b in blocks:
                mem.set(b)
        full.update()
        robots_only.update()
        a, b = full_mem.get(RobotPercept).robots, robots_mem.get(RobotPercept).robots
        assert [(r.team, r.rel_x, r.rel_y) for r in a] == [(r.team, r.rel_x, r.rel_y) for r in b]
        seen += len(a)
    assert seen > 100  # the frames do show robots


def test_its_parameters_are_the_oracles_robot_and_noise_parameters():
    full, robots = OracleParams(), OracleRobotParams()
    for name in OracleRobotParams.__struct_fields__:
        assert getattr(robots, name) == getattr(full, name)


@pytest.mark.parametrize("behaviour,expected", [("soccer", True), ("basic", False)])
def test_ground_truth_games_run_it_only_where_a_module_reads_robot_percepts(behaviour, expected):
    cfg = agent_config(default_config("ground_truth"), {"team_config": None, "params": []}, behaviour)
    game = HeadlessGame(GameSettings(seed=1, half_seconds=5.0, halves=1, ready_seconds=1.0, blue=cfg, red=cfg))
    names = game.robots[0].interface.runtime.module_names()
    assert ("OracleRobotPerception" in names) is expected
    assert "OraclePerception" not in names  # no module reads the ball, goal or field-feature percepts
    # the oracle's full percepts stay with the filters that read them
    simple = HeadlessGame(GameSettings(seed=1, half_seconds=5.0, halves=1, ready_seconds=1.0, world_model="simple"))
    assert "OraclePerception" in simple.robots[0].interface.runtime.module_names()
