"""`spl view RUNDIR --out match.mp4` and `spl view RUNDIR --at 31.5 --out frame.png`: a match from above.

Every frame shows the truth of `field.mcap` (robots in team colours with their heading, fallen
robots crossed, penalized ones grey; the ball), each robot's belief of itself as a hollow ghost
joined to where it really was, every robot's believed ball (a small hollow circle with its
number), the roles from the robots' behaviour traces, and the score, clock, game state and
penalties from the game controller's log. Drawn with matplotlib, written with OpenCV (MP4 or
AVI video; PNG or JPEG picture); long renders show a progress bar.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from agent.memory import blocks as _agent_blocks  # noqa: F401 - the robots' blocks resolve by schema name
from logs.reader import Held, LogError, read_records
from logs.scene import COLOURS
from spl.cliutil import ArgumentParser, fail
from spl.field import SPL_2011

PROG = "spl view"
VIDEO = (".mp4", ".avi")
PICTURE = (".png", ".jpg", ".jpeg")


@dataclass
class RobotLog:
    name: str
    team: str
    player: int
    pose: Held
    ball: Held
    trace: Held


class MatchLogs:
    """What a match folder's logs say, held at any time."""

    def __init__(self, run_dir: str) -> None:
        field = os.path.join(run_dir, "field.mcap")
        if not os.path.isfile(field):
            raise LogError(f"{run_dir}: no field.mcap (not a match folder?)")
        truth = read_records(field, "truth")
        if not truth:
            raise LogError(f"{field}: no truth frames")
        self.truth = Held([(t, f.truth) for t, f in truth])
        self.start, self.end = truth[0][0], truth[-1][0]
        gc = os.path.join(run_dir, "gamecontroller.mcap")
        self.game = Held(read_records(gc, "game_state")) if os.path.isfile(gc) else Held([])
        self.robots: list[RobotLog] = []
        for team in ("blue", "red"):
            for player in (1, 2, 3, 4):
                path = os.path.join(run_dir, f"{team}-{player}.mcap")
                if os.path.isfile(path):
                    self.robots.append(RobotLog(f"{team}-{player}", team, player, Held(read_records(path, "RobotPose")),
                                                Held(read_records(path, "BallModel")), Held(read_records(path, "BehaviourTrace"))))


