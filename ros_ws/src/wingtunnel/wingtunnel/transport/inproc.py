"""In-process backend: every node in one process, stepped in lockstep on simulated time.

Semantics (what node code may rely on)
--------------------------------------
- **Clock.** ``now_ns()`` is the simulated time, an integer number of nanoseconds; it starts at
  ``start_ns`` (default 0) and only moves inside :meth:`InprocBackend.spin`.
- **Timers.** A timer created at time ``t0`` with period ``P`` ns (``round(period_s * 1e9)``) fires at exactly
  ``t0 + k P`` (k = 1, 2, ...), integer arithmetic, no drift. Timers due at the same instant fire in creation
  order (globally over all nodes), so the order of events is fixed by the order nodes are set up.
- **Messages.** ``publish()`` queues one delivery per matching subscription; the queue is drained FIFO right
  after the publishing callback returns, at the same simulated instant and before the next timer event.
  A subscriber therefore only ever sees a message after it was published (never in the same callback, never
  re-entrantly), and a timer due at the same instant but created later sees messages published by earlier
  timers of that instant. Subscriptions are served in creation order. Delivery is lossless whatever the
  QoS (no history overflow in one process); ``transient_local`` topics replay their last ``depth`` messages
  to late subscribers, as DDS does. Messages are passed **by reference**: a publisher must not mutate a
  message after publishing it, and a subscriber must not mutate what it received.
- **Services.** ``create_client(...).call_async(request, callback)`` queues the request like a message; the
  server callback ``(request, response) -> response`` runs at the same instant, then ``callback(response)``.
  :meth:`InprocBackend.call_service` calls a service synchronously from outside (tests, CLI).
- **Parameters** are resolved by :func:`wingtunnel.transport.params.resolve_parameters`.

Same inputs give the same event order and therefore identical outputs. Per-event overhead is one heap
operation per timer and one deque append/pop per delivered message.
"""

from __future__ import annotations

import heapq
import itertools
import logging
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

from wingtunnel.config.schema import Field
from wingtunnel.msgs.typestore import msg_class
from wingtunnel.transport.names import resolve_name, validate_node_name
from wingtunnel.transport.params import resolve_parameters
from wingtunnel.transport.port import RELIABLE_QOS, QoS
from wingtunnel.transport.timing import PeriodicTimer, apply_reset, first_deadline, timer_period_ns

__all__ = ["InprocBackend", "InprocNode"]

_LOG = logging.getLogger("wingtunnel.inproc")


class _Topic:
    __slots__ = ("callbacks", "history", "name", "qos", "subs", "typename")

    def __init__(self, name: str, typename: str) -> None:
        self.name = name
        self.typename = typename
        self.subs: list[InprocSubscription] = []
        self.callbacks: tuple[Callable[[Any], None], ...] = ()
        self.history: deque[Any] | None = None
        self.qos: QoS | None = None


class InprocPublisher:
    """Publisher of one topic; ``publish`` queues deliveries for the current instant."""

    __slots__ = ("_append", "_backend", "_immediate", "_topic", "published", "qos", "topic", "typename")

    def __init__(self, backend: InprocBackend, topic: _Topic, qos: QoS) -> None:
        self._backend = backend
        self._append = backend._pending.append
        self._immediate = backend.delivery == "immediate"
        self._topic = topic
        self.topic = topic.name
        self.typename = topic.typename
        self.qos = qos
        self.published = 0
        if qos.durability == "transient_local" and topic.history is None:
            topic.history = deque(maxlen=max(1, qos.depth))

    def publish(self, msg: Any) -> None:
        """Queue ``msg`` for every subscription of the topic (delivered after this callback)."""
        topic = self._topic
        self.published += 1
        if topic.history is not None:
            topic.history.append(msg)
        if self._immediate:
            for cb in topic.callbacks:
                cb(msg)
            return
        append = self._append
        for cb in topic.callbacks:
            append((cb, msg))
        if not self._backend._in_callback:
            self._backend._drain()

    def get_subscription_count(self) -> int:
        return len(self._topic.subs)


