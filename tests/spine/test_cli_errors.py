"""Bad input gets a one-line error naming the problem and a non-zero exit."""

import socket
import subprocess
import sys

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
