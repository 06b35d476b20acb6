"""`spl log-info FILE...`: channels, message counts, time ranges and bytes per second of MCAP logs.

Each channel shows its schema, message count, time range and its share of the file in bytes
per simulated second (each chunk's compressed size split over its channels in proportion to
their messages compressed alone, plus their message index entries).
Damage (a corrupt chunk, a truncated file) is printed as warnings with what was recovered.
`--validate` also checks every CRC and decodes every message with the schema stored in the
file; every bad file then gets one line on stderr and the exit code is 1. A file that cannot
be read at all (missing, empty, not MCAP) always gets one line and exit code 1.
"""

from __future__ import annotations

import json
import sys

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from logs.reader import LogError, LogFile, summarize
from spl.cliutil import ArgumentParser

PROG = "spl log-info"


def decode_errors(path: str) -> list[str]:
    """Messages that do not decode with their channel's schema (protobuf) or are not JSON (json)."""
    classes: dict[str, object] = {}
    bad: dict[str, int] = {}
    first: dict[str, str] = {}
    log = LogFile(path, quiet=True).scan()
    schemas = {t: (c.schema, c.schema_data) for t, c in log.channels.items()}
    for m in log.messages():
        try:
            if m.encoding == "protobuf":
                cls = classes.get(m.topic)
                if cls is None:
                    cls = classes[m.topic] = _message_class(*schemas[m.topic])
                cls.FromString(m.data)
            elif m.encoding == "json":
                json.loads(m.data)
        except Exception as exc:  # protobuf DecodeError, a missing schema, bad JSON
            bad[m.topic] = bad.get(m.topic, 0) + 1
            first.setdefault(m.topic, f"{m.sim_time:.3f}s: {exc or type(exc).__name__}")
    return [f"{n} messages on {topic} do not decode with its schema (first at {first[topic]})" for topic, n in sorted(bad.items())]


def _message_class(name: str, data: bytes):
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def command(argv: list[str]) -> int:
    p = ArgumentParser(prog=PROG, description="Summarize MCAP logs written by the stack.")
    p.add_argument("files", nargs="+")
    p.add_argument("--json", action="store_true")
    p.add_argument("--validate", action="store_true", help="check every CRC and decode every message; exit 1 if any file is damaged")
    args = p.parse_args(argv)
    out = []
    bad_files = 0
    for f in args.files:
        try:
            s = summarize(f, validate=args.validate)
        except LogError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            bad_files += 1
            continue
        except Exception as exc:  # noqa: BLE001 - a damaged file gets one line, never a traceback
            print(f"{PROG}: error: {f}: not a readable MCAP file ({type(exc).__name__}: {exc})", file=sys.stderr)
            bad_files += 1
            continue
        if args.validate:
            s["decode_errors"] = decode_errors(f)
            problems = [d["text"] for d in s["damage"]] + s["decode_errors"]
            if problems:
                bad_files += 1
                print(f"{PROG}: error: {f}: damaged: " + "; ".join(problems), file=sys.stderr)
        out.append(s)
    if args.json:
        if out:
            print(json.dumps(out if len(args.files) > 1 else out[0], indent=1))
    else:
        for s in out:
            _print(s)
    return 1 if bad_files else 0


def _print(s: dict) -> None:
    state = "finished" if s["finished"] else "NOT finished (no summary: the writer was killed, or the file was cut)"
    print(f"{s['path']}: {state}; {s['messages']} messages, {s['bytes'] / 1000:.1f} KB over {s['duration']:.2f} s "
          f"= {s['bytes_per_second'] / 1000:.2f} KB per simulated second")
    for d in s["damage"]:
        print(f"  damage: {d['text']}")
    if s["prefix"]:
        print(f"  topic prefix: {s['prefix']}")
    for k, v in s["metadata"].get("match", {}).items():
        print(f"  {k}: {v}")
    for name, a in s["attachments"].items():
        print(f"  attachment {name} ({a['media_type']}, {a['bytes']} bytes)")
    print(f"  {'topic':34s} {'schema':26s} {'msgs':>7s}  {'time range':>19s}  {'KB/s':>7s}")
    for topic, c in s["channels"].items():
        print(f"  {topic:34s} {c['schema']:26s} {c['messages']:7d}  {c['first']:8.2f}..{c['last']:8.2f}s  {c['bytes_per_second'] / 1000:7.2f}")
