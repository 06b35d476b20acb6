"""`spl bench netloss`: the seeded radio's loss against a real network's, same seed, same hosts.

Plays the same match (seed, robots, options) twice across the namespaces of `spl match --hosts
default`, in realtime mode: once with the radio losing `--loss` of the team messages (the links
themselves reliable, through the router), once with the team messages on their own UDP links and
nftables dropping the same fraction of the packets (`--net-loss`). Prints, for each, from the
receivers' logs (`tools.linkstats`, messages sent from the kick-off on): delivery ratio,
loss-burst lengths, latency p50/p99; the team's pose and ball errors (`tools.accuracy`, medians
over the robots of each robot's median, playing time only); the score. Root only (namespaces,
nftables); without them it says why and measures nothing.
"""

from __future__ import annotations

import statistics

from spl.cliutil import ArgumentParser, non_negative_float, non_negative_int, positive_float
from tools.accuracy import _playing_intervals, agent_accuracy
from tools.hosts import missing_requirement
from tools.linkstats import link_statistics
from tools.matches import MatchFailed, run_match


def _median(values: list[float]) -> float | None:
    values = [v for v in values if v is not None]
    return round(statistics.median(values), 1) if values else None


def measure(result, after: float) -> dict:
    agents = list(result.summary["agents"])
    acc = [agent_accuracy(result.run_dir, a) for a in agents]
    return {
        "match_id": result.summary["match_id"], "run_dir": result.run_dir,
        "score": result.summary["score"], "goals": len(result.summary["goals"]), "game_over": result.summary["game_over"],
        "links": link_statistics(result.run_dir, agents, after=after),
        "pose_error_mm_median": _median([a["pose_error_mm"].get("median") for a in acc]),
        "ball_error_mm_median": _median([a["ball_error_mm_while_seen"].get("median") for a in acc]),
        "faults_from_sim_time": (result.summary.get("hosts") or {}).get("faults_from_sim_time"),
        "nft_packets": (result.summary.get("hosts") or {}).get("nft"),
    }


def run(argv: list[str]) -> dict:
    p = ArgumentParser(prog="spl bench netloss", description="Radio loss against real network drops, same seed.")
    p.add_argument("--seed", type=non_negative_int, default=5)
    p.add_argument("--loss", type=non_negative_float, default=0.3, help="the fraction lost, by the radio and by the network")
    p.add_argument("--half-seconds", type=positive_float, default=30.0)
    p.add_argument("--ready-seconds", type=non_negative_float, default=3.0)
    p.add_argument("--perception", default="oracle")
    p.add_argument("--world-model", default="simple")
    p.add_argument("--out", default="runs/bench-netloss")
    args = p.parse_args(argv)
    why = missing_requirement(need_nft=True)
    if why:
        return {"skipped": f"spl bench netloss {why}"}
    common = dict(seed=args.seed, hosts="default", mode="realtime", half_seconds=args.half_seconds, halves=1,
                  ready_seconds=args.ready_seconds, perception=args.perception, world_model=args.world_model, out=args.out)
    out = {"seed": args.seed, "loss": args.loss, "half_seconds": args.half_seconds, "mode": "realtime", "hosts": "default",
           "perception": args.perception, "world_model": args.world_model}
    for name, extra in (("radio", {"loss": args.loss}), ("network", {"net_loss": args.loss})):
        try:
            result = run_match(**common, **extra)
        except MatchFailed as exc:
            out[name] = {"error": str(exc)}
            continue
        playing = _playing_intervals(result.run_dir) or [(0.0, 0.0)]
        faults = (result.summary.get("hosts") or {}).get("faults_from_sim_time") or 0.0
        out[name] = measure(result, after=max(playing[0][0], faults))
    return out


__all__ = ["run"]
