"""`spl sim`: a headless 4-vs-4 game in one process (the report's behaviour simulation).

    spl sim --seed 3 --half-seconds 600 --json            # one game, summary as JSON
    spl sim --world-model simple                           # oracle percepts and the simple filter
    spl sim --video game.mp4 --from 20 --to 40             # step by step, as a video
    spl sim --frames out/ --from 40 --to 60                # ... as one PNG per camera frame
    spl sim --scenario keeper-clears                       # a named situation (spl sim --scenario list)
"""

from __future__ import annotations

import argparse
import json
import sys

from agent.config import AgentConfig
from agent.framework.scheduler import SchedulerError
from spl.cliutil import ArgumentParser, fail, non_negative_int, positive_float
from teamcomm.netem import add_radio_arguments, radio_config_from_args
from tools.sim.game import ALL_AGENTS, WORLD_MODELS, GameSettings, HeadlessGame, default_config
from agent.parameters import provider_groups
from tools.sim.params import ParameterError, agent_config, team_parameters


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl sim", description="Play a headless game in one process (behaviour simulation, report 7.2).")
    p.add_argument("--seed", type=non_negative_int, default=1, help="game seed (same seed, same game)")
    p.add_argument("--half-seconds", type=positive_float, default=600.0, help="playing time per half in s (SPL: 600)")
    p.add_argument("--halves", type=int, choices=(1, 2), default=2)
    p.add_argument("--ready-seconds", type=float, default=15.0)
    p.add_argument("--world-model", choices=WORLD_MODELS, default="ground_truth",
                   help="the truth (the report's mode), or oracle percepts feeding the simple filter or the UKF")
    p.add_argument("--team-policy", choices=("rate", "budget", "off"), default="rate")
    add_radio_arguments(p)
    p.add_argument("--param", action="append", default=[], metavar="[TEAM:]MODULE.NAME=VALUE",
                   help="override a module parameter of both teams or one, e.g. red:LightMotion.strike_delay=1.2 (repeatable)")
    _groups = provider_groups()
    p.add_argument("--behaviour", choices=sorted(_groups["behaviour"].sets), default=_groups["behaviour"].default,
                   help="behaviour provider set of both teams (config/providers.toml)")
    p.add_argument("--blue-behaviour", choices=sorted(_groups["behaviour"].sets), default=None, help="blue's behaviour (default --behaviour)")
    p.add_argument("--red-behaviour", choices=sorted(_groups["behaviour"].sets), default=None, help="red's behaviour (default --behaviour)")
    p.add_argument("--blue-config", default=None, metavar="DIR", help="blue's module parameters: one <Module>.toml per module")
    p.add_argument("--red-config", default=None, metavar="DIR", help="red's module parameters")
    p.add_argument("--agents", default=",".join(ALL_AGENTS), help="robots taking part (default all eight)")
    p.add_argument("--scenario", default=None, metavar="NAME", help="play a named situation instead of a game ('list' names them)")
    p.add_argument("--video", default=None, metavar="FILE.mp4", help="draw every camera frame of --from..--to into a video")
    p.add_argument("--frames", default=None, metavar="DIR", help="draw every camera frame of --from..--to as PNG files")
    p.add_argument("--from", dest="t_from", type=float, default=0.0, metavar="S", help="first simulated second drawn")
    p.add_argument("--to", dest="t_to", type=float, default=None, metavar="S", help="last simulated second drawn (default: --from + 20)")
    p.add_argument("--every", type=int, default=1, metavar="N", help="draw every Nth camera frame (default: all)")
    p.add_argument("--timing", action="store_true", help="add where the CPU time went (per module, team messages, world) to the summary")
    p.add_argument("--trace", default=None, metavar="FILE.npz",
                   help="keep the truth and every robot's beliefs, role and kicks at each camera frame (tools/sim/trace.py)")
    p.add_argument("--json", action="store_true", help="print only one JSON summary object on stdout")
    return p


