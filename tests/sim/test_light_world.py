"""The light world against the PyBullet world: the same walk, ball, falls and kick model."""

import dataclasses
import json
import math

import numpy as np
import pytest

from agent.motion.light import LightMotion
from field_server import body_model
from field_server.body_model import BalanceRule, WalkNoise, ball_rolling_deceleration, ball_speed_for_distance
from field_server.light_world import KickOutcome, LightWorld
from field_server.world import FieldWorld
from spl.nao import WALK_MAX_VX
from tools.sim.game import KICK_OUTCOME_PATH, load_kick_outcome

QUIET = dict(sigma_v=0.0, sigma_omega=0.0, odometry_sigma=0.0)


def roll_pybullet(speed):
    w = FieldWorld(np.random.default_rng(0))
    r = w.geometry.ball_radius / 1000.0
    w.place_ball(-2500.0, 0.0)
    w.p.resetBaseVelocity(w.ball, (speed / 1000.0, 0, 0), (0, speed / 1000.0 / r, 0))  # rolling, no slip
    for _ in range(1000):
        w.step()
        x, _, vx, _ = w.ball_state()
        if abs(vx) < 3.0:
            break
    w.close()
    return x + 2500.0


def roll_light(speed):
    w = LightWorld(np.random.default_rng(0))
    w.place_ball(-2500.0, 0.0)
    w.ball_vel[:] = (speed, 0.0)
    for _ in range(1000):
        w.step()
        if abs(w.ball_vel[0]) < 1e-9:
            break
    return w.ball[0] + 2500.0


@pytest.mark.parametrize("speed", [1000.0, 2500.0])
def test_the_ball_rolls_as_far_as_in_the_pybullet_world(speed):
    pb, light = roll_pybullet(speed), roll_light(speed)
    assert light == pytest.approx(pb, rel=0.05)  # PyBullet loses ~3 % of a slow ball in the first contact steps
    assert light == pytest.approx(speed ** 2 / (2 * ball_rolling_deceleration()), rel=0.02)


def test_both_worlds_take_one_definition_of_walk_noise_and_falls():
    import field_server.light_world as lw
    import field_server.world as pw
    assert pw.WalkNoise is lw.WalkNoise is body_model.WalkNoise
    assert isinstance(pw.PhysicsSettings().balance, BalanceRule) and lw.LightSettings().balance == pw.PhysicsSettings().balance
    assert pw.PhysicsSettings().ball_rolling_friction == lw.LightSettings().ball_rolling_friction


def test_walk_limits_and_acceleration_match_the_pybullet_world():
    light = LightWorld(np.random.default_rng(0))
    light.add_robot("blue", 1, -1000.0, 0.0, 0.0, WalkNoise(**QUIET))
    pb = FieldWorld(np.random.default_rng(0))
    pb.add_robot("blue", 1, -1000.0, 0.0, 0.0, WalkNoise(**QUIET))
    for _ in range(200):
        light.set_command("blue-1", 500.0, 0.0, 0.0, None, False)
        pb.set_command("blue-1", 500.0, 0.0, 0.0, None, False)
        light.step()
        pb.step()
    assert light.robots["blue-1"].vel[0] == pytest.approx(WALK_MAX_VX)
    x_light = light.robot_pose("blue-1")[0] + 1000.0
    x_pb = pb.robot_pose("blue-1")[0] + 1000.0
    # 0.5 s of acceleration, then 1.5 s at the limit: 50 + 300 mm
    assert x_light == pytest.approx(350.0, abs=5.0)
    assert x_pb == pytest.approx(x_light, abs=25.0)
    pb.close()


def test_a_robot_walking_into_another_is_blocked_and_both_fall_after_a_sustained_push():
    w = LightWorld(np.random.default_rng(0))
    w.add_robot("blue", 1, -300.0, 0.0, 0.0, WalkNoise(**QUIET))
    w.add_robot("red", 1, 300.0, 0.0, math.pi, WalkNoise(**QUIET))
    falls_at = None
    contact_seen = False
    for k in range(400):
        w.set_command("blue-1", 200.0, 0.0, 0.0, None, False)
        w.set_command("red-1", 0.0, 0.0, 0.0, None, False)
        w.step()
        contact_seen = contact_seen or ("blue-1", "red-1") in w.robot_contacts()
        if falls_at is None and w.robots["blue-1"].fallen:
            falls_at = k * 0.01
    a, b = w.robots["blue-1"], w.robots["red-1"]
    assert b.x == pytest.approx(300.0, abs=1.0)  # not moved by the push
    assert math.hypot(a.x - b.x, a.y - b.y) >= 2 * w.settings.robot_radius - 1.0
    assert a.falls == 1 and b.falls == 1 and contact_seen
    # contact after 0.5 s of acceleration (50 mm) and 350 mm at full speed; then the push saturates
    # within a few ticks and the shared rule makes them fall after load / (250 N - force) seconds
    rule = w.settings.balance
    contact = 0.5 + (600.0 - 2 * w.settings.robot_radius - 50.0) / 200.0
    assert falls_at == pytest.approx(contact + rule.load / (250.0 - rule.force), abs=0.1)
    assert sorted((e[1], e[2]) for e in w.fall_events) == [("blue-1", "red-1"), ("red-1", "blue-1")]


