"""A node process with measurement: ``python -m wingtunnel.bench.node_probe NAME ...`` (same arguments as
``wingtunnel node``), used by the dds benchmark in place of ``wingtunnel node``.

It runs the node exactly as :func:`wingtunnel.nodes.process.run_node` does (same backend, node code, garbage
collector freeze, SCHED_FIFO request) and, on exit, writes ``<probe_dir>/<name>.probe.json`` with what the
node's own summary does not carry: the full distributions of the loop's period jitter and of the
sample-to-command latency (p50/p99/max from the node's ring buffers), the CPU time the process used while
the node ran (psutil) and how it splits between the node's own Python (the main thread) and the DDS
library's threads (``cpu_threads``, from ``/proc/self/task``), its peak resident set size (``VmHWM`` of
``/proc/self/status``) and its scheduling policy. In the controller it also times each laser callback
against the sample's stamp (*transport delay*: plant publish -> controller callback start), which splits the
sample-to-command latency into the transport and the compute (``compute_us``: the compensator step and the
publish, in the callback of the sample that completed its period's set or, for a late set, in the tick).
The probe directory comes from the environment variable
``WINGTUNNEL_BENCH_PROBE_DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from wingtunnel.nodes.realtime import thread_cpu_s

__all__ = ["AFFINITY_ENV", "PARAMS_ENV", "PROBE_DIR_ENV", "PROFILE_ENV", "main", "peak_rss_mb",
           "ring_stats_us", "thread_cpu_fractions", "tick_misses"]

PROBE_DIR_ENV = "WINGTUNNEL_BENCH_PROBE_DIR"
#: JSON ``{"<node>": {param: value}}``: parameter overrides for the probed nodes (bench experiments).
PARAMS_ENV = "WINGTUNNEL_BENCH_NODE_PARAMS"
#: JSON ``{"<node>": [cpu, ...]}``: CPU affinity of the probed node processes (bench experiments).
AFFINITY_ENV = "WINGTUNNEL_BENCH_AFFINITY"
#: Set (to anything) to write a cProfile of each node process to the probe directory (profiling runs only).
PROFILE_ENV = "WINGTUNNEL_BENCH_PROFILE"


def peak_rss_mb() -> float:
    """Peak resident set size of this process [MB] (``VmHWM``; ``ru_maxrss`` where /proc is absent)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def ring_stats_us(values_ns: np.ndarray) -> dict[str, float]:
    """p50/p99/max [us] of a node timing ring (nanoseconds); zeros when empty."""
    v = np.asarray(values_ns, dtype=float)
    if v.size == 0:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0, "n": 0.0}
    return {
        "p50": float(np.percentile(v, 50)) / 1e3,
        "p99": float(np.percentile(v, 99)) / 1e3,
        "max": float(v.max()) / 1e3,
        "n": float(v.size),
    }


def ring_since(ring: Any, n0: int) -> np.ndarray:
    """The samples a :class:`~wingtunnel.nodes.timing.Ring` got after it held ``n0`` (those still stored)."""
    cap = ring._buf.shape[0]
    k = min(ring.n - n0, cap)
    if k <= 0:
        return ring._buf[:0]
    idx = np.arange(ring.n - k, ring.n) % cap
    return ring._buf[idx]


def _steady(obj: Any, snap: dict[str, int]) -> dict[str, Any]:
    """Loop figures from the first laser sample on (start-up of the other processes excluded)."""
    loop = obj.loop
    if id(loop) != snap["loop_id"]:  # the node restarted its loop statistics itself (at its first sample set)
        snap = dict(snap, ticks=0, skipped=0, overruns=0, jit_n=0, exec_n=0)
    return {
        "period_jitter_us": ring_stats_us(ring_since(loop.period_jitter, snap["jit_n"])),
        "latency_us": ring_stats_us(ring_since(obj.latency, snap["lat_n"])),
        "exec_us": ring_stats_us(ring_since(loop.exec_ns, snap["exec_n"])),
        **({"compute_us": ring_stats_us(ring_since(obj.compute, snap.get("cmp_n", 0)))}
           if hasattr(obj, "compute") else {}),
        "ticks": int(loop.ticks) - snap["ticks"],
        "skipped_periods": int(loop.deadline_misses) - snap["skipped"],
        "overruns": int(loop.overruns) - snap["overruns"],
        "window_complete": bool(loop.period_jitter.n - snap["jit_n"] <= loop.period_jitter._buf.shape[0]),
    }


