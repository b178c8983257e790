"""Keystores and enclaves: SROS2's layout, certificates and signatures checked with the openssl CLI, the
permissions against the topic table, and the one-line errors."""

from __future__ import annotations

import datetime
import fnmatch
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from wingtunnel.errors import ConfigError
from wingtunnel.msgs import topics as tp
from wingtunnel.security.check import check_enclave
from wingtunnel.security.keystore import create_enclave, create_keystore, create_session_keystore, enclave_dir
from wingtunnel.security.policy import ENCLAVES

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")

NODES = ("plant_sim", "controller", "stopper")


@pytest.fixture(scope="module")
def keystore(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return create_session_keystore(tmp_path_factory.mktemp("ks") / "keystore")


def _openssl(*args: str) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(["openssl", *args], capture_output=True, timeout=30)


def test_layout_is_sros2s(keystore: Path) -> None:
    # the tree `ros2 security create_keystore` + `create_enclave` make (Jazzy): files and relative links
    links = {str(p.relative_to(keystore)): str(p.readlink()) for p in keystore.rglob("*") if p.is_symlink()}
    files = {str(p.relative_to(keystore)) for p in keystore.rglob("*") if p.is_file() and not p.is_symlink()}
    assert {"public/ca.cert.pem", "private/ca.key.pem", "enclaves/governance.xml",
            "enclaves/governance.p7s"} <= files
    assert links["public/identity_ca.cert.pem"] == "ca.cert.pem"
    assert links["public/permissions_ca.cert.pem"] == "ca.cert.pem"
    assert links["private/identity_ca.key.pem"] == "ca.key.pem"
    assert links["private/permissions_ca.key.pem"] == "ca.key.pem"
    for enclave in ENCLAVES:
        rel = "enclaves" + enclave
        assert {f"{rel}/{f}" for f in ("cert.pem", "key.pem", "permissions.xml", "permissions.p7s")} <= files
        assert links[f"{rel}/identity_ca.cert.pem"] == "../../../public/identity_ca.cert.pem"
        assert links[f"{rel}/permissions_ca.cert.pem"] == "../../../public/permissions_ca.cert.pem"
        assert links[f"{rel}/governance.p7s"] == "../../governance.p7s"
        assert (keystore / rel / "key.pem").stat().st_mode & 0o077 == 0
    assert (keystore / "private/ca.key.pem").stat().st_mode & 0o077 == 0


def test_openssl_verifies_certificates_and_signed_documents(keystore: Path) -> None:
    ca = str(keystore / "public/ca.cert.pem")
    for enclave in ENCLAVES:
        d = enclave_dir(keystore, enclave)
        r = _openssl("verify", "-CAfile", ca, str(d / "cert.pem"))
        assert r.returncode == 0, r.stderr
        subject = _openssl("x509", "-in", str(d / "cert.pem"), "-noout", "-subject", "-nameopt", "RFC2253")
        assert subject.stdout.decode().strip() == f"subject=CN={enclave}"
        text = _openssl("x509", "-in", str(d / "cert.pem"), "-noout", "-text").stdout.decode()
        assert "prime256v1" in text and "ecdsa-with-SHA256" in text
        r = _openssl("smime", "-verify", "-text", "-in", str(d / "permissions.p7s"), "-CAfile", ca)
        assert r.returncode == 0, r.stderr
        assert r.stdout.replace(b"\r\n", b"\n") == (d / "permissions.xml").read_bytes()
    r = _openssl("smime", "-verify", "-text", "-in", str(keystore / "enclaves/governance.p7s"), "-CAfile", ca)
    assert r.returncode == 0
    assert r.stdout.replace(b"\r\n", b"\n") == (keystore / "enclaves/governance.xml").read_bytes()


def _rules(keystore: Path, enclave: str) -> tuple[list[str], list[str], str]:
    root = ET.parse(enclave_dir(keystore, enclave) / "permissions.xml").getroot()
    grant = root.find("permissions/grant")
    assert grant is not None and grant.findtext("subject_name") == f"CN={enclave}"
    pub = [t.text or "" for t in grant.findall("allow_rule/publish/topics/topic")]
    sub = [t.text or "" for t in grant.findall("allow_rule/subscribe/topics/topic")]
    return pub, sub, grant.findtext("default") or ""


def _allowed(patterns: list[str], dds_name: str) -> bool:
    return any(fnmatch.fnmatchcase(dds_name, p) for p in patterns)  # DDS Security: fnmatch wildcards


def test_only_the_topic_tables_publisher_may_publish_each_session_topic(keystore: Path) -> None:
    names = [tp.laser_topic("tip_le"), tp.laser_topic("mid_te"),
             *(n for n in tp.TOPICS if n != tp.LASER_PATTERN)]
    for topic in names:
        publisher = tp.topic_spec(topic).publisher
        for enclave in ENCLAVES:
            pub, sub, default = _rules(keystore, enclave)
            assert default == "DENY"
            node = enclave.rsplit("/", 1)[1]
            may = node in NODES and publisher in (node, "*")
            assert _allowed(pub, "rt" + topic) is may, (enclave, topic)
    # the recorder and the live view read every session topic; the operator none
    for enclave in ("/wingtunnel/recorder", "/wingtunnel/live"):
        _, sub, _ = _rules(keystore, enclave)
        assert all(_allowed(sub, "rt" + t) for t in names)
    _, sub, _ = _rules(keystore, "/wingtunnel/operator")
    assert not any(_allowed(sub, "rt" + t) for t in names)


def test_each_node_may_subscribe_to_what_the_topic_table_says(keystore: Path) -> None:
    sensors = ("tip_le", "tip_te", "mid_le")
    for node in NODES:
        _, sub, _ = _rules(keystore, f"/wingtunnel/{node}")
        wanted = set(tp.subscribed_topics(node, sensors, sensors[:2]))
        for topic in wanted:
            assert _allowed(sub, "rt" + topic), (node, topic)
        others = {n for n in tp.TOPICS if n != tp.LASER_PATTERN and n != "/clock"} - wanted
        assert not any(_allowed(sub, "rt" + t) for t in others), node


def test_stopper_services_are_served_by_the_stopper_and_called_by_the_operator(keystore: Path) -> None:
    for service in tp.SERVICES:
        pub, sub, _ = _rules(keystore, "/wingtunnel/stopper")
        assert _allowed(sub, f"rq{service}Request") and _allowed(pub, f"rr{service}Reply")
        pub, sub, _ = _rules(keystore, "/wingtunnel/operator")
        assert _allowed(pub, f"rq{service}Request") and _allowed(sub, f"rr{service}Reply")
        for enclave in ("/wingtunnel/plant_sim", "/wingtunnel/controller", "/wingtunnel/recorder"):
            pub, _, _ = _rules(keystore, enclave)
            assert not _allowed(pub, f"rq{service}Request"), enclave


def test_check_passes_a_fresh_keystore_and_names_a_tampered_or_expired_file(keystore: Path,
                                                                             tmp_path: Path) -> None:
    for enclave in ENCLAVES:
        check_enclave(keystore, enclave)
    bad = tmp_path / "ks"
    shutil.copytree(keystore, bad, symlinks=True)
    p7s = enclave_dir(bad, "/wingtunnel/controller") / "permissions.p7s"
    p7s.write_bytes(p7s.read_bytes().replace(b"rt/wing/command", b"rt/wing/commanD"))
    with pytest.raises(ConfigError, match=r"controller/permissions\.p7s: S/MIME signature does not verify"):
        check_enclave(bad, "/wingtunnel/controller")
    create_enclave(bad, "/wingtunnel/stopper", valid_days=1.0)
    later = datetime.datetime.now(datetime.UTC) + datetime.timedelta(days=3)
    with pytest.raises(ConfigError, match=r"stopper/cert\.pem: certificate expired on "):
        check_enclave(bad, "/wingtunnel/stopper", now=later)
    (enclave_dir(bad, "/wingtunnel/plant_sim") / "key.pem").unlink()
    with pytest.raises(ConfigError, match=r"plant_sim/key\.pem: missing"):
        check_enclave(bad, "/wingtunnel/plant_sim")


def test_user_mistakes_are_one_line_errors(keystore: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="already exists"):
        create_keystore(keystore)
    with pytest.raises(ConfigError,
                       match=r"enclave '/wingtunnel/bogus': expected one of /wingtunnel/plant_sim"):
        create_enclave(keystore, "/wingtunnel/bogus")
    with pytest.raises(ConfigError, match="not a keystore"):
        create_enclave(tmp_path, "/wingtunnel/controller")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(ConfigError, match="not an empty directory"):
        create_keystore(tmp_path / "full")
    r = subprocess.run([sys.executable, "-m", "wingtunnel", "security", "create-enclave", str(keystore),
                        "/wingtunnel/nope"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("wingtunnel security: error: enclave '/wingtunnel/nope'")


def test_cli_makes_a_keystore_that_checks(tmp_path: Path) -> None:
    ks = tmp_path / "ks"
    for args in (["create-keystore", str(ks)], ["create-enclave", str(ks), "all"], ["check", str(ks)]):
        r = subprocess.run([sys.executable, "-m", "wingtunnel", "security", *args], capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 0, r.stderr
    assert r.stdout.count(": ok (") == len(ENCLAVES)


def test_governance_authenticates_controls_access_and_encrypts_data(keystore: Path) -> None:
    root = ET.parse(keystore / "enclaves/governance.xml").getroot()
    rule = root.find("domain_access_rules/domain_rule")
    assert rule is not None
    assert rule.findtext("allow_unauthenticated_participants") == "false"
    assert rule.findtext("enable_join_access_control") == "true"
    assert rule.findtext("discovery_protection_kind") == "ENCRYPT"
    assert rule.findtext("liveliness_protection_kind") == "ENCRYPT"
    assert rule.findtext("domains/id_range/min") == "0" and rule.findtext("domains/id_range/max") == "230"
    topic = rule.find("topic_access_rules/topic_rule")
    assert topic is not None and topic.findtext("topic_expression") == "*"
    for tag in ("enable_read_access_control", "enable_write_access_control", "enable_discovery_protection"):
        assert topic.findtext(tag) == "true", tag
    assert topic.findtext("data_protection_kind") == "ENCRYPT"


def test_a_secure_session_is_checked_before_anything_starts(keystore: Path, tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    from wingtunnel.security.session import ENCLAVE_OF, SECURE_SITE_ENV, enclave_env, preflight

    procs = list(ENCLAVE_OF)
    assert preflight(str(keystore), {"backend": "rclpy"}, procs) == keystore.resolve()
    monkeypatch.setenv(SECURE_SITE_ENV, str(tmp_path / "no-secure-site"))  # dds without its secure binding
    with pytest.raises(ConfigError, match=r"session\.backend: dds cannot run a secure session .* "
                                          r"\./dev\.sh setup --secure"):
        preflight(str(keystore), {"backend": "dds"}, procs)
    with pytest.raises(ConfigError, match=r"session\.dds\.stopper_backend: dds cannot"):
        preflight(str(keystore), {"backend": "rclpy", "dds.stopper_backend": "dds"}, procs)
    with pytest.raises(ConfigError, match=r"no secure binding for the dds backend"):
        enclave_env(keystore, "stopper", "dds", tmp_path)
    with pytest.raises(ConfigError, match=r"session\.security\.keystore: .* is not a directory"):
        preflight(str(tmp_path / "nope"), {"backend": "rclpy"}, procs)
    bad = tmp_path / "ks"
    shutil.copytree(keystore, bad, symlinks=True)
    (enclave_dir(bad, "/wingtunnel/recorder") / "cert.pem").unlink()
    with pytest.raises(ConfigError, match=r"recorder/cert\.pem: missing"):
        preflight(str(bad), {"backend": "rclpy"}, procs)
    env = enclave_env(keystore, "stopper")
    assert env == {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce",
                   "ROS_SECURITY_KEYSTORE": str(keystore),
                   "ROS_SECURITY_ENCLAVE_OVERRIDE": "/wingtunnel/stopper"}


@pytest.mark.parametrize("backend", ["dds", "inproc"])
def test_session_secure_on_a_backend_without_security_is_a_one_line_error(keystore: Path, tmp_path: Path,
                                                                          backend: str) -> None:
    from wingtunnel.security.session import SECURE_SITE_ENV

    env = {**os.environ, SECURE_SITE_ENV: str(tmp_path / "no-secure-site")}
    r = subprocess.run([sys.executable, "-m", "wingtunnel", "session", "--backend", backend, "--secure",
                        str(keystore), "--duration-s", "1", "--no-bag"], capture_output=True, text=True,
                       timeout=120, env=env)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    want = ("session.backend: dds cannot run a secure session" if backend == "dds" else
            "session.security.keystore: a secure session needs the dds or rclpy backend, not inproc")
    assert want in r.stderr
