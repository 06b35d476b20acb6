"""The motion engine in PyBullet (FieldWorld): kicks land within tolerance, aborts are clean, the walk tracks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.parameters import build_module
from agent.memory.blocks import MotionRequest
from tools.motion.calibration import KickRig
from agent.motion.kick_engine import KickDistanceModel
from agent.motion.motion_engine import MotionEngine
from tools.motion.harness import MotionHarness
from tools.sim.kick_outcome import kick_once
from field_server.world import FieldWorld
from spl.nao import JOINT_INDEX


@pytest.fixture(scope="module")
def rig():
    r = KickRig(seed=4, model=KickDistanceModel.load())
    yield r
    r.close()


@pytest.mark.parametrize("leg,heading_deg,distance", [
    ("left", 0.0, 800.0),
    ("right", 0.0, 2000.0),
    ("left", -20.0, 1500.0),
    ("right", 25.0, 1200.0),
    ("left", 5.0, 3000.0),
])
def test_kick_lands_within_tolerance(rig, leg, heading_deg, distance):
    res = rig.kick(leg, math.radians(heading_deg), distance, ball_offset=(4.0, -3.0))
    assert res.aborted == ""
    assert res.moved
    assert abs(res.distance - distance) <= 0.25 * distance, res.as_dict()
    assert abs(math.degrees(res.heading) - heading_deg) <= 10.0, res.as_dict()
    assert math.degrees(res.max_tilt) < 5.0  # the robot stays standing
    assert 2.0 <= res.duration <= 3.0


@pytest.mark.parametrize("leg,heading_deg,distance", [("right", 0.0, 1500.0), ("left", -20.0, 3000.0)])
def test_the_fast_kick_lands_like_the_full_one_in_half_the_time(rig, leg, heading_deg, distance):
    res = rig.kick(leg, math.radians(heading_deg), distance, ball_offset=(-3.0, 4.0), fast=True)
    assert res.aborted == "" and res.moved
    assert abs(res.distance - distance) <= 0.25 * distance, res.as_dict()
    assert abs(math.degrees(res.heading) - heading_deg) <= 10.0, res.as_dict()
    assert math.degrees(res.max_tilt) < 5.0  # the robot stays standing
    assert 1.0 <= res.duration <= 1.5  # the full kick: 2.0-3.0 s
    # the foot meets the ball about 0.5 s after the request (the full kick: 1.4 s)
    moved_after = kick_once(rig, leg, math.radians(heading_deg), distance, (0.0, 0.0), fast=True)["moved_after"]
    assert moved_after is not None and 0.4 <= moved_after <= 0.7


def test_out_of_reach_kick_aborts_cleanly(rig):
    h, w = rig.harness, rig.world
    w.place_robot(h.key, -1500.0, 0.0, 0.0)
    w.place_ball(-1500.0 + 360.0, 50.0)
    h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
    h.run(0.2)
    h.request = MotionRequest(stand=True, kick=True, kick_leg="left", kick_distance=2000.0, head_pitch=0.35, camera="bottom")
    active = [h.step().kick_active]
    h.request = MotionRequest(stand=True, head_pitch=0.35, camera="bottom")
    for _ in range(150):
        active.append(h.step().kick_active)
    record = h.module.last_kick
    assert record.plan is None and "out of reach" in record.aborted
    assert active[0] and not active[-1]  # kick_active only while Check Ball ran
    assert sum(active) * 0.01 < 0.5
    bx, by, _, _ = w.ball_state()
    assert math.hypot(bx - (-1140.0), by - 50.0) < 2.0  # untouched
    s = w.sensors(h.key)
    assert not s.fallen and abs(s.imu_pitch) < 0.05
    # the engine walks again afterwards
    h.request = MotionRequest(stand=False, walk_vx=150.0)
    h.run(0.5)
    assert h.last_command.walk_vx > 100.0


def _walk_trial(vx, vy, omega, seconds):
    world = FieldWorld(np.random.default_rng(0))
    try:
        h = MotionHarness(world, lambda mem: build_module(MotionEngine, mem, np.random.default_rng(1)), np.random.default_rng(2), x=-2000.0)
        h.request = MotionRequest(stand=False, walk_vx=vx, walk_vy=vy, walk_omega=omega)
        h.run(1.0)  # past the acceleration ramp
        x0, y0, t0 = world.robot_pose(h.key)
        lifts, yaw = [], 0.0
        prev = t0
        for _ in range(int(seconds / 0.01)):
            cmd = h.step()
            lifts.append(cmd.joint_targets[JOINT_INDEX["LKneePitch"]])
            _, _, th = world.robot_pose(h.key)
            yaw += (th - prev + math.pi) % (2 * math.pi) - math.pi
            prev = th
        x1, y1, _ = world.robot_pose(h.key)
        c, s = math.cos(-t0), math.sin(-t0)
        dx, dy = x1 - x0, y1 - y0
        return (c * dx - s * dy) / seconds, (s * dx + c * dy) / seconds, yaw / seconds, lifts
    finally:
        world.close()


@pytest.mark.parametrize("command", [(150.0, 0.0, 0.0), (0.0, 80.0, 0.0), (-80.0, 0.0, 0.0), (0.0, 0.0, 0.8)])
def test_walk_tracks_commanded_velocity_within_10_percent(command):
    vx, vy, om, knees = _walk_trial(*command, seconds=2.0)
    for want, got in zip(command, (vx, vy, om)):
        if want != 0.0:
            assert abs(got - want) <= 0.1 * abs(want), (command, (vx, vy, om))
    # the legs visibly step: knee targets swing by more than 10 degrees
    assert max(knees) - min(knees) > math.radians(10.0)


def test_head_follows_targets_at_the_speed_limit_and_stands_still_without_walk():
    world = FieldWorld(np.random.default_rng(0))
    try:
        h = MotionHarness(world, lambda mem: build_module(MotionEngine, mem, np.random.default_rng(1)), np.random.default_rng(2))
        h.request = MotionRequest(stand=True, head_yaw=1.5, head_pitch=-2.0, camera="top")
        cmd = h.step()
        yaw1 = cmd.joint_targets[JOINT_INDEX["HeadYaw"]]
        assert 0.0 < yaw1 <= math.radians(400.0) * 0.01 + 1e-9
        h.run(1.0)
        cmd = h.last_command
        assert cmd.joint_targets[JOINT_INDEX["HeadYaw"]] == pytest.approx(1.5)
        assert cmd.joint_targets[JOINT_INDEX["HeadPitch"]] == pytest.approx(math.radians(-38.5))  # clamped
        assert cmd.walk_vx == cmd.walk_vy == cmd.walk_omega == 0.0 and cmd.camera == "top"
    finally:
        world.close()
