"""`spl match`: launch a whole match as separate processes and summarize it.

Processes: the field server (listens on a loopback port), the game controller and eight agents
(connect to it); in secure mode the launcher's own session is the match's router (mutual TLS
on `tls/127.0.0.1:PORT`) and all ten connect to it. The launcher waits for every process's liveliness token before kick-off and
names any that never comes, shows a progress line while the match runs, carries on without an
agent that dies during the match, and prints a summary at the end (one JSON object on stdout
with `--json`). Ctrl-C or SIGTERM stops every process so that each finishes its log.

The run folder is locked by its launcher (a second launch with the same `--match-id` is
refused) and must not hold another match's logs. Every process it starts gets SIGTERM when the
launcher goes away (Linux parent-death signal). Exit codes: 0 the match was played to its end and
every process ended normally; 1 the match did not reach its end (`game_over: false`, `reason`
says why: a process that crashed or left, a team that lost every robot, a stop request); 3 the
match reached its end but a process failed (an agent that died of an exception); 2 bad options;
130 interrupted. Failures are listed in the summary (`failures`) and named on stderr.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

from agent.config import HEADLESS_ONLY
from agent.parameters import ParameterError, provider_groups
from agent.process import add_log_arguments, log_policy_argv, log_policy_from_args
from spl import gc_packet
from spl.messages import GameState
from spl.penalties import DEFAULT_REFEREE_CONFIG, load_referee_config
from field_server.body_model import count_fall_causes
from field_server.referee import RefereeParams
from spl.udp import DEFAULT_BROADCAST, check_port, check_udp_address
from logs.recorder import Shutdown, finishing, install_shutdown
from spl.bus import (FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, BusError, Endpoints, Keys, agent_role, check_match_id, free_port,
                     open_session, port_in_use)
from spl.cliutil import (ArgumentParser, check_writable_dir, fail, non_negative_float, non_negative_int, positive_float, run_folder,
                         write_json_atomic)
from spl.intake import Rejections
from spl.security import CertificateError, open_match_router, write_team_link_credentials
from spl.plausibility import check_frame_time, check_game_state
from spl.protocol import MatchStatus
from spl.records import RecordError, unpack
from teamcomm.netem import add_radio_arguments, radio_config_from_args


def radio_argv(args: argparse.Namespace) -> list[str]:
    """The radio options to hand on to each agent."""
    out = []
    if args.loss is not None:
        out += ["--loss", str(args.loss)]
    if args.burst is not None:
        out += ["--burst", args.burst]
    if args.delay_ms is not None:
        out += ["--delay-ms", str(args.delay_ms)]
    if args.jitter_ms is not None:
        out += ["--jitter-ms", str(args.jitter_ms)]
    if args.netem is not None:
        out += ["--netem", os.path.abspath(args.netem)]
    return out

ALL_AGENTS = [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)]
DEFAULT_LIVE_PORT = 8765
AGENT_NICENESS = 15
"""Agents run at a lower CPU priority than the field server and game controller (see ARCHITECTURE.md)."""
INJECTED_CRASH_CODE = 3
"""Exit code of an agent that ends by `--crash-at-tick` (fault injection: expected, not a failure)."""
LOCK_NAME = ".launcher.lock"


class _Discard:
    """A text stream that drops what is written (the launcher's terminal is the user's)."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


