"""rclpy backend: the port's Node protocol on real ROS 2 (where ``import rclpy`` works).

Written against rclpy's documented API (Jazzy, rclpy 7.x): ``rclpy.init(args=, context=, domain_id=)``,
``rclpy.node.Node(..., context=, parameter_overrides=, automatically_declare_parameters_from_overrides=)``,
``create_publisher/create_subscription/create_timer/create_service/create_client``, a
``SingleThreadedExecutor``, ``QoSProfile``. Topic messages go as raw CDR both ways (``publish(bytes)``,
``create_subscription(..., raw=True)``), encoded and decoded by the dds backend's own generated CDR functions
(:mod:`wingtunnel.msgs.cdr`): in the default session on rclpy (controller off, 30 m/s, 10 s, idle machine)
this raised the plant's loop from 469 to 615 Hz of its 1 kHz and cut the controller's latency p99 from 22 to
12 ms; the executor bounds the rest. Services (and :func:`to_ros` / :func:`from_ros`) convert generically by
field name between the typestore dataclasses and the rclpy message classes (``pkg.msg.Type`` /
``pkg.srv.Type.Request``): numeric sequences as ``array.array``, fixed arrays as numpy arrays, nested messages
recursively.

Parameters: every override the node got from ROS (launch ``parameters=[yaml]``, ``--ros-args -p``,
``--params-file``) is auto-declared and read back with ``get_parameters_by_prefix("")``; nested keys arrive
dotted and are unflattened; a list/dict-valued schema field may be given as a YAML string (ROS parameters
cannot hold nested lists; :func:`~wingtunnel.transport.params.ros_parameter_value` makes that text for a
session's lists of dicts). A null value is no override (the schema default applies: rclpy cannot declare a
typed parameter from ``PARAMETER_NOT_SET``), and after validation every parameter in force is declared, so
``ros2 param get`` shows it (a null one without a value, dynamically typed: "Parameter not set"). rclpy's
own ``use_sim_time`` and ``start_type_description_service`` are not node parameters of ours and are skipped.
"""

from __future__ import annotations

import array
import importlib
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from typing import Any, Literal

import numpy as np
from rosbags.interfaces import Nodetype

from wingtunnel.config.schema import Field
from wingtunnel.msgs.convert import NUMPY_DTYPES, fields_of, make
from wingtunnel.msgs.typestore import msg_class
from wingtunnel.transport.params import (
    NOT_A_ROS_VALUE,
    flatten,
    parse_yaml_fields,
    resolve_parameters,
    ros_parameter_value,
    unflatten,
)
from wingtunnel.transport.port import RELIABLE_QOS, QoS, write_serialized_set
from wingtunnel.transport.timing import (
    DeadlineLoop,
    PeriodicTimer,
    TimerStats,
    first_deadline,
    timer_period_ns,
)

__all__ = ["RclpyBackend", "RclpyNode", "from_ros", "ros_class", "ros_srv_class", "to_ros"]

