"""Cyclone DDS backend (``cyclonedds`` from PyPI) speaking ROS 2's wire conventions, as rmw_cyclonedds_cpp.

One :class:`DdsBackend` is one DDS participant (like one rclpy context); it may hold several nodes. What a
ROS 2 Jazzy system sees (``ros2 topic list -t``, ``ros2 node list``, ``ros2 topic echo``):

- topics ``rt/<ros name>`` with DDS types ``pkg::msg::dds_::Type_`` generated from the typestore
  (:mod:`wingtunnel.msgs.idl`; final, XCDR1; data representation policy XCDR1 only);
- endpoint USER_DATA ``typehash=RIHS01_<sha256>;`` and participant USER_DATA ``enclave=/;``;
- QoS as ``create_readwrite_qos`` in rmw_node.cpp: history, reliability, durability (transient local with a
  matching durability service), autodispose off, automatic liveliness;
- ``ros_discovery_info`` (ParticipantEntitiesInfo, reliable, transient local, keep last 1) republished on
  every new endpoint, so ROS tools list our nodes and their endpoints;
- services: ``rq/<name>Request`` / ``rr/<name>Reply`` carrying Cyclone's request header (client guid uint64 =
  the client's request-writer instance handle, sequence int64) in front of the request/response fields,
  ``clientid=`` / ``serviceid=`` USER_DATA as rmw_cyclonedds sets them.

Payloads are encoded/decoded by :mod:`wingtunnel.msgs.cdr` (codecs generated from the typestore, 2-3x
faster than rosbags' CDR and ~10x faster than cyclonedds-python's own serializer for these types) and written
as raw CDR; the generated IDL types are what the topics are created with. Tests check that the IDL types,
the fast codec and rosbags give identical bytes for every session type.

Execution is single threaded: :meth:`DdsBackend.spin` waits on a WaitSet (every reader's ReadCondition and a
GuardCondition) until the next timer deadline, dispatches received samples to subscription callbacks, and runs
timers on absolute deadlines of the monotonic clock (``next += period``; a callback finishing after the next
deadline counts as a deadline miss and the missed deadlines are skipped). ``now_ns()`` is ROS time: the system
clock, or with ``use_sim_time`` the latest ``/clock`` (timers then run on simulated time and fire as
``/clock`` passes their deadlines).
"""

from __future__ import annotations

import ctypes
import heapq
import itertools
import logging
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

