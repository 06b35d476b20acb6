"""Bus conventions: Zenoh session configuration and every key expression of a match.

All keys of a match live under `spl/<match_id>/`, so two matches on one machine never cross.
Ground truth lives under an `@truth` chunk: wildcards (`*`, `**`) never match chunks starting
with `@`, so no agent receives it by accident; a simulator interface that needs it (oracle
perception, rendering) names the key explicitly.
"""

from __future__ import annotations

import json
import re
import socket
from dataclasses import dataclass, field

import zenoh

MATCH_ID_RE = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")
TEAMS = ("blue", "red")
PLAYERS = (1, 2, 3, 4)


class BusError(RuntimeError):
    """The bus could not be set up (bad endpoint, port in use, ...)."""


def check_match_id(match_id: str) -> str:
    if not MATCH_ID_RE.match(match_id):
        raise ValueError(f"match id {match_id!r} must be 1-64 letters, digits, '-' or '_'")
    return match_id


@dataclass(frozen=True)
class Keys:
    """Key expressions of one match."""

    match_id: str

    @property
    def prefix(self) -> str:
        return f"spl/{self.match_id}"

    # simulator <-> agent, per robot
    def sensors(self, team: str, player: int) -> str:
        return f"{self.prefix}/sim/{team}/{player}/sensors"

    def command(self, team: str, player: int) -> str:
        return f"{self.prefix}/sim/{team}/{player}/command"

    def all_commands(self) -> str:
        return f"{self.prefix}/sim/*/*/command"

    # ground truth (explicit subscription only)
    @property
    def truth(self) -> str:
        return f"{self.prefix}/@truth/world"

    # game controller
    @property
    def game_state(self) -> str:
        return f"{self.prefix}/gc/state"

    @property
    def gc_clock(self) -> str:
        return f"{self.prefix}/gc/clock"

    @property
    def gc_reply(self) -> str:
        return f"{self.prefix}/gc/reply"

    @property
    def gc_command(self) -> str:
        """Queryable of the game controller: manual referee commands (`spl gc`)."""
        return f"{self.prefix}/gc/command"

    def gc_return(self, team: str, player: int) -> str:
        """A robot's status packet (RGrt) to the game controller."""
        return f"{self.prefix}/gc/return/{team}/{player}"

    @property
    def gc_returns(self) -> str:
        return f"{self.prefix}/gc/return/*/*"

    # team communication
    def team_message(self, team: str, player: int) -> str:
        return f"{self.prefix}/team/{team}/{player}"

    def team_messages(self, team: str) -> str:
        return f"{self.prefix}/team/{team}/*"

    # match progress (field server -> launcher)
    @property
    def status(self) -> str:
        return f"{self.prefix}/status"

    # match control (the launcher's alone)
    @property
    def control(self) -> str:
        return f"{self.prefix}/control/**"

    @property
    def stop(self) -> str:
        return f"{self.prefix}/control/stop"

    # liveliness
    def alive(self, role: str) -> str:
        return f"{self.prefix}/alive/{role}"

    @property
    def alive_all(self) -> str:
        return f"{self.prefix}/alive/**"


def agent_role(team: str, player: int) -> str:
    return f"agent/{team}/{player}"


FIELD_SERVER_ROLE = "field-server"
GAMECONTROLLER_ROLE = "gamecontroller"


@dataclass
class Endpoints:
    """Where a process listens and whom it connects to (Zenoh endpoints like tcp/127.0.0.1:7447)."""

    listen: list[str] = field(default_factory=list)
    connect: list[str] = field(default_factory=list)


ENDPOINT_RE = re.compile(r"^(tcp|udp|quic|tls|unixsock-stream)/.+")


