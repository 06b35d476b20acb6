"""`spl bench secure`: what secure mode costs, against plain mode, in one run.

* Latency: the round trip of a 200-byte sensor-sized message, field server -> agent -> field
  server, on this machine: plain (two peers on loopback), through a router with passwords and the
  access control on plain TCP, and secure as a match runs it (two clients of the router over
  mutual TLS with the match's certificates, passwords, each hop checked against its grants).
* Real-time factor: the same lockstep match (seed, robots, options) played plain and secure; the
  field server's per-tick phases of each, and whether both computed the same match (ball
  trajectory hash).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import zenoh

from spl.bus import Endpoints, Keys, free_port, open_router, open_session
from spl.cliutil import ArgumentParser
from spl.security import ROUTER_USER, SECURE_DIR, USERS_FILE, Credentials, access_control, open_match_router, write_credentials


def _round_trips(sender: zenoh.Session, echo: zenoh.Session, out_key: str, back_key: str, n: int) -> dict:
    done = threading.Event()
    back_pub = echo.declare_publisher(back_key, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
    subs = [echo.declare_subscriber(out_key, lambda s: back_pub.put(s.payload.to_bytes())),
            sender.declare_subscriber(back_key, lambda s: done.set())]
    pub = sender.declare_publisher(out_key, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
    time.sleep(0.5)
    payload = b"x" * 200
    rtt = []
    for i in range(n + 50):
        done.clear()
        t0 = time.perf_counter()
        pub.put(payload)
        if not done.wait(2.0):
            return {"error": "no echo (a grant is missing?)"}
        if i >= 50:  # the first ones warm up the links
            rtt.append((time.perf_counter() - t0) * 1e6)
    for s in subs:
        s.undeclare()
    rtt.sort()
    return {"median_us": round(statistics.median(rtt)), "p90_us": round(rtt[int(0.9 * len(rtt))]), "p99_us": round(rtt[int(0.99 * len(rtt))])}


def latency(n: int) -> dict:
    keys = Keys("bench-secure")
    out_key, back_key = keys.sensors("blue", 1), keys.command("blue", 1)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    a = open_session(Endpoints(listen=[endpoint]))
    b = open_session(Endpoints(connect=[endpoint]))
    plain = _round_trips(a, b, out_key, back_key, n)
    b.close()
    a.close()
    figures = {"messages": n, "plain": plain}
    with tempfile.TemporaryDirectory(prefix="spl-bench-secure-") as run_dir:
        # the router with passwords and access control on plain TCP (what TLS adds is the difference to "secure")
        paths = write_credentials(os.path.join(run_dir, "tcp"), ["field-server", "gamecontroller", "blue-1"])
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        router = open_router([endpoint], os.path.join(run_dir, "tcp", SECURE_DIR, USERS_FILE), access_control(keys, ["blue-1"], certificates=False),
                             Credentials.load(paths[ROUTER_USER]).password)
        server = open_session(Endpoints(connect=[endpoint]), credentials=Credentials.load(paths["field-server"]))
        agent = open_session(Endpoints(connect=[endpoint]), credentials=Credentials.load(paths["blue-1"]))
        figures["router_passwords_acl_tcp"] = _round_trips(server, agent, out_key, back_key, n)
        for s in (agent, server, router):
            s.close()
        # secure mode as a match runs it: mutual TLS with the match's certificates, passwords, access control
        endpoint = f"tls/127.0.0.1:{free_port()}"
        router, sm = open_match_router(os.path.join(run_dir, "tls"), keys, ["blue-1"], [endpoint])
        server = open_session(Endpoints(connect=[endpoint]), credentials=Credentials.load(sm.credentials["field-server"]))
        agent = open_session(Endpoints(connect=[endpoint]), credentials=Credentials.load(sm.credentials["blue-1"]))
        figures["secure"] = _round_trips(server, agent, out_key, back_key, n)
        figures["certificate_seconds"] = round(sm.seconds, 3)
        for s in (agent, server, router):
            s.close()
    return figures


def _match(out: str, secure: bool, args) -> dict:
    cmd = [sys.executable, "-m", "tools.cli", "match", "--json", "--halves", "1", "--half-seconds", args.half_seconds,
           "--ready-seconds", "3", "--seed", args.seed, "--out", out, "--perception", "oracle", "--world-model", "simple",
           "--agents", args.agents, *(["--secure"] if secure else [])]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"}
    s = json.loads(r.stdout)
    with open(os.path.join(os.path.dirname(s["logs"]["field"]), "field.summary.json")) as fh:
        tick = json.load(fh).get("tick_ms", {})
    return {"real_time_factor": s["real_time_factor"], "wall_seconds": s["wall_seconds"], "sim_seconds": s["sim_seconds"],
            "certificate_seconds": s.get("certificate_seconds"),
            "field_server_tick_ms": tick, "ball_trajectory_sha256": s["ball_trajectory_sha256"]}


def run(argv: list[str]) -> dict:
    p = ArgumentParser(prog="spl bench secure")
    p.add_argument("--half-seconds", default="20")
    p.add_argument("--seed", default="3")
    p.add_argument("--agents", default=",".join(f"{t}-{n}" for t in ("blue", "red") for n in (1, 2, 3, 4)))
    p.add_argument("--messages", type=int, default=2000)
    args = p.parse_args(argv)
    figures = {"latency": latency(args.messages)}
    with tempfile.TemporaryDirectory(prefix="spl-bench-") as out:
        plain = _match(out, False, args)
        secure = _match(out, True, args)
    figures["match"] = {"plain": plain, "secure": secure}
    if "error" not in plain and "error" not in secure:
        figures["match"]["same_match"] = plain.pop("ball_trajectory_sha256") == secure.pop("ball_trajectory_sha256")
        figures["match"]["real_time_factor_cost_percent"] = round(100.0 * (1.0 - secure["real_time_factor"] / plain["real_time_factor"]), 1)
    return figures
