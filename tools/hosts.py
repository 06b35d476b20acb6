"""`spl hosts`: a match's processes on separate network hosts of one machine (Linux network namespaces).

    spl hosts up [--hosts PLAN.toml]     # create the hosts (default: field, blue, red)
    spl hosts status [--json]            # every set of hosts: namespaces, addresses, processes, nftables
    spl hosts down                       # remove `spl hosts up`'s set and what killed runs left behind

A set of hosts is one network namespace per host, each with one interface `eth0` whose other end
(a veth pair) is a port of a private bridge; the bridge lives in a namespace of its own
(`<set>-lan`), so nothing is added to the machine's own network: no address, no interface, no
firewall rule outside the namespaces this tool creates. Addresses come from the plan's subnet
(default 10.77.0.0/24, private, RFC 1918), in the order of the hosts (field 10.77.0.1, blue
10.77.0.2, red 10.77.0.3); each namespace also has its loopback. `spl match --hosts default|PLAN`
creates its own set (named after the launcher's pid), plays the match across it and removes it on
exit, Ctrl-C or failure; a set whose owner died is removed by the next `spl hosts down`.

Team-message faults (`spl match --net-loss P --net-rate KBIT`): an nftables table `inet spl_team`
in every namespace that hosts agents drops each UDP packet to or from a team-link port with
probability P (`numgen random`) in the input hook (so each packet is judged once, by the host it
arrives at), and gives the ones leaving a traffic class (`meta priority`) whose `htb` class on
`lo` and `eth0` holds a token bucket (`tbf`) of KBIT kbit/s. Nothing else (the
router's TCP/TLS port: sensors, commands, truth, game state) is touched. Root only.
"""

from __future__ import annotations

import argparse
import ctypes
import ipaddress
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field

from spl.cliutil import ArgumentParser, fail

NAMESPACE_PREFIX = "spl-"
"""Every namespace this tool creates is named `<set>-<host>`, and every set's name starts with this."""
UP_SET = "spl"
"""The set `spl hosts up` creates (`spl-field`, `spl-blue`, `spl-red`, `spl-lan`)."""
STATE_DIR = "/run/spl-hosts"
"""One JSON file per set: its owner's pid (0 for `spl hosts up`), the plan, its namespaces."""
DEFAULT_SUBNET = "10.77.0.0/24"
BRIDGE = "br0"
NFT_TABLE = "spl_team"
TEAM_MARK = 0x5E
"""Firewall mark of arriving team-link packets (the drop and the counter of those let through)."""
TEAM_CLASS = "1:1"
"""The traffic class (htb) of team-link packets: the one with the token bucket."""
TBF_LATENCY_MS = 200
"""The longest a team-link packet waits in the token bucket's queue; later ones are dropped."""
TEAM_PORT_BASE = 7460
"""An agent's team-link UDP port: base + 10 × team index + player (blue-1 7461, red-4 7474)."""
ROUTER_PORT = 7447
HOST_NAME_RE = re.compile(r"^[a-z][a-z0-9]{0,10}$")
CLONE_NEWNET = 0x40000000
ALL_AGENTS = [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]
PROCESSES = ["field-server", "gamecontroller", *ALL_AGENTS]


class HostsError(RuntimeError):
    """The hosts could not be created, changed or removed (one line naming the step)."""


@dataclass(frozen=True)
class Host:
    name: str
    address: str
    processes: tuple[str, ...]


@dataclass(frozen=True)
class HostsPlan:
    """Which process runs on which host, and the hosts' addresses."""

    hosts: tuple[Host, ...]
    prefix_length: int = 24
    source: str = "default"

    def host_of(self, process: str) -> Host:
        for h in self.hosts:
            if process in h.processes:
                return h
        raise KeyError(process)

    def as_dict(self) -> dict:
        return {"source": self.source, "hosts": {h.name: {"address": h.address, "processes": list(h.processes)} for h in self.hosts}}


def default_plan() -> HostsPlan:
    """field (field server, game controller, the router), blue (blue's robots), red (red's robots)."""
    return plan_from_dict({"hosts": {"field": {"processes": ["field-server", "gamecontroller"]},
                                     "blue": {"processes": [a for a in ALL_AGENTS if a.startswith("blue")]},
                                     "red": {"processes": [a for a in ALL_AGENTS if a.startswith("red")]}}}, "default")


