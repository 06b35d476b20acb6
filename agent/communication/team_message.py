"""What a robot tells its teammates: its pose, its ball belief, recently updated opponents, its role.

The module only fills `TeamMessageOut`; the environment interface decides when to send it (rate
or budget policy) and the team-comm layer encodes it.
"""

from __future__ import annotations

import math
from operator import attrgetter

from agent.framework.module import COGNITION, Module
from agent.memory.blocks import BallModel, BehaviourTrace, GameState, OpponentModel, RobotIdentity, RobotPose, SensorReadings, TeamMessageOut
from spl.records import integer, quantity, record


_age = attrgetter("age")


@record
class TeamMessageParams:
    """What goes into the team message."""

    opponent_max_age: float = quantity(1.0, "s", "share only opponents updated this recently")
    max_opponents: int = integer(4, "", "most opponents in one message (the most recently updated)")


class TeamMessageComposer(Module):
    requires = (RobotPose, BallModel, OpponentModel, RobotIdentity, GameState)
    uses = (BehaviourTrace, SensorReadings)
    provides = (TeamMessageOut,)
    thread = COGNITION
    Params = TeamMessageParams

    def update(self) -> None:
        m = self.memory
        pose = m.get(RobotPose)
        ball = m.get(BallModel)
        ident = m.get(RobotIdentity)
        gs = m.get(GameState)
        ti = gs.team_info(ident.team)
        penalized = ti.penalized(ident.player)
        cov = pose.covariance if len(pose.covariance) == 9 else [0.0] * 9
        sigma = math.sqrt(max(0.0, 0.5 * (cov[0] + cov[4])))
        max_age = self.params.opponent_max_age
        recent = [o for o in m.get(OpponentModel).opponents if o.age <= max_age]
        recent.sort(key=_age)  # stable: equal ages keep the model's order
        m.set(TeamMessageOut(
            x=pose.x, y=pose.y, theta=pose.theta, pose_sigma=sigma,
            ball_x=ball.x, ball_y=ball.y, ball_vx=ball.vx, ball_vy=ball.vy,
            ball_covariance=list(ball.covariance), ball_age=ball.age if ball.valid else 1e9,
            opponents=recent[: self.params.max_opponents],
            role=m.get(BehaviourTrace).role, fallen=m.get(SensorReadings).fallen, penalized=penalized,
        ))
