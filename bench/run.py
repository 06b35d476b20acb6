"""`spl bench NAME`: benchmarks that print JSON figures.

Each benchmark is a module `bench.<name>` with `run(argv: list[str]) -> dict`.
"""

from __future__ import annotations

import importlib
import json
import sys

BENCHMARKS = {
    "match": "bench.match",
    "codec": "bench.codec",
    "physics": "bench.physics",
    "vision": "bench.vision",
    "localization": "bench.localization",
    "teamcomm": "bench.teamcomm",
    "sim": "bench.sim",
    "secure": "bench.secure",
    "soak": "bench.soak",
    "netloss": "bench.netloss",
}


def command(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: spl bench {" + ",".join([*BENCHMARKS, "all"]) + "} [options]")
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    names = list(BENCHMARKS) if name == "all" else [name]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"spl bench: unknown benchmark {unknown[0]!r} (choose from {', '.join(BENCHMARKS)}, all)", file=sys.stderr)
        return 2
    results = {}
    for n in names:
        try:
            mod = importlib.import_module(BENCHMARKS[n])
        except ModuleNotFoundError:
            results[n] = {"error": "not available in this build"}
            continue
        results[n] = mod.run(rest if name != "all" else [])
    print(json.dumps(results if name == "all" else results[name], indent=2))
    return 0
