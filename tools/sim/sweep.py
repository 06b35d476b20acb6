"""`spl sweep`: many headless games per parameter setting, to compare strategy parameters (report §7.2).

    spl sweep --games 50 --param blue:LightMotion.strike_delay=1.44,0.9 [--param red:...]
              [--blue-config DIR] [--red-config DIR] [--workers W] [--engine local|dask --address ADDR]
              [--seed BASE] [--half-seconds S] [--halves N] [--json] [--csv FILE] [--out FILE]
              [--games-log FILE [--resume]]

Every `--param` with several comma-separated values is an axis; the settings are their grid. Each
setting plays `--games` games; game i uses seed BASE+i in every setting (the same draws for every
setting), so the table does not depend on the worker count or the engine. Per setting the table
gives blue's wins, draws and losses with 95 % Wilson score intervals, the mean goal difference
(blue - red) with its 95 % interval, and goals per game.

Engines: a local process pool (default), or a Dask distributed cluster (`--engine dask`, at
`--address tcp://HOST:PORT`, or a local cluster of `--workers` processes when no address is given).
The same function plays a game on either.

Long sweeps: `--games-log FILE` appends every game to FILE (JSON lines) the moment it ends, so a
stopped sweep (Ctrl-C, a killed session, a lost worker) keeps what it played; `--resume` reads the
log back and plays only the games it lacks. A game in the log counts when its job (seed, setting,
parameters, behaviours, world model, radio, times) is one of this sweep's, by a hash of the job, so
`--games 100` can later be raised to `--games 200` and only the new games are played. Every game
also carries the version of the code that played it (`code_version`: a hash of the sources and
parameter files that decide a game); a logged game of other code is played again, so a resumed
table never mixes two versions of the team (`--any-code` counts such games when the change is
known not to alter play).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

from spl.cliutil import ArgumentParser, fail, non_negative_int, positive_float
from teamcomm.netem import add_radio_arguments, radio_config_from_args
from agent.parameters import parse_param_spec, provider_groups
from tools.sim.params import ParameterError, agent_config, split_item, team_parameters, with_items

Z95 = statistics.NormalDist().inv_cdf(0.975)


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def mean_interval(values: list[float], z: float = Z95) -> tuple[float, float, float]:
    """Mean and its 95 % normal interval."""
    n = len(values)
    if n == 0:
        return (math.nan, math.nan, math.nan)
    m = statistics.fmean(values)
    if n < 2:
        return (m, math.nan, math.nan)
    half = z * statistics.stdev(values) / math.sqrt(n)
    return (m, m - half, m + half)


@dataclass(frozen=True)
class Axis:
    team: str
    module: str
    name: str
    values: tuple


def parse_axes(items: list[str]) -> tuple[list[Axis], list[str]]:
    """Axes (items with several values) and fixed items (one value) from `--param` items."""
    axes, fixed = [], []
    for spec in items:
        teams, item = split_item(spec)
        head, _, text = item.partition("=")
        module, _, name = head.partition(".")
        values = tuple(parse_param_spec(f"{module}.{name}={v.strip()}")[2] for v in text.split(",")) if "," in text else None
        if values is None:
            fixed.append(spec)
            continue
        if len(teams) != 1:
            raise ParameterError(f"a swept --param names its team: blue:{module}.{name}=... or red:{module}.{name}=...")
        axes.append(Axis(teams[0], module, name, values))
    return axes, fixed


def _toml(value) -> str:
    """A swept value as the text of a `--param` item."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def settings_grid(axes: list[Axis]) -> list[dict]:
    """Every combination of the axes' values: [{"blue:Module.name": value, ...}, ...]."""
    if not axes:
        return [{}]
    keys = [f"{a.team}:{a.module}.{a.name}" for a in axes]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in axes))]


