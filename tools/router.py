"""`spl router`: the router of one secure match, for matches whose processes run on several machines.

    spl router --match-id final --listen tls/0.0.0.0:7447 --tls-certificate host.pem --tls-private-key host.key \\
               --tls-root-ca ca.pem --out runs

generates a password for every process of the match into `runs/final/secure/` (one credentials
file each, readable by its owner only, naming the root certificate), prints how each process
joins, and routes the match until Ctrl-C or SIGTERM, with the access control of `spl.security`
(deny by default). Copy each process's credentials file (and the root certificate) to the machine
that runs it, and start it with `--connect tls/<router host>:7447 --credentials <file>`. Listening
beyond loopback takes a `tls/` endpoint: passwords and traffic never cross a network in the clear.
`spl match --secure` runs the same router inside the launcher, on loopback.
"""

from __future__ import annotations

import os
import threading

from logs.recorder import Shutdown, finishing, install_shutdown
from spl.bus import BusError, Keys, check_endpoint, check_match_id, is_loopback, open_router
from spl.cliutil import ArgumentParser, fail, prepare_out_dir
from spl.security import REFEREE_USER, ROUTER_USER, SECURE_DIR, USERS_FILE, Credentials, access_control, write_credentials

ALL_AGENTS = [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="spl router", description="Run the router of one secure match (processes on several machines).")
    p.add_argument("--match-id", required=True)
    p.add_argument("--agents", default=",".join(ALL_AGENTS), help="robots taking part (default all eight)")
    p.add_argument("--listen", action="append", required=True, help="endpoint, e.g. tls/0.0.0.0:7447 (repeatable)")
    p.add_argument("--tls-certificate", default="", help="this host's TLS certificate (PEM), for tls/ endpoints")
    p.add_argument("--tls-private-key", default="", help="its private key (PEM)")
    p.add_argument("--tls-root-ca", default="", help="the certificate that signed it (PEM): the processes check the router against it")
    p.add_argument("--out", default="runs", help="folder of the match's run folder (credentials go to <out>/<match-id>/secure)")
    return p


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        for e in args.listen:
            check_endpoint(e)
            if not e.startswith("tls/") and not is_loopback(e):
                raise ValueError(f"{e} is beyond loopback: use a tls/ endpoint (passwords and traffic would cross the network in the clear)")
            if e.startswith("tls/") and not (args.tls_certificate and args.tls_private_key):
                raise ValueError(f"{e} needs --tls-certificate and --tls-private-key")
        for f in (args.tls_certificate, args.tls_private_key, args.tls_root_ca):
            if f and not os.path.isfile(f):
                raise ValueError(f"no such file: {f}")
        agents = [a.strip() for a in args.agents.split(",") if a.strip()]
        bad = [a for a in agents if a not in ALL_AGENTS]
        if bad or not agents:
            raise ValueError(f"unknown robot {bad[0]!r} in --agents" if bad else "--agents is empty")
        run_dir = prepare_out_dir(args.out, args.match_id)
    except ValueError as exc:
        return fail("spl router", str(exc))
    root_ca = os.path.abspath(args.tls_root_ca) if args.tls_root_ca else ""
    paths = write_credentials(run_dir, ["field-server", "gamecontroller", *agents, REFEREE_USER], root_ca=root_ca)
    tls = {"listen_certificate": os.path.abspath(args.tls_certificate), "listen_private_key": os.path.abspath(args.tls_private_key)} \
        if args.tls_certificate else None
    install_shutdown()
    try:
        router = open_router(args.listen, os.path.join(run_dir, SECURE_DIR, USERS_FILE), access_control(Keys(args.match_id), agents),
                             Credentials.load(paths[ROUTER_USER]).password, tls=tls)
    except BusError as exc:
        return fail("spl router", str(exc), code=1)
    where = args.listen[0]
    print(f"spl router: match {args.match_id} routed on {', '.join(args.listen)}; start each process with", flush=True)
    for name, path in paths.items():
        if name != ROUTER_USER:
            print(f"  {name}: --match-id {args.match_id} --connect {where} --credentials {path}", flush=True)
    stop = threading.Event()
    try:
        stop.wait()
    except (KeyboardInterrupt, Shutdown):
        pass
    finally:
        finishing()
        router.close()
    return 0


__all__ = ["command"]
