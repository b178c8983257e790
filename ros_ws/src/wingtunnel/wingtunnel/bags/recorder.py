"""Session recorder: a node that subscribes to every session topic and writes a bag, on any port backend.

- inproc: :class:`BagRecorder` on the session's :class:`~wingtunnel.transport.inproc.InprocBackend`; it is an
  ordinary node (``bag_recorder``) created *before* the session nodes; receive time = send time = the
  simulated instant of delivery.
- dds: ``wingtunnel bag record BAG`` (:func:`record_main`) is its own process, subscribing like
  ``ros2 bag record`` through the dds backend; SIGINT / SIGTERM close the bag cleanly.

Drops are reported, not hidden: :meth:`BagRecorder.close` (and :func:`reconcile` for the rows of a separate
record process) compares the recorded count of each topic with the published count the caller supplies (the
session knows its publishers' counters): ``dropped = published - recorded``. For periodic topics with a
header the rows also carry ``expected_from_stamps`` — the count a publisher on schedule at the table's
nominal rate would have sent between the first and last ``header.stamp`` — which exposes gaps when no
published count is known, but over-counts when the publisher itself missed deadlines (a slow dds plant).

On dds the recorder's readers keep *all* history (history is local to the reader and does not take part in
QoS matching): a sample the recorder's DDS receive thread got is kept until the recorder's Python loop has
written it, however far that loop falls behind, so no keep-last overwrite inside the recorder can lose one.
The samples are written as the CDR bytes that arrived (no decode, no re-encode).
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wingtunnel.bags.writer import BagWriter, _encoder
from wingtunnel.msgs.cdr import header_stamp_ns
from wingtunnel.msgs.topics import LOSSLESS_DEPTH, TopicSpec, all_topics, lossless_qos
from wingtunnel.msgs.typestore import TYPESTORE
from wingtunnel.nodes.timing import CpuMeter
from wingtunnel.transport.port import Backend

__all__ = ["PARAMS_RECORD", "RECORDER_DEPTH", "SESSION_RECORD", "BagRecorder", "TopicCount", "format_counts",
           "reconcile", "record_main"]

PARAMS_RECORD = "wingtunnel_node_parameters"
"""MCAP metadata record: node name -> JSON of its resolved parameters (used by ``wingtunnel replay``)."""

RECORDER_DEPTH = LOSSLESS_DEPTH
"""Depth the recorder's readers announce (their history is keep-all; the depth is informational)."""

SESSION_RECORD = "wingtunnel_session"
"""MCAP metadata record: ``start_ns`` (clock of the recorder node at creation = session start on inproc),
``backend``, plus whatever the session adds with :meth:`BagRecorder.set_session_info`."""


@dataclass(frozen=True)
class TopicCount:
    """Published vs recorded messages of one topic (``published`` None when the caller did not say)."""

    topic: str
    recorded: int
    published: int | None = None
    expected_from_stamps: int | None = None

    @property
    def dropped(self) -> int | None:
        """Messages published but not recorded (None when the published count is unknown)."""
        return None if self.published is None else max(0, self.published - self.recorded)

    @property
    def stamp_gaps(self) -> int | None:
        """Messages missing against the nominal rate between the first and last stamp (upper bound)."""
        exp = self.expected_from_stamps
        return None if exp is None else max(0, exp - self.recorded)

    def as_dict(self) -> dict[str, Any]:
        return {"topic": self.topic, "published": self.published, "recorded": self.recorded,
                "dropped": self.dropped, "expected_from_stamps": self.expected_from_stamps,
                "stamp_gaps": self.stamp_gaps}


def reconcile(rows: Sequence[Mapping[str, Any]], published: Mapping[str, int]) -> list[TopicCount]:
    """Rows (``TopicCount.as_dict()``, e.g. from ``wingtunnel bag record --json``) with published counts."""
    out = []
    for r in rows:
        topic = str(r["topic"])
        pub = published.get(topic, r.get("published"))
        exp = r.get("expected_from_stamps")
        out.append(TopicCount(topic, int(r["recorded"]), None if pub is None else int(pub),
                              None if exp is None else int(exp)))
    return out


def _first_field(typename: str) -> str:
    fields = TYPESTORE.fielddefs[typename][1]
    return str(fields[0][0]) if fields else ""


def format_counts(rows: Sequence[TopicCount]) -> str:
    """A small table ``topic  published  recorded  dropped`` for the session summary."""
    width = max((len(r.topic) for r in rows), default=5)
    lines = [f"{'topic':<{width}}  {'published':>9}  {'recorded':>9}  {'dropped':>7}  {'stamp gaps':>10}"]
    for r in rows:
        pub = "?" if r.published is None else str(r.published)
        drop = "?" if r.dropped is None else str(r.dropped)
        gaps = "-" if r.stamp_gaps is None else str(r.stamp_gaps)
        lines.append(f"{r.topic:<{width}}  {pub:>9}  {r.recorded:>9}  {drop:>7}  {gaps:>10}")
    return "\n".join(lines)


