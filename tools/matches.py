"""Matches as a library: run a whole match from Python and ask its logs questions.

    from tools.matches import run_match

    m = run_match(seed=3, half_seconds=30, halves=1, perception="oracle", world_model="simple")
    m.score.blue, m.score.red                      # the final score
    m.truth.ball_x(after=5.0).max()                # where the ball went (mm), from the field log
    m.beliefs("blue-1").pose_error().median()      # how well blue-1 knew where it was (mm)
    m.events("referee")                            # goals, balls out, penalties ...

`run_match(**options)` takes the options of `spl match` as keyword arguments (`half_seconds=30`
for `--half-seconds 30`, `agent_param=["blue-4:Module.name=1"]` for repeatable flags, `json`
is implied); a bad option raises `MatchOptionError` before any process starts. The match runs in
its own processes exactly as `spl match` runs it (`MatchResult.command` reproduces it). A match
that does not end normally raises `MatchFailed` with the run folder and the launcher's message.

Every accessor reads the logs lazily, once: `truth` (the field server's ground truth as
time-indexed numpy arrays), `beliefs(robot)` (pose, ball, role, kick decisions of one robot),
`events(kind)` (referee calls, game states, team-communication fates). Series are aligned on
simulated time (s); positions are mm in the field frame, angles rad.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import uuid
from contextlib import redirect_stderr
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Iterator

import numpy as np

from agent.memory import blocks as _agent_blocks  # noqa: F401 - the agents' log schemas resolve by name
from logs.reader import LogError, read_records
from spl.geometry import wrap_angle
from teamcomm import events as _teamcomm_events  # noqa: F401 - the team-communication log schema


class MatchOptionError(ValueError):
    """An option `run_match` cannot pass on to `spl match` (unknown name, bad value)."""


class MatchFailed(RuntimeError):
    """The match did not end normally; the message names the run folder and the reason."""

    def __init__(self, message: str, run_dir: str, command: list[str]) -> None:
        super().__init__(message)
        self.run_dir = run_dir
        self.command = command


# ================================================================================ series ===


class Series:
    """Values on simulated time: `t` (s) and `values`, with the usual reductions."""

    def __init__(self, t: np.ndarray, values: np.ndarray) -> None:
        self.t = np.asarray(t, dtype=float)
        self.values = np.asarray(values, dtype=float)

    def __len__(self) -> int:
        return len(self.values)

    def __iter__(self) -> Iterator[float]:
        return iter(self.values.tolist())

    def __array__(self, dtype=None, copy=None):
        return self.values if dtype is None else self.values.astype(dtype)

    def __repr__(self) -> str:
        return f"Series({len(self)} values, t {self.t[:1].tolist()}..{self.t[-1:].tolist()})"

    def window(self, after: float | None = None, before: float | None = None) -> "Series":
        keep = np.ones(len(self.t), dtype=bool)
        if after is not None:
            keep &= self.t >= after
        if before is not None:
            keep &= self.t <= before
        return Series(self.t[keep], self.values[keep])

    def at(self, t: float) -> float:
        """The value at the last sample not after `t` (NaN before the first)."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        return float(self.values[i]) if i >= 0 else math.nan

    def _need(self) -> np.ndarray:
        if len(self.values) == 0:
            raise ValueError("the series is empty")
        return self.values

    def median(self) -> float:
        return float(np.median(self._need()))

    def mean(self) -> float:
        return float(np.mean(self._need()))

    def max(self) -> float:
        return float(np.max(self._need()))

    def min(self) -> float:
        return float(np.min(self._need()))

    def percentile(self, q: float) -> float:
        return float(np.percentile(self._need(), q))


# ================================================================================= truth ===


