"""rosbag2 (ros2 bag info / play / record -s mcap) against our bags, nodes and tools.

Runs in a sourced ROS 2 Jazzy with rosbag2 and rosbag2_storage_mcap (``ros2`` on PATH, ``rclpy`` importable);
skipped elsewhere (CI). Every ROS tool and node runs as a subprocess on a private domain over the loopback
Cyclone configuration. Independent references: rosbags' AnyReader (counts, decoding), the reference bags'
``*.expected.json`` (deploy time recorded when the bags were made) and what ``ros2 bag info`` prints.
"""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from wingtunnel.transport import rclpy_available

pytestmark = [pytest.mark.rclpy, pytest.mark.dds,
              pytest.mark.skipif(shutil.which("ros2") is None or not rclpy_available(),
                                 reason="needs a sourced ROS 2 Jazzy (ros2 CLI + rclpy)")]

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
REFERENCE_BAGS = ["flutter_onset_controller_off", "controller_failure", "gusts_subcritical"]
LASERS = [f"/wing/laser/{s}" for s in ("tip_le", "tip_te", "mid_le", "mid_te")]
SESSION_TOPICS = [*LASERS, "/wing/command", "/wing/actuators", "/tunnel/airspeed", "/tunnel/speed_request",
                  "/stopper/command", "/stopper/state", "/safety/state", "/diagnostics"]
TOPIC_LINE = re.compile(r"Topic: (\S+) \| Type: (\S+) \| Count: (\d+)")


def _ros2_bag_info(bag: Path, env: dict[str, str]) -> dict[str, Any]:
    res = subprocess.run(["ros2", "bag", "info", str(bag)], env=env, capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]
    out = res.stdout
    total = re.search(r"Messages:\s+(\d+)", out)
    storage = re.search(r"Storage id:\s+(\S+)", out)
    duration = re.search(r"Duration:\s+(\d+)\.(\d{9})s", out)
    assert total and storage and duration, out
    return {"messages": int(total.group(1)), "storage": storage.group(1),
            "duration_ns": int(duration.group(1)) * 10**9 + int(duration.group(2)),
            "topics": {m.group(1): (m.group(2), int(m.group(3))) for m in TOPIC_LINE.finditer(out)}}


def _anyreader_counts(bag: Path) -> tuple[dict[str, tuple[str, int]], int, int]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        return counts, reader.message_count, reader.duration


def _session_bag(tmp_path: Path, backend: str, env: dict[str, str], domain_id: int) -> Path:
    bag = tmp_path / f"{backend}_bag"
    session = tmp_path / "session.yaml"
    session.write_text(f"duration_s: 2.0\ndds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    res = subprocess.run([sys.executable, "-m", "wingtunnel", "session", str(session), "--backend", backend,
                          "--bag", str(bag), "--json"], env=env, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr[-3000:]
    return bag


@pytest.mark.parametrize("which", [*REFERENCE_BAGS, "inproc_session", "dds_session"])
def test_ros2_bag_info_reads_our_bags(which: str, tmp_path: Path, ros_env: dict[str, str],
                                      domain_id: int) -> None:
    if which.endswith("_session"):
        bag = _session_bag(tmp_path, which.split("_")[0], ros_env, domain_id)
    else:
        bag = DATA / which
    info = _ros2_bag_info(bag, ros_env)
    counts, total, duration_ns = _anyreader_counts(bag)
    assert info["storage"] == "mcap"
    assert info["messages"] == total > 0
    assert info["topics"] == counts
    # rosbags' duration counts the last nanosecond (end - start + 1); rosbag2 prints end - start
    assert info["duration_ns"] == duration_ns - 1


