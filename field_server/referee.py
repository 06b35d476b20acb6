"""The automatic referee: watches the ball and reports goals and balls out to the game controller.

It reports each goal and each ball out once; after that it stays quiet until the ball has been
placed back on the field (the game controller decides where).
"""

from __future__ import annotations

from dataclasses import dataclass

from spl.field import SPL_2011, FieldGeometry
from spl.protocol import RefereeEvent


@dataclass
class AutoReferee:
    geometry: FieldGeometry = SPL_2011
    last_touch_team: str = ""
    last_touch_player: int = 0
    _waiting_for_placement: bool = False

    def touched(self, team: str, player: int) -> None:
        self.last_touch_team, self.last_touch_player = team, player

    def ball_placed(self) -> None:
        """The ball was put back on the field: watch again, nobody touched it yet."""
        self._waiting_for_placement = False
        self.last_touch_team, self.last_touch_player = "", 0

    def observe(self, x: float, y: float, sim_time: float) -> list[RefereeEvent]:
        """Look at the ball (field mm) and report what happened."""
        if self._waiting_for_placement:
            return []
        g = self.geometry
        goal = g.ball_in_goal(x, y)
        if goal is not None:
            self._waiting_for_placement = True
            return [RefereeEvent(kind="goal", goal_colour=goal, x=x, y=y, last_touch_team=self.last_touch_team,
                                 last_touch_player=self.last_touch_player, sim_time=sim_time)]
        out = g.ball_out(x, y)
        if out is not None:
            self._waiting_for_placement = True
            return [RefereeEvent(kind="ball_out", out_side=out, x=x, y=y, last_touch_team=self.last_touch_team,
                                 last_touch_player=self.last_touch_player, sim_time=sim_time)]
        return []
