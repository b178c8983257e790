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
    assert preflight(str(keystore), {"backend": "rclpy"}, procs, None, 117) == (keystore.resolve(), 117)
    assert preflight(str(keystore), {"backend": "rclpy"}, procs, 5, 117) == (keystore.resolve(), 5)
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


def _resign(keystore: Path, xml_path: Path, new: bytes) -> None:
    """Replace a signed document's domain range by ``new`` and sign it again with the keystore's permissions
    CA (what ``ros2 security`` writes for the ``ROS_DOMAIN_ID`` it was run with)."""
    import re

    from wingtunnel.security import pki

    text, n = re.subn(rb"<id_range>.*?</id_range>", new, xml_path.read_bytes(), flags=re.S)
    assert n >= 1
    xml_path.write_bytes(text)
    signed = pki.smime_sign(pki.load_cert(keystore / "public/permissions_ca.cert.pem"),
                            pki.load_key(keystore / "private/permissions_ca.key.pem"), text)
    xml_path.with_suffix(".p7s").write_bytes(signed)


def test_domain_ids_granted_by_id_and_range_as_dds_security_writes_them() -> None:
    from wingtunnel.security.check import granted_domains

    gov = (b"<dds><domain_access_rules><domain_rule><domains><id>3</id><id_range><min>10</min><max>12</max>"
           b"</id_range></domains></domain_rule><domain_rule><domains><id_range><min>200</min></id_range>"
           b"</domains></domain_rule></domain_access_rules></dds>")
    perms = (b"<dds><permissions><grant name='a'><subject_name>CN=/a</subject_name><allow_rule><domains>"
             b"<id>0</id></domains></allow_rule><deny_rule><domains><id>7</id></domains></deny_rule></grant>"
             b"<grant name='b'><subject_name>CN=/b</subject_name><allow_rule><domains><id>9</id></domains>"
             b"</allow_rule></grant></permissions></dds>")
    g, p = granted_domains(gov, perms, "CN=/a")
    assert g == {3, 10, 11, 12} | set(range(200, 233))  # an open-ended range runs to DDS's last domain id
    assert p == {0}  # its allow rules only: not its deny rule, not another subject's grant
    assert granted_domains(gov, perms, "CN=/c")[1] is None


def test_a_keystore_for_one_domain_fixes_the_sessions_domain(keystore: Path, tmp_path: Path) -> None:
    """A keystore made by ``ros2 security`` grants only its ``ROS_DOMAIN_ID`` (0 unless set): a session on it
    runs in that domain when none is configured, and a configured other domain is a one-line error naming
    the file (Cyclone would refuse the participant at start)."""
    from wingtunnel.security.session import session_domain

    procs = ["plant_sim", "controller"]
    assert session_domain(keystore, procs, None, 117) == 117  # ours: 0..230, the session's free domain
    assert session_domain(keystore, procs, 5, 117) == 5
    bad = tmp_path / "ks"
    shutil.copytree(keystore, bad, symlinks=True)
    d = enclave_dir(bad, "/wingtunnel/controller")
    _resign(bad, d / "permissions.xml", b"<id>42</id>")
    check_enclave(bad, "/wingtunnel/controller", domain_id=42)
    assert session_domain(bad, procs, None, 117) == 42
    with pytest.raises(ConfigError, match=r"controller/permissions\.p7s: grants domain ids 42, not the "
                                          r"session's 5 \(set dds\.domain_id"):
        session_domain(bad, procs, 5, 117)
    _resign(bad, bad / "enclaves/governance.xml", b"<id>0</id>")
    with pytest.raises(ConfigError, match=r"plant_sim/governance\.p7s: grants domain ids 0, not the "
                                          r"session's 42"):
        check_enclave(bad, "/wingtunnel/plant_sim", domain_id=42)
    with pytest.raises(ConfigError, match=r"grant no domain id in common"):
        session_domain(bad, procs, None, 117)


