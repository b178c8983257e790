"""A secure session (``session --backend rclpy --secure KEYSTORE``) is a normal session to its own processes
and closed to everyone else (issue 15, items 2 and 3 in part, on loopback).

Real processes with a local ROS 2 Jazzy: the session runs with every process in its enclave, enforced; while
it runs, an outside recorder without an enclave (our dds backend, PyPI Cyclone) records the domain and an
outside rclpy publisher without an enclave sends ``/wing/command``. The session's bag has every message its
processes published (read back with rosbags); the outside bag has none of them; the plant took no command
(the controller is off, so every command would be the outsider's). Skipped where rclpy does not import or the
ROS environment's Cyclone has no security plugins (CI)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from secure_outsiders import run_with_outsiders
from test_security_rclpy import PROBE, _env, _security_plugins

from wingtunnel.security.keystore import create_session_keystore
from wingtunnel.transport import rclpy_available

pytestmark = [pytest.mark.rclpy, pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)"),
              pytest.mark.skipif(not _security_plugins(), reason="no DDS Security plugins in the ROS env")]


@pytest.mark.parametrize("secure", [True, False], ids=["secure", "open-control"])
def test_secure_session_records_everything_and_outsiders_get_nothing(ros_env: dict[str, str], domain_id: int,
                                                                     tmp_path: Path, secure: bool) -> None:
    """``open-control``: the same session without ``--secure``, where the outsiders must succeed (so the
    checks below can see an outsider at all)."""
    ks = create_session_keystore(tmp_path / "keystore")
    # the outsiders on the session's own network: the loopback Cyclone XML every session process uses
    env = _env(ros_env, None, None)
    summary, intruder = run_with_outsiders("rclpy", ks, secure, domain_id, tmp_path, env,
                                           [sys.executable, str(PROBE), "pub", "/wing/command", "4"])
    assert json.loads(intruder.stdout.strip().splitlines()[-1])["sent"] > 0
    if secure:
        assert summary["security"]["strategy"] == "Enforce"
