"""The plant node hands each sample instant's messages to ``publish_all`` as one set: every laser and every
decimated state topic due at that instant, all stamped with it, and nothing of a sample published on its
own (so on dds the set is serialized whole before its first write: tests/transport/test_publish_all.py).
Observed inproc through a node that records the plant's calls; the topics due at each instant are counted
independently from the topic table's rates."""

from __future__ import annotations

from typing import Any

from wingtunnel.config.session import node_parameters, validate_session
from wingtunnel.msgs import topics as tp
from wingtunnel.nodes import plant_sim
from wingtunnel.transport.inproc import InprocBackend

SAMPLE_TOPICS = {"/wing/actuators", "/tunnel/gust", "/wing/true_state", "/tunnel/airspeed", "/stopper/state"}


class _Recording:
    """The plant's node, recording what goes through ``publish`` and ``publish_all``."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self.sets: list[list[tuple[str, int]]] = []
        self.single: list[str] = []

    def create_publisher(self, typename: str, topic: str, *args: Any, **kwargs: Any) -> Any:
        inner = self._inner.create_publisher(typename, topic, *args, **kwargs)
        single = self.single

        class Pub:
            def publish(self, msg: Any) -> None:
                single.append(topic)
                inner.publish(msg)

            def __getattr__(self, name: str) -> Any:
                return getattr(inner, name)

        pub = Pub()
        pub.topic_name = topic  # type: ignore[attr-defined]
        pub.inner = inner  # type: ignore[attr-defined]
        return pub

    def publish_all(self, items: Any) -> None:
        def stamp(m: Any) -> int:
            return int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)

        self.sets.append([(p.topic_name, stamp(m)) for p, m in items])
        self._inner.publish_all([(p.inner, m) for p, m in items])

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def test_each_sample_instant_is_one_set_with_every_topic_due() -> None:
    cfg: dict[str, Any] = {"duration_s": 0.05, "controller": {"enabled": False}, "bag": {"enabled": False}}
    params = node_parameters(validate_session(cfg))["plant_sim"]
    be = InprocBackend()
    node = _Recording(be.create_node(plant_sim.NODE_NAME, parameters=params))
    plant = plant_sim.setup(node, node.declare_parameters(plant_sim.PARAMETERS))  # type: ignore[arg-type]
    lasers = {tp.laser_topic(n) for n in plant.sim.laser_names}
    be.spin(40_000_000)
    assert not set(node.single) & (lasers | SAMPLE_TOPICS)  # nothing of a sample on its own
    sample_hz = 1e9 / params["sensor_period_ns"]
    running = [s for s in node.sets if s[0][1] > 0]  # the run (the hold at t = 0 publishes the lasers alone)
    assert len(running) >= 30
    for items in running:
        topics = [t for t, _ in items]
        assert len({st for _, st in items}) == 1  # one instant
        assert set(topics[:len(lasers)]) == lasers  # the lasers first, each once
        tick = round(items[0][1] * sample_hz / 1e9) - 1
        due = {t for t in SAMPLE_TOPICS if tick % max(1, round(sample_hz / tp.topic_spec(t).rate_hz)) == 0}
        assert set(topics[len(lasers):]) == due and len(topics) == len(lasers) + len(due)