def test_an_operator_call_in_a_domain_its_enclave_does_not_grant_names_the_option_to_change(
        keystore: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``stopper deploy --secure KS --domain-id N``: one line naming the operator's document and
    ``--domain-id`` (the option of that command), not the session file's ``dds.domain_id``."""
    from wingtunnel.cli.main import main

    bad = tmp_path / "ks"
    shutil.copytree(keystore, bad, symlinks=True)
    _resign(bad, enclave_dir(bad, "/wingtunnel/operator") / "permissions.xml", b"<id>42</id>")
    assert main(["stopper", "deploy", "--secure", str(bad), "--domain-id", "5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "operator/permissions.p7s: grants domain ids 42, not the session's 5 (set --domain-id" in err


def test_policy_file_says_every_grant_in_sros2s_policy_format(tmp_path: Path) -> None:
    """``wingtunnel security policy FILE``: the grants as an SROS2 policy (0.2.0) for ``ros2 security
    generate_artifacts``. Read back with SROS2's documented mangling (topic ``/x`` -> ``rt/x``; a service
    ``reply`` -> publish ``rr<name>Reply``, subscribe ``rq<name>Request``; ``request`` the other way), each
    profile gives back its enclave's grant. That ``ros2 security`` itself produces the same permissions
    from it is tests/ros2/test_security_interop.py (with a local Jazzy)."""
    from wingtunnel.security.policy import enclave_grant

    out = tmp_path / "wingtunnel.policy.xml"
    r = subprocess.run([sys.executable, "-m", "wingtunnel", "security", "policy", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    root = ET.parse(out).getroot()
    assert root.tag == "policy" and root.get("version") == "0.2.0"
    enclaves = root.findall("enclaves/enclave")
    assert [e.get("path") for e in enclaves] == list(ENCLAVES)
    for e in enclaves:
        profile = e.find("profiles/profile")
        assert profile is not None and profile.get("ns") == "/"
        assert profile.get("node") == ENCLAVES[e.get("path") or ""]
        pub, sub = {"ros_discovery_info"}, {"ros_discovery_info"}  # SROS2 adds it for rmw_cyclonedds_cpp
        for block in profile:
            names = [n.text or "" for n in block]
            assert all(n.startswith("/") for n in names)
            if block.get("publish") == "ALLOW":
                pub.update("rt" + n for n in names)
            if block.get("subscribe") == "ALLOW":
                sub.update("rt" + n for n in names)
            if block.get("reply") == "ALLOW":
                pub.update(f"rr{n}Reply" for n in names)
                sub.update(f"rq{n}Request" for n in names)
            if block.get("request") == "ALLOW":
                pub.update(f"rq{n}Request" for n in names)
                sub.update(f"rr{n}Reply" for n in names)
        grant = enclave_grant(e.get("path") or "")
        assert (sorted(pub), sorted(sub)) == (grant.publish, grant.subscribe), e.get("path")
    r = subprocess.run([sys.executable, "-m", "wingtunnel", "security", "policy", str(tmp_path / "no/dir/x")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("wingtunnel security: error: policy: cannot write ")


def test_a_keystore_directory_that_cannot_be_made_is_a_one_line_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """create-keystore below a file, or in /proc, was a traceback (review)."""
    from wingtunnel.cli.main import main

    (tmp_path / "f").write_text("x")
    assert main(["security", "create-keystore", str(tmp_path / "f" / "ks")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "create-keystore: cannot write" in err and "is not a directory" in err
    if Path("/proc/self").is_dir():  # an OSError the up-front check cannot see: the file and its strerror
        assert main(["security", "create-keystore", "/proc/wingtunnel-ks"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("wingtunnel security: error: /proc/wingtunnel-ks") and err.count("\n") == 1


@pytest.mark.parametrize("days", ["inf", "1e9", "nan", "0"])
def test_valid_days_is_finite_and_representable(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                days: str) -> None:
    """--valid-days inf or 1e9 was an OverflowError traceback (review)."""
    from wingtunnel.cli.main import main

    assert main(["security", "create-keystore", str(tmp_path / "ks"), "--valid-days", days]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error: --valid-days: expected a number > 0 and <= " in err
    assert not (tmp_path / "ks").exists()
