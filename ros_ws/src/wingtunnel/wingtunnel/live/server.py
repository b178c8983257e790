"""Foxglove WebSocket live server for a running session (``foxglove-sdk``).

:class:`LiveServer` advertises every session topic as a Foxglove channel with a ``ros2msg`` schema (the
full concatenated message definition, as rosbag2 stores it in MCAP) and ``cdr`` message encoding, and
forwards the CDR bytes it is given by :meth:`LiveServer.tap` unchanged - the same bytes as the bag.
The server binds to ``127.0.0.1`` by default; it has its own :class:`foxglove.Context`, so several servers
(or an MCAP writer of the SDK elsewhere) do not share channels.

With ``sim_time=True`` (default) the server announces the ``time`` capability and broadcasts the session's
(simulated) time, so Foxglove's clock follows the session, not the wall.

Typical use (what ``wingtunnel session --foxglove`` does)::

    server = LiveServer(port=8765)
    tap = attach(backend, server, sensors=sensors)   # wingtunnel.live.tap: subscribes every topic
    ...spin...
    tap.close(); server.close()
"""

from __future__ import annotations

import ipaddress
import threading
from collections.abc import Iterable
from typing import Any

from wingtunnel.errors import ConfigError
from wingtunnel.msgs import typestore

__all__ = ["BACKLOG_MESSAGES", "DEFAULT_HOST", "DEFAULT_PORT", "LiveServer", "is_loopback"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
TIME_BROADCAST_PERIOD_NS = 10_000_000
"""Broadcast the session time at most every 10 ms of session time."""
BACKLOG_MESSAGES = 32768
"""Messages the server buffers per client before it drops the oldest (the SDK's default is 1024). After a
stall the bridge forwards what its readers buffered in one burst; 1024 is half a second of the two tip
lasers, and bursts of that size were lost whole. 32768 is ~16 s of them (~3 MB per client at most)."""


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (or ``localhost``)."""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _check_host(host: str, allow_remote: bool) -> None:
    if allow_remote:
        return
    if not is_loopback(host):
        raise ConfigError(f"foxglove host {host!r}: only loopback addresses (127.0.0.1, ::1, localhost) "
                          f"are allowed unless allow_remote=True")


class LiveServer:
    """A Foxglove WebSocket server fed with CDR messages.

    Parameters
    ----------
    port
        TCP port (0 = any free port; read :attr:`port` after start). Default 8765 (Foxglove's default).
    host
        Address to bind; loopback only unless ``allow_remote``.
    name
        Server name shown in the Foxglove app.
    topics
        ``(topic, typename)`` pairs to advertise at start (e.g. from ``msgs.topics.all_topics``);
        other topics are advertised on their first :meth:`tap`.
    sim_time
        Announce the ``time`` capability and broadcast the tapped log times as the server time.
    allow_remote
        Permit a non-loopback ``host``.
    backlog_messages
        Outgoing messages buffered per client; the oldest is dropped when full (:data:`BACKLOG_MESSAGES`).
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST, *, name: str = "wingtunnel",
                 topics: Iterable[tuple[str, str]] = (), sim_time: bool = True,
                 allow_remote: bool = False, backlog_messages: int = BACKLOG_MESSAGES) -> None:
        import foxglove
        from foxglove.websocket import Capability, ServerListener

        owner = self

        class _Listener(ServerListener):  # the SDK's callbacks (its thread): note each subscribed topic
            def on_subscribe(self, client: Any, channel: Any) -> None:
                owner._on_subscribe(str(channel.topic))

        if not 0 <= int(port) <= 65535:
            raise ConfigError(f"foxglove port {port}: expected 0..65535")
        _check_host(host, allow_remote)
        self._fg = foxglove
        self.context = foxglove.Context()
        self._lock = threading.Lock()
        self._channels: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self.sim_time = sim_time
        self._last_time_ns: int | None = None
        self.counts: dict[str, int] = {}
        self.dropped_unsubscribed = 0
        self._requested: set[str] = set()  # topics some client has subscribed to (the SDK's thread adds)
        caps = [Capability.Time] if sim_time else []
        try:
            self.server = foxglove.start_server(name=name, host=host, port=int(port), capabilities=caps,
                                                context=self.context, server_listener=_Listener(),
                                                message_backlog_size=int(backlog_messages))
        except Exception as exc:  # bind failure: port in use, bad address
            raise ConfigError(f"foxglove server {host}:{port}: cannot listen ({exc})") from None
        self.host = host
        self._closed = False
        for topic, typename in topics:
            self.advertise(topic, typename)

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.port)

    @property
    def url(self) -> str:
        """``ws://host:port`` for Foxglove's "Open connection" dialog."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def advertise(self, topic: str, typename: str) -> Any:
        """Create (once) the channel of ``topic`` with ``typename``'s ros2msg schema; returns it."""
        with self._lock:
            ch = self._channels.get(topic)
            if ch is not None:
                if self._types[topic] != typename:
                    raise ValueError(f"topic {topic!r} already advertised as {self._types[topic]}, "
                                     f"not {typename}")
                return ch
            schema = self._fg.Schema(name=typename, encoding="ros2msg",
                                     data=typestore.msgdef(typename).encode("utf-8"))
            ch = self._fg.Channel(topic, schema=schema, message_encoding="cdr", context=self.context)
            self._channels[topic] = ch
            self._types[topic] = typename
            self.counts[topic] = 0
            return ch

    def requested(self) -> set[str]:
        """The topics any client has subscribed to since the start (a copy; thread-safe): what a bridge
        that reads a topic only once it is wanted (:class:`~wingtunnel.live.tap.LiveTap`) reads."""
        with self._lock:
            return set(self._requested)

    def _on_subscribe(self, topic: str) -> None:
        with self._lock:
            self._requested.add(topic)

    def wants(self, topic: str) -> bool:
        """True when some client is subscribed to ``topic`` (so a caller may skip serializing)."""
        ch = self._channels.get(topic)
        return ch is not None and bool(ch.has_sinks())

    def tap(self, topic: str, typename: str, cdr_bytes: bytes | bytearray | memoryview,
            log_time_ns: int) -> None:
        """Forward one message (CDR bytes, as in the bag) with its log time [ns]; never raises on send."""
        if self._closed:
            return
        ch = self._channels.get(topic) or self.advertise(topic, typename)
        t = int(log_time_ns)
        self._tick_time(t)
        if not ch.has_sinks():
            self.dropped_unsubscribed += 1
            return
        ch.log(bytes(cdr_bytes), log_time=max(t, 0))
        self.counts[topic] += 1

    def _tick_time(self, t_ns: int) -> None:
        last = self._last_time_ns
        if self.sim_time and (last is None or t_ns - last >= TIME_BROADCAST_PERIOD_NS or t_ns < last):
            self._last_time_ns = t_ns
            self.server.broadcast_time(max(t_ns, 0))

    def tap_msg(self, topic: str, typename: str, msg: Any, log_time_ns: int) -> None:
        """Serialize ``msg`` (a typestore dataclass) and :meth:`tap` it, only when a client listens."""
        if self._closed:
            return
        if topic not in self._channels:
            self.advertise(topic, typename)
        if not self.wants(topic):
            self._tick_time(int(log_time_ns))
            self.dropped_unsubscribed += 1
            return
        self.tap(topic, typename, typestore.serialize(msg, typename), log_time_ns)

    def topics(self) -> dict[str, str]:
        """Advertised topics -> type names."""
        return dict(self._types)

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for ch in self._channels.values():
            try:
                ch.close()
            except Exception:  # pragma: no cover - best effort
                pass
        self.server.stop()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
