"""pytest plugin: whole matches as fixtures (registered through the `pytest11` entry point of the package).

    def test_keeper_clears(spl_match):
        m = spl_match(seed=3, half_seconds=30, halves=1, perception="oracle")
        assert m.score.red == 0

* `spl_match(**options)` runs a match (`tools.matches.run_match`) in its own folder under the
  session's temporary directory, with a unique match id and a free port, so tests can run in
  parallel under pytest-xdist. Identical options within a session run once (the result is cached);
  `spl_match(repeat=1, **options)` is a second, independent run of the same options (for
  determinism tests), cached as well.
* The `match` marker is registered for such tests (`-m "not match"` skips them).
* When a test that ran matches fails, its report names each run folder and the exact command that
  reproduces the match. `--spl-keep-runs` keeps the folders of passing tests too (by default they
  are removed at the end of the session; those of failing tests stay).
"""

from __future__ import annotations

import json
import shlex
import shutil
from typing import Any

import pytest

from tools.matches import GameResult, MatchFailed, MatchResult, run_game, run_match

_RUNS = pytest.StashKey[list]()


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("spl", "SPL team stack matches")
    group.addoption("--spl-keep-runs", action="store_true", default=False,
                    help="keep the run folders of passing tests (failing tests always keep theirs)")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "match: whole matches across processes (slower)")
    config._spl_cache = {}  # type: ignore[attr-defined]
    config._spl_dirs = {}  # type: ignore[attr-defined]


def _key(options: dict[str, Any]) -> str:
    return json.dumps(options, sort_keys=True, default=str)


@pytest.fixture
def spl_match(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """Factory: `spl_match(**options)` -> `MatchResult` (options as for `tools.matches.run_match`)."""
    config = request.config
    cache: dict[str, MatchResult] = config._spl_cache  # type: ignore[attr-defined]
    dirs: dict[str, dict] = config._spl_dirs  # type: ignore[attr-defined]
    used = request.node.stash.setdefault(_RUNS, [])

    def run(repeat: int = 0, **options: Any) -> MatchResult:
        key = _key({**options, "__repeat": repeat})
        if key not in cache:
            out = tmp_path_factory.mktemp("spl-match")
            try:
                cache[key] = run_match(out=str(out), **options)
            except MatchFailed as exc:
                used.append({"run_dir": exc.run_dir, "command": exc.command})
                dirs.setdefault(exc.run_dir, {"failed": True})
                raise
        result = cache[key]
        used.append({"run_dir": result.run_dir, "command": result.command})
        dirs.setdefault(result.run_dir, {"failed": False})
        return result

    return run


@pytest.fixture
def spl_game(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """Factory: `spl_game(**options)` -> `GameResult` of a headless game (`spl sim` options);
    identical options play once per session (`repeat=N` for another independent game)."""
    cache: dict[str, GameResult] = request.config._spl_cache  # type: ignore[attr-defined]

    def run(repeat: int = 0, **options: Any) -> GameResult:
        key = _key({**options, "__game": True, "__repeat": repeat})
        if key not in cache:
            cache[key] = run_game(out=str(tmp_path_factory.mktemp("spl-game")), **options)
        return cache[key]

    return run


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call):
    outcome = yield
    rep = outcome.get_result()
    runs = item.stash.get(_RUNS, [])
    if not runs or rep.when != "call":
        return
    dirs = item.config._spl_dirs  # type: ignore[attr-defined]
    if rep.failed:
        lines = []
        for r in runs:
            dirs[r["run_dir"]] = {"failed": True}
            lines.append(f"run folder: {r['run_dir']}")
            lines.append(f"reproduce:  {shlex.join(r['command'])}")
        rep.sections.append(("spl matches", "\n".join(lines)))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    config = session.config
    if config.getoption("--spl-keep-runs"):
        return
    for run_dir, info in getattr(config, "_spl_dirs", {}).items():
        if not info.get("failed"):
            shutil.rmtree(run_dir, ignore_errors=True)