class Truth:
    """The field server's ground truth (one sample per camera tick)."""

    def __init__(self, field_log: str) -> None:
        frames = read_records(field_log, "truth")
        self.t = np.array([t for t, _ in frames])
        truths = [f.truth for _, f in frames]
        self._ball = np.array([[g.ball_x, g.ball_y, g.ball_vx, g.ball_vy] for g in truths]).reshape(-1, 4)
        self._robots: dict[str, np.ndarray] = {}
        for i, g in enumerate(truths):
            for r in g.robots:
                key = f"{r.team}-{r.player}"
                arr = self._robots.setdefault(key, np.full((len(truths), 5), np.nan))
                arr[i] = (r.x, r.y, r.theta, float(r.fallen), float(r.penalized))

    def ball_x(self, after: float | None = None, before: float | None = None) -> Series:
        return Series(self.t, self._ball[:, 0]).window(after, before)

    def ball_y(self, after: float | None = None, before: float | None = None) -> Series:
        return Series(self.t, self._ball[:, 1]).window(after, before)

    def ball_speed(self, after: float | None = None, before: float | None = None) -> Series:
        return Series(self.t, np.hypot(self._ball[:, 2], self._ball[:, 3])).window(after, before)

    def robots(self) -> list[str]:
        return sorted(self._robots)

    def robot(self, name: str) -> dict[str, Series]:
        """x, y, theta, fallen (0/1), penalized (0/1) of one robot, e.g. "blue-2"."""
        if name not in self._robots:
            raise KeyError(f"no robot {name!r} in the truth (robots: {', '.join(self.robots())})")
        a = self._robots[name]
        return {k: Series(self.t, a[:, i]) for i, k in enumerate(("x", "y", "theta", "fallen", "penalized"))}

    @classmethod
    def from_arrays(cls, t: np.ndarray, ball: np.ndarray, robots: dict[str, np.ndarray]) -> "Truth":
        """The truth from arrays: `t` (N,) s, `ball` (N, 4) x, y, vx, vy, `robots` name → (N, 5)
        x, y, theta, fallen, penalized (NaN rows where a robot was not on the field)."""
        truth = cls.__new__(cls)
        truth.t = np.asarray(t, dtype=float)
        truth._ball = np.asarray(ball, dtype=float).reshape(-1, 4)
        truth._robots = {k: np.asarray(v, dtype=float).reshape(-1, 5) for k, v in robots.items()}
        return truth

    def at(self, t: float) -> dict[str, Any]:
        """Ball and every robot at the last truth sample not after `t`."""
        i = max(0, int(np.searchsorted(self.t, t, side="right")) - 1)
        return {"t": float(self.t[i]), "ball": (float(self._ball[i, 0]), float(self._ball[i, 1])),
                "robots": {k: (float(a[i, 0]), float(a[i, 1]), float(a[i, 2])) for k, a in sorted(self._robots.items())
                           if not np.isnan(a[i, 0])}}


# =============================================================================== beliefs ===


