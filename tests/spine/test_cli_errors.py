"""Bad input gets a one-line error naming the problem and a non-zero exit."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest


def spl(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (("match", "--frobnicate"), "unrecognized arguments: --frobnicate"),
    (("match", "--half-seconds", "-5"), "positive number"),
    (("match", "--half-seconds", "abc"), "expected a number"),
    (("match", "--agents", "blue-7"), "unknown robot 'blue-7'"),
    (("match", "--mode", "warp"), "invalid choice: 'warp'"),
    (("match", "--crash-agent", "red-9@10"), "bad --crash-agent"),
    (("agent", "--team", "blue", "--player", "7", "--match-id", "x"), "invalid choice: 7"),
    (("agent", "--team", "blue", "--player", "2", "--match-id", "bad id!"), "match id"),
    (("field-server", "--match-id", "m", "--connect", "nonsense"), "bad Zenoh endpoint"),
    (("nonsense",), "unknown command 'nonsense'"),
])
def test_bad_arguments(args, needle):
    r = spl(*args)
    assert r.returncode != 0
    assert needle in r.stderr
    assert len(r.stderr.strip().splitlines()) <= 16  # short, no traceback
    assert "Traceback" not in r.stderr


def test_port_in_use(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = spl("match", "--port", str(port), "--out", str(tmp_path))
    assert r.returncode != 0
    assert f"port {port} is in use" in r.stderr


def test_a_process_that_dies_before_kickoff_is_named(tmp_path):
    r = spl("match", "--out", str(tmp_path), "--agents", "blue-1,blue-2", "--crash-agent", "blue-2@start", "--half-seconds", "5")
    assert r.returncode != 0
    assert "blue-2 exited before kick-off" in r.stderr
    # what was written so far is finished and readable
    from logs.reader import summarize

    runs = list(tmp_path.glob("*/field.mcap"))
    assert runs and summarize(str(runs[0]))["finished"]


def test_every_command_of_spl_loads_and_explains_itself():
    from tools.cli import COMMANDS

    for name in COMMANDS:
        r = spl(name, "--help")
        assert r.returncode == 0, f"spl {name} --help: {r.stderr.strip().splitlines()[-1:]}"
        assert name in r.stdout, f"spl {name} --help does not name itself"
@pytest.mark.parametrize("args, needle", [
    (("match", "--ready-seconds", "nan"), "--ready-seconds: must be a number >= 0, got nan"),
    (("match", "--ready-seconds", "inf"), "--ready-seconds: must be a number >= 0, got inf"),
    (("match", "--out", "/proc/spl-no-such-folder"), "cannot create the folder /proc/spl-no-such-folder"),
    (("gamecontroller", "--match-id", "m", "--ready-seconds", "nan"), "must be a number >= 0"),
    (("gamecontroller", "--match-id", "m", "--out", "/proc"), "cannot create the folder /proc/m"),
    (("field-server", "--match-id", "m", "--out", "/proc"), "cannot create the folder /proc/m"),
    (("agent", "--team", "red", "--player", "1", "--match-id", "m", "--out", "/proc"), "cannot create the folder /proc/m"),
])
def test_bad_values_and_output_folders_are_refused_before_anything_starts(args, needle):
    r = spl(*args, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and needle in r.stderr
    assert "Traceback" not in r.stderr


def test_an_output_folder_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "a-file"
    f.write_text("x")
    r = spl("match", "--out", str(f), "--agents", "blue-1")
    assert r.returncode == 2 and r.stderr.strip() == f"spl match: error: {f} is a file, not a folder"


def _recorded_log(path, messages=2000):
    from logs.recorder import Recorder
    from spl.messages import GameState

    rec = Recorder(str(path), metadata={"match_id": "x"}, prefix="gc", chunk_size=4096, flush_seconds=0.0)
    for i in range(messages):
        rec.write("GameState", GameState(sequence=i), i * 0.01)
    rec.close()
    return path.read_bytes()


def test_log_info_on_short_or_corrupt_files_says_one_line(tmp_path):
    short = tmp_path / "short.mcap"
    short.write_bytes(b"\x89MCAP")
    good = _recorded_log(tmp_path / "good.mcap")
    corrupt = bytearray(good)
    for i in range(len(good) // 2, len(good) // 2 + 64):
        corrupt[i] ^= 0x5A
    (tmp_path / "corrupt.mcap").write_bytes(bytes(corrupt))
    for name, options in (("short.mcap", ()), ("corrupt.mcap", ("--validate",))):
        r = spl("log-info", *options, str(tmp_path / name))
        assert r.returncode == 1 and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith(f"spl log-info: error: {tmp_path / name}")


def test_log_info_into_a_closed_pipe_stops_with_one_line(tmp_path):
    _recorded_log(tmp_path / "good.mcap", messages=10)
    files = [str(tmp_path / "good.mcap")] * 1000  # far more output than a pipe holds
    p = subprocess.Popen([sys.executable, "-m", "tools.cli", "log-info", *files], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.readline()
    p.stdout.close()  # what `| head -1` does
    err = p.stderr.read()
    assert p.wait(timeout=60) == 141
    assert err.strip() == "spl log-info: error: output closed before the end (broken pipe)"


def test_a_second_launcher_for_the_same_run_folder_is_refused(tmp_path):
    from tools.launcher import Launcher, parser

    first = Launcher(parser().parse_args(["--out", str(tmp_path), "--match-id", "same"]))
    first.lock_run_folder()
    try:
        r = spl("match", "--out", str(tmp_path), "--match-id", "same", "--agents", "blue-1")
        assert r.returncode == 2 and "Traceback" not in r.stderr
        assert r.stderr.strip() == (f"spl match: error: the run folder {tmp_path / 'same'} is in use by another launcher "
                                    f"(pid {os.getpid()}); choose another --match-id")
        assert sorted(p.name for p in (tmp_path / "same").iterdir()) == [".launcher.lock"]  # nothing started
    finally:
        first.release()
    (tmp_path / "same" / "field.mcap").write_bytes(b"")
    r = spl("match", "--out", str(tmp_path), "--match-id", "same", "--agents", "blue-1")
    assert r.returncode == 2 and "already holds a match's logs" in r.stderr


def test_usr2_prints_every_threads_stack_and_the_command_runs_on():
    # a headless game long enough to be running when the signal comes
    p = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--seed", "1", "--half-seconds", "240", "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)  # the game runs for several seconds more: the signal finds it playing
    p.send_signal(signal.SIGUSR2)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err[-2000:]
    assert "Current thread" in err and "(most recent call first)" in err
    assert 'File "' in err  # frames named by file and line
    summary = json.loads(out)
    assert summary["game_over"] and summary["sim_seconds"] > 240  # played to its end
