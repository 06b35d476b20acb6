"""Whole matches with the referee: penalties called, applied and counted; a match that follows an
external GameController on UDP (ours, run alone) through kick-off, a goal, a penalty and the end."""

import json
import socket
import struct
import subprocess
import sys
import time

import pytest

from logs.reader import read_records

pytestmark = pytest.mark.match

FAST = ("--perception", "oracle", "--world-model", "simple")
V18 = "<4s10Bhh" + ("6BHH" + "40B") * 2


def spl(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, timeout=timeout)


def free_port(kind=socket.SOCK_DGRAM):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def referee_config(tmp, text):
    path = tmp / "referee.toml"
    path.write_text(text)
    return str(path)


def test_a_match_with_penalties_called_applied_and_counted(tmp_path):
    # a strict referee: defenders standing 1.5 m in front of their goal count as illegal defenders
    cfg = referee_config(tmp_path, "[penalty]\nremoval_seconds = 4.0\n[illegal_defender]\nmargin = 1000.0\nseconds = 1.0\n")
    r = spl("match", "--json", "--seed", "3", "--out", str(tmp_path), *FAST, "--agents", "blue-2,blue-4,red-3,red-4", "--halves", "1",
            "--half-seconds", "12", "--ready-seconds", "3", "--referee-config", cfg, "--crash-agent", "red-3@1100")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["game_over"]
    assert s["agents"]["blue-2"]["penalties"].get("illegal_defender", 0) >= 1
    assert s["agents"]["red-3"]["penalties"].get("request_for_pickup") == 1  # its process stopped
    assert any(c["robot"] == "blue-2" and c["penalty"] == "illegal_defender" for c in s["penalty_calls"])
    referee = [ev for _, ev in read_records(s["logs"]["field"], "referee")]
    calls = [ev for ev in referee if ev.kind == "penalty" and ev.team == "blue" and ev.player == 2]
    first = calls[0]
    assert first.penalty == "illegal_defender" and first.penalty_seconds == 4.0 and first.duration >= 1.0
    assert first.x < -1300.0 and "own penalty area" in first.evidence and not first.advisory
    removed = next(ev for ev in referee if ev.kind == "robot_removed" and ev.team == "blue" and ev.player == 2)
    returned = next(ev for ev in referee if ev.kind == "robot_returned" and ev.team == "blue" and ev.player == 2)
    assert first.sim_time <= removed.sim_time < first.sim_time + 0.2
    assert returned.sim_time == pytest.approx(removed.sim_time + 4.0, abs=0.25)
    # the game state carries the penalty and its count-down
    states = [gs for _, gs in read_records(s["logs"]["gamecontroller"], "game_state")]
    out = [gs.team_info("blue").secs_till_unpenalised[1] for gs in states if gs.team_info("blue").penalties[1] == 5]
    assert out and max(out) == 4 and min(out) >= 1
    # carried off: off the carpet and still; back on its sideline after the release, then walking in
    truth = [(t, tf.truth) for t, tf in read_records(s["logs"]["field"], "truth")]

    def pose(t_from, t_to):
        return [(t, next(r for r in tr.robots if r.team == "blue" and r.player == 2)) for t, tr in truth if t_from <= t <= t_to]
    off = pose(removed.sim_time + 0.1, returned.sim_time - 0.1)
    assert off and all(r.penalized and abs(r.y) > 2700.0 for _, r in off)
    assert max(r.x for _, r in off) - min(r.x for _, r in off) < 5.0
    back = pose(returned.sim_time + 0.02, returned.sim_time + 0.9)
    assert back and not back[0][1].penalized and abs(abs(back[0][1].y) - 2000.0) < 60.0 and back[0][1].x < 0.0
    walked = max(abs(r.x - back[0][1].x) + abs(r.y - back[0][1].y) for _, r in back)
    assert walked > 30.0  # released: it walks again
    # spl referee-log lists the same decisions: the call with its evidence, the removal, the return
    log = spl("referee-log", s["logs"]["field"])
    assert log.returncode == 0, log.stderr
    lines = log.stdout.splitlines()
    assert any("blue-2 illegal_defender" in ln and "own penalty area" in ln for ln in lines)
    assert any("blue-2 carried off (illegal_defender)" in ln for ln in lines)
    assert any("blue-2 back in at" in ln for ln in lines)
    as_json = [json.loads(ln) for ln in spl("referee-log", s["logs"]["field"], "--json", "--kind", "penalty").stdout.splitlines()]
    assert as_json and all(e["kind"] == "penalty" for e in as_json)
    assert any(e["team"] == "blue" and e["player"] == 2 and e["penalty"] == "illegal_defender" for e in as_json)


