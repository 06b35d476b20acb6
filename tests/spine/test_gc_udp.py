"""Our game controller on UDP: packets seen by a plain socket and decoded with `struct`; status
packets answered; the manual referee refusing what is illegal. Loopback only."""

import json
import socket
import struct
import subprocess
import sys
import time

import pytest

V18 = "<4s10Bhh" + ("6BHH" + "40B") * 2
V7 = "<4sI6BHI" + ("4B" + "22H") * 2
RGRT = "<4s4B3ff2f"


def free_port(kind=socket.SOCK_DGRAM):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spl(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, timeout=timeout)


def listener(port):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    s.bind(("0.0.0.0", port))
    s.settimeout(5.0)
    return s


def start_gc(tmp, match_id, data_port, return_port, zenoh_port, *extra):
    return subprocess.Popen([sys.executable, "-m", "tools.cli", "gamecontroller", "--match-id", match_id, "--out", str(tmp), "--wall-clock",
                             "--udp", "--udp-port", str(data_port), "--udp-return-port", str(return_port),
                             "--listen", f"tcp/127.0.0.1:{zenoh_port}", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_udp_broadcasts_decode_with_struct_and_status_packets_come_back(tmp_path):
    data_port, return_port, zport = free_port(), free_port(), free_port(socket.SOCK_STREAM)
    sock = listener(data_port)
    gc = start_gc(tmp_path, "udp1", data_port, return_port, zport, "--half-seconds", "6", "--halves", "1", "--ready-seconds", "1",
                  "--set-seconds", "1")
    try:
        packets, sender = [], None
        t0 = time.monotonic()
        penalized = False
        while time.monotonic() - t0 < 30:
            try:
                data, sender = sock.recvfrom(2048)
            except socket.timeout:
                break
            v = struct.unpack(V18, data)
            packets.append(v)
            if v[7] == 3 and not penalized:  # playing: the manual referee penalizes blue 3
                r = spl("gc", "--match-id", "udp1", "--out", str(tmp_path), "penalize", "blue", "3", "pushing")
                assert r.returncode == 0 and r.stdout.startswith("ok: penalize blue 3 pushing"), r.stderr
                r = spl("gc", "--match-id", "udp1", "--out", str(tmp_path), "penalize", "blue", "3", "holding")
                assert r.returncode == 1 and r.stderr.strip() == "spl gc: refused: blue-3 is already penalized (player_pushing)"
                r = spl("gc", "--match-id", "udp1", "--out", str(tmp_path), "state", "set")
                assert r.returncode == 1 and "cannot go from playing to set" in r.stderr and "Traceback" not in r.stderr
                # a robot's status, built here, to the sender's return port; and a bad one
                back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                back.sendto(struct.pack(RGRT, b"RGrt", 4, 3, 1, 0, 100.0, 200.0, 0.1, 1.5, 300.0, 0.0), (sender[0], return_port))
                back.sendto(b"RGxx" + bytes(28), (sender[0], return_port))
                back.close()
                penalized = True
            if v[7] == 4:
                break
        assert gc.wait(timeout=30) == 0
    finally:
        if gc.poll() is None:
            gc.kill()
        sock.close()
    assert sender[0] == "127.0.0.1"
    assert all(p[0] == b"RGme" and p[1] == 18 for p in packets)
    numbers = [p[2] for p in packets]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)  # one number per packet
    states = [p[7] for p in packets]
    assert [s for i, s in enumerate(states) if i == 0 or s != states[i - 1]] == [0, 1, 2, 3, 4]
    first = packets[0]
    assert first[3] == 4 and first[10] == 1  # four players a team; blue (team 1) kicks off
    blue = first[13:13 + 48]
    red = first[13 + 48:]
    assert (blue[0], blue[1], red[0], red[1]) == (1, 0, 2, 1)  # team numbers and colours
    assert blue[7] == 1200  # message budget
    after = [p for p in packets if p[13 + 8 + 4] != 0]
    assert after and after[0][13 + 8 + 4] == 2 and 25 <= after[0][13 + 8 + 5] <= 30  # blue 3: PLAYER_PUSHING, seconds left
    # 2 Hz: playing time 6 s and a few seconds around it
    assert 10 <= len(packets) <= 40
    summary = json.loads((tmp_path / "udp1" / "gamecontroller.summary.json").read_text())
    assert summary["status_packets"] == {"udp:1-3": 1}
    assert summary["status_rejected"] == {"udp:header": 1}
    assert summary["penalty_counts"] == {"blue-3": {"player_pushing": 1}}
    assert [m["refused"] != "" for m in summary["manual_commands"]] == [False, True, True]


def test_the_2011_layout_is_offered(tmp_path):
    data_port, return_port, zport = free_port(), free_port(), free_port(socket.SOCK_STREAM)
    sock = listener(data_port)
    gc = start_gc(tmp_path, "udp7", data_port, return_port, zport, "--gc-version", "7", "--half-seconds", "1", "--halves", "1",
                  "--ready-seconds", "0.5", "--set-seconds", "0.5")
    try:
        data, _ = sock.recvfrom(2048)
        assert gc.wait(timeout=30) == 0
    finally:
        if gc.poll() is None:
            gc.kill()
        sock.close()
    v = struct.unpack(V7, data)
    assert (v[0], v[1], v[2]) == (b"RGme", 7, 4)
    assert (v[10], v[11], v[12]) == (1, 0, 0)  # blue: team 1, colour blue, defends the blue goal
    assert (v[10 + 26], v[11 + 26], v[12 + 26]) == (2, 1, 1)


@pytest.mark.parametrize("args, words", [
    (("--udp-address", "255.255.255.255"), "would leave this machine"),
    (("--udp-address", "not-an-ip"), "must be an IPv4 address"),
    (("--gc-version", "9"), "invalid choice"),
])
def test_bad_udp_settings_get_one_line(tmp_path, args, words):
    r = spl("gamecontroller", "--match-id", "bad", "--out", str(tmp_path), "--udp", *args)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_manual_referee_names_what_is_wrong(tmp_path):
    r = spl("gc", "--match-id", "nomatch", "--out", str(tmp_path), "goal", "blue")
    assert r.returncode == 2 and "no running match 'nomatch' found" in r.stderr
    r = spl("gc", "--match-id", "m", "--connect", "tcp/127.0.0.1:1", "penalize", "blue", "3", "kicking")
    assert r.returncode == 2 and "unknown penalty 'kicking'" in r.stderr
    r = spl("gc", "--match-id", "m", "--connect", "tcp/127.0.0.1:1", "penalize", "blue")
    assert r.returncode == 2 and "expected: penalize TEAM PLAYER PENALTY" in r.stderr