def check_endpoint(e: str) -> str:
    if not ENDPOINT_RE.match(e):
        raise ValueError(f"bad Zenoh endpoint {e!r} (expected e.g. tcp/127.0.0.1:7447)")
    return e


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def port_in_use(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return True
    return False


LOOPBACK_HOSTS = ("127.", "localhost", "[::1]", "::1")


def is_loopback(endpoint: str) -> bool:
    """Whether an endpoint (`tcp/127.0.0.1:7447`) names a loopback address."""
    host = endpoint.split("/", 1)[-1]
    return host.startswith(LOOPBACK_HOSTS)


def _check_listen(endpoints: list[str]) -> None:
    for e in endpoints:
        m = re.match(r"^(?:tcp|tls)/([^:]+):(\d+)$", e)
        if m and int(m.group(2)) != 0 and port_in_use(m.group(1), int(m.group(2))):
            raise BusError(f"cannot listen on {e}: port {m.group(2)} is in use")


def open_session(endpoints: Endpoints, lease_ms: int = 2000, credentials=None) -> zenoh.Session:
    """A session with explicit endpoints and multicast scouting off.

    Plain mode (no `credentials`): a peer, listening on loopback only (a match reachable from
    other machines must run in secure mode). Secure mode (`credentials`, a
    `spl.security.Credentials`): a client of the match's router over mutual TLS (its own
    certificate), authenticated by its user and password, listening nowhere.
    """
    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("transport/shared_memory/enabled", "false")
    conf.insert_json5("transport/link/tx/lease", str(lease_ms))
    if credentials is not None:
        if endpoints.listen:
            raise BusError("a process in secure mode listens nowhere: it connects to the match's router (drop --listen)")
        if not endpoints.connect:
            raise BusError("secure mode needs the router's endpoint (--connect)")
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps(endpoints.connect))
        conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": credentials.user, "password": credentials.password}))
        tls = {"root_ca_certificate": credentials.root_ca} if credentials.root_ca else {}
        if credentials.certificate:  # mutual TLS: this process's own certificate, signed by the match's authority
            tls.update(enable_mtls=True, connect_certificate=credentials.certificate, connect_private_key=credentials.private_key)
        if tls:
            conf.insert_json5("transport/link/tls", json.dumps(tls))
    else:
        outside = [e for e in endpoints.listen if not is_loopback(e)]
        if outside:
            raise BusError(f"listening on {outside[0]}, beyond loopback, needs secure mode: connect to the match's router (spl router, or spl field-server --listen) with --credentials (ARCHITECTURE.md, \"Secure mode\")")
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("listen/endpoints", json.dumps(endpoints.listen or ["tcp/127.0.0.1:0"]))
        if endpoints.connect:
            conf.insert_json5("connect/endpoints", json.dumps(endpoints.connect))
        _check_listen(endpoints.listen)
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises a generic error type
        why = "wrong or missing credentials, or nothing listening there" if credentials is not None else str(exc)
        raise BusError(f"cannot open the Zenoh session ({why})") from None


TEAM_LINK_RE = re.compile(r"^udp/(\d+\.\d+\.\d+\.\d+):(\d+)$")


def check_team_link_endpoint(e: str) -> str:
    """A team-link endpoint: UDP on a private or loopback IPv4 address (`udp/10.77.0.2:7461`)."""
    import ipaddress

    m = TEAM_LINK_RE.match(e)
    if not m:
        raise ValueError(f"bad team-link endpoint {e!r} (expected udp/ADDRESS:PORT, e.g. udp/10.77.0.2:7461)")
    try:
        addr = ipaddress.ip_address(m.group(1))
    except ValueError:
        raise ValueError(f"bad team-link endpoint {e!r}: {m.group(1)} is not an IPv4 address") from None
    if not (addr.is_private or addr.is_loopback) or not 0 < int(m.group(2)) < 65536:
        raise ValueError(f"team-link endpoint {e!r} must name a private address and a port 1..65535")
    return e


def open_team_link(listen: str, connect: list[str], lease_ms: int = 10000, credentials=None) -> zenoh.Session:
    """The session of a robot's team link (`spl match --hosts` with network faults): a peer that
    listens on UDP at its host's address and connects to each teammate's, nothing else. Team
    messages then travel as one UDP datagram per message and teammate (express publishers), so a
    network that drops or limits these datagrams loses or delays real messages; UDP does not resend.
    Only private addresses (the namespaces of `spl hosts`). `credentials` (a
    `spl.security.TeamLinkCredentials`): this robot's user and password, and its team's table; a
    peer that connects without a password of the table is refused (Zenoh's user-password
    authentication of the handshake). There is no access control on the link: a teammate could
    publish under another's key; the team-message decoder checks each sender against its key and
    the plausibility of what it says."""
    for e in [listen, *connect]:
        check_team_link_endpoint(e)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("transport/shared_memory/enabled", "false")
    conf.insert_json5("transport/link/tx/lease", str(lease_ms))
    if credentials is not None:
        conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": credentials.user, "password": credentials.password,
                                                               "dictionary_file": credentials.dictionary_file}))
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises a generic error type
        raise BusError(f"cannot open the team link on {listen} ({exc})") from None


def reachable(session: zenoh.Session) -> str:
    """Whom the session reaches: 'the router' / 'N peers', or 'no router and no peer'."""
    try:
        routers = list(session.info.routers_zid())
        peers = list(session.info.peers_zid())
    except Exception:  # noqa: BLE001 - a closing session
        return "unknown"
    if routers:
        return "the router"
    return f"{len(peers)} peer(s)" if peers else "no router and no peer"