def play_job(job: dict) -> dict:
    """Play one game of a sweep (runs in a worker process: local pool or Dask)."""
    from agent.config import AgentConfig
    from tools.sim.game import GameSettings, default_config, play

    base = default_config(job["world_model"])
    teams = {t: agent_config(base, job["parameters"][t], job["behaviour"][t]) for t in ("blue", "red")}
    s = play(GameSettings(seed=job["seed"], half_seconds=job["half_seconds"], halves=job["halves"], ready_seconds=job["ready_seconds"],
                          world_model=job["world_model"],
                          team_policy=job["team_policy"], radio=job["radio"], blue=teams["blue"], red=teams["red"]))
    return {"setting": job["setting"], "game": job["game"], "seed": job["seed"], "job": job_key(job), "code": job.get("code"),
            "score": s["score"], "falls": s["falls"],
            "penalties": s["penalties"], "falls_by_cause": s["falls_by_cause"], "territory": territory(s), "chasers": s["chasers"], "sim_seconds": s["sim_seconds"], "wall_seconds": s["wall_seconds"],
            "ball_trajectory_sha256": s["ball_trajectory_sha256"]}


def territory(summary: dict) -> float | None:
    """Blue's territory: the share of playing time the ball was in red's half (both halves), None
    for a game without play. Far less noisy than goals, so a sweep can tell settings apart sooner."""
    halves = summary.get("ball_time_per_half", {}).values()
    red, total = sum(h["red_half"] for h in halves), sum(h["red_half"] + h["blue_half"] for h in halves)
    return round(red / total, 4) if total > 0 else None


PLAY_SOURCES = ("agent", "field_server", "gamecontroller", "teamcomm", "spl", "tools/sim", "config")
"""What decides a headless game: the robot's logic, the worlds, the referee, the radio, the simulator
and the parameter files (folders, relative to the repository root)."""


def code_version(root: str | None = None) -> str:
    """Hex digest of every source and data file (.py, .toml, .json) under `PLAY_SOURCES`, names and
    contents: two checkouts that play the same games have the same version; an edit anywhere there
    changes it (a comment too: the version cannot tell which edits leave play unchanged)."""
    root = root or os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    h = hashlib.sha256()
    for top in PLAY_SOURCES:
        for folder, dirs, files in os.walk(os.path.join(root, top)):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__" and not d.startswith("."))
            for name in sorted(files):
                if name.endswith((".py", ".toml", ".json")):
                    path = os.path.join(folder, name)
                    h.update(os.path.relpath(path, root).replace(os.sep, "/").encode() + b"\0")
                    with open(path, "rb") as fh:
                        h.update(hashlib.sha256(fh.read()).digest())
    return h.hexdigest()[:16]


def job_key(job: dict) -> str:
    """What makes a game: every field of its job but its place in this sweep's table (hex digest)."""
    what = {k: v for k, v in job.items() if k not in ("setting", "game", "code")}
    text = json.dumps(what, sort_keys=True, separators=(",", ":"), default=_plain)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _plain(value):
    """A job's dataclass fields (the radio's settings) as JSON for its hash."""
    if dataclasses.is_dataclass(value):
        return {"type": type(value).__name__, **dataclasses.asdict(value)}
    raise TypeError(f"a sweep job holds {type(value).__name__}, which has no JSON form")