def test_a_fall_is_put_down_to_the_robot_that_pressed_most():
    from field_server.body_model import count_fall_causes, fall_event_records

    w = LightWorld(np.random.default_rng(0))
    w.add_robot("blue", 1, -300.0, 0.0, 0.0, WalkNoise(**QUIET))
    w.add_robot("blue", 2, 300.0, 0.0, math.pi, WalkNoise(**QUIET))
    w.add_robot("red", 3, 2000.0, 0.0, 0.0, WalkNoise(**QUIET))  # far away: never pressed on anyone
    for _ in range(400):
        w.set_command("blue-1", 200.0, 0.0, 0.0, None, False)
        w.set_command("blue-2", 200.0, 0.0, 0.0, None, False)
        w.set_command("red-3", 0.0, 0.0, 0.0, None, False)
        w.step()
    assert sorted((e[1], e[2]) for e in w.fall_events) == [("blue-1", "blue-2"), ("blue-2", "blue-1")]
    assert count_fall_causes(fall_event_records(w.fall_events)) == {"teammate": 2, "opponent": 0, "none": 0}
    other = fall_event_records([(1.0, "red-1", "blue-4"), (2.0, "red-2", "")])
    assert count_fall_causes(other) == {"teammate": 0, "opponent": 1, "none": 1}


def test_a_robot_walking_alone_or_beside_another_does_not_fall():
    w = LightWorld(np.random.default_rng(0))
    w.add_robot("blue", 1, -1000.0, 0.0, 0.0)
    w.add_robot("blue", 2, -1000.0, 300.0, 0.0)
    for _ in range(1000):
        w.set_command("blue-1", 200.0, 0.0, -0.3, None, False)  # turning away from its neighbour
        w.set_command("blue-2", 200.0, 0.0, 0.0, None, False)
        w.step()
    assert w.robots["blue-1"].falls == 0 and w.robots["blue-2"].falls == 0


def _kick_from(outcome, ball, heading, distance, seeds=range(20)):
    """Rolled distances and directions (deg) of a left-leg kick with the ball at `ball` (robot frame)."""
    dists, dirs = [], []
    for seed in seeds:
        w = LightWorld(np.random.default_rng(seed), kick=outcome)
        w.add_robot("blue", 4, 0.0, 0.0, 0.0)
        w.place_ball(*ball)
        w.set_command("blue-4", 0.0, 0.0, 0.0, None, True, strike=("left", heading, distance))
        for _ in range(600):
            w.step()
        assert w.kicks == 1
        dists.append(math.hypot(w.ball[0] - ball[0], w.ball[1] - ball[1]))
        dirs.append(math.degrees(math.atan2(w.ball[1] - ball[1], w.ball[0] - ball[0])))
    return dists, dirs


def test_a_kick_sends_the_ball_the_measured_distance_in_the_requested_direction():
    outcome = load_kick_outcome()
    heading = math.radians(-10.0)
    ratio, error = outcome.strength.at("left", heading, 2000.0, 150.0, 50.0)
    assert ratio == pytest.approx(1.0 + outcome.distance_bias, abs=0.1)  # the table agrees with the spot's summary
    dists, dirs = _kick_from(outcome, (150.0, 50.0), heading, 2000.0)
    assert np.median(dists) == pytest.approx(2000.0 * ratio, rel=0.03)
    assert np.std(dists) / 2000.0 == pytest.approx(outcome.distance_sigma, rel=0.5)
    assert np.median(dirs) == pytest.approx(-10.0 + math.degrees(error), abs=1.0)
    # without the strength table: the spot's summary wherever the ball lies
    plain = dataclasses.replace(outcome, strength=None)
    dists, _ = _kick_from(plain, (150.0, 50.0), heading, 2000.0)
    assert np.median(dists) == pytest.approx(2000.0 * (1 + outcome.distance_bias), rel=0.03)


