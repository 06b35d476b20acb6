"""`spl bench netloss`: the seeded radio's loss against a real network's, same seed, same hosts.

Plays the same match (seed, robots, options) twice across the namespaces of `spl match --hosts
default`, in realtime mode: once with the radio losing `--loss` of the team messages (the links
themselves reliable, through the router), once with the team messages on their own UDP links and
nftables dropping the same fraction of the packets (`--net-loss`). Prints, for each, from the
receivers' logs (`teamcomm.linkstats`, messages sent from the kick-off on): delivery ratio,
loss-burst lengths, latency p50/p99; the team's pose and ball errors (`tools.accuracy`, medians
over the robots of each robot's median, playing time only, `spl accuracy`); the score. Root only
(namespaces, nftables): otherwise each run reports `spl match`'s one-line refusal.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys

from spl.cliutil import ArgumentParser, non_negative_float, non_negative_int, positive_float
from teamcomm.linkstats import link_statistics


LOST_HEADING_DEG = 45.0
"""A robot whose median heading error exceeds this has lost its pose (counted apart: in realtime
under load a robot can, with the radio or the network alike)."""


def _median(values: list[float]) -> float | None:
    values = [v for v in values if v is not None]
    return round(statistics.median(values), 1) if values else None


def _spl(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tools.cli", *argv], capture_output=True, text=True)


def kick_off(run_dir: str) -> float:
    """Simulated time of the first playing state (the game controller's summary)."""
    with open(os.path.join(run_dir, "gamecontroller.summary.json")) as fh:
        states = json.load(fh).get("states", [])
    return next((t for t, state in states if state == "playing"), 0.0)


def measure(summary: dict, run_dir: str, after: float) -> dict:
    agents = list(summary["agents"])
    acc = json.loads(_spl("accuracy", run_dir, "--json").stdout or "[]")
    hosts = summary.get("hosts") or {}
    return {
        "match_id": summary["match_id"], "run_dir": run_dir,
        "score": summary["score"], "goals": len(summary["goals"]), "game_over": summary["game_over"],
        "links": link_statistics(run_dir, agents, after=after), "from_sim_time": round(after, 3),
        "pose_error_mm_median": _median([a["pose_error_mm"].get("median") for a in acc]),
        "robots_lost": sorted(a["agent"] for a in acc if (a["heading_error_deg"].get("median") or 0.0) > LOST_HEADING_DEG),
        "ball_error_mm_median": _median([a["ball_error_mm_while_seen"].get("median") for a in acc]),
        "nft_packets": hosts.get("nft"),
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
    common = ["--seed", str(args.seed), "--hosts", "default", "--mode", "realtime", "--half-seconds", str(args.half_seconds), "--halves", "1",
              "--ready-seconds", str(args.ready_seconds), "--perception", args.perception, "--world-model", args.world_model,
              "--out", args.out, "--json"]
    out = {"seed": args.seed, "loss": args.loss, "half_seconds": args.half_seconds, "mode": "realtime", "hosts": "default",
           "perception": args.perception, "world_model": args.world_model}
    for name, extra in (("radio", ["--loss", str(args.loss)]), ("network", ["--net-loss", str(args.loss)])):
        r = _spl("match", *common, *extra)
        try:
            summary = json.loads(r.stdout)
        except ValueError:
            lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
            out[name] = {"error": lines[-1] if lines else f"spl match exited with {r.returncode}"}
            continue
        run_dir = os.path.dirname(summary["logs"]["field"])
        faults = (summary.get("hosts") or {}).get("faults_from_sim_time") or 0.0
        out[name] = measure(summary, run_dir, after=max(kick_off(run_dir), faults))
    return out


__all__ = ["run"]
