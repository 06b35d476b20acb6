"""Rogue processes against a running match (`rogue.py`: forged game state, forged team message,
forged commands, truth subscription, control/stop), in secure mode and without it.

Secure mode (mutual TLS): a rogue without credentials, with a wrong password, without a client
certificate or with one the match's authority did not sign cannot join; one with another
process's password and its own certificate joins but matches no access-control subject (it hears
nothing, nothing it sends arrives); one with an agent's credentials (an insider) gets none of its forgeries delivered, hears only what that
agent may hear, and cannot stop the match; one with the game controller's hears no truth, and
the game states it may publish are refused by the agents' plausibility checks.
Plain mode (what happens without it): anyone reaching the loopback port joins and hears
everything, including the truth; the receivers' plausibility checks refuse the forged game state,
the forged team message and the NaN command (counted in each summary), but a plausible forged
command can still be obeyed and `control/stop` ends the match (reported as not finished).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from logs.reader import read_records
from spl.bus import free_port
from spl.security import Credentials, make_tls

pytestmark = pytest.mark.match

ROGUE = str(Path(__file__).with_name("rogue.py"))
AGENTS = "blue-4,blue-2,red-1"


def start_match(tmp_path, match_id, port, secure):
    cmd = [sys.executable, "-m", "tools.cli", "match", "--seed", "5", "--perception", "oracle", "--world-model", "simple",
           "--halves", "1", "--half-seconds", "12", "--ready-seconds", "1", "--agents", AGENTS, "--json",
           "--out", str(tmp_path), "--match-id", match_id, "--port", str(port), *(["--secure"] if secure else [])]
    err = open(tmp_path / f"{match_id}.stderr", "w")
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
    deadline = time.monotonic() + 180
    while "t=" not in (tmp_path / f"{match_id}.stderr").read_text():
        assert p.poll() is None and time.monotonic() < deadline, (tmp_path / f"{match_id}.stderr").read_text()
        time.sleep(0.2)
    return p


def rogue(tmp_path, match_id, port, name, credentials=None, seconds=4.0, stop=False, scheme="tcp"):
    report = tmp_path / f"rogue-{name}.json"
    cmd = [sys.executable, ROGUE, "--match-id", match_id, "--connect", f"{scheme}/127.0.0.1:{port}", "--seconds", str(seconds),
           "--report", str(report), *(["--credentials", str(credentials)] if credentials else []), *(["--stop"] if stop else [])]
    return subprocess.Popen(cmd), report


def finish(p):
    out, _ = p.communicate(timeout=300)
    return p.returncode, json.loads(out)


def test_rogues_are_refused_by_a_secure_match(tmp_path):
    port = free_port()
    match = start_match(tmp_path, "sec", port, secure=True)
    secure = tmp_path / "sec" / "secure"
    blue2 = dataclasses.asdict(Credentials.load(str(secure / "blue-2.json")))  # its files by their full paths
    red1 = dataclasses.asdict(Credentials.load(str(secure / "red-1.json")))

    def forged(name, **changes):
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({k: v for k, v in {**blue2, **changes}.items() if v}))
        return path

    # a certificate with blue-2's common name, signed by an authority that is not the match's
    other = make_tls(str(tmp_path / "other-ca"), ["127.0.0.1"], ["agent-blue-2"])["clients"]["agent-blue-2"]
    cases = {"anonymous": None,
             "wrong-password": forged("wrong-password", password="not-the-password"),
             "no-certificate": forged("no-certificate", certificate=None, private_key=None),
             "foreign-certificate": forged("foreign-certificate", **other),
             # red-1's own certificate with blue-2's user and password: another process's password
             "stolen-password": forged("stolen-password", certificate=red1["certificate"], private_key=red1["private_key"]),
             "insider": secure / "blue-2.json",
             "controller": secure / "gamecontroller.json"}
    rogues = [rogue(tmp_path, "sec", port, name, credentials=c, stop=name in ("insider", "stolen-password"), scheme="tls")
              for name, c in cases.items()]
    # the manual referee joins with its own credentials (found in the run folder by `spl gc`) and is
    # answered; an agent's credentials are not allowed to ask the game controller
    gc = [sys.executable, "-m", "tools.cli", "gc", "--match-id", "sec", "--out", str(tmp_path), "--timeout", "3"]
    referee = subprocess.run([*gc, "unpenalize", "blue", "2"], capture_output=True, text=True, timeout=60)
    as_agent = subprocess.run([*gc, "--credentials", str(secure / "blue-4.json"), "unpenalize", "blue", "2"],
                              capture_output=True, text=True, timeout=60)
    for p, _ in rogues:
        p.wait(timeout=120)
    code, s = finish(match)
    reports = {name: json.loads(path.read_text()) for (_, path), name in zip(rogues, cases)}
    assert "no game controller answered" not in referee.stderr and (referee.stdout + referee.stderr).strip(), referee.stderr
    assert as_agent.returncode == 1 and "no game controller answered" in as_agent.stderr
    # no credentials: no TLS link; a wrong password, no client certificate, or one the match's
    # authority did not sign: the router refuses the handshake, no session at all
    assert not reports["anonymous"]["joined"] and reports["anonymous"]["error"] == "connected to nobody"
    for name in ("wrong-password", "no-certificate", "foreign-certificate"):
        assert not reports[name]["joined"] and "cannot open the Zenoh session" in reports[name]["error"], (name, reports[name])
    # another process's password with one's own certificate: the handshakes pass (each alone is
    # valid) but no access-control subject is that user with that certificate: deny by default,
    # it hears nothing and nothing it sends (control/stop included) is delivered
    stolen = reports["stolen-password"]
    assert stolen["joined"] and not any(stolen["heard"].values()), stolen
    # an agent's credentials: it hears only what that agent may hear (the truth is its read-only grant) ...
    insider = reports["insider"]
    assert insider["joined"] and insider["heard"]["red_sensors"] == 0 and insider["heard"]["truth"] > 0
    # ... and none of its forgeries (team message as blue-4, commands for red-1, control/stop) arrives
    assert code == 0 and s["game_over"] and s["secure"], s["reason"]
    assert s["rejected"]["field-server"] == 0 and s["rejected"]["gamecontroller"] == 0
    run = Path(s["logs"]["field"]).parent
    refused = {n: json.loads((run / f"{n}.summary.json").read_text())["rejected"]["by_key"] for n in AGENTS.split(",")}
    # the game controller's credentials do publish game states (the router cannot tell): the
    # agents' plausibility refused every forged "finished, blue 9:0", and that is all they refused
    assert all(set(keys) == {"spl/sec/gc/state"} for keys in refused.values()), refused
    states = [gs for _, gs in read_records(s["logs"]["red-1"], "GameState")]
    assert all(gs.team_info("blue").score < 9 for gs in states) and states[-1].state == "finished"
    # and those credentials do not open the truth
    assert reports["controller"]["joined"] and reports["controller"]["heard"]["truth"] == 0


def test_without_secure_mode_rogues_join_and_only_plausibility_stands_in_their_way(tmp_path):
    port = free_port()
    match = start_match(tmp_path, "plain", port, secure=False)
    p, report = rogue(tmp_path, "plain", port, "plain", seconds=4.0, stop=True)
    p.wait(timeout=120)
    code, s = finish(match)
    r = json.loads(report.read_text())
    # anyone on the machine joins and hears everything, the truth included
    assert r["joined"] and r["heard"]["truth"] > 0 and r["heard"]["red_sensors"] > 0
    # forged game states, the team message with sequence 2**32 - 1 and the NaN walks were refused and counted
    run = Path(s["logs"]["field"]).parent
    agent = {n: json.loads((run / f"{n}.summary.json").read_text())["rejected"]["by_key"] for n in ("blue-2", "red-1")}
    assert set(agent["red-1"][f"spl/plain/gc/state"]) <= {"jump", "implausible", "out_of_order"}
    assert agent["blue-2"]["spl/plain/team/blue/4"]["sequence_jump"] >= 1
    field = json.loads((run / "field.summary.json").read_text())["rejected"]["by_key"]
    assert field["spl/plain/sim/red/1/command"]["non_finite"] >= 1
    states = [gs for _, gs in read_records(s["logs"]["red-1"], "GameState")]
    assert all(gs.team_info("blue").score < 9 for gs in states)
    # but control/stop ends the match: reported as not finished, with the reason
    assert code == 1 and not s["game_over"]
    assert s["reason"] == "field-server: stopped: stopped by a control/stop request"
