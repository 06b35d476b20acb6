"""A match across network hosts (namespaces on a private bridge), real team-link faults, and nothing
left behind: `spl hosts`, `spl match --hosts`, `--net-loss`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from tools import hosts
from teamcomm.linkstats import link_statistics
from tools.matches import run_match

NOT_HERE = hosts.missing_requirement()
NO_NFT = hosts.missing_requirement(need_nft=True)
needs_hosts = pytest.mark.skipif(bool(NOT_HERE), reason=f"spl hosts {NOT_HERE}")
needs_nft = pytest.mark.skipif(bool(NO_NFT), reason=f"spl match --net-loss {NO_NFT}")
SHORT = dict(half_seconds=4, halves=1, ready_seconds=1, perception="oracle", world_model="simple")


def spl(*args, **kw):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, timeout=120, **kw)


def in_ns(ns: str, code: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", "netns", "exec", ns, sys.executable, "-c", code], capture_output=True, text=True, timeout=30)


def processes_naming(text: str) -> list[int]:
    """Processes whose command line contains `text` (this test's own excepted)."""
    out = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if text.encode() in fh.read() and int(pid) != os.getpid():
                    out.append(int(pid))
        except OSError:
            pass
    return out


def assert_nothing_left(set_name: str, match_id: str) -> None:
    """No namespace, state file or process of the run remains (the veths, the bridge and the
    nftables tables lived only inside its namespaces)."""
    left = [n for n in hosts.namespaces() if n.startswith(set_name + "-")]
    assert left == [], f"namespaces left behind: {left}"
    assert not os.path.exists(os.path.join(hosts.STATE_DIR, f"{set_name}.json"))
    assert processes_naming(match_id) == []
    veths = subprocess.run(["ip", "-o", "link", "show", "type", "veth"], capture_output=True, text=True).stdout
    assert not [v for v in ("v-field", "v-blue", "v-red") if v in veths]  # nothing in the machine's own network


# ---- plans (no root needed) ----------------------------------------------------------------------

def test_the_default_plan_and_plan_files(tmp_path):
    plan = hosts.default_plan()
    assert [(h.name, h.address) for h in plan.hosts] == [("field", "10.77.0.1"), ("blue", "10.77.0.2"), ("red", "10.77.0.3")]
    assert plan.host_of("red-3").name == "red" and plan.host_of("gamecontroller").name == "field"
    f = tmp_path / "plan.toml"
    f.write_text('subnet = "192.168.50.0/24"\n[hosts.server]\nprocesses = ["field-server", "gamecontroller"]\n'
                 '[hosts.a]\nprocesses = ["blue-1", "blue-2"]\naddress = "192.168.50.20"\n[hosts.b]\nprocesses = ["blue-3", "blue-4"]\n')
    p = hosts.load_plan(str(f))
    assert [(h.name, h.address) for h in p.hosts] == [("server", "192.168.50.1"), ("a", "192.168.50.20"), ("b", "192.168.50.2")]
    with pytest.raises(ValueError, match="puts red-1 on no host"):
        hosts.MatchHosts(p, ["blue-1", "red-1"])
    bad = {
        'subnet = "8.8.8.0/24"\n[hosts.x]\nprocesses = ["field-server", "gamecontroller"]\n': "not a private IPv4 range",
        '[hosts.x]\nprocesses = ["field-server", "gamecontroller", "blue-9"]\n': "unknown process 'blue-9'",
        '[hosts.x]\nprocesses = ["field-server", "gamecontroller", "blue-1"]\n[hosts.y]\nprocesses = ["blue-1"]\n': "blue-1 is placed on two hosts",
        '[hosts.x]\nprocesses = ["field-server"]\n': "no host runs the gamecontroller",
        '[hosts.Lan]\nprocesses = ["field-server", "gamecontroller"]\n': "host name 'Lan'",
        '[hosts.x]\nprocesses = ["field-server", "gamecontroller"]\naddress = "10.77.1.1"\n': "not a host address of the subnet",
        '[hosts.x\n': "not valid TOML",
    }
    for text, why in bad.items():
        f.write_text(text)
        with pytest.raises(ValueError, match=why):
            hosts.load_plan(str(f))


def test_network_faults_need_hosts_and_realtime():
    r = spl("match", "--net-loss", "0.3")
    assert r.returncode == 2 and "add --hosts default" in r.stderr and "Traceback" not in r.stderr
    r = spl("match", "--hosts", "default", "--net-loss", "0.3")
    assert r.returncode == 2 and "need --mode realtime" in r.stderr
    r = spl("match", "--hosts", "default", "--mode", "realtime", "--net-loss", "1.5")
    assert r.returncode == 2 and "probability" in r.stderr
    r = spl("match", "--hosts", "nowhere.toml")
    assert r.returncode == 2 and ("cannot read the hosts plan nowhere.toml" in r.stderr or "needs root" in r.stderr)


def test_spl_hosts_refuses_without_root(monkeypatch, capsys):
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    for action in ("up", "down", "status"):
        assert hosts.command([action]) == 2
        err = capsys.readouterr().err
        assert err == "spl hosts: error: needs root (it creates network namespaces)\n"


def test_a_process_that_reaches_nobody_says_what_it_misses(tmp_path):
    from spl.bus import free_port

    endpoint = f"tcp/127.0.0.1:{free_port()}"  # nothing listens there
    p = subprocess.Popen([sys.executable, "-m", "tools.cli", "gamecontroller", "--match-id", "lonely", "--out", str(tmp_path),
                          "--connect", endpoint], stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        line = p.stderr.readline()
        assert time.monotonic() - t0 < 15
        assert "still no field-server" in line and endpoint in line and "no router and no peer" in line, line
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=30)


def test_a_team_link_accepts_only_teammates_with_their_password(tmp_path):
    """Zenoh's user-password handshake on the UDP team link: the team's table decides who may connect."""
    from spl.bus import free_port, open_team_link
    from spl.security import TeamLinkCredentials, write_team_link_credentials

    paths = write_team_link_credentials(str(tmp_path), ["blue-1", "blue-2", "red-1"])
    assert set(paths) == {"blue-1", "blue-2", "red-1"}
    me = TeamLinkCredentials.load(paths["blue-1"])
    assert "agent-red-1" not in open(me.dictionary_file).read()  # the other team's passwords are not in blue's table
    listen = f"udp/127.0.0.1:{free_port()}"
    receiver = open_team_link(listen, [], credentials=me)
    got: list[str] = []
    sub = receiver.declare_subscriber("t/*", lambda s: got.append(s.payload.to_bytes().decode()))
    wrong = TeamLinkCredentials(me.user.replace("1", "2"), "not-the-password", me.dictionary_file)
    try:
        for who, cred in (("mate", TeamLinkCredentials.load(paths["blue-2"])), ("other-team", TeamLinkCredentials.load(paths["red-1"])),
                          ("wrong-password", wrong), ("no-password", None)):
            sender = open_team_link(f"udp/127.0.0.1:{free_port()}", [listen], credentials=cred)
            pub = sender.declare_publisher(f"t/{who}", express=True)
            time.sleep(1.0)
            for _ in range(5):
                pub.put(who.encode())
                time.sleep(0.02)
            time.sleep(0.3)
            sender.close()
    finally:
        sub.undeclare()
        receiver.close()
    assert set(got) == {"mate"} and len(got) == 5


# ---- hosts (root) --------------------------------------------------------------------------------

@needs_hosts
def test_hosts_up_joins_the_namespaces_and_down_removes_them():
    name = f"spl-t{os.getpid()}"
    made = hosts.up(hosts.default_plan(), name, owner=os.getpid())
    try:
        assert set(made) == {f"{name}-{h}" for h in ("lan", "field", "blue", "red")} and set(made) <= set(hosts.namespaces())
        addr = in_ns(f"{name}-blue", "import socket; s=socket.socket(); s.connect(('10.77.0.1', 1))")
        assert "ConnectionRefused" in addr.stderr  # the field host answered (a refusal), across the bridge
        got = in_ns(f"{name}-red", "import subprocess,json; print(subprocess.run(['ip','-j','addr','show','eth0'],capture_output=True,text=True).stdout)")
        assert json.loads(got.stdout)[0]["addr_info"][0]["local"] == "10.77.0.3"
        me = next(s for s in hosts.status() if s["set"] == name)
        assert me["owner_alive"] and [h["address"] for h in me["hosts"]] == ["10.77.0.1", "10.77.0.2", "10.77.0.3"]
        with pytest.raises(hosts.HostsError, match="exists already"):
            hosts.up(hosts.default_plan(), name)
    finally:
        hosts.down(name)
    assert [n for n in hosts.namespaces() if n.startswith(name + "-")] == []
    assert name not in hosts.leftovers()


@needs_hosts
def test_spl_hosts_down_removes_what_a_killed_run_left():
    name = f"spl-k{os.getpid()}"
    owner = subprocess.Popen([sys.executable, "-c", f"import os, time\nfrom tools import hosts\nhosts.up(hosts.default_plan(), {name!r}, owner=os.getpid())\n"
                              "print('up', flush=True)\ntime.sleep(600)"], stdout=subprocess.PIPE, text=True)
    assert owner.stdout.readline().strip() == "up"
    stray = subprocess.Popen(["ip", "netns", "exec", f"{name}-blue", sys.executable, "-c", "import time; time.sleep(600)"])
    time.sleep(0.5)
    assert stray.pid in hosts.namespace_pids(f"{name}-blue")
    owner.send_signal(signal.SIGKILL)
    owner.wait()
    assert name in hosts.leftovers()
    r = spl("hosts", "down")
    assert r.returncode == 0 and f"{name}-blue" in r.stdout
    assert stray.wait(timeout=10) != 0  # stopped by spl hosts down
    assert [n for n in hosts.namespaces() if n.startswith(name + "-")] == []
    assert name not in hosts.leftovers()


@needs_hosts
@pytest.mark.match
def test_a_match_across_three_hosts_is_the_loopback_match(tmp_path):
    across = run_match(seed=4, hosts="default", out=str(tmp_path), **SHORT)
    assert_nothing_left(across.summary["hosts"]["set"], across.summary["match_id"])
    here = run_match(seed=4, out=str(tmp_path), **SHORT)
    assert across.game_over and not across.summary["failures"]
    assert set(across.summary) == set(here.summary)
    assert across.summary["hosts"]["router"] == "tls/10.77.0.1:7447" and across.summary["secure"]
    with open(os.path.join(across.run_dir, "secure", "blue-1.json")) as fh:  # mutual TLS: its own certificate
        assert {"certificate", "private_key", "root_ca"} <= set(json.load(fh))
    assert {a: h["address"] for a, h in across.summary["hosts"]["plan"]["hosts"].items()} == {"field": "10.77.0.1", "blue": "10.77.0.2", "red": "10.77.0.3"}
    # lockstep: the same seed plays the same match, whichever network carries it
    assert across.ball_trajectory_sha256 == here.ball_trajectory_sha256
    assert all(a["teamcomm"]["delivered"] > 0 and a["teamcomm"]["dropped"] == 0 for a in across.summary["agents"].values())


@needs_nft
@pytest.mark.match
def test_thirty_percent_network_drop_delivers_seventy_percent(tmp_path):
    # a token bucket far above the team's traffic: it shapes the team packets and loses none of them
    m = run_match(seed=6, hosts="default", mode="realtime", net_loss=0.3, net_rate=2000, out=str(tmp_path), **dict(SHORT, half_seconds=12))
    assert_nothing_left(m.summary["hosts"]["set"], m.summary["match_id"])
    assert m.game_over
    h = m.summary["hosts"]
    assert h["team_link"] == "udp" and h["faults_from_sim_time"] > 0
    assert all(os.path.exists(os.path.join(m.run_dir, "secure", f"teamlink-{t}.txt")) for t in ("blue", "red"))  # authenticated links
    assert set(h["nft"]) == {"blue", "red"} and all(c["dropped"] > 0 for c in h["nft"].values())  # only the team hosts
    # teammates share a host: their packets go through its loopback's bucket, none through eth0's (the router's link)
    assert all(c["tbf_lo"]["packets"] > 0.9 * c["passed"] and c["tbf_lo"]["dropped"] == 0 and c["tbf_eth0"]["packets"] == 0
               for c in h["nft"].values()), h["nft"]
    stats = link_statistics(m.run_dir, list(m.summary["agents"]), after=h["faults_from_sim_time"])
    assert stats["links"] == 24 and stats["messages"] > 800
    assert abs(stats["delivery_ratio"] - 0.7) <= 0.05, stats
    assert set(stats["drop_reasons"]) == {"not_received"}  # the network lost them, not the radio
    # the field server's channel is not impaired: every robot kept answering its frames
    assert all(a["frames"] > 0.8 * m.summary["agents"]["blue-1"]["frames"] for a in m.summary["agents"].values())


@needs_hosts
@pytest.mark.match
def test_ctrl_c_tears_the_hosts_down(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "tools.cli", "match", "--hosts", "default", "--seed", "2", "--half-seconds", "60",
                          "--perception", "oracle", "--world-model", "simple", "--out", str(tmp_path), "--match-id", "hosts-int"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        for line in p.stderr:
            lines.append(line.rstrip("\n"))
            if "kick-off" in line:
                break
        # it listens beyond loopback: secure mode on by itself, said in one line
        assert lines[0] == "spl match: --hosts listens beyond loopback (tls/10.77.0.1:7447): secure mode on (mutual TLS, access control)"
        assert len([n for n in hosts.namespaces() if n.startswith(f"spl-m{p.pid}-")]) == 4
        # keep reading what it says while it tears down: a full pipe would block its writes
        drain = threading.Thread(target=lambda: lines.extend(line.rstrip("\n") for line in p.stderr), daemon=True)
        drain.start()
        p.send_signal(signal.SIGINT)
        try:
            code = p.wait(timeout=90)
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGUSR2)  # every thread's stack on stderr: where the teardown waits
            time.sleep(3.0)
            raise AssertionError("the launcher did not stop within 90 s of Ctrl-C:\n" + "\n".join(lines[-200:])) from None
        assert code == 130, lines[-20:]
    finally:
        if p.poll() is None:
            p.kill()
    assert_nothing_left(f"spl-m{p.pid}", "hosts-int")
