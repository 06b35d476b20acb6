"""Crowded-match failure modes of the real vision, reproduced synthetically.

Each test feeds the percepts that made robots lose themselves in a 4-vs-4 vision match: a false
line passing through the robot next to a field line, two posts of the goal's colour too close
together (a robot of that colour merged with a post), a short burst of rejected landmarks, a
distant single post whose distance is metres off, false lines on other robots.
"""

import math

import numpy as np

from agent.localization.filter import FilterParams, MultiModelFilter
from agent.localization.module import MultiModelLocalization
from agent.memory import Memory
from agent.memory.blocks import (
    BallPercept,
    FieldFeaturePercept,
    FieldLinePercept,
    FrameInfo,
    GameState,
    GoalPercept,
    MotionRequest,
    RobotIdentity,
    RobotPercept,
    SeenRobot,
    SensorReadings,
    TeamInfo,
    TeamMessageIn,
    TeamMessagesIn,
)

# a goalkeeper 40 mm in front of the yellow goal line, facing the field
KEEPER = (2960.0, 0.0, math.pi)


def rb(pose, px, py):
    dx, dy = px - pose[0], py - pose[1]
    return math.hypot(dx, dy), math.atan2(dy, dx) - pose[2]


def localized(pose, params=None, sigma=(30.0, 30.0, 0.02)):
    f = MultiModelFilter(FilterParams(**(params or {})))
    f.reset([(pose, sigma, 1.0, "test")], ball=(0.0, 0.0), ball_sigma=500.0)
    return f


def false_line_through_robot(f, frames=60):
    """A seen segment 3.4-4.9 m ahead whose infinite extension passes 25 mm from the robot,
    running 98 degrees away from the goal line behind the robot (as the real vision reported)."""
    for _ in range(frames):
        f.predict(0.0, 0.0, 0.0, 1.0 / 30.0)
        f.observe_line(3365.0, 1380.0, 4931.0, 2009.0, 256.0)


def test_false_line_through_the_robot_does_not_pull_it_onto_the_goal_line():
    f = localized(KEEPER)
    false_line_through_robot(f)
    b = f.best()
    assert abs(f.means[b, 0] - KEEPER[0]) < 10.0


def test_without_the_direction_test_the_same_line_drags_the_pose():
    # the reproduction is faithful: with the direction test off, the foot point matches the goal line
    f = localized(KEEPER, {"line_angle_margin": math.pi})
    false_line_through_robot(f)
    b = f.best()
    assert f.means[b, 0] - KEEPER[0] > 15.0


def test_a_real_line_is_still_used():
    # the centre line seen 2960 mm ahead, across the view: the pose is corrected along x
    pose = (KEEPER[0] + 150.0, KEEPER[1], KEEPER[2])
    f = localized(pose, sigma=(200.0, 200.0, 0.02))
    for _ in range(10):
        f.observe_line(2960.0, -800.0, 2960.0, 800.0, 60.0)
    b = f.best()
    assert abs(f.means[b, 0] - KEEPER[0]) < 60.0


def implausible_goal(pose):
    """The blue goal seen from `pose` with both post distances 40 % short (the right bearings),
    as when blue robots in front of the posts merge with them: the posts look 0.85 m apart."""
    f = MultiModelFilter()
    dl, bl = rb(pose, *f.table.post_xy[("blue", "left")])
    dr, br = rb(pose, *f.table.post_xy[("blue", "right")])
    return (0.6 * dl, bl, 300.0, 0.02), (0.6 * dr, br, 300.0, 0.02)


def test_posts_not_a_goal_width_apart_are_not_a_whole_goal():
    pose = (1450.0, 50.0, math.pi)
    f = localized(pose)
    f.consistency = 0.2  # even a doubtful belief must not be reseeded from it
    left, right = implausible_goal(pose)
    for _ in range(10):
        assert f.observe_whole_goal("blue", left, right) is False
    assert f.count == 1 and f.origins == ["test"]
    assert "goal:implausible" in f.events


