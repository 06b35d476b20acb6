"""Secure mode: one Zenoh router per match, a user and password per process, access control deny-by-default.

The launcher (or `spl router`) generates a random password for every process of the match
(`write_credentials`) into the run folder's `secure/` (files readable by their owner only), and
runs the match's router with the user table and the access-control list of `access_control`:
nothing is allowed unless a rule grants it. Every process connects to the router as a Zenoh
client with its own user (`--credentials FILE`); a process with no or a wrong password cannot
open a session (the router refuses the handshake). What each user may do, under `spl/<match>/`:

| user | may publish | may receive |
|---|---|---|
| field-server | `sim/*/*/sensors`, `@truth/world`, `gc/clock`, `status`, `live/field/**` (and `gc/state` when it follows an external GameController); token `alive/field-server` | `sim/*/*/command`, `gc/reply`, `control/stop`; tokens `alive/**` |
| gamecontroller | `gc/state`, `gc/reply`, replies on `gc/command`; token `alive/gamecontroller` | `gc/clock`, `gc/return/*/*`, queries on `gc/command` (its queryable); token `alive/field-server` |
| agent-<team>-<player> | `sim/<team>/<player>/command`, `team/<team>/<player>`, `gc/return/<team>/<player>`, `live/<team>/<player>/**`; tokens `alive/agent/<team>/<player>`, `teamcomm-alive/<team>/<player>` | `sim/<team>/<player>/sensors`, `gc/state`, `team/<team>/*`, `@truth/world` (read only); tokens `alive/field-server`, `teamcomm-alive/<team>/*` |
| referee (`spl gc`, the manual referee) | queries on `gc/command` | the game controller's replies |
| the router's own session (launcher) | `control/*` | `status`, `gc/state`, `live/**` (the live view), tokens `alive/**` |

Every user may also learn where the subscribers are (`declare_subscriber` towards it on the
match prefix: the names of keys, never their data); without it a client's publisher sends
nowhere. The truth is the deliberate exception: an agent's simulator interface renders its
camera image from the whole world (every robot and the ball can be in view), so agents get a
read-only grant on `@truth/world` rather than eight per-robot copies of the same frame every
camera tick; an agent can read the truth but never publish it, and its logic never sees it (only
the interface's renderer and oracle perception do).

Mutual TLS, also on loopback: the match has its own certificate authority (`make_tls`, P-256
keys made with openssl into `secure/tls/`, valid two days); it signs the router's certificate
(for the addresses it listens on) and one client certificate per process whose common name is
the process's user. The router listens on `tls/` endpoints only and requires a client
certificate signed by the match's authority (`enable_mtls`); each access-control subject is
bound to both the user and the certificate common name, so a process needs its own password and
its own certificate: a certificate of another authority (or none) fails the TLS handshake, a
wrong password fails the Zenoh handshake, and another process's password with one's own
certificate matches no subject (deny by default: nothing is delivered to it, nothing from it).
"""

from __future__ import annotations

import ipaddress
import json
import os
import secrets
import socket
import subprocess
import time
from dataclasses import dataclass, field

from spl.bus import FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, Keys, check_endpoint, is_loopback, open_router

SECURE_DIR = "secure"
REFEREE_USER = "referee"
"""The manual referee's user (`spl gc` in a secure match): it may only ask the game controller."""
USERS_FILE = "users.txt"
ROUTER_USER = "router"
TLS_DIR = "tls"
"""The match's certificate authority, the router's certificate and every process's, under `secure/`."""
CERT_DAYS = 2


class CredentialsError(ValueError):
    """A credentials file that is missing, unreadable or malformed."""


