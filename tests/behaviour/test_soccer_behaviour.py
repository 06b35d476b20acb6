"""The report's soccer behaviour as a module: roles from team messages, the team ball, kicks at the ball."""

import math
import re

import numpy as np
import pytest

from agent.behaviour.soccer import SoccerBehaviour
from agent.behaviour.parameters import SoccerParams
from agent.parameters import load_data
from agent.memory import Memory
from agent.memory.blocks import (
    BallModel,
    BehaviourTrace,
    FrameInfo,
    GameState,
    MotionRequest,
    OpponentModel,
    RobotIdentity,
    RobotPercept,
    RobotPose,
    SeenRobot,
    SensorReadings,
    TeamBallModel,
    TeamInfo,
    TeamMessageIn,
    TeamMessagesIn,
    TrackedRobot,
)
from agent.world_model.team_ball import TeamBallFusion
from spl.geometry import to_relative
from spl.nao import WALK_MAX_VX, WALK_MAX_VY


def memory(player=4, pose=(0.0, 0.0, 0.0), ball=(1500.0, 0.0), ball_age=0.1, mates=(), opponents=(), t=10.0, team="blue"):
    m = Memory()
    m.set(FrameInfo(tick=int(t * 100), sim_time=t, camera_frame=True))
    m.set(RobotIdentity(team=team, player=player))
    m.set(GameState(state="playing", teams=[TeamInfo(team="blue", goal_colour="blue", penalties=[0] * 4),
                                            TeamInfo(team="red", goal_colour="yellow", penalties=[0] * 4)]))
    m.set(RobotPose(x=pose[0], y=pose[1], theta=pose[2], covariance=[100.0, 0, 0, 0, 100.0, 0, 0, 0, 0.0004], valid=True))
    if ball is None:
        m.set(BallModel(valid=False))
    else:
        rx, ry = to_relative(pose, *ball)
        m.set(BallModel(x=ball[0], y=ball[1], rel_x=rx, rel_y=ry, age=ball_age, valid=True))
    m.set(SensorReadings())
    m.set(TeamMessagesIn(latest=[TeamMessageIn(sent_time=t - 0.1, received_time=t, **mate) for mate in mates]))
    m.set(OpponentModel(opponents=[TrackedRobot(x=x, y=y) for x, y in opponents]))
    return m


def soccer_behaviour(m, params=None):
    params = params or SoccerParams()
    return SoccerBehaviour(m, np.random.default_rng(0), params=params, data=load_data(SoccerBehaviour, params))


def run(m, frames=1, params=None):
    ball = TeamBallFusion(m, np.random.default_rng(0))
    b = soccer_behaviour(m, params)
    for _ in range(frames):
        ball.update()
        b.update()
    return m.get(MotionRequest), m.get(BehaviourTrace)


def test_alone_the_striker_chases_and_walks_to_the_ball():
    req, trace = run(memory())
    assert trace.role == "chaser"
    assert any("ApproachAndKick" in line for line in trace.lines)
    assert req.walk_vx > 50.0 and not req.kick


def test_a_teammate_nearer_the_ball_chases_and_this_robot_supports():
    mate = dict(player=2, x=1100.0, y=0.0, theta=0.0, ball_x=1500.0, ball_y=0.0, ball_age=0.1, role="chaser")
    _, trace = run(memory(pose=(-1500.0, 0.0, 0.0), mates=[mate]))
    assert trace.role in ("supporter", "defender")
    assert "2:" in trace.role_reason and "4:" in trace.role_reason


def test_when_its_own_sighting_is_old_the_robot_uses_the_teammates_ball():
    mate = dict(player=2, x=0.0, y=1000.0, theta=0.0, ball_x=-800.0, ball_y=600.0, ball_age=0.2, role="")
    m = memory(ball=(1500.0, 0.0), ball_age=5.0, mates=[mate])
    _, trace = run(m)
    tb = m.get(TeamBallModel)
    assert tb.source == "teammate" and tb.source_player == 2 and tb.valid
    assert tb.x == pytest.approx(-800.0, abs=1.0) and tb.age == pytest.approx(0.3, abs=1e-6)
    assert trace.ball_source == "teammate 2"