class GamesLog:
    """The games of a sweep as JSON lines, one appended and flushed to disk as each game ends."""

    def __init__(self, path: str, resume: bool):
        self.path = path
        self.played: dict[tuple[str, str | None], dict] = {}
        """The logged games by (job key, code version)."""
        self.dropped_tail = False
        if os.path.exists(path) and os.path.getsize(path) > 0:
            if not resume:
                raise ValueError(f"games log {path} exists: --resume to continue it, or choose another file")
            self._read()
        self._fh = open(path, "a", encoding="utf-8")

    def _read(self) -> None:
        with open(self.path, encoding="utf-8") as fh:
            lines = fh.read().split("\n")
        last = len(lines) - 1
        while last >= 0 and not lines[last].strip():
            last -= 1
        for i, line in enumerate(lines[:last + 1], 1):
            if not line.strip():
                continue
            try:
                game = json.loads(line)
                key, score = game["job"], game["score"]
                if not (isinstance(key, str) and isinstance(score, dict)):
                    raise ValueError("job or score of the wrong type")
            except (ValueError, KeyError, TypeError) as exc:
                if i == last + 1:  # the last line cut short by a stopped sweep: that game is played again
                    self.dropped_tail = True
                    continue
                raise ValueError(f"games log {self.path} line {i} is not a game record ({exc})") from None
            self.played[(key, game.get("code"))] = game
        if self.dropped_tail:  # end the file at the last whole record so appended games start on a line of their own
            with open(self.path, "w", encoding="utf-8") as fh:
                fh.writelines(json.dumps(g) + "\n" for g in self.played.values())

    def find(self, key: str, code: str | None) -> tuple[dict | None, str | None]:
        """The logged game of this job played by `code` (any version: None), and else the version
        of a logged game of this job played by other code (None: the job was never played)."""
        game = self.played.get((key, code)) if code is not None else None
        if game is not None:
            return game, None
        others = [(c, g) for (k, c), g in self.played.items() if k == key]
        if code is None and others:
            return others[-1][1], None
        return None, (others[-1][0] or "unknown") if others else None

    def append(self, game: dict) -> None:
        self._fh.write(json.dumps(game) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def build_jobs(args: argparse.Namespace) -> tuple[list[dict], list[dict]]:
    axes, fixed = parse_axes(args.param)
    grid = settings_grid(axes)
    base = team_parameters({"blue": args.blue_config, "red": args.red_config}, fixed)
    radio = radio_config_from_args(args, seed=args.seed)
    code = code_version()
    jobs = []
    for si, setting in enumerate(grid):
        params = dict(base)
        for key, value in setting.items():
            team, _, rest = key.partition(":")
            params[team] = with_items(params[team], [f"{rest}={_toml(value)}"])
        for gi in range(args.games):
            jobs.append({"setting": si, "game": gi, "code": code, "seed": args.seed + gi, "half_seconds": args.half_seconds, "halves": args.halves,
                         "ready_seconds": args.ready_seconds,
                         "world_model": args.world_model, "team_policy": args.team_policy, "radio": radio, "parameters": params,
                         "behaviour": {t: (args.blue_behaviour if t == "blue" else args.red_behaviour) or args.behaviour for t in ("blue", "red")}})
    return grid, jobs


def _progress(total: int, quiet: bool):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    console=Console(file=sys.stderr), disable=quiet, transient=False)


def run_local(jobs: list[dict], workers: int, quiet: bool = False, done=None) -> list[dict]:
    """Play the jobs on a local process pool; `done(result)` is called as each game ends."""
    results = []
    done = done or (lambda r: None)
    with _progress(len(jobs), quiet) as bar:
        task = bar.add_task("games", total=len(jobs))
        if workers <= 1:
            for job in jobs:
                results.append(play_job(job))
                done(results[-1])
                bar.advance(task)
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(play_job, j) for j in jobs]
                try:
                    for fut in as_completed(futures):
                        results.append(fut.result())
                        done(results[-1])
                        bar.advance(task)
                except BaseException:
                    for fut in futures:
                        fut.cancel()
                    raise
    return results


def run_dask(jobs: list[dict], workers: int, address: str | None, quiet: bool = False, done=None) -> list[dict]:
    """Play the jobs on a Dask cluster (at `address`, or a local one); `done(result)` as each game ends."""
    import logging

    from distributed import Client, LocalCluster, as_completed as dask_completed

    logging.getLogger("distributed").setLevel(logging.ERROR)  # a local cluster's start and stop chatter
    cluster = None
    if address:
        client = Client(address, timeout=30)
    else:
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True, dashboard_address=":0",
                               host="127.0.0.1")
        client = Client(cluster)
    results = []
    done = done or (lambda r: None)
    try:
        with _progress(len(jobs), quiet) as bar:
            task = bar.add_task("games", total=len(jobs))
            futures = client.map(play_job, jobs, pure=False)
            for fut in dask_completed(futures):
                results.append(fut.result())
                done(results[-1])
                bar.advance(task)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results