class InprocSubscription:
    """A subscription; ``topic`` is the resolved name."""

    __slots__ = ("_topic", "callback", "topic")

    def __init__(self, topic: _Topic, callback: Callable[[Any], None]) -> None:
        self._topic = topic
        self.topic = topic.name
        self.callback = callback


class InprocTimer(PeriodicTimer):
    """Periodic timer on exact integer-nanosecond deadlines of simulated time (lateness is always zero, so
    only a few lateness samples are kept)."""

    __slots__ = ()

    def __init__(self, period_ns: int, callback: Callable[[], None],
                 clock: Callable[[], int] | None = None) -> None:
        super().__init__(period_ns, callback, stats_capacity=16, clock=clock)


class InprocService:
    __slots__ = ("callback", "name", "srv_typename")

    def __init__(self, srv_typename: str, name: str, callback: Callable[[Any, Any], Any]) -> None:
        self.srv_typename = srv_typename
        self.name = name
        self.callback = callback


class InprocClient:
    """Service client: ``call_async(request, callback)``."""

    __slots__ = ("_backend", "name", "srv_typename")

    def __init__(self, backend: InprocBackend, srv_typename: str, name: str) -> None:
        self._backend = backend
        self.srv_typename = srv_typename
        self.name = name

    def service_is_ready(self) -> bool:
        return self.name in self._backend._services

    def call_async(self, request: Any, callback: Callable[[Any], None] | None = None) -> None:
        """Queue ``request``; ``callback(response)`` runs at the same simulated instant."""
        backend = self._backend

        def _serve(req: Any) -> None:
            srv = backend._services.get(self.name)
            if srv is None:
                backend._waiting_calls.setdefault(self.name, []).append((req, callback))
                return
            response = _call_server(srv, req)
            if callback is not None:
                backend._pending.append((callback, response))

        backend._pending.append((_serve, request))
        if not backend._in_callback:
            backend._drain()


def _call_server(srv: InprocService, request: Any) -> Any:
    response = msg_class(srv.srv_typename + "_Response")(**_defaults(srv.srv_typename + "_Response"))
    out = srv.callback(request, response)
    return response if out is None else out


def _defaults(typename: str) -> dict[str, Any]:
    from wingtunnel.msgs.convert import default_fields
    return default_fields(typename)


