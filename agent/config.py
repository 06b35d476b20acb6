"""Which modules an agent can run, which provide which block, and with which parameters.

`--perception`, `--world-model` and `--motion` choose provider sets of `config/providers.toml`;
everything else follows from the modules' declarations (see `agent.framework.scheduler`). Adding
a provider means registering its module here, naming it in a provider set and generating its
default parameter file (`spl params --write-defaults`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from agent.behaviour.basic_soccer import BasicSoccerBehaviour
from agent.behaviour.soccer import SoccerBehaviour
from agent.vision.camera_matrix import CameraMatrixProvider
from agent.communication.team_message import TeamMessageComposer
from agent.localization.module import MultiModelLocalization
from agent.framework.module import Module
from agent.memory.blocks import (
    FrameInfo,
    GameState,
    GroundTruth,
    MotionCommand,
    RobotIdentity,
    SensorReadings,
    TeamMessageOut,
    TeamMessagesIn,
)
from agent.memory.vision_blocks import CameraImage
from agent.motion.basic_motion import BasicMotion
from agent.motion.light import LightMotion
from agent.motion.motion_engine import MotionEngine
from agent.opponents.module import OpponentTracker
from agent.parameters import (
    CALIBRATION,
    ParameterSet,
    command_line_layer,
    default_layer,
    load_team_config,
    provider_groups,
    recorded_layer,
    values_layer,
)
from agent.perception.oracle import OraclePerception, OracleRobotPerception
from agent.vision.module import VisionPerception
from agent.world_model.ground_truth import GroundTruthWorldModel
from agent.world_model.simple import SimpleWorldModel
from agent.world_model.team_ball import TeamBallFusion

REGISTRY: list[type[Module]] = [
    OraclePerception,
    OracleRobotPerception,
    CameraMatrixProvider,
    VisionPerception,
    SimpleWorldModel,
    GroundTruthWorldModel,
    MultiModelLocalization,
    OpponentTracker,
    TeamBallFusion,
    BasicSoccerBehaviour,
    SoccerBehaviour,
    TeamMessageComposer,
    BasicMotion,
    MotionEngine,
    LightMotion,
]
"""Every module an agent can run."""

INTERFACE_BLOCKS: tuple[type, ...] = (FrameInfo, RobotIdentity, SensorReadings, GameState, TeamMessagesIn, GroundTruth, CameraImage)
"""Blocks the environment interface writes (the percepts, in the report's sense)."""

ROOTS: tuple[type, ...] = (MotionCommand, TeamMessageOut)
"""Blocks the environment interface reads: what the logic must produce."""

NOT_LOGGED: tuple[type, ...] = (GroundTruth, CameraImage)
"""Blocks the runtime does not log each frame: ground truth belongs to the field server's log;
camera images are logged by the interface at a chosen rate (they are 600 KB each)."""


MODULES: dict[str, type[Module]] = {m.name(): m for m in REGISTRY}
"""The registered modules by name (the names of their config files)."""

COLOUR_TABLE_ATTACHMENT = "colortable.npz"
"""Name of the attachment holding a robot's colour table in its log (a compressed `.npz` archive
with the table as `vuy`, `ColourTable.to_bytes(compressed=True)`; `ColourTable.from_bytes` reads it)."""

HEADLESS_ONLY: dict[str, set[str]] = {"motion": {"light"}}
"""Provider sets that only the headless game's interface can serve (the light world carries out
light motion's kicks); a match's agents do not offer them."""

SELECTIONS = {"perception": "perception", "world_model": "world model", "behaviour": "behaviour", "motion": "motion"}
"""The provider groups of `config/providers.toml` an agent selects one set of."""


@dataclass
class AgentConfig:
    """What an agent runs and with which parameters.

    Provider sets (`perception`, `world_model`, `motion`) name sets of `config/providers.toml`
    (None: the file's default). Parameters come in layers (`agent.parameters`): the default files,
    the team's config folder, the robot's own calibration, the team folder's robot files, the
    parameters recorded in a log (replay), then `params` (`--param Module.key=value`).
    """

    perception: str | None = None
    """Percept provider set: "vision" (camera images and the vision pipeline) or "oracle"."""
    world_model: str | None = None
    """Pose, ball and opponent provider set: "ukf", "simple" or "ground_truth"."""
    behaviour: str | None = None
    """Behaviour provider set: "soccer" (the report's section 7) or "basic" (the baseline)."""
    motion: str | None = None
    """MotionCommand provider set: "engine" (IK walk + kick engine) or "basic"."""
    providers: dict[str, str] = field(default_factory=dict)
    """Extra per-block overrides, block name -> module name."""
    team_config: str | None = None
    """The team's config folder (`<Module>.toml` files, `robots/<player>/<Module>.toml`)."""
    params: list[str] = field(default_factory=list)
    """`Module.key=value` items, applied last."""
    calibration: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Values the robot measured of itself ({module: {key: value}}), e.g. its camera's mounting offsets."""
    recorded: dict[str, str] | None = None
    """The `parameters` metadata of a log (module -> JSON), for a replay with the recorded parameters."""
    recorded_from: str = ""

    def selection(self) -> dict[str, str]:
        """The chosen provider set of each group (the file's default where none is named)."""
        groups = provider_groups()
        out = {}
        for group, label in SELECTIONS.items():
            chosen = getattr(self, group)
            g = groups[group]
            if chosen is None:
                chosen = g.default
            if chosen not in g.sets:
                raise ValueError(f"unknown {label} {chosen!r} (choose from {', '.join(g.sets)})")
            out[group] = chosen
        return out

    def provider_map(self) -> dict[str, str]:
        groups = provider_groups()
        out: dict[str, str] = {}
        for group, chosen in self.selection().items():
            out.update(groups[group].sets[chosen])
        return {**out, **self.providers}

    def parameter_set(self, player: int, registry: Iterable[type[Module]] = REGISTRY) -> ParameterSet:
        """Every module's effective parameters for this robot; `ParameterError` for a bad file or value."""
        modules = {m.name(): m for m in registry}
        layers = [default_layer(modules)]
        robot = None
        if self.team_config:
            team = load_team_config(self.team_config, modules)
            layers.append(team.team)
            robot = team.robots.get(player)
        if self.calibration:
            layers.append(values_layer(CALIBRATION, self.calibration, modules, "measured by the robot"))
        if robot is not None:
            layers.append(robot)
        if self.recorded is not None:
            layers.append(recorded_layer(self.recorded, modules, self.recorded_from or "the log"))
        if self.params:
            layers.append(command_line_layer(self.params, modules))
        return ParameterSet(modules, layers)