def table(grid: list[dict], results: list[dict]) -> list[dict]:
    """One row per setting: wins/draws/losses (blue's view) with Wilson intervals, goal difference, goals per game."""
    rows = []
    for si, setting in enumerate(grid):
        games = sorted((r for r in results if r["setting"] == si), key=lambda r: r["game"])
        n = len(games)
        diff = [r["score"]["blue"] - r["score"]["red"] for r in games]
        goals = [r["score"]["blue"] + r["score"]["red"] for r in games]
        w, d, l = sum(x > 0 for x in diff), sum(x == 0 for x in diff), sum(x < 0 for x in diff)
        m, lo, hi = mean_interval([float(x) for x in diff])
        # games logged before a record had the field are left out of its figure
        terr = mean_interval([r["territory"] for r in games if r.get("territory") is not None])
        one = mean_interval([r["chasers"]["blue"]["one"] for r in games if "chasers" in r])
        row = {"setting": si, **{k: v for k, v in setting.items()}, "games": n,
               "wins": w, "draws": d, "losses": l,
               "win_rate": round(w / n, 4) if n else 0.0, "win_ci95": [round(x, 4) for x in wilson(w, n)],
               "draw_rate": round(d / n, 4) if n else 0.0, "draw_ci95": [round(x, 4) for x in wilson(d, n)],
               "loss_rate": round(l / n, 4) if n else 0.0, "loss_ci95": [round(x, 4) for x in wilson(l, n)],
               "goal_difference": round(m, 4), "goal_difference_ci95": [round(lo, 4), round(hi, 4)],
               "goals_per_game": round(statistics.fmean(goals), 4) if goals else 0.0,
               "falls_per_game": round(statistics.fmean(r["falls"] for r in games), 3) if games else 0.0,
               "penalties_per_game": round(statistics.fmean(r["penalties"] for r in games), 3) if games else 0.0,
               "blue_territory": _rounded(terr[0]), "blue_territory_ci95": [_rounded(terr[1]), _rounded(terr[2])],
               # the share of blue's playing time with exactly one robot chasing the ball
               "blue_one_chaser": _rounded(one[0]), "blue_one_chaser_ci95": [_rounded(one[1]), _rounded(one[2])],
               # falls of robots pressed mostly by a teammate (games logged before falls had causes are left out)
               "teammate_falls_per_game": round(statistics.fmean(pushed), 3) if (pushed := [
                   r["falls_by_cause"]["teammate"] for r in games if "falls_by_cause" in r]) else None}
        rows.append(row)
    return rows


def _rounded(x: float) -> float | None:
    return None if math.isnan(x) else round(x, 4)


def to_csv(rows: list[dict]) -> str:
    out = io.StringIO()
    if not rows:
        return ""
    fields = list(rows[0])
    wr = csv.writer(out)
    wr.writerow(fields)
    for r in rows:
        wr.writerow([";".join(str(x) for x in v) if isinstance(v, list) else v for v in (r[f] for f in fields)])
    return out.getvalue()


