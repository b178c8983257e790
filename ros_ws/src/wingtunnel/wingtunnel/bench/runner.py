"""``wingtunnel bench``: every benchmark in one run, on this machine (see docs/benchmarks.md).

Order: design and sweep speed (cheap, CPU only), controller step, lockstep speed (inproc sessions), then the
real-time loops on dds (500 Hz, 1 kHz, 500 Hz for 60 s, 500 Hz with the Foxglove live view and a client,
1 kHz with ordinary scheduling). The load average is recorded before and after, and around each dds run,
because real-time figures on a shared machine depend on it.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from typing import Any

from wingtunnel.bench.common import CpuShare, Fixture, load_avg, log

__all__ = ["BenchPlan", "run_bench"]


@dataclass(frozen=True)
class BenchPlan:
    """Sizes of one bench run."""

    quick: bool
    step_samples: int
    dds_duration_s: float
    lockstep_duration_s: float
    design_repeats: int
    rates_hz: tuple[float, ...] = (500.0, 1000.0)

    @classmethod
    def make(cls, quick: bool) -> BenchPlan:
        if quick:
            return cls(quick=True, step_samples=3000, dds_duration_s=2.0, lockstep_duration_s=3.0,
                       design_repeats=1)
        return cls(quick=False, step_samples=20000, dds_duration_s=15.0, lockstep_duration_s=10.0,
                   design_repeats=7)


def security_cost(open_run: dict[str, Any], secure_run: dict[str, Any]) -> dict[str, Any]:
    """The default session with and without DDS Security, side by side (same rate and duration): CPU per
    process [core], all processes together, controller latency p99 [us], deadline misses, messages lost."""
    cpu_o, cpu_s = open_run.get("cpu_fraction", {}), secure_run.get("cpu_fraction", {})
    return {
        "cpu_fraction_open": dict(cpu_o),
        "cpu_fraction_secure": dict(cpu_s),
        "cpu_ratio": {k: cpu_s[k] / cpu_o[k] for k in cpu_s if cpu_o.get(k)},
        "cpu_total_open": float(open_run.get("cpu_total_fraction", 0.0)),
        "cpu_total_secure": float(secure_run.get("cpu_total_fraction", 0.0)),
        "latency_p99_us_open": float(open_run.get("latency_p99_us", 0.0)),
        "latency_p99_us_secure": float(secure_run.get("latency_p99_us", 0.0)),
        "deadline_miss_fraction_open": float(open_run.get("deadline_miss_fraction", 1.0)),
        "deadline_miss_fraction_secure": float(secure_run.get("deadline_miss_fraction", 1.0)),
        "messages_lost_secure": secure_run.get("messages_lost"),
    }


def run_bench(quick: bool = False, *, dds: bool = True) -> dict[str, Any]:
    """Run the benchmarks; the result dict (what ``--json`` prints)."""
    from wingtunnel.bench.controller_step import bench_controller_step
    from wingtunnel.bench.dds_loop import bench_dds_loop, set_floors
    from wingtunnel.bench.design_speed import bench_design, bench_sweep
    from wingtunnel.bench.goals import evaluate
    from wingtunnel.bench.lockstep import bench_lockstep
    from wingtunnel.bench.machine import machine_info

    plan = BenchPlan.make(quick)
    t0 = time.monotonic()
    result: dict[str, Any] = {"quick": quick, "machine": machine_info(), "load_avg_before": load_avg(),
                              "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    fx = Fixture(quick=quick)
    share = CpuShare()
    try:
        log(f"{'quick' if quick else 'full'} run, load average {result['load_avg_before']}")
        result.update(bench_design(fx, 500.0, plan.design_repeats))
        result.update(bench_sweep(fx, 400))
        log("controller step ...")
        result.update(bench_controller_step(fx, 1000.0, plan.step_samples))
        log("controller step p50 {p50:.1f} us, p99 {p99:.1f} us".format(**result["controller_step_us"]))
        log("lockstep sessions ...")
        result.update(bench_lockstep(fx, plan.lockstep_duration_s, 500.0))
        loops: dict[str, Any] = {}
        rss: dict[str, float] = {}
        if dds:
            for rate in plan.rates_hz:
                log(f"dds session at {rate:g} Hz for {plan.dds_duration_s:g} s ...")
                d = bench_dds_loop(fx, rate, plan.dds_duration_s)
                loops[f"{rate:g}"] = d
                for k, v in d["peak_rss_mb"].items():
                    rss[k] = max(rss.get(k, 0.0), v)
            if not quick:  # the default session for a minute: no message lost over a longer record
                log("dds session at 500 Hz for 60 s ...")
                d = bench_dds_loop(fx, 500.0, 60.0)
                loops["500_60s"] = d
            log(f"dds session at 500 Hz for {plan.dds_duration_s:g} s with --foxglove and a client ...")
            d = bench_dds_loop(fx, 500.0, plan.dds_duration_s, floor=False, foxglove=True)
            base = loops.get("500", {})
            if base.get("cpu_floor_fraction"):  # the same session's floors (the bridge has none)
                set_floors(d, base["cpu_floor_fraction"])
            loops["500_foxglove"] = d
            log(f"foxglove client: {d.get('foxglove_received', 0)} tip laser samples, "
                f"{d.get('foxglove_missing')} missing")
            from wingtunnel.security.session import secure_binding

            if secure_binding() is not None and "500" in loops:  # issue 15: what DDS Security costs
                log(f"dds session at 500 Hz for {plan.dds_duration_s:g} s with --secure ...")
                d = bench_dds_loop(fx, 500.0, plan.dds_duration_s, floor=False, secure=True)
                loops["500_secure"] = d
                result["security_cost"] = security_cost(loops["500"], d)
                log("secure: cpu total {cpu_total_secure:.2f} vs {cpu_total_open:.2f} core, latency p99 "
                    "{latency_p99_us_secure:.0f} vs {latency_p99_us_open:.0f} us".format(
                        **result["security_cost"]))
            else:
                result["security_cost"] = {"skipped": "no secure dds binding (./dev.sh setup --secure)"}
            if not quick:  # what SCHED_FIFO + mlockall buy: the 1 kHz loop as ordinary processes
                log(f"dds session at 1000 Hz for {plan.dds_duration_s:g} s, ordinary scheduling ...")
                d = bench_dds_loop(fx, 1000.0, plan.dds_duration_s, realtime_priority=0, record=False,
                                   floor=False)
                result["dds_loop_sched_other"] = {"1000": d}
                result["peak_rss_mb_sched_other"] = dict(d["peak_rss_mb"])
        result["dds_loop"] = loops
        result["peak_rss_mb"] = rss
    finally:
        shutil.rmtree(fx.workdir, ignore_errors=True)
    ls = result.get("lockstep_speed_x", {})
    floor = ls.get("numpy_floor_session_rates")
    if floor:
        # floor_with_messages: what a session with no node logic at all would reach (the goals' upper bound)
        result["lockstep_ratio_to_floor"] = {k: ls[k] / floor for k in ("no_recording", "recording")
                                             if k in ls}
        if "numpy_floor_with_messages" in ls:
            result["lockstep_ratio_to_floor"]["floor_with_messages"] = ls["numpy_floor_with_messages"] / floor
    result["load_avg_after"] = load_avg()
    result["machine_cpu_share"] = share.shares()
    result["machine_busy_cores"] = share.busy_cores()
    result["wall_s"] = time.monotonic() - t0
    result["goals"] = evaluate(result)
    log(f"done in {result['wall_s']:.0f} s, load average {result['load_avg_after']}")
    return result