def test_a_match_follows_an_external_gamecontroller(tmp_path):
    data_port, return_port, zport = free_port(), free_port(), free_port(socket.SOCK_STREAM)
    cfg = referee_config(tmp_path, "[penalty]\nremoval_seconds = 5.0\n")
    watch = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    watch.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    watch.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    watch.bind(("0.0.0.0", data_port))
    watch.settimeout(1.0)
    match = subprocess.Popen([sys.executable, "-m", "tools.cli", "match", "--json", "--seed", "4", "--out", str(tmp_path), *FAST,
                              "--agents", "blue-4,red-4", "--halves", "1", "--external-gc", "--udp-port", str(data_port),
                              "--udp-return-port", str(return_port), "--match-id", "follower"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # the GameController starts when every robot of the match is there, as on a real field
    log = tmp_path / "follower" / "field-server.log"
    deadline = time.monotonic() + 120
    while not (log.exists() and "waiting for GameController packets" in log.read_text()):
        assert time.monotonic() < deadline and match.poll() is None, "the match did not come up"
        time.sleep(0.2)
    gc = subprocess.Popen([sys.executable, "-m", "tools.cli", "gamecontroller", "--match-id", "extgc", "--out", str(tmp_path),
                           "--wall-clock", "--udp", "--udp-port", str(data_port), "--udp-return-port", str(return_port),
                           "--listen", f"tcp/127.0.0.1:{zport}", "--half-seconds", "22", "--halves", "1", "--ready-seconds", "3",
                           "--set-seconds", "1", "--referee-config", cfg],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    steps = []
    try:
        playing_seen = 0
        last = None
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and gc.poll() is None:
            try:
                v = struct.unpack(V18, watch.recvfrom(2048)[0])
            except socket.timeout:
                continue
            state = v[7]
            if state == 3 and last != 3:
                playing_seen += 1
                time.sleep(1.0)
                if playing_seen == 1:
                    r = spl("gc", "--match-id", "extgc", "--out", str(tmp_path), "goal", "blue", timeout=30)
                else:
                    r = spl("gc", "--match-id", "extgc", "--out", str(tmp_path), "penalize", "red", "4", "pushing", timeout=30)
                assert r.returncode == 0, r.stderr
                steps.append(r.stdout.strip())
            last = state
        out, err = match.communicate(timeout=240)
        assert match.returncode == 0, err
        assert gc.wait(timeout=30) == 0
    finally:
        for p in (match, gc):
            if p.poll() is None:
                p.kill()
        watch.close()
    assert len(steps) == 2
    s = json.loads(out)
    assert s["external_gc"] and s["game_over"] and s["score"] == {"blue": 1, "red": 0}
    assert "gamecontroller" not in s["logs"]
    assert s["agents"]["red-4"]["penalties"] == {"player_pushing": 1}
    assert s["external_gc_packets"]["accepted"] > 20 and s["external_gc_packets"]["rejected"] == {}
    field = s["logs"]["field"]
    states = [gs.state for _, gs in read_records(field, "game_state")]
    assert states == ["initial", "ready", "set", "playing", "ready", "set", "playing", "finished"]
    kinds = [pc.kind for _, pc in read_records(field, "placements")]
    assert kinds.count("kickoff_positions") == 2 and "ball" in kinds
    referee = [ev for _, ev in read_records(field, "referee")]
    removed = [ev for ev in referee if ev.kind == "robot_removed"]
    returned = [ev for ev in referee if ev.kind == "robot_returned"]
    assert [(e.team, e.player, e.penalty) for e in removed] == [("red", 4, "player_pushing")]
    assert [(e.team, e.player) for e in returned] == [("red", 4)]
    # the robots answered the GameController on its return port
    gcs = json.loads((tmp_path / "extgc" / "gamecontroller.summary.json").read_text())
    assert gcs["status_packets"].get("udp:1-4", 0) > 5 and gcs["status_packets"].get("udp:2-4", 0) > 5
    assert gcs["score"] == {"blue": 1, "red": 0}
