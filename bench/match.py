"""Lockstep 4v4 matches end to end, and where their time goes.

Two kinds by default (`--kinds`): the oracle match (oracle perception, simple world model) and the
full stack (vision + UKF, the defaults of `spl match`), each with logs on. Per kind: the real-time
factor, the cores the processes used together and each process kind's CPU share (each process
counts its own CPU, all threads, from its first tick), the agents' CPU per motion tick, the field
server's per-tick phase times (wall and main-thread CPU: controller exchange, publishing frames,
logging the truth, waiting for agents, physics) and its serial work per tick (everything but the
wait for the agents and the truth log, which runs while they compute), the agents' main-thread CPU
per tick by stage (receive, inputs, modules, answer, log); physics alone for comparison.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from bench import physics
from spl.cliutil import ArgumentParser

KINDS = {
    "oracle": {"perception": "oracle", "world_model": "simple"},
    "full": {"perception": "vision", "world_model": "ukf"},
}
"""The match kinds: oracle (fast games) and the full stack (camera images, vision, UKF)."""


def one_match(kind: str, half_seconds: str, seed: str) -> dict:
    k = KINDS[kind]
    with tempfile.TemporaryDirectory(prefix="spl-bench-") as out:
        r = subprocess.run([sys.executable, "-m", "tools.cli", "match", "--json", "--halves", "1", "--half-seconds", half_seconds,
                            "--ready-seconds", "3", "--seed", seed, "--out", out, "--perception", k["perception"],
                            "--world-model", k["world_model"]], capture_output=True, text=True)
        if r.returncode != 0:
            return {"error": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"}
        summary = json.loads(r.stdout)
        run_dir = os.path.dirname(summary["logs"]["field"])
        with open(os.path.join(run_dir, "field.summary.json")) as fh:
            field = json.load(fh)
        agent_stages = _agent_stages(run_dir, list(summary.get("agents", {})))
    tick = field.get("tick_ms", {})
    return {
        "match": {"kind": kind, **k, "seed": int(seed), "sim_seconds": summary["sim_seconds"], "wall_seconds": summary["wall_seconds"],
                  "real_time_factor": summary["real_time_factor"], "score": summary["score"],
                  "ball_trajectory_sha256": summary["ball_trajectory_sha256"]},
        "cpu": summary.get("cpu", {}),
        "field_server_tick_ms": tick,
        "field_server_tick_cpu_ms": field.get("tick_cpu_ms", {}),
        "field_server_serial_ms_per_tick": field.get("serial_ms_per_tick", 0.0),
        "field_server_serial_cpu_ms_per_tick": field.get("serial_cpu_ms_per_tick", 0.0),
        "agent_stage_cpu_ms_per_tick": agent_stages,
        "lockstep_exchange_ms_per_tick": round(tick.get("publish", 0.0) + tick.get("wait_agents", 0.0) + tick.get("controller", 0.0), 3),
    }


def _agent_stages(run_dir: str, agents: list[str]) -> dict:
    """The agents' mean main-thread CPU per tick in each stage of a tick (their summaries' `stage_cpu_ms_per_tick`)."""
    sums: dict[str, float] = {}
    count = 0
    for name in agents:
        try:
            with open(os.path.join(run_dir, f"{name}.summary.json")) as fh:
                stages = json.load(fh).get("stage_cpu_ms_per_tick", {})
        except (OSError, ValueError):
            continue
        if stages:
            count += 1
            for k, v in stages.items():
                sums[k] = sums.get(k, 0.0) + float(v)
    return {k: round(v / count, 4) for k, v in sums.items()} if count else {}


def run(argv: list[str]) -> dict:
    p = ArgumentParser(prog="spl bench match")
    p.add_argument("--half-seconds", default="20")
    p.add_argument("--seed", default="1")
    p.add_argument("--kinds", default="oracle,full", help="match kinds, comma-separated: " + ", ".join(KINDS))
    p.add_argument("--no-physics", action="store_true", help="leave out the physics-alone figure")
    args = p.parse_args(argv)
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        p.error(f"unknown match kind {unknown[0]!r} (choose from {', '.join(KINDS)})")
    out: dict = {kind: one_match(kind, args.half_seconds, args.seed) for kind in kinds}
    if not args.no_physics:
        out["physics_alone"] = physics.run([])
    return out