def plan_from_dict(data: dict, source: str) -> HostsPlan:
    """A plan from its TOML table (`subnet`, `[hosts.<name>]` with `processes` and an optional
    `address`); ValueError naming the problem."""
    unknown = set(data) - {"subnet", "hosts"}
    if unknown:
        raise ValueError(f"{source}: unknown key {sorted(unknown)[0]!r} (expected subnet, [hosts.NAME])")
    try:
        net = ipaddress.ip_network(data.get("subnet", DEFAULT_SUBNET))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{source}: bad subnet: {exc}") from None
    if not net.is_private or net.version != 4:
        raise ValueError(f"{source}: subnet {net} is not a private IPv4 range (10/8, 172.16/12, 192.168/16)")
    hosts_table = data.get("hosts")
    if not isinstance(hosts_table, dict) or not hosts_table:
        raise ValueError(f"{source}: no [hosts.NAME] tables")
    free = iter(net.hosts())
    hosts, placed = [], {}
    for name, table in hosts_table.items():
        if not HOST_NAME_RE.match(name) or name == "lan":
            raise ValueError(f"{source}: host name {name!r} must be 1-11 lower-case letters or digits, starting with a letter (not 'lan')")
        if not isinstance(table, dict) or set(table) - {"processes", "address"}:
            raise ValueError(f"{source}: [hosts.{name}] takes processes = [...] and an optional address")
        procs = table.get("processes", [])
        if not isinstance(procs, list) or not all(isinstance(p, str) for p in procs):
            raise ValueError(f"{source}: hosts.{name}.processes must be a list of process names")
        for p in procs:
            if p not in PROCESSES:
                raise ValueError(f"{source}: unknown process {p!r} on host {name} (field-server, gamecontroller, blue-1..red-4)")
            if p in placed:
                raise ValueError(f"{source}: {p} is placed on two hosts ({placed[p]} and {name})")
            placed[p] = name
        if "address" in table:
            try:
                addr = ipaddress.ip_address(table["address"])
            except (ValueError, TypeError):
                raise ValueError(f"{source}: hosts.{name}.address {table['address']!r} is not an IPv4 address") from None
            if addr not in net or addr in (net.network_address, net.broadcast_address):
                raise ValueError(f"{source}: hosts.{name}.address {addr} is not a host address of the subnet {net}")
        else:
            addr = next(a for a in free if str(a) not in {h.address for h in hosts})
        hosts.append(Host(name, str(addr), tuple(procs)))
    if len({h.address for h in hosts}) != len(hosts):
        raise ValueError(f"{source}: two hosts have the same address")
    for p in ("field-server", "gamecontroller"):
        if p not in placed:
            raise ValueError(f"{source}: no host runs the {p}")
    return HostsPlan(tuple(hosts), net.prefixlen, source)


