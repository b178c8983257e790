"""On dds the recorder is its own process subscribing like `ros2 bag record`; SIGINT closes the bag and it
prints per-topic counts (loopback only, own ROS_DOMAIN_ID)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bag_synth import JAZZY, joint_state, range_msg
from rosbags.highlevel import AnyReader

pytestmark = pytest.mark.dds


def _wait(predicate, spin, limit_s: float = 30.0) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        if predicate():
            return True
        spin()
    return False


def test_record_process_records_dds_topics(tmp_path: Path) -> None:
    pytest.importorskip("cyclonedds")
    from wingtunnel.msgs.topics import topic_spec
    from wingtunnel.transport.dds import DdsBackend

    domain = 100 + os.getpid() % 100
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    env["ROS_DOMAIN_ID"] = str(domain)
    bag = tmp_path / "ddsbag"
    params = tmp_path / "stopper.params.json"
    params.write_text(json.dumps({"sensors": ["tip_le"], "persistence_samples": 3}))
    proc = subprocess.Popen([sys.executable, "-m", "wingtunnel", "bag", "record", str(bag), "--topics",
                             "/wing/laser/tip_le", "/stopper/command", "--json", "--domain-id", str(domain),
                             "--node-params", f"stopper={params}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    backend = DdsBackend(domain_id=domain)
    try:
        node = backend.create_node("talker")
        laser, cmd = topic_spec("/wing/laser/tip_le"), topic_spec("/stopper/command")
        pub = node.create_publisher(laser.typename, laser.name, laser.qos)
        pub_cmd = node.create_publisher(cmd.typename, cmd.name, cmd.qos)
        spin = lambda: backend.spin_once(0.05)  # noqa: E731
        assert _wait(lambda: pub.get_subscription_count() >= 1 and pub_cmd.get_subscription_count() >= 1,
                     spin), "recorder never matched"
        pub_cmd.publish(joint_state(0, ("stopper_deploy",), [1.0]))
        n = 300
        for k in range(1, n + 1):
            pub.publish(range_msg(k * 1_000_000, k * 1e-6))
            backend.spin_once(0.002)
        backend.spin_for(1.0)  # let the recorder drain
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        backend.shutdown()
    assert proc.returncode == 0, err
    result = json.loads(out)
    assert result["topics"] == {"/wing/laser/tip_le": n, "/stopper/command": 1}
    laser_row = next(r for r in result["rows"] if r["topic"] == "/wing/laser/tip_le")
    assert laser_row["expected_from_stamps"] == n and laser_row["stamp_gaps"] == 0
    assert laser_row["dropped"] is None  # the recorder process does not know the publisher's count
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        got = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()
               if c.topic == "/wing/laser/tip_le"]
        conns = {c.topic: c for c in reader.connections}
    assert [round(m.range * 1e6) for _, m in got] == list(range(1, n + 1))
    assert all(t > 1_600_000_000 * 10**9 for t, _ in got)  # receive times on the system clock
    (qos,) = conns["/stopper/command"].ext.offered_qos_profiles
    assert qos.durability.name == "TRANSIENT_LOCAL"
    from wingtunnel.bags.reader import BagReader
    from wingtunnel.bags.recorder import PARAMS_RECORD
    stored = BagReader(bag).mcap_metadata()[PARAMS_RECORD]
    assert json.loads(stored["stopper"]) == {"sensors": ["tip_le"], "persistence_samples": 3}


def test_record_process_raises_its_dds_receive_threads_above_itself(tmp_path: Path) -> None:
    """``--receive-priority``: DDS's receive, delivery and timed-event threads get SCHED_FIFO at that
    priority, the recorder's own thread keeps ``--realtime-priority``. DDS names its threads some time after
    they start (right after the participant was created a recorder's threads were all still ``python``), so
    the recorder retries from its loop: read back from /proc while it runs. A session sets them above its
    nodes: with them at the recorder's priority, processes between the two starving it for 1 s at a time
    overflowed its socket and lost thousands of samples (docs/benchmarks.md, twelfth session)."""
    pytest.importorskip("cyclonedds")
    from wingtunnel.nodes.realtime import thread_priorities

    probe = subprocess.run([sys.executable, "-c", "from wingtunnel.nodes.realtime import make_realtime;"
                            "print(make_realtime(3))"], capture_output=True, text=True)
    if probe.stdout.strip() != "fifo:3":
        pytest.skip("no SCHED_FIFO here (needs root or CAP_SYS_NICE)")
    domain = 100 + (os.getpid() + 7) % 100
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    env["ROS_DOMAIN_ID"] = str(domain)
    proc = subprocess.Popen([sys.executable, "-m", "wingtunnel", "bag", "record", str(tmp_path / "bag"),
                             "--topics", "/wing/laser/tip_le", "--json", "--domain-id", str(domain),
                             "--realtime-priority", "3", "--receive-priority", "5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        seen: dict[str, tuple[int, int]] = {}
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            seen = thread_priorities(proc.pid)
            if all(seen.get(n) == (1, 5) for n in ("recv", "tev", "dq.user")):
                break
            time.sleep(0.1)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    for name in ("recv", "tev", "dq.user"):
        assert seen.get(name) == (1, 5), seen  # SCHED_FIFO 5
    main = [v for k, v in seen.items() if k not in ("recv", "tev", "dq.user", "gc", "dq.builtins")]
    assert main and all(v == (1, 3) for v in main), seen  # the recorder's own thread: its own priority
    result = json.loads(out)
    assert result["realtime"] == "fifo:3" and result["receive_realtime"] == "fifo:5"