def build_settings(args: argparse.Namespace) -> GameSettings:
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    bad = [a for a in agents if a not in ALL_AGENTS]
    if bad or not agents:
        raise ValueError(f"unknown robot {bad[0]!r} in --agents (use blue-1..blue-4, red-1..red-4)" if bad else "--agents is empty")
    if args.ready_seconds < 0:
        raise ValueError(f"ready time must be >= 0, got {args.ready_seconds}")
    try:
        radio = radio_config_from_args(args, seed=args.seed)
    except (ValueError, OSError) as exc:
        raise ValueError(f"bad radio settings: {exc}") from None
    params = team_parameters({"blue": args.blue_config, "red": args.red_config}, args.param)
    base = default_config(args.world_model)
    teams = {t: agent_config(base, params[t], (args.blue_behaviour if t == "blue" else args.red_behaviour) or args.behaviour)
             for t in ("blue", "red")}
    return GameSettings(seed=args.seed, half_seconds=args.half_seconds, halves=args.halves, ready_seconds=args.ready_seconds,
                        world_model=args.world_model, team_policy=args.team_policy, radio=radio, blue=teams["blue"],
                        red=teams["red"], agents=agents)


def print_summary(s: dict) -> None:
    print(f"headless game {s['match_id']} (seed {s['seed']}, {s['world_model']}): blue {s['score']['blue']} : {s['score']['red']} red")
    for g in s["goals"]:
        who = f"{g['team']}-{g['player']}" if g.get("player") else g["team"]
        print(f"  goal {who} at {g['sim_time']:.1f}s")
    pos = s["possession"]
    print(f"  possession blue {100 * pos['blue']:.0f} %, red {100 * pos['red']:.0f} %, nobody {100 * pos['none']:.0f} %;"
          f" falls {s['falls']}, penalties {s['penalties']}, kicks {s['kicks']}")
    if s["falls"]:
        by = s["falls_by_cause"]
        print(f"  falls pressed by a teammate {by['teammate']}, by an opponent {by['opponent']}, by no robot {by['none']}")
    ch = s["chasers"]
    print("  chasers (share of playing time): " + "; ".join(
        f"{t} none {100 * c['none']:.0f} %, one {100 * c['one']:.0f} %, two or more {100 * c['two_or_more']:.0f} %" for t, c in ch.items()))
    for half, d in s["ball_time_per_half"].items():
        print(f"  {half.replace('_', ' ')}: ball in blue's half {d['blue_half']:.0f} s, in red's half {d['red_half']:.0f} s")
    print(f"  {s['sim_seconds']:.1f}s simulated in {s['wall_seconds']:.2f}s wall ({s['real_time_factor']:.1f}x real time)")


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    if args.scenario is not None:
        from tools.sim import scenarios

        return scenarios.command(args)
    try:
        settings = build_settings(args)
        game = HeadlessGame(settings)
    except (ValueError, ParameterError, SchedulerError) as exc:
        return fail("spl sim", str(exc))
    drawer = None
    if args.video or args.frames:
        from tools.sim.pictures import FrameDrawer, PictureError

        t_to = args.t_to if args.t_to is not None else args.t_from + 20.0
        try:
            drawer = FrameDrawer(video=args.video, frames_dir=args.frames, t_from=args.t_from, t_to=t_to, every=args.every)
        except PictureError as exc:
            return fail("spl sim", str(exc))
        game.on_frame = drawer
    tracer = None
    if args.trace:
        from tools.sim.trace import GameTrace, TraceError

        try:
            tracer = GameTrace(args.trace)
        except TraceError as exc:
            return fail("spl sim", str(exc))
        if drawer is not None:
            def both(g, draw=drawer, keep=tracer):
                keep(g)
                draw(g)
            game.on_frame = both
        else:
            game.on_frame = tracer
    timing = None
    if args.timing:
        from tools.sim.timing import Timing

        timing = Timing(game)
    try:
        summary = game.run()
    finally:
        if drawer is not None:
            drawer.close()
    if drawer is not None:
        summary["pictures"] = drawer.report()
    if tracer is not None:
        try:
            summary["trace"] = tracer.save()
        except TraceError as exc:
            return fail("spl sim", str(exc))
    if timing is not None:
        summary["timing"] = timing.report(summary["cpu_seconds"], summary["sim_seconds"])
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
        if drawer is not None:
            print(f"  drew {summary['pictures']['frames']} frames -> {summary['pictures']['output']}")
        if timing is not None:
            for name, part in summary["timing"]["parts"].items():
                print(f"  {part['ms_per_sim_second']:8.2f} ms per simulated second  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(command(sys.argv[1:]))