def print_table(rows: list[dict]) -> None:
    for r in rows:
        keys = [k for k in r if ":" in k]
        label = ", ".join(f"{k}={r[k]}" for k in keys) or "(defaults)"
        print(f"setting {r['setting']}: {label}")
        print(f"  {r['games']} games: wins {r['wins']} ({100 * r['win_rate']:.0f} %, 95 % {100 * r['win_ci95'][0]:.0f}-{100 * r['win_ci95'][1]:.0f}), "
              f"draws {r['draws']} ({100 * r['draw_ci95'][0]:.0f}-{100 * r['draw_ci95'][1]:.0f}), "
              f"losses {r['losses']} ({100 * r['loss_ci95'][0]:.0f}-{100 * r['loss_ci95'][1]:.0f})")
        print(f"  goal difference {r['goal_difference']:+.2f} (95 % {r['goal_difference_ci95'][0]:+.2f} to {r['goal_difference_ci95'][1]:+.2f}), "
              f"goals per game {r['goals_per_game']:.2f}, falls per game {r['falls_per_game']:.1f}")
        if r["blue_territory"] is not None:
            ci = r["blue_territory_ci95"]
            band = f" (95 % {100 * ci[0]:.0f}-{100 * ci[1]:.0f})" if ci[0] is not None else ""
            print(f"  blue's territory (ball in red's half) {100 * r['blue_territory']:.0f} %{band}, "
                  f"teammate-push falls per game {r['teammate_falls_per_game']:.1f}")
        if r["blue_one_chaser"] is not None:
            print(f"  blue had exactly one chaser {100 * r['blue_one_chaser']:.1f} % of its playing time")


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl sweep", description="Headless games per parameter setting: wins, draws, losses with 95 % intervals.")
    p.add_argument("--games", type=non_negative_int, default=20, help="games per setting")
    p.add_argument("--param", action="append", default=[], metavar="TEAM:MODULE.NAME=V1,V2,...",
                   help="an axis (several values) or a fixed override (one value); repeatable, axes make a grid")
    _groups = provider_groups()
    p.add_argument("--behaviour", choices=sorted(_groups["behaviour"].sets), default=_groups["behaviour"].default,
                   help="behaviour provider set of both teams (config/providers.toml)")
    p.add_argument("--blue-behaviour", choices=sorted(_groups["behaviour"].sets), default=None, help="blue's behaviour (default --behaviour)")
    p.add_argument("--red-behaviour", choices=sorted(_groups["behaviour"].sets), default=None, help="red's behaviour (default --behaviour)")
    p.add_argument("--blue-config", default=None, metavar="DIR")
    p.add_argument("--red-config", default=None, metavar="DIR")
    p.add_argument("--workers", type=non_negative_int, default=os.cpu_count() or 1)
    p.add_argument("--engine", choices=("local", "dask"), default="local")
    p.add_argument("--address", default=None, help="Dask scheduler address (tcp://HOST:PORT); none: a local cluster")
    p.add_argument("--seed", type=non_negative_int, default=1, help="game i plays seed SEED+i")
    p.add_argument("--half-seconds", type=positive_float, default=600.0)
    p.add_argument("--halves", type=int, choices=(1, 2), default=2)
    p.add_argument("--ready-seconds", type=float, default=15.0)
    p.add_argument("--world-model", choices=("ground_truth", "simple", "ukf"), default="ground_truth")
    p.add_argument("--team-policy", choices=("rate", "budget", "off"), default="rate")
    add_radio_arguments(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--csv", default=None, metavar="FILE", help="write the table as CSV")
    p.add_argument("--out", default=None, metavar="FILE", help="write the whole result (table and every game) as JSON")
    p.add_argument("--games-log", default=None, metavar="FILE",
                   help="append every game to FILE (JSON lines) as it ends, so a stopped sweep keeps what it played")
    p.add_argument("--resume", action="store_true", help="continue the --games-log FILE: play only the games it lacks")
    p.add_argument("--any-code", action="store_true",
                   help="with --resume, count logged games played by another version of the code (a change known not to alter play)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def sweep(args: argparse.Namespace, log: GamesLog | None = None) -> dict:
    """Play the sweep's games (those the games log lacks) and tabulate all of them."""
    grid, jobs = build_jobs(args)
    code = jobs[0]["code"]
    earlier = []
    other_code: dict[str, int] = {}
    if log is not None:
        todo = []
        for job in jobs:
            game, other = log.find(job_key(job), None if args.any_code else job["code"])
            if game is None:
                todo.append(job)
                if other is not None:
                    other_code[other] = other_code.get(other, 0) + 1
            else:  # its place in this sweep's table (the log may come from a sweep of other --games or grid)
                earlier.append({**game, "setting": job["setting"], "game": job["game"]})
        jobs = todo
    if other_code:
        versions = ", ".join(f"{n} by {v}" for v, n in sorted(other_code.items()))
        print(f"spl sweep: {sum(other_code.values())} games of this sweep in the log were played by other code ({versions}; "
              f"this is {code}): they are played again (--any-code counts them)", file=sys.stderr)
    done = log.append if log is not None else None
    t0 = time.monotonic()
    if args.engine == "dask":
        results = run_dask(jobs, args.workers, args.address, args.quiet, done) if jobs else []
    else:
        results = run_local(jobs, args.workers, args.quiet, done) if jobs else []
    results = sorted(earlier + results, key=lambda r: (r["setting"], r["game"]))
    return {"engine": args.engine, "workers": args.workers, "games_per_setting": args.games, "seed_base": args.seed,
            "half_seconds": args.half_seconds, "halves": args.halves, "world_model": args.world_model,
            "code": code, "games_played": len(jobs), "games_from_log": len(earlier),
            "wall_seconds": round(time.monotonic() - t0, 2), "table": table(grid, results), "games": results}


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    if args.games < 1:
        return fail("spl sweep", "--games must be at least 1")
    if args.workers < 1:
        return fail("spl sweep", "--workers must be at least 1")
    if args.ready_seconds < 0:
        return fail("spl sweep", f"ready time must be >= 0, got {args.ready_seconds}")
    if args.address and args.engine != "dask":
        return fail("spl sweep", "--address needs --engine dask")
    if args.any_code and not args.resume:
        return fail("spl sweep", "--any-code needs --resume")
    if args.resume and not args.games_log:
        return fail("spl sweep", "--resume needs --games-log FILE")
    try:
        grid, jobs = build_jobs(args)
        # check the configuration once before sending games out
        from tools.sim.game import GameSettings, HeadlessGame
        from agent.config import AgentConfig
        from tools.sim.game import default_config

        base = default_config(args.world_model)
        for si in range(len(grid)):
            job = jobs[si * args.games]
            HeadlessGame(GameSettings(seed=args.seed, world_model=args.world_model, **{
                t: agent_config(base, job["parameters"][t], job["behaviour"][t]) for t in ("blue", "red")}))
    except (ValueError, OSError) as exc:
        return fail("spl sweep", str(exc))
    try:
        log = GamesLog(args.games_log, args.resume) if args.games_log else None
    except (ValueError, OSError) as exc:
        return fail("spl sweep", str(exc))
    if log is not None and log.dropped_tail:
        print(f"spl sweep: the last line of {args.games_log} was cut short; that game is played again", file=sys.stderr)
    try:
        result = sweep(args, log)
    except KeyboardInterrupt:
        if log is None:
            return fail("spl sweep", "stopped; nothing kept (--games-log FILE keeps each game as it ends)", code=130)
        return fail("spl sweep", f"stopped; the games played so far are in {args.games_log} (--resume to continue)", code=130)
    except OSError as exc:
        return fail("spl sweep", f"cannot reach the engine: {exc}", code=1)
    finally:
        if log is not None:
            log.close()
    if args.csv:
        with open(args.csv, "w") as fh:
            fh.write(to_csv(result["table"]))
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(result, fh, indent=1)
    if args.json:
        print(json.dumps({k: v for k, v in result.items() if k != "games"}))
    else:
        print_table(result["table"])
        earlier = f" ({result['games_from_log']} of them from {args.games_log})" if result["games_from_log"] else ""
        print(f"{len(result['games'])} games{earlier}, {result['games_played']} played on {args.engine} ({args.workers} workers) "
              f"in {result['wall_seconds']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(command(sys.argv[1:]))
