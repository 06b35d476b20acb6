"""`spl gamecontroller`: the referee's game state machine as a process on the bus.

It follows simulated time: each clock frame from the field server advances the state machine,
which publishes the game state on change and every 0.5 s of simulated time (2 Hz), and answers
with the placements to carry out. Everything it publishes is logged to `gamecontroller.mcap`.

Clock frames must come one exchange period after the previous one (`GC_PERIOD_TICKS`), with the
simulated time of their tick and plausible referee events; any other is refused and counted
(`/rejected` in the log), never answered. The controller ends when the field server leaves the
match (its liveliness token goes).
"""

from __future__ import annotations

import argparse
import os
import queue
import sys
import time
import traceback

import zenoh

from gamecontroller.state_machine import GameController, MatchRules
from logs.recorder import Recorder, Shutdown, install_shutdown
from spl import __version__
from spl.bus import FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, BusError, undeclare_all, Endpoints, Keys, check_endpoint, check_match_id, open_session
from spl.cliutil import ArgumentParser, InjectedFault, fail, non_negative_float, positive_float, prepare_out_dir, write_json_atomic
from spl.intake import Rejections
from spl.security import Credentials
from spl.plausibility import check_frame_time, check_referee_event
from spl.protocol import GC_PERIOD_TICKS, ClockFrame, ControllerReply, RefereeEvent
from spl.records import RecordError, pack, unpack

SERVER_LEFT = object()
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
    p.add_argument("--raise-at-tick", type=int, default=-1, help="fault injection: die of an exception at the clock frame of this tick")
    p.add_argument("--credentials", default="", metavar="FILE",
                   help="secure mode: this process's user and password (JSON) for the match's router (--connect)")
    return p


class ControllerNode:
    def __init__(self, session: zenoh.Session, keys: Keys, gc: GameController, recorder: Recorder) -> None:
        self.session = session
        self.keys = keys
        self.gc = gc
        self.recorder = recorder
        self.inbox: queue.Queue[bytes | object] = queue.Queue()
        self.rejections = Rejections("spl gamecontroller", sink=recorder, clock=lambda: self.last_time)
        self.last_tick = -1
        self.last_time = 0.0
        self.server_seen = False
        self.state_pub = session.declare_publisher(keys.game_state, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.reply_pub = session.declare_publisher(keys.gc_reply, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self._subs = [
            session.declare_subscriber(keys.gc_clock, lambda s: self.inbox.put(s.payload.to_bytes())),
            session.liveliness().declare_subscriber(keys.alive(FIELD_SERVER_ROLE), self._on_server, history=True),
        ]
        self.token = session.liveliness().declare_token(keys.alive(GAMECONTROLLER_ROLE))
        self.last_publish = -1e9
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

    def publish_state(self, t: float) -> None:
        self.state_pub.put(pack(self.gc.state))
        self.recorder.write("/game_state", self.gc.state, t)
        self.last_publish = t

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
        for ev in clock.events:
            self.recorder.write("/referee", ev, clock.sim_time)
        changed, placements = self.gc.step(clock.sim_time, clock.events)
        if changed or clock.sim_time - self.last_publish >= self.gc.rules.publish_period - 1e-9:
            self.publish_state(clock.sim_time)
        for pc in placements:
            self.recorder.write("/placements", pc, clock.sim_time)
        reply = ControllerReply(
            tick=clock.tick, sequence=self.gc.sequence, state=self.gc.state, placements=placements,
            freeze_ball=self.gc.state.state != "playing", game_over=self.gc.game_over,
        )
        self.reply_pub.put(pack(reply))
        return True

    def run(self, idle_timeout: float) -> None:
        self.publish_state(0.0)
        deadline = time.monotonic() + idle_timeout
        while True:
            try:
                item = self.inbox.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise TimeoutError(f"no clock frame from the field server for {idle_timeout:.0f} s") from None
            if item is SERVER_LEFT:
                return
            if self.handle(item):
                deadline = time.monotonic() + idle_timeout

    def close(self) -> None:
        undeclare_all(*self._subs, self.token)


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        for e in args.connect + args.listen:
            check_endpoint(e)
        rules = MatchRules(half_seconds=args.half_seconds, halves=args.halves, ready_seconds=args.ready_seconds,
                           set_seconds=args.set_seconds, first_kickoff=args.first_kickoff)
        gc = GameController(rules)
        credentials = Credentials.load(args.credentials) if args.credentials else None
    except ValueError as exc:
        return fail("spl gamecontroller", str(exc))
    try:
        out_dir = prepare_out_dir(args.out, args.match_id)
    except ValueError as exc:
        return fail("spl gamecontroller", str(exc))
    install_shutdown()
    try:
        recorder = Recorder(os.path.join(out_dir, "gamecontroller.mcap"), metadata={
            "match_id": args.match_id, "half_seconds": args.half_seconds, "halves": args.halves, "software_version": __version__})
    except OSError as exc:
        return fail("spl gamecontroller", f"cannot write {os.path.join(out_dir, 'gamecontroller.mcap')}: {exc.strerror}")
    node = None
    session = None
    status = "finished"
    error = ""
    try:
        session = open_session(Endpoints(listen=args.listen, connect=args.connect), credentials=credentials)
        node = ControllerNode(session, Keys(args.match_id), gc, recorder)
        node.raise_at_tick = args.raise_at_tick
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
        recorder.close()
        if node is not None:
            node.close()
        if session is not None:
            try:
                session.close()
            except Exception:
                pass
        write_json_atomic(os.path.join(out_dir, "gamecontroller.summary.json"), {
            "status": status, "error": error, "score": gc.score(), "game_over": gc.game_over, "half": gc.half,
            "rejected": node.rejections.summary() if node is not None else {"total": 0, "by_key": {}},
            "goals": [{"team": g.team, "player": g.player, "sim_time": round(g.sim_time, 3), "half": g.half} for g in gc.goals],
            "states": [[round(t, 3), s] for t, s in gc.events],
        })
    return 0 if status in ("finished", "interrupted") else 1


__all__ = ["command", "ControllerNode", "RefereeEvent"]