class MissingReport:
    """Says on stderr, every `every` s from `after` s on, what a process waits for and does not
    see (`missing()` names it: `field-server`, `teammate 3`), with the endpoints it was given and
    whether its session reaches anyone, until nothing is missing or `close()`. A process that
    cannot reach the others says so within seconds instead of at its start timeout."""

    def __init__(self, prog: str, session: zenoh.Session, missing, where: list[str], after: float = 5.0, every: float = 10.0) -> None:
        import threading

        self.prog, self.session, self.missing, self.where = prog, session, missing, where
        self.after, self.every = after, every
        self._stop = threading.Event()
        self.reported: list[str] = []
        self._thread = threading.Thread(target=self._run, name="missing-report", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import sys
        import time

        t0 = time.monotonic()
        wait = self.after
        while not self._stop.wait(wait):
            names = self.missing()
            if not names:
                return
            line = (f"{self.prog}: after {time.monotonic() - t0:.0f} s still no {', '.join(names)} "
                    f"(endpoints {', '.join(self.where) or 'none'}; this session reaches {reachable(self.session)})")
            self.reported.append(line)
            print(line, file=sys.stderr, flush=True)
            wait = self.every

    def close(self) -> None:
        self._stop.set()


def open_router(listen: list[str], users_file: str, acl: dict, router_password: str, lease_ms: int = 2000,
                tls: dict | None = None) -> zenoh.Session:
    """The match's router: listens on `listen`, accepts only the users of `users_file` (one
    `user:password` a line) and applies the access-control list `acl` (`spl.security`). Its own
    session is the launcher's. `tls`: Zenoh `transport/link/tls` settings for `tls/` endpoints;
    with mutual TLS (`enable_mtls`) it listens on `tls/` endpoints only (a plain TCP one would let
    a client in without a certificate)."""
    if tls and tls.get("enable_mtls"):
        plain = [e for e in listen if not e.startswith("tls/")]
        if plain:
            raise BusError(f"the match's router listens on tls/ endpoints only (mutual TLS), not on {plain[0]}")
    _check_listen(listen)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("transport/shared_memory/enabled", "false")
    conf.insert_json5("transport/link/tx/lease", str(lease_ms))
    conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": "router", "password": router_password, "dictionary_file": users_file}))
    conf.insert_json5("access_control", json.dumps(acl))
    conf.insert_json5("adminspace/enabled", "false")
    if tls:
        conf.insert_json5("transport/link/tls", json.dumps(tls))
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises a generic error type
        raise BusError(f"cannot start the match's router ({exc})") from None


class Waker:
    """Wakes a main loop that blocks on a Zenoh channel receiver.

    Channel receivers (`FifoChannel`) are the cheapest way to receive (no Python callback per
    message), but `recv()` has no timeout. A `Waker` owns a thread that publishes a marker on the
    channel's key when asked to (e.g. from a liveliness callback, which must not call Zenoh
    itself), or when the main loop has made no progress for a while (a stall watch), so the
    blocked `recv()` returns and the loop can look at what happened. Markers are session-local:
    they never leave the process (so they need no right to publish on the key in secure mode),
    and a loop woken by one only looks again at the state it waits for (a marker from elsewhere
    changes nothing).
    """

    def __init__(self, session: zenoh.Session, poll: float = 0.5) -> None:
        import threading
        import time

        self.session = session
        self._cv = threading.Condition()
        self._pending: list[tuple[str, bytes]] = []
        self._watch: tuple[float, str, bytes] | None = None
        self._last = time.monotonic()
        self._poll = poll
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="waker", daemon=True)
        self._thread.start()

    def wake(self, key: str, payload: bytes) -> None:
        """Publish `payload` on `key` soon (safe to call from Zenoh callbacks)."""
        with self._cv:
            self._pending.append((key, payload))
            self._cv.notify()

    def watch(self, seconds: float, key: str, payload: bytes) -> None:
        """Publish `payload` on `key` whenever `progress()` has not been called for `seconds`."""
        self._watch = (seconds, key, payload)
        self.progress()

    def progress(self) -> None:
        """The main loop moved on (cheap: no lock, no wake-up)."""
        import time

        self._last = time.monotonic()

    def _run(self) -> None:
        import time

        while True:
            with self._cv:
                if not self._closed and not self._pending:
                    w = self._watch
                    # look at least twice per watch period (a short watch is seen in time)
                    self._cv.wait(min(self._poll, w[0] / 2) if w is not None else self._poll)
                if self._closed:
                    return
                items, self._pending = self._pending, []
                w = self._watch
                if w is not None and time.monotonic() - self._last > w[0]:
                    items.append((w[1], w[2]))
                    self._last = time.monotonic()
            for key, payload in items:
                try:
                    self.session.put(key, payload, allowed_destination=zenoh.Locality.SESSION_LOCAL)
                except Exception:
                    return

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify()


def undeclare_all(*entities) -> None:
    """Undeclare subscribers, publishers and tokens, ignoring the ones already gone (shutdown)."""
    for e in entities:
        if e is None:
            continue
        try:
            e.undeclare()
        except Exception:
            pass
