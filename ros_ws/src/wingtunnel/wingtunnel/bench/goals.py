"""The benchmark's goals (issue 7) and their verdicts, and the plain-text report."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["GOALS", "Goal", "evaluate", "format_report"]


@dataclass(frozen=True)
class Goal:
    """A figure of the result (``path`` into the JSON), a bound and its sense."""

    name: str
    path: tuple[str, ...]
    bound: float
    upper: bool  # True: value < bound passes; False: value >= bound passes
    unit: str


_K1 = ("dds_loop", "1000")
_K5 = ("dds_loop", "500")
_K60 = ("dds_loop", "500_60s")
_KF = ("dds_loop", "500_foxglove")


def _session_goals(label: str, key: tuple[str, ...], misses: float) -> tuple[Goal, ...]:
    """Issue 13's goals of one recorded dds session (the default session at a controller rate)."""
    return (
        Goal(f"{label} deadline misses", (*key, "deadline_miss_fraction"), misses, True, "fraction"),
        Goal(f"{label} sample-to-command latency p99", (*key, "latency_p99_us"), 1000.0, True, "us"),
        Goal(f"{label} all processes CPU, recorder on", (*key, "cpu_total_fraction"), 1.0 + 1e-9, True,
             "cores"),
        Goal(f"{label} worst node CPU / its DDS floor", (*key, "cpu_over_floor_max"), 3.0 + 1e-9, True,
             "ratio"),
        Goal(f"{label} messages lost (published - recorded)", (*key, "messages_lost"), 0.5, True,
             "messages"),
    )


GOALS: tuple[Goal, ...] = (
    *_session_goals("dds 500 Hz", _K5, 0.001),
    *_session_goals("dds 500 Hz 60 s", _K60, 0.001),
    *_session_goals("dds 1 kHz", _K1, 0.005),
    *_session_goals("dds 500 Hz + foxglove client", _KF, 0.001),
    Goal("foxglove client: tip laser samples it did not get", (*_KF, "foxglove_missing"), 0.5, True,
         "messages"),
    Goal("dds 1 kHz period jitter p99", (*_K1, "jitter_p99_us"), 200.0, True, "us"),
    Goal("lockstep without recording / numpy floor at session rates",
         ("lockstep_ratio_to_floor", "no_recording"), 0.5, False, "ratio"),
    Goal("lockstep with recording / numpy floor at session rates",
         ("lockstep_ratio_to_floor", "recording"), 0.3, False, "ratio"),
    Goal("controller step p99", ("controller_step_us", "p99"), 50.0, True, "us"),
    Goal("controller step / numpy floor (p50)", ("controller_step_ratio_p50",), 3.0, True, "ratio"),
)


def _get(d: dict[str, Any], path: tuple[str, ...]) -> float | None:
    cur: Any = d
    for k in path:
        if not isinstance(cur, dict) or k not in cur:
            return None
        cur = cur[k]
    return float(cur) if isinstance(cur, int | float) else None


def evaluate(result: dict[str, Any]) -> list[dict[str, Any]]:
    """One verdict per goal: value, bound, PASS/MISS and the factor by which it is off (1 = on the bound)."""
    out = []
    for g in GOALS:
        v = _get(result, g.path)
        if v is None:
            out.append({"goal": g.name, "value": None, "bound": g.bound, "unit": g.unit, "verdict": "n/a",
                        "factor": None})
            continue
        ok = v < g.bound if g.upper else v >= g.bound
        if g.upper:
            factor = v / g.bound if g.bound else float("inf")
        else:
            factor = g.bound / v if v > 0 else float("inf")
        out.append({"goal": g.name, "value": v, "bound": g.bound, "unit": g.unit,
                    "verdict": "PASS" if ok else "MISS", "factor": factor})
    return out


def _f(v: float | None, unit: str = "") -> str:
    if v is None:
        return "n/a"
    if unit == "fraction":
        return f"{v * 100:.3f} %"
    if abs(v) >= 100:
        return f"{v:.0f}"
    if abs(v) >= 1:
        return f"{v:.2f}"
    return f"{v:.3g}"