def test_consistent_belief_is_not_reseeded_by_an_unexplained_goal():
    # a plausible goal that no model explains (here: the goal as seen from 1 m further left)
    # seeds nothing while the well-localized belief keeps accepting its landmarks
    pose = (1450.0, 50.0, math.pi)
    f = localized(pose)
    f.consistency = 0.9
    elsewhere = (pose[0], pose[1] + 1000.0, pose[2])
    dl, bl = rb(elsewhere, *f.table.post_xy[("blue", "left")])
    dr, br = rb(elsewhere, *f.table.post_xy[("blue", "right")])
    assert f.observe_whole_goal("blue", (dl, bl, 300.0, 0.02), (dr, br, 300.0, 0.02)) is True
    assert "seed:goal" not in f.origins
    # once the belief is doubtful the same observation seeds a model there
    f.consistency = 0.2
    f.observe_whole_goal("blue", (dl, bl, 300.0, 0.02), (dr, br, 300.0, 0.02))
    assert "seed:goal" in f.origins


def test_a_burst_of_rejected_landmarks_does_not_widen_the_belief():
    f = localized((0.0, 0.0, 0.0))
    f.landmarks_since_reset = 100
    for _ in range(f.p.kidnap_frames - 1):
        f.consistency = 0.0
        assert f.check_kidnap() is False
    f.consistency = 0.6
    assert f.check_kidnap() is False
    for _ in range(f.p.kidnap_frames - 1):
        f.consistency = 0.0
        assert f.check_kidnap() is False
    f.consistency = 0.0
    assert f.check_kidnap() is True
    assert "kidnap" in f.events


def test_far_single_post_with_wrong_distance_does_not_move_the_pose():
    # a single post at 4.5 m reported 1.5 m short: its bearing is right, so the pose stays
    pose = (1450.0, 50.0, math.pi)
    f = localized(pose, sigma=(100.0, 100.0, 0.03))
    d, b = rb(pose, *f.table.post_xy[("blue", "left")])
    for _ in range(10):
        f.observe_post("blue", "left", d - 1500.0, b, 300.0, 0.02)
    bst = f.best()
    assert math.hypot(f.means[bst, 0] - pose[0], f.means[bst, 1] - pose[1]) < 30.0


def test_pose_covariance_never_collapses_below_the_floor():
    f = localized((0.0, 0.0, 0.0), {"min_position_sigma": 25.0, "min_heading_sigma": 0.015}, sigma=(1.0, 1.0, 0.001))
    f.predict(0.0, 0.0, 0.0, 1.0 / 30.0)
    assert math.sqrt(f.covs[0, 0, 0]) >= f.p.min_position_sigma - 1e-9
    assert math.sqrt(f.covs[0, 2, 2]) >= f.p.min_heading_sigma - 1e-9
    assert np.all(np.linalg.eigvalsh(f.covs[0]) > 0.0)


def test_contact_widens_the_translation_noise():
    a = localized((0.0, 0.0, 0.0), sigma=(50.0, 50.0, 0.02))
    b = localized((0.0, 0.0, 0.0), sigma=(50.0, 50.0, 0.02))
    a.predict(8.0, 0.0, 0.0, 1.0 / 30.0)
    b.predict(8.0, 0.0, 0.0, 1.0 / 30.0, contact=True)
    assert b.covs[0, 0, 0] > a.covs[0, 0, 0]


# ------------------------------------------------------------------- module: percept filter ---
def module_at(pose):
    m = Memory()
    m.set(RobotIdentity(team="blue", player=2))
    m.set(FrameInfo(sim_time=0.0, camera_frame=True))
    m.set(SensorReadings())
    m.set(GameState(state="playing", kicking_team="blue",
                    teams=[TeamInfo(team="blue", goal_colour="blue", penalties=[0, 0, 0, 0, 0]), TeamInfo(team="red", goal_colour="yellow")]))
    for blk in (BallPercept(), GoalPercept(), FieldFeaturePercept(), RobotPercept(), TeamMessagesIn(), MotionRequest()):
        m.set(blk)
    mod = MultiModelLocalization(m, np.random.default_rng(0))
    mod.update()
    mod.filter.reset([(pose, (200.0, 200.0, 0.05), 1.0, "test")], ball=(0.0, 0.0), ball_sigma=500.0)
    return m, mod