def _wait_file(path: Path, proc: subprocess.Popen[str], timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while not path.exists():
        if proc.poll() is not None or time.monotonic() > end:
            proc.kill()
            _, err = proc.communicate(timeout=10)
            raise AssertionError(f"node not ready: {err[-2000:]}")
        time.sleep(0.1)


@pytest.mark.parametrize("backend", ["dds", "rclpy"])
def test_ros2_bag_play_into_running_stopper_deploys(backend: str, tmp_path: Path, ros_env: dict[str, str],
                                                    domain_id: int) -> None:
    name = "flutter_onset_controller_off"
    expected = json.loads((DATA / f"{name}.expected.json").read_text(encoding="utf-8"))
    ready = tmp_path / "ready"
    # rclpy takes ~4 kHz of Range callbacks poorly on a busy 2-core machine: play it slower (the stopper
    # works on the samples' header stamps, so the bag rate does not change its decision)
    rate = 1.0 if backend == "dds" else 0.25
    stopper = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel.transport.runner", "stopper", "--backend", backend,
         "--domain-id", str(domain_id), "--duration-s", str(4.0 + 2.0 / rate), "--ready-file", str(ready),
         "--json"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_file(ready, stopper, 60)
        # lasers only: the recorded /stopper/command and /safety/state would mask the live node's own
        play = subprocess.run(["ros2", "bag", "play", str(DATA / name), "--disable-keyboard-controls",
                               "--delay", "1.5", "--rate", str(rate),
                               "--topics", *LASERS, "/tunnel/airspeed"],
                              env=ros_env, capture_output=True, text=True, timeout=60)
        assert play.returncode == 0, play.stderr[-2000:]
        out, err = stopper.communicate(timeout=60)
    finally:
        if stopper.poll() is None:
            stopper.kill()
            stopper.communicate()
    assert stopper.returncode == 0, err[-2000:]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["backend"] == backend
    recorded = sum(expected["recorded_counts"][t] for t in LASERS)
    assert 0.5 * recorded < summary["readings"] <= recorded
    assert summary["deployed"] is True
    assert summary["cause"] == expected["stopper_summary"]["cause"] == "displacement_limit"
    # the deploy's sample (header stamp of the newest laser sample when it decided): with every sample
    # delivered, the recorded session's deploy time exactly (recorded on inproc: stamp = deploy time);
    # samples lost under load move it by a few samples at most
    if summary["readings"] == recorded:
        assert summary["deploy_stamp_ns"] == expected["stopper_summary"]["deploy_t_ns"]
    else:
        assert abs(summary["deploy_stamp_ns"] - expected["stopper_summary"]["deploy_t_ns"]) < 50_000_000


def test_ros2_bag_record_mcap_of_dds_session_reads_with_our_tools(tmp_path: Path, ros_env: dict[str, str],
                                                                  domain_id: int) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "recorded"
    rec = subprocess.Popen(["ros2", "bag", "record", "-s", "mcap", "-o", str(bag),
                            "--topics", *SESSION_TOPICS], env=ros_env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(2.0)
        session = tmp_path / "session.yaml"
        session.write_text(f"duration_s: 3.0\ndds:\n  domain_id: {domain_id}\n", encoding="utf-8")
        # controller off, the airspeed ramping through 1.05 x the flutter speed (56.2 m/s at ~1.9 s): the
        # stopper deploys during the session, not at its start. `ros2 bag record` may discover the session's
        # writers late (the session does not wait for it): a bag that begins after an early deploy holds
        # neither its cause nor the controller's first "mode off", and its replay (which starts with the
        # stopper already deployed) decided nothing (seen twice with a constant 58 m/s)
        res = subprocess.run([sys.executable, "-m", "wingtunnel", "session", str(session), "--backend", "dds",
                              "--controller", "off", "--ramp-m-s", "50:60", "--no-bag", "--json"],
                             env=ros_env, capture_output=True, text=True, timeout=180)
        assert res.returncode == 0, res.stderr[-3000:]
        live = json.loads(res.stdout[res.stdout.index("{"):])
        assert live["stopper_deployed"] is True
        time.sleep(1.0)
    finally:
        rec.send_signal(signal.SIGINT)
        rec_out, _ = rec.communicate(timeout=60)
    assert (bag / "metadata.yaml").is_file(), rec_out[-2000:]

    ours = subprocess.run([sys.executable, "-m", "wingtunnel", "bag", "info", "--json", str(bag)],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert ours.returncode == 0, ours.stderr[-2000:]
    info = json.loads(ours.stdout)
    counts, total, _ = _anyreader_counts(bag)
    assert info["storage_identifier"] == "mcap" and info["message_count"] == total
    assert {t["name"]: (t["type"], t["count"]) for t in info["topics"]} == counts
    assert all(counts[t][1] > 1000 for t in LASERS)  # 3 s at 1 kHz, whatever the recorder dropped

    deploys = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _, raw in reader.messages([c for c in reader.connections if c.topic == "/stopper/command"]):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            deploys.append(dict(zip(msg.name, msg.position, strict=True))["stopper_deploy"])
    assert deploys[-1] == 1.0

    rep = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(bag), "--fast", "--json"],
                         env=ros_env, capture_output=True, text=True, timeout=180)
    assert rep.returncode in (0, 1), rep.stderr[-2000:]  # 1: replayed events differ from the recording
    out = json.loads(rep.stdout)
    recorded = [e for e in out["recorded_events"] if e["kind"] == "deploy"]
    replayed = [e for e in out["replayed_events"] if e["kind"] == "deploy"]
    # controller off above 1.05 x the flutter speed: the airspeed trigger, live and replayed
    assert recorded and recorded[0]["cause"] == "airspeed"
    assert replayed and replayed[0]["cause"] == "airspeed"
    assert all(out["inputs"][t] == counts[t][1] for t in LASERS)