class InprocNode:
    """A node of the in-process backend (implements :class:`wingtunnel.transport.port.Node`)."""

    def __init__(self, backend: InprocBackend, name: str, namespace: str,
                 parameters: Mapping[str, Any] | None) -> None:
        self._backend = backend
        self.name, self.namespace = validate_node_name(name, namespace)
        self._overrides = dict(parameters or {})
        self._timers: list[InprocTimer] = []
        self._subs: list[InprocSubscription] = []
        self._services: list[str] = []
        self.parameters: dict[str, Any] = {}
        self._logger = logging.getLogger(f"wingtunnel.node.{self.name}")
        self.destroyed = False

    @property
    def fully_qualified_name(self) -> str:
        return self.namespace.rstrip("/") + "/" + self.name

    def _resolve(self, name: str) -> str:
        return resolve_name(name, self.name, self.namespace)

    def create_publisher(self, typename: str, topic: str, qos: QoS = RELIABLE_QOS) -> InprocPublisher:
        t = self._backend._topic(self._resolve(topic), typename)
        return InprocPublisher(self._backend, t, qos)

    def publish_all(self, items: Sequence[tuple[Any, Any]]) -> None:
        """Publish the set one message after another (:meth:`Node.publish_all`)."""
        for pub, msg in items:
            pub.publish(msg)

    def create_subscription(self, typename: str, topic: str, callback: Callable[[Any], None],
                            qos: QoS = RELIABLE_QOS, *, wake: bool = True) -> InprocSubscription:
        # wake: ignored, every sample is delivered at its publishing instant (lockstep)
        backend = self._backend
        t = backend._topic(self._resolve(topic), typename)
        sub = InprocSubscription(t, callback)
        t.subs.append(sub)
        t.callbacks = tuple(s.callback for s in t.subs)
        self._subs.append(sub)
        if t.history and qos.durability == "transient_local":
            for msg in list(t.history)[-max(1, qos.depth):]:
                backend._pending.append((callback, msg))
            if not backend._in_callback:
                backend._drain()
        return sub

    def create_timer(self, period_s: float, callback: Callable[[], None], *,
                     first_due_ns: int | None = None) -> InprocTimer:
        be = self._backend
        timer = InprocTimer(timer_period_ns(period_s), callback, clock=lambda: be._now)
        self._timers.append(timer)
        self._backend._add_timer(timer, first_due_ns)
        return timer

    def create_service(self, srv_typename: str, name: str,
                       callback: Callable[[Any, Any], Any]) -> InprocService:
        full = self._resolve(name)
        msg_class(srv_typename + "_Request")
        srv = InprocService(srv_typename, full, callback)
        self._backend._add_service(srv)
        self._services.append(full)
        return srv

    def create_client(self, srv_typename: str, name: str) -> InprocClient:
        msg_class(srv_typename + "_Request")
        return InprocClient(self._backend, srv_typename, self._resolve(name))

    def now_ns(self) -> int:
        return self._backend._now

    def declare_parameters(self, schema: Sequence[Field], values: Mapping[str, Any] | None = None
                           ) -> dict[str, Any]:
        self.parameters = resolve_parameters(self.name, schema, values, self._overrides)
        return dict(self.parameters)

    def log(self, level: Literal["debug", "info", "warn", "error"], text: str) -> None:
        lvl = {"debug": logging.DEBUG, "info": logging.INFO, "warn": logging.WARNING,
               "error": logging.ERROR}[level]
        self._logger.log(lvl, "[%d.%09d] %s", *divmod(self._backend._now, 1_000_000_000), text)

    def destroy_node(self) -> None:
        """Remove this node: cancel its timers, drop its subscriptions and services (kill/restart tests)."""
        for timer in self._timers:
            timer.cancel()
        for sub in self._subs:
            t = sub._topic
            t.subs = [s for s in t.subs if s is not sub]
            t.callbacks = tuple(s.callback for s in t.subs)
        for name in self._services:
            self._backend._services.pop(name, None)
        self._timers.clear()
        self._subs.clear()
        self.destroyed = True


