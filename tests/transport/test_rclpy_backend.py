"""rclpy backend and dds <-> real ROS 2 interop. Runs where rclpy imports (a ROS 2 Jazzy environment sourced),
skipped elsewhere (CI)."""

from __future__ import annotations

import random
import shutil
import subprocess
import sys
import time
from typing import Any

import numpy as np
import pytest
from peer_proc import finish, start_peer
from test_dds_types import SESSION_TYPES, _random_msg

from wingtunnel.msgs.convert import make
from wingtunnel.msgs.typestore import serialize
from wingtunnel.transport import rclpy_available
from wingtunnel.transport.port import LATCHED_QOS

pytestmark = [pytest.mark.rclpy,
              pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)")]

ROS_TYPES = [t for t in SESSION_TYPES if not t.startswith("rmw_dds_common/")]


@pytest.mark.parametrize("typename", ROS_TYPES)
def test_conversion_matches_rclpy_serialization(typename: str) -> None:
    from rclpy.serialization import deserialize_message, serialize_message

    from wingtunnel.transport.rclpy_backend import from_ros, ros_class, to_ros

    rng = random.Random(typename)
    for _ in range(10):
        msg = _random_msg(typename, rng)
        if hasattr(msg, "structure_needs_at_least_one_member"):
            msg.structure_needs_at_least_one_member = 0  # rosidl's placeholder is always 0 on the wire
        ros_msg = to_ros(msg, typename)
        assert serialize_message(ros_msg) == serialize(msg, typename)  # rclpy's own CDR vs rosbags'
        back = from_ros(deserialize_message(serialize_message(ros_msg), ros_class(typename)), typename)
        assert serialize(back, typename) == serialize(msg, typename)