@pytest.mark.parametrize("rel_y, leg", [(60.0, "left"), (-60.0, "right")])
def test_at_the_ball_facing_the_goal_it_takes_the_first_valid_kick(rel_y, leg):
    pose = (1000.0, -rel_y, 0.0)
    m = memory(pose=pose, ball=(1165.0, 0.0))
    req, trace = run(m)
    assert req.kick and req.kick_leg == leg
    assert trace.kick_choice in ("large_gap", "long_straight")
    assert trace.kicks and trace.kicks[-1].valid and trace.kicks[-1].name == trace.kick_choice
    assert all(not k.valid for k in trace.kicks[:-1])


def test_with_an_opponent_beside_the_ball_a_valid_kick_is_still_taken():
    m = memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=[(1250.0, 300.0)])
    req, trace = run(m)
    assert req.kick and trace.kick_choice not in ("", "dribble")


def test_with_an_opponent_near_the_ball_the_kick_is_the_fast_one():
    # an opponent 0.32 m from the ball reaches it before the full kick's foot would (1.4 s)
    m = memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=[(1250.0, 300.0)])
    req, trace = run(m)
    assert req.kick and req.kick_fast and "fast kick: an opponent 0.31 m" in trace.kick_reason
    # none within the distance: the full kick
    far = memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=[(1500.0, 900.0)])
    req, trace = run(far)
    assert req.kick and not req.kick_fast and "fast" not in trace.kick_reason
    # a team that never takes the fast kick
    req, _ = run(memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=[(1250.0, 300.0)]),
                 params=SoccerParams(fast_kick_opponent_distance=0.0))
    assert req.kick and not req.kick_fast


def test_with_an_opponent_in_front_of_the_ball_it_neither_kicks_at_it_nor_dribbles_into_it():
    m = memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=[(1420.0, 0.0), (1700.0, 500.0), (1700.0, -500.0)])
    req, trace = run(m)
    assert trace.kick_choice != "dribble"
    assert all(not k.valid for k in trace.kicks) or trace.kick_choice not in ("long_straight", "medium_straight", "short_straight")


def test_with_no_valid_kick_and_an_opponent_near_it_dribbles_along_a_free_line():
    # kicks blocked further on (opponents across the field ahead), the first 600 mm in front free
    wall = [(2150.0, 250.0 * k) for k in range(-6, 7)]  # no path between two of them clears opponent_clearance
    at_short_ends = [(1950.0, 425.0), (1950.0, -425.0)]  # where the short side kicks would stop
    m = memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=wall + at_short_ends + [(1350.0, 380.0)])
    req, trace = run(m)
    assert all(not k.valid for k in trace.kicks)
    assert trace.kick_choice == "dribble" and not req.kick and req.walk_vx > 0.0


def test_it_steps_around_a_teammate_in_its_way():
    mate = dict(player=3, x=400.0, y=0.0, theta=0.0, ball_x=2500.0, ball_y=0.0, ball_age=0.1, role="supporter")
    free, _ = run(memory(ball=(2500.0, 0.0)))
    blocked, _ = run(memory(ball=(2500.0, 0.0), mates=[mate]))
    assert blocked.walk_vx < free.walk_vx and abs(blocked.walk_vy) > abs(free.walk_vy)


def test_the_keeper_stays_in_its_area_when_a_teammate_has_the_ball_outside_it():
    mate = dict(player=2, x=-2000.0, y=0.0, theta=math.pi, ball_x=-2250.0, ball_y=0.0, ball_age=0.1, role="chaser")
    req, trace = run(memory(player=1, pose=(-2600.0, 0.0, 0.0), ball=(-2250.0, 0.0), mates=[mate]))
    assert trace.role == "keeper"
    assert not any("ApproachAndKick" in line for line in trace.lines)


def test_a_field_player_does_not_enter_its_own_penalty_area_for_the_ball():
    req, trace = run(memory(player=4, pose=(-1500.0, 0.0, math.pi), ball=(-2800.0, 0.0)))
    assert trace.role == "chaser"
    goto = [line for line in trace.lines if "GoToPosition" in line]
    assert goto and "x=-2.15e+03" in goto[0]


