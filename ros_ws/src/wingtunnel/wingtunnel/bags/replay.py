"""Replay a bag into fresh node instances and compare what they publish with what the bag recorded.

``wingtunnel replay BAG --nodes stopper`` builds the chosen nodes (``wingtunnel.nodes.<name>``: ``NODE_NAME``,
``PARAMETERS``, ``setup(node, params)``) on a fresh :class:`~wingtunnel.transport.inproc.InprocBackend` with
the parameters the session stored in the bag, and feeds them the recorded messages of every topic they
subscribe to, on the bag's time:

- each message is played at its *send* time (the bag's ``publish_time``: the publisher's source timestamp,
  as rosbag2 records it) when the bag has one (after the message's receive time minus at most
  ``SEND_TIME_WINDOW_NS``, never after it), else at its receive time (``log_time``). The receive time is the
  recorder's: on a busy machine a recorder whose own thread waited stamps late, seconds late in the slow
  hours of the bench VM (docs/benchmarks.md, twelfth session), and a replay on those times saw sensor and
  controller dropouts the live stopper never saw (a false ``sensor_timeout`` / ``controller_timeout``
  deploy). The send time is what the live subscribers got, one transport delay later;
- the *player* node is created first and ticks on the grid of those play times (their greatest common step
  from the session start, e.g. 1 ms; at least 10 us); at each tick it publishes the messages due at that
  instant, so at equal instants the inputs arrive before the replayed nodes' own timers fire — the order of a
  session in which the publishers (plant_sim) were set up before the consumers;
- topics that a replayed node publishes itself are not fed from the bag (on shared topics such as
  ``/diagnostics`` only the statuses of other nodes are fed);
- every publisher the replayed nodes create is tapped; the taps and the recorded messages of the same
  nodes are reduced to **events** (:func:`extract_events`): stopper ``deploy`` / ``retract`` from
  ``/stopper/command`` (time = ``header.stamp``, cause from ``/safety/state``), ``speed_request`` from
  ``/tunnel/speed_request``, ``state:<name>`` transitions of ``/safety/state``. Streams such as
  ``/wing/command`` are compared sample by sample (paired by ``header.stamp`` and, among messages with the
  same stamp, by their order).

A bag with no message on any topic the replayed nodes subscribe to is a :class:`ConfigError` (one line naming
those topics): with nothing fed, the fresh nodes only idle, and "identical" would say nothing.

The result is ``identical`` when the event lists are equal and every compared stream matches exactly. For a
bag recorded on inproc the replay is exact (same instants, same order); for a dds bag (receive times on a
real clock) the inputs are quantised to the grid and small differences are expected.

With ``backend="dds"`` every recorded message is also published onto DDS at its time (like
``ros2 bag play``), for other tools.
"""

from __future__ import annotations

import difflib
import importlib
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import reduce
from pathlib import Path
from typing import Any

from wingtunnel.bags.reader import BagMessage, BagReader
from wingtunnel.bags.recorder import PARAMS_RECORD, SESSION_RECORD
from wingtunnel.errors import ConfigError
from wingtunnel.msgs.typestore import deserialize

__all__ = ["REPLAYABLE_NODES", "SEND_TIME_WINDOW_NS", "Event", "ReplayResult", "extract_events",
           "format_result", "play_time_ns", "replay_bag"]

REPLAYABLE_NODES: dict[str, str] = {"controller": "wingtunnel.nodes.controller",
                                    "stopper": "wingtunnel.nodes.stopper"}
"""Replayable nodes in the creation order of a session (wingtunnel.nodes.session_run: plant_sim, controller,
stopper): replayed nodes are created in this order, so their timers tie-break as in the session."""
EVENT_TOPICS = ("/stopper/command", "/safety/state", "/tunnel/speed_request")
_MIN_GRID_NS = 10_000
SEND_TIME_WINDOW_NS = 10_000_000_000
"""A send time more than this before the receive time (or after it, or zero) is not used: another host's
clock, or a writer that does not record send times."""


def play_time_ns(m: BagMessage) -> int:
    """When the replay plays ``m``: its send time where the bag has a plausible one, else its receive time
    (module docstring)."""
    p, log = m.publish_time_ns, m.log_time_ns
    return p if 0 < p <= log and log - p <= SEND_TIME_WINDOW_NS else log


