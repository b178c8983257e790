"""Our keystore serves real rclpy nodes with DDS Security enforced (issue 15, items 1 and 4 in part).

rclpy with rmw_cyclonedds_cpp and ``ROS_SECURITY_ENABLE=true``, ``ROS_SECURITY_STRATEGY=Enforce``, a
keystore made by ``wingtunnel security``: enrolled nodes talk as the policy says; an enclave whose permissions
do not grant ``/wing/command`` cannot create the writer; a participant without an enclave neither reaches an
enrolled subscriber nor reads an enrolled publisher; a tampered ``permissions.p7s`` refuses the participant.
Runs where rclpy imports and the ROS environment's Cyclone DDS has the security plugins; skipped elsewhere
(CI; docs/security.md)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from wingtunnel.security.keystore import create_session_keystore, enclave_dir
from wingtunnel.security.policy import ENCLAVES
from wingtunnel.transport import rclpy_available


def _security_plugins() -> bool:
    dirs = os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep)
    return any((Path(d) / "libdds_security_ac.so").is_file() for d in dirs if d)


pytestmark = [pytest.mark.rclpy, pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)"),
              pytest.mark.skipif(not _security_plugins(), reason="no DDS Security plugins in the ROS env")]

PROBE = Path(__file__).with_name("secure_probe.py")


@pytest.fixture(scope="module")
def keystore(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return create_session_keystore(tmp_path_factory.mktemp("sec") / "keystore")


def _env(base: dict[str, str], keystore: Path | None, enclave: str | None) -> dict[str, str]:
    env = {**os.environ, **base, "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    for k in ("ROS_SECURITY_ENABLE", "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_ENCLAVE_OVERRIDE"):
        env.pop(k, None)
    if enclave is not None and keystore is not None:
        env.update(ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
                   ROS_SECURITY_KEYSTORE=str(keystore), ROS_SECURITY_ENCLAVE_OVERRIDE=enclave,
                   PROBE_NODE=ENCLAVES[enclave])
    return env


def _pair(ros_env: dict[str, str], keystore: Path, pub: str | None, sub: str | None,
          topic: str = "/wing/command") -> tuple[dict[str, object], dict[str, object]]:
    """A subscriber in enclave ``sub`` and, a second later, a publisher in ``pub`` (None: no security)."""
    s = subprocess.Popen([sys.executable, str(PROBE), "sub", topic, "7"], env=_env(ros_env, keystore, sub),
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        p = subprocess.run([sys.executable, str(PROBE), "pub", topic, "4"], env=_env(ros_env, keystore, pub),
                           capture_output=True, text=True, timeout=60, start_new_session=True,
                           stdin=subprocess.DEVNULL)
        out, _ = s.communicate(timeout=60)
    finally:
        s.kill()
    return json.loads(p.stdout.strip().splitlines()[-1]), json.loads(out.strip().splitlines()[-1])


def test_enrolled_nodes_talk_as_the_policy_says(ros_env: dict[str, str], keystore: Path) -> None:
    pub, sub = _pair(ros_env, keystore, "/wingtunnel/controller", "/wingtunnel/plant_sim")
    assert "error" not in pub and "error" not in sub
    assert int(sub["received"]) >= int(pub["sent"]) // 2 > 0  # type: ignore[call-overload]
    pub, sub = _pair(ros_env, keystore, "/wingtunnel/plant_sim", "/wingtunnel/controller",
                     topic="/wing/laser/tip_le")  # the laser wildcard
    assert int(sub["received"]) > 0  # type: ignore[call-overload]


def test_an_enclave_without_the_grant_cannot_publish_the_command(ros_env: dict[str, str],
                                                                 keystore: Path) -> None:
    for enclave in ("/wingtunnel/plant_sim", "/wingtunnel/recorder"):
        pub, sub = _pair(ros_env, keystore, enclave, "/wingtunnel/plant_sim")
        assert "Failed to create publisher" in str(pub.get("error")), pub
        assert sub["received"] == 0


def test_a_participant_without_an_enclave_neither_commands_nor_reads(ros_env: dict[str, str],
                                                                      keystore: Path) -> None:
    pub, sub = _pair(ros_env, keystore, None, "/wingtunnel/plant_sim")
    assert int(pub["sent"]) > 0 and sub["received"] == 0  # type: ignore[call-overload]
    pub, sub = _pair(ros_env, keystore, "/wingtunnel/controller", None)
    assert int(pub["sent"]) > 0 and sub["received"] == 0  # type: ignore[call-overload]


def test_a_tampered_permissions_file_refuses_the_participant(ros_env: dict[str, str], keystore: Path,
                                                             tmp_path: Path) -> None:
    bad = tmp_path / "ks"
    shutil.copytree(keystore, bad, symlinks=True)
    p7s = enclave_dir(bad, "/wingtunnel/controller") / "permissions.p7s"
    p7s.write_bytes(p7s.read_bytes().replace(b"rt/wing/command", b"rt/wing/commanD"))
    pub, sub = _pair(ros_env, bad, "/wingtunnel/controller", "/wingtunnel/plant_sim")
    assert "error creating node" in str(pub.get("error")), pub
    assert sub["received"] == 0
