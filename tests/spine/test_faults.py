"""Faults give honest outcomes: a non-zero exit naming the process and why, `game_over: false` with
the reason, and no lost logs (a killed launcher takes its processes with it, a killed game
controller leaves a readable log)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from logs.reader import read_records, summarize

pytestmark = pytest.mark.match

SHORT = ["--seed", "2", "--perception", "oracle", "--world-model", "simple", "--halves", "1", "--ready-seconds", "1"]


def spl_match(tmp_path, *args, match_id="fault"):
    cmd = [sys.executable, "-m", "tools.cli", "match", *SHORT, "--json", "--out", str(tmp_path), "--match-id", match_id, *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    summary = json.loads(r.stdout) if r.stdout.strip() else None
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("spl match: error:")]
    return r.returncode, summary, errors


@pytest.mark.parametrize("process", ["field-server", "gamecontroller"])
def test_a_core_process_that_dies_of_an_exception_fails_the_match(tmp_path, process):
    code, s, errors = spl_match(tmp_path, "--agents", "blue-4,red-1", "--half-seconds", "20", "--raise-in", f"{process}@400")
    assert code == 1
    assert not s["game_over"] and s["reason"] == f"{process}: crashed: InjectedFault: fault injection at tick 400"
    assert s["failures"][0] == {"process": process, "exit_code": 1, "why": "crashed: InjectedFault: fault injection at tick 400"}
    assert errors[0] == f"spl match: error: {process} crashed: InjectedFault: fault injection at tick 400"
    assert s["sim_seconds"] < 5.0  # it stopped there
    # the field server's log holds the match up to the fault, finished
    info = summarize(s["logs"]["field"])
    assert info["finished"] and info["channels"]["/field/truth"]["last"] >= 3.9


def test_an_agent_that_dies_of_an_exception_fails_a_match_that_goes_on(tmp_path):
    code, s, errors = spl_match(tmp_path, "--agents", "blue-4,blue-2,red-1", "--half-seconds", "6", "--raise-in", "blue-2@300")
    assert code == 3  # the match reached its end, a process failed
    assert s["game_over"] and s["reason"] == ""
    assert s["failures"] == [{"process": "blue-2", "exit_code": 1, "why": "crashed: InjectedFault: fault injection at tick 300"}]
    assert s["agents"]["blue-2"]["crashed"] and errors == ["spl match: error: blue-2 crashed: InjectedFault: fault injection at tick 300"]


def test_a_match_that_loses_every_robot_of_a_team_ends_and_says_so(tmp_path):
    code, s, errors = spl_match(tmp_path, "--agents", "blue-4,red-1", "--half-seconds", "30", "--crash-agent", "red-1@300")
    assert code == 1
    assert not s["game_over"] and s["reason"] == "field-server: team_lost: every robot of team red stopped (red-1)"
    assert s["sim_seconds"] < 5.0
    assert s["failures"] == [{"process": "field-server", "exit_code": 1, "why": "team_lost: every robot of team red stopped (red-1)"}]


def _pids_of(match_id: str, folder) -> list[int]:
    """Processes of this test's match: its match id and its run folder (another run of the suite
    on the same machine may use the same match id)."""
    out = []
    where = str(folder).encode()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                args = fh.read().split(b"\0")
        except OSError:
            continue
        if (b"--match-id" in args and match_id.encode() in args and pid != str(os.getpid())
                and any(a.startswith(where) for a in args)):
            out.append(int(pid))
    return out


def _start(tmp_path, match_id, *args):
    log = open(tmp_path / f"{match_id}.stderr", "w")
    cmd = [sys.executable, "-m", "tools.cli", "match", *SHORT, "--out", str(tmp_path), "--match-id", match_id, *args]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log)
    deadline = time.monotonic() + 120
    status = tmp_path / match_id / "field.mcap"
    while time.monotonic() < deadline and "t=" not in (tmp_path / f"{match_id}.stderr").read_text():
        assert p.poll() is None, (tmp_path / f"{match_id}.stderr").read_text()
        time.sleep(0.2)
    assert status.exists()
    return p


def test_killing_the_launcher_stops_every_process_and_their_logs_are_finished(tmp_path):
    p = _start(tmp_path, "orphans", "--agents", "blue-4,red-1", "--half-seconds", "60")
    time.sleep(2.0)
    children = [pid for pid in _pids_of("orphans", tmp_path) if pid != p.pid]
    assert len(children) == 4
    p.send_signal(signal.SIGKILL)
    p.wait()
    deadline = time.monotonic() + 20
    while _pids_of("orphans", tmp_path) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _pids_of("orphans", tmp_path) == []
    run = tmp_path / "orphans"
    for name in ("field", "gamecontroller", "blue-4", "red-1"):
        assert summarize(str(run / f"{name}.mcap"))["finished"], name  # each got SIGTERM and finished its log


def test_a_game_controller_killed_outright_leaves_a_readable_log_and_a_named_failure(tmp_path):
    p = _start(tmp_path, "gckill", "--agents", "blue-4,red-1", "--half-seconds", "60", "--json")
    time.sleep(4.0)  # past the log's first flush
    gc = [pid for pid in _pids_of("gckill", tmp_path) if b"gamecontroller" in open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")]
    assert len(gc) == 1
    os.kill(gc[0], signal.SIGKILL)
    assert p.wait(timeout=120) == 1
    stderr = (tmp_path / "gckill.stderr").read_text()
    assert "spl match: error: gamecontroller killed by SIGKILL" in stderr
    states = read_records(str(tmp_path / "gckill" / "gamecontroller.mcap"), "/gc/game_state")
    assert len(states) >= 3 and states[0][1].state == "initial"
