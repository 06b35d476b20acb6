"""What the kicks of a recorded match did: per kick request, the kick chosen, full or fast, the
nearest opponent to the ball and how far the ball went (`spl kicks RUN_DIR`).

A kick request is a rising `MotionRequest.kick` in an agent's log while the game controller's log
says playing; the kick's name and the reason come from the robot's `BehaviourTrace` of that frame.
The field server's log gives the truth: where the ball lay at the request, the nearest opponent
(centre to ball centre), and the ball's travel: from its spot to where it first comes to rest
after it starts rolling within `START_WINDOW` s of the request (the foot meets it after 1.4 s, the
fast kick's after 0.5 s), at most `WINDOW` s after the request (a 3.5 m kick rolls for about 4.3 s
after the request); it does not start rolling: its largest distance from the spot in that time.
A kick "moved" the ball when the travel is at least `MOVED` mm: a kick that an opponent's legs
stop, or that the foot misses, leaves it near its spot. The summary gives per kick name and per opponent distance band the count, the share
that moved the ball and the median travel, apart for the full and the fast kick.
"""

from __future__ import annotations

import bisect
import math
import os
import statistics

from agent.memory import blocks as _agent_blocks  # noqa: F401 - the agent's blocks resolve by schema name
from logs.reader import Held, LogError, read_records
from spl.protocol import TruthFrame
from tools.accuracy import agent_logs, playing_intervals, run_folder_command

WINDOW = 5.0
"""s after the request in which the ball's travel is measured."""
START_WINDOW = 2.0
"""s after the request in which the kicked ball starts rolling."""
ROLLING = 100.0
"""mm/s: the ball rolls from this speed on ..."""
RESTING = 20.0
"""mm/s: ... and rests below this one."""
MOVED = 300.0
"""mm: a kick moved the ball when it went at least this far from its spot."""
OPPONENT_BANDS = ((0.0, 300.0), (300.0, 700.0), (700.0, math.inf))
"""mm: nearest-opponent bands of the summary."""


def _truth(run_dir: str) -> tuple[list[float], list]:
    path = os.path.join(run_dir, "field.mcap")
    if not os.path.exists(path):
        raise LogError(f"{run_dir}: no field.mcap (the true ball is unknown)")
    frames = [(t, tf.truth) for t, tf in read_records(path, "truth") if isinstance(tf, TruthFrame)]
    if not frames:
        raise LogError(f"{path}: no truth frames")
    return [t for t, _ in frames], [tr for _, tr in frames]


def _speed(times: list[float], truths: list, j: int) -> float:
    """mm/s of the ball from frame j - 1 to frame j."""
    dt = times[j] - times[j - 1]
    return math.hypot(truths[j].ball_x - truths[j - 1].ball_x, truths[j].ball_y - truths[j - 1].ball_y) / dt if dt > 0 else 0.0


def _travel(times: list[float], truths: list, i: int, t: float) -> float:
    """mm from the ball's spot at frame i to where it rests after the kick (see the module doc)."""
    bx, by = truths[i].ball_x, truths[i].ball_y
    n = len(times)
    j, start = i + 1, None
    farthest = 0.0
    while j < n and times[j] <= t + START_WINDOW:
        farthest = max(farthest, math.hypot(truths[j].ball_x - bx, truths[j].ball_y - by))
        if _speed(times, truths, j) >= ROLLING:
            start = j
            break
        j += 1
    if start is None:
        return farthest
    j = start + 1
    while j < n and times[j] <= t + WINDOW and _speed(times, truths, j) >= RESTING:
        j += 1
    end = truths[min(j, n - 1)]
    return math.hypot(end.ball_x - bx, end.ball_y - by)