def load_plan(spec: str) -> HostsPlan:
    """`default` or the path of a plan file (ValueError naming the problem)."""
    if spec == "default":
        return default_plan()
    try:
        with open(spec, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"cannot read the hosts plan {spec}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"the hosts plan {spec} is not valid TOML: {exc}") from None
    return plan_from_dict(data, spec)


def team_port(agent: str) -> int:
    team, _, player = agent.partition("-")
    return TEAM_PORT_BASE + 10 * ("blue", "red").index(team) + int(player)


# ---- the machine ---------------------------------------------------------------------------------------

def missing_requirement(need_nft: bool = False) -> str:
    """Why hosts cannot be made here ('' when they can): not root, no `ip`, no namespaces, no `nft`."""
    if os.geteuid() != 0:
        return "needs root (it creates network namespaces)"
    if shutil.which("ip") is None:
        return "needs the ip command (iproute2)"
    if not os.path.exists("/proc/self/ns/net"):
        return "this kernel has no network namespaces"
    if need_nft and shutil.which("nft") is None:
        return "needs nftables (the nft command) for --net-loss/--net-rate"
    if need_nft and shutil.which("tc") is None:
        return "needs the tc command (iproute2) for --net-rate"
    return ""


def _run(argv: list[str], what: str, stdin: str | None = None) -> str:
    try:
        done = subprocess.run(argv, input=stdin, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise HostsError(f"{what}: {exc}") from None
    if done.returncode != 0:
        raise HostsError(f"{what}: {(done.stderr or done.stdout).strip() or f'exit code {done.returncode}'}")
    return done.stdout


def namespaces() -> list[str]:
    """Names of every network namespace of the machine (`ip netns list`)."""
    out = _run(["ip", "netns", "list"], "cannot list the network namespaces")
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def namespace(set_name: str, host: str) -> str:
    return f"{set_name}-{host}"


def _state_path(set_name: str) -> str:
    return os.path.join(STATE_DIR, f"{set_name}.json")


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def up(plan: HostsPlan, set_name: str = UP_SET, owner: int = 0) -> list[str]:
    """Create the set's namespaces, bridge and veth pairs; their names. A failure part-way
    removes what was made (HostsError)."""
    if not set_name.startswith(NAMESPACE_PREFIX.rstrip("-")):
        raise HostsError(f"a set's name starts with {NAMESPACE_PREFIX.rstrip('-')!r}")
    existing = set(namespaces())
    lan = namespace(set_name, "lan")
    wanted = [lan, *(namespace(set_name, h.name) for h in plan.hosts)]
    clash = [n for n in wanted if n in existing]
    if clash:
        raise HostsError(f"the namespace {clash[0]} exists already (spl hosts down removes a set left behind)")
    os.makedirs(STATE_DIR, exist_ok=True)
    with open(_state_path(set_name), "w") as fh:
        json.dump({"owner": owner, "plan": plan.as_dict(), "namespaces": wanted, "created": time.time()}, fh)
    try:
        _run(["ip", "netns", "add", lan], f"cannot create the namespace {lan}")
        _run(["ip", "-n", lan, "link", "add", BRIDGE, "type", "bridge"], "cannot create the bridge")
        _run(["ip", "-n", lan, "link", "set", BRIDGE, "up"], "cannot bring the bridge up")
        for h in plan.hosts:
            ns = namespace(set_name, h.name)
            port = f"v-{h.name}"
            _run(["ip", "netns", "add", ns], f"cannot create the namespace {ns}")
            _run(["ip", "-n", lan, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", ns],
                 f"cannot create the veth pair of {h.name}")
            _run(["ip", "-n", lan, "link", "set", port, "master", BRIDGE, "up"], f"cannot attach {h.name} to the bridge")
            _run(["ip", "-n", ns, "addr", "add", f"{h.address}/{plan.prefix_length}", "dev", "eth0"], f"cannot give {h.name} its address")
            _run(["ip", "-n", ns, "link", "set", "eth0", "up"], f"cannot bring {h.name}'s interface up")
            _run(["ip", "-n", ns, "link", "set", "lo", "up"], f"cannot bring {h.name}'s loopback up")
    except HostsError:
        down(set_name)
        raise
    return wanted


def _set_names() -> dict[str, dict]:
    """Every set with a state file: name -> state."""
    out = {}
    if os.path.isdir(STATE_DIR):
        for fn in sorted(os.listdir(STATE_DIR)):
            if fn.endswith(".json"):
                try:
                    with open(os.path.join(STATE_DIR, fn)) as fh:
                        out[fn[:-5]] = json.load(fh)
                except (OSError, ValueError):
                    out[fn[:-5]] = {"owner": 0, "namespaces": []}
    return out


def namespace_pids(ns: str) -> list[int]:
    try:
        out = _run(["ip", "netns", "pids", ns], f"cannot list the processes of {ns}")
    except HostsError:
        return []
    return [int(x) for x in out.split() if x.isdigit()]


def down(set_name: str, grace: float = 3.0) -> list[str]:
    """Remove one set: its processes (SIGTERM, then SIGKILL after `grace` s), its namespaces (with
    their interfaces, bridge and nftables tables) and its state file; the namespaces removed."""
    state = _set_names().get(set_name, {})
    head = set_name + "-"
    mine = sorted(set(state.get("namespaces", [])) | {n for n in namespaces() if n.startswith(head) and n[len(head):].isalnum()})
    present = set(namespaces())
    mine = [n for n in mine if n in present]
    pids = {p for ns in mine for p in namespace_pids(ns)} - {os.getpid()}
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for p in pids:
            try:
                os.kill(p, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(_pid_alive(p) for p in pids):
            time.sleep(0.05)
        pids = {p for p in pids if _pid_alive(p)}
        if not pids:
            break
    for ns in mine:
        _run(["ip", "netns", "del", ns], f"cannot remove the namespace {ns}")
    try:
        os.unlink(_state_path(set_name))
    except FileNotFoundError:
        pass
    return mine


def leftovers() -> dict[str, list[str]]:
    """Sets no living process owns (`spl hosts up`'s excepted), and namespaces named like a set's
    that no state file claims: set name -> its namespaces."""
    states = _set_names()
    out: dict[str, list[str]] = {}
    claimed = set()
    for name, st in states.items():
        claimed.update(st.get("namespaces", []))
        if name != UP_SET and not _pid_alive(int(st.get("owner", 0))):
            out[name] = list(st.get("namespaces", []))
    for ns in namespaces():
        if ns.startswith(NAMESPACE_PREFIX) and ns not in claimed:
            out.setdefault(ns.rsplit("-", 1)[0], []).append(ns)
    return out


def status() -> list[dict]:
    """Every set: owner, whether it lives, its hosts with address, processes and nftables tables."""
    out = []
    present = set(namespaces())
    for name, st in _set_names().items():
        owner = int(st.get("owner", 0))
        hosts = []
        for host, info in (st.get("plan") or {}).get("hosts", {}).items():
            ns = namespace(name, host)
            tables = []
            if ns in present and shutil.which("nft"):
                try:
                    tables = [ln.split()[-1] for ln in _run(["ip", "netns", "exec", ns, "nft", "list", "tables"], "nft").splitlines() if ln.strip()]
                except HostsError:
                    tables = []
            hosts.append({"host": host, "namespace": ns, "present": ns in present, "address": info.get("address"),
                          "planned": info.get("processes", []), "pids": namespace_pids(ns) if ns in present else [], "nft_tables": tables})
        out.append({"set": name, "owner": owner, "owner_alive": owner == 0 or _pid_alive(owner), "hosts": hosts,
                    "lan_present": namespace(name, "lan") in present})
    for name, nss in leftovers().items():
        if name not in {s["set"] for s in out}:
            out.append({"set": name, "owner": 0, "owner_alive": False, "hosts": [{"namespace": n, "present": True} for n in nss],
                        "lan_present": namespace(name, "lan") in nss})
    return out


class NetnsEntry:
    """Moves this process's network namespace (`setns`) into a host's and back; Zenoh sessions opened
    in between live in the host's network."""

    def __init__(self) -> None:
        self._home: int | None = None

    def enter(self, ns: str) -> None:
        libc = ctypes.CDLL(None, use_errno=True)
        self._home = os.open("/proc/self/ns/net", os.O_RDONLY)
        fd = os.open(f"/run/netns/{ns}", os.O_RDONLY)
        try:
            if libc.setns(fd, CLONE_NEWNET) != 0:
                raise HostsError(f"cannot enter the namespace {ns}: {os.strerror(ctypes.get_errno())}")
        finally:
            os.close(fd)

    def leave(self) -> None:
        if self._home is None:
            return
        libc = ctypes.CDLL(None, use_errno=True)
        libc.setns(self._home, CLONE_NEWNET)
        os.close(self._home)
        self._home = None


# ---- team-link faults ------------------------------------------------------------------------------------

def nft_ruleset(loss: float, ports: list[int]) -> str:
    """The `inet spl_team` table: team-link packets leave in the token bucket's traffic class
    (`meta priority`), and a fraction `loss` of them is dropped on arrival. (A packet dropped in
    the output hook would fail its sender's `sendto` with EPERM, and Zenoh closes a link on that:
    the drop is the receiver's, as a radio's loss is.)"""
    elements = ", ".join(str(p) for p in sorted(ports))
    threshold = round(loss * 1_000_000)
    drop = f"        meta mark {TEAM_MARK:#x} numgen random mod 1000000 < {threshold} counter drop\n" if threshold > 0 else ""
    return (f"table inet {NFT_TABLE} {{\n"
            f"    set team_ports {{\n        type inet_service\n        elements = {{ {elements} }}\n    }}\n"
            f"    chain out {{\n"
            f"        type filter hook output priority 0; policy accept;\n"
            f"        udp sport @team_ports meta priority set {TEAM_CLASS}\n"
            f"        udp dport @team_ports meta priority set {TEAM_CLASS}\n"
            f"    }}\n"
            f"    chain in {{\n"
            f"        type filter hook input priority 0; policy accept;\n"
            f"        udp sport @team_ports meta mark set {TEAM_MARK:#x}\n"
            f"        udp dport @team_ports meta mark set {TEAM_MARK:#x}\n"
            f"{drop}"
            f"        meta mark {TEAM_MARK:#x} counter accept\n"
            f"    }}\n"
            f"}}\n")


def apply_team_faults(plan: HostsPlan, set_name: str, agents: list[str], loss: float, rate_kbit: float | None) -> list[str]:
    """Install the drop (and the token bucket) in every namespace hosting agents; the namespaces.
    The token bucket: an `htb` root on `lo` and `eth0` whose class 1:1 (the team-link packets,
    by their `meta priority`) holds a `tbf` of `rate_kbit`; everything else passes class 1:2
    unlimited."""
    ports = [team_port(a) for a in agents]
    done = []
    for h in plan.hosts:
        if not any(p in agents for p in h.processes):
            continue
        ns = namespace(set_name, h.name)
        _run(["ip", "netns", "exec", ns, "nft", "-f", "-"], f"cannot install the nftables table in {ns}", stdin=nft_ruleset(loss, ports))
        if rate_kbit:
            burst = max(1600, int(rate_kbit * 1000 / 8 / 50))  # 20 ms of the rate, at least one full packet
            tc = ["ip", "netns", "exec", ns, "tc"]
            for dev in ("lo", "eth0"):
                _run([*tc, "qdisc", "add", "dev", dev, "root", "handle", "1:", "htb", "default", "2", "r2q", "1000000"],
                     f"cannot add the htb qdisc on {ns}/{dev}")
                for cls in ("1:1", "1:2"):
                    _run([*tc, "class", "add", "dev", dev, "parent", "1:", "classid", cls, "htb", "rate", "10gbit"],
                         f"cannot add the htb class {cls} on {ns}/{dev}")
                _run([*tc, "qdisc", "add", "dev", dev, "parent", TEAM_CLASS, "handle", "10:", "tbf", "rate", f"{rate_kbit:g}kbit",
                      "burst", str(burst), "latency", f"{TBF_LATENCY_MS}ms"], f"cannot add the token bucket on {ns}/{dev}")
        done.append(ns)
    return done


def team_fault_counters(plan: HostsPlan, set_name: str) -> dict[str, dict[str, int]]:
    """Packets the nftables table dropped and passed on arrival, per namespace that has it, and
    those the token buckets sent and dropped (`tbf_lo`, `tbf_eth0`) where there are some."""
    out = {}
    for h in plan.hosts:
        ns = namespace(set_name, h.name)
        try:
            text = _run(["ip", "netns", "exec", ns, "nft", "-j", "list", "table", "inet", NFT_TABLE], "nft")
        except HostsError:
            continue
        dropped = passed = 0
        for item in json.loads(text).get("nftables", []):
            rule = item.get("rule")
            if not rule:
                continue
            counter = next((e["counter"] for e in rule.get("expr", []) if "counter" in e), None)
            if counter is None:
                continue
            if any("drop" in e for e in rule["expr"]):
                dropped += int(counter["packets"])
            elif any("accept" in e for e in rule["expr"]):
                passed += int(counter["packets"])
        out[h.name] = {"dropped": dropped, "passed": passed}
        for dev in ("lo", "eth0"):
            try:
                qdiscs = json.loads(_run(["ip", "netns", "exec", ns, "tc", "-s", "-j", "qdisc", "show", "dev", dev], "tc") or "[]")
            except (HostsError, ValueError):
                continue
            for q in qdiscs:
                if q.get("kind") == "tbf":
                    out[h.name][f"tbf_{dev}"] = {"packets": int(q.get("packets", 0)), "dropped": int(q.get("drops", 0))}
    return out


# ---- a match's hosts ---------------------------------------------------------------------------------

class MatchHosts:
    """The hosts of one `spl match --hosts` run, handed to the launcher: where each process starts
    (`prefix`), the router's endpoint on the field server's host (`tls/ADDRESS:7447`; the
    launcher makes its certificates, `spl.security.prepare_secure_match`), each agent's team link (`agent_argv`, with network faults only), and
    the faults, applied at the first kick-off (`apply_faults`). `create()` makes the set and moves
    this process into the field server's host; `close()` comes back and removes the set."""

    def __init__(self, plan: HostsPlan, agents: list[str], net_loss: float | None = None, net_rate: float | None = None) -> None:
        for a in agents:
            try:
                plan.host_of(a)
            except KeyError:
                raise ValueError(f"the hosts plan ({plan.source}) puts {a} on no host") from None
        self.plan, self.agents = plan, list(agents)
        self.net_loss, self.net_rate = net_loss, net_rate
        self.team_link = net_loss is not None or net_rate is not None
        self.set_name = f"{NAMESPACE_PREFIX}m{os.getpid()}"
        self.home = plan.host_of("field-server")
        self.endpoint = f"tls/{self.home.address}:{ROUTER_PORT}"
        self.faults_applied_at: float | None = None
        self._entry = NetnsEntry()
        self._created = False

    def create(self) -> None:
        up(self.plan, self.set_name, owner=os.getpid())
        self._created = True
        self._entry.enter(namespace(self.set_name, self.home.name))

    def prefix(self, process: str) -> list[str]:
        """The command prefix that starts `process` on its host (none on the launcher's own)."""
        host = self.plan.host_of(process.split("-restart")[0])
        return [] if host == self.home else ["ip", "netns", "exec", namespace(self.set_name, host.name)]

    def agent_argv(self, agent: str) -> list[str]:
        if not self.team_link:
            return []
        team = agent.partition("-")[0]
        out = ["--team-listen", f"udp/{self.plan.host_of(agent).address}:{team_port(agent)}"]
        for mate in self.agents:
            if mate != agent and mate.startswith(team + "-"):
                out += ["--team-connect", f"udp/{self.plan.host_of(mate).address}:{team_port(mate)}"]
        return out

    @property
    def faults_pending(self) -> bool:
        return self.team_link and self.faults_applied_at is None

    def apply_faults(self) -> list[str]:
        """Install the faults; the launcher then sets `faults_applied_at` (simulated time, an upper bound)."""
        self.faults_applied_at = -1.0
        return apply_team_faults(self.plan, self.set_name, self.agents, self.net_loss or 0.0, self.net_rate)

    def summary(self) -> dict:
        out = {"plan": self.plan.as_dict(), "set": self.set_name, "router": self.endpoint, "team_link": "udp" if self.team_link else "router",
               "net_loss": self.net_loss, "net_rate_kbit": self.net_rate, "faults_from_sim_time": self.faults_applied_at}
        if self.faults_applied_at is not None:
            try:  # every team-link packet that reached a host: keep-alives and declarations too
                out["nft"] = team_fault_counters(self.plan, self.set_name)
            except HostsError:
                out["nft"] = {}
        return out

    def close(self) -> None:
        self._entry.leave()
        if self._created:
            down(self.set_name)
            self._created = False


# ---- the command ---------------------------------------------------------------------------------------

def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl hosts", description="Network hosts (namespaces on a private bridge) for a match across hosts. Root only.")
    p.add_argument("action", choices=("up", "down", "status"))
    p.add_argument("--hosts", default="default", metavar="PLAN", help="up: 'default' (field, blue, red) or a plan file (TOML)")
    p.add_argument("--json", action="store_true", help="status: as JSON")
    return p


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    why = missing_requirement()
    if why:
        return fail("spl hosts", why)
    try:
        if args.action == "up":
            plan = load_plan(args.hosts)
            up(plan, UP_SET, owner=0)
            print(f"spl hosts: up ({plan.source}); run a process on a host with ip netns exec {UP_SET}-HOST ...")
            for h in plan.hosts:
                print(f"  {namespace(UP_SET, h.name):14s} {h.address:15s} {', '.join(h.processes) or '-'}")
            return 0
        if args.action == "down":
            removed = []
            for name in sorted({UP_SET, *leftovers()}):
                removed += down(name)
            print(f"spl hosts: removed {', '.join(removed)}" if removed else "spl hosts: nothing to remove")
            alive = [s["set"] for s in status() if s["owner_alive"] and s["set"] != UP_SET]
            if alive:
                print(f"spl hosts: left alone (their launcher runs): {', '.join(alive)}")
            return 0
        sets = status()
        if args.json:
            print(json.dumps(sets, indent=1))
            return 0
        if not sets:
            print("spl hosts: no hosts")
        for s in sets:
            owner = "spl hosts up" if s["owner"] == 0 and s["set"] == UP_SET else (
                f"launcher pid {s['owner']}" + ("" if s["owner_alive"] else " (gone: spl hosts down removes it)"))
            print(f"{s['set']}: {owner}")
            for h in s["hosts"]:
                extra = f"  processes {len(h.get('pids', []))}" + (f"  nft {','.join(h['nft_tables'])}" if h.get("nft_tables") else "")
                print(f"  {h['namespace']:18s} {h.get('address') or '':15s} {'up' if h['present'] else 'missing'}{extra}")
        return 0
    except (ValueError, HostsError) as exc:
        return fail("spl hosts", str(exc), code=1)


__all__ = ["MatchHosts", "HostsPlan", "Host", "load_plan", "default_plan", "up", "down", "status", "leftovers", "apply_team_faults",
           "team_fault_counters", "missing_requirement", "NetnsEntry", "team_port", "HostsError", "command"]
