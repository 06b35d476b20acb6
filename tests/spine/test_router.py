"""A secure match across "machines": `spl router` on a TLS endpoint, each process started on its own
with its credentials file (as on separate hosts), and a rogue that lacks the root certificate."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from spl.bus import free_port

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
        no_ca.write_text(json.dumps({k: v for k, v in json.loads((secure / "blue-4.json").read_text()).items() if k != "root_ca"}))
        report = tmp_path / "rogue.json"
        subprocess.run([sys.executable, str(Path(__file__).with_name("rogue.py")), "--match-id", "tls1", "--connect", endpoint,
                        "--credentials", str(no_ca), "--seconds", "1", "--report", str(report)], check=True, timeout=60)
        assert not json.loads(report.read_text())["joined"]
        codes = [p.wait(timeout=300) for p in procs]
        assert codes == [0, 0, 0]
        field = json.loads((out / "tls1" / "field.summary.json").read_text())
        assert field["status"] == "finished" and field["game_over"] and field["frames_answered"]["blue-4"] == field["ticks"]
    finally:
        router.terminate()
        router.wait(timeout=30)