class InprocBackend:
    """Lockstep simulated-time backend (implements :class:`wingtunnel.transport.port.Backend`).

    Parameters
    ----------
    start_ns
        Initial simulated time.
    delivery
        ``"deferred"`` (default): messages are delivered FIFO after the publishing callback returns.
        ``"immediate"``: ``publish()`` calls the subscription callbacks synchronously (about three times
        less overhead per message; callbacks may then nest, still deterministic).
    """

    name = "inproc"

    def __init__(self, start_ns: int = 0, delivery: Literal["deferred", "immediate"] = "deferred") -> None:
        if delivery not in ("deferred", "immediate"):
            raise ValueError(f"delivery must be 'deferred' or 'immediate', got {delivery!r}")
        self.delivery = delivery
        self._now = int(start_ns)
        self._heap: list[tuple[int, int, InprocTimer]] = []
        self._order = itertools.count()
        self._topics: dict[str, _Topic] = {}
        self._services: dict[str, InprocService] = {}
        self._waiting_calls: dict[str, list[tuple[Any, Callable[[Any], None] | None]]] = {}
        self._pending: deque[tuple[Callable[[Any], None], Any]] = deque()
        self._in_callback = False
        self._stop = False
        self.nodes: list[InprocNode] = []
        self.events = 0

    # --- construction -------------------------------------------------------------------------------
    def create_node(self, name: str, namespace: str = "/",
                    parameters: Mapping[str, Any] | None = None) -> InprocNode:
        node = InprocNode(self, name, namespace, parameters)
        if any(n.fully_qualified_name == node.fully_qualified_name and not n.destroyed for n in self.nodes):
            raise ValueError(f"node {node.fully_qualified_name} exists already")
        self.nodes.append(node)
        return node

    def _topic(self, name: str, typename: str) -> _Topic:
        t = self._topics.get(name)
        if t is None:
            msg_class(typename)
            t = _Topic(name, typename)
            self._topics[name] = t
        elif t.typename != typename:
            raise TypeError(f"topic {name} has type {t.typename}, not {typename}")
        return t

    def _add_timer(self, timer: InprocTimer, first_due_ns: int | None = None) -> None:
        due = first_deadline(self._now, timer.period_ns, first_due_ns)
        heapq.heappush(self._heap, (due, next(self._order), timer))

    def _add_service(self, srv: InprocService) -> None:
        if srv.name in self._services:
            raise ValueError(f"service {srv.name} exists already")
        self._services[srv.name] = srv
        waiting = self._waiting_calls.pop(srv.name, [])
        for req, cb in waiting:
            response = _call_server(srv, req)
            if cb is not None:
                self._pending.append((cb, response))
        if waiting and not self._in_callback:
            self._drain()

    # --- running ------------------------------------------------------------------------------------
    def now_ns(self) -> int:
        """Current simulated time."""
        return self._now

    def topic_names_and_types(self) -> list[tuple[str, str]]:
        return sorted((t.name, t.typename) for t in self._topics.values())

    def call_service(self, name: str, request: Any) -> Any:
        """Call service ``name`` synchronously (outside any callback), return the response."""
        srv = self._services.get(name)
        if srv is None:
            raise KeyError(f"no service {name}")
        self._in_callback = True
        try:
            response = _call_server(srv, request)
        finally:
            self._in_callback = False
        self._drain()
        return response

    def _drain(self) -> None:
        pending = self._pending
        popleft = pending.popleft
        self._in_callback = True
        try:
            while pending:
                cb, msg = popleft()
                cb(msg)
        finally:
            self._in_callback = False

    def spin(self, until_ns: int | None = None) -> None:
        """Run every event due at or before ``until_ns`` (``None``: until :meth:`stop` or no timers left);
        afterwards ``now_ns() == until_ns``."""
        heap = self._heap
        heapreplace = heapq.heapreplace
        heappop = heapq.heappop
        pending = self._pending
        popleft = pending.popleft
        limit = until_ns if until_ns is not None else (1 << 62)
        self._stop = False
        events = 0
        self._in_callback = True
        try:
            while heap and not self._stop:
                due, order, timer = heap[0]
                if due > limit:
                    break
                if timer._cancelled:
                    heappop(heap)
                    continue
                if timer._restart_at >= 0:  # reset: the deadline moves to the reset instant + period
                    apply_reset(heap)
                    continue
                heapreplace(heap, (due + timer.period_ns, order, timer))
                self._now = due
                st = timer.stats
                st.fired += 1
                st.last_due_ns = st.last_start_ns = due
                timer.callback()
                events += 1
                while pending:
                    cb, msg = popleft()
                    cb(msg)
        finally:
            self._in_callback = False
            self.events += events
        if until_ns is not None and not self._stop and until_ns > self._now:
            self._now = until_ns

    def spin_for(self, duration_s: float) -> None:
        """Advance simulated time by ``duration_s``."""
        self.spin(self._now + round(duration_s * 1e9))

    def stop(self) -> None:
        """Make the running :meth:`spin` return after the current event."""
        self._stop = True

    def shutdown(self) -> None:
        self.stop()
        for node in self.nodes:
            if not node.destroyed:
                node.destroy_node()
        self._heap.clear()
        self._pending.clear()
