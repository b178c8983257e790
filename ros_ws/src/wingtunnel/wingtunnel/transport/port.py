"""The transport port: the small slice of rclpy that nodes are written against.

Node code (``wingtunnel.nodes``) sees only these protocols. Backends implement them:

- ``wingtunnel.transport.inproc`` — one process, lockstep on simulated time, deterministic;
- ``wingtunnel.transport.dds``    — Cyclone DDS (``cyclonedds`` from PyPI) with ROS 2's wire conventions;
- ``wingtunnel.transport.rclpy_backend`` — real rclpy, where it imports.

Messages are the dataclasses of :data:`wingtunnel.msgs.typestore.TYPESTORE` on every backend; a backend
converts at its edge (CDR bytes on dds, rclpy message classes on rclpy).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from wingtunnel.config.schema import Field
from wingtunnel.transport.timing import TimerStats

__all__ = [
    "LATCHED_QOS",
    "RELIABLE_QOS",
    "SENSOR_QOS",
    "Backend",
    "Client",
    "Node",
    "Publisher",
    "QoS",
    "SerializingPublisher",
    "Subscription",
    "Timer",
    "write_serialized_set",
]


@dataclass(frozen=True)
class QoS:
    """A ROS 2 QoS profile (the parts we use)."""

    depth: int = 10
    reliability: Literal["reliable", "best_effort"] = "reliable"
    durability: Literal["volatile", "transient_local"] = "volatile"
    history: Literal["keep_last", "keep_all"] = "keep_last"


RELIABLE_QOS = QoS()
SENSOR_QOS = QoS(depth=10, reliability="reliable")
LATCHED_QOS = QoS(depth=1, reliability="reliable", durability="transient_local")


class Publisher(Protocol):
    def publish(self, msg: Any) -> None: ...


class SerializingPublisher(Publisher, Protocol):
    """A publisher that sends bytes (dds, rclpy): ``publish(msg)`` is ``write(serialize(msg))``."""

    def serialize(self, msg: Any) -> bytes: ...

    def write(self, data: bytes) -> None: ...


def write_serialized_set(items: Sequence[tuple[SerializingPublisher, Any]]) -> None:
    """Serialize every message of ``items``, then write them in order: the set leaves back to back, with no
    message building between two writes (:meth:`Node.publish_all` on dds and rclpy)."""
    data = [pub.serialize(msg) for pub, msg in items]
    for (pub, _), d in zip(items, data, strict=True):
        pub.write(d)


class Subscription(Protocol):
    topic: str


class Client(Protocol):
    """A service client (rclpy's ``create_client``)."""

    def call_async(self, request: Any, callback: Callable[[Any], None]) -> None:
        """Send ``request``; ``callback(response)`` runs on the node's executor when the reply arrives."""
        ...


class Timer(Protocol):
    """A periodic timer on absolute deadlines of the node's clock; ``stats`` has the deadline and the start
    of its latest callback (``last_due_ns``, ``last_start_ns``, on the timer's own clock)."""

    period_s: float
    stats: TimerStats

    def cancel(self) -> None: ...

    def reset(self) -> None:
        """Restart the period now: the next deadline is now + period (rclpy's ``Timer.reset``; a watchdog
        timer kicked by each input fires only when the inputs stop)."""
        ...


class Node(Protocol):
    """What a node may do. Names follow rclpy."""

    name: str

    def create_publisher(self, typename: str, topic: str, qos: QoS = RELIABLE_QOS) -> Publisher: ...

    def create_subscription(self, typename: str, topic: str, callback: Callable[[Any], None],
                            qos: QoS = RELIABLE_QOS, *, wake: bool = True) -> Subscription:
        """Subscribe ``callback(msg)`` to ``topic``. ``wake=False``: an input the node only reads at its own
        timer or at another subscription's callback (a plant's command, read at its tick). Its samples do not
        wake the process: they are dispatched when it wakes anyway, before the timers and subscriptions that
        run then. A backend may ignore it (rclpy and inproc do: every sample is dispatched on arrival)."""
        ...

    def publish_all(self, items: Sequence[tuple[Any, Any]]) -> None:
        """Publish each ``(publisher, message)`` of ``items``, in order, as one set (a plant's sample
        instant). A backend that serializes may serialize them all before it writes the first (dds, rclpy):
        the set then leaves back to back, with no message building between two writes (docs/benchmarks.md,
        twenty-second session); inproc publishes them one after another."""
        ...

    def create_timer(self, period_s: float, callback: Callable[[], None], *,
                     first_due_ns: int | None = None) -> Timer:
        """A periodic timer; its deadlines are ``first_due_ns + k period`` on the node clock when given (the
        first one still ahead; rclpy: best effort, rcl timers start at creation), else creation + k period."""
        ...

    def create_service(self, srv_typename: str, name: str,
                       callback: Callable[[Any, Any], Any]) -> object: ...

    def create_client(self, srv_typename: str, name: str) -> Client: ...

    def now_ns(self) -> int:
        """The node clock in nanoseconds (simulated time on inproc and with use_sim_time)."""
        ...

    def declare_parameters(self, schema: Sequence[Field], values: Mapping[str, Any] | None = None
                           ) -> dict[str, Any]:
        """Validate this node's parameters against ``schema`` (one-line ConfigError on a bad key)."""
        ...

    def log(self, level: Literal["debug", "info", "warn", "error"], text: str) -> None: ...


class Backend(Protocol):
    name: str

    def create_node(self, name: str, namespace: str = "/",
                    parameters: Mapping[str, Any] | None = None) -> Node: ...

    def spin(self, until_ns: int | None = None) -> None: ...

    def shutdown(self) -> None: ...