def format_report(r: dict[str, Any]) -> str:
    """The human-readable bench report (each figure beside its comparison, then the goals)."""
    m = r["machine"]
    lines = [
        f"wingtunnel bench ({'quick' if r['quick'] else 'full'}) on {m['cpu_model']}, {m['cpus']} CPUs, "
        f"{m['memory_gb']} GB, Linux {m['kernel']}, Python {m['python']}, numpy {m['numpy']}",
        f"load average before {r['load_avg_before']}, after {r['load_avg_after']}; machine CPU over the run: "
        f"{r.get('machine_busy_cores', float('nan')):.2f} cores busy (the tasks' own times); /proc/stat's "
        "tick samples (aliased with the loops, steal excepted): "
        + ", ".join(f"{k} {v * 100:.0f} %" for k, v in r.get("machine_cpu_share", {}).items()),
        "",
    ]
    s, fl, tk = r["controller_step_us"], r["controller_step_floor_us"], r["controller_tick_us"]
    lines += [
        "controller step [us]          p50      p99      max",
        f"  ours (LQGCompensator.step) {s['p50']:7.1f}  {s['p99']:7.1f}  {s['max']:7.0f}",
        f"  bare numpy floor           {fl['p50']:7.1f}  {fl['p99']:7.1f}  {fl['max']:7.0f}",
        f"  whole node tick (inproc)   {tk['p50']:7.1f}  {tk['p99']:7.1f}  {tk['max']:7.0f}",
        f"  ratio ours/floor           {r['controller_step_ratio_p50']:7.2f}  "
        f"{r['controller_step_ratio_p99']:7.2f}",
        "",
        "dds loop (3 processes)   jitter p50/p99/max [us]   misses        latency p50/p99/max [us]   "
        "CPU ctl/plant/stop/rec (DDS floor)",
    ]
    loops = [(f"{k:>4} Hz", d) for k, d in r["dds_loop"].items()]
    loops += [(f"{k:>4}/OTHER", d) for k, d in r.get("dds_loop_sched_other", {}).items()]
    for label, d in loops:
        cpu = d["cpu_fraction"]
        lines.append(
            f"  {label} {d['duration_s']:4.0f} s   {d['jitter_p50_us']:6.0f} {d['jitter_p99_us']:7.0f} "
            f"{d['jitter_max_us']:7.0f}   {d['deadline_miss_fraction'] * 100:6.2f} %   "
            f"{d['latency_p50_us']:6.0f} {d['latency_p99_us']:7.0f} {d['latency_max_us']:7.0f}   "
            f"{cpu.get('controller', 0) * 100:3.0f}/{cpu.get('plant_sim', 0) * 100:3.0f}/"
            f"{cpu.get('stopper', 0) * 100:3.0f}/{cpu.get('recorder', 0) * 100:3.0f} % ("
            + "/".join(f"{d.get('cpu_floor_fraction', {}).get(k, 0) * 100:.0f}"
                       for k in ("controller", "plant_sim", "stopper", "recorder")) + " %)"
        )
        if "messages_lost" in d:
            lines.append(f"           recorded {d['messages_recorded']} of {d['messages_published']} "
                         f"messages published ({d['messages_lost']} lost), all processes "
                         f"{d.get('cpu_total_fraction', 0):.2f} cores")
        if "foxglove_missing" in d:
            lines.append(f"           foxglove client: {d['foxglove_received']} tip laser samples received, "
                         f"{d['foxglove_missing']} missing; bridge "
                         f"{d['cpu_fraction'].get('foxglove_bridge', 0) * 100:.0f} % of a core")
        if d.get("stopper_deployed"):
            at = d.get("stopper_deployed_at_s")
            lines.append(f"           the stopper DEPLOYED ({d.get('stopper_cause') or 'cause not reported'}"
                         + (f", at {at:.2f} s" if isinstance(at, (int, float)) else "")
                         + "): the figures after it are not the nominal session's")
        lines.append(
            f"           transport p50/p99 {d.get('transport_p50_us', 0):.0f}/"
            f"{d.get('transport_p99_us', 0):.0f} us, "
            f"controller tick exec p50/p99 {d.get('controller_exec_p50_us', 0):.0f}/"
            f"{d['controller_exec_p99_us']:.0f} us, "
            f"machine {d.get('machine_busy_cores', float('nan')):.2f} cores busy, "
            f"steal {d['machine_cpu_share'].get('steal', 0) * 100:.0f} %, load {d['load_avg_after'][0]}, "
            f"other real-time processes up to {d.get('foreign_realtime_processes', {}).get('max', 0):.0f}"
        )
    ls = r["lockstep_speed_x"]
    bound = r.get("lockstep_ratio_to_floor", {}).get("floor_with_messages", 0.0)
    lines += [
        "",
        "lockstep speed [simulated s / wall s]",
        f"  inproc session, no recording {ls['no_recording']:9.1f}   "
        f"(per CPU second {r['lockstep_info']['no_recording_cpu_speed_x']:.1f})",
        f"  inproc session, recording    {ls['recording']:9.1f}   "
        f"(per CPU second {r['lockstep_info']['recording_cpu_speed_x']:.1f})",
        f"  closed loop, numpy floor     {ls['numpy_floor']:9.1f}   "
        f"(at session rates {ls['numpy_floor_session_rates']:.1f})",
        f"  + the messages, no logic     {ls.get('numpy_floor_with_messages', 0.0):9.1f}   "
        f"({bound:.2f} of the floor at session rates: no inproc session can be faster)",
        f"  scipy.signal.dlsim           {ls['dlsim']:9.1f}",
        f"  control.forced_response      {ls['forced_response']:9.1f}",
        "",
    ]
    ds = r["design_s"]
    lines += [
        "design [ms]: ours design_lqg {:.0f} (core dlqr+dlqe {:.1f}); python-control dlqr+dlqe {:.1f}, "
        "lqr+lqe {:.1f}".format(ds["ours"] * 1e3, ds["ours_core"] * 1e3, ds["python_control"] * 1e3,
                                ds["python_control_lqr_lqe"] * 1e3),
        f"flutter search, 400 speeds: {r['sweep_400_s']:.2f} s",
        "peak RSS [MB]: " + ", ".join(f"{k} {v:.0f}" for k, v in r["peak_rss_mb"].items()),
        "",
        "goals:",
    ]
    for g in r["goals"]:
        extra = ""
        if g["verdict"] == "MISS" and g["factor"] is not None:
            extra = f"  ({g['factor']:.1f}x off)"
        lines.append(f"  {g['verdict']:4}  {g['goal']}: {_f(g['value'], g['unit'])} "
                     f"(goal {'<' if _is_upper(g['goal']) else '>='} {_f(g['bound'], g['unit'])} "
                     f"{'' if g['unit'] == 'fraction' else g['unit']}){extra}")
    return "\n".join(lines)


def _is_upper(name: str) -> bool:
    return next(g.upper for g in GOALS if g.name == name)
