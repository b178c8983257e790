"""Real-time loops on dds: the default session (plant_sim, controller, stopper as three processes on
loopback Cyclone DDS) at a controller rate, run by the session machinery itself
(:func:`wingtunnel.nodes.session_run.run_session`), with the session's bag recorder unless ``record=False``.

Each node process is started as ``python -m wingtunnel.bench.node_probe`` instead of ``wingtunnel node``
(same arguments, same node code and process set-up; see :mod:`wingtunnel.bench.node_probe`), so that besides
the session summary we get each node's full jitter and latency distributions, its CPU use while it ran and
its peak RSS. The substitution is done by replacing ``session_run.node_command`` for the duration of the run
(there is no hook for it yet).

Figures of the controller loop, from its first laser sample on (when every node is set up and the plant
runs; the node's own counters, which include the start-up of the other processes, are kept as
``*_whole_run``): *period jitter* ``|t_k - t_{k-1} - T|`` of the timer callback starts;
*deadline misses* = periods without a tick + ticks ending after their period, from the controller's tick
times (the probe wraps its timer callback; :func:`wingtunnel.bench.node_probe.tick_misses`), as a fraction of
the periods of the run (the node's own LoopTimer count: ``deadline_miss_fraction_node``); *latency* = time
from the plant's laser sample stamp to the controller having published the command computed from it (the
node's own measurement; one system clock, one host).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from wingtunnel.bench.common import CpuShare, Fixture, ForeignRealtime, load_avg, log
from wingtunnel.bench.node_probe import PARAMS_ENV, PROBE_DIR_ENV

__all__ = ["bench_dds_loop", "set_floors"]


def set_floors(loop: dict[str, Any], floors: dict[str, float]) -> None:
    """Put ``floors`` (process -> DDS floor CPU fraction) into a dds loop's result, with each process's CPU
    over its floor (``cpu_over_floor``, ``cpu_over_floor_max``)."""
    cpu = loop["cpu_fraction"]
    loop["cpu_floor_fraction"] = dict(floors)
    loop["cpu_over_floor"] = {k: cpu[k] / v for k, v in floors.items() if v > 0 and k in cpu}
    loop["cpu_over_floor_max"] = max(loop["cpu_over_floor"].values(), default=0.0)


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _tip_sensors(fx: Fixture) -> list[str]:
    return [s for s in fx.sensors if s.startswith("tip")] or fx.sensors[:1]


def _client_figures(client: Any, summary: dict[str, Any], bag_dir: Path) -> dict[str, Any]:
    """What the Foxglove client got against the bag's stamps of the same topics; the bridge's CPU."""
    from wingtunnel.bags.reader import BagReader
    from wingtunnel.bench.foxglove_client import compare_with_published
    from wingtunnel.msgs.cdr import header_stamp_ns

    published: dict[str, list[int]] = {t: [] for t in client.topics}
    for m in BagReader(bag_dir).messages(client.topics):
        published[m.topic].append(header_stamp_ns(m.data))
    cmp = compare_with_published(client.stamps, published)
    fg = summary.get("foxglove") or {}
    missing = [v["missing"] for v in cmp.values()]
    return {
        "foxglove_client": {"topics": cmp, "error": client.error, "bridge": fg,
                            "server_status": list(client.server_status), "resubscribed": client.resubscribed},
        # every sample in the client's window, on every topic; a client that got nothing counts as all lost
        "foxglove_missing": (sum(missing) if all(m is not None for m in missing)
                             else sum(len(v) for v in published.values())),
        "foxglove_received": sum(v["received"] for v in cmp.values()),
    }


def _probe_command(name: str, backend: str, params_file: Path, summary_file: Path,
                   realtime_priority: int = 0) -> list[str]:
    return [sys.executable, "-m", "wingtunnel.bench.node_probe", name, "--backend", backend,
            "--params", str(params_file), "--summary", str(summary_file),
            "--realtime-priority", str(realtime_priority)]


def bench_dds_loop(fx: Fixture, rate_hz: float, duration_s: float, *,
                   realtime_priority: int | None = None,
                   node_params: dict[str, dict[str, Any]] | None = None,
                   record: bool = True, floor: bool = True, foxglove: bool = False,
                   secure: bool = False) -> dict[str, Any]:
    """One dds session at ``rate_hz`` for ``duration_s``: controller-loop figures, per-node resources.

    ``record``: with the session's bag recorder (its CPU is ``cpu_fraction["recorder"]``; every topic's
    published and recorded counts, ``messages_lost``). ``floor``: then the DDS floor of the same session
    (:mod:`wingtunnel.bench.dds_floor`), ``cpu_floor_fraction`` with the same keys. ``foxglove`` (needs
    ``record``): the session runs with its live view (``--foxglove``; the bridge's CPU is
    ``cpu_fraction["foxglove_bridge"]``) and a Foxglove client (:mod:`wingtunnel.bench.foxglove_client`)
    subscribed to the tip lasers; ``foxglove_client`` compares what it received with the bag, and
    ``foxglove_missing`` sums the samples it did not get. ``secure``: the same session with DDS Security
    (``--secure``, a fresh keystore; needs ``./dev.sh setup --secure``).
    """
    from wingtunnel.nodes import session_run

    if foxglove and not record:
        raise ValueError("foxglove: the client's samples are checked against the bag (record=True)")
    bag_dir = Path(tempfile.mkdtemp(prefix="bag-", dir=fx.workdir)) / "bag" if record else None
    cfg = fx.session_config("dds", duration_s, rate_hz, bag_dir=bag_dir)
    if secure:
        from wingtunnel.security.keystore import create_session_keystore

        cfg["security"]["keystore"] = str(create_session_keystore(Path(fx.workdir) / "keystore"))
    if realtime_priority is not None:  # 0: ordinary scheduling, no mlockall (comparison run)
        cfg["dds"]["realtime_priority"] = int(realtime_priority)
    probe_dir = Path(tempfile.mkdtemp(prefix="probe-", dir=fx.workdir))
    old_env = os.environ.get(PROBE_DIR_ENV)
    os.environ[PROBE_DIR_ENV] = str(probe_dir)
    os.environ[PARAMS_ENV] = json.dumps(node_params or {})
    original = session_run.node_command
    session_run.node_command = _probe_command
    load0 = load_avg()
    share = CpuShare()
    t0 = time.monotonic()
    foreign = ForeignRealtime()
    client = None
    live = None
    if foxglove:
        from wingtunnel.bench.foxglove_client import FoxgloveCounter
        from wingtunnel.msgs.topics import laser_topic

        port = _free_port()
        live = (port, "127.0.0.1")
        client = FoxgloveCounter(f"ws://127.0.0.1:{port}", [laser_topic(s) for s in _tip_sensors(fx)])
        client.start()  # connects once the bridge listens, then counts until the bridge closes
    try:
        with foreign:
            summary = session_run.run_session(cfg, "dds", live=live)
    finally:
        if client is not None:
            client.stop()
            client.join(10.0)
        session_run.node_command = original
        os.environ.pop(PARAMS_ENV, None)
        if old_env is None:
            os.environ.pop(PROBE_DIR_ENV, None)
        else:
            os.environ[PROBE_DIR_ENV] = old_env
    wall = time.monotonic() - t0
    cpu_share = share.shares()
    busy_cores = share.busy_cores()
    probes: dict[str, dict[str, Any]] = {}
    for f in sorted(probe_dir.glob("*.probe.json")):
        d = json.loads(f.read_text(encoding="utf-8"))
        probes[str(d["name"])] = d
    whole = probes.get("controller", {})
    ctl = whole.get("steady") or whole  # from the first laser sample on (else the whole process life)
    plant = probes.get("plant_sim", {})
    jit = ctl.get("period_jitter_us", {})
    lat = ctl.get("latency_us", {})
    ticks = int(ctl.get("ticks", 0))
    misses = int(ctl.get("skipped_periods", 0)) + int(ctl.get("overruns", 0))
    periods = ticks + int(ctl.get("skipped_periods", 0))
    node_misses, node_periods = misses, periods
    ind = whole.get("ticks_independent")
    if ind and ind.get("periods"):  # from the tick times (robust to the node's deadline bookkeeping)
        misses = int(ind["skipped"]) + int(ind["overruns"])
        periods = int(ind["periods"])
    w_misses = int(whole.get("skipped_periods", 0)) + int(whole.get("overruns", 0))
    w_periods = int(whole.get("ticks", 0)) + int(whole.get("skipped_periods", 0))
    out: dict[str, Any] = {
        "rate_hz": rate_hz,
        "duration_s": duration_s,
        "measured_rate_hz": summary["controller"]["rate_hz"],
        "jitter_p50_us": float(jit.get("p50", 0.0)),
        "jitter_p99_us": float(jit.get("p99", 0.0)),
        "jitter_max_us": float(jit.get("max", 0.0)),
        "deadline_misses": misses,
        "skipped_periods": int(ind["skipped"]) if ind else int(ctl.get("skipped_periods", 0)),
        "overruns": int(ind["overruns"]) if ind else int(ctl.get("overruns", 0)),
        "miss_source": str(ind.get("source", "tick times")) if ind else "node counters",
        "deadline_miss_fraction_node": node_misses / node_periods if node_periods else 1.0,
        "node_skipped_periods": int(ctl.get("skipped_periods", 0)),
        "node_overruns": int(ctl.get("overruns", 0)),
        "periods": periods,
        "deadline_miss_fraction": misses / periods if periods else 1.0,
        "steady_state": "steady" in whole,
        "deadline_miss_fraction_whole_run": w_misses / w_periods if w_periods else 1.0,
        "jitter_p99_us_whole_run": float(whole.get("period_jitter_us", {}).get("p99", 0.0)),
        "latency_p50_us": float(lat.get("p50", 0.0)),
        "latency_p99_us": float(lat.get("p99", 0.0)),
        "latency_max_us": float(lat.get("max", 0.0)),
        "transport_p50_us": float(whole.get("transport_us", {}).get("p50", 0.0)),
        "transport_p99_us": float(whole.get("transport_us", {}).get("p99", 0.0)),
        "transport_max_us": float(whole.get("transport_us", {}).get("max", 0.0)),
        # the compensator step + publish wherever it ran (the sample trigger's callback or the tick)
        "controller_exec_p50_us": float(ctl.get("compute_us", ctl.get("exec_us", {})).get("p50", 0.0)),
        "controller_exec_p99_us": float(ctl.get("compute_us", ctl.get("exec_us", {})).get("p99", 0.0)),
        "controller_tick_exec_p99_us": float(ctl.get("exec_us", {}).get("p99", 0.0)),
        "plant_jitter_p99_us": float(plant.get("period_jitter_us", {}).get("p99", 0.0)),
        "plant_deadline_misses": int(plant.get("skipped_periods", 0)) + int(plant.get("overruns", 0)),
        "plant_sim_lag_steps": summary["plant"].get("sim_lag_steps"),
        "command_latency_at_plant_p99_us": float(plant.get("latency_us", {}).get("p99", 0.0)),
        "cpu_fraction": {k: float(v.get("cpu_fraction", 0.0)) for k, v in probes.items()},
        # the node's own Python (main) beside the DDS library's threads (recv, dq.user, tev, ...)
        "cpu_threads": {k: dict(v.get("cpu_threads", {})) for k, v in probes.items()},
        "topics": summary.get("topics"),
        "peak_rss_mb": {k: float(v.get("peak_rss_mb", 0.0)) for k, v in probes.items()},
        "sched_policy": {k: str(v.get("sched_policy")) for k, v in probes.items()},
        "stopper_deployed": bool(summary["stopper_deployed"]),
        # why and when (session time): a deployed session's later figures are not the nominal session's
        "stopper_cause": summary.get("stopper_cause"),
        "stopper_deployed_at_s": summary.get("stopper_deployed_at_s"),
        "session_wall_s": wall,
        "load_avg_before": load0,
        "load_avg_after": load_avg(),
        "machine_cpu_share": cpu_share,  # /proc/stat tick samples: steal is sound, the rest aliased
        "machine_busy_cores": busy_cores,  # from the tasks' own CPU times, session start-up included
        "foreign_realtime_processes": foreign.summary(),
    }
    out["realtime_priority"] = int(cfg["dds"]["realtime_priority"])
    out["secure"] = bool(secure)
    out["node_params"] = node_params or {}
    if record:
        rec = summary.get("recorder") or {}
        out["cpu_fraction"]["recorder"] = float(rec.get("cpu_fraction") or 0.0)
        rows = summary.get("topics") or []
        out["messages_published"] = sum(int(r["published"] or 0) for r in rows if r["published"] is not None)
        out["messages_recorded"] = sum(int(r["recorded"]) for r in rows)
        # lost: published but not recorded, topic by topic (a topic without a published count is not judged)
        out["messages_lost"] = sum(max(0, int(r["published"]) - int(r["recorded"])) for r in rows
                                   if r["published"] is not None)
        if client is not None and bag_dir is not None:
            out.update(_client_figures(client, summary, bag_dir))
            bridge = out["foxglove_client"]["bridge"]
            out["cpu_fraction"]["foxglove_bridge"] = float(bridge.get("cpu_fraction") or 0.0)
        if bag_dir is not None:
            shutil.rmtree(bag_dir.parent, ignore_errors=True)
    out["cpu_total_fraction"] = sum(out["cpu_fraction"].values())
    if floor:
        from wingtunnel.bench.dds_floor import floor_fractions, run_floor

        ss = fx.model.state_space(57.0)
        sensors = fx.sensors
        tips = fx.monitored_sensors(cfg)
        fl: dict[str, Any] = {}
        for attempt in range(2):  # a floor process that failed (its log is in the result) is run once more
            fl = run_floor(ss.state_names, sensors, tips, rate_hz, min(duration_s, 10.0), recorder=record,
                           realtime_priority=out["realtime_priority"],
                           workdir=Path(tempfile.mkdtemp(prefix="floor-", dir=fx.workdir)))
            failed = {k: v for k, v in fl.items() if "cpu_fraction" not in v}
            if not failed:
                break
            log(f"dds floor at {rate_hz:g} Hz, attempt {attempt + 1}: failed {failed}")
        out["floor_failures"] = {k: v for k, v in fl.items() if "cpu_fraction" not in v}
        out["floor"] = fl
        set_floors(out, floor_fractions(fl))
    log(f"dds {rate_hz:g} Hz, {duration_s:g} s (SCHED_FIFO {out['realtime_priority']}): "
        f"jitter p99 {out['jitter_p99_us']:.0f} us, misses "
        f"{misses}/{periods}, latency p99 {out['latency_p99_us']:.0f} us (wall {wall:.1f} s, load "
        f"{out['load_avg_after'][0]}, machine {busy_cores:.2f} cores busy, "
        f"steal {cpu_share.get('steal', 0.0) * 100:.0f} %, other real-time processes up to "
        f"{out['foreign_realtime_processes']['max']:.0f})")
    return out