def test_with_only_the_short_kick_valid_it_carries_the_ball_on_instead():
    # opponents across the field 1.3 m ahead: long and medium kicks are blocked, the short one is not
    wall = [(1500.0, 300.0 * k) for k in range(-6, 7)]
    m = memory(pose=(0.0, -60.0, 0.0), ball=(165.0, 0.0), opponents=wall)
    req, trace = run(m)
    assert [k.name for k in trace.kicks if k.valid] == ["short_straight"]
    assert trace.kick_choice == "dribble" and "only short_straight valid" in trace.kick_reason
    assert not req.kick and req.walk_vx > 150.0


def test_a_team_that_prefers_the_short_kick_to_dribbling_takes_it():
    from agent.behaviour.parameters import SoccerParams

    wall = [(1500.0, 300.0 * k) for k in range(-6, 7)]
    m = memory(pose=(0.0, -60.0, 0.0), ball=(165.0, 0.0), opponents=wall)
    ball = TeamBallFusion(m, np.random.default_rng(0))
    b = soccer_behaviour(m, SoccerParams(dribble_over_short_kick=False))
    ball.update()
    b.update()
    assert m.get(MotionRequest).kick and m.get(BehaviourTrace).kick_choice == "short_straight"


def test_the_dribble_never_turns_far_from_the_goal_direction():
    # facing 60 deg off the goal direction, the ball in front: no line within reach of the heading is
    # near enough the goal direction, so the robot circles the ball instead of carrying it sideways
    pose = (0.0, -1000.0, math.radians(60.0))
    ball = (0.0 + 165.0 * math.cos(math.radians(60.0)), -1000.0 + 165.0 * math.sin(math.radians(60.0)))
    req, trace = run(memory(pose=pose, ball=ball, opponents=[(ball[0] + 1500.0 * math.cos(math.radians(60.0)) + 300.0 * k, 2000.0)
                                                             for k in range(1)]))
    assert trace.kick_choice != "dribble"


def test_dribbling_pauses_before_the_ball_holding_rule_would_call_it():
    from agent.behaviour.parameters import SoccerParams

    p = SoccerParams()
    wall = [(1500.0, 300.0 * k) for k in range(-6, 7)]
    m = memory(pose=(0.0, -60.0, 0.0), ball=(165.0, 0.0), opponents=wall)
    ball = TeamBallFusion(m, np.random.default_rng(0))
    b = soccer_behaviour(m)
    speeds, reasons = [], []
    for i in range(int(30 * (p.dribble_burst + p.dribble_pause + 0.5))):
        t = 10.0 + i / 30.0
        m.set(FrameInfo(tick=int(t * 100), sim_time=t, camera_frame=True))
        ball.update()
        b.update()
        speeds.append(math.hypot(m.get(MotionRequest).walk_vx, m.get(MotionRequest).walk_vy))
        reasons.append(m.get(BehaviourTrace).kick_reason)
    paused = [i for i, r in enumerate(reasons) if "paused" in r]
    assert paused and paused[0] / 30.0 <= p.dribble_burst + 0.1
    assert len(paused) / 30.0 >= p.dribble_pause - 0.05 and all(speeds[i] == 0.0 for i in paused)
    assert speeds[paused[-1] + 1] > 150.0  # and carries on


def test_with_an_opponent_at_the_ball_and_no_valid_kick_it_kicks_at_once_where_no_opponent_stands():
    # at the sideline every kick leaves the region; an opponent touches the ball: no time to circle
    m = memory(pose=(1000.0, -1660.0, 0.0), ball=(1165.0, -1600.0), opponents=[(1250.0, -1740.0)])
    req, trace = run(m, frames=1)
    assert all(not k.valid for k in trace.kicks)
    assert "quick kick: opponent at the ball" in trace.kick_reason
    # at once (the ball lies in the kick engine's reach for it), to the left, away from the opponent
    # behind the ball on the right and from the sideline
    assert req.kick and req.kick_heading > math.radians(15.0), (trace.kick_choice, math.degrees(req.kick_heading))


