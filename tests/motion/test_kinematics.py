"""Leg kinematics: forward kinematics matches the simulated robot, the inverse kinematics round-trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.motion.kinematics import (
    LEG_JOINTS,
    FootPose,
    foot_rotation,
    leg_forward,
    leg_inverse,
    leg_inverse_free_roll,
)
from field_server.world import FieldWorld
from spl.nao import JOINT_INDEX, JOINT_LIMITS, NAO, STAND_TORSO_HEIGHT, stand_posture


def test_forward_kinematics_matches_pybullet_link_states():
    world = FieldWorld(np.random.default_rng(0))
    try:
        robot = world.add_robot("blue", 1, 300.0, -200.0, 0.7)
        p = world.p
        rng = np.random.default_rng(3)
        for _ in range(40):
            for side in "LR":
                q = [rng.uniform(*JOINT_LIMITS[side + n]) for n in LEG_JOINTS]
                for n, v in zip(LEG_JOINTS, q):
                    p.resetJointState(robot.body, JOINT_INDEX[side + n], v)
                link = p.getLinkState(robot.body, JOINT_INDEX[side + "AnkleRoll"], computeForwardKinematics=True)
                base_pos, base_orn = p.getBasePositionAndOrientation(robot.body)
                r_base = np.array(p.getMatrixFromQuaternion(base_orn)).reshape(3, 3)
                r_foot = r_base.T @ np.array(p.getMatrixFromQuaternion(link[5])).reshape(3, 3)
                ankle = r_base.T @ (np.array(link[4]) - np.array(base_pos)) * 1000.0
                sole = ankle + r_foot @ np.array([0.0, 0.0, -NAO.foot_height])
                fk = leg_forward(side, q)
                assert np.max(np.abs(fk.position - sole)) < 0.05  # mm
                assert np.max(np.abs(fk.rotation - r_foot)) < 1e-4
    finally:
        world.close()


def test_stand_posture_puts_the_soles_on_the_ground():
    q = stand_posture()
    for side, y in (("L", NAO.hip_offset_y), ("R", -NAO.hip_offset_y)):
        fk = leg_forward(side, [q[JOINT_INDEX[side + n]] for n in LEG_JOINTS])
        assert fk.position[2] == pytest.approx(-STAND_TORSO_HEIGHT, abs=1e-6)
        assert fk.position[1] == pytest.approx(y, abs=1e-6)


def test_inverse_kinematics_round_trip_over_the_workspace():
    """FK of the IK solution reaches the target within 1 mm wherever the solution is valid."""
    ground = -STAND_TORSO_HEIGHT
    checked = 0
    worst = 0.0
    for side, s in (("L", 1.0), ("R", -1.0)):
        for x in np.linspace(-100.0, 120.0, 12):
            for y in np.linspace(s * 10.0, s * 130.0, 7):
                for lift in (0.0, 20.0, 50.0, 90.0):
                    for yaw in (-0.5, 0.0, 0.4):
                        for pitch in (-0.2, 0.0, 0.4):
                            pose = FootPose(np.array([x, y, ground + lift]), foot_rotation(yaw, pitch, 0.0))
                            sol = leg_inverse(side, pose)
                            if not sol.valid:
                                continue
                            fk = leg_forward(side, sol.angles)
                            err = float(np.linalg.norm(fk.position - pose.position))
                            assert err < 1.0, (side, x, y, lift, yaw, pitch, err)
                            assert np.max(np.abs(fk.rotation - pose.rotation)) < 1e-6
                            worst = max(worst, err)
                            checked += 1
    assert checked > 1000  # the workspace is mostly reachable
    assert worst < 1e-6


def test_inverse_kinematics_round_trip_from_random_joint_angles():
    rng = np.random.default_rng(11)
    for _ in range(500):
        for side in "LR":
            q = [rng.uniform(*JOINT_LIMITS[side + n]) for n in LEG_JOINTS]
            q[3] = abs(q[3])  # the knee's bent branch is the one the IK returns
            target = leg_forward(side, q)
            sol = leg_inverse(side, target)
            fk = leg_forward(side, sol.angles)
            assert np.linalg.norm(fk.position - target.position) < 1.0
            assert np.allclose(sol.angles, q, atol=1e-6)


def test_out_of_reach_target_is_reported():
    sol = leg_inverse("L", FootPose.flat(0.0, 50.0, -400.0))
    assert not sol.reachable and not sol.valid


def test_free_roll_respects_the_ankle_roll_limit_and_keeps_the_sole_point():
    pose = FootPose.flat(30.0, 120.0, -STAND_TORSO_HEIGHT + 12.0, yaw=math.radians(-30.0))
    assert not leg_inverse("L", pose).within_limits
    sol, reached = leg_inverse_free_roll("L", pose)
    assert sol.valid
    fk = leg_forward("L", sol.angles)
    assert np.linalg.norm(fk.position - pose.position) < 1.0
    # the toe still points along the requested yaw
    assert math.atan2(fk.rotation[1, 0], fk.rotation[0, 0]) == pytest.approx(math.radians(-30.0), abs=math.radians(1.0))
