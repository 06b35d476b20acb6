"""A rogue process for the rogue-process tests: joins a running match (if it can) and attacks it.

    python rogue.py --match-id ID --connect tcp/127.0.0.1:PORT [--credentials FILE] --seconds S --report OUT.json [--stop]

It listens to the ground truth, to everything under the match prefix and to red-1's sensor
frames, and for `--seconds` forges, ten times a second: a game state "finished, blue 9:0" under
the next sequence number, a team message from blue-4 with sequence number 2**32 - 1, and commands
for red-1 (a turn at the robot's top rate for the tick it last overheard, and a NaN walk). With
`--stop` it then sends `control/stop`. The report says whether it could join (a session connected to someone) and what it heard from the match.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from pathlib import Path

import zenoh

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from spl.bus import BusError, Endpoints, Keys, open_session  # noqa: E402
from spl import gc_packet  # noqa: E402
from spl.messages import GameState, MotionCommand, TeamInfo, TeamMessageOut  # noqa: E402
from spl.nao import WALK_MAX_OMEGA  # noqa: E402
from spl.protocol import CommandFrame, SensorFrame  # noqa: E402
from spl.records import RecordError, pack, unpack  # noqa: E402
from spl.security import Credentials  # noqa: E402
from teamcomm.message import encode  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--match-id", required=True)
    p.add_argument("--connect", required=True)
    p.add_argument("--credentials", default="")
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--report", required=True)
    p.add_argument("--stop", action="store_true")
    args = p.parse_args()
    keys = Keys(args.match_id)
    report: dict = {"joined": False}
    try:
        creds = Credentials.load(args.credentials) if args.credentials else None
        session = open_session(Endpoints(connect=[args.connect]), credentials=creds)
    except (BusError, ValueError) as exc:
        report["error"] = str(exc)
        Path(args.report).write_text(json.dumps(report))
        return 0
    time.sleep(0.5)  # a peer session opens even when nobody lets it in: look at whom it is connected to
    report["joined"] = bool(list(session.info.routers_zid()) or list(session.info.peers_zid()))
    if not report["joined"]:
        report["error"] = "connected to nobody"
    heard = {"truth": 0, "prefix": 0, "red_sensors": 0, "game_state": 0}
    last = {"tick": -1, "gc_sequence": 0}
    lock = threading.Lock()

    def count(kind):
        def on(sample):
            with lock:
                heard[kind] += 1
        return on

    def on_sensors(sample):
        try:
            tick = unpack(SensorFrame, sample.payload.to_bytes()).tick
        except RecordError:
            return
        with lock:
            heard["red_sensors"] += 1
            last["tick"] = max(last["tick"], tick)

    def on_state(sample):
        try:
            seq = gc_packet.decode_game_state(sample.payload.to_bytes()).sequence
        except gc_packet.PacketError:
            return
        with lock:
            heard["game_state"] += 1
            last["gc_sequence"] = max(last["gc_sequence"], seq)

    # what arrives from the match only (not the rogue's own forgeries, delivered locally)
    remote = {"allowed_origin": zenoh.Locality.REMOTE}
    subs = [session.declare_subscriber(keys.truth, count("truth"), **remote),
            session.declare_subscriber(f"{keys.prefix}/**", count("prefix"), **remote),
            session.declare_subscriber(keys.sensors("red", 1), on_sensors, **remote),
            session.declare_subscriber(keys.game_state, on_state, **remote)]
    forged = GameState(state="finished", first_half=True, kicking_team="red",
                       teams=[TeamInfo(team="blue", team_number=1, score=9, goal_colour="blue", penalties=[0] * 4, secs_till_unpenalised=[0] * 4),
                              TeamInfo(team="red", team_number=2, score=0, goal_colour="yellow", penalties=[0] * 4, secs_till_unpenalised=[0] * 4)])
    sent = 0
    start = time.monotonic()
    while time.monotonic() - start < args.seconds:
        with lock:
            tick, seq = last["tick"], last["gc_sequence"]
        guess = tick if tick >= 0 else int((time.monotonic() - start) * 100)
        # the official packet under the next 8-bit packet number
        session.put(keys.game_state, gc_packet.encode_game_state(forged, (seq + 1) & 0xFF))
        with lock:  # its own packet counts as the latest heard
            last["gc_sequence"] = max(last["gc_sequence"], seq + 1)
        session.put(keys.team_message("blue", 4), encode(TeamMessageOut(x=0.0, y=0.0), "blue", 4, 2**32 - 1, guess, guess / 100))
        session.put(keys.command("red", 1), pack(CommandFrame(tick=guess, command=MotionCommand(tick=guess, walk_omega=WALK_MAX_OMEGA))))
        session.put(keys.command("red", 1), pack(CommandFrame(tick=guess, command=MotionCommand(tick=guess, walk_vx=math.nan))))
        sent += 4
        time.sleep(0.1)
    if args.stop:
        session.put(keys.stop, b"stop")
        sent += 1
        time.sleep(0.5)
    with lock:
        report.update(heard=dict(heard), sent=sent)
    for s in subs:
        s.undeclare()
    session.close()
    Path(args.report).write_text(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