def test_lines_on_a_seen_robot_are_not_used():
    # the robot's white body seen as a line 800 mm ahead, which would fit the centre line
    pose = (-800.0, 0.0, 0.0)
    m, mod = module_at((pose[0] - 150.0, pose[1], pose[2]))
    m.set(RobotPercept(robots=[SeenRobot(team="red", rel_x=800.0, rel_y=0.0, distance=800.0)]))
    m.set(FieldFeaturePercept(lines=[FieldLinePercept(x1=800.0, y1=-300.0, x2=800.0, y2=300.0, sigma=40.0)]))
    x_before = mod.filter.means[0, 0]
    for i in range(1, 6):
        m.set(FrameInfo(sim_time=i / 30.0, camera_frame=True))
        mod.update()
    assert abs(mod.filter.means[mod.filter.best(), 0] - x_before) < 5.0
    # the same line with no robot there (no longer remembered either) is used
    m.set(RobotPercept())
    for i in range(6, 11):
        m.set(FrameInfo(sim_time=mod.params.robot_memory + i / 30.0, camera_frame=True))
        mod.update()
    assert mod.filter.means[mod.filter.best(), 0] - x_before > 50.0


# a keeper stepping out of its goal with the ball ahead and a teammate 1 m in front: the bottom
# camera shows only the teammate's foot and leg, whose white edges (projected onto the ground,
# they run away from the camera) the vision reports as lines; with the robot not detected they
# matched the goal area's side line and shifted the keeper ~0.9 m sideways (a recorded match)
TEAMMATE_LEGS = [FieldLinePercept(x1=1009.0, y1=197.0, x2=1784.0, y2=299.0, sigma=60.0),
                 FieldLinePercept(x1=1030.0, y1=260.0, x2=1640.0, y2=420.0, sigma=60.0),
                 FieldLinePercept(x1=990.0, y1=150.0, x2=1450.0, y2=205.0, sigma=60.0)]
KEEPER_OUT = (2592.0, -3.0, math.pi)


def keeper_with_teammate_legs(params=None, seen_frames=10, frames=60, message=False):
    m, mod = module_at(KEEPER_OUT)
    if params:
        for k, v in params.items():
            setattr(mod.params, k, v)
    m.set(RobotIdentity(team="blue", player=1))
    mod.filter.reset([(KEEPER_OUT, (150.0, 150.0, 0.1), 1.0, "test")], ball=(2020.0, 0.0), ball_sigma=300.0)
    if message:
        m.set(TeamMessagesIn(latest=[TeamMessageIn(player=2, sent_time=0.0, x=1574.0, y=-235.0)]))
    for i in range(1, frames + 1):
        t = i / 30.0
        m.set(FrameInfo(sim_time=t, camera_frame=True))
        if message:
            m.set(TeamMessagesIn(latest=[TeamMessageIn(player=2, sent_time=t - 0.1, x=1574.0, y=-235.0)]))
        if i <= seen_frames:
            m.set(RobotPercept(robots=[SeenRobot(team="blue", rel_x=1018.0, rel_y=232.0, distance=1044.0)]))
            m.set(FieldFeaturePercept())
        else:
            m.set(RobotPercept())
            m.set(FieldFeaturePercept(lines=TEAMMATE_LEGS))
        mod.update()
    b = mod.filter.best()
    return math.hypot(mod.filter.means[b, 0] - KEEPER_OUT[0], mod.filter.means[b, 1] - KEEPER_OUT[1])


def test_lines_on_the_legs_of_a_robot_seen_a_moment_ago_are_not_used():
    assert keeper_with_teammate_legs() < 20.0


def test_lines_on_the_legs_of_a_teammate_never_seen_are_not_used_by_its_message():
    assert keeper_with_teammate_legs(seen_frames=0, message=True) < 20.0


def test_without_the_remembered_robot_the_legs_drag_the_keeper():
    # the reproduction is faithful: forgetting the robot at once, the leg lines move the pose
    assert keeper_with_teammate_legs({"robot_memory": 0.0}) > 100.0
