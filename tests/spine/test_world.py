"""The simulated field: ball rolling, robots walking, pushing and blocking."""

import math

import numpy as np
import pytest

from field_server.world import FieldWorld, WalkNoise


@pytest.fixture
def world():
    w = FieldWorld(np.random.default_rng(0))
    yield w
    w.close()


def roll(w, speed, ticks=800):
    w.place_ball(-2900.0, 0.0)
    w.p.resetBaseVelocity(w.ball, (speed, 0, 0), (0, speed / 0.0325, 0))
    for _ in range(ticks):
        w.step()
    return w.ball_state()[0] + 2900.0


def test_ball_rolls_like_on_carpet(world):
    # a 4 m kick needs about 2-3 m/s
    d_low, d_high = roll(world, 2.0), roll(world, 3.0)
    assert d_low < 4000.0 < d_high
    assert world.ball_state()[2] == pytest.approx(0.0, abs=1.0)  # it stops


def test_walking_robot_tracks_its_command_and_reports_odometry(world):
    world.add_robot("blue", 1, -1000.0, 0.0, 0.0, WalkNoise(sigma_v=0.0, sigma_omega=0.0, odometry_sigma=0.0))
    for _ in range(300):
        world.set_command("blue-1", 150.0, 0.0, 0.0, None, False)
        world.step()
    x, y, th = world.robot_pose("blue-1")
    odo = world.sensors("blue-1").odometry_x
    # 3 s at 150 mm/s minus the acceleration ramp
    assert 380.0 < x + 1000.0 < 460.0 and abs(y) < 20.0
    assert odo == pytest.approx(x + 1000.0, abs=25.0)


def test_walk_speed_is_limited(world):
    world.add_robot("blue", 1, -1000.0, 0.0, 0.0, WalkNoise(sigma_v=0.0, sigma_omega=0.0))
    for _ in range(300):
        world.set_command("blue-1", 1000.0, 0.0, 0.0, None, False)
        world.step()
    assert world.robot_pose("blue-1")[0] + 1000.0 < 3.0 * 200.0 + 10.0


def test_a_walking_robot_pushes_the_ball(world):
    world.add_robot("blue", 1, -1000.0, 0.0, 0.0, WalkNoise(sigma_v=0.0, sigma_omega=0.0))
    world.place_ball(-850.0, 50.0)
    for _ in range(300):
        world.set_command("blue-1", 150.0, 0.0, 0.0, None, False)
        world.step()
    assert world.ball_state()[0] > -550.0


def test_robots_block_each_other(world):
    world.add_robot("blue", 1, -400.0, 0.0, 0.0, WalkNoise(sigma_v=0.0, sigma_omega=0.0))
    world.add_robot("red", 1, 400.0, 0.0, math.pi, WalkNoise(sigma_v=0.0, sigma_omega=0.0))
    for _ in range(800):
        world.set_command("blue-1", 200.0, 0.0, 0.0, None, False)
        world.set_command("red-1", 200.0, 0.0, 0.0, None, False)
        world.step()
    bx = world.robot_pose("blue-1")[0]
    rx = world.robot_pose("red-1")[0]
    assert rx - bx > 70.0  # they meet and stay apart instead of passing through


def test_same_inputs_same_world():
    def run():
        w = FieldWorld(np.random.default_rng(3))
        w.add_robot("blue", 1, -600.0, 0.0, 0.0)
        w.place_ball(-450.0, 0.0)
        for _ in range(200):
            w.set_command("blue-1", 200.0, 30.0, 0.1, None, False)
            w.step()
        out = (w.ball_state(), w.robot_pose("blue-1"))
        w.close()
        return out

    assert run() == run()


def test_a_robot_pushed_hard_falls_lies_and_gets_up(world):
    world.add_robot("blue", 1, -300.0, 0.0, 0.0, WalkNoise(sigma_v=0.0, sigma_omega=0.0))
    world.add_robot("red", 1, 300.0, 0.0, math.pi, WalkNoise(sigma_v=0.0, sigma_omega=0.0))
    fell_at = None
    for k in range(600):
        world.set_command("blue-1", 200.0, 0.0, 0.0, None, False)
        world.set_command("red-1", 200.0, 0.0, 0.0, None, False)
        world.step()
        if any(world.robots[n].fallen for n in ("blue-1", "red-1")):
            fell_at = k
            break
    assert fell_at is not None, "two robots walking into each other for 6 s: nobody fell"
    name = next(n for n in ("blue-1", "red-1") if world.robots[n].fallen)
    other = "red-1" if name == "blue-1" else "blue-1"
    # the fall is put down to the robot that pressed on it: an opponent
    assert [(e[1], e[2]) for e in world.fall_events] == [(n, "red-1" if n == "blue-1" else "blue-1")
                                                        for n in ("blue-1", "red-1") if world.robots[n].fallen]
    world.place_robot(other, 2000.0, 1500.0, 0.0)  # the pusher is taken away
    for _ in range(60):
        world.step()
    start = world.robot_pose(name)
    for _ in range(100):  # lying: commands are refused
        world.set_command(name, 200.0, 0.0, 0.5, None, False)
        world.set_command(other, 0.0, 0.0, 0.0, None, False)
        world.step()
    s = world.sensors(name)
    assert s.fallen and not s.foot_contact_left
    assert abs(abs(s.imu_pitch) - math.pi / 2) < 0.3  # the inertial unit feels it
    x, y, _ = world.robot_pose(name)
    assert math.hypot(x - start[0], y - start[1]) < 80.0
    world.stop_robot("blue-1")
    world.stop_robot("red-1")
    for _ in range(int(world.settings.balance.down_seconds * 100) + 50):
        world.set_command("blue-1", 0.0, 0.0, 0.0, None, False)
        world.set_command("red-1", 0.0, 0.0, 0.0, None, False)
        world.step()
    s = world.sensors(name)
    assert not s.fallen and abs(s.imu_pitch) < 0.1 and abs(s.imu_roll) < 0.1


def test_walking_and_dribbling_alone_does_not_fall(world):
    world.add_robot("blue", 1, -1000.0, 0.0, 0.0)
    world.place_ball(-850.0, 30.0)
    for k in range(1000):
        world.set_command("blue-1", 200.0, 50.0 * math.sin(k * 0.01), 0.4 * math.cos(k * 0.007), None, False)
        world.step()
    assert world.robots["blue-1"].falls == 0