def match_kicks(run_dir: str) -> dict:
    """Every kick request of a match folder with its outcome, and the summary."""
    playing = playing_intervals(run_dir)
    if playing is None:
        raise LogError(f"{run_dir}: no gamecontroller.mcap (the playing time is unknown)")
    agents = agent_logs(run_dir)
    times, truths = _truth(run_dir)
    kicks = []
    for agent in agents:
        team, player = agent.split("-")[0], int(agent.split("-")[1])
        path = os.path.join(run_dir, f"{agent}.mcap")
        traces = Held(read_records(path, "BehaviourTrace"))
        before = False
        for t, req in read_records(path, "MotionRequest"):
            rising, before = req.kick and not before, req.kick
            if not rising or not any(a <= t < b for a, b in playing):
                continue
            i = bisect.bisect_left(times, t)
            if i >= len(times):
                continue
            tr = truths[i]
            bx, by = tr.ball_x, tr.ball_y
            opponents = [math.hypot(r.x - bx, r.y - by) for r in tr.robots if r.team != team and r.active and not r.penalized]
            travel = _travel(times, truths, i, t)
            trace = traces.at(t)
            kicks.append({"agent": agent, "player": player, "time": round(t, 2), "kick": trace.kick_choice if trace else "",
                          "reason": trace.kick_reason if trace else "", "fast": bool(req.kick_fast),
                          "distance": round(req.kick_distance), "ball": [round(bx), round(by)],
                          "nearest_opponent": round(min(opponents)) if opponents else None,
                          "travel": round(travel), "moved": travel >= MOVED})
    return {"run_dir": run_dir, "agents": agents, "kicks": kicks, "summary": summarize(kicks)}


def _figures(kicks: list[dict]) -> dict:
    return {"kicks": len(kicks), "moved": round(sum(k["moved"] for k in kicks) / len(kicks), 3) if kicks else 0.0,
            "median_travel": round(statistics.median(k["travel"] for k in kicks)) if kicks else 0}


def summarize(kicks: list[dict]) -> dict:
    """All kicks, and per kind (full, fast), kick name and nearest-opponent band."""
    out = {"all": _figures(kicks)}
    for kind, fast in (("full", False), ("fast", True)):
        these = [k for k in kicks if k["fast"] == fast]
        bands = {}
        for lo, hi in OPPONENT_BANDS:
            name = f"opponent {lo / 1000.0:.1f}-{hi / 1000.0:.1f} m" if math.isfinite(hi) else f"opponent beyond {lo / 1000.0:.1f} m"
            bands[name] = _figures([k for k in these if lo <= (k["nearest_opponent"] if k["nearest_opponent"] is not None else math.inf) < hi])
        out[kind] = {**_figures(these), "by_kick": {name: _figures([k for k in these if k["kick"] == name])
                                                     for name in sorted({k["kick"] for k in these})},
                     "by_opponent": bands}
    return out


def _show(out: dict) -> None:
    s = out["summary"]
    print(f"{s['all']['kicks']} kicks, {100 * s['all']['moved']:.0f} % moved the ball {MOVED / 1000.0:.1f} m or more "
          f"(median travel {s['all']['median_travel'] / 1000.0:.2f} m)")
    for kind in ("full", "fast"):
        k = s[kind]
        if not k["kicks"]:
            continue
        print(f"{kind}: {k['kicks']} kicks, {100 * k['moved']:.0f} % moved it, median {k['median_travel'] / 1000.0:.2f} m")
        for band, f in k["by_opponent"].items():
            if f["kicks"]:
                print(f"  {band:24s} {f['kicks']:4d} kicks  moved {100 * f['moved']:5.1f} %  median {f['median_travel'] / 1000.0:.2f} m")
        for name, f in k["by_kick"].items():
            print(f"  {name or '(none)':24s} {f['kicks']:4d} kicks  moved {100 * f['moved']:5.1f} %  median {f['median_travel'] / 1000.0:.2f} m")


def command(argv: list[str]) -> int:
    return run_folder_command("spl kicks", "What the kicks of a match did: per kick request the kick, full or fast, the nearest "
                              "opponent and how far the ball went (from a match folder's logs).", match_kicks, _show, argv)