def thread_cpu_fractions(before: dict[int, tuple[str, float]], after: dict[int, tuple[str, float]],
                         wall_s: float, main_tid: int) -> dict[str, float]:
    """CPU [cores] of each thread name between two :func:`wingtunnel.nodes.realtime.thread_cpu_s` snapshots
    over ``wall_s``: the main thread (the node's Python) as ``main``, threads of one name summed, a thread
    started in between counted from 0 (one that ended in between is missing: the process total has it)."""
    out: dict[str, float] = {}
    for tid, (name, cpu1) in after.items():
        key = "main" if tid == main_tid else name
        cpu0 = before.get(tid, (name, 0.0))[1]
        out[key] = out.get(key, 0.0) + max(0.0, cpu1 - cpu0) / max(wall_s, 1e-9)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _extras(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    loop = getattr(obj, "loop", None) or getattr(obj, "timer_stats", None)
    if loop is not None:
        out["period_jitter_us"] = ring_stats_us(loop.period_jitter.values())
        out["lateness_us"] = ring_stats_us(loop.lateness.values())
        out["exec_us"] = ring_stats_us(loop.exec_ns.values())
        out["ticks"] = int(loop.ticks)
        out["skipped_periods"] = int(loop.deadline_misses)
        out["overruns"] = int(loop.overruns)
        out["period_ns"] = int(loop.period_ns)
    compute = getattr(obj, "compute", None)  # the controller's compensator step + publish
    if compute is not None:
        out["compute_us"] = ring_stats_us(compute.values())
    for attr in ("latency", "cmd_latency"):
        ring = getattr(obj, attr, None)
        if ring is not None:
            out["latency_us"] = ring_stats_us(ring.values())
    return out


def _instrument_controller() -> Any:
    """Wrap the controller's laser callbacks: ring of (callback start - sample stamp) [ns]."""
    from wingtunnel.nodes import controller as cmod
    from wingtunnel.nodes import messages as mk
    from wingtunnel.nodes.timing import Ring

    ring = Ring(65536)
    original = cmod.ControllerNode._make_laser_cb

    def make(self: Any, i: int) -> Any:
        cb = original(self, i)
        now, stamp, add = self.node.now_ns, mk.stamp_ns, ring.add

        def wrapped(msg: Any) -> None:
            if not STEADY:  # first sample: every node is set up, the plant runs
                loop = self.loop
                STEADY.update(loop_id=id(loop), ticks=int(loop.ticks), skipped=int(loop.deadline_misses),
                              overruns=int(loop.overruns), jit_n=loop.period_jitter.n,
                              exec_n=loop.exec_ns.n, lat_n=self.latency.n, cmp_n=self.compute.n)
            t = now()  # the callback's start: a sample that completes its period's set computes in it
            cb(msg)
            add(t - stamp(msg.header))

        return wrapped

    cmod.ControllerNode._make_laser_cb = make  # type: ignore[method-assign]
    original_timer = cmod.ControllerNode._on_timer
    clock = time.monotonic_ns

    def timed(self: Any) -> None:
        t0 = clock()
        original_timer(self)
        if STEADY:
            stats = getattr(self.timer, "stats", None)  # the backend's deadline of this callback (monotonic)
            TICKS.add(t0, clock(), int(getattr(stats, "last_due_ns", 0) or 0))

    cmod.ControllerNode._on_timer = timed  # type: ignore[method-assign]
    return ring


class _TickLog:
    """Start and end (CLOCK_MONOTONIC ns) of every controller tick from the first sample on."""

    def __init__(self, capacity: int = 400_000) -> None:
        self.start = np.zeros(capacity, dtype=np.int64)
        self.end = np.zeros(capacity, dtype=np.int64)
        self.due = np.zeros(capacity, dtype=np.int64)
        self.n = 0

    def add(self, t0: int, t1: int, due: int) -> None:
        if self.n < self.start.shape[0]:
            self.start[self.n] = t0
            self.end[self.n] = t1
            self.due[self.n] = due
            self.n += 1


TICKS = _TickLog()


def tick_misses(start_ns: np.ndarray, end_ns: np.ndarray, period_ns: int,
                due_ns: np.ndarray | None = None) -> dict[str, Any]:
    """Deadline misses of a periodic loop from its tick times (not the node's own counters).

    With ``due_ns`` (the timer's deadline of each callback, same clock): a deadline the timer jumped over is
    *skipped*, a callback that ended after its next deadline is an *overrun*. Without it the deadline grid is
    estimated: phase = the most frequent start offset modulo the period (10 us bins) minus 20 us; a period of
    the grid without a tick start is skipped, a tick ending after the end of its period an overrun.
    """
    if start_ns.size < 2:
        return {"periods": 0.0, "skipped": 0.0, "overruns": 0.0, "miss_fraction": 0.0}
    P = float(period_ns)
    ref = int(start_ns[0])
    if due_ns is not None and due_ns.size == start_ns.size and np.all(due_ns > 0):
        d = (due_ns - ref).astype(float)
        steps = np.round(np.diff(d) / P).astype(np.int64)
        periods = int(steps.sum()) + 1
        skipped = int(np.clip(steps - 1, 0, None).sum())
        overruns = int(np.count_nonzero((end_ns - ref).astype(float) > d + P))
        source = "timer deadlines"
    else:
        rel = (start_ns - ref).astype(float)
        off = np.mod(rel, P)
        hist, edges = np.histogram(off, bins=max(1, int(P // 10_000)), range=(0.0, P))
        phase = float(edges[int(np.argmax(hist))]) - 20_000.0
        slot = np.floor((rel - phase) / P).astype(np.int64)
        periods = int(slot[-1] - slot[0] + 1)
        skipped = periods - int(np.unique(slot).size)
        overruns = int(np.count_nonzero((end_ns - ref).astype(float) > (slot + 1) * P + phase))
        source = "estimated grid"
    return {"periods": float(periods), "skipped": float(skipped), "overruns": float(overruns),
            "miss_fraction": (skipped + overruns) / periods if periods else 0.0,
            "exec_p99_us": float(np.percentile(end_ns - start_ns, 99)) / 1e3, "source": source}


#: Counters of the controller loop at its first laser sample (filled by the instrumented callback).
STEADY: dict[str, int] = {}


def main(argv: list[str] | None = None) -> int:
    import psutil

    from wingtunnel.nodes import process

    ap = argparse.ArgumentParser(prog="python -m wingtunnel.bench.node_probe")
    ap.add_argument("name")
    ap.add_argument("--backend", default="dds")
    ap.add_argument("--params", required=True)
    ap.add_argument("--summary", default=None)
    ap.add_argument("--realtime-priority", type=int, default=0)
    args = ap.parse_args(argv)
    probe_dir = Path(os.environ.get(PROBE_DIR_ENV, "."))
    params = json.loads(Path(args.params).read_text(encoding="utf-8"))
    extra = json.loads(os.environ.get(PARAMS_ENV, "{}") or "{}").get(args.name, {})
    params.update(extra)  # bench experiments: node parameters the session file has no key for
    cpus = json.loads(os.environ.get(AFFINITY_ENV, "{}") or "{}").get(args.name)
    if cpus and hasattr(os, "sched_setaffinity"):  # before the backend starts its threads (they inherit it)
        os.sched_setaffinity(0, [int(c) for c in cpus])
    mod = process.node_module(args.name)
    me = psutil.Process()
    held: dict[str, Any] = {}
    original_setup = mod.setup

    def setup(node: Any, values: dict[str, Any]) -> Any:
        obj = original_setup(node, values)
        held["obj"] = obj
        held["cpu0"] = me.cpu_times()
        held["threads0"] = thread_cpu_s()
        held["t0"] = time.monotonic()
        close = getattr(obj, "close", None)
        if close is not None:  # the threads' CPU before the backend shuts its DDS threads down

            def closing() -> Any:
                held["threads1"], held["threads_t1"] = thread_cpu_s(), time.monotonic()
                return close()

            obj.close = closing
        held["rss_after_setup_mb"] = me.memory_info().rss / 2**20
        return obj

    mod.setup = setup
    transport = _instrument_controller() if args.name == "controller" else None
    t_start = time.monotonic()
    summary: dict[str, Any] = {}
    prof = None
    if os.environ.get(PROFILE_ENV):  # cProfile (CPU time) of the whole process -> <name>.pstats
        import cProfile

        prof = cProfile.Profile(time.process_time)
        prof.enable()
    try:
        summary = process.run_node(
            args.name, args.backend, params, summary=args.summary, realtime_priority=args.realtime_priority
        )
    finally:
        mod.setup = original_setup
        cpu1 = me.cpu_times()
        if "threads1" not in held:
            held["threads1"], held["threads_t1"] = thread_cpu_s(), time.monotonic()
        if prof is not None:
            prof.disable()
            probe_dir.mkdir(parents=True, exist_ok=True)
            prof.dump_stats(str(probe_dir / f"{args.name}.pstats"))
        t1 = time.monotonic()
        probe: dict[str, Any] = {"name": args.name, "pid": os.getpid(), "peak_rss_mb": peak_rss_mb()}
        if "obj" in held:
            cpu0 = held["cpu0"]
            busy = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
            wall = max(t1 - held["t0"], 1e-9)
            probe.update(
                {
                    "cpu_s": busy,
                    "cpu_user_s": cpu1.user - cpu0.user,
                    "cpu_system_s": cpu1.system - cpu0.system,
                    "run_wall_s": wall,
                    "cpu_fraction": busy / wall,
                    "cpu_threads": thread_cpu_fractions(held["threads0"], held["threads1"],
                                                        held["threads_t1"] - held["t0"], os.getpid()),
                    "setup_wall_s": held["t0"] - t_start,
                    "rss_after_setup_mb": held["rss_after_setup_mb"],
                }
            )
            probe.update(_extras(held["obj"]))
        if transport is not None:
            probe["transport_us"] = ring_stats_us(transport.values())
            if STEADY and "obj" in held:
                probe["steady"] = _steady(held["obj"], STEADY)
                n = TICKS.n
                if os.environ.get(PROFILE_ENV):  # profiling runs: keep the raw tick times too
                    np.save(probe_dir / f"{args.name}.ticks.npy",
                            np.stack([TICKS.start[:n], TICKS.end[:n], TICKS.due[:n]]))
                probe["ticks_independent"] = tick_misses(TICKS.start[:n], TICKS.end[:n],
                                                         int(held["obj"].loop.period_ns), TICKS.due[:n])
        try:
            probe["sched_policy"] = {0: "SCHED_OTHER", 1: "SCHED_FIFO", 2: "SCHED_RR"}.get(
                os.sched_getscheduler(0), str(os.sched_getscheduler(0))
            )
        except (AttributeError, OSError):
            probe["sched_policy"] = "unknown"
        probe["threads"] = me.num_threads()
        probe["node_summary"] = summary
        probe_dir.mkdir(parents=True, exist_ok=True)
        (probe_dir / f"{args.name}.probe.json").write_text(json.dumps(probe, default=str), encoding="utf-8")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
