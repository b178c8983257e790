"""Interoperation with ROS 2's own security tools (issue 15, item 4), with a local Jazzy that has ``sros2``.

- ``ros2 security generate_artifacts -k KS -p POLICY``, with the policy file ``wingtunnel security policy``
  writes, makes the same permissions as ``wingtunnel security create-enclave`` for every enclave (compared
  topic by topic), for the ``ROS_DOMAIN_ID`` it runs with; ``wingtunnel security check`` accepts that
  keystore and ``ros2 security list_enclaves`` lists ours.
- One secure session whose nodes run on both backends (plant and stopper on dds, through the Debian Cyclone
  0.10.2 binding; controller on rclpy, through Jazzy's Cyclone 0.10.5), on a keystore made either way: the
  controller gets the plant's lasers and the plant takes its commands, encrypted and authenticated across the
  two Cyclone builds. The session on the ``ros2 security`` keystore runs in the domain that keystore grants
  without being told. On our keystore the bag holds every message published; with SROS2's default
  governance (every RTPS message signed) only that every topic was recorded is checked (docs/security.md:
  on this 2-vCPU machine that governance costs recorder loss).

Skipped where rclpy does not import, ``ros2 security`` is missing, or the secure dds binding is not set up."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from bag_counts import bag_counts
from secure_outsiders import operator_calls

from wingtunnel.security.keystore import create_session_keystore, enclave_dir
from wingtunnel.security.policy import ENCLAVES, enclave_grant
from wingtunnel.security.session import secure_binding
from wingtunnel.transport import rclpy_available


def _sros2() -> bool:
    if shutil.which("ros2") is None:
        return False
    r = subprocess.run(["ros2", "security", "--help"], capture_output=True, timeout=60)
    return r.returncode == 0


pytestmark = [pytest.mark.rclpy, pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)"),
              pytest.mark.skipif(secure_binding() is None, reason="no secure dds binding (./dev.sh setup "
                                                                  "--secure)"),
              pytest.mark.skipif(not _sros2(), reason="no `ros2 security` (sros2) in the ROS environment")]


def _ros2_keystore(tmp_path: Path, ros_env: dict[str, str], domain_id: int) -> Path:
    """A keystore made by ROS 2's tools from our policy file, for ``domain_id``."""
    policy = tmp_path / "wingtunnel.policy.xml"
    subprocess.run([sys.executable, "-m", "wingtunnel", "security", "policy", str(policy)], check=True,
                   capture_output=True, timeout=60)
    ks = tmp_path / "ros2_keystore"
    r = subprocess.run(["ros2", "security", "generate_artifacts", "-k", str(ks), "-p", str(policy)],
                       env={**ros_env, "ROS_DOMAIN_ID": str(domain_id)}, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return ks


def test_ros2_security_makes_the_topic_tables_permissions_from_our_policy(tmp_path: Path,
                                                                          ros_env: dict[str, str],
                                                                          domain_id: int) -> None:
    ks = _ros2_keystore(tmp_path, ros_env, domain_id)
    for enclave in ENCLAVES:
        root = ET.parse(enclave_dir(ks, enclave) / "permissions.xml").getroot()
        pub = {t.text for rule in root.iter("publish") for t in rule.iter("topic")}
        sub = {t.text for rule in root.iter("subscribe") for t in rule.iter("topic")}
        grant = enclave_grant(enclave)
        assert (sorted(pub), sorted(sub)) == (grant.publish, grant.subscribe), enclave
        assert {i.text for i in root.iter("id")} == {str(domain_id)}  # what ros2 security grants
    r = subprocess.run([sys.executable, "-m", "wingtunnel", "security", "check", str(ks)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.count(": ok (") == len(ENCLAVES), r.stdout + r.stderr
    ours = create_session_keystore(tmp_path / "ours")
    r = subprocess.run(["ros2", "security", "list_enclaves", str(ours)], env=ros_env, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and sorted(r.stdout.split()) == sorted(ENCLAVES), r.stdout + r.stderr


@pytest.mark.parametrize("maker", ["ros2", "wingtunnel"])
def test_one_secure_session_of_dds_and_rclpy_nodes_on_either_keystore(tmp_path: Path, ros_env: dict[str, str],
                                                                      domain_id: int, maker: str) -> None:
    if maker == "ros2":
        ks = _ros2_keystore(tmp_path, ros_env, domain_id)
        dds = "dds:\n  controller_backend: rclpy\n"  # no domain: the keystore's is the only one it can be
    else:
        ks = create_session_keystore(tmp_path / "keystore")
        dds = f"dds:\n  controller_backend: rclpy\n  domain_id: {domain_id}\n"
    session_file = tmp_path / "session.yaml"
    session_file.write_text(dds, encoding="utf-8")
    bag = tmp_path / "bag"
    env = {k: v for k, v in ros_env.items() if not k.startswith("ROS_SECURITY")}
    r = subprocess.run(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", "dds", "--secure",
         str(ks), "--duration-s", "8", "--airspeed-m-s", "30", "--bag", str(bag), "--json"],
        env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"dds domain {domain_id} " in r.stderr
    summary = json.loads(r.stdout)
    assert summary["security"] == {"keystore": str(ks.resolve()), "strategy": "Enforce", "backend": "dds"}
    nodes = summary["nodes"]
    assert [nodes[n]["backend"] for n in ("plant_sim", "controller", "stopper")] == ["dds", "rclpy", "dds"]
    # both directions of the secure dds <-> rclpy link: lasers reached the controller, commands the plant
    assert nodes["controller"]["received"] > 0 and nodes["controller"]["commands"] > 0
    assert nodes["plant_sim"]["commands"] > 0 and nodes["plant_sim"]["commands_rejected"] == 0
    assert not summary["stopper_deployed"], summary["stopper_cause"]
    published = {row["topic"]: row["published"] for row in summary["topics"]}
    counts, _ = bag_counts(bag)
    for topic, n in published.items():
        if n:
            got = counts.get(topic, 0)
            assert (got == n) if maker == "wingtunnel" else (got > 0), (topic, got, n)


def test_the_operator_call_on_dds_deploys_a_secure_rclpy_sessions_stopper(tmp_path: Path,
                                                                          ros_env: dict[str, str],
                                                                          domain_id: int) -> None:
    """``wingtunnel stopper deploy --secure`` (a dds participant on Debian's Cyclone, operator enclave)
    against the stopper of a secure **rclpy** session (Jazzy's Cyclone): accepted, and the session records
    the manual deploy. Without ``--secure`` the service is not found. The session is long and ended by
    SIGINT after the calls, so they cannot race its end."""
    ks = create_session_keystore(tmp_path / "keystore")
    env = {k: v for k, v in ros_env.items() if not k.startswith("ROS_SECURITY")}
    ok, outsider, rc, out, err = operator_calls("rclpy", ks, domain_id, tmp_path, env)
    assert ok.returncode == 0 and json.loads(ok.stdout)["success"], ok.stdout + ok.stderr
    assert outsider.returncode == 2 and "no /stopper/deploy service" in outsider.stderr, outsider.stderr
    assert rc == 130, err[-2000:]
    summary = json.loads(out)
    assert summary["security"]["backend"] == "rclpy" and summary["stopper_cause"] == "manual"