class RunFolderBusy(RuntimeError):
    """The run folder belongs to another launcher, or holds another match's logs."""


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl match", description="Run a full match: field server, game controller and eight agents, over Zenoh.")
    p.add_argument("--seed", type=non_negative_int, default=1, help="match seed (same seed, same lockstep match)")
    p.add_argument("--half-seconds", type=positive_float, default=120.0, help="playing time per half in s (SPL: 600)")
    p.add_argument("--halves", type=int, choices=(1, 2), default=2)
    p.add_argument("--ready-seconds", type=non_negative_float, default=15.0, help="time to walk to kick-off positions (s)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    groups = provider_groups()
    p.add_argument("--perception", choices=sorted(groups["perception"].sets), default=groups["perception"].default,
                   help="percept provider set (config/providers.toml): rendered camera images + vision, or the oracle (fast games)")
    p.add_argument("--world-model", choices=sorted(groups["world_model"].sets), default=groups["world_model"].default,
                   help="pose/ball/opponent provider set: multi-model UKF, simple filter, or the truth")
    p.add_argument("--motion", choices=sorted(set(groups["motion"].sets) - HEADLESS_ONLY["motion"]), default=groups["motion"].default,
                   help="motion provider set: walk + the report's kick engine, or the basic scripted kick")
    p.add_argument("--behaviour", choices=sorted(groups["behaviour"].sets), default=groups["behaviour"].default,
                   help="behaviour provider set of both teams: the report's soccer (roles, kick region) or the basic baseline")
    p.add_argument("--blue-behaviour", choices=sorted(groups["behaviour"].sets), default=None, help="blue's behaviour (default --behaviour)")
    p.add_argument("--red-behaviour", choices=sorted(groups["behaviour"].sets), default=None, help="red's behaviour (default --behaviour)")
    p.add_argument("--blue-config", default=None, metavar="DIR",
                   help="blue's config folder: <Module>.toml files with the keys they change, robots/<player>/<Module>.toml")
    p.add_argument("--red-config", default=None, metavar="DIR", help="red's config folder (as --blue-config)")
    p.add_argument("--param", action="append", default=[], metavar="MODULE.NAME=VALUE",
                   help="override a module parameter of every robot, after the config files (repeatable)")
    p.add_argument("--team-policy", choices=("rate", "budget", "off"), default="rate",
                   help="team messages at 5 Hz, under the SPL message budget, or none")
    add_log_arguments(p)
    p.add_argument("--agent-param", action="append", default=[], metavar="ROBOT:MODULE.NAME=VALUE",
                   help="override a module parameter of one robot, e.g. blue-4:OraclePerception.robot_rate=0 (repeatable)")
    add_radio_arguments(p)
    p.add_argument("--agents", default=",".join(ALL_AGENTS), help="robots taking part (default all eight)")
    p.add_argument("--out", default="runs", help="folder for recordings (default runs/)")
    p.add_argument("--match-id", default=None, help="default: derived from the seed and the time")
    p.add_argument("--port", type=int, default=0, help="loopback port of the field server (default: a free one)")
    p.add_argument("--start-timeout", type=positive_float, default=90.0, help="s to wait for every process before kick-off")
    p.add_argument("--resend-seconds", type=positive_float, default=2.0,
                   help="lockstep: s (wall clock) without an agent's answer before the field server sends its tick again")
    p.add_argument("--json", action="store_true", help="print only one JSON summary object on stdout")
    p.add_argument("--live", nargs="?", type=int, const=DEFAULT_LIVE_PORT, default=None, metavar="PORT",
                   help=f"serve the match live over the Foxglove WebSocket protocol on 127.0.0.1:PORT (default {DEFAULT_LIVE_PORT})")
    p.add_argument("--live-camera", default=None, metavar="ROBOT", help="with --live: the robot whose camera is shown (default: the first robot)")
    p.add_argument("--secure", action="store_true",
                   help="secure mode: the launcher runs the match's router on tls/127.0.0.1 (mutual TLS); every process joins with "
                        "its own certificate and password, made for the match, and may only use its own keys (access control, "
                        "deny by default). On by itself with --hosts (listening beyond loopback)")
    p.add_argument("--hosts", default=None, metavar="default|PLAN.toml",
                   help="play across network hosts of this machine (namespaces, root only; tools/hosts.py): 'default' puts the field "
                        "server and game controller on host field, each team on its own host; turns --secure on (it listens beyond loopback)")
    p.add_argument("--net-loss", type=non_negative_float, default=None, metavar="P",
                   help="with --hosts and --mode realtime: team messages over UDP, nftables drops a fraction P of them from the kick-off")
    p.add_argument("--net-rate", type=positive_float, default=None, metavar="KBIT",
                   help="with --hosts and --mode realtime: team messages over UDP through a token bucket (tbf) of KBIT kbit/s per team host")
    p.add_argument("--restart-crashed", action="store_true",
                   help="restart an agent whose process dies during the match; it re-enters from the sideline")
    p.add_argument("--referee-config", default=DEFAULT_REFEREE_CONFIG, help="the automatic referee's rules (default config/referee.toml)")
    p.add_argument("--udp", action="store_true",
                   help="the game controller also broadcasts its packets on UDP and the robots answer with status packets there")
    p.add_argument("--udp-address", default=DEFAULT_BROADCAST, help="where the game controller's UDP packets go (default the loopback broadcast)")
    p.add_argument("--udp-port", type=int, default=gc_packet.GAMECONTROLLER_DATA_PORT, help="GameController data port (3838)")
    p.add_argument("--udp-return-port", type=int, default=gc_packet.GAMECONTROLLER_RETURN_PORT, help="GameController return port (3939)")
    p.add_argument("--gc-version", type=int, choices=(gc_packet.VERSION, gc_packet.VERSION_2011), default=gc_packet.VERSION,
                   help="layout of the UDP packets: 18 (current) or 7 (2011)")
    p.add_argument("--external-gc", action="store_true",
                   help="follow a GameController broadcasting on the UDP port instead of starting ours")
    p.add_argument("--team-numbers", default="1,2", help="GameController team numbers of blue and red")
    p.add_argument("--crash-agent", action="append", default=[], metavar="NAME@TICK",
                   help="fault injection: make an agent exit abruptly at a tick, e.g. red-3@1500 (or @start: before joining)")
    p.add_argument("--raise-in", action="append", default=[], metavar="PROCESS@TICK",
                   help="fault injection: make a process die of an exception at a tick (field-server, gamecontroller or an agent)")
    return p


class Launcher:
    def __init__(self, args: argparse.Namespace, hosts=None) -> None:
        self.args = args
        self.hosts = hosts
        """A `tools.hosts.MatchHosts` (`--hosts`): where each process runs and the router's endpoint; None on loopback."""
        self.match_id = args.match_id or f"m{args.seed}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid() % 10000}"
        self.run_dir = run_folder(args.out, self.match_id)
        self._lock_fd: int | None = None
        self.session = None
        """The launcher's Zenoh session (in secure mode: the match's router)."""
        self.procs: dict[str, subprocess.Popen] = {}
        self.exit_reported: set[str] = set()
        self.alive: set[str] = set()
        self.status: MatchStatus | None = None
        self.status_wall = 0.0
        """When (monotonic) the last status arrived."""
        self.game_state: GameState | None = None
        self.lock = threading.Lock()
        self.messages: list[str] = []
        self.agents = [a.strip() for a in args.agents.split(",") if a.strip()]
        self.agent_argv: dict[str, list[str]] = {}
        self.restarts: dict[str, int] = {a: 0 for a in self.agents}
        self.restart_logs: dict[str, list[str]] = {a: [] for a in self.agents}
        self.live = None
        self.certificate_seconds: float | None = None
        """Secure mode: how long making the match's certificates and credentials took (s)."""
        self.rejections = Rejections("spl match", stream=_Discard())
        """Refusals of the launcher's own subscriptions (progress display only): counted, not printed."""

    def behaviour(self, team: str) -> str:
        """The behaviour provider set a team plays with."""
        own = self.args.blue_behaviour if team == "blue" else self.args.red_behaviour
        return own or self.args.behaviour

    def say(self, text: str) -> None:
        self.messages.append(text)
        print(text, file=sys.stderr, flush=True)

    def lock_run_folder(self) -> None:
        """Create the run folder and hold its lock for the launcher's lifetime (RunFolderBusy if
        another launcher holds it or it holds another match's logs)."""
        try:
            check_writable_dir(self.run_dir)
        except ValueError as exc:
            raise RunFolderBusy(str(exc)) from None
        path = os.path.join(self.run_dir, LOCK_NAME)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                owner = os.read(fd, 32).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise RunFolderBusy(f"the run folder {self.run_dir} is in use by another launcher (pid {owner}); choose another --match-id") from None
        if any(n.endswith(".mcap") or n.endswith(".summary.json") for n in os.listdir(self.run_dir)):
            os.close(fd)
            raise RunFolderBusy(f"the run folder {self.run_dir} already holds a match's logs; choose another --match-id")
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._lock_fd = fd

    def release(self) -> None:
        if self.session is not None:
            try:
                self.session.close()
            except Exception:  # noqa: BLE001 - closing at exit
                pass
            self.session = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def _spawn(self, name: str, argv: list[str], nice: int = 0) -> None:
        log = open(os.path.join(self.run_dir, f"{name}.log"), "w")
        # the child asks for SIGTERM when this launcher goes away (`spl.cliutil.die_with_parent`)
        env = dict(os.environ, PYTHONUNBUFFERED="1", SPL_LAUNCHER_PID=str(os.getpid()))
        where = self.hosts.prefix(name) if self.hosts is not None else []
        self.procs[name] = subprocess.Popen([*where, sys.executable, "-m", "tools.cli", *argv], stdout=log, stderr=subprocess.STDOUT, env=env,
                                            start_new_session=True, preexec_fn=(lambda: os.nice(nice)) if nice else None)
        log.close()

    def _on_alive(self, sample) -> None:
        role = str(sample.key_expr).split("/alive/", 1)[1]
        with self.lock:
            if str(sample.kind) .endswith("PUT"):
                self.alive.add(role)
            else:
                self.alive.discard(role)

    def _on_status(self, sample) -> None:
        data = sample.payload.to_bytes()
        try:
            st = unpack(MatchStatus, data)
            check_frame_time(st.tick, st.sim_time)
        except RecordError as exc:
            self.rejections.refuse(str(sample.key_expr), exc, data)
            return
        with self.lock:
            self.status = st
            self.status_wall = time.monotonic()

    def _tail(self, name: str) -> str:
        try:
            with open(os.path.join(self.run_dir, f"{name}.log")) as fh:
                lines = [ln.strip() for ln in fh.read().splitlines() if ln.strip()]
            errs = [ln for ln in lines if "error" in ln.lower()]
            return (errs or lines or [""])[-1]
        except OSError:
            return ""

    def _check_exits(self, started: bool) -> None:
        for name, p in list(self.procs.items()):
            code = p.poll()
            if code is None or name in self.exit_reported:
                continue
            if name == "field-server":
                continue
            self.exit_reported.add(name)
            if code != 0 or (started and name in (self.status.lost_agents if self.status else [])):
                why = self._tail(name)
                if not started:
                    raise RuntimeError(f"{name} exited before kick-off (code {code}){': ' + why if why else ''}")
                if name in self.agents:
                    t = self.status.sim_time if self.status else 0.0
                    if self.args.restart_crashed and code != 0:
                        self.restart(name, t, code)
                    else:
                        self.say(f"spl match: agent {name} stopped (code {code}) at t={t:.1f}s; the match goes on without it")

    def restart(self, name: str, t: float, code: int) -> None:
        """Start a crashed agent again (without its fault injection), with a log of its own."""
        self.restarts[name] += 1
        log_name = f"{name}-restart{self.restarts[name]}"
        argv = list(self.agent_argv[name])
        for flag in ("--crash-at-tick", "--raise-at-tick"):
            if flag in argv:
                i = argv.index(flag)
                del argv[i:i + 2]
        self._spawn(log_name, argv + ["--log-name", log_name], nice=AGENT_NICENESS)
        self.restart_logs[name].append(os.path.join(self.run_dir, f"{log_name}.mcap"))
        self.exit_reported.discard(log_name)
        self.say(f"spl match: agent {name} stopped (code {code}) at t={t:.1f}s; restarted ({log_name})")

    def run(self) -> dict:
        a = self.args
        hosts = self.hosts
        if hosts is not None:
            endpoint = hosts.endpoint  # the router on the field server's host (TLS)
        else:
            port = a.port or free_port()
            if a.port and port_in_use("127.0.0.1", port):
                raise BusError(f"port {port} is in use")
            # secure mode: the router on loopback, mutual TLS as across machines
            endpoint = f"{'tls' if a.secure else 'tcp'}/127.0.0.1:{port}"
        common = ["--match-id", self.match_id, "--out", self.run_dir]
        write_json_atomic(os.path.join(self.run_dir, "bus.json"), {"endpoint": endpoint, "match_id": self.match_id})
        raises = {spec.partition("@")[0]: spec.partition("@")[2] for spec in a.raise_in}
        fault = lambda name: ["--raise-at-tick", raises[name]] if name in raises else []  # noqa: E731
        # without restarts a team that lost every robot has lost them for good
        team_lost = "10" if a.restart_crashed else "0"
        keys = Keys(self.match_id)
        creds: dict[str, list[str]] = {}
        if a.secure:
            # the launcher's session is the match's router: every process is its client, with its own
            # certificate (mutual TLS) and password, both signed/generated for this match
            try:
                session, sm = open_match_router(self.run_dir, keys, self.agents, [endpoint], external_gc=a.external_gc,
                                                addresses=[hosts.home.address] if hosts is not None else None)
            except CertificateError as exc:
                raise RuntimeError(f"secure mode: {exc}") from None
            self.certificate_seconds = sm.seconds
            creds = {name: ["--credentials", path] for name, path in sm.credentials.items()}
            self.session = session
            where = ["--connect", endpoint]
        else:
            where = ["--listen", endpoint]
        fs_argv = ["field-server", *common, "--seed", str(a.seed), "--mode", a.mode, *where,
                   "--agents", ",".join(self.agents), "--start-timeout", str(a.start_timeout), "--resend-seconds", str(a.resend_seconds), "--referee-config", a.referee_config,
                   "--team-numbers", a.team_numbers, "--team-lost-timeout", team_lost, *fault("field-server"), *creds.get("field-server", [])]
        if a.live is not None:
            fs_argv += ["--live"]
        if a.external_gc:
            fs_argv += ["--external-gc", "--udp-port", str(a.udp_port), "--halves", str(a.halves)]
        self._spawn("field-server", fs_argv)
        if not a.secure:
            deadline = time.monotonic() + 30.0
            while True:
                code = self.procs["field-server"].poll()
                if code is not None:
                    raise RuntimeError(f"field-server exited before kick-off (code {code}): {self._tail('field-server')}")
                try:
                    with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                        break
                except OSError:
                    if time.monotonic() > deadline:
                        raise RuntimeError("field-server did not start listening within 30 s") from None
                    time.sleep(0.1)
            session = open_session(Endpoints(connect=[endpoint]))
            self.session = session
        if a.live is not None:
            from tools.live import LiveServer

            self.live = LiveServer(session, self.match_id, a.live)
            self.say(f"spl match {self.match_id}: live view on ws://127.0.0.1:{self.live.port} "
                     "(Foxglove: Open connection, Foxglove WebSocket; layout foxglove/match-layout.json)")
        subs = [session.liveliness().declare_subscriber(keys.alive_all, self._on_alive, history=True),
                session.declare_subscriber(keys.status, self._on_status),
                session.declare_subscriber(keys.game_state, self._on_game_state)]
        if not a.external_gc:
            gc_argv = ["gamecontroller", *common, "--connect", endpoint, "--half-seconds", str(a.half_seconds),
                       "--halves", str(a.halves), "--ready-seconds", str(a.ready_seconds), "--referee-config", a.referee_config,
                       "--team-numbers", a.team_numbers, *fault("gamecontroller"), *creds.get("gamecontroller", [])]
            if a.udp:
                gc_argv += ["--udp", "--udp-address", a.udp_address, "--udp-port", str(a.udp_port), "--udp-return-port", str(a.udp_return_port),
                            "--gc-version", str(a.gc_version)]
            self._spawn("gamecontroller", gc_argv)
        numbers = dict(zip(("blue", "red"), a.team_numbers.split(",")))
        crash = {}
        for spec in a.crash_agent:
            name, _, tick = spec.partition("@")
            crash[name] = tick
        radio = radio_argv(a)
        team_link = write_team_link_credentials(self.run_dir, self.agents) if hosts is not None and hosts.team_link else {}
        for name in self.agents:
            team, player = name.split("-")
            mates = ",".join(n.split("-")[1] for n in self.agents if n.startswith(team + "-"))
            argv = ["agent", *common, "--team", team, "--player", player, "--seed", str(a.seed), "--mode", a.mode,
                    "--perception", a.perception, "--world-model", a.world_model, "--motion", a.motion,
                    "--behaviour", self.behaviour(team), "--connect", endpoint,
                    "--teammates", mates, "--team-policy", a.team_policy, *log_policy_argv(a), *radio,
                    "--team-number", numbers[team]]
            if a.udp or a.external_gc:
                argv += ["--udp", "--udp-port", str(a.udp_port), "--udp-return-port", str(a.udp_return_port)]
            if name in crash:
                argv += ["--crash-at-tick", crash[name]]
            if a.live is not None:
                argv += ["--live"] + (["--live-camera"] if name == (a.live_camera or self.agents[0]) else [])
            team_config = a.blue_config if team == "blue" else a.red_config
            if team_config:
                argv += ["--team-config", os.path.abspath(team_config)]
            for spec in a.param:
                argv += ["--param", spec]
            argv += fault(name) + creds.get(name, []) + (hosts.agent_argv(name) if hosts is not None else [])
            if name in team_link:
                argv += ["--team-credentials", team_link[name]]
            for spec in a.agent_param:
                robot, _, item = spec.partition(":")
                if robot == name:
                    argv += ["--param", item]
            # the field server is the critical path of every tick: agents yield the CPU to it
            self.agent_argv[name] = argv
            self._spawn(name, argv, nice=AGENT_NICENESS)
        roles = {FIELD_SERVER_ROLE: "field-server"} if a.external_gc else {FIELD_SERVER_ROLE: "field-server", GAMECONTROLLER_ROLE: "gamecontroller"}
        for name in self.agents:
            team, player = name.split("-")
            roles[agent_role(team, int(player))] = name
        t0 = time.monotonic()
        while True:
            self._check_exits(started=False)
            with self.lock:
                missing = [n for r, n in roles.items() if r not in self.alive]
            if not missing:
                break
            if time.monotonic() - t0 > a.start_timeout:
                raise RuntimeError("never joined: " + ", ".join(missing))
            time.sleep(0.05)
        if not a.json:
            self.say(f"spl match {self.match_id}: all {len(roles)} processes joined in {time.monotonic() - t0:.1f}s; kick-off")
        wall0 = time.monotonic()
        last_line = 0.0
        fs = self.procs["field-server"]
        while fs.poll() is None:
            self._check_exits(started=True)
            if hosts is not None and hosts.faults_pending and self.game_state is not None and str(getattr(self.game_state.state, "value", self.game_state.state)) == "playing":
                where = hosts.apply_faults()
                # realtime: simulated time runs with the wall clock since the last status (once per simulated second)
                t = (self.status.sim_time + time.monotonic() - self.status_wall) if self.status else 0.0
                hosts.faults_applied_at = round(t, 3)
                self.say(f"spl match {self.match_id}: team-link faults on from the kick-off (t={t:.1f}s) in {', '.join(where)}: "
                         f"loss {a.net_loss or 0:g}" + (f", rate {a.net_rate:g} kbit/s" if a.net_rate else ""))
            now = time.monotonic()
            if now - last_line > 2.0 and self.status is not None:
                last_line = now
                self._progress()
            time.sleep(0.05)
        wall = time.monotonic() - wall0
        self._finish_children()  # (in secure mode the router must outlive them)
        for s in subs:
            s.undeclare()
        if self.live is not None:
            self.live.close()
            self.live = None
        return self._summary(wall)

    def _progress(self) -> None:
        st = self.status
        score = self._live_score()
        rtf = st.sim_time / st.wall_time if st.wall_time > 0 else 0.0
        state = self.game_state.state if self.game_state else "?"
        print(f"  t={st.sim_time:7.1f}s  {state:8s}  blue {score[0]} : {score[1]} red  {rtf:4.1f}x real time  agents {len(st.active_agents)}/{len(self.agents)}",
              file=sys.stderr, flush=True)

    def _live_score(self) -> tuple[int, int]:
        gs = self.game_state
        if gs is None:
            return (0, 0)
        return (gs.team_info("blue").score, gs.team_info("red").score)

    def _on_game_state(self, sample) -> None:
        data = sample.payload.to_bytes()
        try:
            gs = gc_packet.decode_game_state(data)
            check_game_state(gs)
        except (gc_packet.PacketError, RecordError) as exc:
            self.rejections.refuse(str(sample.key_expr), exc if isinstance(exc, RecordError) else "malformed", data, str(exc))
            return
        with self.lock:
            self.game_state = gs

    def _finish_children(self) -> None:
        deadline = time.monotonic() + 20.0
        for name, p in self.procs.items():
            left = max(0.1, deadline - time.monotonic())
            try:
                p.wait(timeout=left)
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGTERM)
        for name, p in self.procs.items():
            try:
                p.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def terminate(self) -> None:
        if self.live is not None:
            self.live.close()
            self.live = None
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGTERM)
                except ProcessLookupError:
                    pass
        # one deadline for all of them (not 15 s each: ten stuck processes would hold Ctrl-C for minutes)
        deadline = time.monotonic() + 15.0
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def _read(self, name: str) -> dict:
        try:
            with open(os.path.join(self.run_dir, name)) as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return {}

    def _why(self, name: str, code: int | None, summary: dict) -> str:
        if code is not None and code < 0:
            try:
                sig = signal.Signals(-code).name
            except ValueError:
                sig = f"signal {-code}"
            return f"killed by {sig}"
        status = summary.get("status", "")
        error = summary.get("error", "")
        if status and status != "finished":
            return f"{status}: {error}" if error else status
        tail = self._tail(name)
        return f"exit code {code}: {tail}" if tail else f"exit code {code}"

    def failures(self, field: dict, gc: dict) -> list[dict]:
        """Every process that did not end normally, the one that ended the match first."""
        out = []
        crash = {spec.partition("@")[0] for spec in self.args.crash_agent}
        fs_code = self.procs["field-server"].returncode if "field-server" in self.procs else None
        gc_code = self.procs["gamecontroller"].returncode if "gamecontroller" in self.procs else None
        if gc_code not in (0, None) or gc.get("status") in ("crashed", "error", "timeout"):
            out.append({"process": "gamecontroller", "exit_code": gc_code, "why": self._why("gamecontroller", gc_code, gc)})
        if fs_code not in (0, None) or field.get("status") != "finished":
            why = self._why("field-server", fs_code, field) if field else f"ended without a summary ({self._why('field-server', fs_code, {})})"
            out.append({"process": "field-server", "exit_code": fs_code, "why": why})
        for name, p in self.procs.items():
            if name in ("field-server", "gamecontroller"):
                continue
            code = p.returncode
            base = name.split("-restart")[0]
            if code in (0, None) or (code == INJECTED_CRASH_CODE and base in crash and name == base):
                continue
            out.append({"process": name, "exit_code": code, "why": self._why(name, code, self._read(f"{name}.summary.json"))})
        return out

    def _summary(self, wall: float) -> dict:
        field = self._read("field.summary.json")
        gc = self._read("gamecontroller.summary.json")
        agents = {}
        for name in self.agents:
            s = self._read(f"{name}.summary.json")
            code = self.procs[name].returncode
            frames = int(field.get("frames_answered", {}).get(name, s.get("frames", 0)))
            tc = s.get("teamcomm") or {}
            agents[name] = {"frames": frames, "restarts": self.restarts[name], "exit_code": code, "falls": int(field.get("falls", {}).get(name, 0)),
                            "penalties": {k: int(v) for k, v in field.get("penalties", {}).get(name, {}).items()},
                            "crashed": name in field.get("lost_agents", []) or code not in (0, None),
                            "teamcomm": {k: int(tc.get(k, 0)) for k in ("sent", "delivered", "dropped", "rejected")},
                            "rejected": int((s.get("rejected") or {}).get("total", 0))}
        logs = {name: os.path.join(self.run_dir, f"{name}.mcap") for name in self.agents}
        for name, extra in self.restart_logs.items():
            for i, path in enumerate(extra, start=1):
                logs[f"{name}-restart{i}"] = path
        logs["field"] = os.path.join(self.run_dir, "field.mcap")
        if not self.args.external_gc:
            logs["gamecontroller"] = os.path.join(self.run_dir, "gamecontroller.mcap")
        sim = float(field.get("sim_seconds", 0.0))
        score = gc.get("score") or field.get("score") or {"blue": 0, "red": 0}
        failures = self.failures(field, gc)
        game_over = bool(gc.get("game_over", field.get("game_over", False))) and field.get("status") == "finished"
        reason = ""
        if not game_over:
            first = next((f for f in failures if f["process"] in ("gamecontroller", "field-server")), failures[0] if failures else None)
            reason = f"{first['process']}: {first['why']}" if first else "the game did not reach its end"
        return {
            "match_id": self.match_id, "seed": self.args.seed, "mode": self.args.mode, "perception": self.args.perception,
            "world_model": self.args.world_model, "motion": self.args.motion, "team_policy": self.args.team_policy,
            "behaviour": {"blue": self.behaviour("blue"), "red": self.behaviour("red")},
            "team_configs": {"blue": os.path.abspath(self.args.blue_config) if self.args.blue_config else None,
                             "red": os.path.abspath(self.args.red_config) if self.args.red_config else None},
            "score": {"blue": int(score.get("blue", 0)), "red": int(score.get("red", 0))},
            "goals": field.get("goals", []), "sim_seconds": sim, "wall_seconds": round(wall, 3),
            "real_time_factor": round(sim / wall, 3) if wall > 0 else 0.0, "logs": logs,
            "ball_trajectory_sha256": field.get("ball_trajectory_sha256", ""), "agents": agents,
            "game_over": game_over, "reason": reason, "failures": failures, "secure": bool(self.args.secure),
            "certificate_seconds": round(self.certificate_seconds, 3) if self.certificate_seconds is not None else None,
            "rejected": {"field-server": int((field.get("rejected") or {}).get("total", 0)),
                         "gamecontroller": int((gc.get("rejected") or {}).get("total", 0)),
                         "agents": sum(a["rejected"] for a in agents.values()),
                         "launcher": self.rejections.count()},
            "penalty_calls": field.get("penalty_calls", []),
            "fall_events": field.get("fall_events", []), "falls_by_cause": count_fall_causes(field.get("fall_events", [])),
            "external_gc": bool(self.args.external_gc),
            "external_gc_packets": field.get("external_gc_packets"),
            "udp_packets_sent": int(gc.get("udp_packets_sent", 0)),
            "hosts": self.hosts.summary() if self.hosts is not None else None,
            "cpu": cpu_summary(field, gc, {name: self._read(f"{name}.summary.json") for name in self.agents}, wall),
        }


