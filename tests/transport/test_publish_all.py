"""``Node.publish_all``: a set of messages (a plant's sample instant) is serialized whole before its first
write on the backends that send bytes (dds, rclpy), so the set leaves back to back; every message arrives,
in order, with the content ``publish`` would have sent. Real DDS on loopback (a second participant in this
process subscribes); the rclpy case runs where rclpy imports."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

from wingtunnel.msgs.convert import make
from wingtunnel.transport import rclpy_available

TOPICS = ("/probe/a", "/probe/b", "/probe/c")
TYPENAME = "sensor_msgs/msg/Range"


def _msg(k: int) -> Any:
    stamp = make("builtin_interfaces/msg/Time", sec=1, nanosec=k)
    return make(TYPENAME, header=make("std_msgs/msg/Header", stamp=stamp, frame_id=f"f{k}"),
                radiation_type=1, field_of_view=0.0, min_range=0.0, max_range=1.0, range=0.25 * k,
                variance=0.0)


def _check_one_set(source: Any, sink: Any, spin: Callable[[float], None],
                   spy_writes: Callable[[list[Any], list[str]], None]) -> None:
    """Publish one set of three messages from ``source``; ``sink`` must get each, and the events must show
    every serialization before the first write (``spy_writes`` notes the writes as ``write <index>``)."""
    pubs = [source.create_publisher(TYPENAME, t) for t in TOPICS]
    got: list[tuple[str, Any]] = []
    for t in TOPICS:
        sink.create_subscription(TYPENAME, t, lambda m, t=t: got.append((t, m)))
    t_end = time.monotonic() + 10.0
    while any(p.get_subscription_count() < 1 for p in pubs) and time.monotonic() < t_end:
        spin(0.02)
    events: list[str] = []
    spy_writes(pubs, events)
    for i, pub in enumerate(pubs):
        inner = pub._serialize

        def ser(msg: Any, inner: Callable[[Any], bytes] = inner, i: int = i) -> bytes:
            events.append(f"serialize {i}")
            return inner(msg)

        pub._serialize = ser
    source.publish_all([(p, _msg(i)) for i, p in enumerate(pubs)])
    assert events == ["serialize 0", "serialize 1", "serialize 2", "write 0", "write 1", "write 2"]
    assert [p.published for p in pubs] == [1, 1, 1]
    t_end = time.monotonic() + 5.0
    while len(got) < 3 and time.monotonic() < t_end:
        spin(0.02)
    assert sorted(t for t, _ in got) == list(TOPICS)
    for t, m in got:
        k = TOPICS.index(t)
        assert (m.header.frame_id, m.header.stamp.nanosec, m.range) == (f"f{k}", k, 0.25 * k)


@pytest.mark.dds
def test_dds_set_is_serialized_whole_before_its_first_write(domain_id: int,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    from wingtunnel.transport import dds
    from wingtunnel.transport.dds import DdsBackend

    def spy(pubs: list[Any], events: list[str]) -> None:
        real_write = dds.ddspy_write
        refs = {p._ref: i for i, p in enumerate(pubs)}

        def write(ref: Any, data: bytes) -> int:
            events.append(f"write {refs[ref]}")
            return int(real_write(ref, data))

        monkeypatch.setattr(dds, "ddspy_write", write)

    pub_be = DdsBackend(domain_id=domain_id)
    sub_be = DdsBackend(domain_id=domain_id)
    try:
        _check_one_set(pub_be.create_node("set_source"), sub_be.create_node("set_sink"), sub_be.spin_for, spy)
    finally:
        pub_be.shutdown()
        sub_be.shutdown()


@pytest.mark.rclpy
@pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)")
def test_rclpy_set_is_serialized_whole_before_its_first_publish(ros_env: dict[str, str],
                                                                 domain_id: int) -> None:
    from wingtunnel.transport.rclpy_backend import RclpyBackend

    def spy(pubs: list[Any], events: list[str]) -> None:
        for i, p in enumerate(pubs):
            raw = p._publish_raw

            def publish_raw(data: bytes, raw: Callable[[bytes], None] = raw, i: int = i) -> None:
                events.append(f"write {i}")
                raw(data)

            p._publish_raw = publish_raw

    be = RclpyBackend(domain_id=domain_id)
    try:
        _check_one_set(be.create_node("set_source"), be.create_node("set_sink"), be.spin_for, spy)
    finally:
        be.shutdown()
