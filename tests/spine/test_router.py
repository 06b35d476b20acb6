"""A secure match across "machines": `spl router` on a TLS endpoint, each process started on its own
with its credentials file (as on separate hosts), and a rogue that lacks the root certificate."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from spl.bus import free_port
from spl.security import Credentials

pytestmark = [pytest.mark.match, pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl to make certificates")]


def certificates(folder: Path) -> dict[str, Path]:
    """A root authority and a certificate for this host (localhost, 127.0.0.1) signed by it."""
    def openssl(*args):
        subprocess.run(["openssl", *args], check=True, capture_output=True, cwd=folder)

    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=spl test root")
    openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "host.key", "-out", "host.csr", "-subj", "/CN=localhost")
    (folder / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    openssl("x509", "-req", "-in", "host.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out", "host.pem", "-days", "2",
            "-extfile", "ext.cnf")
    return {"ca": folder / "ca.pem", "cert": folder / "host.pem", "key": folder / "host.key"}


def spl(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "tools.cli", *args], **kw)


def test_a_match_through_a_tls_router_with_processes_started_one_by_one(tmp_path):
    certs = certificates(tmp_path)
    endpoint = f"tls/localhost:{free_port()}"
    out = tmp_path / "runs"
    router = spl("router", "--match-id", "tls1", "--agents", "blue-4", "--listen", endpoint, "--tls-certificate", str(certs["cert"]),
                 "--tls-private-key", str(certs["key"]), "--tls-root-ca", str(certs["ca"]), "--out", str(out),
                 stdout=subprocess.PIPE, text=True)
    try:
        lines = [router.stdout.readline() for _ in range(4)]
        assert lines[0].startswith(f"spl router: match tls1 routed on {endpoint}")
        secure = out / "tls1" / "secure"
        assert json.loads((secure / "blue-4.json").read_text())["root_ca"] == str(certs["ca"])
        common = ["--match-id", "tls1", "--out", str(out), "--connect", endpoint]
        procs = [spl("field-server", *common, "--agents", "blue-4", "--credentials", str(secure / "field-server.json")),
                 spl("gamecontroller", *common, "--half-seconds", "3", "--halves", "1", "--ready-seconds", "1",
                     "--credentials", str(secure / "gamecontroller.json")),
                 spl("agent", *common, "--team", "blue", "--player", "4", "--teammates", "4", "--perception", "oracle",
                     "--world-model", "simple", "--credentials", str(secure / "blue-4.json"))]
        # a rogue with a real password but without the root certificate cannot even complete the TLS handshake
        no_ca = tmp_path / "no-ca.json"
        no_ca.write_text(json.dumps({k: v for k, v in dataclasses.asdict(Credentials.load(str(secure / "blue-4.json"))).items() if k != "root_ca"}))
        report = tmp_path / "rogue.json"
        subprocess.run([sys.executable, str(Path(__file__).with_name("rogue.py")), "--match-id", "tls1", "--connect", endpoint,
                        "--credentials", str(no_ca), "--seconds", "1", "--report", str(report)], check=True, timeout=60)
        r = json.loads(report.read_text())
        assert not r["joined"] and "cannot open the Zenoh session" in r["error"]
        codes = [p.wait(timeout=300) for p in procs]
        assert codes == [0, 0, 0]
        field = json.loads((out / "tls1" / "field.summary.json").read_text())
        assert field["status"] == "finished" and field["game_over"] and field["frames_answered"]["blue-4"] == field["ticks"]
    finally:
        router.terminate()
        router.wait(timeout=30)


def wait_for(path: Path, text: str, proc, timeout=60.0) -> str:
    deadline = time.monotonic() + timeout
    while text not in (path.read_text() if path.exists() else ""):
        assert proc.poll() is None and time.monotonic() < deadline, path.read_text() if path.exists() else "no output"
        time.sleep(0.1)
    return path.read_text()


def rogue(tmp_path, name, match_id, endpoint, credentials) -> dict:
    report = tmp_path / f"rogue-{name}.json"
    subprocess.run([sys.executable, str(Path(__file__).with_name("rogue.py")), "--match-id", match_id, "--connect", endpoint,
                    "--credentials", str(credentials), "--seconds", "0.5", "--report", str(report)], check=True, timeout=60)
    return json.loads(report.read_text())


def test_the_router_makes_the_match_certificates_and_moves_tcp_to_tls(tmp_path):
    from spl.security import make_tls

    port = free_port()
    out = tmp_path / "runs"
    err = tmp_path / "router.stderr"
    with open(err, "w") as fh:
        router = spl("router", "--match-id", "r2", "--agents", "blue-4", "--listen", f"tcp/127.0.0.1:{port}", "--out", str(out),
                     stdout=subprocess.PIPE, stderr=fh, text=True)
    try:
        assert router.stdout.readline().startswith(f"spl router: match r2 routed on tls/127.0.0.1:{port} (mutual TLS")
        assert f"listening on tcp/127.0.0.1:{port} -> tls/127.0.0.1:{port}" in err.read_text()
        secure = out / "r2" / "secure"
        # the files of secure/ are named from there: the folder works wherever it is copied
        assert json.loads((secure / "blue-4.json").read_text())["certificate"] == "tls/agent-blue-4.pem"
        mine = dataclasses.asdict(Credentials.load(str(secure / "blue-4.json")))
        assert mine["root_ca"] == str(secure / "tls" / "ca.pem") and mine["private_key"] == str(secure / "tls" / "agent-blue-4.key")
        endpoint = f"tls/127.0.0.1:{port}"
        # its own credentials: in
        assert rogue(tmp_path, "own", "r2", endpoint, secure / "blue-4.json")["joined"]
        # the same password with a certificate (same common name) of another authority: the TLS handshake fails
        other = make_tls(str(tmp_path / "other"), ["127.0.0.1"], ["agent-blue-4"])["clients"]["agent-blue-4"]
        foreign = tmp_path / "foreign.json"
        foreign.write_text(json.dumps({**mine, **other}))
        r = rogue(tmp_path, "foreign", "r2", endpoint, foreign)
        assert not r["joined"] and "cannot open the Zenoh session" in r["error"]
        # the plain TCP port is gone: only tls/ is there
        assert not rogue(tmp_path, "plain", "r2", f"tcp/127.0.0.1:{port}", secure / "blue-4.json")["joined"]
    finally:
        router.terminate()
        router.wait(timeout=30)


def test_a_field_server_asked_to_listen_beyond_loopback_turns_secure_mode_on(tmp_path):
    port = free_port()
    out = tmp_path / "runs"
    err = tmp_path / "field.stderr"
    common = ["--match-id", "fs1", "--out", str(out)]
    with open(err, "w") as fh:
        field = spl("field-server", *common, "--agents", "blue-4", "--listen", f"tcp/0.0.0.0:{port}", stderr=fh)
    procs = [field]
    try:
        text = wait_for(err, "secure mode on", field)
        line = next(ln for ln in text.splitlines() if "secure mode on" in ln)
        assert line == (f"spl field-server: tcp/0.0.0.0:{port} is beyond loopback: secure mode on; this process runs the match's router on "
                        f"tls/0.0.0.0:{port} (mutual TLS, access control); the others join with --connect tls/0.0.0.0:{port} "
                        f"--credentials {out / 'fs1' / 'secure'}/<process>.json")
        secure = out / "fs1" / "secure"
        endpoint = f"tls/127.0.0.1:{port}"
        deadline = time.monotonic() + 30
        while not (secure / "blue-4.json").exists():
            assert time.monotonic() < deadline
            time.sleep(0.1)
        # nothing listens in the clear, and a process without its certificate cannot join
        assert not rogue(tmp_path, "plain", "fs1", f"tcp/127.0.0.1:{port}", secure / "blue-4.json")["joined"]
        no_cert = tmp_path / "no-cert.json"
        no_cert.write_text(json.dumps({k: v for k, v in dataclasses.asdict(Credentials.load(str(secure / "blue-4.json"))).items()
                                       if k not in ("certificate", "private_key")}))
        r = rogue(tmp_path, "no-cert", "fs1", endpoint, no_cert)
        assert not r["joined"] and "cannot open the Zenoh session" in r["error"]
        procs += [spl("gamecontroller", *common, "--connect", endpoint, "--half-seconds", "3", "--halves", "1", "--ready-seconds", "1",
                      "--credentials", str(secure / "gamecontroller.json")),
                  spl("agent", *common, "--connect", endpoint, "--team", "blue", "--player", "4", "--teammates", "4", "--perception", "oracle",
                      "--world-model", "simple", "--credentials", str(secure / "blue-4.json"))]
        assert [p.wait(timeout=300) for p in procs] == [0, 0, 0]
        summary = json.loads((out / "fs1" / "field.summary.json").read_text())
        assert summary["status"] == "finished" and summary["game_over"] and summary["frames_answered"]["blue-4"] == summary["ticks"]
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                p.wait(timeout=30)
