"""The agent's core: memory + scheduled modules + recording, independent of any environment.

An environment interface (the simulator over Zenoh, log replay, a headless game) writes the
interface blocks into `memory`, calls `step()`, and reads the command blocks back. The same core
runs unchanged in all of them.
"""

from __future__ import annotations

from typing import Any, Iterable, Protocol

import numpy as np

from agent.config import INTERFACE_BLOCKS, NOT_LOGGED, REGISTRY, ROOTS, AgentConfig
from agent.framework.module import MOTION, Module
from agent.framework.scheduler import Scheduler, select_modules
from agent.memory import Memory
from agent.memory.blocks import FrameInfo, GroundTruth, RobotIdentity
from agent.parameters import data_digests, load_data


class BlockSink(Protocol):
    """Where the runtime writes the blocks of each frame (an MCAP recorder in a match)."""

    def write(self, topic: str, record: Any, sim_time: float) -> None: ...


def block_topic(block_type: type) -> str:
    return f"/{block_type.__name__}"


class AgentRuntime:
    def __init__(
        self,
        identity: RobotIdentity,
        config: AgentConfig,
        seed: int,
        recorder: BlockSink | None = None,
        interface_blocks: Iterable[type] = INTERFACE_BLOCKS,
        registry: Iterable[type[Module]] = REGISTRY,
        roots: Iterable[type] = ROOTS,
        not_logged: Iterable[type] = NOT_LOGGED,
    ) -> None:
        self.memory = Memory()
        self.identity = identity
        self.memory.set(identity)
        self.interface_blocks = tuple(interface_blocks)
        # one generator tree per robot: the match seed, then team and player
        team_key = 0 if identity.team == "blue" else 1
        ss = np.random.SeedSequence(seed, spawn_key=(team_key, identity.player))
        registry = list(registry)
        roots = tuple(roots)
        providers = config.provider_map()
        # the effective parameters of every module (files, calibration, command line) and the
        # contents of the data files the selected modules name
        self.parameters = config.parameter_set(identity.player, registry)
        selected = select_modules(registry, self.interface_blocks, roots, providers)
        params = {m.name(): self.parameters.params(m.name()) for m in selected}
        data = {m.name(): load_data(m, params[m.name()]) for m in selected if m.data_files}
        self.scheduler = Scheduler(self.memory, registry, self.interface_blocks, roots, providers, params, ss, data)
        self.recorder = recorder
        self.not_logged = set(not_logged)
        self.frames = 0

    @property
    def needs_truth(self) -> bool:
        """Whether a selected module reads the ground truth (oracle or ground-truth providers)."""
        return any(GroundTruth in (*m.requires, *m.uses) for m in self.scheduler.order)

    @property
    def has_motion_modules(self) -> bool:
        """Whether a selected module runs on the motion thread (every tick)."""
        return any(m.thread == MOTION for m in self.scheduler.order)

    def module_names(self) -> list[str]:
        return [m.name() for m in self.scheduler.order]

    def parameter_metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata of the running modules: effective parameters, their non-default sources, data files."""
        meta = self.parameters.metadata(self.module_names())
        files: dict[str, str] = {}
        for m in self.scheduler.modules:
            files.update(data_digests(type(m), m.params))
        if files:
            meta["data_files"] = files
        return {name: record for name, record in meta.items() if record}

    def step(self) -> None:
        """Run one tick: cognition modules on camera frames, motion modules always; log what was written."""
        frame = self.memory.get(FrameInfo)
        scheduler = self.scheduler
        if frame.camera_frame:
            scheduler.run_cognition()
        scheduler.run_motion()
        self.frames += 1
        if self.recorder is not None:
            t = frame.sim_time
            for bt in self.memory.take_written():
                if bt in self.not_logged:
                    continue
                self.recorder.write(block_topic(bt), self.memory.get(bt), t)
        else:
            self.memory.clear_written()
