"""`spl gamecontroller`: the referee's game state machine as a process on the bus.

It follows simulated time: each clock frame from the field server advances the state machine,
which publishes the game state on change and every 0.5 s of simulated time (2 Hz), and answers
with the placements to carry out. Everything it publishes is logged to `gamecontroller.mcap`
(topics `/gc/game_state`, `/gc/referee`, `/gc/placements`; the match rules attached).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import queue
import sys

import zenoh

from gamecontroller.state_machine import GameController, MatchRules
from logs.recorder import Recorder, Shutdown, install_shutdown
from spl import __version__
from spl.bus import GAMECONTROLLER_ROLE, BusError, undeclare_all, Endpoints, Keys, check_endpoint, check_match_id, open_session
from spl.cliutil import ArgumentParser, fail, positive_float, write_json_atomic
from spl.protocol import ClockFrame, ControllerReply, RefereeEvent
from spl.records import RecordError, pack, unpack


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl gamecontroller", description="Run the game controller (follows the field server's simulated time).")
    p.add_argument("--match-id", required=True)
    p.add_argument("--half-seconds", type=positive_float, default=120.0)
    p.add_argument("--halves", type=int, choices=(1, 2), default=2)
    p.add_argument("--ready-seconds", type=float, default=15.0)
    p.add_argument("--set-seconds", type=float, default=3.0)
    p.add_argument("--first-kickoff", choices=("blue", "red"), default="blue")
    p.add_argument("--out", default="runs")
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--idle-timeout", type=float, default=120.0, help="s without a clock frame before giving up")
    return p


class ControllerNode:
    def __init__(self, session: zenoh.Session, keys: Keys, gc: GameController, recorder: Recorder) -> None:
        self.session = session
        self.keys = keys
        self.gc = gc
        self.recorder = recorder
        self.inbox: queue.Queue[bytes | None] = queue.Queue()
        self.state_pub = session.declare_publisher(keys.game_state, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.reply_pub = session.declare_publisher(keys.gc_reply, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self._subs = [
            session.declare_subscriber(keys.gc_clock, lambda s: self.inbox.put(s.payload.to_bytes())),
            session.declare_subscriber(keys.stop, lambda s: self.inbox.put(None)),
        ]
        self.token = session.liveliness().declare_token(keys.alive(GAMECONTROLLER_ROLE))
        self.last_publish = -1e9
        self.bad_frames = 0

    def publish_state(self, t: float) -> None:
        self.state_pub.put(pack(self.gc.state))
        self.recorder.write("/game_state", self.gc.state, t)
        self.last_publish = t

    def handle(self, data: bytes) -> None:
        try:
            clock = unpack(ClockFrame, data)
        except RecordError as exc:
            self.bad_frames += 1
            print(f"spl gamecontroller: ignored a malformed clock frame ({exc})", file=sys.stderr)
            return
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

    def run(self, idle_timeout: float) -> None:
        self.publish_state(0.0)
        while True:
            try:
                item = self.inbox.get(timeout=idle_timeout)
            except queue.Empty:
                raise TimeoutError(f"no clock frame from the field server for {idle_timeout:.0f} s") from None
            if item is None:
                return
            self.handle(item)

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
    except ValueError as exc:
        return fail("spl gamecontroller", str(exc))
    out_dir = os.path.join(args.out, args.match_id) if os.path.basename(os.path.normpath(args.out)) != args.match_id else args.out
    os.makedirs(out_dir, exist_ok=True)
    install_shutdown()
    recorder = Recorder(os.path.join(out_dir, "gamecontroller.mcap"), prefix="/gc", metadata={
        "match_id": args.match_id, "half_seconds": args.half_seconds, "halves": args.halves, "software_version": __version__})
    recorder.attach("rules.json", "application/json", json.dumps(dataclasses.asdict(rules), indent=1).encode())
    node = None
    session = None
    status = "finished"
    try:
        session = open_session(Endpoints(listen=args.listen, connect=args.connect))
        node = ControllerNode(session, Keys(args.match_id), gc, recorder)
        node.run(args.idle_timeout)
    except (KeyboardInterrupt, Shutdown):
        status = "interrupted"
    except TimeoutError as exc:
        print(f"spl gamecontroller: {exc}", file=sys.stderr)
        status = "timeout"
    except BusError as exc:
        status = "error"
        print(f"spl gamecontroller: error: {exc}", file=sys.stderr)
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
            "status": status, "score": gc.score(), "game_over": gc.game_over, "half": gc.half,
            "goals": [{"team": g.team, "player": g.player, "sim_time": round(g.sim_time, 3), "half": g.half} for g in gc.goals],
            "states": [[round(t, 3), s] for t, s in gc.events],
        })
    return 0 if status in ("finished", "interrupted") else 1


__all__ = ["command", "ControllerNode", "RefereeEvent"]