def test_a_kick_from_the_far_edge_of_the_reach_rolls_as_short_as_the_engines():
    outcome = load_kick_outcome()
    ratio, _ = outcome.strength.at("left", 0.0, 2500.0, 225.0, 45.0)
    assert 0.1 < ratio < 0.5  # measured in the PyBullet world: the swing is ending when the toe arrives
    near, _ = _kick_from(outcome, (150.0, 45.0), 0.0, 2500.0, seeds=range(5))
    far, _ = _kick_from(outcome, (225.0, 45.0), 0.0, 2500.0, seeds=range(5))
    assert np.median(far) == pytest.approx(2500.0 * ratio, rel=0.1)
    assert np.median(far) < 0.5 * np.median(near)


def test_a_kick_that_misses_the_ball_leaves_it():
    w = LightWorld(np.random.default_rng(0), kick=load_kick_outcome())
    w.add_robot("blue", 4, 0.0, 0.0, 0.0)
    w.place_ball(600.0, 0.0)  # too far in front of the feet
    w.set_command("blue-4", 0.0, 0.0, 0.0, None, True, strike=("left", 0.0, 2000.0))
    w.step()
    assert w.ball_vel == [0.0, 0.0] and w.kicks == 0


def test_light_motion_times_the_kick_as_the_kick_engine_was_measured():
    with open(KICK_OUTCOME_PATH) as fh:
        measured = json.load(fh)
    assert LightMotion.Params().strike_delay == pytest.approx(measured["strike_delay_s"], abs=0.02)
    assert LightMotion.Params().kick_duration == pytest.approx(measured["kick_duration_s"], abs=0.05)
    assert LightMotion.Params().fast_strike_delay == pytest.approx(measured["fast_kick"]["strike_delay_s"], abs=0.02)
    assert LightMotion.Params().fast_kick_duration == pytest.approx(measured["fast_kick"]["kick_duration_s"], abs=0.05)
    assert ball_speed_for_distance(3000.0, ball_rolling_deceleration()) == pytest.approx(math.sqrt(2 * 862.4 * 3000.0), rel=1e-3)
    k = KickOutcome.from_dict(measured)
    assert k.bounded_heading("left", 1.0) == pytest.approx(math.radians(5.0))
    assert k.bounded_heading("right", 1.0) == pytest.approx(math.radians(30.0))


def _light_kick(ball_rel, heading=0.0, leg="left", seconds=3.0, fast=False, strike_times=None):
    """Runs the light motion through one kick request at 30 Hz; (kick_active seconds, strikes, refused)."""
    from agent.memory import Memory
    from agent.memory.blocks import BallModel, FrameInfo, MotionCommand, MotionRequest, SensorReadings
    from agent.parameters import load_data
    m = Memory()
    params = LightMotion.Params()
    lm = LightMotion(m, np.random.default_rng(0), params=params, data=load_data(LightMotion, params))
    m.set(SensorReadings())
    m.set(BallModel(rel_x=ball_rel[0], rel_y=ball_rel[1], valid=True))
    active = strikes = 0
    for i in range(int(seconds * 30)):
        m.set(FrameInfo(tick=i * 3, sim_time=i / 30.0, camera_frame=True, camera_index=i))
        m.set(MotionRequest(kick=i >= 1, kick_leg=leg, kick_heading=heading, kick_distance=1500.0, kick_fast=fast))
        lm.update()
        c = m.get(MotionCommand)
        active += c.kick_active
        strikes += c.kick_strike
        if c.kick_strike and strike_times is not None:
            strike_times.append((i / 30.0 - 1 / 30.0, c.kick_fast))
    return active / 30.0, strikes, lm.refused


def test_light_motion_refuses_the_kicks_the_kick_engine_refuses_in_check_ball():
    # the ball in front of the left foot: the engine kicks straight and 30 degrees to the right
    assert _light_kick((150.0, 65.0)) == (pytest.approx(2.615, abs=0.05), 1, 0)
    assert _light_kick((145.0, 5.0), heading=math.radians(-30.0))[1:] == (1, 0)
    # too far away, or outside the foot for a kick to the right: Check Ball gives up after 0.3 s
    for ball, heading in (((235.0, 60.0), math.radians(-30.0)), ((165.0, 100.0), math.radians(-30.0)), ((300.0, 50.0), 0.0)):
        active, strikes, refused = _light_kick(ball, heading)
        assert (strikes, refused) == (0, 1) and active == pytest.approx(0.3, abs=0.05), (ball, active)


