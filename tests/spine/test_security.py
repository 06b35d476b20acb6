"""Secure mode's pieces without a match: the match's certificates, credentials files, the router's
endpoints and the access-control subjects (mutual TLS: user and certificate common name)."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from spl.bus import Keys
from spl.security import (CredentialsError, Credentials, access_control, certificate_addresses, local_endpoint, make_tls,
                          prepare_secure_match, tls_endpoints, user_of)

needs_openssl = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


def subject_of(pem: str) -> str:
    return subprocess.run(["openssl", "x509", "-in", pem, "-noout", "-subject", "-ext", "subjectAltName,extendedKeyUsage"],
                          capture_output=True, text=True, check=True).stdout


@needs_openssl
def test_the_match_authority_signs_the_router_and_one_certificate_per_process(tmp_path):
    processes = ["field-server", "gamecontroller", "blue-1", "red-4", "referee"]
    sm = prepare_secure_match(str(tmp_path), processes, ["127.0.0.1", "localhost"])
    tls = tmp_path / "secure" / "tls"
    ca = str(tls / "ca.pem")
    assert sm.router_tls == {"listen_certificate": str(tls / "router.pem"), "listen_private_key": str(tls / "router.key"),
                             "root_ca_certificate": ca, "enable_mtls": True}
    router = subject_of(str(tls / "router.pem"))
    assert "IP Address:127.0.0.1" in router and "DNS:localhost" in router and "TLS Web Server Authentication" in router
    for name in processes:
        c = Credentials.load(sm.credentials[name])
        assert c.user == user_of(name) and c.root_ca == ca
        assert f"CN = {c.user}" in subject_of(c.certificate) and "TLS Web Client Authentication" in subject_of(c.certificate)
        subprocess.run(["openssl", "verify", "-CAfile", ca, c.certificate], check=True, capture_output=True)
        assert (tls / c.private_key).stat().st_mode & 0o077 == 0  # keys: owner only
    # the router's own file has a password, no certificate (it is the listener)
    assert not Credentials.load(sm.credentials["router"]).certificate


@needs_openssl
def test_a_host_certificate_for_the_router_keeps_the_clients_certificates_from_the_match_authority(tmp_path):
    host = make_tls(str(tmp_path / "host"), ["127.0.0.1"])
    sm = prepare_secure_match(str(tmp_path / "run"), ["blue-1"], [],
                              certificate={"certificate": host["certificate"], "private_key": host["private_key"], "root_ca": host["root_ca"]})
    c = Credentials.load(sm.credentials["blue-1"])
    assert c.root_ca == host["root_ca"] and sm.router_tls["listen_certificate"] == host["certificate"]
    assert sm.router_tls["root_ca_certificate"] != host["root_ca"]  # clients are checked against the match's own authority
    subprocess.run(["openssl", "verify", "-CAfile", sm.router_tls["root_ca_certificate"], c.certificate], check=True, capture_output=True)


def test_credentials_files_name_a_certificate_and_its_key_together(tmp_path):
    cert = tmp_path / "c.pem"
    cert.write_text("x")
    half = tmp_path / "half.json"
    half.write_text(json.dumps({"user": "agent-blue-1", "password": "p", "certificate": str(cert)}))
    with pytest.raises(CredentialsError, match="without its private key"):
        Credentials.load(str(half))
    gone = tmp_path / "gone.json"
    gone.write_text(json.dumps({"user": "agent-blue-1", "password": "p", "certificate": str(cert), "private_key": str(tmp_path / "no.key")}))
    with pytest.raises(CredentialsError, match="which is not there"):
        Credentials.load(str(gone))


def test_the_router_listens_on_tls_only():
    assert tls_endpoints(["tcp/0.0.0.0:7447", "tls/127.0.0.1:7448"]) == (["tls/0.0.0.0:7447", "tls/127.0.0.1:7448"],
                                                                          ["tcp/0.0.0.0:7447 -> tls/0.0.0.0:7447"])
    for bad in ("udp/0.0.0.0:7447", "quic/10.0.0.1:7447"):
        with pytest.raises(ValueError, match="tls/ endpoints only"):
            tls_endpoints([bad])
    assert local_endpoint("tls/0.0.0.0:7447") == "tls/127.0.0.1:7447" and local_endpoint("tls/10.77.0.1:7447") == "tls/10.77.0.1:7447"


def test_the_router_certificate_names_every_address_of_a_wildcard_and_loopback():
    names = certificate_addresses(["tls/10.77.0.1:7447"], ["field.local"])
    assert names == ["10.77.0.1", "field.local", "127.0.0.1", "localhost"]
    assert "127.0.0.1" in certificate_addresses(["tls/0.0.0.0:7447"])


def test_each_subject_is_a_user_and_its_certificate_common_name():
    acl = access_control(Keys("m"), ["blue-1"])
    assert acl["default_permission"] == "deny"
    assert {s["id"]: (s["usernames"], s["cert_common_names"]) for s in acl["subjects"]}["agent-blue-1"] == (["agent-blue-1"], ["agent-blue-1"])
    assert all(set(s) == {"id", "usernames", "cert_common_names"} for s in acl["subjects"])
    assert all("cert_common_names" not in s for s in access_control(Keys("m"), ["blue-1"], certificates=False)["subjects"])


@needs_openssl
def test_a_process_files_work_wherever_they_are_copied(tmp_path):
    sm = prepare_secure_match(str(tmp_path / "run"), ["blue-1"], ["127.0.0.1"])
    there = tmp_path / "other-machine"
    (there / "tls").mkdir(parents=True)
    shutil.copy(sm.credentials["blue-1"], there)
    for name in ("agent-blue-1.pem", "agent-blue-1.key", "ca.pem"):
        shutil.copy(tmp_path / "run" / "secure" / "tls" / name, there / "tls")
    c = Credentials.load(str(there / "blue-1.json"))
    assert (c.certificate, c.private_key, c.root_ca) == tuple(str(there / "tls" / n) for n in ("agent-blue-1.pem", "agent-blue-1.key", "ca.pem"))
