"""A headless game's trace: the truth and every robot's beliefs at each camera frame, in one file.

A headless game writes no MCAP logs (it is meant to be fast); `spl sim --trace FILE.npz` keeps what
a test asks of a game afterwards: where the ball and every robot truly were (mm, rad, field
frame), what each robot believed of itself and the ball, its role and its kick decisions. The
file is a NumPy archive (`numpy.savez_compressed`):

| array | shape | meaning |
|---|---|---|
| `t` | (N,) | simulated time of each camera frame, s |
| `ball` | (N, 4) | true ball x, y (mm), vx, vy (mm/s) |
| `robot/<team>-<player>` | (N, 5) | true x, y (mm), theta (rad), fallen, penalized (0/1) |
| `pose/<robot>` | (N, 5) | t, believed x, y, theta, valid (`RobotPose`) |
| `ball_belief/<robot>` | (N, 5) | t, believed ball x, y (mm), age (s), valid (`BallModel`) |
| `decisions` | () | JSON: per robot, role changes [t, role] and kick decisions [t, kick, why] |

`tools.matches.GameResult` reads it into the same `Truth` and `Beliefs` accessors a match has.
"""

from __future__ import annotations

import json
import os

import numpy as np

from agent.memory.blocks import BallModel, BehaviourTrace, RobotPose

ROBOT_COLUMNS = ("x", "y", "theta", "fallen", "penalized")


class TraceError(ValueError):
    """A trace file that cannot be written or read."""


class GameTrace:
    """Collects one row per camera frame; use as (or inside) `HeadlessGame.on_frame`."""

    def __init__(self, path: str) -> None:
        if not path.endswith(".npz"):
            raise TraceError(f"trace file must end in .npz, got {path!r}")
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise TraceError(f"no folder {folder!r} for the trace file")
        self.path = path
        self.t: list[float] = []
        self.ball: list[tuple[float, float, float, float]] = []
        self.robots: dict[str, list[tuple]] = {}
        self.pose: dict[str, list[tuple]] = {}
        self.ball_belief: dict[str, list[tuple]] = {}
        self.roles: dict[str, list[list]] = {}
        self.kicks: dict[str, list[list]] = {}

    def __call__(self, game) -> None:
        w = game.world
        t = round(w.sim_time, 6)
        self.t.append(t)
        self.ball.append((w.ball[0], w.ball[1], w.ball_vel[0], w.ball_vel[1]))
        for key, body in w.robots.items():
            self.robots.setdefault(key, []).append((body.x, body.y, body.theta, float(body.fallen), float(body.penalized))
                                                   if body.active else (np.nan,) * 5)
        for r in game.robots:
            mem = r.interface.memory
            p = mem.get(RobotPose)
            self.pose.setdefault(r.key, []).append((t, p.x, p.y, p.theta, float(p.valid)))
            b = mem.get(BallModel)
            self.ball_belief.setdefault(r.key, []).append((t, b.x, b.y, b.age, float(b.valid)))
            tr = mem.get(BehaviourTrace)
            roles = self.roles.setdefault(r.key, [])
            if tr.role and (not roles or roles[-1][1] != tr.role):
                roles.append([t, tr.role])
            if tr.kick_choice:
                kicks = self.kicks.setdefault(r.key, [])
                if not kicks or kicks[-1][1:] != [tr.kick_choice, tr.kick_reason]:
                    kicks.append([t, tr.kick_choice, tr.kick_reason])

    def save(self) -> str:
        arrays: dict[str, np.ndarray] = {"t": np.array(self.t, dtype=float),
                                         "ball": np.array(self.ball, dtype=float).reshape(-1, 4)}
        for key, rows in self.robots.items():
            arrays[f"robot/{key}"] = np.array(rows, dtype=float).reshape(-1, 5)
        for key, rows in self.pose.items():
            arrays[f"pose/{key}"] = np.array(rows, dtype=float).reshape(-1, 5)
        for key, rows in self.ball_belief.items():
            arrays[f"ball_belief/{key}"] = np.array(rows, dtype=float).reshape(-1, 5)
        decisions = {key: {"roles": self.roles.get(key, []), "kicks": self.kicks.get(key, [])} for key in self.pose}
        arrays["decisions"] = np.array(json.dumps(decisions))
        try:
            np.savez_compressed(self.path, **arrays)
        except OSError as exc:
            raise TraceError(f"cannot write {self.path!r}: {exc}") from None
        return self.path


def load_trace(path: str) -> dict[str, np.ndarray]:
    """The arrays of a trace file; `TraceError` naming the file when it is missing or damaged."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise TraceError(f"{path}: not a readable game trace ({exc})") from None
    if "t" not in data or "ball" not in data or "decisions" not in data:
        raise TraceError(f"{path}: not a game trace (no t, ball or decisions array)")
    return data