@dataclass(frozen=True)
class Event:
    """A discrete decision of a node: ``kind`` at ``t_ns`` because of ``cause``."""

    t_ns: int
    node: str
    kind: str
    cause: str

    @property
    def t_s(self) -> float:
        return self.t_ns / 1e9

    def as_dict(self) -> dict[str, Any]:
        return {"t_s": self.t_s, "t_ns": self.t_ns, "node": self.node, "kind": self.kind, "cause": self.cause}

    def line(self) -> str:
        return f"t={self.t_ns / 1e9:.6f} s  {self.node:<10} {self.kind:<18} {self.cause}"


def _stamp_ns(msg: Any, fallback: int) -> int:
    header = getattr(msg, "header", None)
    if header is None:
        return fallback
    ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return ns if ns else fallback


def _status_values(status: Any) -> dict[str, str]:
    return {str(kv.key): str(kv.value) for kv in status.values}


def _own_statuses(msg: Any, node: str) -> list[Any]:
    return [s for s in msg.status if _status_node(s) == node]


def _status_node(status: Any) -> str:
    name = str(status.name)
    if ":" in name:
        return name.split(":", 1)[0].strip()
    return str(status.hardware_id)


def extract_events(messages: Iterable[tuple[str, int, Any]], node: str = "stopper") -> list[Event]:
    """Events of ``node`` from its output messages ``(topic, log_time_ns, msg)`` (see module docstring)."""
    items = sorted(((t, topic, msg) for topic, t, msg in messages if topic in EVENT_TOPICS),
                   key=lambda x: x[0])
    deploys: list[tuple[int, str]] = []
    states: list[tuple[int, str, str]] = []
    speeds: list[tuple[int, float]] = []
    last_cmd: float | None = None
    for log_t, topic, msg in items:
        t = _stamp_ns(msg, log_t)
        if topic == "/stopper/command":
            names = list(msg.name)
            if "stopper_deploy" not in names:
                continue
            v = float(msg.position[names.index("stopper_deploy")])
            if v >= 0.5 and (last_cmd is None or last_cmd < 0.5):
                deploys.append((t, "deploy"))
            elif v < 0.5 and last_cmd is not None and last_cmd >= 0.5:
                deploys.append((t, "retract"))
            last_cmd = v
        elif topic == "/safety/state":
            for st in _own_statuses(msg, node):
                vals = _status_values(st)
                states.append((t, vals.get("state", str(st.message)), vals.get("cause", "")))
        elif topic == "/tunnel/speed_request":
            speeds.append((t, float(msg.twist.linear.x)))
    events: list[Event] = []
    for t, kind in deploys:
        cause = next((c for ts, s, c in states if ts >= t and c), "")
        if not cause:
            cause = next((c for ts, s, c in reversed(states) if ts <= t and c), "")
        events.append(Event(t, node, kind, cause))
    prev: str | None = None
    for t, state, cause in states:
        if prev is not None and state != prev:
            events.append(Event(t, node, f"state:{state}", cause))
        prev = state
    events.extend(Event(t, node, "speed_request", f"{v:.3f} m/s") for t, v in speeds)
    events.sort(key=lambda e: (e.t_ns, e.kind))
    return events


# --- node construction with taps --------------------------------------------------------------------
class _TapPublisher:
    def __init__(self, inner: Any, topic: str, sink: Callable[[str, Any], None]) -> None:
        self._inner = inner
        self._topic = topic
        self._sink = sink

    def publish(self, msg: Any) -> None:
        self._sink(self._topic, msg)
        self._inner.publish(msg)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class _TapNode:
    """A port Node that records which topics the node subscribes to and taps what it publishes."""

    def __init__(self, inner: Any, sink: Callable[[str, Any], None]) -> None:
        self._inner = inner
        self._sink = sink
        self.subscribed: dict[str, str] = {}
        self.published: dict[str, str] = {}

    @property
    def name(self) -> str:
        return str(self._inner.name)

    def create_publisher(self, typename: str, topic: str, *args: Any, **kwargs: Any) -> Any:
        self.published[topic] = typename
        inner = self._inner.create_publisher(typename, topic, *args, **kwargs)
        return _TapPublisher(inner, topic, self._sink)

    def create_subscription(self, typename: str, topic: str, *args: Any, **kwargs: Any) -> Any:
        self.subscribed[topic] = typename
        return self._inner.create_subscription(typename, topic, *args, **kwargs)

    def publish_all(self, items: Any) -> None:
        # one tapped publish after another, each tapped at its own instant among the outputs it causes
        for pub, msg in items:
            pub.publish(msg)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


