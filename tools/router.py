"""`spl router`: the router of one secure match, for matches whose processes run on several machines.

    spl router --match-id final --listen tls/0.0.0.0:7447 --out runs

makes the match's certificate authority, the router's certificate (for every address of this
machine, and `--tls-address` names), a client certificate and a password for every process of
the match into `runs/final/secure/` (one credentials file each, readable by its owner only,
naming its certificate and the root certificate), prints how each process joins, and routes the
match until Ctrl-C or SIGTERM, with mutual TLS and the access control of `spl.security` (deny by
default). Copy each process's credentials file with the three files it names (its certificate,
its key, the root certificate: `tls/` beside it, named from there; never `tls/ca.key`) to the
machine that runs it, and start it with `--connect tls/<router host>:7447 --credentials <file>`. The router listens on
`tls/` endpoints only: a `tcp/` endpoint is moved to `tls/` on the same address (said on
stderr), so passwords and traffic never cross a network in the clear and no process joins
without its certificate. `--tls-certificate`/`--tls-private-key`/`--tls-root-ca`: the host's
own certificate for the router instead of one from the match's authority (the processes'
certificates still come from the match's authority). `spl match --secure` runs the same router
inside the launcher, on loopback.
"""

from __future__ import annotations

import os
import sys
import threading

from logs.recorder import Shutdown, finishing, install_shutdown
from spl.bus import BusError, Keys, check_match_id
from spl.cliutil import ArgumentParser, fail, prepare_out_dir
from spl.security import ROUTER_USER, CertificateError, beyond_loopback, certificate_addresses, open_match_router, tls_endpoints

ALL_AGENTS = [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="spl router", description="Run the router of one secure match (processes on several machines).")
    p.add_argument("--match-id", required=True)
    p.add_argument("--agents", default=",".join(ALL_AGENTS), help="robots taking part (default all eight)")
    p.add_argument("--listen", action="append", required=True, help="endpoint, e.g. tls/0.0.0.0:7447 (repeatable; tcp/ becomes tls/)")
    p.add_argument("--tls-address", action="append", default=[], metavar="NAME",
                   help="another name or address the processes reach this machine by, for the router's certificate (repeatable)")
    p.add_argument("--tls-certificate", default="", help="this host's own TLS certificate (PEM) instead of one from the match's authority")
    p.add_argument("--tls-private-key", default="", help="its private key (PEM)")
    p.add_argument("--tls-root-ca", default="", help="the certificate that signed it (PEM): the processes check the router against it")
    p.add_argument("--out", default="runs", help="folder of the match's run folder (credentials go to <out>/<match-id>/secure)")
    return p


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        listen, moved = tls_endpoints(args.listen)
        if bool(args.tls_certificate) != bool(args.tls_private_key):
            raise ValueError("--tls-certificate and --tls-private-key go together")
        if args.tls_root_ca and not args.tls_certificate:
            raise ValueError("--tls-root-ca is the root of --tls-certificate (without it the match's authority signs the router's certificate)")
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
    if moved:
        outside = " (beyond loopback)" if beyond_loopback(args.listen) else ""
        print(f"spl router: mutual TLS only{outside}: listening on {', '.join(moved)}", file=sys.stderr, flush=True)
    certificate = {"certificate": os.path.abspath(args.tls_certificate), "private_key": os.path.abspath(args.tls_private_key),
                   "root_ca": os.path.abspath(args.tls_root_ca) if args.tls_root_ca else ""} if args.tls_certificate else None
    install_shutdown()
    try:
        router, sm = open_match_router(run_dir, Keys(args.match_id), agents, listen, certificate=certificate,
                                       addresses=certificate_addresses(listen, args.tls_address))
    except CertificateError as exc:
        return fail("spl router", str(exc), code=1)
    except BusError as exc:
        return fail("spl router", str(exc), code=1)
    where = listen[0]
    print(f"spl router: match {args.match_id} routed on {', '.join(listen)} (mutual TLS; certificates and credentials made in "
          f"{sm.seconds:.2f} s); start each process with", flush=True)
    for name, path in sm.credentials.items():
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
