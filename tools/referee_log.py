"""`spl referee-log runs/M/field.mcap`: the referee's decisions in a match, one line each.

Goals, balls out, penalty calls with their evidence, robots carried off and returned, robots whose
process stopped or came back: what `field.mcap` `/field/referee` holds, in simulated time.
"""

from __future__ import annotations

import json

from logs.reader import LogError, read_records
from spl.cliutil import ArgumentParser, fail
from spl.records import to_dict


def describe(ev) -> str:
    who = f"{ev.team}-{ev.player}" if ev.team else ""
    if ev.kind == "penalty":
        note = " (advisory)" if ev.advisory else ""
        return f"{who} {ev.penalty}{note} at ({ev.x:.0f}, {ev.y:.0f}) mm: {ev.evidence}"
    if ev.kind == "robot_removed":
        return f"{who} carried off ({ev.penalty})"
    if ev.kind == "robot_returned":
        return f"{who} back in at ({ev.x:.0f}, {ev.y:.0f}) mm"
    if ev.kind == "goal":
        return f"goal in the {ev.goal_colour} goal, last touch {ev.last_touch_team}-{ev.last_touch_player}"
    if ev.kind == "ball_out":
        return f"ball out over the {ev.out_side} at ({ev.x:.0f}, {ev.y:.0f}) mm"
    if ev.kind == "packet_rejected":
        return f"GameController packet rejected: {ev.evidence}"
    return f"{ev.kind} {who}".strip()


def command(argv: list[str]) -> int:
    p = ArgumentParser(prog="spl referee-log", description="List the referee's decisions recorded in a field.mcap.")
    p.add_argument("file")
    p.add_argument("--kind", action="append", default=[], help="only these kinds (penalty, robot_removed, robot_returned, goal, ball_out, ...)")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    args = p.parse_args(argv)
    try:
        events = read_records(args.file, "referee")
    except LogError as exc:
        return fail("spl referee-log", str(exc), code=1)
    for t, ev in events:
        if args.kind and ev.kind not in args.kind:
            continue
        if args.json:
            print(json.dumps({"log_time": round(t, 3), **to_dict(ev)}))
        else:
            print(f"{t:8.2f}s  {describe(ev)}")
    return 0