class _StampTrack:
    __slots__ = ("first", "last", "n")

    def __init__(self) -> None:
        self.first: int | None = None
        self.last = 0
        self.n = 0


class BagRecorder:
    """Record ``topics`` from ``backend`` into the bag directory ``bag_dir``.

    Parameters
    ----------
    backend
        A port backend (inproc, dds, rclpy); the recorder creates its own node on it.
    bag_dir
        Bag directory to create (call :func:`wingtunnel.bags.preflight.preflight` first).
    topics
        Topic table rows to record; default every session topic with laser ``sensors``.
    sensors
        Laser sensor names (``/wing/laser/<sensor>``) when ``topics`` is not given.
    custom_data
        Extra ``custom_data`` for ``metadata.yaml``.
    writer_options
        Passed to :class:`~wingtunnel.bags.writer.BagWriter` (compression, chunk_size_bytes,
        chunk_interval_s).
    """

    def __init__(self, backend: Backend, bag_dir: Path | str, topics: Sequence[TopicSpec] | None = None, *,
                 sensors: Iterable[str] = (), node_name: str = "bag_recorder",
                 custom_data: Mapping[str, str] | None = None, **writer_options: Any) -> None:
        specs = list(topics) if topics is not None else all_topics(tuple(sensors))
        self.writer = BagWriter(bag_dir, custom_data=custom_data, **writer_options)
        self.node = backend.create_node(node_name)
        self.specs = {s.name: s for s in specs}
        self._stamps: dict[str, _StampTrack] = {}
        self.errors: dict[str, str] = {}
        self._closed = False
        self.raw = False
        """True when the backend delivered serialized messages (dds raw subscriptions)."""
        self.rows: list[TopicCount] = []
        self.writer.add_metadata(SESSION_RECORD, {"start_ns": str(self.node.now_ns()),
                                                  "backend": str(getattr(backend, "name", ""))})
        for spec in specs:
            self.writer.add_topic(spec.name, spec.typename, spec.qos)
            self._stamps[spec.name] = _StampTrack()
            holder: list[Any] = []
            qos = lossless_qos(spec)
            raw = getattr(self.node, "create_raw_subscription", None)
            if callable(raw):  # dds: CDR bytes straight into the bag, no decode/encode
                raw(spec.typename, spec.name, self._raw_callback(spec), qos)
                self.raw = True
                continue
            sub = self.node.create_subscription(spec.typename, spec.name, self._callback(spec, holder), qos)
            holder.append(sub)

    def _callback(self, spec: TopicSpec, holder: list[Any]) -> Any:
        topic, typename = spec.name, spec.typename
        writer = self.writer
        write_cdr = writer.write_cdr
        encode = _encoder(typename)
        now = self.node.now_ns
        track = self._stamps[topic]
        has_header = spec.rate_hz > 0 and _first_field(typename) == "header"
        state: dict[str, Any] = {"sub": None}

        def cb(msg: Any) -> None:
            if self._closed:
                return
            t = now()
            # send time: the DDS sample's source timestamp where the backend exposes it (dds), else the
            # delivery instant (inproc delivers at the publishing instant)
            sub = state["sub"]
            if sub is None and holder:
                sub = state["sub"] = holder[0] if hasattr(holder[0], "last_source_timestamp_ns") else False
            sent = sub.last_source_timestamp_ns if sub else None
            try:
                write_cdr(topic, encode(msg), t, sent or None)
            except Exception as exc:  # never take the session down; report at close
                self.errors.setdefault(topic, f"{type(exc).__name__}: {exc}")
                return
            if has_header:
                stamp = msg.header.stamp
                st = stamp.sec * 1_000_000_000 + stamp.nanosec
                if track.first is None:
                    track.first = st
                if st > track.last:
                    track.last = st
                track.n += 1
        return cb

    def _raw_callback(self, spec: TopicSpec) -> Any:
        """Callback ``(data, source_timestamp_ns)`` of a raw (serialized) subscription."""
        topic = spec.name
        writer = self.writer
        now = self.node.now_ns
        track = self._stamps[topic]
        # every message type of the table with a header has it first (read in place: header_stamp_ns)
        has_header = spec.rate_hz > 0 and _first_field(spec.typename) == "header"

        def cb(data: bytes | memoryview, source_timestamp_ns: int = 0) -> None:
            if self._closed:
                return
            try:
                writer.write_cdr(topic, data, now(), source_timestamp_ns or None)
            except Exception as exc:
                self.errors.setdefault(topic, f"{type(exc).__name__}: {exc}")
                return
            if has_header and len(data) >= 12:
                st = header_stamp_ns(data)
                if track.first is None:
                    track.first = st
                track.last = max(track.last, st)
                track.n += 1
        return cb

    def set_node_parameters(self, node: str, params: Mapping[str, Any]) -> None:
        """Store the resolved parameters of ``node`` in the bag (MCAP metadata record + custom_data)."""
        text = json.dumps(dict(params), sort_keys=True, default=str)
        self.writer.add_metadata(PARAMS_RECORD, {node: text})
        self.writer.custom_data[f"{PARAMS_RECORD}.{node}"] = text

    def set_session_info(self, info: Mapping[str, Any]) -> None:
        """Store session facts (config name, seed, wingtunnel version ...) in the bag."""
        self.writer.add_metadata(SESSION_RECORD, {str(k): str(v) for k, v in info.items()})

    def counts(self) -> dict[str, int]:
        """Recorded messages per topic so far."""
        return self.writer.counts()

    def _expected(self, topic: str) -> int | None:
        spec = self.specs.get(topic)
        track = self._stamps.get(topic)
        if spec is None or track is None or track.first is None or spec.rate_hz <= 0:
            return None
        return round((track.last - track.first) * spec.rate_hz / 1e9) + 1

    def close(self, published: Mapping[str, int] | None = None) -> list[TopicCount]:
        """Finish the bag; returns per-topic published / recorded / dropped rows."""
        if not self._closed:
            self._closed = True
            self.writer.close()
            recorded = self.writer.counts()
            self.rows = [TopicCount(t, recorded.get(t, 0),
                                    None if published is None or t not in published else int(published[t]),
                                    self._expected(t)) for t in self.specs]
        return self.rows

    def discard(self) -> None:
        """Abandon the recording (a session that failed before its run started): no bag is left behind
        (:meth:`BagWriter.discard <wingtunnel.bags.writer.BagWriter.discard>`)."""
        self._closed = True
        self.writer.discard()

    @property
    def bag_dir(self) -> Path:
        return self.writer.bag_dir