@dataclass(frozen=True)
class Credentials:
    """One process's Zenoh user and password, the certificate of the authority that signed the
    router's TLS certificate (`root_ca`), and the process's own client certificate and key,
    signed by the match's authority (mutual TLS). The TLS fields are empty only for a router on
    plain TCP (the benchmark's comparison), never in a match."""

    user: str
    password: str
    root_ca: str = ""
    certificate: str = ""
    private_key: str = ""

    @classmethod
    def load(cls, path: str) -> "Credentials":
        try:
            with open(path) as fh:
                d = json.load(fh)
            user, password = d["user"], d["password"]
            tls = [d.get(k, "") for k in ("root_ca", "certificate", "private_key")]
        except OSError as exc:
            raise CredentialsError(f"cannot read the credentials file {path}: {exc.strerror}") from None
        except (ValueError, KeyError, TypeError, AttributeError):
            raise CredentialsError(f"{path} is not a credentials file (JSON with user and password)") from None
        if not (isinstance(user, str) and isinstance(password, str) and all(isinstance(x, str) for x in tls) and user and password):
            raise CredentialsError(f"{path} is not a credentials file (JSON with user and password)")
        if bool(tls[1]) != bool(tls[2]):
            raise CredentialsError(f"{path} names a certificate without its private key, or a key without its certificate")
        # relative paths are relative to the credentials file (the run folder's secure/ copied to another machine)
        here = os.path.dirname(os.path.abspath(path))
        tls = [os.path.join(here, f) if f else "" for f in tls]
        for f in tls:
            if f and not os.path.isfile(f):
                raise CredentialsError(f"{path} names the file {f}, which is not there")
        return cls(user, password, *tls)


def user_of(process: str) -> str:
    """The Zenoh user of a process: `field-server`, `gamecontroller`, `agent-blue-2`."""
    if process in (FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, REFEREE_USER):
        return process
    team, _, player = process.partition("-")
    return f"agent-{team}-{player}"


