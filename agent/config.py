"""Which module provides which block: the agent's configuration.

`--perception` and `--world-model` choose providers; everything else follows from the modules'
declarations (see `agent.framework.scheduler`). Adding a provider means registering its module
here and naming it in a provider set.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from agent.behaviour.basic_soccer import BasicSoccerBehaviour
from agent.framework.module import Module
from agent.memory.blocks import (
    FrameInfo,
    GameState,
    GroundTruth,
    MotionCommand,
    RobotIdentity,
    SensorReadings,
    TeamMessagesIn,
)
from agent.motion.basic_motion import BasicMotion
from agent.perception.oracle import OraclePerception
from agent.world_model.ground_truth import GroundTruthWorldModel
from agent.world_model.simple import SimpleWorldModel

REGISTRY: list[type[Module]] = [
    OraclePerception,
    SimpleWorldModel,
    GroundTruthWorldModel,
    BasicSoccerBehaviour,
    BasicMotion,
]
"""Every module an agent can run."""

INTERFACE_BLOCKS: tuple[type, ...] = (FrameInfo, RobotIdentity, SensorReadings, GameState, TeamMessagesIn, GroundTruth)
"""Blocks the environment interface writes (the percepts, in the report's sense)."""

ROOTS: tuple[type, ...] = (MotionCommand,)
"""Blocks the environment interface reads: what the logic must produce."""

PERCEPTION_PROVIDERS: dict[str, dict[str, str]] = {
    "oracle": {b: "OraclePerception" for b in ("BallPercept", "GoalPercept", "FieldFeaturePercept", "RobotPercept")},
}
WORLD_MODEL_PROVIDERS: dict[str, dict[str, str]] = {
    "simple": {b: "SimpleWorldModel" for b in ("RobotPose", "BallModel", "OpponentModel")},
    "ground_truth": {b: "GroundTruthWorldModel" for b in ("RobotPose", "BallModel", "OpponentModel")},
}
NOT_LOGGED: tuple[type, ...] = (GroundTruth,)
"""Blocks never written to agent logs (ground truth belongs to the field server's log)."""


@dataclass
class AgentConfig:
    perception: str = "oracle"
    world_model: str = "simple"
    providers: dict[str, str] = field(default_factory=dict)
    """Extra per-block overrides, block name -> module name."""
    parameters: dict[str, dict] = field(default_factory=dict)
    """Per-module parameter overrides."""

    def provider_map(self) -> dict[str, str]:
        if self.perception not in PERCEPTION_PROVIDERS:
            raise ValueError(f"unknown perception {self.perception!r} (choose from {', '.join(PERCEPTION_PROVIDERS)})")
        if self.world_model not in WORLD_MODEL_PROVIDERS:
            raise ValueError(f"unknown world model {self.world_model!r} (choose from {', '.join(WORLD_MODEL_PROVIDERS)})")
        return {**PERCEPTION_PROVIDERS[self.perception], **WORLD_MODEL_PROVIDERS[self.world_model], **self.providers}