class Beliefs:
    """What one robot believed, from its own log."""

    def __init__(self, name: str, log: str, truth: Truth) -> None:
        self.name = name
        self.log = log
        self._truth = truth

    @classmethod
    def from_arrays(cls, name: str, truth: Truth, pose: np.ndarray, ball: np.ndarray,
                    roles: list[tuple[float, str]], kicks: list[tuple[float, str, str]]) -> "Beliefs":
        """Beliefs from arrays (a headless game's trace): `pose` rows t, x, y, theta, valid;
        `ball` rows t, x, y, age, valid; role changes and kick decisions."""
        b = cls(name, "", truth)
        b.__dict__["_pose"] = np.asarray(pose, dtype=float).reshape(-1, 5)
        b.__dict__["_ball"] = np.asarray(ball, dtype=float).reshape(-1, 5)
        b.__dict__["_roles"] = [(float(t), str(r)) for t, r in roles]
        b.__dict__["_kicks"] = [(float(t), str(k), str(why)) for t, k, why in kicks]
        return b

    @cached_property
    def _pose(self) -> np.ndarray:
        rows = [(t, p.x, p.y, p.theta, float(p.valid)) for t, p in read_records(self.log, "RobotPose")]
        return np.array(rows, dtype=float).reshape(-1, 5)

    @cached_property
    def _ball(self) -> np.ndarray:
        rows = [(t, b.x, b.y, b.age, float(b.valid)) for t, b in read_records(self.log, "BallModel")]
        return np.array(rows, dtype=float).reshape(-1, 5)

    @cached_property
    def _trace(self) -> list:
        return read_records(self.log, "BehaviourTrace")

    def pose(self) -> dict[str, Series]:
        a = self._pose
        return {k: Series(a[:, 0], a[:, i]) for i, k in ((1, "x"), (2, "y"), (3, "theta"))}

    def ball(self) -> dict[str, Series]:
        a = self._ball
        return {k: Series(a[:, 0], a[:, i]) for i, k in ((1, "x"), (2, "y"), (3, "age"))}

    @cached_property
    def _roles(self) -> list[tuple[float, str]]:
        out: list[tuple[float, str]] = []
        for t, tr in self._trace:
            if not out or out[-1][1] != tr.role:
                out.append((t, tr.role))
        return out

    @cached_property
    def _kicks(self) -> list[tuple[float, str, str]]:
        return [(t, tr.kick_choice, tr.kick_reason) for t, tr in self._trace if tr.kick_choice]

    def roles(self) -> list[tuple[float, str]]:
        """(time, role) at every change of the robot's role."""
        return list(self._roles)

    def kicks(self) -> list[tuple[float, str, str]]:
        """(time, kick, why) of every kick decision the behaviour logged."""
        return list(self._kicks)

    def _aligned(self, a: np.ndarray, truth_xy) -> tuple[np.ndarray, np.ndarray]:
        """At every truth sample (camera ticks) within the log, the belief row it held then (robots
        log a block when it changes) where it is valid, with that truth."""
        rows, true = [], []
        if len(a):
            held = np.searchsorted(a[:, 0], self._truth.t + 1e-6, side="right") - 1
            for i, j in enumerate(held):
                if j < 0 or self._truth.t[i] > a[-1, 0] + 1e-6 or a[j, 4] <= 0:
                    continue
                tv = truth_xy(i)
                if tv is not None:
                    rows.append(np.concatenate([[self._truth.t[i]], a[j, 1:]]))
                    true.append(tv)
        return np.array(rows).reshape(-1, a.shape[1]), np.array(true).reshape(-1, len(true[0]) if true else 0)

    def pose_error(self) -> Series:
        """mm between the believed and the true position, on camera ticks where the pose is valid."""
        track = self._truth._robots.get(self.name)
        if track is None:
            raise KeyError(f"no robot {self.name!r} in the truth")
        rows, true = self._aligned(self._pose, lambda i: None if np.isnan(track[i, 0]) else track[i, :3])
        if len(rows) == 0:
            return Series(np.array([]), np.array([]))
        return Series(rows[:, 0], np.hypot(rows[:, 1] - true[:, 0], rows[:, 2] - true[:, 1]))

    def heading_error(self) -> Series:
        """rad, absolute, on the same samples as `pose_error`."""
        track = self._truth._robots[self.name]
        rows, true = self._aligned(self._pose, lambda i: None if np.isnan(track[i, 0]) else track[i, :3])
        if len(rows) == 0:
            return Series(np.array([]), np.array([]))
        return Series(rows[:, 0], np.abs(wrap_angle(rows[:, 3] - true[:, 2])))

    def ball_error(self) -> Series:
        """mm between the believed and the true ball, on camera ticks where the ball model is valid."""
        b = self._truth._ball
        rows, true = self._aligned(self._ball, lambda i: b[i, :2])
        if len(rows) == 0:
            return Series(np.array([]), np.array([]))
        return Series(rows[:, 0], np.hypot(rows[:, 1] - true[:, 0], rows[:, 2] - true[:, 1]))


# =============================================================================== results ===


@dataclass(frozen=True)
class Score:
    blue: int
    red: int


@dataclass(frozen=True)
class TeamCommCounts:
    sent: int = 0
    delivered: int = 0
    dropped: int = 0
    rejected: int = 0


@dataclass(frozen=True)
class AgentSummary:
    name: str
    frames: int
    falls: int
    crashed: bool
    restarts: int
    exit_code: int | None
    teamcomm: TeamCommCounts
    penalties: dict[str, int] = field(default_factory=dict)


class SummaryFields:
    """Typed fields of a match's or a headless game's JSON summary (in `self.summary`)."""

    summary: dict

    @property
    def seed(self) -> int:
        return int(self.summary["seed"])

    @property
    def score(self) -> Score:
        return Score(int(self.summary["score"]["blue"]), int(self.summary["score"]["red"]))

    @property
    def goals(self) -> list[dict]:
        return list(self.summary.get("goals", []))

    @property
    def sim_seconds(self) -> float:
        return float(self.summary["sim_seconds"])

    @property
    def real_time_factor(self) -> float:
        return float(self.summary["real_time_factor"])

    @property
    def game_over(self) -> bool:
        return bool(self.summary.get("game_over", False))

    @property
    def ball_trajectory_sha256(self) -> str:
        return str(self.summary.get("ball_trajectory_sha256", ""))

    @property
    def falls_by_cause(self) -> dict[str, int]:
        """Falls by what pressed on the robot most: "teammate", "opponent", "none" (no robot)."""
        return {k: int(v) for k, v in self.summary.get("falls_by_cause", {}).items()}

    @property
    def fall_events(self) -> list[dict]:
        """Every fall: time (s), robot, pressed_by (the robot that pressed on it most, "" none), cause."""
        return list(self.summary.get("fall_events", []))

    @property
    def chasers(self) -> dict[str, dict[str, float]]:
        """Per team, the share of playing time with no chaser, exactly one, two or more (`tools.roles`)."""
        return dict(self.summary["chasers"])