def test_a_quick_kick_never_goes_at_an_opponent():
    # one opponent touches the ball, another stands right in front of it: no quick kick, no dribble
    m = memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0), opponents=[(1165.0, 160.0), (1420.0, 0.0)])
    req, trace = run(m)
    assert not req.kick and trace.kick_choice == "" and "quick" not in trace.kick_reason


def test_near_the_ball_it_does_not_walk_into_an_opponent():
    # the ball on the far side of an opponent: the approach stops short instead of pushing it
    m = memory(pose=(1000.0, 0.0, 0.0), ball=(1400.0, 0.0), opponents=[(1180.0, 0.0)])
    req, _ = run(m)
    assert req.walk_vx <= 1.0


def _approach_aim(trace) -> float:
    """deg, attack frame: the aim the ApproachAndKick line of the trace shows (a task's line shows
    its state as the frame begins: the aim of the frame before)."""
    line = next(line for line in trace.lines if "ApproachAndKick" in line)
    return float(line.split("aim=")[1].split(")")[0].split(",")[0])


def test_facing_an_opponent_at_the_ball_the_approach_aims_past_it():
    # the opponent's chaser stands behind the ball on its line to the goal: a kick from behind the
    # ball would hit its legs, so the approach faces a direction a medium kick passes it by
    params = SoccerParams(contest_aim_distance=600.0)  # (off by default)
    ball, opponent = (0.0, 0.0), (260.0, 0.0)
    req, trace = run(memory(pose=(-900.0, 0.0, 0.0), ball=ball, opponents=[opponent]), frames=2, params=params)
    aim = math.radians(_approach_aim(trace))
    assert abs(aim) <= math.radians(params.contest_aim_max + 25.0)  # off the large gap (itself beside the opponent)
    end = (params.medium_distance * math.cos(aim), params.medium_distance * math.sin(aim))
    skip = params.opponent_ignore_near
    start = (skip * math.cos(aim), skip * math.sin(aim))
    from agent.behaviour.strategy import segment_distance
    assert segment_distance(opponent, start, end) >= params.opponent_clearance - 1.0  # (the aim shown is rounded)
    # with nobody at the ball the approach faces the goal
    _, trace = run(memory(pose=(-900.0, 0.0, 0.0), ball=ball, opponents=[(1500.0, 900.0)]), frames=2, params=params)
    assert _approach_aim(trace) == 0.0
    # and with the default parameters it never aims past one
    _, trace = run(memory(pose=(-900.0, 0.0, 0.0), ball=ball, opponents=[opponent]), frames=2)
    from agent.behaviour.strategy import KickRegion, goal_gaps
    defaults = SoccerParams()
    large_gap, _ = goal_gaps(ball, [opponent], defaults, KickRegion(defaults, opponents=[opponent]))
    assert _approach_aim(trace) == round(math.degrees(large_gap))


def test_the_side_it_aims_past_an_opponent_is_kept_while_that_side_stays_free():
    m = memory(pose=(-900.0, 0.0, 0.0), ball=(0.0, 0.0), opponents=[(260.0, 40.0)])
    ball_fusion, b = TeamBallFusion(m, np.random.default_rng(0)), soccer_behaviour(m, SoccerParams(contest_aim_distance=600.0))
    aims = []
    for y in (40.0, 40.0, 0.0, -40.0, -20.0, -20.0):  # the opponent sways across the line to the goal
        m.set(OpponentModel(opponents=[TrackedRobot(x=260.0, y=y)]))
        ball_fusion.update()
        b.update()
        aims.append(_approach_aim(m.get(BehaviourTrace)))
    aims = aims[1:]  # the first frame's line shows the task's initial state
    assert all(a != 0.0 for a in aims)
    assert len({math.copysign(1.0, a) for a in aims}) == 1, aims


def _kickoff_memory(kicking_team, t, ball=(0.0, 0.0)):
    m = memory(pose=(-900.0, 300.0, 0.0), ball=ball, t=t)
    gs = m.get(GameState)
    gs.kicking_team = kicking_team
    return m