def _spin_until(be: Any, pred: Any, timeout_s: float = 15.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not pred():
        be.spin_for(0.05)
    return bool(pred())


def test_rclpy_node_protocol_pub_sub_timer_service(ros_env: dict[str, str], domain_id: int) -> None:
    from wingtunnel.transport.rclpy_backend import RclpyBackend

    be = RclpyBackend(domain_id=domain_id)
    try:
        a = be.create_node("talker", parameters={"rate_hz": 100.0})
        b = be.create_node("listener")
        got: list[Any] = []
        b.create_subscription("sensor_msgs/msg/JointState", "/wing/command", got.append)
        pub = a.create_publisher("sensor_msgs/msg/JointState", "/wing/command")
        ticks: list[int] = []
        a.create_timer(0.01, lambda: ticks.append(a.now_ns()))
        b.create_service("std_srvs/srv/Trigger", "/stopper/deploy",
                         lambda req, resp: make("std_srvs/srv/Trigger_Response", success=True, message="ok"))
        cli = a.create_client("std_srvs/srv/Trigger", "/stopper/deploy")
        assert _spin_until(be, lambda: pub.get_subscription_count() > 0 and cli.service_is_ready())
        pub.publish(make("sensor_msgs/msg/JointState", name=["flap"], position=np.array([0.01])))
        replies: list[Any] = []
        cli.call_async(make("std_srvs/srv/Trigger_Request"), replies.append)
        assert _spin_until(be, lambda: got and replies and len(ticks) > 3)
        assert got[0].name == ["flap"] and got[0].position.tolist() == [0.01]
        assert replies[0].message == "ok" and replies[0].success
        from wingtunnel.config.schema import Field
        assert a.declare_parameters((Field("rate_hz", float, 500.0, gt=0),)) == {"rate_hz": 100.0}
    finally:
        be.shutdown()


def test_raw_subscription_delivers_on_both_take_paths(ros_env: dict[str, str], domain_id: int) -> None:
    """A raw subscription gets each sample once, as CDR bytes, whichever takes it: our loop's wait set (with
    the source timestamp) or rclpy's executor, which the loop's housekeeping spins every 50 ms. The
    executor's path used to drop the bytes: the Foxglove test on rclpy missed 9 of 4139 samples."""
    from wingtunnel.transport.rclpy_backend import RclpyBackend

    be = RclpyBackend(domain_id=domain_id)
    try:
        a = be.create_node("talker")
        b = be.create_node("listener")
        got: list[tuple[bytes, int]] = []
        b.create_raw_subscription("sensor_msgs/msg/JointState", "/wing/command",
                                  lambda data, ts: got.append((bytes(data), ts)))
        pub = a.create_publisher("sensor_msgs/msg/JointState", "/wing/command")
        assert _spin_until(be, lambda: pub.get_subscription_count() > 0)
        msgs = [make("sensor_msgs/msg/JointState", name=["flap"], position=np.array([float(k)]))
                for k in range(6)]
        for m in msgs[:3]:  # taken by rclpy's executor
            pub.publish(m)
        deadline = time.monotonic() + 5.0
        while len(got) < 3 and time.monotonic() < deadline:
            be._executor.spin_once(timeout_sec=0.05)
        for m in msgs[3:]:  # taken by our loop
            pub.publish(m)
        assert _spin_until(be, lambda: len(got) >= 6)
        be.spin_for(0.3)  # nothing more arrives (each sample once)
        assert [d for d, _ in got] == [serialize(m, "sensor_msgs/msg/JointState") for m in msgs]
        assert all(ts > 0 for _, ts in got[3:])  # the loop's takes carry the source timestamp
    finally:
        be.shutdown()


def test_dds_peer_interoperates_with_rclpy(ros_env: dict[str, str], peer_env: dict[str, str],
                                           domain_id: int) -> None:
    from wingtunnel.transport.rclpy_backend import RclpyBackend

    talker = start_peer(peer_env, domain_id, 20.0, "role=talker", "topic=/wing/laser/tip_le", "rate_hz=100")
    server = start_peer(peer_env, domain_id, 20.0, "role=trigger_server")
    echo = start_peer(peer_env, domain_id, 20.0, "role=echo", "topic=/probe", "reply_topic=/probe_echo")
    be = RclpyBackend(domain_id=domain_id)
    try:
        node = be.create_node("ros_side")
        ranges: list[float] = []
        latched: list[Any] = []
        back: list[float] = []
        node.create_subscription("sensor_msgs/msg/Range", "/wing/laser/tip_le",
                                 lambda m: ranges.append(m.range))
        node.create_subscription("sensor_msgs/msg/JointState", "/stopper/command", latched.append,
                                 LATCHED_QOS)
        node.create_subscription("sensor_msgs/msg/Range", "/probe_echo", lambda m: back.append(m.range))
        probe = node.create_publisher("sensor_msgs/msg/Range", "/probe")
        cli = node.create_client("std_srvs/srv/Trigger", "/stopper/deploy")
        assert _spin_until(be, lambda: len(ranges) > 5 and latched and cli.service_is_ready()
                           and probe.get_subscription_count() > 0)
        assert ranges == sorted(ranges)  # float32 counter values decoded exactly by rclpy
        assert all(float(r).is_integer() for r in ranges)
        assert latched[0].name == ["stopper_deploy"]
        replies: list[Any] = []
        cli.call_async(make("std_srvs/srv/Trigger_Request"), replies.append)
        assert _spin_until(be, lambda: bool(replies))
        assert replies[0].success and replies[0].message.startswith("deployed")
        deadline = time.monotonic() + 10
        while not back and time.monotonic() < deadline:  # rclpy -> dds -> rclpy
            probe.publish(make("sensor_msgs/msg/Range", range=0.25))
            be.spin_for(0.1)
        assert back and back[0] == 0.25
    finally:
        be.shutdown()
        for p in (talker, server, echo):
            p.terminate()
        for p in (talker, server, echo):
            finish(p)


@pytest.mark.skipif(shutil.which("ros2") is None, reason="ros2 CLI not on PATH")
def test_ros2_cli_sees_dds_nodes_and_topics(ros_env: dict[str, str], peer_env: dict[str, str],
                                            domain_id: int) -> None:
    talker = start_peer(peer_env, domain_id, 40.0, "role=talker", "topic=/wing/laser/tip_le", "rate_hz=100")
    try:
        def ros2(*args: str) -> str:
            res = subprocess.run(["ros2", *args], env=ros_env, capture_output=True, text=True, timeout=40)
            return res.stdout + res.stderr

        deadline = time.monotonic() + 20
        nodes = topics = ""
        while time.monotonic() < deadline:
            nodes = ros2("node", "list", "--no-daemon")
            topics = ros2("topic", "list", "-t", "--no-daemon")
            if "/peer" in nodes and "/wing/laser/tip_le" in topics:
                break
        assert "/peer" in nodes.split()
        assert "/wing/laser/tip_le [sensor_msgs/msg/Range]" in topics
        assert "/stopper/command [sensor_msgs/msg/JointState]" in topics
        echo = ros2("topic", "echo", "--once", "--no-daemon", "/wing/laser/tip_le", "sensor_msgs/msg/Range")
        assert "range:" in echo and "Failed to parse type hash" not in echo
        info = ros2("node", "info", "--no-daemon", "/peer")
        assert "/wing/laser/tip_le: sensor_msgs/msg/Range" in info
        # ros2 topic hz runs until killed: give it a few seconds, then read what it printed
        hz = subprocess.Popen(["ros2", "topic", "hz", "--window", "50", "/wing/laser/tip_le"], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            out, _ = hz.communicate(timeout=8)
        except subprocess.TimeoutExpired:
            hz.terminate()
            out, _ = hz.communicate(timeout=10)
        assert "average rate:" in out
    finally:
        talker.terminate()
        finish(talker)


def test_dds_client_calls_rclpy_service(ros_env: dict[str, str], peer_env: dict[str, str],
                                        domain_id: int) -> None:
    from wingtunnel.transport.dds import DdsBackend

    env = dict(peer_env, **{k: ros_env[k] for k in ("CYCLONEDDS_URI", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    server = subprocess.Popen([sys.executable, "-m", "wingtunnel.transport.runner", "peer_nodes", "--backend",
                               "rclpy", "--domain-id", str(domain_id), "--duration-s", "20", "--json",
                               "-p", "role=trigger_server"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    be = DdsBackend(domain_id=domain_id)
    try:
        cli = be.create_node("operator").create_client("std_srvs/srv/Trigger", "/stopper/deploy")
        end = time.monotonic() + 20
        while not cli.service_is_ready() and time.monotonic() < end:
            be.spin_for(0.05)
        assert cli.service_is_ready()
        replies: list[Any] = []
        cli.call_async(make("std_srvs/srv/Trigger_Request"), replies.append)
        end = time.monotonic() + 10
        while not replies and time.monotonic() < end:
            be.spin_for(0.05)
        assert replies and replies[0].success and replies[0].message == "deployed 1"
    finally:
        be.shutdown()
        server.terminate()
        assert finish(server)["backend"] == "rclpy"


def test_node_log_reaches_rosout_with_level_and_our_call_site(ros_env: dict[str, str],
                                                               domain_id: int) -> None:
    """``RclpyNode.log`` goes through rcutils (as rclpy's logger does) without rclpy's caller inspection:
    every level arrives on ``/rosout`` with the node's logger name, the text and the caller's function."""
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from wingtunnel.transport.rclpy_backend import RclpyBackend

    be = RclpyBackend(domain_id=domain_id)
    try:
        node = be.create_node("logger_probe")
        got: list[Any] = []
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.ros.create_subscription(Log, "/rosout", got.append, qos)
        be._entities_changed()
        be.spin_for(0.5)

        def caller() -> None:
            node.log("info", "probe info")
            node.log("warn", "probe warn")
            node.log("error", "probe error")
            node.log("debug", "probe debug")  # below the default level: not logged

        caller()
        end = time.monotonic() + 5.0
        while time.monotonic() < end and len([m for m in got if m.msg.startswith("probe")]) < 3:
            be.spin_for(0.1)
    finally:
        be.shutdown()
    ours = [(m.level, m.msg, m.function) for m in got
            if m.name == "logger_probe" and m.msg.startswith("probe")]
    assert ours == [(Log.INFO, "probe info", "caller"), (Log.WARN, "probe warn", "caller"),
                    (Log.ERROR, "probe error", "caller")]
