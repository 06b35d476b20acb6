"""`spl gamecontroller`: the referee's game state machine as a process on the bus.

It follows simulated time: each clock frame from the field server advances the state machine,
which publishes the game state on change and every 0.5 s of simulated time (2 Hz), and answers
with the placements to carry out. With `--wall-clock` it runs alone on the wall clock instead
(a GameController for a match that follows it with `spl match --external-gc`).

What it publishes on `gc/state` is the official GameController packet (RGme version 18, 118
bytes, `spl.gc_packet`); with `--udp` the same packets are broadcast on UDP (port 3838 to
`--udp-address`, in the 2011 version 7 layout with `--gc-version 7`), and robot status packets
(RGrt) are received on the return port as well as over Zenoh. Manual referee commands (`spl gc`)
arrive as Zenoh queries and are answered with one line. Everything it publishes is logged to
`gamecontroller.mcap` (topics `/gc/game_state`, `/gc/referee`, `/gc/placements`; the match rules attached).

Clock frames must come one exchange period after the previous one (`GC_PERIOD_TICKS`), with the
simulated time of their tick and plausible referee events; any other is refused and counted
(`/gc/rejected` in the log), never answered. The controller ends when the field server leaves the
match (its liveliness token goes); on the wall clock, when the game is over or it is stopped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import queue
import sys
import time
from collections import Counter
import traceback

import zenoh

from gamecontroller.state_machine import GameController, MatchRules
from logs.recorder import Recorder, Shutdown, finishing, install_shutdown
from spl import __version__
from spl import gc_packet
from spl.bus import FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, BusError, MissingReport, undeclare_all, Endpoints, Keys, check_endpoint, check_match_id, open_session
from spl.cliutil import ArgumentParser, InjectedFault, fail, non_negative_float, positive_float, prepare_out_dir, write_json_atomic
from spl.intake import Rejections
from spl.penalties import load_referee_config
from spl.plausibility import check_frame_time, check_referee_event
from spl.protocol import GC_PERIOD_TICKS, ClockFrame, RefereeCommand, RefereeEvent
from spl.security import Credentials
from spl.records import RecordError, pack, unpack
from spl.udp import DEFAULT_BROADCAST, check_port, check_udp_address, drain, receiver, sender

SERVER_LEFT = object()
REPEAT_SECONDS = 1.0
"""s of wall time without a clock frame after which the last game-state packet goes out again"""
"""Inbox marker: the field server's liveliness token went away."""


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl gamecontroller", description="Run the game controller (follows the field server's simulated time).")
    p.add_argument("--match-id", required=True)
    p.add_argument("--half-seconds", type=positive_float, default=120.0)
    p.add_argument("--halves", type=int, choices=(1, 2), default=2)
    p.add_argument("--ready-seconds", type=non_negative_float, default=15.0)
    p.add_argument("--set-seconds", type=non_negative_float, default=3.0)
    p.add_argument("--first-kickoff", choices=("blue", "red"), default="blue")
    p.add_argument("--out", default="runs")
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--idle-timeout", type=positive_float, default=120.0, help="s without a clock frame before giving up")
    p.add_argument("--wall-clock", action="store_true", help="run alone on the wall clock (no field server's clock frames)")
    p.add_argument("--referee-config", default=None, help="the referee's parameter file (default config/referee.toml)")
    p.add_argument("--team-numbers", default="1,2", help="GameController team numbers of blue and red")
    p.add_argument("--udp", action="store_true", help="also broadcast the packets on UDP and receive robot status packets")
    p.add_argument("--udp-address", default=DEFAULT_BROADCAST, help="where the UDP packets go (default the loopback broadcast)")
    p.add_argument("--udp-port", type=int, default=gc_packet.GAMECONTROLLER_DATA_PORT)
    p.add_argument("--udp-return-port", type=int, default=gc_packet.GAMECONTROLLER_RETURN_PORT)
    p.add_argument("--gc-version", type=int, choices=(gc_packet.VERSION, gc_packet.VERSION_2011), default=gc_packet.VERSION,
                   help="layout of the UDP packets: 18 (current) or 7 (2011)")
    p.add_argument("--raise-at-tick", type=int, default=-1, help="fault injection: die of an exception at the clock frame of this tick")
    p.add_argument("--credentials", default="", metavar="FILE",
                   help="secure mode: this process's user, password and certificate (JSON) for the match's router (--connect)")
    return p


class UdpLink:
    """The UDP side: game-state broadcasts out, robot status packets in."""

    def __init__(self, address: str, port: int, return_port: int, version: int, team_numbers: tuple[int, int]) -> None:
        self.address, self.port, self.version = address, port, version
        self.out = sender()
        try:
            self.inbox = receiver(return_port)
        except OSError as exc:
            self.out.close()
            raise BusError(f"cannot receive robot status packets on UDP port {return_port}: {exc.strerror or exc}") from None
        self.sent = 0
        self.status = gc_packet.PacketFilter(team_numbers)

    def close(self) -> None:
        self.out.close()
        self.inbox.close()


class ControllerNode:
    def __init__(self, session: zenoh.Session, keys: Keys, gc: GameController, recorder: Recorder, udp: UdpLink | None = None) -> None:
        self.session = session
        self.keys = keys
        self.gc = gc
        self.recorder = recorder
        self.udp = udp
        self.inbox: queue.Queue[bytes | object] = queue.Queue()
        self.rejections = Rejections("spl gamecontroller", sink=recorder, clock=lambda: self.last_time)
        self.last_tick = -1
        self.last_time = 0.0
        self.server_seen = False
        self.state_pub = session.declare_publisher(keys.game_state, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.reply_pub = session.declare_publisher(keys.gc_reply, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.status_sub = session.declare_subscriber(keys.gc_returns, zenoh.handlers.FifoChannel(10000))
        self.queries = session.declare_queryable(keys.gc_command, zenoh.handlers.FifoChannel(100))
        self._subs = [
            session.declare_subscriber(keys.gc_clock, lambda s: self.inbox.put(s.payload.to_bytes())),
            session.liveliness().declare_subscriber(keys.alive(FIELD_SERVER_ROLE), self._on_server, history=True),
        ]
        self.token = session.liveliness().declare_token(keys.alive(GAMECONTROLLER_ROLE))
        self.last_publish = -1e9
        self.packets = 0
        """packets published so far (the last one's number, unwrapped)"""
        self.last_packet = b""
        self.repeated = 0
        """packets published again while the match stood still"""
        self.status_filter = gc_packet.PacketFilter(gc.team_numbers)
        self.status_seen: Counter[str] = Counter()
        self.waiting: list[tuple[zenoh.Query, RefereeCommand]] = []
        self.manual: list[dict] = []
        self.raise_at_tick = -1

    def _on_server(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self.server_seen = True
        elif self.server_seen:
            self.inbox.put(SERVER_LEFT)

    def check_clock(self, clock: ClockFrame) -> None:
        """The clock frame that may follow the last accepted one (raises RecordError otherwise)."""
        check_frame_time(clock.tick, clock.sim_time)
        expected = self.last_tick + GC_PERIOD_TICKS if self.last_tick >= 0 else 0
        if clock.tick != expected:
            reason = "out_of_order" if clock.tick < expected else "jump"
            raise RecordError(f"clock frame for tick {clock.tick} (expected {expected})", reason)
        for ev in clock.events:
            check_referee_event(ev, clock.sim_time, self.last_time)

    # ---- out ----------------------------------------------------------------------------------------
    def publish_state(self, t: float) -> None:
        self.packets += 1
        self.gc.state.sequence = self.packets
        data = gc_packet.encode_game_state(self.gc.state, self.packets, players_per_team=self.gc.rules.players_per_team)
        self.state_pub.put(data)
        self.last_packet = data
        self.recorder.write("/game_state", self.gc.state, t)
        if self.udp is not None:
            wire = data if self.udp.version == gc_packet.VERSION else gc_packet.encode_game_state(self.gc.state, self.packets, self.udp.version)
            try:
                self.udp.out.sendto(wire, (self.udp.address, self.udp.port))
                self.udp.sent += 1
            except OSError as exc:
                print(f"spl gamecontroller: UDP send to {self.udp.address}:{self.udp.port} failed: {exc.strerror or exc}", file=sys.stderr)
        self.last_publish = t

    # ---- in -------------------------------------------------------------------------------------------
    def take_queries(self) -> None:
        """Manual referee commands: decoded now, carried out at the next step, answered after it."""
        while True:
            q = self.queries.try_recv()
            if q is None:
                return
            try:
                cmd = unpack(RefereeCommand, q.payload.to_bytes() if q.payload is not None else b"")
            except RecordError as exc:
                self._answer(q, f"refused: malformed command ({exc})")
                continue
            self.gc.commands.append(cmd)
            self.waiting.append((q, cmd))

    def _answer(self, q: zenoh.Query, text: str) -> None:
        try:
            q.reply(q.key_expr, text.encode())
        finally:
            q.drop()

    def answer_commands(self, t: float) -> None:
        answers = {id(cmd): why for cmd, why in self.gc.answers}
        self.gc.answers.clear()
        for q, cmd in self.waiting:
            why = answers.get(id(cmd), "not carried out")
            what = " ".join(str(x) for x in (cmd.kind, cmd.team, cmd.player or "", cmd.penalty, cmd.state) if x)
            self.manual.append({"sim_time": round(t, 3), "command": what, "refused": why})
            self._answer(q, f"refused: {why}" if why else f"ok: {what} at t={t:.1f}s")
        self.waiting = []

    def take_status(self) -> None:
        """Robot status packets over Zenoh and UDP (counted; rejected ones by reason)."""
        while True:
            s = self.status_sub.try_recv()
            if s is None:
                break
            st = self.status_filter.decode_status(s.payload.to_bytes())
            if st is not None:
                self.status_seen[f"{st.team_number}-{st.player}"] += 1
        if self.udp is not None:
            for data, _ in drain(self.udp.inbox):
                st = self.udp.status.decode_status(data)
                if st is None:
                    print(f"spl gamecontroller: rejected a UDP status packet ({self.udp.status.last_error})", file=sys.stderr)
                else:
                    self.status_seen[f"udp:{st.team_number}-{st.player}"] += 1

    # ---- the loop ----------------------------------------------------------------------------------------
    def advance(self, t: float, events: list[RefereeEvent], team_messages: dict[str, int] | None = None):
        for ev in events:
            self.recorder.write("/referee", ev, t)
        changed, placements = self.gc.step(t, events, team_messages)
        self.answer_commands(t)
        if changed or t - self.last_publish >= self.gc.rules.publish_period - 1e-9:
            self.publish_state(t)
        for pc in placements:
            self.recorder.write("/placements", pc, t)
        return placements

    def handle(self, data: bytes) -> bool:
        """Answer one clock frame; False when it was refused."""
        try:
            clock = unpack(ClockFrame, data)
            self.check_clock(clock)
        except RecordError as exc:
            self.rejections.refuse(self.keys.gc_clock, exc, data)
            return False
        self.last_tick, self.last_time = clock.tick, clock.sim_time
        if clock.tick == self.raise_at_tick:
            raise InjectedFault(f"fault injection at tick {clock.tick}")
        counts = dict(zip(("blue", "red"), clock.team_messages)) if len(clock.team_messages) == 2 else None
        placements = self.advance(clock.sim_time, clock.events, counts)
        self.reply_pub.put(pack(self.gc.reply(clock.tick, placements)))
        return True

    def run(self, idle_timeout: float) -> None:
        self.publish_state(0.0)
        self.last_publish = -1e9  # the first clock frame publishes again, for everyone who joined since
        idle_since = resent_at = time.monotonic()
        while True:
            self.take_queries()
            self.take_status()
            try:
                item = self.inbox.get(timeout=0.05)
            except queue.Empty:
                now = time.monotonic()
                if now - idle_since > idle_timeout:
                    raise TimeoutError(f"no clock frame from the field server for {idle_timeout:.0f} s") from None
                if now - max(idle_since, resent_at) >= REPEAT_SECONDS:
                    # the match stands still: an agent whose subscription reached this process after
                    # the packet its frame names went out waits for it; the same packet again (same
                    # number and bytes: receivers drop duplicates, the log keeps one)
                    self.state_pub.put(self.last_packet)
                    self.repeated += 1
                    resent_at = now
                continue
            if item is SERVER_LEFT:
                return
            if self.handle(item):
                idle_since = time.monotonic()

    def run_wall_clock(self, step: float = 0.05) -> None:
        """Alone: the wall clock drives the state machine until the game is over (or a stop)."""
        start = time.monotonic()
        self.publish_state(0.0)
        while not self.gc.game_over:
            self.take_queries()
            self.take_status()
            try:
                if self.inbox.get(timeout=step) is SERVER_LEFT:
                    return
            except queue.Empty:
                pass
            self.advance(time.monotonic() - start, [])
        self.publish_state(time.monotonic() - start)

    def close(self) -> None:
        for q, _ in self.waiting:
            self._answer(q, "refused: the game controller stopped")
        undeclare_all(*self._subs, self.status_sub, self.queries, self.token)


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        for e in args.connect + args.listen:
            check_endpoint(e)
        team_numbers = gc_packet.parse_team_numbers(args.team_numbers)
        referee = load_referee_config(args.referee_config)
        removal = float(referee.get("penalty", {}).get("removal_seconds", 30.0))
        rules = MatchRules(half_seconds=args.half_seconds, halves=args.halves, ready_seconds=args.ready_seconds,
                           set_seconds=args.set_seconds, first_kickoff=args.first_kickoff, removal_seconds=removal)
        gc = GameController(rules, team_numbers=team_numbers)
        if args.udp:
            check_udp_address(args.udp_address)
            check_port(args.udp_port, "--udp-port")
            check_port(args.udp_return_port, "--udp-return-port")
        credentials = Credentials.load(args.credentials) if args.credentials else None
    except ValueError as exc:
        return fail("spl gamecontroller", str(exc))
    try:
        out_dir = prepare_out_dir(args.out, args.match_id)
    except ValueError as exc:
        return fail("spl gamecontroller", str(exc))
    install_shutdown()
    try:
        recorder = Recorder(os.path.join(out_dir, "gamecontroller.mcap"), prefix="/gc", metadata={
            "match_id": args.match_id, "half_seconds": args.half_seconds, "halves": args.halves, "software_version": __version__})
    except OSError as exc:
        return fail("spl gamecontroller", f"cannot write {os.path.join(out_dir, 'gamecontroller.mcap')}: {exc.strerror}")
    recorder.attach("rules.json", "application/json", json.dumps(dataclasses.asdict(rules), indent=1).encode())
    node = None
    session = None
    report = None
    udp = None
    status = "finished"
    error = ""
    try:
        if args.udp:
            udp = UdpLink(args.udp_address, args.udp_port, args.udp_return_port, args.gc_version, team_numbers)
        session = open_session(Endpoints(listen=args.listen, connect=args.connect), credentials=credentials)
        if args.listen:
            write_json_atomic(os.path.join(out_dir, "bus.json"), {"endpoint": args.listen[0], "match_id": args.match_id})
        node = ControllerNode(session, Keys(args.match_id), gc, recorder, udp)
        node.raise_at_tick = args.raise_at_tick
        if not args.wall_clock:
            report = MissingReport("spl gamecontroller", session, lambda: [] if node.server_seen else ["field-server"], args.listen + args.connect)
        if args.wall_clock:
            node.run_wall_clock()
        else:
            node.run(args.idle_timeout)
    except (KeyboardInterrupt, Shutdown):
        status = "interrupted"
    except TimeoutError as exc:
        print(f"spl gamecontroller: {exc}", file=sys.stderr)
        status = "timeout"
    except BusError as exc:
        status, error = "error", str(exc)
        print(f"spl gamecontroller: error: {exc}", file=sys.stderr)
    except Exception as exc:  # noqa: BLE001 - a crash is reported as one, with its traceback in the log
        status, error = "crashed", f"{type(exc).__name__}: {exc}"
        traceback.print_exc()
        print(f"spl gamecontroller: error: crashed: {error}", file=sys.stderr)
    finally:
        finishing()
        recorder.close()
        if report is not None:
            report.close()
        if node is not None:
            node.close()
        if session is not None:
            try:
                session.close()
            except Exception:
                pass
        if udp is not None:
            udp.close()
        penalties: dict[str, dict[str, int]] = {}
        for _, team, player, name, _ in gc.penalty_log:
            slot = penalties.setdefault(f"{team}-{player}", {})
            slot[name] = slot.get(name, 0) + 1
        write_json_atomic(os.path.join(out_dir, "gamecontroller.summary.json"), {
            "status": status, "error": error, "cpu_seconds": round(time.process_time(), 3), "score": gc.score(), "game_over": gc.game_over, "half": gc.half,
            "rejected": node.rejections.summary() if node is not None else {"total": 0, "by_key": {}},
            "goals": [{"team": g.team, "player": g.player, "sim_time": round(g.sim_time, 3), "half": g.half} for g in gc.goals],
            "states": [[round(t, 3), s] for t, s in gc.events],
            "penalties": [{"sim_time": round(t, 3), "robot": f"{team}-{player}", "penalty": name, "by": by}
                          for t, team, player, name, by in gc.penalty_log],
            "penalty_counts": penalties,
            "manual_commands": node.manual if node is not None else [],
            "packets_published": node.packets if node is not None else 0,
            "packets_repeated": node.repeated if node is not None else 0,
            "udp_packets_sent": udp.sent if udp is not None else 0,
            "status_packets": dict(node.status_seen) if node is not None else {},
            "status_rejected": {**(node.status_filter.summary()["rejected"] if node is not None else {}),
                                **({f"udp:{k}": v for k, v in udp.status.rejected.items()} if udp is not None else {})},
        })
    return 0 if status in ("finished", "interrupted") else 1


__all__ = ["command", "ControllerNode", "RefereeEvent"]
