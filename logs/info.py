"""`spl log-info FILE...`: channels, message counts and time ranges of MCAP logs."""

from __future__ import annotations

import json

from logs.reader import LogError, summarize
from spl.cliutil import ArgumentParser, fail


def command(argv: list[str]) -> int:
    p = ArgumentParser(prog="spl log-info", description="Summarize MCAP logs written by the stack.")
    p.add_argument("files", nargs="+")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    out = []
    for f in args.files:
        try:
            out.append(summarize(f))
        except LogError as exc:
            return fail("spl log-info", str(exc), code=1)
        except Exception as exc:  # noqa: BLE001 - a damaged file gets one line, never a traceback
            return fail("spl log-info", f"{f}: not a readable MCAP file ({type(exc).__name__}: {exc})", code=1)
    if args.json:
        print(json.dumps(out if len(out) > 1 else out[0], indent=1))
        return 0
    for s in out:
        state = "finished" if s["finished"] else "NOT finished (no summary: the writer was killed?)"
        print(f"{s['path']}: {state}")
        for k, v in s["metadata"].get("match", {}).items():
            print(f"  {k}: {v}")
        for topic, c in sorted(s["channels"].items()):
            print(f"  {topic:28s} {c['schema']:22s} {c['messages']:7d} msgs  {c['first']:8.2f}s .. {c['last']:8.2f}s")
    return 0