def cpu_summary(field: dict, gc: dict, agents: dict[str, dict], wall: float) -> dict:
    """CPU seconds per process kind (each process's own count, all its threads: the field server and
    the agents from their first tick, the game controller from its start), the cores they used
    together and each kind's share, the field server's serial work per tick and the agents' CPU
    per motion tick."""
    kinds = {"field-server": float(field.get("cpu_seconds", 0.0)), "gamecontroller": float(gc.get("cpu_seconds", 0.0)),
             "agents": sum(float(s.get("cpu_seconds", 0.0)) for s in agents.values())}
    total = sum(kinds.values())
    per_tick = [float(s["cpu_ms_per_tick"]) for s in agents.values() if "cpu_ms_per_tick" in s]
    answer = [float(s["answer_cpu_ms_per_tick"]) for s in agents.values() if "answer_cpu_ms_per_tick" in s]
    return {"seconds": {k: round(v, 3) for k, v in kinds.items()}, "total_seconds": round(total, 3),
            "cores_used": round(total / wall, 3) if wall > 0 else 0.0,
            "share": {k: round(v / total, 3) if total > 0 else 0.0 for k, v in kinds.items()},
            "agent_ms_per_tick": round(sum(per_tick) / len(per_tick), 4) if per_tick else 0.0,
            # main-thread CPU from a frame's arrival to the agent's answer: its share of the lockstep tick
            "agent_answer_cpu_ms_per_tick": round(sum(answer) / len(answer), 4) if answer else 0.0,
            "field_server_serial_ms_per_tick": field.get("serial_ms_per_tick", 0.0),
            "field_server_serial_cpu_ms_per_tick": field.get("serial_cpu_ms_per_tick", 0.0)}