_PLACEHOLDER = "structure_needs_at_least_one_member"
_ROS_INTERNAL = ("use_sim_time", "start_type_description_service")
_TYPECODES = {"bool": None, "byte": None, "char": "B", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
              "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}


@cache
def ros_class(typename: str) -> Any:
    """The rclpy class of ``pkg/msg/T`` or ``pkg/srv/T_Request`` / ``_Response``."""
    pkg, kind, name = typename.split("/")
    mod = importlib.import_module(f"{pkg}.{kind}")
    if kind == "srv":
        base, _, part = name.rpartition("_")
        return getattr(getattr(mod, base), part)
    return getattr(mod, name)


@cache
def ros_srv_class(srv_typename: str) -> Any:
    """The rclpy service class of ``pkg/srv/T``."""
    pkg, _kind, name = srv_typename.split("/")
    return getattr(importlib.import_module(f"{pkg}.srv"), name)


def to_ros(msg: Any, typename: str) -> Any:
    """Typestore dataclass -> rclpy message instance."""
    cls = ros_class(typename)
    out = cls()
    for name, (kind, rest) in fields_of(typename):
        if name == _PLACEHOLDER:  # rosidl's member of an empty struct; rclpy hides it
            continue
        value = getattr(msg, name)
        if kind == Nodetype.BASE:
            if rest[0] == "byte" and not isinstance(value, bytes):  # rclpy holds ROS byte as bytes(1)
                value = bytes([int(value) & 0xFF])
            setattr(out, name, value)
        elif kind == Nodetype.NAME:
            setattr(out, name, to_ros(value, rest))
        else:
            sub, _n = rest
            if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_DTYPES:
                prim = sub[1][0]
                arr = np.asarray(value, dtype=NUMPY_DTYPES[prim])
                if kind == Nodetype.ARRAY:
                    setattr(out, name, arr)
                elif prim == "byte":
                    setattr(out, name, [bytes([int(v)]) for v in arr])
                elif prim == "bool":
                    setattr(out, name, [bool(v) for v in arr])
                else:
                    setattr(out, name, array.array(_TYPECODES[prim] or "B", arr.tobytes()))
            elif sub[0] == Nodetype.BASE:
                setattr(out, name, list(value))
            else:
                setattr(out, name, [to_ros(v, sub[1]) for v in value])
    return out


def from_ros(obj: Any, typename: str) -> Any:
    """rclpy message instance -> typestore dataclass."""
    values: dict[str, Any] = {}
    for name, (kind, rest) in fields_of(typename):
        value: Any = getattr(obj, name, 0) if name == _PLACEHOLDER else getattr(obj, name)
        if kind == Nodetype.BASE:
            if rest[0] == "byte" and isinstance(value, bytes):
                value = value[0]
            values[name] = value
        elif kind == Nodetype.NAME:
            values[name] = from_ros(value, rest)
        else:
            sub, _n = rest
            if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_DTYPES:
                items = [v[0] if isinstance(v, bytes) else v for v in value] if sub[1][0] == "byte" else value
                values[name] = np.array(items, dtype=NUMPY_DTYPES[sub[1][0]])
            elif sub[0] == Nodetype.BASE:
                values[name] = list(value)
            else:
                values[name] = [from_ros(v, sub[1]) for v in value]
    return msg_class(typename)(**values)


def _qos_profile(qos: QoS) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if qos.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=max(1, qos.depth),
        reliability=(ReliabilityPolicy.RELIABLE if qos.reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE),
    )


class RclpyPublisher:
    """Converts and publishes; ``published`` counts messages."""

    def __init__(self, pub: Any, topic: str, typename: str) -> None:
        from wingtunnel.msgs.cdr import encoder

        self._pub = pub
        self._publish_raw = pub.handle.publish_raw  # what Publisher.publish(bytes) calls, minus its checks
        self.topic = topic
        self.typename = typename
        self.published = 0
        self._serialize = encoder(typename)  # the dds backend's CDR encoder: rclpy publishes the bytes as-is

    def publish(self, msg: Any) -> None:
        self.write(self._serialize(msg))

    def serialize(self, msg: Any) -> bytes:
        """``msg`` as the CDR bytes :meth:`write` publishes."""
        return self._serialize(msg)

    def write(self, data: bytes) -> None:
        """Publish serialized ``data`` (:meth:`serialize`)."""
        self._publish_raw(data)
        self.published += 1

    def get_subscription_count(self) -> int:
        return int(self._pub.get_subscription_count())

    def all_acked(self) -> bool:
        """Whether every matched reliable reader has acknowledged everything published (does not wait)."""
        from rclpy.duration import Duration

        return bool(self._pub.wait_for_all_acked(Duration(nanoseconds=0)))


class RclpySubscription:
    def __init__(self, topic: str, typename: str) -> None:
        self.topic = topic
        self.typename = typename
        self.count = 0
        self.sub: Any = None


class RclpyTimer:
    """rclpy timer with lateness statistics against its own absolute schedule."""

    def __init__(self, node: Any, period_ns: int, callback: Callable[[], None]) -> None:
        self.period_ns = period_ns
        self.period_s = period_ns / 1e9
        self.stats = TimerStats(period_ns)
        self._callback = callback
        self._due = time.monotonic_ns() + period_ns
        self.timer = node.create_timer(self.period_s, self._fire)

    def _fire(self) -> None:
        now = time.monotonic_ns()
        if now - self._due >= self.period_ns:  # rcl skipped whole periods
            skipped = (now - self._due) // self.period_ns
            self.stats.missed += skipped
            self._due += skipped * self.period_ns
        self.stats.record(self._due, now)
        self._due += self.period_ns
        self._callback()

    def cancel(self) -> None:
        self.timer.cancel()

    def reset(self) -> None:
        """rclpy's ``Timer.reset``: the period restarts now."""
        self.timer.reset()
        self._due = time.monotonic_ns() + self.period_ns

    def is_canceled(self) -> bool:
        return bool(self.timer.is_canceled())