def _write_private(path: str, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(text)


def write_credentials(run_dir: str, processes: list[str], root_ca: str = "",
                      clients: dict[str, dict[str, str]] | None = None) -> dict[str, str]:
    """Generate a password per process (and for the router) into `run_dir/secure/`; the path of
    each process's credentials file, by process name (`field-server`, `gamecontroller`, `blue-2`).
    The router's user table is `run_dir/secure/users.txt`. `root_ca`: the certificate clients
    check the router's TLS certificate against; `clients`: each user's client certificate and key
    (`make_tls`), both written into the credentials files. Files inside `secure/` are named by
    their path from it (`tls/agent-blue-2.pem`), so the folder works wherever it is copied."""
    folder = os.path.abspath(os.path.join(run_dir, SECURE_DIR))
    os.makedirs(folder, mode=0o700, exist_ok=True)

    def mine(f: str) -> str:  # a file of this folder by its path from here: the folder can move to another machine
        f = os.path.abspath(f)
        return os.path.relpath(f, folder) if f.startswith(folder + os.sep) else f

    table = []
    paths = {}
    for name in [ROUTER_USER, *processes]:
        user = ROUTER_USER if name == ROUTER_USER else user_of(name)
        password = secrets.token_urlsafe(24)
        table.append(f"{user}:{password}")
        path = os.path.join(folder, f"{name}.json")
        entry = {"user": user, "password": password, **({"root_ca": mine(root_ca)} if root_ca else {})}
        if clients and user in clients:
            entry.update(certificate=mine(clients[user]["certificate"]), private_key=mine(clients[user]["private_key"]))
        _write_private(path, json.dumps(entry))
        paths[name] = path
    _write_private(os.path.join(folder, USERS_FILE), "\n".join(table) + "\n")
    return paths


class CertificateError(RuntimeError):
    """openssl is missing or could not make a certificate."""


def _san(addresses: list[str]) -> str:
    out = []
    for a in dict.fromkeys(addresses):
        try:
            out.append(f"IP:{ipaddress.ip_address(a.strip('[]'))}")
        except ValueError:
            out.append(f"DNS:{a}")
    return ",".join(out)


def _openssl(argv: list[str], what: str) -> subprocess.Popen:
    try:
        return subprocess.Popen(["openssl", *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    except OSError as exc:
        raise CertificateError(f"{what}: cannot run openssl ({exc.strerror})") from None


def _wait(procs: list[tuple[subprocess.Popen, str]]) -> None:
    failed = []
    for p, what in procs:
        try:
            _, err = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
            failed.append(f"{what}: openssl took over 30 s")
            continue
        if p.returncode != 0:
            failed.append(f"{what}: {err.strip().splitlines()[-1] if err.strip() else f'exit code {p.returncode}'}")
    if failed:
        raise CertificateError(failed[0])


KEY = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]


def make_tls(folder: str, addresses: list[str], clients: list[str] = (), router: bool = True) -> dict:
    """The match's certificate authority, the router's certificate for `addresses` (IP or DNS
    subject alternative names; `router=False`: none, the router has its host's own) and a client
    certificate per user of `clients` (common name = the user), made with openssl: P-256 keys,
    valid two days, keys readable by their owner only. The certificates after the authority are
    made in parallel (one openssl each, ~10-20 ms). Returns the paths: `root_ca`, `certificate`
    and `private_key` (the router's), and `clients`: user -> {`certificate`, `private_key`}."""
    folder = os.path.abspath(folder)  # the credentials files name these paths, wherever a process starts
    os.makedirs(folder, mode=0o700, exist_ok=True)
    ca_key, ca = os.path.join(folder, "ca.key"), os.path.join(folder, "ca.pem")
    old = os.umask(0o077)  # every key openssl writes: owner only
    try:
        _wait([(_openssl(["req", "-x509", *KEY, "-keyout", ca_key, "-out", ca, "-days", str(CERT_DAYS), "-subj", "/CN=spl match CA",
                          "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign"],
                         "cannot make the match's certificate authority"), "cannot make the match's certificate authority")])
        jobs = []

        def sign(name: str, cn: str, ext: list[str], what: str) -> dict[str, str]:
            out = {"certificate": os.path.join(folder, f"{name}.pem"), "private_key": os.path.join(folder, f"{name}.key")}
            argv = ["req", "-x509", *KEY, "-keyout", out["private_key"], "-out", out["certificate"], "-days", str(CERT_DAYS),
                    "-subj", f"/CN={cn}", "-CA", ca, "-CAkey", ca_key, "-addext", "basicConstraints=critical,CA:FALSE"]
            for e in ext:
                argv += ["-addext", e]
            jobs.append((_openssl(argv, what), what))
            return out

        result: dict = {"root_ca": ca, "clients": {}}
        if router:
            if not addresses:
                raise CertificateError("the router's certificate needs at least one address")
            result.update(sign("router", addresses[0], [f"subjectAltName={_san(addresses)}", "keyUsage=critical,digitalSignature",
                                                       "extendedKeyUsage=serverAuth"], "cannot make the router's certificate"))
        for user in clients:
            result["clients"][user] = sign(user, user, [f"subjectAltName=DNS:{user}", "keyUsage=critical,digitalSignature",
                                                        "extendedKeyUsage=clientAuth"], f"cannot make the certificate of {user}")
        _wait(jobs)
    finally:
        os.umask(old)
    return result


@dataclass
class SecureMatch:
    """What a secure match's router needs, made by `prepare_secure_match`."""

    credentials: dict[str, str]
    """Each process's credentials file, by process name (and `router`)."""
    users_file: str
    router_password: str
    router_tls: dict = field(default_factory=dict)
    """Zenoh `transport/link/tls` of the router: its certificate and key, the match's authority
    that client certificates must be signed by, mutual TLS on."""
    seconds: float = 0.0
    """How long making the certificates and credentials took."""


def prepare_secure_match(run_dir: str, processes: list[str], addresses: list[str], certificate: dict[str, str] | None = None) -> SecureMatch:
    """Everything a secure match needs in `run_dir/secure/`: the match's certificate authority, a
    client certificate, a password and a credentials file per process, the router's user table,
    and (unless `certificate` gives the router's own: `certificate`, `private_key`, `root_ca` of
    its host) the router's certificate for `addresses`."""
    t0 = time.monotonic()
    pki = make_tls(os.path.join(run_dir, SECURE_DIR, TLS_DIR), addresses, [user_of(p) for p in processes], router=certificate is None)
    server = certificate or pki
    # a host certificate without its root: the clients check it against the system's roots
    paths = write_credentials(run_dir, processes, root_ca=server.get("root_ca", ""), clients=pki["clients"])
    return SecureMatch(credentials=paths, users_file=os.path.join(run_dir, SECURE_DIR, USERS_FILE),
                       router_password=Credentials.load(paths[ROUTER_USER]).password,
                       router_tls={"listen_certificate": server["certificate"], "listen_private_key": server["private_key"],
                                   "root_ca_certificate": pki["root_ca"], "enable_mtls": True},
                       seconds=time.monotonic() - t0)


TEAM_LINK_PREFIX = "teamlink-"


@dataclass(frozen=True)
class TeamLinkCredentials:
    """A robot's user and password on its team's links (`spl match --hosts` with network faults),
    and the team's table of them (`user:password` a line), against which it checks a teammate
    that connects to it."""

    user: str
    password: str
    dictionary_file: str

    @classmethod
    def load(cls, path: str) -> "TeamLinkCredentials":
        try:
            with open(path) as fh:
                d = json.load(fh)
            user, password, table = d["user"], d["password"], d["dictionary_file"]
        except OSError as exc:
            raise CredentialsError(f"cannot read the team-link credentials file {path}: {exc.strerror}") from None
        except (ValueError, KeyError, TypeError):
            raise CredentialsError(f"{path} is not a team-link credentials file (JSON with user, password, dictionary_file)") from None
        if not all(isinstance(x, str) and x for x in (user, password, table)):
            raise CredentialsError(f"{path} is not a team-link credentials file (JSON with user, password, dictionary_file)")
        if not os.path.isfile(table):
            raise CredentialsError(f"{path} names the team's table {table}, which is not there")
        return cls(user, password, table)


def write_team_link_credentials(run_dir: str, agents: list[str]) -> dict[str, str]:
    """A password per robot for its team's links, apart from its router password, and one table
    per team (`secure/teamlink-<team>.txt`): the path of each robot's file, by robot name. A robot
    holds its team's table (it checks the teammates that connect to it), never the other team's,
    and no router password but its own."""
    folder = os.path.join(run_dir, SECURE_DIR)
    os.makedirs(folder, mode=0o700, exist_ok=True)
    paths = {}
    for team in sorted({a.partition("-")[0] for a in agents}):
        mates = [a for a in agents if a.startswith(team + "-")]
        table_path = os.path.join(folder, f"{TEAM_LINK_PREFIX}{team}.txt")
        rows = []
        for a in mates:
            user, password = user_of(a), secrets.token_urlsafe(24)
            rows.append(f"{user}:{password}")
            paths[a] = os.path.join(folder, f"{TEAM_LINK_PREFIX}{a}.json")
            _write_private(paths[a], json.dumps({"user": user, "password": password, "dictionary_file": table_path}))
        _write_private(table_path, "\n".join(rows) + "\n")
    return paths


def _rule(rule_id: str, messages: list[str], flows: list[str], keys: list[str]) -> dict:
    return {"id": rule_id, "messages": messages, "flows": flows, "permission": "allow", "key_exprs": keys}


def access_control(keys: Keys, agents: list[str], external_gc: bool = False, certificates: bool = True) -> dict:
    """The access-control list of a match (Zenoh `access_control` configuration), deny by default.
    `external_gc`: the field server relays an external GameController's packets on `gc/state`.
    `certificates`: each subject is the user *and* the common name of its client certificate
    (mutual TLS); without, the user alone (a router on plain TCP: the benchmark's comparison)."""
    p = keys.prefix
    rules: list[dict] = []
    subjects: list[dict] = []
    policies: list[dict] = []

    def grant(user: str, publish: list[str], receive: list[str], tokens: list[str], watch: list[str],
              extra: list[dict] | None = None) -> None:
        mine = [dict(r, id=f"{user} {r['id']}") for r in extra or []]
        if publish:
            mine.append(_rule(f"{user} publishes", ["put", "delete"], ["ingress"], publish))
        if receive:
            mine.append(_rule(f"{user} receives", ["put", "delete"], ["egress"], receive))
            mine.append(_rule(f"{user} subscribes", ["declare_subscriber"], ["ingress"], receive))
        if tokens:
            mine.append(_rule(f"{user} announces", ["liveliness_token"], ["ingress"], tokens))
        if watch:
            mine.append(_rule(f"{user} watches", ["declare_liveliness_subscriber", "liveliness_query"], ["ingress"], watch))
            mine.append(_rule(f"{user} sees", ["liveliness_token", "reply"], ["egress"], watch))
        mine.append(_rule(f"{user} learns subscribers", ["declare_subscriber"], ["egress"], [f"{p}/**", keys.truth]))
        rules.extend(mine)
        subjects.append({"id": user, "usernames": [user], **({"cert_common_names": [user]} if certificates else {})})
        policies.append({"rules": [r["id"] for r in mine], "subjects": [user]})

    grant(user_of(FIELD_SERVER_ROLE),
          publish=[f"{p}/sim/*/*/sensors", keys.truth, keys.gc_clock, keys.status, f"{p}/live/field/**",
                   *([keys.game_state] if external_gc else [])],
          receive=[keys.all_commands(), keys.gc_reply, keys.stop],
          tokens=[keys.alive(FIELD_SERVER_ROLE)], watch=[keys.alive_all])
    grant(user_of(GAMECONTROLLER_ROLE),
          publish=[keys.game_state, keys.gc_reply], receive=[keys.gc_clock, keys.gc_returns],
          tokens=[keys.alive(GAMECONTROLLER_ROLE)], watch=[keys.alive(FIELD_SERVER_ROLE)],
          extra=[_rule("answers", ["declare_queryable", "reply"], ["ingress"], [keys.gc_command]),
                 _rule("is asked", ["query"], ["egress"], [keys.gc_command])])
    grant(user_of(REFEREE_USER), publish=[], receive=[], tokens=[], watch=[],
          extra=[_rule("asks", ["query"], ["ingress"], [keys.gc_command]),
                 _rule("hears", ["reply"], ["egress"], [keys.gc_command]),
                 _rule("finds the game controller", ["declare_queryable"], ["egress"], [keys.gc_command])])
    for name in agents:
        team, _, player = name.partition("-")
        grant(user_of(name),
              publish=[keys.command(team, int(player)), keys.team_message(team, int(player)), keys.gc_return(team, int(player)),
                       f"{p}/live/{team}/{player}/**"],
              receive=[keys.sensors(team, int(player)), keys.game_state, keys.team_messages(team), keys.truth],
              tokens=[keys.alive(f"agent/{team}/{player}"), f"{p}/teamcomm-alive/{team}/{player}"],
              watch=[keys.alive(FIELD_SERVER_ROLE), f"{p}/teamcomm-alive/{team}/*"])
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


WILDCARD_HOSTS = ("0.0.0.0", "[::]", "::")


def tls_endpoints(listen: list[str]) -> tuple[list[str], list[str]]:
    """The router's endpoints, all `tls/` (mutual TLS): a `tcp/` endpoint becomes `tls/` on the same
    address and port; other protocols are refused (ValueError). Also the lines saying what moved."""
    out, moved = [], []
    for e in listen:
        check_endpoint(e)
        proto, _, where = e.partition("/")
        if proto == "tcp":
            out.append(f"tls/{where}")
            moved.append(f"{e} -> tls/{where}")
        elif proto == "tls":
            out.append(e)
        else:
            raise ValueError(f"secure mode listens on tls/ endpoints only (mutual TLS), not on {e}")
    return out, moved


def _host_addresses() -> list[str]:
    """This machine's IPv4 addresses (`ip -j addr`), and its name."""
    out = []
    try:
        done = subprocess.run(["ip", "-j", "-4", "addr"], capture_output=True, text=True, timeout=5)
        for link in json.loads(done.stdout or "[]"):
            out += [a["local"] for a in link.get("addr_info", []) if a.get("local")]
    except (OSError, ValueError, subprocess.TimeoutExpired, KeyError, TypeError):
        pass
    return [*out, socket.gethostname()]


def certificate_addresses(listen: list[str], extra: list[str] = ()) -> list[str]:
    """The names the router's certificate must carry for `listen` (`tls/HOST:PORT`): each host,
    every address of this machine for a wildcard (0.0.0.0), loopback always, and `extra` (names
    the clients use, e.g. the machine's DNS name)."""
    out = []
    for e in listen:
        host = e.partition("/")[2].rpartition(":")[0]
        out += _host_addresses() if host in WILDCARD_HOSTS else [host.strip("[]")]
    return list(dict.fromkeys([*out, *extra, "127.0.0.1", "localhost"]))


def local_endpoint(endpoint: str) -> str:
    """Where a process on the router's own machine connects to it: a wildcard host becomes loopback."""
    proto, _, where = endpoint.partition("/")
    host, _, port = where.rpartition(":")
    return f"{proto}/127.0.0.1:{port}" if host in WILDCARD_HOSTS else endpoint


def open_match_router(run_dir: str, keys: Keys, agents: list[str], listen: list[str], *, external_gc: bool = False,
                      certificate: dict[str, str] | None = None, addresses: list[str] | None = None):
    """Make a secure match's certificates and credentials (`prepare_secure_match`: the field
    server, the game controller, `agents`, the referee) and open its router on `listen` (all
    `tls/`) with the match's access control: the router's session and the `SecureMatch`.
    `addresses`: the names of the router's certificate (default `certificate_addresses(listen)`)."""
    sm = prepare_secure_match(run_dir, [FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, *agents, REFEREE_USER],
                              addresses if addresses is not None else certificate_addresses(listen), certificate)
    router = open_router(listen, sm.users_file, access_control(keys, agents, external_gc=external_gc), sm.router_password, tls=sm.router_tls)
    return router, sm


def beyond_loopback(endpoints: list[str]) -> list[str]:
    """The endpoints of `endpoints` that are not on loopback."""
    return [e for e in endpoints if not is_loopback(e)]