from cyclonedds._clayer import ddspy_take as _ddspy_take
from cyclonedds._clayer import ddspy_write
from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsParticipant
from cyclonedds.core import (
    GuardCondition,
    InstanceState,
    Policy,
    Qos,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.internal import load_cyclonedds
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from wingtunnel.config.schema import Field
from wingtunnel.msgs.cdr import decoder, encoder
from wingtunnel.msgs.convert import make
from wingtunnel.msgs.discovery import DISCOVERY_TOPIC, DISCOVERY_TYPE, NodeEntities, build_info, parse_info
from wingtunnel.msgs.hashes import ros_type_hash
from wingtunnel.msgs.idl import idl_service_type, idl_type
from wingtunnel.msgs.topics import CLOCK_QOS
from wingtunnel.msgs.typestore import TYPESTORE, msg_class
from wingtunnel.transport.cyclone_config import CycloneConfig, default_domain_id, loopback_config
from wingtunnel.transport.names import dds_service_topics, dds_topic, resolve_name, validate_node_name
from wingtunnel.transport.params import resolve_parameters
from wingtunnel.transport.port import RELIABLE_QOS, QoS, write_serialized_set
from wingtunnel.transport.timing import (
    DeadlineLoop,
    PeriodicTimer,
    first_deadline,
    next_due,
    timer_period_ns,
)

__all__ = ["DdsBackend", "DdsNode", "dds_qos"]

_ANY = SampleState.Any | ViewState.Any | InstanceState.Any
_INFINITE_NS = 0x7FFFFFFFFFFFFFFF
_SERVICES_QOS = QoS(depth=10, reliability="reliable", durability="volatile")
_DISCOVERY_QOS = QoS(depth=1, reliability="reliable", durability="transient_local")
_BATCH = 64


def _take_signature() -> int:
    """Arguments of the binding's ``ddspy_take``: 3 (reader, mask, n) on cyclonedds >= 0.11, 2 (reader, n) on
    0.10 (the binding built against Debian's security-capable Cyclone, ``./dev.sh setup --secure``)."""
    try:
        _ddspy_take(0, _ANY, 1)
    except TypeError:
        return 2
    return 3


if _take_signature() == 3:
    ddspy_take = _ddspy_take
else:  # 0.10 takes every sample state; our readers take all anyway

    def ddspy_take(ref: int, mask: int, n: int) -> Any:
        return _ddspy_take(ref, n)


_LIB = load_cyclonedds()


def _matched(fn: Any, entity: Any) -> int:
    """Matched readers of a writer / writers of a reader (``dds_get_matched_subscriptions`` /
    ``_publications`` with no buffer return the count; the 0.10 binding has no Python wrapper for them)."""
    n = int(fn(ctypes.c_int32(entity._ref), None, ctypes.c_size_t(0)))
    return max(n, 0)


def _instance_handle(entity: Any) -> int:
    """``dds_get_instance_handle`` (the 0.10 binding's wrapper returns bytes): the client guid rmw uses."""
    handle = ctypes.c_uint64(0)
    if _LIB.dds_get_instance_handle(ctypes.c_int32(entity._ref), ctypes.byref(handle)) < 0:
        raise RuntimeError("dds_get_instance_handle failed")
    return int(handle.value)


def dds_qos(qos: QoS, user_data: bytes, *, writer: bool) -> Qos:
    """The Cyclone QoS of a ROS endpoint (rmw_node.cpp ``create_readwrite_qos``)."""
    policies: list[Any] = []
    if qos.history == "keep_all":
        policies.append(Policy.History.KeepAll)
    else:
        policies.append(Policy.History.KeepLast(depth=max(1, int(qos.depth))))
    if qos.reliability == "reliable":
        # rmw uses an infinite max_blocking_time; keep-last writers never block on loopback anyway.
        policies.append(Policy.Reliability.Reliable(max_blocking_time=_INFINITE_NS))
    else:
        policies.append(Policy.Reliability.BestEffort)
    if qos.durability == "transient_local":
        policies.append(Policy.Durability.TransientLocal)
        hist = (Policy.History.KeepAll if qos.history == "keep_all"
                else Policy.History.KeepLast(depth=max(1, int(qos.depth))))
        policies.append(Policy.DurabilityService(cleanup_delay=0, history=hist, max_samples=-1,
                                                 max_instances=-1, max_samples_per_instance=-1))
    else:
        policies.append(Policy.Durability.Volatile)
    policies.append(Policy.Liveliness.Automatic(lease_duration=_INFINITE_NS))
    policies.append(Policy.DataRepresentation(use_cdrv0_representation=True))
    policies.append(Policy.Userdata(data=user_data))
    if writer:
        policies.append(Policy.WriterDataLifecycle(autodispose=False))
    return Qos(*policies)


_DOMAINS: dict[int, tuple[str, Domain]] = {}


def _domain(domain_id: int, xml: str) -> Domain:
    """One Cyclone domain per id and process (a second with another configuration is refused)."""
    known = _DOMAINS.get(domain_id)
    if known is not None:
        if known[0] != xml:
            raise RuntimeError(f"DDS domain {domain_id} already configured differently in this process")
        return known[1]
    dom = Domain(domain_id, xml)
    _DOMAINS[domain_id] = (xml, dom)
    return dom


def _pad4(data: bytes) -> bytes:
    rem = len(data) & 3
    return data + b"\0" * (4 - rem) if rem else data


def _csid_string(data: bytes) -> str:
    """rmw_cyclonedds ``csid_to_string``: first byte 2-digit hex, then ``.``-separated unpadded hex."""
    return f"{data[0]:02x}" + "".join(f".{b:x}" for b in data[1:])


class DdsPublisher:
    """Writer of one ROS topic."""

    __slots__ = ("_ref", "_serialize", "published", "qos", "topic", "typename", "writer")

    def __init__(self, writer: DataWriter, topic: str, typename: str, qos: QoS) -> None:
        self.writer = writer
        self._ref = writer._ref
        self.topic = topic
        self.typename = typename
        self.qos = qos
        self.published = 0
        self._serialize = encoder(typename)

    def publish(self, msg: Any) -> None:
        """Serialize (CDR, typestore) and write ``msg``."""
        self.write(self.serialize(msg))

    def serialize(self, msg: Any) -> bytes:
        """``msg`` as the CDR bytes :meth:`write` sends (padded to 4 bytes)."""
        data = self._serialize(msg)
        rem = len(data) & 3
        return data + b"\0" * (4 - rem) if rem else data

    def write(self, data: bytes) -> None:
        """Write serialized ``data`` (:meth:`serialize`)."""
        ret = ddspy_write(self._ref, data)
        if ret < 0:
            raise RuntimeError(f"DDS write on {self.topic} failed ({ret})")
        self.published += 1

    def get_subscription_count(self) -> int:
        """Number of matched DDS readers."""
        return _matched(_LIB.dds_get_matched_subscriptions, self.writer)

    def all_acked(self) -> bool:
        """Whether every matched reliable reader has acknowledged everything written (does not wait)."""
        # the C call itself: cyclonedds-python's wait_for_acks raises AttributeError on a timeout (11.0.1: it
        # names Exception.DDS_RETCODE_TIMEOUT); 0 is DDS_RETCODE_OK, a timeout is DDS_RETCODE_TIMEOUT
        return bool(self.writer._wait_for_acks(self._ref, 0) == 0)


class DdsSubscription:
    """Reader of one ROS topic; ``count`` received, ``last_source_timestamp_ns`` of the latest sample."""

    __slots__ = ("_ref", "callback", "condition", "count", "decode", "last_source_timestamp_ns", "reader",
                 "topic", "typename")

    def __init__(self, reader: DataReader, topic: str, typename: str,
                 callback: Callable[[Any], None]) -> None:
        self.reader = reader
        self._ref = reader._ref
        self.topic = topic
        self.typename = typename
        self.callback = callback
        self.decode = decoder(typename)
        self.condition = ReadCondition(reader, _ANY)
        self.count = 0
        self.last_source_timestamp_ns = 0

    def get_publisher_count(self) -> int:
        return _matched(_LIB.dds_get_matched_publications, self.reader)


class DdsTimer(PeriodicTimer):
    """Periodic timer on absolute deadlines (monotonic clock, or simulated time with ``use_sim_time``)."""

    __slots__ = ()


class DdsService:
    """Service server: request reader + reply writer with Cyclone's request header."""

    def __init__(self, backend: DdsBackend, node: DdsNode, srv_typename: str, name: str,
                 callback: Callable[[Any, Any], Any]) -> None:
        self.srv_typename = srv_typename
        self.name = name
        self.callback = callback
        self._req_type = srv_typename + "_Request"
        self._resp_type = srv_typename + "_Response"
        rq, rr = dds_service_topics(name)
        sid = backend._next_csid()
        ud = f"serviceid={_csid_string(sid)};".encode()
        self.reader = backend._reader(rq, self._req_type, _SERVICES_QOS, extra_user_data=ud)
        self.writer = backend._writer(rr, self._resp_type, _SERVICES_QOS, extra_user_data=ud)
        self.calls = 0
        backend._add_raw_reader(self.reader, self._on_request)
        node._entities.readers.append(self.reader.guid.bytes)
        node._entities.writers.append(self.writer.guid.bytes)

    def _on_request(self, data: bytes, info: Any) -> None:
        endian = "<" if data[1] & 1 else ">"
        guid, seq = struct.unpack_from(endian + "Qq", data, 4)
        request = TYPESTORE.deserialize_cdr(data[:4] + data[20:], self._req_type)
        response = make(self._resp_type)
        out = self.callback(request, response)
        response = response if out is None else out
        payload = bytes(TYPESTORE.serialize_cdr(response, self._resp_type))
        head = payload[:4] + struct.pack("<Qq" if payload[1] & 1 else ">Qq", guid, seq)
        ret = ddspy_write(self.writer._ref, _pad4(head + payload[4:]))
        if ret < 0:
            raise RuntimeError(f"DDS reply on {self.name} failed ({ret})")
        self.calls += 1


class DdsClient:
    """Service client: ``call_async(request, callback)``; replies dispatched by :meth:`DdsBackend.spin`."""

    def __init__(self, backend: DdsBackend, node: DdsNode, srv_typename: str, name: str) -> None:
        self.srv_typename = srv_typename
        self.name = name
        self._req_type = srv_typename + "_Request"
        self._resp_type = srv_typename + "_Response"
        rq, rr = dds_service_topics(name)
        cid = backend._next_csid()
        ud = f"clientid={_csid_string(cid)};".encode()
        self.writer = backend._writer(rq, self._req_type, _SERVICES_QOS, extra_user_data=ud)
        self.reader = backend._reader(rr, self._resp_type, _SERVICES_QOS, extra_user_data=ud)
        self._guid = _instance_handle(self.writer)
        self._seq = itertools.count(1)
        self._waiting: dict[int, Callable[[Any], None] | None] = {}
        backend._add_raw_reader(self.reader, self._on_reply)
        node._entities.readers.append(self.reader.guid.bytes)
        node._entities.writers.append(self.writer.guid.bytes)

    def service_is_ready(self) -> bool:
        return (_matched(_LIB.dds_get_matched_subscriptions, self.writer) > 0
                and _matched(_LIB.dds_get_matched_publications, self.reader) > 0)

    def call_async(self, request: Any, callback: Callable[[Any], None] | None = None) -> int:
        """Send ``request``; ``callback(response)`` runs in :meth:`DdsBackend.spin`; returns the seq."""
        seq = next(self._seq)
        self._waiting[seq] = callback
        payload = bytes(TYPESTORE.serialize_cdr(request, self._req_type))
        head = payload[:4] + struct.pack("<Qq" if payload[1] & 1 else ">Qq", self._guid, seq)
        ret = ddspy_write(self.writer._ref, _pad4(head + payload[4:]))
        if ret < 0:
            raise RuntimeError(f"DDS request on {self.name} failed ({ret})")
        return seq

    def _on_reply(self, data: bytes, info: Any) -> None:
        endian = "<" if data[1] & 1 else ">"
        guid, seq = struct.unpack_from(endian + "Qq", data, 4)
        if guid != self._guid or seq not in self._waiting:
            return
        callback = self._waiting.pop(seq)
        response = TYPESTORE.deserialize_cdr(data[:4] + data[20:], self._resp_type)
        if callback is not None:
            callback(response)


class DdsNode:
    """A node on the DDS backend (implements :class:`wingtunnel.transport.port.Node`)."""

    def __init__(self, backend: DdsBackend, name: str, namespace: str,
                 parameters: Mapping[str, Any] | None) -> None:
        self._backend = backend
        self.name, self.namespace = validate_node_name(name, namespace)
        self._overrides = dict(parameters or {})
        self._parameter_services: list[Any] | None = None
        self._entities = NodeEntities(self.namespace, self.name)
        self._timers: list[DdsTimer] = []
        self.publishers: list[DdsPublisher] = []
        self.subscriptions: list[DdsSubscription] = []
        self.parameters: dict[str, Any] = {}
        self._logger = logging.getLogger(f"wingtunnel.node.{self.name}")

    @property
    def fully_qualified_name(self) -> str:
        return self.namespace.rstrip("/") + "/" + self.name

    def _resolve(self, name: str) -> str:
        return resolve_name(name, self.name, self.namespace)

    def create_publisher(self, typename: str, topic: str, qos: QoS = RELIABLE_QOS) -> DdsPublisher:
        full = self._resolve(topic)
        writer = self._backend._writer(dds_topic(full), typename, qos)
        pub = DdsPublisher(writer, full, typename, qos)
        self.publishers.append(pub)
        self._entities.writers.append(writer.guid.bytes)
        self._backend._publish_discovery()
        return pub

    def publish_all(self, items: Sequence[tuple[Any, Any]]) -> None:
        """Serialize every message of the set, then write them back to back (:meth:`Node.publish_all`)."""
        write_serialized_set(items)

    def create_subscription(self, typename: str, topic: str, callback: Callable[[Any], None],
                            qos: QoS = RELIABLE_QOS, *, wake: bool = True) -> DdsSubscription:
        """``wake=False``: the reader is not on the WaitSet; its samples are dispatched at every wake of the
        loop (a timer, another reader), first (:meth:`DdsBackend._wait`)."""
        full = self._resolve(topic)
        reader = self._backend._reader(dds_topic(full), typename, qos)
        sub = DdsSubscription(reader, full, typename, callback)
        self.subscriptions.append(sub)
        self._backend._add_subscription(sub, wake)
        self._entities.readers.append(reader.guid.bytes)
        self._backend._publish_discovery()
        return sub

    def create_raw_subscription(self, typename: str, topic: str, callback: Callable[[bytes, int], None],
                                qos: QoS = RELIABLE_QOS, *, wake: bool = True) -> DataReader:
        """Subscribe without decoding: ``callback(cdr_bytes, source_timestamp_ns)`` per sample (the bag
        recorder writes the bytes as they came; rclpy's ``raw=True`` subscriptions are the same idea);
        ``wake`` as in :meth:`create_subscription`."""
        full = self._resolve(topic)
        reader = self._backend._reader(dds_topic(full), typename, qos)

        def handler(data: bytes, info: Any) -> None:
            callback(data, info.source_timestamp)

        self._backend._add_raw_reader(reader, handler, wake)
        self._entities.readers.append(reader.guid.bytes)
        self._backend._publish_discovery()
        return reader

    def create_timer(self, period_s: float, callback: Callable[[], None], *,
                     first_due_ns: int | None = None) -> DdsTimer:
        be = self._backend
        timer = DdsTimer(timer_period_ns(period_s), callback,
                         clock=(lambda: be._sim_now) if be.use_sim_time else time.monotonic_ns)
        self._timers.append(timer)
        self._backend._add_timer(timer, first_due_ns)
        return timer

    def create_service(self, srv_typename: str, name: str, callback: Callable[[Any, Any], Any]) -> DdsService:
        srv = DdsService(self._backend, self, srv_typename, self._resolve(name), callback)
        self._backend._publish_discovery()
        return srv

    def create_client(self, srv_typename: str, name: str) -> DdsClient:
        cli = DdsClient(self._backend, self, srv_typename, self._resolve(name))
        self._backend._publish_discovery()
        return cli

    def now_ns(self) -> int:
        return self._backend.now_ns()

    def declare_parameters(self, schema: Sequence[Field], values: Mapping[str, Any] | None = None
                           ) -> dict[str, Any]:
        self.parameters = resolve_parameters(self.name, schema, values, self._overrides)
        if self._parameter_services is None:  # what `ros2 param list/get/describe` calls, as on rclpy nodes
            from wingtunnel.transport.param_services import serve_parameters

            self._parameter_services = serve_parameters(self, schema, self.parameters)
        return dict(self.parameters)

    def log(self, level: Literal["debug", "info", "warn", "error"], text: str) -> None:
        lvl = {"debug": logging.DEBUG, "info": logging.INFO, "warn": logging.WARNING,
               "error": logging.ERROR}[level]
        self._logger.log(lvl, "%s", text)

    def timers(self) -> list[DdsTimer]:
        return list(self._timers)


class DdsBackend:
    """One DDS participant with ROS 2 conventions (implements :class:`wingtunnel.transport.port.Backend`).

    Parameters
    ----------
    domain_id
        DDS domain (``ROS_DOMAIN_ID`` when ``None``).
    config
        Cyclone configuration. ``None``: use ``CYCLONEDDS_URI`` if set in the environment, else the loopback
        default (:func:`~wingtunnel.transport.cyclone_config.loopback_config`). A :class:`CycloneConfig` or an
        XML string is applied to this process's domain.
    use_sim_time
        Subscribe to ``/clock``; ``now_ns()`` and timers follow it.
    spin_margin_us
        Wake this long before a timer deadline and busy-wait the rest (lower jitter, more CPU); 0 = off.
    enclave
        Security enclave announced in the participant USER_DATA (``enclave=/;``).
    """

    name = "dds"

    def __init__(self, domain_id: int | None = None, config: CycloneConfig | str | None = None, *,
                 use_sim_time: bool = False, spin_margin_us: float = 0.0, enclave: str = "/") -> None:
        import os
        if enclave == "/":  # a secure session's process (security.session.enclave_env), as rcl reads it
            enclave = os.environ.get("ROS_SECURITY_ENCLAVE_OVERRIDE") or "/"
        self.domain_id = default_domain_id() if domain_id is None else int(domain_id)
        if config is None and not os.environ.get("CYCLONEDDS_URI"):
            config = loopback_config()
        xml = config.xml() if isinstance(config, CycloneConfig) else config
        self._domain = _domain(self.domain_id, xml) if xml else None
        self.participant = DomainParticipant(
            self.domain_id, qos=Qos(Policy.Userdata(data=f"enclave={enclave};".encode())))
        self.guid = self.participant.guid.bytes
        self._topics: dict[str, Topic] = {}
        self._waitset = WaitSet(self.participant)
        self._guard = GuardCondition(self.participant)
        self._drains: dict[int, Callable[[], int]] = {}
        self._deferred: list[Callable[[], int]] = []  # drains of the readers not on the WaitSet (wake=False)
        self._xs = (ctypes.c_void_p * 64)()
        self._ws_wait = self._waitset._waitset_wait
        self._ws_ref = self._waitset._ref
        self._attach(self._guard, self._clear_guard)
        self._subs: list[DdsSubscription] = []
        self._raw_readers: list[tuple[Any, Callable[[bytes, Any], None]]] = []
        self.spin_margin_ns = int(spin_margin_us * 1000)
        self._loop = DeadlineLoop(self._wait, self._graph_check, self.spin_margin_ns)
        self._heap = self._loop.heap
        self._sim_heap: list[tuple[int, int, DdsTimer]] = []
        self._order = itertools.count()
        self._csid = itertools.count(1)
        self.nodes: list[DdsNode] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.use_sim_time = use_sim_time
        self._sim_now = 0
        self.remote_graph: dict[bytes, list[NodeEntities]] = {}
        self._gone: set[bytes] = set()
        self._disc_writer = self._writer(DISCOVERY_TOPIC, DISCOVERY_TYPE, _DISCOVERY_QOS)
        self._disc_reader = self._reader(DISCOVERY_TOPIC, DISCOVERY_TYPE,
                                         QoS(depth=1, reliability="reliable", durability="transient_local",
                                             history="keep_all"))
        self._add_raw_reader(self._disc_reader, self._on_discovery)
        # participant liveness: a node process that died (or shut down) leaves the graph
        self._part_reader = BuiltinDataReader(self.participant, BuiltinTopicDcpsParticipant)
        self._clock_sub: DdsSubscription | None = None
        self._closed = False
        if use_sim_time:
            reader = self._reader(dds_topic("/clock"), "rosgraph_msgs/msg/Clock", CLOCK_QOS)
            self._clock_sub = DdsSubscription(reader, "/clock", "rosgraph_msgs/msg/Clock", self._on_clock)
            self._add_subscription(self._clock_sub)
        self._publish_discovery()

    # --- entities -----------------------------------------------------------------------------------
    def _topic(self, dds_name: str, typename: str) -> Topic:
        t = self._topics.get(dds_name)
        if t is None:
            msg_class(typename)
            service = dds_name.startswith(("rq/", "rr/"))
            idl = idl_service_type(typename) if service else idl_type(typename)
            t = Topic(self.participant, dds_name, idl)
            self._topics[dds_name] = t
        return t

    def _writer(self, dds_name: str, typename: str, qos: QoS, extra_user_data: bytes = b"") -> DataWriter:
        ud = extra_user_data + f"typehash={ros_type_hash(typename)};".encode()
        return DataWriter(self.participant, self._topic(dds_name, typename), dds_qos(qos, ud, writer=True))

    def _reader(self, dds_name: str, typename: str, qos: QoS, extra_user_data: bytes = b"") -> DataReader:
        ud = extra_user_data + f"typehash={ros_type_hash(typename)};".encode()
        return DataReader(self.participant, self._topic(dds_name, typename), dds_qos(qos, ud, writer=False))

    def _attach(self, cond: Any, drain: Callable[[], int]) -> None:
        """Attach ``cond`` to the WaitSet; ``drain()`` takes and dispatches its reader's samples when the
        wait reports it triggered (the WaitSet returns the attach argument of each triggered condition)."""
        self._waitset.attach(cond)
        arg = self._waitset.attached[-1][1]
        self._drains[ctypes.addressof(arg)] = drain
        if len(self._drains) > len(self._xs):
            self._xs = (ctypes.c_void_p * (2 * len(self._drains)))()

    @staticmethod
    def _drainer(ref: Any, handler: Callable[[bytes, Any], None]) -> Callable[[], int]:
        """``drain()``: take every valid sample of reader ``ref`` and hand it to ``handler(data, info)``."""

        def drain() -> int:
            n = 0
            while True:
                samples = ddspy_take(ref, _ANY, _BATCH)
                for data, info in samples:
                    if info.valid_data:
                        handler(data, info)
                        n += 1
                if len(samples) < _BATCH:
                    return n

        return drain

    def _add_subscription(self, sub: DdsSubscription, wake: bool = True) -> None:
        self._subs.append(sub)
        decode, callback = sub.decode, sub.callback

        def deliver(data: bytes, info: Any) -> None:
            sub.count += 1
            sub.last_source_timestamp_ns = info.source_timestamp
            callback(decode(data))

        drain = self._drainer(sub._ref, deliver)
        if wake:
            self._attach(sub.condition, drain)
        else:
            self._deferred.append(drain)

    def _add_raw_reader(self, reader: DataReader, handler: Callable[[bytes, Any], None],
                        wake: bool = True) -> None:
        self._raw_readers.append((reader, handler))
        drain = self._drainer(reader._ref, handler)
        if not wake:
            self._deferred.append(drain)
            return
        cond = ReadCondition(reader, _ANY)
        reader._wingtunnel_condition = cond  # type: ignore[attr-defined]  # keep alive
        self._attach(cond, drain)

    def _clear_guard(self) -> int:
        self._guard.set(False)
        return 0

    def _add_timer(self, timer: DdsTimer, first_due_ns: int | None = None) -> None:
        """Schedule ``timer``; ``first_due_ns`` (ROS time) aligns its deadlines (:func:`first_deadline`)."""
        if self.use_sim_time:
            due = first_deadline(self._sim_now, timer.period_ns, first_due_ns)
            heapq.heappush(self._sim_heap, (due, next(self._order), timer))
        else:
            mono, ros = time.monotonic_ns(), time.time_ns()
            self._loop.add(timer, first_deadline(ros, timer.period_ns, first_due_ns) - ros + mono)

    def _next_csid(self) -> bytes:
        x = next(self._csid)
        return self.guid[:12] + x.to_bytes(4, "big")

    def _publish_discovery(self) -> None:
        info = build_info(self.guid, [n._entities for n in self.nodes])
        data = _pad4(bytes(TYPESTORE.serialize_cdr(info, DISCOVERY_TYPE)))
        ddspy_write(self._disc_writer._ref, data)

    def _on_discovery(self, data: bytes, info: Any) -> None:
        gid, nodes = parse_info(TYPESTORE.deserialize_cdr(data, DISCOVERY_TYPE))
        if gid != self.guid and gid not in self._gone:
            self.remote_graph[gid] = nodes

    def _check_participants(self) -> None:
        for sample in self._part_reader.take(64):
            info = getattr(sample, "sample_info", None)
            key = getattr(sample, "key", None)
            if info is None or key is None:
                continue
            if info.instance_state != InstanceState.Alive:
                self.remote_graph.pop(key.bytes, None)
                self._gone.add(key.bytes)

    def _on_clock(self, msg: Any) -> None:
        now = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)
        if now < self._sim_now:  # time jumped back (replay restarted): re-arm timers
            self._sim_heap = [(now + t.period_ns, o, t) for _, o, t in self._sim_heap]
            heapq.heapify(self._sim_heap)
        self._sim_now = now
        heap = self._sim_heap
        while (top := next_due(heap, now)) is not None:
            due, order, timer = top
            heapq.heapreplace(heap, (due + timer.period_ns, order, timer))
            timer.stats.record(due, now)
            timer.callback()

    # --- Backend protocol -----------------------------------------------------------------------------
    def create_node(self, name: str, namespace: str = "/",
                    parameters: Mapping[str, Any] | None = None) -> DdsNode:
        node = DdsNode(self, name, namespace, parameters)
        self.nodes.append(node)
        self._publish_discovery()
        return node

    def now_ns(self) -> int:
        """ROS time: system clock, or the latest ``/clock`` with ``use_sim_time``."""
        return self._sim_now if self.use_sim_time else time.time_ns()

    def graph_node_names(self) -> list[tuple[str, str]]:
        """``(namespace, name)`` of every node known from ``ros_discovery_info`` (remote and local); nodes of
        a participant that disappeared from DDS discovery (process killed or shut down) are dropped."""
        self._check_participants()
        out = [(n.namespace, n.name) for n in self.nodes]
        for nodes in self.remote_graph.values():
            out.extend((n.namespace, n.name) for n in nodes)
        return sorted(out)

    def _wait(self, timeout_ns: int) -> int:
        """Wait up to ``timeout_ns`` on the WaitSet; then drain the readers not on it (``wake=False``, in the
        order they were created: what they hold arrived before this wake, so it goes first) and the readers
        whose condition triggered (one C call instead of a take on every reader); returns the samples
        dispatched."""
        xs = self._xs
        k = self._ws_wait(self._ws_ref, xs, len(xs), timeout_ns)
        n = 0
        for deferred in self._deferred:
            n += deferred()
        if k <= 0:
            return n
        drains = self._drains
        for j in range(min(k, len(xs))):
            drain = drains.get(xs[j] or 0)
            if drain is not None:
                n += drain()
        return n

    def _graph_check(self, now: int) -> None:
        """The loop's housekeeping: the participant-liveness check every 50 ms."""
        self._loop.next_housekeeping_ns = now + 50_000_000
        self._check_participants()

    def spin_once(self, timeout_s: float = 0.0) -> None:
        """Wait up to ``timeout_s`` for data, dispatch it and run due timers."""
        self._spin(time.monotonic_ns() + int(timeout_s * 1e9), once=True)

    def spin(self, until_ns: int | None = None) -> None:
        """Run callbacks and timers until ROS time ``until_ns`` (``None``: until :meth:`stop`)."""
        if until_ns is None:
            self._spin(None)
        elif self.use_sim_time:
            while not self._stop.is_set() and self._sim_now < until_ns:
                self._spin(time.monotonic_ns() + 50_000_000, once=True)
        else:
            self._spin(time.monotonic_ns() + max(0, until_ns - time.time_ns()))

    def spin_for(self, duration_s: float) -> None:
        """Run for ``duration_s`` of wall time."""
        self._spin(time.monotonic_ns() + int(duration_s * 1e9))

    def _spin(self, until_mono_ns: int | None, once: bool = False) -> None:
        if not once:
            self._stop.clear()
        self._loop.run(self._stop, until_mono_ns, once)

    def drain(self, quiet_s: float = 0.1, max_s: float = 2.0) -> int:
        """Dispatch what is still queued in the readers, until nothing arrived for ``quiet_s`` (at most
        ``max_s``); timers do not run. For a recorder stopping: what was received is written, not dropped.
        Returns the samples dispatched."""
        n = 0
        self._guard.set(False)  # a stop() request would end the wait at once
        t_end = time.monotonic_ns() + int(max_s * 1e9)
        quiet_ns = int(quiet_s * 1e9)
        while time.monotonic_ns() < t_end:
            k = self._wait(quiet_ns)
            n += k
            if k == 0:
                break
        return n

    def stop(self) -> None:
        """Make :meth:`spin` return (thread- and signal-safe)."""
        self._stop.set()
        try:
            self._guard.set(True)
        except Exception:  # pragma: no cover - during interpreter teardown
            pass

    def shutdown(self) -> None:
        """Stop spinning and delete the participant (its endpoints disappear from the DDS graph)."""
        self.stop()
        with self._lock:
            # every sample written reaches every matched reliable reader before the writers go (a sample whose
            # first transmission was lost is repaired only while its writer exists): at most 1 s in all
            t_end = time.monotonic_ns() + 1_000_000_000
            for node in self.nodes:
                for pub in node.publishers:
                    left = t_end - time.monotonic_ns()
                    if left <= 0:
                        break
                    try:
                        pub.writer.wait_for_acks(left)
                    except Exception:  # pragma: no cover - a writer already gone
                        pass
            self.nodes.clear()
            try:
                self._publish_discovery()
            except Exception:  # pragma: no cover
                pass
            self._subs.clear()
            self._raw_readers.clear()
            self._deferred.clear()
            self._heap.clear()
            self._topics.clear()
            part = getattr(self, "participant", None)
            if part is not None and not self._closed:
                self._closed = True
                part.__del__()  # deletes the DDS participant and every entity in it now
