"""The opponent tracker: association, creation, shared models, decay."""

import math

import numpy as np

from agent.memory import Memory
from agent.memory.blocks import FrameInfo, OpponentModel, RobotIdentity, RobotPercept, RobotPose, SeenRobot, TeamMessageIn, TeamMessagesIn, TrackedRobot
from agent.opponents.module import OpponentTracker
from agent.opponents.tracker import OpponentFilter

POSE = np.array([0.0, 0.0, 0.0])
POSE_COV = np.diag([50.0 ** 2, 50.0 ** 2, 0.02 ** 2])


def det(x, y, sd=60.0, sb=0.02):
    return [math.hypot(x, y), math.atan2(y, x), sd, sb]


def two_tracks():
    f = OpponentFilter()
    f.observe(POSE, POSE_COV, np.array([det(1500.0, 500.0), det(1000.0, -1000.0)]), 0.0)
    assert f.count == 2
    return f


def test_one_detection_updates_exactly_one_model():
    f = two_tracks()
    before = f.means.copy()
    f.predict(1.0 / 30.0)
    after_predict = f.means.copy()
    f.observe(POSE, POSE_COV, np.array([det(1530.0, 520.0)]), 1.0 / 30.0)
    assert f.count == 2
    assert list(f.updates) == [2, 1]
    assert not np.allclose(f.means[0], after_predict[0])
    assert np.allclose(f.means[1], after_predict[1])
    assert np.allclose(before[1, :2], f.means[1, :2], atol=1e-6)


def test_two_detections_update_two_models():
    f = two_tracks()
    f.observe(POSE, POSE_COV, np.array([det(1510.0, 490.0), det(990.0, -1010.0)]), 0.1)
    assert f.count == 2
    assert list(f.updates) == [2, 2]


def test_one_model_takes_at_most_one_detection():
    f = OpponentFilter()
    f.observe(POSE, POSE_COV, np.array([det(1500.0, 500.0)]), 0.0)
    # two detections near the single track: one updates it, the other creates a model
    f.observe(POSE, POSE_COV, np.array([det(1500.0, 520.0), det(1550.0, 480.0)]), 0.1)
    assert f.count == 2
    assert sorted(f.updates) == [1, 2]


def test_far_detection_creates_a_model():
    f = two_tracks()
    created = f.observe(POSE, POSE_COV, np.array([det(-1500.0, 1500.0)]), 0.1)
    assert created == 1 and f.count == 3


def test_match_includes_own_pose_uncertainty():
    # with a very uncertain heading a detection 400 mm off still matches the track
    f = OpponentFilter()
    f.observe(POSE, POSE_COV, np.array([det(2000.0, 0.0)]), 0.0)
    loose = np.diag([50.0 ** 2, 50.0 ** 2, 0.3 ** 2])
    f.observe(POSE, loose, np.array([det(2000.0, 400.0)]), 0.1)
    assert f.count == 1
    tight = OpponentFilter()
    tight.observe(POSE, POSE_COV, np.array([det(2000.0, 0.0)]), 0.0)
    tight.observe(POSE, POSE_COV, np.array([det(2000.0, 400.0)]), 0.1)
    assert tight.count == 2


def test_shared_opponent_creates_or_updates_a_model():
    f = two_tracks()
    cov = np.diag([150.0 ** 2, 150.0 ** 2, 200.0 ** 2, 200.0 ** 2])[None]
    f.observe_shared(np.array([[-2000.0, 0.0, 0.0, 0.0]]), cov, 0.1)
    assert f.count == 3
    f.observe_shared(np.array([[1520.0, 510.0, 0.0, 0.0]]), cov, 0.2)
    assert f.count == 3
    assert f.updates[0] == 2


def test_unseen_models_decay_and_are_removed():
    f = two_tracks()
    sig0 = f.position_sigma()[0]
    t = 0.0
    for _ in range(30):
        t += 1.0 / 30.0
        f.predict(1.0 / 30.0)
        f.manage(t)
    assert f.position_sigma()[0] > sig0
    for _ in range(30 * 6):
        t += 1.0 / 30.0
        f.predict(1.0 / 30.0)
        f.manage(t)
    assert f.count == 0


def _module_memory(robots, latest=(), messages=()):
    m = Memory()
    m.set(FrameInfo(sim_time=1.0, camera_frame=True))
    m.set(RobotIdentity(team="blue", player=2))
    m.set(RobotPose(x=0.0, y=0.0, theta=0.0, covariance=[2500.0, 0, 0, 0, 2500.0, 0, 0, 0, 0.0004], valid=True))
    m.set(RobotPercept(robots=list(robots)))
    m.set(TeamMessagesIn(messages=list(messages), latest=list(latest)))
    return m


def seen(team, x, y):
    return SeenRobot(team=team, rel_x=x, rel_y=y, distance=math.hypot(x, y), bearing=math.atan2(y, x), distance_sigma=80.0, bearing_sigma=0.02)


def test_module_tracks_only_the_other_team():
    mate = TeamMessageIn(player=3, x=-1000.0, y=1000.0, pose_sigma=100.0)
    m = _module_memory([seen("red", 1500.0, 0.0), seen("blue", 800.0, 800.0), seen("unknown", -1000.0, 1050.0), seen("unknown", 500.0, -1500.0)], latest=[mate])
    OpponentTracker(m, np.random.default_rng(0)).update()
    opp = m.get(OpponentModel).opponents
    assert len(opp) == 2
    xs = sorted(round(o.x, -2) for o in opp)
    assert xs == [500.0, 1500.0]


def test_module_uses_shared_opponents():
    cov = [float(v) for v in np.diag([150.0 ** 2, 150.0 ** 2, 200.0 ** 2, 200.0 ** 2]).ravel()]
    msg = TeamMessageIn(player=3, sent_time=0.95, received_time=1.0, opponents=[TrackedRobot(x=2000.0, y=-500.0, covariance=cov, age=0.1)])
    m = _module_memory([], messages=[msg])
    OpponentTracker(m, np.random.default_rng(0)).update()
    opp = m.get(OpponentModel).opponents
    assert len(opp) == 1
    assert math.hypot(opp[0].x - 2000.0, opp[0].y + 500.0) < 1.0
