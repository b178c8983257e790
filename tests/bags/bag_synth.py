"""Synthetic session bags with known content for the bag tests.

The expected values are generated here from plain formulas (not by wingtunnel code), so the readers under test
(rosbags, mcap_ros2, our own) are compared against independent numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)
NAMES = ("piezo_inboard", "piezo_outboard", "flap")


def t_msg(t_ns: int) -> Any:
    return JAZZY.types["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)


def header(t_ns: int, frame: str = "") -> Any:
    return JAZZY.types["std_msgs/msg/Header"](stamp=t_msg(t_ns), frame_id=frame)


def range_msg(t_ns: int, value_m: float) -> Any:
    return JAZZY.types["sensor_msgs/msg/Range"](
        header=header(t_ns, "tip_le"), radiation_type=1, field_of_view=0.01, min_range=-0.05,
        max_range=0.05, range=value_m, variance=0.0)


def joint_state(t_ns: int, names: tuple[str, ...], values: list[float]) -> Any:
    empty = np.array([], dtype=np.float64)
    return JAZZY.types["sensor_msgs/msg/JointState"](
        header=header(t_ns), name=list(names), position=np.array(values, dtype=np.float64),
        velocity=empty, effort=empty)


def diag(t_ns: int, state: str, cause: str) -> Any:
    kv = JAZZY.types["diagnostic_msgs/msg/KeyValue"]
    status = JAZZY.types["diagnostic_msgs/msg/DiagnosticStatus"](
        level=0 if state == "armed" else 1, name="stopper: safety", message=state,
        hardware_id="stopper", values=[kv(key="state", value=state), kv(key="cause", value=cause)])
    return JAZZY.types["diagnostic_msgs/msg/DiagnosticArray"](header=header(t_ns), status=[status])


def clock(t_ns: int) -> Any:
    return JAZZY.types["rosgraph_msgs/msg/Clock"](clock=t_msg(t_ns))


@dataclass
class SyntheticBag:
    """What was written: per topic the list of (log_time_ns, publish_time_ns, msg)."""

    path: Path
    written: dict[str, list[tuple[int, int, Any]]] = field(default_factory=dict)

    def count(self, topic: str) -> int:
        return len(self.written[topic])

    @property
    def total(self) -> int:
        return sum(len(v) for v in self.written.values())

    @property
    def start_ns(self) -> int:
        return min(x[0] for v in self.written.values() for x in v)

    @property
    def end_ns(self) -> int:
        return max(x[0] for v in self.written.values() for x in v)


TYPES = {
    "/wing/laser/tip_le": "sensor_msgs/msg/Range",
    "/wing/command": "sensor_msgs/msg/JointState",
    "/safety/state": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
}


def make_synthetic(path: Path, n_ms: int = 2000, **writer_options: Any) -> SyntheticBag:
    """2 s of a 1 kHz laser + clock, a 500 Hz command (latency 0.2 ms), a 10 Hz safety state."""
    from wingtunnel.bags.writer import BagWriter

    bag = SyntheticBag(path, {t: [] for t in TYPES})
    with BagWriter(path, **writer_options) as w:
        for k in range(n_ms):
            t = 5 * 10**8 + k * 10**6
            laser = range_msg(t, 0.01 * math.sin(2 * math.pi * 3.0 * k / 1000))
            items = [("/clock", clock(t), t, t), ("/wing/laser/tip_le", laser, t, t)]
            if k % 2 == 0:
                items.append(("/wing/command",
                              joint_state(t, NAMES, [10.0 * math.sin(k / 100), -k / 1000, 0.001 * k]),
                              t + 200_000, t))
            if k % 100 == 0:
                state = "armed" if k < 1500 else "deployed"
                cause = "" if state == "armed" else "displacement_limit"
                items.append(("/safety/state", diag(t, state, cause), t, t))
            for topic, msg, log_t, pub_t in items:
                w.write(topic, msg, log_t, pub_t)
                bag.written[topic].append((log_t, pub_t, msg))
    return bag


def mini_stopper_session(path: Path, *, step_at_ms: int = 1200, duration_ms: int = 2000,
                         stopper: dict[str, Any] | None = None,
                         recorded_extra: dict[str, Any] | None = None,
                         receive_time: Any = None, record_parameters: bool = True) -> dict[str, Any]:
    """A small inproc session: a fake plant (1 kHz laser stepping from 0 to 25 mm displacement at
    ``step_at_ms``; range window 0.05..0.15 m) and the real stopper node, recorded by BagRecorder.

    Returns the resolved stopper parameters (``recorded_extra`` is added to the recorded copy only, as a
    bag from an older node version would carry keys the node no longer has). ``receive_time(t_ns) -> ns``:
    the recorder's receive (log) time of a message sent at ``t_ns`` (default the same instant), e.g. a
    recorder that stalled; the send time is recorded as ``publish_time``. ``record_parameters=False``:
    the bag has no parameters record (as a bag of another recorder).
    """
    from wingtunnel.bags.recorder import BagRecorder
    from wingtunnel.msgs.topics import all_topics, topic_spec
    from wingtunnel.nodes import stopper as stopper_mod
    from wingtunnel.transport.inproc import InprocBackend

    backend = InprocBackend()
    from wingtunnel.bags.writer import BagWriter

    original = BagWriter.write_cdr
    if receive_time is not None:  # the recorder's callbacks bind write_cdr when they are made

        def late(self: Any, topic: str, data: Any, log_time_ns: int,
                 publish_time_ns: int | None = None) -> None:
            sent = log_time_ns if publish_time_ns is None else publish_time_ns
            original(self, topic, data, receive_time(sent), sent)

        BagWriter.write_cdr = late  # type: ignore[method-assign]
    try:
        rec = BagRecorder(backend, path, all_topics(("tip_le",)))
    finally:
        BagWriter.write_cdr = original  # type: ignore[method-assign]
    plant = backend.create_node("plant_sim")
    spec = topic_spec("/wing/laser/tip_le")
    pub = plant.create_publisher(spec.typename, spec.name, spec.qos)
    k = [0]

    def tick() -> None:
        k[0] += 1
        t = plant.now_ns()
        d = 0.025 if k[0] >= step_at_ms else 0.0
        pub.publish(JAZZY.types["sensor_msgs/msg/Range"](
            header=header(t, "tip_le"), radiation_type=1, field_of_view=0.0, min_range=0.05, max_range=0.15,
            range=0.1 + d, variance=0.0))

    plant.create_timer(0.001, tick)
    node = backend.create_node(stopper_mod.NODE_NAME)
    values = {"sensors": ["tip_le"], "displacement_limit_m": 0.02, "persistence_samples": 5}
    values.update(stopper or {})
    params = node.declare_parameters(stopper_mod.PARAMETERS, values)
    if record_parameters:
        rec.set_node_parameters("stopper", {**params, **(recorded_extra or {})})
    obj = stopper_mod.setup(node, params)
    try:
        backend.spin(until_ns=duration_ms * 1_000_000)
    finally:
        obj.close()
        rec.close()
    return params