class RclpyClient:
    def __init__(self, client: Any, srv_typename: str) -> None:
        self._client = client
        self.srv_typename = srv_typename

    def service_is_ready(self) -> bool:
        return bool(self._client.service_is_ready())

    def call_async(self, request: Any, callback: Callable[[Any], None] | None = None) -> None:
        future = self._client.call_async(to_ros(request, self.srv_typename + "_Request"))
        if callback is not None:
            resp_type = self.srv_typename + "_Response"
            future.add_done_callback(lambda f: callback(from_ros(f.result(), resp_type)))


class RclpyNode:
    """A port Node over ``rclpy.node.Node``."""

    def __init__(self, backend: RclpyBackend, name: str, namespace: str,
                 parameters: Mapping[str, Any] | None) -> None:
        from rclpy.node import Node as _RosNode
        from rclpy.parameter import Parameter

        overrides = [Parameter(k, value=r) for k, v in flatten(dict(parameters or {})).items()
                     if (r := ros_parameter_value(v)) is not NOT_A_ROS_VALUE]
        if backend.use_sim_time:
            overrides.append(Parameter("use_sim_time", value=True))
        self.ros = _RosNode(name, namespace=namespace, context=backend.context,
                            parameter_overrides=overrides,
                            automatically_declare_parameters_from_overrides=True)
        self.name = self.ros.get_name()
        self.namespace = self.ros.get_namespace()
        self._backend = backend
        self._system_clock = not backend.use_sim_time
        self._timers: list[RclpyTimer | PeriodicTimer] = []
        self.parameters: dict[str, Any] = {}

    def create_publisher(self, typename: str, topic: str, qos: QoS = RELIABLE_QOS) -> RclpyPublisher:
        pub = self.ros.create_publisher(ros_class(typename), topic, _qos_profile(qos))
        return RclpyPublisher(pub, pub.topic_name, typename)

    def publish_all(self, items: Sequence[tuple[Any, Any]]) -> None:
        """Serialize every message of the set, then publish them back to back (:meth:`Node.publish_all`)."""
        write_serialized_set(items)

    def create_subscription(self, typename: str, topic: str, callback: Callable[[Any], None],
                            qos: QoS = RELIABLE_QOS, *, wake: bool = True) -> RclpySubscription:
        # wake: ignored (rcl's wait set holds every subscription: each sample is dispatched on arrival)
        from wingtunnel.msgs.cdr import decoder

        holder = RclpySubscription(topic, typename)
        decode = decoder(typename)

        def _cb(raw: bytes) -> None:  # raw CDR (as on the wire), decoded by the dds backend's decoder
            holder.count += 1
            callback(decode(raw))

        holder.sub = self.ros.create_subscription(ros_class(typename), topic, _cb, _qos_profile(qos),
                                                  raw=True)
        holder.topic = holder.sub.topic_name
        self._backend._entities_changed()
        return holder

    def create_raw_subscription(self, typename: str, topic: str, callback: Callable[[bytes, int], None],
                                qos: QoS = RELIABLE_QOS, *, wake: bool = True) -> RclpySubscription:
        """Subscribe without decoding: ``callback(cdr_bytes, source_timestamp_ns)`` per sample, the bytes as
        rmw delivered them (the bag recorder writes them as they came, as rosbag2 does). ``wake``: ignored."""
        holder = RclpySubscription(topic, typename)

        def _take(taken: tuple[bytes, dict[str, int]]) -> None:  # (message, message_info) of a raw take
            holder.count += 1
            callback(taken[0], int(taken[1].get("source_timestamp", 0)))

        def _cb(raw: bytes) -> None:  # rclpy's executor took it (the loop's housekeeping spin): no info
            holder.count += 1
            callback(raw, 0)

        holder.sub = self.ros.create_subscription(ros_class(typename), topic, _cb, _qos_profile(qos),
                                                  raw=True)
        holder.sub._wingtunnel_take = _take  # the loop hands it the whole take
        holder.topic = holder.sub.topic_name
        self._backend._entities_changed()
        return holder

    def create_timer(self, period_s: float, callback: Callable[[], None], *,
                     first_due_ns: int | None = None) -> RclpyTimer | PeriodicTimer:
        period_ns = timer_period_ns(period_s)
        if self._backend.use_sim_time:
            # timers on the ROS clock (/clock): rcl timers, spun by the executor; rcl timers start at
            # creation, so first_due_ns is not applied (best effort, see the port)
            timer: RclpyTimer | PeriodicTimer = RclpyTimer(self.ros, period_ns, callback)
        else:
            timer = PeriodicTimer(period_ns, callback, clock=time.monotonic_ns)
            self._backend._add_timer(timer, first_due_ns)
        self._timers.append(timer)
        return timer

    def create_service(self, srv_typename: str, name: str, callback: Callable[[Any, Any], Any]) -> Any:
        service_type = ros_srv_class(srv_typename)
        req_t, resp_t = srv_typename + "_Request", srv_typename + "_Response"

        def _cb(request: Any, response: Any) -> Any:
            out = callback(from_ros(request, req_t), from_ros(response, resp_t))
            return to_ros(out, resp_t) if out is not None else response

        srv = self.ros.create_service(service_type, name, _cb)
        self._backend._entities_changed()
        return srv

    def create_client(self, srv_typename: str, name: str) -> RclpyClient:
        client = RclpyClient(self.ros.create_client(ros_srv_class(srv_typename), name), srv_typename)
        self._backend._entities_changed()
        return client

    def now_ns(self) -> int:
        """ROS time: the system clock (``time.time_ns``, what rclpy's ROS clock reads without
        ``use_sim_time``, at a seventh of ``get_clock().now()``'s 7 µs), or the node's clock on ``/clock``."""
        if self._system_clock:
            return time.time_ns()
        return int(self.ros.get_clock().now().nanoseconds)

    def declare_parameters(self, schema: Sequence[Field], values: Mapping[str, Any] | None = None
                           ) -> dict[str, Any]:
        raw = {k: p.value for k, p in self.ros.get_parameters_by_prefix("").items()
               if k not in _ROS_INTERNAL and not k.startswith("qos_overrides.")}
        overrides = parse_yaml_fields(schema, unflatten(raw))
        self.parameters = resolve_parameters(self.name, schema, values, overrides)
        # every parameter in force is a ROS parameter of the node, so `ros2 param get` shows it; a null (no
        # value) is declared without one (dynamically typed, as rclpy requires): "Parameter not set"
        from rcl_interfaces.msg import ParameterDescriptor

        for key, value in flatten(self.parameters).items():
            if self.ros.has_parameter(key):  # an override, declared from it already
                continue
            r = ros_parameter_value(value)
            if r is NOT_A_ROS_VALUE:
                self.ros.declare_parameter(key, None, ParameterDescriptor(dynamic_typing=True))
            else:
                self.ros.declare_parameter(key, r)
        return dict(self.parameters)

    def log(self, level: Literal["debug", "info", "warn", "error"], text: str) -> None:
        """Log through rcutils (console, log file and ``/rosout``, as every rclpy log call), without rclpy's
        ``RcutilsLogger.log`` front: it identifies the caller with ``inspect.getframeinfo``, which reads the
        caller's source lines (30 ms at the first call, 0.7 ms every call after: the plant's "simulation
        started" and the controller's first-samples warning stalled both loops for ~80 ms at the start,
        and a stopper deployed on sensor_timeout); this call costs 0.02-0.09 ms."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.logging import LoggingSeverity

        severity = {"debug": LoggingSeverity.DEBUG, "info": LoggingSeverity.INFO,
                    "warn": LoggingSeverity.WARN, "error": LoggingSeverity.ERROR}[level]
        logger = self.ros.get_logger()
        if not logger.is_enabled_for(severity):
            return
        frame = sys._getframe(1)
        _rclpy.rclpy_logging_rcutils_log(severity, logger.name, text, frame.f_code.co_name,
                                         frame.f_code.co_filename, frame.f_lineno)

    def destroy_node(self) -> None:
        self._backend._executor.remove_node(self.ros)
        self.ros.destroy_node()
        self._backend._entities_changed()


class RclpyBackend:
    """A private rclpy context spun by the wall-clock backends' one scheduler (implements the port's Backend).

    Without ``use_sim_time`` the backend does not spin rclpy's executor per message: timers are
    :class:`~wingtunnel.transport.timing.PeriodicTimer` on the
    :class:`~wingtunnel.transport.timing.DeadlineLoop` the dds backend runs (absolute deadlines,
    ``first_due_ns`` applied), and between deadlines one rcl wait set (built once per change of the node
    graph: every topic subscription, service and client, and a guard condition for :meth:`stop`) is waited
    on; the topic subscriptions that are ready are drained with raw takes (``take_message(..., raw=True)``)
    into their callbacks. Services, clients, their futures and rclpy's own waitables are left to a
    ``SingleThreadedExecutor``, spun without waiting when a service or client is ready and every 50 ms.
    rclpy's executor rebuilds its wait set from every entity of every node on each ``spin_once``, which at
    the plant's 1 kHz (five publishers, a command subscription) and the stopper's ~2.7k messages/s was the
    loop's bound. With ``use_sim_time`` (timers on ``/clock``) the executor spins as before.

    Parameters
    ----------
    args
        Command-line arguments for ``rclpy.init`` (``--ros-args ...`` from launch).
    domain_id
        ROS domain (``ROS_DOMAIN_ID`` when ``None``).
    use_sim_time
        Set ``use_sim_time`` on every node (clock from ``/clock``).
    """

    name = "rclpy"

    def __init__(self, args: Sequence[str] | None = None, domain_id: int | None = None,
                 use_sim_time: bool = False) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.impl.implementation_singleton import rclpy_implementation
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        # rclpy's own SIGINT/SIGTERM handlers are not installed: the runner's handlers stop spin() cleanly.
        rclpy.init(args=list(args) if args is not None else None, context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._rclpy = rclpy_implementation
        self.use_sim_time = use_sim_time
        self.nodes: list[RclpyNode] = []
        self._stop = threading.Event()
        self._guard = rclpy_implementation.GuardCondition(self.context.handle)
        self._loop = DeadlineLoop(self._wait, self._housekeeping)
        self._wait_set: Any = None
        # (handle, type, raw, callback, whole): ``whole`` callbacks get the (message, info) pair of the take
        self._subs: list[tuple[Any, Any, bool, Callable[[Any], None], bool]] = []
        self._by_pointer: dict[int, tuple[Any, Any, bool, Callable[[Any], None], bool]] = {}
        self._srv_handles: list[Any] = []
        self._cli_handles: list[Any] = []

    def create_node(self, name: str, namespace: str = "/",
                    parameters: Mapping[str, Any] | None = None) -> RclpyNode:
        node = RclpyNode(self, name, namespace, parameters)
        self._executor.add_node(node.ros)
        self.nodes.append(node)
        self._entities_changed()
        return node

    def now_ns(self) -> int:
        if self.nodes:
            return self.nodes[0].now_ns()
        return time.time_ns()

    # --- the fast loop ------------------------------------------------------------------------------
    def _entities_changed(self) -> None:
        self._wait_set = None  # rebuilt by the next wait

    def _build_wait_set(self) -> Any:
        subs: list[tuple[Any, Any, bool, Callable[[Any], None], bool]] = []
        srvs: list[Any] = []
        clis: list[Any] = []
        for node in self.nodes:
            # ours are raw (bytes to our decoder); any other keeps its own setting
            # a raw subscription of ours takes the whole (message, info) pair (for its source timestamp)
            for s in node.ros.subscriptions:
                whole = getattr(s, "_wingtunnel_take", None)
                subs.append((s.handle, s.msg_type, s.raw, whole or s.callback, whole is not None))
            srvs.extend(s.handle for s in node.ros.services)
            clis.extend(c.handle for c in node.ros.clients)
        self._subs, self._srv_handles, self._cli_handles = subs, srvs, clis
        self._by_pointer = {e[0].pointer: e for e in subs}
        self._wait_set = self._rclpy.WaitSet(len(subs), 1, 0, len(clis), len(srvs), 0, self.context.handle)
        return self._wait_set

    def _wait(self, timeout_ns: int) -> int:
        """One rcl wait of up to ``timeout_ns``; drain the topic subscriptions that are ready (raw takes into
        their callbacks) and hand ready services and clients to the executor. Returns the samples taken."""
        ws = self._wait_set if self._wait_set is not None else self._build_wait_set()
        ws.clear_entities()
        for h, *_ in self._subs:
            ws.add_subscription(h)
        for h in self._srv_handles:
            ws.add_service(h)
        for h in self._cli_handles:
            ws.add_client(h)
        ws.add_guard_condition(self._guard)
        ws.wait(timeout_ns)
        n = 0
        by_pointer = self._by_pointer
        for ptr in ws.get_ready_entities("subscription"):
            h, msg_type, raw, callback, whole = by_pointer[ptr]
            while (taken := h.take_message(msg_type, raw)) is not None:
                callback(taken if whole else taken[0])
                n += 1
        if (self._srv_handles and ws.get_ready_entities("service")) or (
                self._cli_handles and ws.get_ready_entities("client")):
            self._spin_executor()
        return n

    def _spin_executor(self) -> None:
        """Let rclpy's executor serve what is ready: a request or response, then the future's callbacks."""
        for _ in range(4):
            self._executor.spin_once(timeout_sec=0)

    def _housekeeping(self, now: int) -> None:
        self._loop.next_housekeeping_ns = now + 50_000_000
        if not self.context.ok():
            self._stop.set()
            return
        self._executor.spin_once(timeout_sec=0)  # anything not in the wait set (waitables, tasks)

    def _add_timer(self, timer: PeriodicTimer, first_due_ns: int | None) -> None:
        mono, ros = time.monotonic_ns(), self.now_ns()
        self._loop.add(timer, first_deadline(ros, timer.period_ns, first_due_ns) - ros + mono)

    def _run(self, until_mono_ns: int | None) -> None:
        self._stop.clear()
        if self.use_sim_time:
            while not self._stop.is_set() and self.context.ok() and (
                    until_mono_ns is None or time.monotonic_ns() < until_mono_ns):
                left = 0.05 if until_mono_ns is None else (until_mono_ns - time.monotonic_ns()) / 1e9
                self._executor.spin_once(timeout_sec=min(0.05, max(0.0, left)))
        else:
            self._loop.run(self._stop, until_mono_ns)

    def spin(self, until_ns: int | None = None) -> None:
        """Spin until the node clock reaches ``until_ns`` (``None``: until :meth:`stop` or shutdown)."""
        if until_ns is None:
            self._run(None)
        elif self.use_sim_time:
            self._stop.clear()
            while not self._stop.is_set() and self.context.ok() and self.now_ns() < until_ns:
                self._executor.spin_once(timeout_sec=0.05)
        else:
            self._run(time.monotonic_ns() + max(0, until_ns - self.now_ns()))

    def spin_for(self, duration_s: float) -> None:
        self._run(time.monotonic_ns() + int(duration_s * 1e9))

    def stop(self) -> None:
        """Make :meth:`spin` return (thread- and signal-safe)."""
        self._stop.set()
        try:
            self._guard.trigger_guard_condition()
        except Exception:  # pragma: no cover - context already shut down
            pass

    def shutdown(self) -> None:
        """Stop spinning; every sample written reaches every matched reliable reader before the writers go
        (at most 1 s in all, as on dds: a recorder lost the plant's last ~70 ms of lasers); then destroy the
        nodes and the context."""
        from rclpy.duration import Duration

        self._stop.set()
        t_end = time.monotonic_ns() + 1_000_000_000
        for node in self.nodes:
            for pub in node.ros.publishers:
                left = t_end - time.monotonic_ns()
                if left <= 0:
                    break
                try:
                    pub.wait_for_all_acked(Duration(nanoseconds=left))
                except Exception:  # pragma: no cover - a publisher already gone
                    pass
        for node in self.nodes:
            try:
                node.destroy_node()
            except Exception:  # pragma: no cover - already destroyed
                pass
        self.nodes.clear()
        self._wait_set = None
        self._executor.shutdown()
        self.context.try_shutdown()

    @staticmethod
    def make(typename: str, **values: Any) -> Any:
        """Shortcut to :func:`wingtunnel.msgs.convert.make`."""
        return make(typename, **values)