@dataclass
class _Replayed:
    name: str
    tap: _TapNode
    obj: Any
    outputs: list[tuple[str, int, Any]] = field(default_factory=list)
    params_source: str = "bag"


# --- result -------------------------------------------------------------------------------------------
@dataclass
class ReplayResult:
    """Recorded vs replayed behaviour of the replayed nodes."""

    bag: str
    nodes: list[str]
    recorded_events: list[Event]
    replayed_events: list[Event]
    streams: dict[str, dict[str, Any]]
    inputs: dict[str, int]
    parameters: dict[str, str]
    grid_ns: int
    duration_s: float

    @property
    def events_identical(self) -> bool:
        return self.recorded_events == self.replayed_events

    @property
    def identical(self) -> bool:
        return self.events_identical and all(s.get("identical", True) for s in self.streams.values())

    def event_diff(self) -> list[str]:
        """Unified diff of the event lines (empty when identical)."""
        return list(difflib.unified_diff([e.line() for e in self.recorded_events],
                                         [e.line() for e in self.replayed_events],
                                         "recorded", "replayed", lineterm="", n=2))

    def as_dict(self) -> dict[str, Any]:
        return {"bag": self.bag, "nodes": self.nodes,
                "recorded_events": [e.as_dict() for e in self.recorded_events],
                "replayed_events": [e.as_dict() for e in self.replayed_events],
                "identical": self.identical, "events_identical": self.events_identical,
                "streams": self.streams, "inputs": self.inputs, "parameters": self.parameters,
                "grid_ns": self.grid_ns, "duration_s": self.duration_s}


def format_result(res: ReplayResult) -> str:
    """Readable report: events recorded vs replayed, stream comparison, diff when they differ."""
    lines = [f"replay of {res.bag}: nodes {', '.join(res.nodes)} on inproc, "
             f"{res.duration_s:.3f} s of bag time"]
    for n, src in res.parameters.items():
        lines.append(f"  {n}: parameters from {src}")
    guessed = [n for n, src in res.parameters.items() if src.startswith("defaults")]
    if guessed:  # e.g. a bag of another recorder (ros2 bag record): a difference may be the parameters
        lines.append(f"  warning: the bag records no parameters of {', '.join(guessed)}; replayed with the "
                     "node's defaults, so a difference below may come from the parameters, not the logic "
                     "(give them with --param NODE.KEY=VALUE)")
    lines.append("  inputs: " + ", ".join(f"{t} ({c})" for t, c in sorted(res.inputs.items())))
    lines.append(f"recorded events ({len(res.recorded_events)}):")
    lines += [f"  {e.line()}" for e in res.recorded_events] or ["  (none)"]
    lines.append(f"replayed events ({len(res.replayed_events)}):")
    lines += [f"  {e.line()}" for e in res.replayed_events] or ["  (none)"]
    for topic, s in res.streams.items():
        lines.append(f"stream {topic}: recorded {s['recorded']}, replayed {s['replayed']}, "
                     f"paired {s['paired']}, max |diff| {s['max_abs_diff']:.3g}"
                     + ("" if s["identical"] else "  DIFFERENT"))
    if res.identical:
        lines.append("identical: yes")
    else:
        lines.append("identical: NO")
        lines += res.event_diff()
    return "\n".join(lines)


# --- the replay ---------------------------------------------------------------------------------------
def _load_parameters(reader: BagReader) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    params: dict[str, dict[str, Any]] = {}
    session: dict[str, str] = {}
    try:
        records = reader.mcap_metadata()
    except Exception:  # pragma: no cover - unreadable metadata: defaults
        records = {}
    for node, text in records.get(PARAMS_RECORD, {}).items():
        params[node] = json.loads(text)
    session = dict(records.get(SESSION_RECORD, {}))
    return params, session