class Renderer:
    """One matplotlib figure whose artists are moved for each frame."""

    def __init__(self, logs: MatchLogs, width_px: int = 1280) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Circle, Rectangle

        self.logs = logs
        self.plt = plt
        g = SPL_2011
        dpi = 100
        self.fig = plt.figure(figsize=(width_px / dpi, width_px / dpi * (g.carpet_width + 600) / g.carpet_length), dpi=dpi)
        ax = self.fig.add_axes([0, 0, 1, 1])
        self.ax = ax
        hl, hw = g.carpet_length / 2, g.carpet_width / 2
        ax.set_xlim(-hl, hl)
        ax.set_ylim(-hw, hw + 600)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.add_patch(Rectangle((-hl, -hw), 2 * hl, 2 * hw + 600, color=_rgb("carpet")))
        ax.add_patch(Rectangle((-hl, hw), 2 * hl, 600, color=(0.1, 0.1, 0.1)))
        for ln in g.lines:
            ax.plot([ln.x1, ln.x2], [ln.y1, ln.y2], color="white", lw=2, solid_capstyle="butt")
        ax.add_patch(Circle((0, 0), g.centre_circle_radius, fill=False, color="white", lw=2))
        for c in ("yellow", "blue"):
            (p1, p2) = g.posts_of(c)
            x = g.goal_x(c)
            d = g.goal_depth * (1 if x > 0 else -1)
            ax.plot([x, x + d, x + d, x], [p1.y, p1.y, p2.y, p2.y], color=_rgb(f"{c}_goal"), lw=4)
        self.text = ax.text(0, hw + 300, "", color="white", ha="center", va="center", fontsize=15, family="monospace")
        self.artists: list = []
        self.Circle = Circle

    def draw(self, t: float) -> np.ndarray:
        """The frame at simulated time `t` (s) as an RGB array."""
        for a in self.artists:
            a.remove()
        self.artists = []
        ax, g, logs = self.ax, SPL_2011, self.logs
        truth = logs.truth.at(t)
        true_pose = {}
        for r in truth.robots:
            if not r.active:
                continue
            true_pose[f"{r.team}-{r.player}"] = (r.x, r.y)
            col = _rgb("penalized" if r.penalized else str(r.team))
            self.artists.append(ax.add_patch(self.Circle((r.x, r.y), 110, color=col, zorder=4)))
            self.artists += ax.plot([r.x, r.x + 200 * math.cos(r.theta)], [r.y, r.y + 200 * math.sin(r.theta)], color="white", lw=2, zorder=5)
            label = f"{str(r.team)[0].upper()}{r.player}" + (" P" if r.penalized else "")
            self.artists.append(ax.text(r.x, r.y, label, color="white", ha="center", va="center", fontsize=8, weight="bold", zorder=6))
            if r.fallen:
                self.artists += ax.plot([r.x - 130, r.x + 130], [r.y - 130, r.y + 130], color="black", lw=3, zorder=6)
                self.artists += ax.plot([r.x - 130, r.x + 130], [r.y + 130, r.y - 130], color="black", lw=3, zorder=6)
        self.artists.append(ax.add_patch(self.Circle((truth.ball_x, truth.ball_y), 2.5 * g.ball_radius, color=_rgb("ball"), zorder=7)))
        for rl in logs.robots:
            col = _rgb(rl.team)
            pose, ball, trace = rl.pose.at(t), rl.ball.at(t), rl.trace.at(t)
            if pose is not None and pose.valid and t <= rl.pose.last_time + 1.0:
                self.artists.append(ax.add_patch(self.Circle((pose.x, pose.y), 150, fill=False, ec=col, lw=2.5, ls="--", zorder=8)))
                self.artists += ax.plot([pose.x, pose.x + 180 * math.cos(pose.theta)], [pose.y, pose.y + 180 * math.sin(pose.theta)],
                                        color=col, lw=1.5, ls="--", zorder=8)
                if rl.name in true_pose:
                    tx, ty = true_pose[rl.name]
                    self.artists += ax.plot([tx, pose.x], [ty, pose.y], color=col, lw=1, alpha=0.6, zorder=3)
                if trace is not None and trace.role:
                    self.artists.append(ax.text(pose.x, pose.y - 210, str(trace.role), color=col, ha="center", va="top", fontsize=8, zorder=6,
                                                bbox=dict(boxstyle="round,pad=0.15", fc=(1, 1, 1, 0.6), ec="none")))
            if ball is not None and ball.valid and t <= rl.ball.last_time + 1.0:
                self.artists.append(ax.add_patch(self.Circle((ball.x, ball.y), 2.0 * g.ball_radius, fill=False, ec=col, lw=1.5, zorder=6)))
                self.artists.append(ax.text(ball.x + 60, ball.y + 60, str(rl.player), color=col, fontsize=7, zorder=6))
        self.text.set_text(status_line(logs.game.at(t), t))
        self.fig.canvas.draw()
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        return np.ascontiguousarray(buf[:, :, :3])

    def close(self) -> None:
        self.plt.close(self.fig)


def status_line(gs, t: float) -> str:
    """Score, clock, state and penalties of a game state (or just the time without one)."""
    if gs is None:
        return f"t = {t:6.1f} s"
    score = {str(x.team): x.score for x in gs.teams}
    pen = [f"{str(x.team)[0].upper()}{i}" for x in gs.teams for i, p in enumerate(x.penalties, start=1) if int(p)]
    mins, secs = divmod(max(0, int(round(gs.secs_remaining))), 60)
    line = f"blue {score.get('blue', 0)} : {score.get('red', 0)} red   {mins:02d}:{secs:02d}   {gs.state}   t = {t:6.1f} s"
    if pen:
        line += "   penalized " + " ".join(pen)
    return line


def _rgb(name: str) -> tuple[float, float, float]:
    return COLOURS[name]


