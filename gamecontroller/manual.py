"""`spl gc`: the manual referee. Sends one command to a match's game controller and prints its answer.

    spl gc --match-id M penalize blue 3 pushing
    spl gc --match-id M unpenalize blue 3
    spl gc --match-id M goal blue
    spl gc --match-id M state ready|set|playing|finished|initial
    spl gc --match-id M kickoff red

The game controller is found through `--connect ENDPOINT`, or the `bus.json` that `spl match`
(and `spl gamecontroller --listen`) write into `<out>/<match-id>/`. A command that is illegal now
is refused with one line and exit code 1.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from spl.bus import BusError, Endpoints, Keys, check_endpoint, check_match_id, open_session
from spl.cliutil import ArgumentParser, fail
from spl.penalties import penalty_code
from spl.protocol import RefereeCommand
from spl.records import pack
from spl.security import REFEREE_USER, SECURE_DIR, Credentials

PROG = "spl gc"


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog=PROG, description="Manual referee: send a command to a match's game controller.")
    p.add_argument("--match-id", required=True)
    p.add_argument("--out", default="runs", help="folder of the match's recordings (where bus.json is)")
    p.add_argument("--connect", default=None, help="Zenoh endpoint of the match (default: from <out>/<match-id>/bus.json)")
    p.add_argument("--timeout", type=float, default=10.0, help="s to wait for the answer")
    p.add_argument("--credentials", default=None, metavar="FILE",
                   help="a secure match's referee credentials (default: <out>/<match-id>/secure/referee.json when there)")
    p.add_argument("words", nargs="+", help="penalize TEAM PLAYER PENALTY | unpenalize TEAM PLAYER | goal TEAM | state STATE | kickoff TEAM")
    return p


def parse_command(words: list[str]) -> RefereeCommand:
    """The command of the words; ValueError with one line when they do not make one."""
    kind, rest = words[0].lower(), words[1:]
    usage = {"penalize": "penalize TEAM PLAYER PENALTY", "unpenalize": "unpenalize TEAM PLAYER", "goal": "goal TEAM",
             "state": "state initial|ready|set|playing|finished", "kickoff": "kickoff TEAM"}
    if kind not in usage:
        raise ValueError(f"unknown command {kind!r} (penalize, unpenalize, goal, state, kickoff)")
    need = len(usage[kind].split()) - 1
    if len(rest) != need:
        raise ValueError(f"expected: {usage[kind]}")
    if kind in ("penalize", "unpenalize"):
        try:
            player = int(rest[1])
        except ValueError:
            raise ValueError(f"player must be a number, got {rest[1]!r}") from None
        cmd = RefereeCommand(kind=kind, team=rest[0].lower(), player=player)
        if kind == "penalize":
            penalty_code(rest[2])
            cmd.penalty = rest[2]
        return cmd
    if kind == "state":
        return RefereeCommand(kind=kind, state=rest[0].lower())
    return RefereeCommand(kind=kind, team=rest[0].lower())


def endpoint_of(args: argparse.Namespace) -> str:
    if args.connect:
        return check_endpoint(args.connect)
    path = os.path.join(args.out, args.match_id, "bus.json")
    try:
        with open(path) as fh:
            return check_endpoint(json.load(fh)["endpoint"])
    except (OSError, ValueError, KeyError, TypeError):
        raise ValueError(f"no running match {args.match_id!r} found ({path} is missing; pass --connect ENDPOINT)") from None


def credentials_of(args: argparse.Namespace) -> Credentials | None:
    """The referee's credentials in a secure match (None for a plain one)."""
    path = args.credentials or os.path.join(args.out, args.match_id, SECURE_DIR, f"{REFEREE_USER}.json")
    if args.credentials or os.path.isfile(path):
        return Credentials.load(path)
    return None


def send(endpoint: str, match_id: str, cmd: RefereeCommand, timeout: float, credentials: Credentials | None = None) -> str:
    """The game controller's one-line answer ("" when none came)."""
    session = open_session(Endpoints(connect=[endpoint]), credentials=credentials)
    try:
        for reply in session.get(Keys(match_id).gc_command, payload=pack(cmd), timeout=timeout):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes().decode(errors="replace")
        return ""
    finally:
        session.close()


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        cmd = parse_command(args.words)
        endpoint = endpoint_of(args)
        credentials = credentials_of(args)
    except ValueError as exc:
        return fail(PROG, str(exc))
    try:
        answer = send(endpoint, args.match_id, cmd, args.timeout, credentials)
    except BusError as exc:
        return fail(PROG, str(exc), code=1)
    if not answer:
        return fail(PROG, f"no game controller answered for match {args.match_id!r} within {args.timeout:.0f} s", code=1)
    if answer.startswith("ok"):
        print(answer)
        return 0
    print(f"{PROG}: {answer}", file=sys.stderr)
    return 1
