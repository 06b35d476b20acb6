"""`spl field-server`: the PyBullet field server as a process on the bus.

Plain mode listens on loopback only. Asked to listen beyond loopback (`--listen
tcp/0.0.0.0:7447`) without `--credentials`, it turns on secure mode by itself (one line on
stderr): it runs the match's router in this process on `tls/` at that address (mutual TLS,
`spl.security.open_match_router`: the match's authority, every process's certificate and
password in `<out>/<match-id>/secure/`, access control deny by default) and joins it as the
field server's client; the other processes join with `--connect tls/<this host>:PORT
--credentials <out>/<match-id>/secure/<process>.json`.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback

import dataclasses
import json

from field_server.log_view import FieldLog
from field_server.referee import RefereeParams
from logs.live import LiveTap, live_topics
from logs.recorder import Recorder, Shutdown, finishing, install_shutdown
from spl import __version__
from spl.bus import BusError, Endpoints, Keys, check_endpoint, check_match_id, is_loopback, open_session
from spl.cliutil import ArgumentParser, fail, non_negative_float, positive_float, prepare_out_dir, write_json_atomic
from spl.field import SPL_2011
from spl.gc_packet import GAMECONTROLLER_DATA_PORT, parse_team_numbers
from spl.penalties import DEFAULT_REFEREE_CONFIG, load_referee_config
from spl.security import SECURE_DIR, CertificateError, Credentials, local_endpoint, open_match_router, tls_endpoints
from spl.udp import check_port

ALL_AGENTS = [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl field-server", description="Run the simulated field (PyBullet) and own simulated time.")
    p.add_argument("--match-id", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--agents", default=",".join(ALL_AGENTS), help="comma-separated robots taking part, e.g. blue-1,red-1")
    p.add_argument("--out", default="runs")
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--listen", action="append", default=[],
                   help="plain mode: a loopback endpoint; beyond loopback: secure mode, the match's router in this process")
    p.add_argument("--start-timeout", type=positive_float, default=60.0)
    p.add_argument("--command-timeout", type=positive_float, default=30.0)
    p.add_argument("--team-lost-timeout", type=non_negative_float, default=10.0,
                   help="wall s a team may have no robot left (a restart may bring one back) before the match ends")
    p.add_argument("--raise-at-tick", type=int, default=-1, help="fault injection: die of an exception at this tick")
    p.add_argument("--credentials", default="", metavar="FILE",
                   help="secure mode: this process's user, password and certificate (JSON) for the match's router (--connect)")
    p.add_argument("--resend-seconds", type=positive_float, default=2.0,
                   help="lockstep: s without an agent's answer before its tick's frames are sent again")
    p.add_argument("--referee-config", default=DEFAULT_REFEREE_CONFIG, help="the penalty rules' thresholds (default config/referee.toml)")
    p.add_argument("--external-gc", action="store_true", help="follow a GameController broadcasting on UDP instead of ours")
    p.add_argument("--udp-port", type=int, default=GAMECONTROLLER_DATA_PORT, help="with --external-gc: where its packets arrive")
    p.add_argument("--team-numbers", default="1,2", help="GameController team numbers of blue and red")
    p.add_argument("--halves", type=int, choices=(1, 2), default=2, help="with --external-gc: the half after which the game is over")
    p.add_argument("--live", action="store_true", help="publish the field scene and game lines for the live view (spl match --live)")
    return p


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        for e in args.connect + args.listen:
            check_endpoint(e)
        agents = [a.strip() for a in args.agents.split(",") if a.strip()]
        bad = [a for a in agents if a not in ALL_AGENTS]
        if bad or not agents:
            raise ValueError(f"unknown robot {bad[0]!r} in --agents (use blue-1..blue-4, red-1..red-4)" if bad else "--agents is empty")
        referee = RefereeParams.from_config(load_referee_config(args.referee_config))
        check_port(args.udp_port, "--udp-port")
        team_numbers = parse_team_numbers(args.team_numbers)
        credentials = Credentials.load(args.credentials) if args.credentials else None
        # beyond loopback (or on tls/) without credentials: secure mode, with the match's router in this process
        own_router = credentials is None and any(not is_loopback(e) or e.startswith("tls/") for e in args.listen)
        if own_router:
            router_listen, _ = tls_endpoints(args.listen)
            if args.connect:
                raise ValueError("--connect does not go with listening beyond loopback (this process then runs the match's router)")
    except ValueError as exc:
        return fail("spl field-server", str(exc))
    try:
        out_dir = prepare_out_dir(args.out, args.match_id)
    except ValueError as exc:
        return fail("spl field-server", str(exc))
    # the physics (and its banner on stderr) only once the options are known to be good
    from field_server.server import FieldServer, MatchStopped, ParticipantMissing, ServerConfig, TeamLost

    install_shutdown()
    config = ServerConfig(match_id=args.match_id, seed=args.seed, mode=args.mode, agents=agents,
                          start_timeout=args.start_timeout, command_timeout=args.command_timeout, resend_seconds=args.resend_seconds, out_dir=out_dir,
                          team_lost_timeout=args.team_lost_timeout, raise_at_tick=args.raise_at_tick,
                          referee=referee, external_gc=args.external_gc, udp_port=args.udp_port, team_numbers=team_numbers, halves=args.halves)
    try:
        recorder = Recorder(os.path.join(out_dir, "field.mcap"), prefix="/field", metadata={
            "match_id": args.match_id, "seed": args.seed, "mode": args.mode, "agents": ",".join(agents), "software_version": __version__})
    except OSError as exc:
        return fail("spl field-server", f"cannot write {os.path.join(out_dir, 'field.mcap')}: {exc.strerror}")
    recorder.attach("configuration.json", "application/json", json.dumps(dataclasses.asdict(config), indent=1).encode())
    recorder.attach("field.json", "application/json", json.dumps(dataclasses.asdict(SPL_2011), indent=1).encode())
    field_log = FieldLog(recorder, SPL_2011)
    server = None
    session = None
    status = "finished"
    error = ""
    router = None
    try:
        endpoints = Endpoints(listen=args.listen, connect=args.connect)
        if own_router:
            why = "is beyond loopback" if any(not is_loopback(e) for e in args.listen) else "is a tls/ endpoint"
            print(f"spl field-server: {', '.join(args.listen)} {why}: secure mode on; this process runs the match's router on "
                  f"{', '.join(router_listen)} (mutual TLS, access control); the others join with --connect {router_listen[0]} "
                  f"--credentials {os.path.join(out_dir, SECURE_DIR)}/<process>.json", file=sys.stderr, flush=True)
            router, sm = open_match_router(out_dir, Keys(args.match_id), agents, router_listen, external_gc=args.external_gc)
            credentials = Credentials.load(sm.credentials["field-server"])
            endpoints = Endpoints(connect=[local_endpoint(router_listen[0])])
        session = open_session(endpoints, credentials=credentials)
        if args.live:
            recorder.set_tap(LiveTap(session, args.match_id), live_topics("/field", camera=False))
        server = FieldServer(session, config, field_log)
        server.endpoints = endpoints.listen + endpoints.connect
        server.run()
    except (KeyboardInterrupt, Shutdown):
        status = "interrupted"
    except ParticipantMissing as exc:
        status, error = "participant_missing", str(exc)
        print(f"spl field-server: error: {exc}", file=sys.stderr)
    except TeamLost as exc:
        status, error = "team_lost", str(exc)
        print(f"spl field-server: error: {exc}", file=sys.stderr)
    except MatchStopped as exc:
        status, error = "stopped", str(exc)
        print(f"spl field-server: error: {exc}", file=sys.stderr)
    except (BusError, OSError, CertificateError) as exc:
        status, error = "bus_error", str(exc)
        print(f"spl field-server: error: {exc}", file=sys.stderr)
    except Exception as exc:  # noqa: BLE001 - a crash is reported as one, with its traceback in the log
        status, error = "crashed", f"{type(exc).__name__}: {exc}"
        traceback.print_exc()
        print(f"spl field-server: error: crashed: {error}", file=sys.stderr)
    finally:
        finishing()
        summary = server.summary() if server is not None else {}
        if server is not None:
            try:
                server.stop_everyone()
            except Exception:
                pass
            server.close()
        recorder.close()
        for bus in (session, router):  # the router last: the others' sessions go through it
            if bus is not None:
                try:
                    bus.close()
                except Exception:
                    pass
        write_json_atomic(os.path.join(out_dir, "field.summary.json"), {"status": status, "error": error, **summary})
    return 0 if status in ("finished", "interrupted") else 1