def test_at_the_opponents_kick_off_the_chaser_waits_outside_the_centre_circle_until_the_ball_is_in_play():
    params = SoccerParams()
    m = _kickoff_memory("red", t=10.0)
    ball, b = TeamBallFusion(m, np.random.default_rng(0)), soccer_behaviour(m)

    def frame(t, ball_at=(0.0, 0.0)):
        m.set(FrameInfo(tick=int(t * 100), sim_time=t, camera_frame=True))
        rx, ry = to_relative((-900.0, 300.0, 0.0), *ball_at)
        m.set(BallModel(x=ball_at[0], y=ball_at[1], rel_x=rx, rel_y=ry, age=0.1, valid=True))
        ball.update()
        b.update()
        return m.get(BehaviourTrace)

    frame(10.0)
    trace = frame(10.1)
    goto = next(line for line in trace.lines if "GoToPosition" in line)
    x = float(goto.split("x=")[1].split(",")[0])
    y = float(goto.split("y=")[1].split(",")[0])
    from spl.field import SPL_2011
    assert math.hypot(x, y) >= SPL_2011.centre_circle_radius + params.kickoff_circle_margin - 10.0 and x < 0.0
    assert not any("ApproachAndKick" in line for line in trace.lines)
    # the ball touched (moved from the centre mark): it is in play
    frame(12.0, ball_at=(300.0, 0.0))
    assert any("ApproachAndKick" in line for line in frame(12.1, ball_at=(300.0, 0.0)).lines)
    # ten seconds after the state turned playing the ball is in play even untouched
    assert not any("ApproachAndKick" in line for line in frame(19.0).lines)
    frame(20.2)
    assert any("ApproachAndKick" in line for line in frame(20.3).lines)


def test_at_its_own_kick_off_the_chaser_goes_for_the_ball():
    m = _kickoff_memory("blue", t=10.0)
    _, trace = run(m, frames=2)
    assert any("ApproachAndKick" in line for line in trace.lines)


def test_when_the_approach_times_out_the_short_kick_goes_where_no_opponent_stands():
    # at the sideline with the goal-ward kicks blocked, nothing is valid; an opponent 0.9 m ahead
    # (too far for a quick kick) stands in the straight short kick's way: the timed-out fallback
    # kicks short to the side instead of into it
    params = SoccerParams(dribble_max_turn=0.0)  # no dribble line either
    pose, ball_at = (-175.0, -1660.0, 0.0), (0.0, -1600.0)  # (not touching: no ball-holding pause)
    opponents = [(900.0, -1600.0), (2000.0, -445.0), (2000.0, -900.0), (1515.0, -725.0)]
    m = memory(pose=pose, ball=ball_at, opponents=opponents, t=10.0)
    ball, b = TeamBallFusion(m, np.random.default_rng(0)), soccer_behaviour(m, params)
    requests = []
    for t in (10.0, 10.1, 13.2, 13.3):
        m.set(FrameInfo(tick=int(t * 100), sim_time=t, camera_frame=True))
        ball.update()
        b.update()
        requests.append((m.get(MotionRequest), m.get(BehaviourTrace)))
    early, trace_early = requests[1]
    assert not early.kick and all(not k.valid for k in trace_early.kicks)
    late = [(req, tr) for req, tr in requests[2:] if req.kick]
    assert late, [tr.kick_reason for _, tr in requests]
    req, trace = late[0]
    assert trace.kick_choice == "short_leftward" and "approach timed out" in trace.kick_reason
    assert req.kick_heading == pytest.approx(math.radians(params.side_heading), abs=1e-6)


def test_a_timed_out_approach_facing_the_sideline_does_not_kick_the_ball_out():
    pose = (60.0, -1425.0, -math.pi / 2)  # facing the sideline, the ball 175 mm in front, 400 mm from the line
    m = memory(pose=pose, ball=(0.0, -1600.0), t=10.0)
    ball, b = TeamBallFusion(m, np.random.default_rng(0)), soccer_behaviour(m)
    kicks = []
    for t in (10.0, 10.1, 13.2, 13.3, 13.4):
        m.set(FrameInfo(tick=int(t * 100), sim_time=t, camera_frame=True))
        ball.update()
        b.update()
        kicks.append(m.get(MotionRequest).kick)
    assert not any(kicks)


