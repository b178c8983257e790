"""A ROS 2 tool set up as ``wingtunnel session`` says at start (``ROS_DOMAIN_ID=N CYCLONEDDS_URI=file://...``)
lists the session's topics, on dds and on rclpy sessions.

Every process of a session is on the loopback Cyclone configuration (rclpy ones too: rmw's own default,
even with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, advertises the host's first other interface, which
loopback-only participants drop). Before that, a tool on the loopback file did not see an rclpy session's
nodes. Runs where rclpy imports and ``ros2`` is on PATH (a sourced Jazzy); skipped elsewhere (CI)."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wingtunnel.transport import rclpy_available

pytestmark = [pytest.mark.rclpy, pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)"),
              pytest.mark.skipif(shutil.which("ros2") is None, reason="no ros2 command")]

SESSION_TOPICS = ("/wing/laser/tip_le", "/wing/command", "/wing/actuators", "/stopper/state",
                  "/tunnel/airspeed")


@pytest.mark.parametrize("backend", ["dds", "rclpy"])
def test_a_tool_on_the_printed_configuration_lists_the_sessions_topics(tmp_path: Path, domain_id: int,
                                                                      backend: str) -> None:
    session_file = tmp_path / "session.yaml"
    session_file.write_text(f"dds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if k not in ("CYCLONEDDS_URI", "ROS_DOMAIN_ID")}
    env["WINGTUNNEL_TOOLS_CYCLONEDDS_XML"] = str(tmp_path / "tools.xml")
    sess = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", backend,
         "--duration-s", "600", "--controller", "off", "--airspeed-m-s", "30", "--no-bag", "--json"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        hint = None
        assert sess.stderr is not None
        for line in sess.stderr:  # the start lines come before any node runs
            m = re.search(r"ROS 2 tools: ROS_DOMAIN_ID=(\d+) CYCLONEDDS_URI=(\S+)", line)
            if m:
                hint = m
                break
        assert hint is not None and int(hint.group(1)) == domain_id
        tool_env = {**env, "ROS_DOMAIN_ID": hint.group(1), "CYCLONEDDS_URI": hint.group(2)}
        listed = ""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not all(t in listed for t in SESSION_TOPICS):
            r = subprocess.run(["ros2", "topic", "list", "--no-daemon", "--spin-time", "3"], env=tool_env,
                               capture_output=True, text=True, timeout=60)
            listed = r.stdout
        sess.send_signal(signal.SIGINT)
        sess.communicate(timeout=120)
    finally:
        if sess.poll() is None:
            os.killpg(sess.pid, signal.SIGKILL)
    assert all(t in listed.split() for t in SESSION_TOPICS), listed