def test_light_motion_times_the_fast_kick_as_the_kick_engine_was_measured():
    strikes = []
    active, n, refused = _light_kick((150.0, 65.0), fast=True, strike_times=strikes)
    assert (n, refused) == (1, 0) and active == pytest.approx(1.2, abs=0.05)
    assert strikes[0][0] == pytest.approx(0.53, abs=0.034) and strikes[0][1]  # the strike says it is the fast kick
    strikes.clear()
    _light_kick((150.0, 65.0), strike_times=strikes)
    assert strikes[0][0] == pytest.approx(1.44, abs=0.034) and not strikes[0][1]
    # out of reach: refused after the fast kick's shorter Check Ball
    active, n, refused = _light_kick((300.0, 50.0), fast=True)
    assert (n, refused) == (0, 1) and active == pytest.approx(0.1, abs=0.05)


def test_a_fast_kick_rolls_the_fast_kicks_measured_distance_with_its_spread():
    outcome = load_kick_outcome()
    assert outcome.fast is not None
    rolled = {}
    for fast in (False, True):
        ds = []
        for seed in range(40):
            w = LightWorld(np.random.default_rng(seed), kick=outcome)
            w.add_robot("blue", 4, 0.0, 0.0, 0.0)
            w.place_ball(150.0, 65.0)  # in front of the left foot
            w.set_command("blue-4", 0.0, 0.0, 0.0, None, True, strike=("left", 0.0, 2000.0, fast))
            for _ in range(600):
                w.step()
            ds.append(math.hypot(*w.ball))
        rolled[fast] = np.array(ds)
    ratio = (1.0 + outcome.fast.distance_bias) / (1.0 + outcome.distance_bias)
    assert np.median(rolled[True]) == pytest.approx(np.median(rolled[False]) * ratio, rel=0.05)
    spread = lambda a: 1.4826 * np.median(np.abs(a - np.median(a)))  # noqa: E731
    assert spread(rolled[True]) / spread(rolled[False]) == pytest.approx(outcome.fast.distance_sigma / outcome.distance_sigma, rel=0.4)


def _rest_against_a_standing_robot(world, step, start, velocity):
    """Where a ball rolled at a robot standing at the origin (facing +x) comes to rest."""
    world.place_ball(*start)
    if isinstance(world, FieldWorld):
        r = world.geometry.ball_radius / 1000.0
        world.p.resetBaseVelocity(world.ball, (velocity[0] / 1000.0, velocity[1] / 1000.0, 0.0),
                                  (-velocity[1] / 1000.0 / r, velocity[0] / 1000.0 / r, 0.0))
    else:
        world.ball_vel[:] = velocity
    for _ in range(500):
        step()
    x, y = world.ball_state()[:2] if isinstance(world, FieldWorld) else world.ball
    return x, y


@pytest.mark.parametrize("start, velocity", [((600.0, 0.0), (-1600.0, 0.0)), ((600.0, 80.0), (-1600.0, 0.0)),
                                             ((-600.0, 40.0), (1600.0, 0.0)), ((50.0, 600.0), (0.0, -1600.0))])
def test_a_ball_rolled_at_a_standing_robot_stops_against_it_where_it_does_in_the_pybullet_world(start, velocity):
    # its feet and legs are a flat front: a ball kicked into a robot stops there (a round body would
    # send one 80 mm off-centre away sideways)
    from agent.memory.blocks import MotionRequest
    from agent.motion.kick_engine import KickDistanceModel
    from tools.motion.calibration import KickRig

    rig = KickRig(0, KickDistanceModel.load())
    try:
        h = rig.harness
        rig.world.place_robot(h.key, 0.0, 0.0, 0.0)
        h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
        rig.world.place_ball(3000.0, 3000.0)
        h.run(0.3)
        pb = _rest_against_a_standing_robot(rig.world, h.step, start, velocity)
    finally:
        rig.close()
    light = LightWorld(np.random.default_rng(0))
    light.add_robot("blue", 1, 0.0, 0.0, 0.0)

    def light_step():
        light.set_command("blue-1", 0.0, 0.0, 0.0, None, False)
        light.step()

    lt = _rest_against_a_standing_robot(light, light_step, start, velocity)
    assert lt == pytest.approx(pb, abs=15.0)