def test_it_does_not_swing_at_a_rolling_ball_or_at_one_it_has_not_seen_lately():
    pose, at = (1000.0, -60.0, 0.0), (1165.0, 0.0)
    rolling = memory(pose=pose, ball=at)
    rolling.get(BallModel).vx = 400.0
    req, trace = run(rolling)
    assert not req.kick and "rolling" in trace.kick_reason
    req, trace = run(memory(pose=pose, ball=at, ball_age=1.0))
    assert not req.kick and "not seen" in trace.kick_reason
    req, _ = run(memory(pose=pose, ball=at))
    assert req.kick


def test_it_steps_in_rather_than_kick_from_where_the_engine_kicks_weakly():
    # 225 mm ahead the ball is inside the kick engine's reach, but the swing is ending when the toe
    # meets it: the measured strength there is about half, so the robot steps in first
    m = memory(pose=(1000.0, -50.0, 0.0), ball=(1225.0, 0.0))
    b = soccer_behaviour(m)
    assert b.reach.reachable("left", 0.0, 225.0, 50.0, SoccerParams().kick_reach_margin)
    assert b.strength.at("left", 0.0, 3500.0, 225.0, 50.0)[0] < 0.6
    req, trace = run(m)
    assert not req.kick and req.walk_vx > 20.0
    assert trace.kick_reason.startswith("aligning for")
    # a team that takes any kick the engine takes kicks from there
    req, _ = run(memory(pose=(1000.0, -50.0, 0.0), ball=(1225.0, 0.0)), params=SoccerParams(kick_min_strength=0.0))
    assert req.kick and req.kick_leg == "left"


def test_a_supporter_walking_back_to_its_position_goes_around_the_ball():
    # ahead of the ball, its place 0.9 m behind it: the straight way crosses the ball (and the
    # chasers contesting it)
    mate = dict(player=4, x=1100.0, y=300.0, theta=0.0, ball_x=1500.0, ball_y=50.0, ball_age=0.1, role="chaser")
    keeper = dict(player=1, x=-2600.0, y=0.0, theta=0.0, ball_x=1500.0, ball_y=50.0, ball_age=0.1, role="keeper")
    defender = dict(player=2, x=-1200.0, y=0.0, theta=0.0, ball_x=1500.0, ball_y=50.0, ball_age=0.1, role="defender")

    def towards_ball(params=None):
        m = memory(player=3, pose=(1800.0, 0.0, math.pi), ball=(1500.0, 50.0), mates=[mate, keeper, defender])
        req, trace = run(m, params=params)
        assert trace.role == "supporter" and any("GoToPosition" in line for line in trace.lines)
        b = m.get(BallModel)
        return (req.walk_vx * b.rel_x + req.walk_vy * b.rel_y) / math.hypot(b.rel_x, b.rel_y)

    assert towards_ball(SoccerParams(position_ball_clearance=0.0, supporter_back=900.0)) > 30.0  # straight at it
    assert towards_ball(SoccerParams(supporter_back=900.0)) < 0.0


def test_a_field_player_going_round_a_ball_beside_its_penalty_area_does_not_walk_into_it():
    # the ball beside the own penalty area near the goal line: the way behind it crosses the area
    def field_vx(params=None, pose=(-2300.0, 900.0, math.pi)):
        m = memory(player=4, pose=pose, ball=(-2750.0, 1450.0))
        req, trace = run(m, params=params)
        assert trace.role == "chaser"
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return c * req.walk_vx - s * req.walk_vy, trace

    vx, _ = field_vx(SoccerParams(own_area_margin=0.0))
    assert vx < -20.0  # without the rule: straight into the area (x < -2400 is in it)
    vx, trace = field_vx()
    assert vx >= -1e-6 and any("own penalty area" in line for line in trace.lines)
    # from inside, out over the nearer edge (the front, 50 mm away)
    vx, trace = field_vx(pose=(-2450.0, 900.0, math.pi))
    assert vx > 50.0 and any("inside" in line for line in trace.lines)


