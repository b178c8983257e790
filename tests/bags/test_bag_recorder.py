"""The in-process recorder records what nodes publish on the inproc backend, on simulated time, and reports
published vs recorded (and stamp gaps) per topic."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bag_synth import JAZZY, joint_state, range_msg
from rosbags.highlevel import AnyReader

from wingtunnel.bags.recorder import BagRecorder, format_counts
from wingtunnel.msgs.topics import topic_spec
from wingtunnel.transport.inproc import InprocBackend


class Talker:
    """1 kHz laser publisher (optionally skipping some samples) and a latched command at start."""

    def __init__(self, backend: InprocBackend, skip: set[int] = frozenset()) -> None:  # type: ignore[assignment]
        self.node = backend.create_node("talker")
        laser, cmd = topic_spec("/wing/laser/tip_le"), topic_spec("/stopper/command")
        self.pub = self.node.create_publisher(laser.typename, laser.name, laser.qos)
        self.cmd = self.node.create_publisher(cmd.typename, cmd.name, cmd.qos)
        self.k = 0
        self.published = 0
        self.skip = skip
        self.cmd.publish(joint_state(0, ("stopper_deploy",), [0.0]))
        self.node.create_timer(0.001, self.tick)

    def tick(self) -> None:
        self.k += 1
        if self.k in self.skip:
            return
        self.pub.publish(range_msg(self.node.now_ns(), self.k * 1e-6))
        self.published += 1


def _record(tmp_path: Path, skip: set[int]) -> tuple[Any, Talker, Path]:
    backend = InprocBackend()
    specs = [topic_spec("/wing/laser/tip_le"), topic_spec("/stopper/command")]
    talker_first = Talker(backend, skip)  # latched command already published before the recorder exists
    rec = BagRecorder(backend, tmp_path / "rec", specs)
    backend.spin(until_ns=500_000_000)
    rows = rec.close(published={"/wing/laser/tip_le": talker_first.published, "/stopper/command": 1})
    return rows, talker_first, tmp_path / "rec"


def test_recorder_records_everything_on_sim_time(tmp_path: Path) -> None:
    rows, talker, bag = _record(tmp_path, skip=set())
    by_topic = {r.topic: r for r in rows}
    assert talker.published == 500
    assert by_topic["/wing/laser/tip_le"].recorded == 500
    assert by_topic["/wing/laser/tip_le"].dropped == 0
    assert by_topic["/stopper/command"].recorded == 1  # transient local: replayed to the late recorder
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        laser = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()
                 if c.topic == "/wing/laser/tip_le"]
    assert [t for t, _ in laser] == [k * 1_000_000 for k in range(1, 501)]  # log time = sim time
    assert [round(m.range * 1e6) for _, m in laser] == list(range(1, 501))
    text = format_counts(rows)
    assert "/wing/laser/tip_le" in text and "500" in text


def test_recorder_reports_gaps_as_drops(tmp_path: Path) -> None:
    rows, talker, _ = _record(tmp_path, skip={100, 101, 102, 250})
    laser = next(r for r in rows if r.topic == "/wing/laser/tip_le")
    assert talker.published == 496
    assert laser.recorded == 496
    assert laser.expected_from_stamps == 500  # first stamp 1 ms, last 500 ms, nominal 1 kHz
    # published count given: recorded everything the talker published; the skipped samples show as gaps
    assert laser.dropped == 0
    assert laser.stamp_gaps == 4
    from wingtunnel.bags.recorder import TopicCount, reconcile
    assert TopicCount(laser.topic, laser.recorded, None, laser.expected_from_stamps).dropped is None
    # a separate record process: its rows reconciled with the publishers' counters
    (row,) = reconcile([laser.as_dict() | {"published": None}], {"/wing/laser/tip_le": 500})
    assert row.dropped == 4 and row.published == 500


def test_node_parameters_stored(tmp_path: Path) -> None:
    import json

    from wingtunnel.bags.reader import BagReader
    from wingtunnel.bags.recorder import PARAMS_RECORD

    backend = InprocBackend()
    rec = BagRecorder(backend, tmp_path / "p", [topic_spec("/wing/laser/tip_le")])
    Talker(backend)
    rec.set_node_parameters("stopper", {"displacement_limit_m": 0.02, "sensors": ["tip_le"]})
    rec.set_node_parameters("controller", {"enabled": False})
    backend.spin(until_ns=10_000_000)
    rec.close()
    records = BagReader(tmp_path / "p").mcap_metadata()[PARAMS_RECORD]
    assert json.loads(records["stopper"]) == {"displacement_limit_m": 0.02, "sensors": ["tip_le"]}
    assert json.loads(records["controller"]) == {"enabled": False}


class RawBackend:
    """An inproc backend whose nodes also offer create_raw_subscription(typename, topic, cb(data, ts), qos),
    delivering rosbags-serialized CDR and a source timestamp 1 us before the delivery instant (as dds)."""

    def __init__(self) -> None:
        self.inner = InprocBackend()
        self.name = "raw-test"

    def create_node(self, name: str, namespace: str = "/", parameters: Any = None) -> Any:
        node = self.inner.create_node(name, namespace, parameters)

        def create_raw_subscription(typename: str, topic: str, cb: Any, qos: Any, wake: bool = True) -> Any:
            def deliver(msg: Any) -> None:
                cb(bytes(JAZZY.serialize_cdr(msg, typename)), node.now_ns() - 1000)
            return node.create_subscription(typename, topic, deliver, qos)

        node.create_raw_subscription = create_raw_subscription  # type: ignore[attr-defined]
        return node


def test_raw_subscriptions_write_cdr_unchanged(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    raw = RawBackend()
    rec = BagRecorder(raw, tmp_path / "raw", [topic_spec("/wing/laser/tip_le")])
    assert rec.raw
    talker = Talker(raw.inner, skip={7})
    raw.inner.spin(until_ns=50_000_000)
    (row,) = rec.close(published={"/wing/laser/tip_le": talker.published})
    assert row.recorded == talker.published == 49
    assert row.expected_from_stamps == 50 and row.stamp_gaps == 1  # stamps parsed from the CDR bytes
    with open(tmp_path / "raw" / "raw_0.mcap", "rb") as fh:
        msgs = [m for _, _, m in make_reader(fh).iter_messages()]
    assert [m.publish_time for m in msgs] == [m.log_time - 1000 for m in msgs]
    got = [JAZZY.deserialize_cdr(bytes(m.data), "sensor_msgs/msg/Range").range for m in msgs]
    assert [round(r * 1e6) for r in got] == [k for k in range(1, 51) if k != 7]
