"""The report's task hierarchy: tasks call sub-tasks, keep state, and leave a trace each frame.

A task's `run(ctx)` may return a sub-task to run (a new one, or None to keep running the one it
called last frame). Every call is written to the trace with the task's state variables, so the
behaviour log shows why the robot did what it did (report §7, Figure 9).
"""

from __future__ import annotations

from typing import Any


class Task:
    """A behaviour task. Subclasses implement `step(ctx)` and may keep state in attributes."""

    def __init__(self, **params: Any) -> None:
        self.params = params
        self.subtask: Task | None = None
        self.frames = 0

    @property
    def name(self) -> str:
        return type(self).__name__

    def state_vars(self) -> dict[str, Any]:
        """State shown in the trace; by default the parameters and frame count."""
        return {**self.params, "frames": self.frames}

    def step(self, ctx: "Context") -> "Task | None":
        """Do this frame's work; return a sub-task to switch to, or None to keep the current one."""
        return None

    def finished(self, ctx: "Context") -> bool:
        return False

    def run(self, ctx: "Context", depth: int = 0) -> None:
        self.frames += 1
        ctx.trace.append("  " * depth + self.name + _fmt(self.state_vars()))
        nxt = self.step(ctx)
        if nxt is not None and (self.subtask is None or type(nxt) is not type(self.subtask) or nxt.params != self.subtask.params):
            self.subtask = nxt
        if self.subtask is not None:
            self.subtask.run(ctx, depth + 1)


def _fmt(v: dict[str, Any]) -> str:
    if not v:
        return ""
    parts = []
    for k, x in v.items():
        parts.append(f"{k}={x:.3g}" if isinstance(x, float) else f"{k}={x}")
    return " (" + ", ".join(parts) + ")"


class Context:
    """What tasks see: the memory blocks of this frame, and the outputs they fill in."""

    def __init__(self, **blocks: Any) -> None:
        self.__dict__.update(blocks)
        self.trace: list[str] = []
