"""The localization module: graph, game-state beliefs, kick trigger, determinism."""

import math

import numpy as np

from agent.framework.scheduler import select_modules
from agent.localization.module import MultiModelLocalization
from agent.memory import Memory
from agent.memory.blocks import (
    BallModel,
    BallPercept,
    FieldFeaturePercept,
    FrameInfo,
    GameState,
    GoalPercept,
    MotionRequest,
    OpponentModel,
    RobotIdentity,
    RobotPercept,
    RobotPose,
    SensorReadings,
    TeamInfo,
    TeamMessagesIn,
)
from agent.memory.localization_blocks import LocalizationModels
from agent.opponents.module import OpponentTracker
from spl.records import decode, encode

INTERFACE = (FrameInfo, SensorReadings, GameState, RobotIdentity, TeamMessagesIn, BallPercept, GoalPercept, FieldFeaturePercept, RobotPercept, MotionRequest)


def gs(state, penalty=0):
    return GameState(state=state, kicking_team="blue", teams=[TeamInfo(team="blue", goal_colour="blue", penalties=[0, penalty, 0, 0, 0]), TeamInfo(team="red", goal_colour="yellow")])


def memory(state="initial", penalty=0):
    m = Memory()
    m.set(RobotIdentity(team="blue", player=2))
    m.set(FrameInfo(sim_time=0.0, camera_frame=True))
    m.set(SensorReadings())
    m.set(gs(state, penalty))
    for b in (BallPercept(), GoalPercept(), FieldFeaturePercept(), RobotPercept(), TeamMessagesIn(), MotionRequest()):
        m.set(b)
    return m


def step(m, mod, t, **sensors):
    m.set(FrameInfo(sim_time=t, camera_frame=True))
    m.set(SensorReadings(**sensors))
    mod.update()


def test_module_graph_orders_localization_before_opponents():
    order = select_modules([OpponentTracker, MultiModelLocalization], INTERFACE, [RobotPose, OpponentModel])
    assert order == [MultiModelLocalization, OpponentTracker]


def test_initial_belief_in_set_is_the_kickoff_position():
    m = memory("set")
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    pose = m.get(RobotPose)
    assert (round(pose.x), round(pose.y)) == (-1500, 700)
    assert m.get(LocalizationModels).events == ["reset:set"]


def test_initial_state_belief_covers_sideline_and_kickoff():
    m = memory("initial")
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    hyps = m.get(LocalizationModels).hypotheses
    assert len(hyps) >= 3
    assert any(abs(h.y) == 2000.0 for h in hyps)
    assert any((round(h.x), round(h.y)) == (-1500, 700) for h in hyps)


def test_unpenalized_robot_reenters_at_the_sideline():
    m = memory("playing")
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    m.set(gs("playing", penalty=1))
    step(m, mod, 0.1)
    m.set(gs("playing", penalty=0))
    step(m, mod, 0.2)
    lm = m.get(LocalizationModels)
    assert "reset:unpenalized" in lm.events
    assert len(lm.hypotheses) == 2
    assert sorted(round(h.y) for h in lm.hypotheses) == [-2000, 2000]
    assert all(round(h.x) == -1500 for h in lm.hypotheses)


def test_at_the_next_half_the_belief_restarts_on_the_new_sides_sideline():
    m = memory("set")
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    assert (round(m.get(RobotPose).x), round(m.get(RobotPose).y)) == (-1500, 700)  # blue defends -x in the first half
    m.set(gs("playing"))
    step(m, mod, 0.1)
    m.set(gs("finished"))
    step(m, mod, 0.2)
    # half time: the goals change sides, the robots are put on the sideline of their new half
    second = gs("initial")
    second.first_half = False
    for ti in second.teams:
        ti.goal_colour = "yellow" if ti.goal_colour == "blue" else "blue"
    m.set(second)
    step(m, mod, 0.3)
    lm = m.get(LocalizationModels)
    assert "reset:initial" in lm.events
    sideline = [h for h in lm.hypotheses if round(abs(h.y)) == 2000]
    assert sideline and all(h.x > 0.0 for h in sideline)  # blue now defends +x: its sideline entries are there
    assert any((round(h.x), round(h.y)) == (1500, -700) for h in lm.hypotheses)  # the kick-off spot, mirrored
    step(m, mod, 0.4)
    assert "reset:initial" not in m.get(LocalizationModels).events  # once


def test_pickup_spreads_the_belief():
    m = memory("set")
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    t = 0.0
    for _ in range(20):
        t += 1 / 30
        step(m, mod, t, foot_contact_left=False, foot_contact_right=False)
    step(m, mod, t + 1 / 30)
    assert "reset:pickup" in m.get(LocalizationModels).events
    assert len(m.get(LocalizationModels).hypotheses) == 8


def test_kick_splits_on_rising_edge_after_contact_delay():
    m = memory("set")
    mod = MultiModelLocalization(m, np.random.default_rng(0), MultiModelLocalization.Params(kick_contact_delay=0.1))
    mod.update()
    f = mod.filter
    f.means[:, 3] = f.means[:, 0] + 150.0  # ball right in front
    f.means[:, 4] = f.means[:, 1]
    m.set(MotionRequest(kick=True, kick_heading=0.0, kick_distance=1500.0))
    step(m, mod, 1 / 30, kick_active=True)
    assert "kick_split" not in m.get(LocalizationModels).events
    m.set(MotionRequest())
    events = []
    for i in range(2, 8):
        step(m, mod, i / 30, kick_active=True)
        events += m.get(LocalizationModels).events
    assert events.count("kick_split") == 1
    origins = sorted(h.origin for h in m.get(LocalizationModels).hypotheses)
    assert origins == ["kick_failed", "kick_worked"]


def test_odometry_moves_the_pose():
    m = memory("set")
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    m.set(gs("playing"))
    step(m, mod, 1.0, odometry_x=200.0, odometry_y=0.0, odometry_theta=0.1)
    pose = m.get(RobotPose)
    assert math.isclose(pose.x, -1300.0, abs_tol=5.0)
    assert math.isclose(pose.theta, 0.1, abs_tol=0.01)


def test_blocks_round_trip_and_runs_are_deterministic():
    from tools.localization.harness import SCENARIOS, run_scenario

    a, _ = run_scenario(SCENARIOS["failed_kick"](), seed=3)
    b, _ = run_scenario(SCENARIOS["failed_kick"](), seed=3)
    assert [(r.pose_error, r.ball_error, r.models) for r in a] == [(r.pose_error, r.ball_error, r.models) for r in b]
    m = memory("set")
    MultiModelLocalization(m, np.random.default_rng(0)).update()
    lm = m.get(LocalizationModels)
    assert decode(LocalizationModels, encode(lm)) == lm
    assert m.get(BallModel).covariance
