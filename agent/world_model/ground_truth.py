"""Ground-truth world model: the true poses of the robot, the ball and the opponents.

The report's behaviour simulation fills the world model with the truth; this provider does the
same by configuration (`--world-model ground_truth`), for fast strategy games and as a baseline.
"""

from __future__ import annotations

import math

from agent.framework.module import COGNITION, Module
from agent.memory.blocks import BallModel, GroundTruth, OpponentModel, RobotIdentity, RobotPose, TrackedRobot
from spl.records import quantity, record


@record
class GroundTruthParams:
    """The variances the true world model reports (small: it is the truth)."""

    position_variance: float = quantity(1.0, "mm^2", "variance of the robot's, the ball's and the opponents' positions")
    heading_variance: float = quantity(1e-6, "rad^2", "variance of the robot's heading")
    velocity_variance: float = quantity(1.0, "mm^2/s^2", "variance of the opponents' velocities")


class GroundTruthWorldModel(Module):
    requires = (GroundTruth, RobotIdentity)
    provides = (RobotPose, BallModel, OpponentModel)
    thread = COGNITION
    Params = GroundTruthParams

    def update(self) -> None:
        truth = self.memory.get(GroundTruth)
        ident = self.memory.get(RobotIdentity)
        team, player = ident.team, ident.player
        for me in truth.robots:
            if me.team == team and me.player == player:
                break
        else:
            return
        pv, hv, vv = self.params.position_variance, self.params.heading_variance, self.params.velocity_variance
        self.memory.set(RobotPose(x=me.x, y=me.y, theta=me.theta, covariance=[pv, 0, 0, 0, pv, 0, 0, 0, hv], valid=True, models=1))
        c, s = math.cos(-me.theta), math.sin(-me.theta)
        dx, dy = truth.ball_x - me.x, truth.ball_y - me.y
        self.memory.set(BallModel(x=truth.ball_x, y=truth.ball_y, vx=truth.ball_vx, vy=truth.ball_vy,
                                  rel_x=c * dx - s * dy, rel_y=s * dx + c * dy, covariance=[pv, 0, 0, pv], age=0.0, valid=True))
        self.memory.set(OpponentModel(opponents=[
            TrackedRobot(x=r.x, y=r.y, covariance=[pv, 0, 0, 0, 0, pv, 0, 0, 0, 0, vv, 0, 0, 0, 0, vv])
            for r in truth.robots if r.team != team and r.active and not r.penalized
        ]))