def record_main(args: Any) -> int:
    """``wingtunnel bag record``: record from a backend in this process until SIGINT/SIGTERM or duration."""
    from wingtunnel.errors import ConfigError
    from wingtunnel.msgs.topics import topic_spec
    from wingtunnel.nodes.lifeline import die_with_parent
    from wingtunnel.nodes.realtime import ReceiveThreads, make_realtime

    die_with_parent()  # started by a session: close the bag and stop when the session process dies
    # before the backend starts its threads, which inherit it (set from outside after the start, DDS's
    # receive threads could already run at ordinary priority)
    realtime = make_realtime(int(getattr(args, "realtime_priority", 0) or 0))
    try:
        from wingtunnel.transport import create_backend
    except ImportError:
        raise ConfigError(f"--backend {args.backend}: transport backends are not available yet") from None
    specs = ([topic_spec(t) for t in args.topics] if args.topics
             else all_topics(tuple(args.sensors or ())))
    options: dict[str, Any] = {}
    if args.backend in ("dds", "rclpy"):
        options["use_sim_time"] = bool(args.use_sim_time)
        if args.domain_id is not None:
            options["domain_id"] = int(args.domain_id)
    node_params: dict[str, Any] = {}
    for item in getattr(args, "node_params", None) or []:
        node, sep, path = str(item).partition("=")
        if not sep or not node:
            raise ConfigError(f"--node-params: expected NODE=FILE.json, got {item!r}")
        try:
            node_params[node] = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"--node-params {node}: cannot read {path!r} ({exc})") from None
    backend = create_backend(args.backend, **options)
    recorder = BagRecorder(backend, args.bag, specs)
    receive = ReceiveThreads(int(getattr(args, "receive_priority", 0) or 0))
    for node, params in node_params.items():
        recorder.set_node_parameters(node, params)
    stop = {"flag": False}

    def on_signal(signum: int, frame: Any) -> None:
        stop["flag"] = True
        backend_stop = getattr(backend, "stop", None)
        if backend_stop is not None:
            backend_stop()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    t_end = None if args.duration_s is None else time.monotonic() + float(args.duration_s)
    cpu = CpuMeter()  # the recorder's own CPU from the end of its set-up
    try:
        while not stop["flag"] and (t_end is None or time.monotonic() < t_end):
            if args.backend == "inproc":
                backend.spin(until_ns=backend_now(backend) + 100_000_000)
            else:
                _spin_wall(backend, 0.1)
            receive.raise_pending()
    finally:
        drain = getattr(backend, "drain", None)
        if callable(drain):  # what the readers still hold goes into the bag before it is closed
            drain()
        rows = recorder.close()
        figures = cpu.figures()  # before the shutdown closes the sockets whose drops it counts
        try:
            backend.shutdown()
        except Exception:  # pragma: no cover - best effort
            pass
    result = {"bag": str(recorder.bag_dir), "topics": {r.topic: r.recorded for r in rows},
              "rows": [r.as_dict() for r in rows], "errors": recorder.errors, **figures,
              "realtime": realtime, "receive_realtime": receive.status}
    if args.json:
        print(json.dumps(result))
    else:
        print(format_counts(rows))
        for t, e in recorder.errors.items():
            print(f"error on {t}: {e}", file=sys.stderr)
    return 0


def backend_now(backend: Any) -> int:
    now = getattr(backend, "now_ns", None)
    return int(now()) if callable(now) else 0


def _spin_wall(backend: Any, seconds: float) -> None:
    spin_for = getattr(backend, "spin_for", None)
    if callable(spin_for):
        spin_for(seconds)
    else:
        backend.spin(until_ns=None)
