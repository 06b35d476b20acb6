"""`spl view`: pictures and videos.

    spl view RUNDIR --out match.mp4 [--fps 10] [--speed 1] [--from S] [--to S]   # a match from above
    spl view RUNDIR --at 31.5 --out frame.png                                    # one moment of it
    spl view kick-region --x 1600 --y 300 [--heading 0] [--keeper 2800,300] [--opponent X,Y ...]
                         [--theta-sigma 1.1] [--config DIR] --out fig.png

A match view (`tools.match_view`) draws the truth, every robot's belief, the balls, roles,
score, clock and penalties from a match folder's logs. The kick region is the report's Figures 10-11:

Coordinates are the attack frame (mm): x towards the opponent goal at +3000, y to the left. The
valid region for the ball at (x, y) is shaded, every kick of Table 4 is drawn to its predicted
rest point (green valid, red invalid, the chosen one thick) with its number and the reason, and
the heading-error extremes Algorithm 2 checks are drawn thin.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from agent.behaviour.parameters import SoccerParams
from agent.behaviour.strategy import KickRegion, choose_kick, end_point, evaluate_kicks, heading_error, kick_options
from spl.cliutil import ArgumentParser, fail
from spl.field import SPL_2011


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"expected X,Y in mm, got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"expected finite X,Y, got {text!r}")
    return x, y


def draw_kick_region(ball: tuple[float, float], heading_deg: float, opponents: list[tuple[float, float]],
                     theta_sigma_deg: float, params: SoccerParams, out: str) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = SPL_2011
    region = KickRegion(params, opponents=opponents)
    kicks = kick_options(ball, math.radians(heading_deg), opponents, params, region)
    err = heading_error(math.radians(theta_sigma_deg) ** 2, params)
    verdicts = evaluate_kicks(ball, kicks, err, region, stop_at_first=False)
    chosen = choose_kick(verdicts)
    fig, ax = plt.subplots(figsize=(10, 7))
    ax.set_facecolor("#2e7d32")
    # the valid region for this ball (opponents aside), sampled on a grid
    xs = np.linspace(-g.half_length - 200, g.half_length + 500, 240)
    ys = np.linspace(-g.half_width - 200, g.half_width + 200, 170)
    mask = np.array([[region.shape(ball, (x, y)).valid for x in xs] for y in ys])
    ax.contourf(xs, ys, mask.astype(float), levels=[0.5, 1.5], colors=["#fff59d"], alpha=0.45)
    hl, hw = g.half_length, g.half_width
    ax.plot([-hl, hl, hl, -hl, -hl], [-hw, -hw, hw, hw, -hw], color="white", lw=2)
    ax.plot([0, 0], [-hw, hw], color="white", lw=2)
    ax.add_patch(plt.Circle((0, 0), g.centre_circle_radius, fill=False, color="white", lw=2))
    for sx, colour in ((hl, "gold"), (-hl, "royalblue")):
        ax.plot([sx, sx], [-g.goal_width / 2, g.goal_width / 2], color=colour, lw=6)
        d = g.penalty_area_depth * (1 if sx < 0 else -1)
        pw = g.penalty_area_width / 2
        ax.plot([sx, sx + d, sx + d, sx], [-pw, -pw, pw, pw], color="white", lw=2)
    for ox, oy in opponents:
        ax.add_patch(plt.Circle((ox, oy), params.robot_radius, color="crimson"))
    rows = []
    for i, v in enumerate(verdicts):
        colour = "lime" if v.valid else "red"
        width = 3.5 if chosen is not None and v is chosen else 1.5
        for e in (err, -err):
            ex, ey = end_point(ball, v.kick.heading + e, v.kick.distance)
            ax.plot([ball[0], ex], [ball[1], ey], color=colour, lw=0.6, alpha=0.6)
        ax.annotate("", xy=v.end, xytext=ball, arrowprops=dict(arrowstyle="->", color=colour, lw=width))
        ax.text(v.end[0], v.end[1], str(i), color="white", fontsize=9, ha="center", va="center",
                bbox=dict(boxstyle="circle,pad=0.2", fc=colour, ec="none"))
        rows.append({"kick": i, "name": v.kick.name, "valid": v.valid, "reason": v.reason,
                     "heading_deg": round(math.degrees(v.kick.heading), 1), "distance": v.kick.distance,
                     "end": [round(v.end[0]), round(v.end[1])]})
    ax.add_patch(plt.Circle(ball, 60, color="orange", zorder=5))
    ax.annotate("", xy=(ball[0] + 350 * math.cos(math.radians(heading_deg)), ball[1] + 350 * math.sin(math.radians(heading_deg))),
                xytext=ball, arrowprops=dict(arrowstyle="-|>", color="black", lw=2))
    legend = [f"{r['kick']} {r['name']}: {'valid' if r['valid'] else r['reason']}" for r in rows]
    ax.text(0.0, -0.06, "\n".join(legend), transform=ax.transAxes, fontsize=8, va="top", family="monospace")
    title = f"kick region for the ball at ({ball[0]:.0f}, {ball[1]:.0f}), robot heading {heading_deg:.0f} deg"
    title += f": chosen {chosen.kick.name}" if chosen else ": no valid kick"
    ax.set_title(title)
    ax.set_aspect("equal")
    ends_x = [v.end[0] for v in verdicts] + [hl + 600]
    ends_y = [abs(v.end[1]) for v in verdicts] + [hw + 300]
    ax.set_xlim(-hl - 300, max(ends_x) + 250)
    ax.set_ylim(-max(ends_y) - 250, max(ends_y) + 250)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return {"out": out, "chosen": chosen.kick.name if chosen else None, "kicks": rows}


PROG = "spl view kick-region"


def command(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    if argv[0] != "kick-region":
        if argv[0].startswith("-"):
            print(f"spl view: expected a match folder or kick-region first, got {argv[0]!r} (spl view --help)", file=sys.stderr)
            return 2
        from tools import match_view

        return match_view.command(argv)
    p = ArgumentParser(prog=PROG, description="Draw the kick region and Table 4's kicks for one ball position.")
    p.add_argument("--x", type=float, required=True, help="ball x, attack frame (mm)")
    p.add_argument("--y", type=float, required=True, help="ball y, attack frame (mm)")
    p.add_argument("--heading", type=float, default=0.0, help="robot heading, attack frame (deg)")
    p.add_argument("--keeper", type=str, default=None, help="opponent keeper X,Y (mm)")
    p.add_argument("--opponent", type=str, action="append", default=[], help="another opponent X,Y (mm); repeatable")
    p.add_argument("--theta-sigma", type=float, default=1.1, help="localization heading sigma (deg)")
    p.add_argument("--out", required=True, help="PNG to write")
    a = p.parse_args(argv[1:])
    for name in ("x", "y", "heading", "theta_sigma"):
        if not math.isfinite(getattr(a, name)):
            return fail(PROG, f"--{name.replace('_', '-')} must be a finite number")
    try:
        opponents = [_point(t) for t in ([a.keeper] if a.keeper else []) + a.opponent]
    except ValueError as exc:
        return fail(PROG, str(exc))
    try:
        result = draw_kick_region((a.x, a.y), a.heading, opponents, a.theta_sigma, SoccerParams(), a.out)
    except OSError as exc:
        return fail(PROG, f"cannot write {a.out}: {exc.strerror or exc}")
    import json

    print(json.dumps(result, indent=1))
    return 0
