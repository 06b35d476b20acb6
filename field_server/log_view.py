"""What the field server logs, and the Foxglove views of it.

`FieldLog` stands where the server writes its records (`write(topic, record, t)`): each record
goes to its typed channel (`/field/truth`, `/field/referee`, `/field/placements`,
`/field/game_state`) and the views Foxglove draws are derived from them: the field itself
(`/field/geometry`, a `foxglove.SceneUpdate` written once), the true robots and ball
(`/field/scene`, every truth frame), the robots' frames (`/field/tf`: base, head, cameras) and
the referee's calls and game states as `foxglove.Log` lines (`/field/log`).
"""

from __future__ import annotations

from typing import Any

from logs.recorder import Recorder
from logs.scene import field_scene, game_state_text, log_line, referee_text, truth_scene, truth_transforms
from spl.field import SPL_2011, FieldGeometry


class FieldLog:
    def __init__(self, recorder: Recorder, geometry: FieldGeometry = SPL_2011) -> None:
        self.recorder = recorder
        self.geometry = geometry
        self._field_written = False

    def write(self, topic: str, record: Any, sim_time: float) -> None:
        name = topic.lstrip("/")
        rec = self.recorder
        if not self._field_written:
            rec.write_message("geometry", field_scene(self.geometry, 0.0), 0.0)
            self._field_written = True
        rec.write(name, record, sim_time)
        if name == "truth":
            truth = record.truth
            rec.write_message("scene", truth_scene(truth, sim_time, self.geometry.ball_radius), sim_time)
            rec.write_message("tf", truth_transforms(truth, sim_time), sim_time)
        elif name == "referee":
            rec.write_message("log", log_line(sim_time, referee_text(record), "referee", "warning" if record.kind in ("goal", "penalty") else "info"), sim_time)
        elif name == "game_state":
            rec.write_message("log", log_line(sim_time, game_state_text(record), "game_state"), sim_time)

    def close(self) -> None:
        self.recorder.close()
