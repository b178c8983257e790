"""Feed a :class:`~wingtunnel.live.server.LiveServer` from a running session's backend.

:func:`attach` creates a node (``foxglove_bridge``) on any port backend (inproc, dds, rclpy) that subscribes
to every session topic like the bag recorder, with keep-all readers
(:func:`~wingtunnel.msgs.topics.lossless_qos`), and forwards each message to the server with the node's
clock as log time (simulated time on inproc). On dds the subscriptions are raw, so the CDR bytes go to the
client as they arrived (no decode, no encode); on the other backends a message is serialized only while a
Foxglove client is subscribed to its topic.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from wingtunnel.live.server import LiveServer
from wingtunnel.msgs.topics import TopicSpec, all_topics, lossless_qos

__all__ = ["LiveTap", "attach"]


class LiveTap:
    """The subscribing node; :meth:`close` stops forwarding (the node itself ends with the backend)."""

    def __init__(self, backend: Any, server: LiveServer, specs: Sequence[TopicSpec],
                 node_name: str = "foxglove_bridge") -> None:
        self.server = server
        self.node = backend.create_node(node_name)
        self.specs = list(specs)
        self.errors: dict[str, str] = {}
        self._closed = False
        self._subs = []
        raw = getattr(self.node, "create_raw_subscription", None)
        for spec in self.specs:
            server.advertise(spec.name, spec.typename)
            qos = lossless_qos(spec)
            if callable(raw):
                self._subs.append(raw(spec.typename, spec.name, self._callback(spec, raw=True), qos))
            else:
                self._subs.append(self.node.create_subscription(spec.typename, spec.name,
                                                                self._callback(spec), qos))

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
        """Stop forwarding; returns ``{"sent": {topic: n}, "errors": {...}}``."""
        self._closed = True
        return {"sent": {t: n for t, n in self.server.counts.items() if n}, "errors": dict(self.errors)}


def attach(backend: Any, server: LiveServer, *, sensors: Iterable[str] = (),
           topics: Sequence[TopicSpec] | None = None, node_name: str = "foxglove_bridge") -> LiveTap:
    """Subscribe ``topics`` (default: every session topic with laser ``sensors``) and feed ``server``."""
    specs = list(topics) if topics is not None else all_topics(tuple(sensors))
    return LiveTap(backend, server, specs, node_name)
