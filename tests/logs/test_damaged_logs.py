"""Damaged logs: a corrupt chunk is skipped with a warning naming it and the messages lost, a
truncated file is read up to the cut with a warning saying how much was recovered, and a file
that is empty or not MCAP gets one line and a non-zero exit, in every tool."""

import subprocess
import sys

import pytest

from logs.reader import LogError, LogFile

TICKS = 600


@pytest.fixture(scope="module")
def logs(tmp_path_factory, agent_log):
    d = tmp_path_factory.mktemp("damaged")
    good = d / "blue-3.mcap"
    total = agent_log(str(good), TICKS, chunk_size=8 * 1024)  # small chunks: the file has many
    data = good.read_bytes()
    (d / "truncated.mcap").write_bytes(data[: int(len(data) * 0.6)])
    log = LogFile(str(good)).scan()
    assert log.finished and log.messages_read == total
    # flip bytes in the middle of the fifth chunk's compressed data
    starts = sorted(LogFile(str(good))._summary_chunk_starts(data))
    at = starts[4] + 9 + 60
    bad = bytearray(data)
    for i in range(at, at + 64):
        bad[i] ^= 0xA5
    (d / "corrupt.mcap").write_bytes(bytes(bad))
    (d / "empty.mcap").write_bytes(b"")
    (d / "text.mcap").write_bytes(b"this is a text file, not a log\n" * 10)
    return d, total


def _spl(*args):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, timeout=300)


def test_a_corrupt_chunk_is_skipped_naming_it_and_the_messages_lost(logs):
    d, total = logs
    log = LogFile(str(d / "corrupt.mcap"), quiet=True).scan()
    (damage,) = log.damage
    assert damage.kind == "corrupt_chunk" and damage.text.startswith(f"chunk 5 at byte {damage.offset} (t ") and "is corrupt" in damage.text
    assert damage.messages_lost > 0 and f"{damage.messages_lost} messages lost" in damage.text
    assert log.messages_read + damage.messages_lost == total  # every other message was read
    assert log.finished


def test_a_truncated_log_is_read_up_to_the_cut(logs):
    d, total = logs
    log = LogFile(str(d / "truncated.mcap"), quiet=True).scan()
    (damage,) = log.damage
    assert damage.kind == "truncated" and not log.finished
    assert 0.4 * total < log.messages_read < 0.75 * total
    assert f"recovered {log.messages_read} messages" in damage.text


def test_empty_and_foreign_files_are_refused_in_one_line(logs):
    d, _ = logs
    with pytest.raises(LogError, match="empty file"):
        LogFile(str(d / "empty.mcap"))
    with pytest.raises(LogError, match="not an MCAP file"):
        LogFile(str(d / "text.mcap"))


def test_every_tool_warns_and_goes_on_or_refuses_in_one_line(logs):
    d, total = logs
    r = _spl("replay", str(d / "truncated.mcap"), "--json")
    assert r.returncode == 0 and "Traceback" not in r.stderr
    assert r.stderr.count("warning:") == 1 and "truncated" in r.stderr and "recovered" in r.stderr
    r = _spl("replay", str(d / "corrupt.mcap"))
    assert r.returncode == 0 and r.stderr.count("warning:") == 1 and "messages lost" in r.stderr
    r = _spl("replay", str(d / "blue-3.mcap"), "--json")
    assert r.returncode == 0 and "warning" not in r.stderr
    for name in ("empty", "text"):
        r = _spl("replay", str(d / f"{name}.mcap"))
        assert r.returncode == 1 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    files = [str(d / f"{n}.mcap") for n in ("blue-3", "truncated", "corrupt", "empty", "text")]
    r = _spl("log-info", *files)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert [ln for ln in r.stderr.splitlines() if ln.startswith("spl log-info: error:")] == [
        f"spl log-info: error: {files[3]}: empty file (0 bytes), not an MCAP log",
        f"spl log-info: error: {files[4]}: not an MCAP file (it does not start with the MCAP magic bytes)"]
    assert "damage: truncated" in r.stdout and "messages lost" in r.stdout
    r = _spl("log-info", "--validate", *files)
    bad = [ln for ln in r.stderr.splitlines() if ln.startswith("spl log-info: error:")]
    assert r.returncode == 1 and len(bad) == 4 and not any(files[0] + ":" in ln for ln in bad)
    r = _spl("log-info", "--validate", files[0])
    assert r.returncode == 0 and r.stderr == ""


def test_replay_of_a_damaged_log_reports_what_it_recovered(logs):
    from agent.interfaces.replay import replay

    d, _ = logs
    whole = replay(str(d / "blue-3.mcap"))
    assert whole.ticks == TICKS and whole.identical == whole.compared == TICKS and not whole.damage
    cut = replay(str(d / "truncated.mcap"))
    assert 0 < cut.ticks < TICKS and cut.damage