def _diag_from(msg: Any, excluded: set[str]) -> Any | None:
    """``msg`` without the statuses of ``excluded`` nodes; None if nothing is left."""
    keep = [s for s in msg.status if _status_node(s) not in excluded]
    if len(keep) == len(msg.status):
        return msg
    if not keep:
        return None
    return type(msg)(header=msg.header, status=keep)


def _by_stamp(items: list[tuple[int, Any]]) -> dict[tuple[int, int], Any]:
    """``{(stamp, k): msg}``: the k-th message (in order) with that stamp. Commands can share a stamp: the
    controller stamps each with its newest accepted sample's, which repeats while readings are rejected
    (lasers out of range) or missing."""
    seen: dict[int, int] = {}
    out: dict[tuple[int, int], Any] = {}
    for t, m in items:
        stamp = _stamp_ns(m, t)
        k = seen.get(stamp, 0)
        seen[stamp] = k + 1
        out[(stamp, k)] = m
    return out


def _compare_stream(recorded: list[tuple[int, Any]], replayed: list[tuple[int, Any]]) -> dict[str, Any]:
    """Sample-by-sample comparison of a stream, paired by (``header.stamp``, occurrence of that stamp)."""
    rec = _by_stamp(recorded)
    rep = _by_stamp(replayed)
    common = sorted(set(rec) & set(rep))
    max_diff = 0.0
    for k in common:
        a, b = rec[k], rep[k]
        pa = list(getattr(a, "position", []))
        pb = list(getattr(b, "position", []))
        if list(getattr(a, "name", [])) != list(getattr(b, "name", [])) or len(pa) != len(pb):
            max_diff = math.inf
            continue
        for x, y in zip(pa, pb, strict=True):
            d = abs(float(x) - float(y))
            if d > max_diff or (math.isnan(d) and not (math.isnan(x) and math.isnan(y))):
                max_diff = d if not math.isnan(d) else math.inf
    identical = len(rec) == len(rep) == len(common) and max_diff == 0.0
    return {"recorded": len(recorded), "replayed": len(replayed), "paired": len(common),
            "max_abs_diff": max_diff, "identical": identical}


def _close(replayed: Mapping[str, _Replayed]) -> None:
    for rp in replayed.values():
        close = getattr(rp.obj, "close", None)
        if callable(close):
            close()


def _node_values(name: str, recorded: Mapping[str, Mapping[str, Any]], topics: Mapping[str, Any],
                 overrides: Mapping[str, Mapping[str, Any]] | None) -> tuple[dict[str, Any], str]:
    if name in recorded:
        values, source = dict(recorded[name]), "bag"
    else:
        values, source = {}, "defaults"
        if name == "stopper":
            values["sensors"] = sorted(t.rsplit("/", 1)[1] for t in topics if t.startswith("/wing/laser/"))
    if overrides and name in overrides:
        values.update(overrides[name])
        source += " + overrides"
    return values, source


