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
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bag_counts import bag_counts
from test_security_rclpy import PROBE, _env, _security_plugins

from wingtunnel.nodes.realtime import bridge_priority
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
    session_file = tmp_path / "session.yaml"
    session_file.write_text(f"dds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    bag, outside = tmp_path / "bag", tmp_path / "outside"
    # the outsiders on the session's own network: the loopback Cyclone XML every session process uses
    env = _env(ros_env, None, None)
    sess = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", "rclpy",
         *(["--secure", str(ks)] if secure else []), "--duration-s", "8", "--controller", "off",
         "--airspeed-m-s", "30", "--bag", str(bag), "--json"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)  # the nodes are up and the run has started
        sniffer = subprocess.Popen(
            [sys.executable, "-m", "wingtunnel", "bag", "record", str(outside), "--backend", "dds",
             "--domain-id", str(domain_id), "--duration-s", "8", "--json",
             # to the session's end, even when its nodes were slow to start; and real-time, but below every
             # session process (at the recorder's level it took CPU from the session's own recorder): in CI
             # the open arm's sniffer got 336 of ~500 actuator messages once, none of the plant's another
             # time (at ordinary priority beside the session's real-time processes)
             "--realtime-priority", str(bridge_priority(20))],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        intruder = subprocess.run([sys.executable, str(PROBE), "pub", "/wing/command", "4"],
                                  env=env, capture_output=True, text=True, timeout=60)
        sniffer.communicate(timeout=60)
        out, err = sess.communicate(timeout=120)
    finally:
        sess.kill()
    assert sess.returncode == 0, err[-2000:]
    summary = json.loads(out)
    assert json.loads(intruder.stdout.strip().splitlines()[-1])["sent"] > 0
    plant = summary["nodes"]["plant_sim"]
    published = {row["topic"]: row["published"] for row in summary["topics"]}
    # the session's own bag, read back by rosbags: every message its processes published (open: and the
    # intruder's commands too)
    counts, _ = bag_counts(bag)
    assert published["/wing/laser/tip_le"] > 3000
    for topic, n in published.items():
        if n:
            got = counts.get(topic, 0)
            assert (got == n) if secure else (got >= n), (topic, got, n)
    outside_counts, outside_names = bag_counts(outside)
    if secure:
        assert summary["security"]["strategy"] == "Enforce"
        # the intruder's commands (names the plant does not know) never arrived; only the controller's did
        assert plant["commands_rejected"] == 0
        assert plant["commands"] <= published["/wing/command"]
        # the outsider recorded none of the session's data: only the intruder's own commands
        assert all(n == 0 for t, n in outside_counts.items() if t != "/wing/command"), outside_counts
        assert outside_names <= {"a"}
    else:
        assert "security" not in summary
        assert plant["commands_rejected"] > 0
        # the sniffer recorded the open session (no laser: no --sensors). Any at all is the test, not a rate:
        # an outsider below every session process got 229 of ~800 in 8 s once
        assert outside_counts.get("/wing/actuators", 0) > 0
