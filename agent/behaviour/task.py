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
        self._trace_head: tuple[int, str] | None = None
        """(depth, the trace line up to the frame count) of a task showing the default state"""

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
        cls = type(self)
        default = _DEFAULT_STATE.get(cls)
        if default is None:
            default = _DEFAULT_STATE[cls] = cls.state_vars is Task.state_vars and cls.name is Task.name
        if default and "frames" not in self.params:
            # the default state: the parameters (fixed for the task's life), then the frame count
            head = self._trace_head
            if head is None or head[0] != depth:
                params = _fmt(self.params)
                head = self._trace_head = (depth, "  " * depth + cls.__name__ + (params[:-1] + ", " if params else " (") + "frames=")
            ctx.trace.append(f"{head[1]}{self.frames})")
        else:
            ctx.trace.append("  " * depth + self.name + _fmt(self.state_vars()))
        nxt = self.step(ctx)
        sub = self.subtask
        if nxt is not None and (sub is None or type(nxt) is not type(sub) or nxt.params != sub.params):
            self.subtask = sub = nxt
        if sub is not None:
            sub.run(ctx, depth + 1)


_DEFAULT_STATE: dict[type, bool] = {}
"""Per task class: whether it shows the default state (`Task.state_vars` and `Task.name` not overridden)."""


def _fmt(v: dict[str, Any]) -> str:
    if not v:
        return ""
    return " (" + ", ".join([f"{k}={x:.3g}" if isinstance(x, float) else f"{k}={x}" for k, x in v.items()]) + ")"


class Context:
    """What tasks see: the memory blocks of this frame, and the outputs they fill in."""

    def __init__(self, **blocks: Any) -> None:
        self.__dict__.update(blocks)
        self.trace: list[str] = []