def replay_bag(bag: Path | str, nodes: Sequence[str] = ("stopper",), *, rate: float | None = None,
               backend: str = "inproc", param_overrides: Mapping[str, Mapping[str, Any]] | None = None,
               dds_options: Mapping[str, Any] | None = None) -> ReplayResult:
    """Replay ``bag`` into fresh ``nodes``; ``rate`` paces bag time to wall time (None: as fast as possible).

    ``param_overrides`` {node: {key: value}} change parameters against the recorded ones (what-if replays).
    """
    from wingtunnel.transport.inproc import InprocBackend

    unknown = [n for n in nodes if n not in REPLAYABLE_NODES]
    nodes = [n for n in REPLAYABLE_NODES if n in nodes]
    if unknown:
        raise ConfigError(f"--nodes: {unknown[0]!r} is not replayable; one of "
                          f"{', '.join(sorted(REPLAYABLE_NODES))} or all")
    if rate is not None and not rate > 0:
        raise ConfigError(f"--rate: expected a number > 0, got {rate}")
    if backend not in ("inproc", "dds"):
        raise ConfigError(f"--backend: expected inproc or dds, got {backend!r}")
    for name, keys in (param_overrides or {}).items():  # a typo must not replay unchanged as "identical"
        if name not in nodes:
            can = ", ".join(sorted(REPLAYABLE_NODES))
            raise ConfigError(f"--param {name}.{next(iter(keys), '')}: {name!r} is not replayed (--nodes "
                              f"{', '.join(nodes)}); nodes that can be: {can}")
        known = {f.name for f in importlib.import_module(REPLAYABLE_NODES[name]).PARAMETERS}
        for key in keys:
            if key not in known:
                raise ConfigError(f"--param {name}.{key}: the {name} node has no parameter {key!r}")
    reader = BagReader(bag)
    topics = reader.topics
    stats = reader.statistics
    recorded_params, session = _load_parameters(reader)
    start = stats.message_start_time if stats.message_count else 0
    end = stats.message_end_time if stats.message_count else 0
    t0 = min(int(session.get("start_ns", 0 if start < 10**15 else start)), start)

    # time grid: greatest common step of every play time from the session start (1 ms for a 1 kHz plant)
    steps = {t - t0 for t in map(play_time_ns, reader.messages()) if t > t0}
    grid = max(reduce(math.gcd, steps, 0) or 1_000_000, _MIN_GRID_NS)

    sim = InprocBackend(start_ns=t0)
    player = sim.create_node("bag_player")
    state: dict[str, Any] = {"inputs": [], "times": [], "i": 0, "pubs": {}, "dds": None, "dds_iter": iter(()),
                             "dds_next": None, "dds_pubs": {}}
    excluded = set(nodes)
    counts: dict[str, int] = {}
    wall0 = [time.monotonic()]

    def feed(now: int) -> None:
        inputs: list[BagMessage] = state["inputs"]
        times: list[int] = state["times"]
        i = state["i"]
        while i < len(inputs) and times[i] <= now:
            m = inputs[i]
            msg = m.msg
            if m.typename == "diagnostic_msgs/msg/DiagnosticArray":
                msg = _diag_from(msg, excluded)
            if msg is not None:
                state["pubs"][m.topic].publish(msg)
                counts[m.topic] += 1
            i += 1
        state["i"] = i
        nxt = state["dds_next"]
        while nxt is not None and play_time_ns(nxt) <= now:
            state["dds_pubs"][nxt.topic].publish(deserialize(nxt.data, nxt.typename))
            nxt = next(state["dds_iter"], None)
        state["dds_next"] = nxt
        if state["dds"] is not None:
            state["dds"].spin_once(0.0)
        if rate is not None:
            ahead = (now - t0) / 1e9 / rate - (time.monotonic() - wall0[0])
            if ahead > 0:
                time.sleep(ahead)

    # the player's timer is created first: at equal instants it fires before the replayed nodes' timers
    player.create_timer(grid / 1e9, lambda: feed(sim.now_ns()))

    replayed: dict[str, _Replayed] = {}
    parameters: dict[str, str] = {}
    for name in nodes:
        mod = importlib.import_module(REPLAYABLE_NODES[name])
        values, source = _node_values(name, recorded_params, topics, param_overrides)
        known = {f.name for f in mod.PARAMETERS}
        stale = sorted(k for k in values if k not in known)
        if stale:  # recorded by an older version of the node: keep what still exists, say what was dropped
            values = {k: v for k, v in values.items() if k in known}
            source += f" (ignored keys the node no longer has: {', '.join(stale)})"
        overridden = (param_overrides or {}).get(name, {})
        for key, retired in getattr(mod, "RETIRED_VALUES", {}).items():  # recorded values the node no
            old = recorded_params.get(name, {}).get(key)  # longer accepts (an override is checked as given)
            if isinstance(old, str) and old in retired and key not in overridden:
                values[key] = retired[old]
                source += f" ({key}: {old!r} was retired; replayed with {retired[old]!r})"
        if "wait_for_subscribers" in known:  # session wiring, not logic: no recorder here to wait for
            values["wait_for_subscribers"] = {}
        if "schedule_save_path" in known and "schedule_save_path" not in overridden:
            # the session's output (a temporary file, gone after the session): a replay writes nothing
            # there (it failed on the missing directory, or overwrote a file that still existed)
            values["schedule_save_path"] = ""
        parameters[name] = source
        tap = _TapNode(sim.create_node(mod.NODE_NAME), lambda *_: None)
        rp = _Replayed(name, tap, None, params_source=source)

        def sink(topic: str, msg: Any, rp: _Replayed = rp) -> None:
            rp.outputs.append((topic, sim.now_ns(), msg))

        rp.tap._sink = sink
        params = rp.tap.declare_parameters(mod.PARAMETERS, values)
        rp.obj = mod.setup(rp.tap, params)
        replayed[name] = rp

    published_by_test = {t for rp in replayed.values() for t in rp.tap.published}
    diag_type = "diagnostic_msgs/msg/DiagnosticArray"
    input_topics = sorted({t for rp in replayed.values() for t in rp.tap.subscribed if t in topics
                           and (t not in published_by_test or topics[t].typename == diag_type)})
    if not any(topics[t].message_count for t in input_topics):
        # nothing would be fed: the nodes would only idle, and "identical" would mean nothing
        wanted = sorted({t for rp in replayed.values() for t, typename in rp.tap.subscribed.items()
                         if t not in published_by_test or typename == diag_type})
        _close(replayed)
        sim.shutdown()
        raise ConfigError(f"bag {str(bag)!r}: no message on any input topic of the replayed "
                          f"{', '.join(nodes)} ({', '.join(wanted)}); nothing to replay")
    state["inputs"] = sorted(reader.messages(input_topics), key=play_time_ns)  # stable: log order on ties
    state["times"] = [play_time_ns(m) for m in state["inputs"]]
    state["pubs"] = {t: player.create_publisher(topics[t].typename, t, topics[t].qos) for t in input_topics}
    counts.update(dict.fromkeys(input_topics, 0))
    if backend == "dds":
        from wingtunnel.transport import create_backend
        options = dict(dds_options or {})
        delay_s = float(options.pop("delay_s", 1.0))
        dds = create_backend("dds", **options)
        dds_node = dds.create_node("wingtunnel_bag_player")
        state["dds"] = dds
        state["dds_pubs"] = {t: dds_node.create_publisher(info.typename, t, info.qos)
                             for t, info in topics.items()}
        state["dds_iter"] = iter(sorted(reader.messages(), key=play_time_ns))
        state["dds_next"] = next(state["dds_iter"], None)
        dds.spin_for(delay_s)  # discovery before playback (ros2 bag play --delay)

    try:
        wall0[0] = time.monotonic()  # pacing starts now, after the nodes' set-up (e.g. a controller design)
        feed(t0)  # messages logged at the session start
        sim.spin(until_ns=end)
    finally:
        _close(replayed)
        sim.shutdown()
        if state["dds"] is not None:
            state["dds"].shutdown()

    # recorded outputs of the replayed nodes
    recorded_out: dict[str, list[tuple[str, int, Any]]] = {n: [] for n in nodes}
    out_topics = sorted({t for rp in replayed.values() for t in rp.tap.published if t in topics})
    owners = {t: [n for n, rp in replayed.items() if t in rp.tap.published] for t in out_topics}
    for m in reader.messages(out_topics):
        msg = m.msg
        for n in owners[m.topic]:
            if m.typename == "diagnostic_msgs/msg/DiagnosticArray" and not _own_statuses(msg, n):
                continue
            recorded_out[n].append((m.topic, m.log_time_ns, msg))

    rec_events: list[Event] = []
    rep_events: list[Event] = []
    streams: dict[str, dict[str, Any]] = {}
    for n, rp in replayed.items():
        rec_events += extract_events(recorded_out[n], n)
        rep_events += extract_events(rp.outputs, n)
        if n == "controller":
            topic = "/wing/command"
            streams[topic] = _compare_stream([(t, m) for tp, t, m in recorded_out[n] if tp == topic],
                                             [(t, m) for tp, t, m in rp.outputs if tp == topic])
    rec_events.sort(key=lambda e: (e.t_ns, e.node, e.kind))
    rep_events.sort(key=lambda e: (e.t_ns, e.node, e.kind))
    return ReplayResult(str(bag), list(nodes), rec_events, rep_events, streams, counts, parameters, grid,
                        (end - t0) / 1e9)
