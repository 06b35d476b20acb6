"""Logic modules declare what they read and write.

A module subclass states, as class attributes:

* `requires`: blocks that must be written earlier in this frame (by the interface or a module that
  runs before it),
* `uses`: blocks it reads but that may be last frame's (no ordering constraint),
* `provides`: blocks it writes,
* `thread`: "cognition" (runs on camera frames, 30 Hz) or "motion" (every 10 ms tick),
* `parameters`: defaults for its tunable parameters; a configuration may override them.

Modules never touch Zenoh, PyBullet or files: they read and write `Memory` only.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from agent.memory import Memory

COGNITION = "cognition"
MOTION = "motion"


class Module:
    requires: ClassVar[tuple[type, ...]] = ()
    uses: ClassVar[tuple[type, ...]] = ()
    provides: ClassVar[tuple[type, ...]] = ()
    thread: ClassVar[str] = COGNITION
    parameters: ClassVar[dict[str, Any]] = {}

    def __init__(self, memory: Memory, rng: np.random.Generator, params: dict[str, Any] | None = None):
        self.memory = memory
        self.rng = rng
        unknown = set(params or {}) - set(self.parameters)
        if unknown:
            raise ValueError(f"{type(self).__name__}: unknown parameter(s) {sorted(unknown)}")
        self.params = {**self.parameters, **(params or {})}

    @classmethod
    def name(cls) -> str:
        return cls.__name__

    def update(self) -> None:
        """Run once per frame of this module's thread."""
        raise NotImplementedError