@dataclass
class MatchResult(SummaryFields):
    """The summary of a finished match as typed fields, and lazy access to its logs."""

    summary: dict
    """The launcher's JSON summary, as printed by `spl match --json`."""
    run_dir: str
    command: list[str]
    """The exact command that reproduces this match."""

    @property
    def logs(self) -> dict[str, str]:
        return dict(self.summary["logs"])

    @property
    def agents(self) -> dict[str, AgentSummary]:
        out = {}
        for name, a in self.summary["agents"].items():
            tc = a.get("teamcomm", {})
            out[name] = AgentSummary(name=name, frames=int(a["frames"]), falls=int(a.get("falls", 0)), crashed=bool(a["crashed"]),
                                     restarts=int(a.get("restarts", 0)), exit_code=a.get("exit_code"),
                                     teamcomm=TeamCommCounts(**{k: int(tc.get(k, 0)) for k in ("sent", "delivered", "dropped", "rejected")}),
                                     penalties={str(k): int(v) for k, v in (a.get("penalties") or {}).items()})
        return out

    @property
    def falls(self) -> int:
        return sum(a.falls for a in self.agents.values())

    @cached_property
    def truth(self) -> Truth:
        return Truth(self.logs["field"])

    @cached_property
    def chasers(self) -> dict[str, dict[str, float]]:
        """Per team, the share of playing time with no chaser, exactly one, two or more, from the
        agents' logs (`spl roles`)."""
        from tools.roles import match_chaser_shares

        return match_chaser_shares(self.run_dir)["chasers"]

    def beliefs(self, robot: str) -> Beliefs:
        """One robot's beliefs, e.g. `beliefs("blue-1")`."""
        if robot not in self.logs or robot in ("field", "gamecontroller"):
            robots = ", ".join(n for n in self.logs if n not in ("field", "gamecontroller"))
            raise KeyError(f"no agent log for {robot!r} (robots: {robots})")
        return Beliefs(robot, self.logs[robot], self.truth)

    def events(self, kind: str = "referee") -> list[tuple[float, Any]]:
        """(time, record) of `referee` calls and `placements` (field log), `game_state` changes
        (game controller log), or `teamcomm` fates of every agent (`teamcomm:<robot>` for one)."""
        if kind in ("referee", "placements"):
            return read_records(self.logs["field"], kind)
        if kind == "game_state":
            return read_records(self.logs["gamecontroller"], "game_state")
        if kind == "teamcomm" or kind.startswith("teamcomm:"):
            names = [kind.split(":", 1)[1]] if ":" in kind else [n for n in self.logs if n not in ("field", "gamecontroller")]
            out = []
            for n in names:
                out += read_records(self.logs[n], "teamcomm")
            return sorted(out, key=lambda e: e[0])
        raise ValueError(f"unknown event kind {kind!r} (referee, placements, game_state, teamcomm[:robot])")


# ================================================================================ running ===


def _parser_for(command: str) -> argparse.ArgumentParser:
    if command == "match":
        from tools import launcher

        return launcher.parser()
    if command == "sim":
        from tools.sim import cli

        return cli.parser()
    raise MatchOptionError(f"unknown command {command!r}")


def command_argv(command: str, options: dict[str, Any]) -> list[str]:
    """The `spl <command>` arguments for keyword options, checked by the command's own parser."""
    parser = _parser_for(command)
    actions = {a.dest: a for a in parser._actions if a.option_strings}
    argv: list[str] = []
    for name, value in options.items():
        action = actions.get(name)
        if action is None or name in ("help",):
            known = ", ".join(sorted(d for d in actions if d != "help"))
            raise MatchOptionError(f"unknown option {name!r} for spl {command} (options: {known})")
        flag = action.option_strings[-1]
        if isinstance(action, argparse._StoreTrueAction):
            if not isinstance(value, bool):
                raise MatchOptionError(f"option {name!r} takes True or False, got {value!r}")
            if value:
                argv.append(flag)
        elif isinstance(action, argparse._AppendAction):
            values = value if isinstance(value, (list, tuple)) else [value]
            for v in values:
                argv += [flag, str(v)]
        elif value is True and action.nargs == "?":
            argv.append(flag)  # an optional-value flag given without its value (e.g. burst=True)
        elif value is not None:
            if isinstance(value, (list, tuple)):
                value = ",".join(str(v) for v in value)
            argv += [flag, str(value)]
    err = io.StringIO()
    try:
        with redirect_stderr(err):
            parser.parse_args(argv)
    except SystemExit:
        lines = [ln for ln in err.getvalue().strip().splitlines() if ln.strip()]
        raise MatchOptionError(lines[-1] if lines else f"bad options for spl {command}: {argv}") from None
    return argv