def exit_code(summary: dict) -> int:
    """0: played to its end, nothing failed; 1: the match did not reach its end; 3: it did, but a
    process failed."""
    if not summary["game_over"]:
        return 1
    return 3 if summary["failures"] else 0


def print_summary(s: dict) -> None:
    print(f"match {s['match_id']} (seed {s['seed']}, {s['mode']}, {s['perception']} perception): "
          f"blue {s['score']['blue']} : {s['score']['red']} red")
    for g in s["goals"]:
        who = f"{g['team']}-{g['player']}" if g.get("player") else g["team"]
        print(f"  goal {who} at {g['sim_time']:.1f}s")
    print(f"  {s['sim_seconds']:.1f}s simulated in {s['wall_seconds']:.1f}s wall ({s['real_time_factor']:.2f}x real time)")
    for name, a in s["agents"].items():
        if a.get("penalties"):
            print(f"  {name} penalized: " + ", ".join(f"{k} x{v}" for k, v in sorted(a["penalties"].items())))
    by = s.get("falls_by_cause") or {}
    if sum(by.values()):
        print(f"  falls: {sum(by.values())} (pressed by a teammate {by['teammate']}, by an opponent {by['opponent']}, "
              f"by no robot {by['none']})")
    lost = [n for n, a in s["agents"].items() if a["crashed"]]
    if lost:
        print(f"  agents that stopped during the match: {', '.join(lost)}")
    if not s["game_over"]:
        print(f"  the match did not reach its end: {s['reason']}")
    refused = sum(s["rejected"].values())
    if refused:
        print(f"  messages refused: {refused} ({', '.join(f'{k} {v}' for k, v in s['rejected'].items() if v)})")
    print(f"  logs in {os.path.dirname(s['logs']['field'])}")


