"""How right were the robots? Agents' logged beliefs against the field server's ground truth.

`spl accuracy RUN_DIR [--json]` pairs each agent's `RobotPose`, `BallModel` and `BallPercept`
(held between the frames where they did not change) with the `truth` frames of `field.mcap` and reports pose error
(median and 90th percentile, mm and degrees), ball belief error, ball percept ground error, and the
share of frames each agent saw the ball. Only frames in the playing state are counted when the
game controller's log is there (robots are carried around by the referee otherwise), and not
frames in which the robot lies on the ground.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from agent.memory import blocks as _agent_blocks  # noqa: F401 - the agent's blocks resolve by schema name
from logs.reader import Held, LogError, read_records
from spl.cliutil import ArgumentParser, fail
from spl.geometry import wrap_angle



def playing_intervals(run_dir: str) -> list[tuple[float, float]] | None:
    """(start, end) s of every stretch in the playing state, from the game controller's log; None
    without that log (end inf: playing when the log ends)."""
    path = os.path.join(run_dir, "gamecontroller.mcap")
    if not os.path.exists(path):
        return None
    out, start = [], None
    for t, gs in read_records(path, "game_state"):
        if gs.state == "playing" and start is None:
            start = t
        elif gs.state != "playing" and start is not None:
            out.append((start, t))
            start = None
    if start is not None:
        out.append((start, float("inf")))
    return out


def agent_logs(run_dir: str) -> list[str]:
    """The agents of a match folder with a log (`blue-1`, ...), sorted; none raises `LogError`."""
    agents = sorted(f[:-5] for f in os.listdir(run_dir) if f.endswith(".mcap") and f[:-5].split("-")[0] in ("blue", "red"))
    if not agents:
        raise LogError(f"{run_dir}: no agent logs (blue-N.mcap, red-N.mcap)")
    return agents


def run_folder_command(prog: str, description: str, compute, show, argv: list[str]) -> int:
    """The command line of a tool that reads one match folder: `compute(run_dir)` gives a dict
    (printed with `--json`, else by `show`); a missing folder or a `LogError` is a clear error."""
    p = ArgumentParser(prog=prog, description=description)
    p.add_argument("run_dir", help="a match folder (runs/<match-id>)")
    p.add_argument("--json", action="store_true", help="the figures as JSON")
    args = p.parse_args(argv)
    if not os.path.isdir(args.run_dir):
        return fail(prog, f"{args.run_dir}: no such folder")
    try:
        out = compute(args.run_dir)
    except LogError as exc:
        return fail(prog, str(exc), code=1)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        show(out)
    return 0


def _stats(values: list[float]) -> dict:
    if not values:
        return {"n": 0}
    a = np.asarray(values)
    return {"n": int(a.size), "median": round(float(np.median(a)), 2), "p90": round(float(np.percentile(a, 90)), 2)}


def agent_accuracy(run_dir: str, agent: str, settle: float = 2.0) -> dict:
    """Errors of one agent's beliefs; `settle` s after each kick-off are skipped (placements)."""
    truth = read_records(os.path.join(run_dir, "field.mcap"), "truth")
    team, player = agent.split("-")
    player = int(player)
    log = os.path.join(run_dir, f"{agent}.mcap")
    playing = playing_intervals(run_dir)

    def counted(t: float) -> bool:
        if playing is None:
            return True
        return any(a + settle <= t < b for a, b in playing)

    pos_err, ang_err, ball_err, percept_err, seen, frames = [], [], [], [], 0, 0
    # the robot logs a block when it changes: at every truth frame its belief is the last one logged
    poses, balls, percepts = (Held(read_records(log, b)) for b in ("RobotPose", "BallModel", "BallPercept"))
    end = max(poses.last_time, balls.last_time, percepts.last_time)
    for t, frame in truth:
        gt = frame.truth
        pose = poses.at(t)
        if pose is None or t > end or not counted(t):
            continue
        me = next((r for r in gt.robots if r.team == team and r.player == player), None)
        if me is None or not me.active or me.fallen:
            continue  # a fallen robot has no standing pose to compare
        frames += 1
        pos_err.append(math.hypot(pose.x - me.x, pose.y - me.y))
        ang_err.append(abs(math.degrees(wrap_angle(pose.theta - me.theta))))
        b = balls.at(t)
        p = percepts.at(t)
        if p is not None and p.seen:
            seen += 1
            c, s = math.cos(me.theta), math.sin(me.theta)
            tx, ty = gt.ball_x - me.x, gt.ball_y - me.y
            rel = (c * tx + s * ty, -s * tx + c * ty)
            percept_err.append(math.hypot(p.rel_x - rel[0], p.rel_y - rel[1]))
            if b is not None:
                ball_err.append(math.hypot(b.x - gt.ball_x, b.y - gt.ball_y))
    return {
        "agent": agent, "frames": frames, "ball_seen_fraction": round(seen / frames, 3) if frames else 0.0,
        "pose_error_mm": _stats(pos_err), "heading_error_deg": _stats(ang_err),
        "ball_error_mm_while_seen": _stats(ball_err), "ball_percept_error_mm": _stats(percept_err),
    }


def command(argv: list[str]) -> int:
    p = ArgumentParser(prog="spl accuracy", description="Agents' pose and ball errors against the field server's truth.")
    p.add_argument("run_dir", help="a match folder (runs/<match-id>)")
    p.add_argument("--agents", default="", help="comma-separated agents (default: every agent log in the folder)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not os.path.exists(os.path.join(args.run_dir, "field.mcap")):
        return fail("spl accuracy", f"{args.run_dir}: no field.mcap (not a match folder?)")
    agents = [a for a in args.agents.split(",") if a] or sorted(
        f[:-5] for f in os.listdir(args.run_dir) if f.endswith(".mcap") and f[:-5] not in ("field", "gamecontroller"))
    try:
        out = [agent_accuracy(args.run_dir, a) for a in agents]
    except LogError as exc:
        return fail("spl accuracy", str(exc), code=1)
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for r in out:
        pe, he, be = r["pose_error_mm"], r["heading_error_deg"], r["ball_error_mm_while_seen"]
        print(f"{r['agent']:7s} frames {r['frames']:5d}  pose {pe.get('median', '-')}/{pe.get('p90', '-')} mm  "
              f"heading {he.get('median', '-')}/{he.get('p90', '-')} deg  ball {be.get('median', '-')}/{be.get('p90', '-')} mm  "
              f"ball seen {100 * r['ball_seen_fraction']:.0f}%")
    return 0