def run_match(*, out: str | None = None, timeout: float | None = None, **options: Any) -> MatchResult:
    """Run a whole match with `spl match`'s options and return its result (see the module doc)."""
    options.pop("json", None)
    match_id = options.pop("match_id", None) or f"api-{uuid.uuid4().hex[:10]}"
    out = os.path.abspath(out or "runs")
    argv = ["match", *command_argv("match", options), "--json", "--out", out, "--match-id", match_id]
    cmd = [sys.executable, "-m", "tools.cli", *argv]
    run_dir = os.path.join(out, match_id)
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise MatchOptionError(f"cannot create the output folder {out}: {exc.strerror}") from None
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        tail = [ln for ln in r.stderr.strip().splitlines() if ln.strip()][-3:]
        raise MatchFailed(f"spl match exited with {r.returncode} (run folder {run_dir}): " + " | ".join(tail), run_dir, cmd)
    try:
        summary = json.loads(r.stdout)
    except ValueError:
        raise MatchFailed(f"spl match printed no summary (run folder {run_dir})", run_dir, cmd) from None
    return MatchResult(summary=summary, run_dir=run_dir, command=cmd)


@dataclass
class GameResult(SummaryFields):
    """A headless game's summary (`spl sim --json`) as typed fields, and its trace (`spl sim
    --trace`: the truth and every robot's beliefs at each camera frame) through the same
    `truth` and `beliefs(robot)` accessors a match has."""

    summary: dict
    command: list[str]
    trace_path: str = ""
    """The game's trace file (`.npz`, `tools/sim/trace.py`), empty when none was written."""

    @property
    def falls(self) -> int:
        f = self.summary.get("falls", 0)
        return int(sum(f.values())) if isinstance(f, dict) else int(f)

    @cached_property
    def _trace(self) -> dict[str, np.ndarray]:
        from tools.sim.trace import load_trace

        if not self.trace_path:
            raise ValueError("this game wrote no trace (run_game(trace=False))")
        return load_trace(self.trace_path)

    @cached_property
    def truth(self) -> Truth:
        d = self._trace
        robots = {k.split("/", 1)[1]: v for k, v in d.items() if k.startswith("robot/")}
        return Truth.from_arrays(d["t"], d["ball"], robots)

    def beliefs(self, robot: str) -> Beliefs:
        d = self._trace
        if f"pose/{robot}" not in d:
            names = sorted(k.split("/", 1)[1] for k in d if k.startswith("pose/"))
            raise KeyError(f"no robot {robot!r} in the game (robots: {', '.join(names)})")
        decisions = json.loads(str(d["decisions"])).get(robot, {})
        return Beliefs.from_arrays(robot, self.truth, d[f"pose/{robot}"], d[f"ball_belief/{robot}"],
                                   decisions.get("roles", []), decisions.get("kicks", []))


def run_game(*, timeout: float | None = None, out: str | None = None, trace: bool = True, **options: Any) -> GameResult:
    """Play a headless game (`spl sim`) with its options as keyword arguments; `MatchOptionError`
    for a bad option before anything starts, `MatchFailed` when the game does not end normally.
    With `trace` (the default) the game's trace goes to `out` (a folder; a temporary one when
    not given) and `truth` / `beliefs(robot)` read it."""
    options.pop("json", None)
    argv = ["sim", *command_argv("sim", options), "--json"]
    trace_path = ""
    if trace:
        folder = out or tempfile.mkdtemp(prefix="spl-game-")
        os.makedirs(folder, exist_ok=True)
        trace_path = os.path.join(folder, f"game-{uuid.uuid4().hex[:8]}.npz")
        argv += ["--trace", trace_path]
    cmd = [sys.executable, "-m", "tools.cli", *argv]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        tail = [ln for ln in r.stderr.strip().splitlines() if ln.strip()][-3:]
        raise MatchFailed(f"spl sim exited with {r.returncode}: " + " | ".join(tail), "", cmd)
    try:
        summary = json.loads(r.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        raise MatchFailed("spl sim printed no summary", "", cmd) from None
    return GameResult(summary=summary, command=cmd, trace_path=trace_path)


__all__ = ["run_match", "run_game", "GameResult", "MatchResult", "MatchOptionError", "MatchFailed", "Series", "Truth", "Beliefs", "Score",
           "AgentSummary", "TeamCommCounts", "command_argv", "LogError"]
