"""`spl bench soak`: back-to-back short matches leak nothing.

Runs `--matches` (10) short lockstep matches one after the other (two robots, oracle perception,
a 3 s half; every other one in secure mode with `--secure-too`) and after each checks that the
match exited 0 and that nothing stayed behind: no process of that match, the loopback port free
again, no half-written file in the run folder (only logs, summaries, process logs, the lock,
`bus.json` (the match's endpoint, for `spl gc`) and the credentials). Figures: per match its exit code, wall seconds and what leaked; totals.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

from spl.bus import free_port, port_in_use
from spl.cliutil import ArgumentParser

EXPECTED_SUFFIXES = (".mcap", ".summary.json", ".log")
EXPECTED_NAMES = (".launcher.lock", "secure", "bus.json")


def processes_of(match_id: str) -> list[int]:
    """Processes whose command line names this match."""
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                args = fh.read().split(b"\0")
        except OSError:
            continue
        if b"--match-id" in args and match_id.encode() in args:
            out.append(int(pid))
    return out


def run(argv: list[str]) -> dict:
    p = ArgumentParser(prog="spl bench soak")
    p.add_argument("--matches", type=int, default=10)
    p.add_argument("--secure-too", action="store_true", help="every other match in secure mode")
    args = p.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory(prefix="spl-soak-") as out:
        for i in range(args.matches):
            match_id = f"soak-{os.getpid()}-{i}"
            port = free_port()
            secure = args.secure_too and i % 2 == 1
            t0 = time.monotonic()
            r = subprocess.run([sys.executable, "-m", "tools.cli", "match", "--json", "--seed", str(i), "--agents", "blue-4,red-1",
                                "--perception", "oracle", "--world-model", "simple", "--halves", "1", "--half-seconds", "3",
                                "--ready-seconds", "1", "--out", out, "--match-id", match_id, "--port", str(port),
                                *(["--secure"] if secure else [])], capture_output=True, text=True)
            wall = time.monotonic() - t0
            time.sleep(0.5)
            run_dir = os.path.join(out, match_id)
            stray = sorted(n for n in os.listdir(run_dir) if not n.endswith(EXPECTED_SUFFIXES) and n not in EXPECTED_NAMES)
            results.append({"match": i, "secure": secure, "exit_code": r.returncode, "wall_seconds": round(wall, 1),
                            "leaked_processes": len(processes_of(match_id)), "port_still_taken": port_in_use("127.0.0.1", port),
                            "stray_files": stray})
    return {
        "matches": len(results),
        "all_exited_0": all(x["exit_code"] == 0 for x in results),
        "leaked_processes": sum(x["leaked_processes"] for x in results),
        "ports_still_taken": sum(x["port_still_taken"] for x in results),
        "stray_files": sum(len(x["stray_files"]) for x in results),
        "per_match": results,
    }