def test_a_ball_far_to_the_side_is_not_stepped_onto_the_foot_but_approached():
    # the ball within kick range but 40 deg off the robot's heading: a sidestep of 250 mm at the
    # align speed takes seconds; beyond the align bearing the approach walks on instead
    pose, ball = (1000.0, 0.0, 0.0), (1300.0, 250.0)
    side = SoccerParams(align_ball_bearing=30.0)
    _, trace = run(memory(pose=pose, ball=ball), params=side)
    assert not trace.kicks and not trace.kick_reason  # no kick evaluated: walking on
    _, trace = run(memory(pose=pose, ball=ball), params=SoccerParams(align_ball_bearing=50.0))
    assert trace.kicks and trace.kick_reason.startswith("aligning")
    # straight ahead it still aligns and kicks
    req, trace = run(memory(pose=(1000.0, -60.0, 0.0), ball=(1165.0, 0.0)), params=side)
    assert req.kick


def test_the_ball_is_stepped_onto_the_foot_at_the_walks_limits():
    # ball 330 mm ahead and 160 mm to the left, a straight kick valid: far from the kick spot the
    # step is as fast as the walk goes (the sideways part was the slow one at 60 mm/s)
    req, trace = run(memory(pose=(1000.0, 0.0, 0.0), ball=(1330.0, 160.0)))
    assert trace.kick_reason.startswith("aligning") and not req.kick
    assert req.walk_vx == pytest.approx(WALK_MAX_VX) and req.walk_vy == pytest.approx(WALK_MAX_VY)
    # near it the step slows down with the error (gain), so the foot does not run into the ball
    req, trace = run(memory(pose=(1000.0, 0.0, 0.0), ball=(1230.0, 80.0)))
    assert trace.kick_reason.startswith("aligning") and 0.0 < req.walk_vx < WALK_MAX_VX and 0.0 < req.walk_vy < WALK_MAX_VY


def _target(trace) -> tuple[float, float]:
    """The field point of the GoToPosition in a trace."""
    line = next(line for line in trace.lines if "GoToPosition" in line)
    x, y = re.search(r"x=([-\d.e+]+), y=([-\d.e+]+)", line).groups()
    return float(x), float(y)


def _seen(m, *robots):
    """RobotPercept of blue robots at these robot-relative points."""
    m.set(RobotPercept(robots=[SeenRobot(team="blue", rel_x=x, rel_y=y) for x, y in robots]))


def test_hearing_no_teammate_players_3_and_4_leaving_the_ball_support_from_opposite_sides():
    # both see a teammate at the ball and leave it: player 3 supports from the ball's side towards
    # the field's centre, player 4 from its outer side (one spot for both: they push each other over)
    def supporter_spot(player):
        m = memory(player=player, pose=(0.0, 0.0, 0.0), ball=(1000.0, 600.0))
        _seen(m, (850.0, 450.0))
        _, trace = run(m)
        assert trace.role == "supporter" and "no teammate heard" in trace.role_reason
        return _target(trace)

    (x3, y3), (x4, y4) = supporter_spot(3), supporter_spot(4)
    assert y3 < 600.0 < y4 and y4 - y3 > 1000.0
    assert x3 == x4


def test_hearing_no_teammate_a_teammate_seen_a_moment_ago_is_walked_around_out_of_view():
    def sideways(seen_before: bool) -> float:
        m = memory(player=4, pose=(0.0, 0.0, 0.0), ball=(1500.0, 0.0), t=10.0)
        if seen_before:
            _seen(m, (250.0, 120.0))  # ahead, a little to the left
        fusion, b = TeamBallFusion(m, np.random.default_rng(0)), soccer_behaviour(m)
        fusion.update()
        b.update()
        m.set(FrameInfo(tick=1033, sim_time=10.33, camera_frame=True))
        _seen(m)  # out of view now
        fusion.update()
        b.update()
        assert m.get(BehaviourTrace).role == "chaser"
        return m.get(MotionRequest).walk_vy

    assert sideways(False) == pytest.approx(0.0, abs=1.0)
    assert sideways(True) < -10.0  # steps right, away from where the teammate was