def render_picture(run_dir: str, at: float, out: str) -> dict:
    import cv2

    logs = MatchLogs(run_dir)
    if not logs.start <= at <= logs.end + 1e-6:
        raise ValueError(f"--at {at} is outside the match ({logs.start:.2f} .. {logs.end:.2f} s)")
    r = Renderer(logs)
    try:
        rgb = r.draw(at)
    finally:
        r.close()
    if not cv2.imwrite(out, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"cannot write {out}")
    return {"out": out, "at": at, "width": rgb.shape[1], "height": rgb.shape[0], "robots": [x.name for x in logs.robots]}


def render_video(run_dir: str, out: str, fps: float = 10.0, start: float | None = None, end: float | None = None,
                 speed: float = 1.0, progress: bool = True) -> dict:
    """Frames every `speed / fps` simulated seconds from `start` to `end`, played at `fps`."""
    import cv2
    from tqdm import tqdm

    logs = MatchLogs(run_dir)
    t0 = logs.start if start is None else max(start, logs.start)
    t1 = logs.end if end is None else min(end, logs.end)
    if t1 <= t0:
        raise ValueError(f"nothing to draw between {t0:.2f} and {t1:.2f} s (the match covers {logs.start:.2f} .. {logs.end:.2f} s)")
    times = np.arange(t0, t1 + 1e-9, speed / fps)
    r = Renderer(logs)
    writer = None
    try:
        frames = tqdm(times, desc="spl view", unit="frame", disable=not progress or len(times) < 20, leave=False)
        for t in frames:
            rgb = r.draw(float(t))
            if writer is None:
                fourcc = cv2.VideoWriter_fourcc(*("mp4v" if out.lower().endswith(".mp4") else "MJPG"))
                writer = cv2.VideoWriter(out, fourcc, fps, (rgb.shape[1], rgb.shape[0]))
                if not writer.isOpened():
                    raise OSError(f"cannot write the video {out}")
            writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    finally:
        if writer is not None:
            writer.release()
        r.close()
    return {"out": out, "frames": len(times), "fps": fps, "from": round(t0, 3), "to": round(float(times[-1]), 3),
            "robots": [x.name for x in logs.robots]}


def command(argv: list[str]) -> int:
    import json

    p = ArgumentParser(prog=f"{PROG} RUNDIR", description="Draw a match from above: a video, or one picture with --at.")
    p.add_argument("run_dir", help="a match folder (runs/<match-id>)")
    p.add_argument("--out", required=True, help="match.mp4 / .avi for a video, frame.png / .jpg for one picture (with --at)")
    p.add_argument("--at", type=float, default=None, help="simulated time of the picture (s)")
    p.add_argument("--fps", type=float, default=10.0, help="video frames per second (default 10)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second of video (default 1)")
    p.add_argument("--from", dest="start", type=float, default=None, help="video start (simulated s)")
    p.add_argument("--to", dest="end", type=float, default=None, help="video end (simulated s)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    ext = os.path.splitext(a.out)[1].lower()
    if not os.path.isdir(a.run_dir):
        return fail(PROG, f"{a.run_dir}: not a folder (expected a match folder, runs/<match-id>)")
    for name in ("at", "fps", "speed", "start", "end"):
        v = getattr(a, name)
        if v is not None and not math.isfinite(v):
            return fail(PROG, f"--{name} must be a finite number")
    if a.fps <= 0 or a.speed <= 0:
        return fail(PROG, "--fps and --speed must be positive")
    try:
        if ext in PICTURE:
            if a.at is None:
                return fail(PROG, f"{a.out}: a picture needs --at SECONDS (or write a video: --out match.mp4)")
            result = render_picture(a.run_dir, a.at, a.out)
        elif ext in VIDEO:
            if a.at is not None:
                return fail(PROG, "--at draws one picture: give --out frame.png")
            result = render_video(a.run_dir, a.out, a.fps, a.start, a.end, a.speed, progress=not a.no_progress)
        else:
            return fail(PROG, f"{a.out}: unknown output type (use .mp4 or .avi for a video, .png or .jpg for a picture)")
    except LogError as exc:
        return fail(PROG, str(exc), code=1)
    except ValueError as exc:
        return fail(PROG, str(exc))
    except OSError as exc:
        return fail(PROG, str(exc), code=1)
    print(json.dumps(result))
    return 0
