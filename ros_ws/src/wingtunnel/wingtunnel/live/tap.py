"""Feed a :class:`~wingtunnel.live.server.LiveServer` from a running session's backend.

:func:`attach` creates a node (``foxglove_bridge``) on any port backend (inproc, dds, rclpy) that subscribes
to every session topic like the bag recorder, with keep-all readers
(:func:`~wingtunnel.msgs.topics.lossless_qos`), and forwards each message to the server with the node's
clock as log time (simulated time on inproc). On dds the subscriptions are raw, so the CDR bytes go to the
client as they arrived (no decode, no encode); on the other backends a message is serialized only while a
Foxglove client is subscribed to its topic. The bridge process reads the high-rate topics only once a
client has subscribed to them (``lazy_above_hz``): with no client it reads ~0.2k messages a second, not ~5k.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from wingtunnel.live.server import LiveServer
from wingtunnel.msgs.topics import TopicSpec, all_topics, lossless_qos

__all__ = ["BRIDGE_LAZY_ABOVE_HZ", "BRIDGE_POLL_PERIOD_S", "LiveTap", "attach", "read_from_start"]

BRIDGE_LAZY_ABOVE_HZ = 100.0
"""The bridge process reads a topic with a nominal rate above this only once a client subscribes to it (the
lasers, the command, actuators, true state, gust, clock); the rest (airspeed, stopper and safety events)
from the start. Only those gate a session's start (``nodes.session_run.expected_subscribers``)."""

BRIDGE_POLL_PERIOD_S = 0.005
"""How often the bridge process on dds takes what arrived: its keep-all readers do not wake it per sample
(``create_subscription(..., wake=False)``), a timer of this period does (~200 wake-ups a second instead of
one per message). The log time it forwards is then the take, up to this much after the arrival. The bag
recorder takes every sample on arrival instead: a bag's log time is the receive time, and the report's time
series (``report/data.py``: sample rate, PSD, command latency) are built on it."""


def read_from_start(spec: TopicSpec, lazy_above_hz: float | None) -> bool:
    """Whether a tap with ``lazy_above_hz`` reads ``spec`` from its start (else once a client wants it)."""
    return lazy_above_hz is None or spec.rate_hz <= lazy_above_hz


def _noop() -> None:
    """The poll timer's callback: its wake-up dispatches the readers."""


class LiveTap:
    """The subscribing node; :meth:`close` stops forwarding (the node itself ends with the backend).

    With ``lazy_above_hz``, a topic whose nominal rate is above it is read only once a client has
    subscribed to it (what Foxglove's own ROS bridge does): :meth:`poll`, called from the thread that spins
    the backend, creates its reader. The slower topics (the airspeed whose stamps drive the server's time,
    stopper and safety events, latched state) are read from the start."""

    def __init__(self, backend: Any, server: LiveServer, specs: Sequence[TopicSpec],
                 node_name: str = "foxglove_bridge", lazy_above_hz: float | None = None,
                 poll_period_s: float | None = None) -> None:
        self.server = server
        self.node = backend.create_node(node_name)
        # poll_period_s: the readers do not wake the process, a timer takes what arrived (recorder's idea)
        self._wake = poll_period_s is None
        self.poll_timer = None if poll_period_s is None else self.node.create_timer(poll_period_s, _noop)
        self.specs = list(specs)
        self.errors: dict[str, str] = {}
        self._closed = False
        self._subs: dict[str, Any] = {}
        self._raw = getattr(self.node, "create_raw_subscription", None)
        self._lazy: dict[str, TopicSpec] = {}
        for spec in self.specs:
            server.advertise(spec.name, spec.typename)
            if read_from_start(spec, lazy_above_hz):
                self._subscribe(spec)
            else:
                self._lazy[spec.name] = spec

    def _subscribe(self, spec: TopicSpec) -> None:
        qos = lossless_qos(spec)
        if callable(self._raw):
            self._subs[spec.name] = self._raw(spec.typename, spec.name, self._callback(spec, raw=True), qos,
                                              wake=self._wake)
        else:
            self._subs[spec.name] = self.node.create_subscription(spec.typename, spec.name,
                                                                  self._callback(spec), qos, wake=self._wake)

    def poll(self) -> list[str]:
        """Create the readers of the lazy topics a client has subscribed to since the last call; returns
        their names. Call it from the thread that spins the backend."""
        if not self._lazy or self._closed:
            return []
        new = [t for t in self.server.requested() if t in self._lazy]
        for topic in new:
            self._subscribe(self._lazy.pop(topic))
        return new

    @property
    def subscribed(self) -> list[str]:
        """The topics read now."""
        return list(self._subs)

    def _callback(self, spec: TopicSpec, raw: bool = False) -> Any:
        """The subscription callback of ``spec``: a decoded message (``raw=False``, serialized by the server
        only while a client listens) or the CDR bytes of a raw subscription (``raw=True``, forwarded)."""
        topic, typename = spec.name, spec.typename
        server, now = self.server, self.node.now_ns
        send = server.tap if raw else server.tap_msg

        def cb(payload: Any, *_: Any) -> None:  # raw: (data, source_timestamp_ns)
            if self._closed:
                return
            try:
                send(topic, typename, payload, now())
            except Exception as exc:  # the live view must never take the session down
                self.errors.setdefault(topic, f"{type(exc).__name__}: {exc}")
        return cb

    def close(self) -> dict[str, Any]:
        """Stop forwarding; returns ``{"sent": {topic: n}, "errors": {...}, "read": [topics]}``."""
        self._closed = True
        return {"sent": {t: n for t, n in self.server.counts.items() if n}, "errors": dict(self.errors),
                "read": sorted(self._subs)}


def attach(backend: Any, server: LiveServer, *, sensors: Iterable[str] = (),
           topics: Sequence[TopicSpec] | None = None, node_name: str = "foxglove_bridge",
           lazy_above_hz: float | None = None, poll_period_s: float | None = None) -> LiveTap:
    """Subscribe ``topics`` (default: every session topic with laser ``sensors``) and feed ``server``;
    topics faster than ``lazy_above_hz`` only once a client wants them; with ``poll_period_s`` taken on a
    timer of that period, not on arrival (:class:`LiveTap`)."""
    specs = list(topics) if topics is not None else all_topics(tuple(sensors))
    return LiveTap(backend, server, specs, node_name, lazy_above_hz, poll_period_s)