def check_parameters(args: argparse.Namespace, agents: list[str]) -> None:
    """Read the team config folders and --param values once before starting anything (ParameterError)."""
    from agent.config import MODULES
    from agent.parameters import command_line_layer, load_team_config

    for directory in (args.blue_config, args.red_config):
        if directory:
            load_team_config(directory, MODULES)
    command_line_layer(args.param, MODULES)
    command_line_layer([spec.partition(":")[2] for spec in args.agent_param if spec.partition(":")[0] in agents], MODULES)


def command(argv: list[str]) -> int:
    try:
        args = parser().parse_args(argv)
    except ParameterError as exc:
        return fail("spl match", str(exc))
    try:
        if args.match_id:
            check_match_id(args.match_id)
        agents = [x.strip() for x in args.agents.split(",") if x.strip()]
        bad = [x for x in agents if x not in ALL_AGENTS]
        if bad or not agents:
            raise ValueError(f"unknown robot {bad[0]!r} in --agents (use blue-1..blue-4, red-1..red-4)" if bad else "--agents is empty")
        if not (0 <= args.port <= 65535):
            raise ValueError(f"port must be 0..65535, got {args.port}")
        check_writable_dir(args.out)
        try:
            radio_config_from_args(args, seed=args.seed)
        except (ValueError, OSError) as exc:
            raise ValueError(f"bad radio settings: {exc}") from None
        log_policy_from_args(args)
        for spec in args.agent_param:
            robot, sep, item = spec.partition(":")
            if robot not in agents or not sep or "=" not in item or "." not in item.partition("=")[0]:
                raise ValueError(f"bad --agent-param {spec!r} (expected ROBOT:MODULE.NAME=VALUE with a robot taking part)")
        RefereeParams.from_config(load_referee_config(args.referee_config))
        gc_packet.parse_team_numbers(args.team_numbers)
        check_udp_address(args.udp_address)
        check_port(args.udp_port, "--udp-port")
        check_port(args.udp_return_port, "--udp-return-port")
        if args.net_loss is not None and args.net_loss > 1:
            raise ValueError(f"--net-loss is a probability 0..1, got {args.net_loss:g}")
        if (args.net_loss is not None or args.net_rate is not None) and not args.hosts:
            raise ValueError("--net-loss/--net-rate act on the network between hosts: add --hosts default (or a plan)")
        if (args.net_loss is not None or args.net_rate is not None) and args.mode != "realtime":
            raise ValueError("--net-loss/--net-rate need --mode realtime: lockstep waits for every team message, and one the network lost never comes")
        if args.hosts and (args.live is not None or args.udp or args.external_gc):
            raise ValueError("--hosts does not go with --live, --udp or --external-gc (they listen on the launcher's loopback)")
        if args.external_gc and args.udp:
            raise ValueError("--external-gc follows another GameController: --udp (ours on UDP) does not go with it")
        if args.live is not None:
            if not (1 <= args.live <= 65535):
                raise ValueError(f"--live port must be 1..65535, got {args.live}")
            if port_in_use("127.0.0.1", args.live):
                raise ValueError(f"--live: port {args.live} is in use")
        if args.live_camera is not None and args.live_camera not in agents:
            raise ValueError(f"--live-camera {args.live_camera!r} is not a robot taking part ({', '.join(agents)})")
        for spec in args.crash_agent:
            name, sep, tick = spec.partition("@")
            if name not in agents or not sep or not (tick.isdigit() or tick == "start"):
                raise ValueError(f"bad --crash-agent {spec!r} (expected NAME@TICK with a robot taking part)")
        if args.blue_config or args.red_config or args.param or args.agent_param:
            check_parameters(args, agents)
        for spec in args.raise_in:
            name, sep, tick = spec.partition("@")
            if name not in [*agents, "field-server", "gamecontroller"] or not sep or not tick.isdigit():
                raise ValueError(f"bad --raise-in {spec!r} (expected PROCESS@TICK: field-server, gamecontroller or a robot taking part)")
    except ValueError as exc:
        return fail("spl match", str(exc))
    hosts = None
    if args.hosts:
        from tools.hosts import MatchHosts, HostsError, load_plan, missing_requirement

        why = missing_requirement(need_nft=args.net_loss is not None or args.net_rate is not None)
        if why:
            return fail("spl match", f"--hosts {why}")
        try:
            hosts = MatchHosts(load_plan(args.hosts), agents, args.net_loss, args.net_rate)
        except ValueError as exc:
            return fail("spl match", str(exc))
        if not args.secure:
            print(f"spl match: --hosts listens beyond loopback ({hosts.endpoint}): secure mode on (mutual TLS, access control)",
                  file=sys.stderr, flush=True)
        args.secure = True
    launcher = Launcher(args, hosts)
    try:
        launcher.lock_run_folder()
    except RunFolderBusy as exc:
        return fail("spl match", str(exc))
    install_shutdown()
    try:
        if hosts is not None:
            try:
                hosts.create()
            except HostsError as exc:
                raise RuntimeError(f"cannot set up the hosts: {exc}") from None
            launcher.say(f"spl match {launcher.match_id}: hosts {', '.join(f'{h.name} {h.address}' for h in hosts.plan.hosts)} "
                         f"(namespaces {hosts.set_name}-*); router {hosts.endpoint}")
        summary = launcher.run()
    except (KeyboardInterrupt, Shutdown):
        finishing()
        launcher.terminate()
        print("spl match: interrupted; every process was stopped and its log finished", file=sys.stderr)
        return 130
    except (RuntimeError, BusError) as exc:
        finishing()
        launcher.terminate()
        return fail("spl match", str(exc), code=1)
    finally:
        launcher.release()
        if hosts is not None:
            finishing()
            hosts.close()
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
    code = exit_code(summary)
    for f in summary["failures"]:
        print(f"spl match: error: {f['process']} {f['why']}", file=sys.stderr)
    if not summary["game_over"]:
        print(f"spl match: error: the match did not reach its end ({summary['reason']})", file=sys.stderr)
    return code
