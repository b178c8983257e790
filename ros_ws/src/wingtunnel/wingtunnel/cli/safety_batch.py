"""``wingtunnel safety-batch``: false alarms over many gust seeds and detection latency of ramps (inproc).

Each gust run holds the tunnel at ``--fraction`` (default 0.8) of the stowed open-loop flutter speed (from
the model's flutter analysis) for ``--duration-s`` with white-noise gusts of a new seed, the supervisor in
the loop and the controller off (and, with ``--controller both|lqg``, on); any deploy is a false alarm.
Each ramp run sweeps the airspeed through the stowed flutter speed with the controller off; the detection
latency is the time from the onset of growth (the airspeed crossing the stowed flutter speed) to the deploy
command, and the run also reports whether the true tip displacement reached the displacement limit before
the deploy. Runs are lockstep in-process loops of the plant block (:mod:`wingtunnel.safety.harness`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

HELP = "safety batch on inproc: false alarms over gust seeds, detection latency of flutter ramps"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, default=50, metavar="N", help="gust seeds (default 50)")
    p.add_argument("--duration-s", type=float, default=60.0, metavar="S", help="length of a gust run (60)")
    p.add_argument(
        "--seed-base",
        type=int,
        default=1000,
        metavar="K",
        help="gust seeds are K..K+N-1, ramp seeds K+1000.. (default 1000)",
    )
    p.add_argument("--ramp-seeds", type=int, default=10, metavar="M", help="ramp runs (default 10; 0 = none)")
    p.add_argument("--model", default="wing-baseline", help="model config (default wing-baseline)")
    p.add_argument("--fraction", type=float, default=0.8, help="gust airspeed / stowed flutter speed (0.8)")
    p.add_argument(
        "--gust-deg",
        type=float,
        default=0.1,
        metavar="DEG",
        help="RMS of the white-noise gust angle of attack in deg (white to 50 Hz, sim.gust; default 0.1, "
        "the session default)",
    )
    p.add_argument("--ramp-rate-m-s2", type=float, default=0.5, help="ramp rate through flutter (0.5)")
    p.add_argument(
        "--controller",
        choices=["off", "lqg", "both"],
        default="off",
        help="controller in the gust runs (default off; lqg designs a schedule first)",
    )
    p.add_argument("--jobs", type=int, default=0, metavar="J", help="worker processes (0 = CPU count)")
    p.add_argument(
        "--log",
        default=None,
        metavar="FILE",
        help="append each finished run as one JSON line to FILE (partial results survive)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


class _Bar:
    """Progress bar on stderr, only when stderr is a terminal."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.tty = sys.stderr.isatty()
        self.t0 = time.monotonic()

    def step(self, label: str) -> None:
        self.done += 1
        if not self.tty:
            return
        w = 30
        f = self.done / max(1, self.total)
        el = time.monotonic() - self.t0
        eta = el / f - el if f > 0 else 0.0
        sys.stderr.write(
            f"\r[{'#' * round(w * f):<{w}}] {self.done}/{self.total} {label:<14} eta {eta:5.0f} s"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


_CACHE: dict[Any, Any] = {}  # per worker process: the model and the LQG schedule, built once


def _model(name: str) -> Any:
    from wingtunnel.model.registry import load_model

    if ("model", name) not in _CACHE:
        _CACHE[("model", name)] = load_model(name)
    return _CACHE[("model", name)]


def _gust_job(a: dict[str, Any]) -> dict[str, Any]:
    from wingtunnel.safety.harness import run_case
    from wingtunnel.sim.tunnel import AirspeedProfile

    model = _model(a["model"])
    ctl, upd = (None, None)
    if a["controller"] == "lqg":
        from wingtunnel.safety.harness import lqg_controller

        key = ("lqg", a["model"], a["airspeed_m_s"])
        if key not in _CACHE:
            _CACHE[key] = lqg_controller(model, a["model"], a["airspeed_m_s"])
        ctl, upd = _CACHE[key]
        ctl.reset()
    r = run_case(
        model,
        duration_s=a["duration_s"],
        profile=AirspeedProfile(kind="constant", airspeed_m_s=a["airspeed_m_s"]),
        gust_rms_rad=math.radians(a["gust_deg"]),
        seed=a["seed"],
        safety=a["safety"],
        controller=ctl,
        controller_update=upd,
    )
    return {
        "kind": "gust",
        "seed": a["seed"],
        "controller": a["controller"],
        "deployed": r.deploy_s is not None,
        "deploy_s": r.deploy_s,
        "cause": r.cause,
        "max_tip_m": r.max_tip_m,
        "rms_tip_m": r.rms_tip_m,
    }


def _ramp_job(a: dict[str, Any]) -> dict[str, Any]:
    from wingtunnel.safety.harness import run_case
    from wingtunnel.sim.tunnel import AirspeedProfile

    model = _model(a["model"])
    u_f = a["flutter_speed_m_s"]
    u0, u1 = 0.94 * u_f, 1.08 * u_f
    ramp_s = (u1 - u0) / a["rate"]
    onset_s = (u_f - u0) / a["rate"]
    prof = AirspeedProfile(kind="ramp", start_m_s=u0, end_m_s=u1, ramp_start_s=0.0, ramp_end_s=ramp_s)
    r = run_case(
        model,
        duration_s=ramp_s + 3.0,
        profile=prof,
        gust_rms_rad=math.radians(a["gust_deg"]),
        seed=a["seed"],
        safety=a["safety"],
        limit_m=a["limit_m"],
    )
    out: dict[str, Any] = {
        "kind": "ramp",
        "seed": a["seed"],
        "onset_s": onset_s,
        "deploy_s": r.deploy_s,
        "cause": r.cause,
        "limit_crossed_s": r.limit_crossed_s,
        "max_tip_m": r.max_tip_m,
        "latency_s": None if r.deploy_s is None else r.deploy_s - onset_s,
        "before_limit": r.deploy_s is not None
        and (r.limit_crossed_s is None or r.deploy_s < r.limit_crossed_s),
    }
    if r.deploy_s is not None:
        out["tip_max_2_3s_after_deploy_m"] = r.tip_max_between(r.deploy_s + 2.0, r.deploy_s + 3.0)
    return out


def _call(job: tuple[Any, dict[str, Any]]) -> dict[str, Any]:
    f, a = job
    return f(a)


def _stats(xs: list[float]) -> dict[str, float] | None:
    if not xs:
        return None
    s = sorted(xs)
    return {"min": s[0], "median": s[len(s) // 2], "max": s[-1], "mean": sum(s) / len(s)}


def run(args: argparse.Namespace) -> int:
    import multiprocessing as mp
    import os

    from wingtunnel.cli._options import number
    from wingtunnel.errors import ConfigError
    from wingtunnel.model.registry import load_model
    from wingtunnel.safety.harness import model_safety_config
    from wingtunnel.safety.schema import validate_safety_config

    number("--seeds", args.seeds, int, ge=0)
    number("--ramp-seeds", args.ramp_seeds, int, ge=0)
    number("--seed-base", args.seed_base, int, ge=0)  # seeds are >= 0
    number("--duration-s", args.duration_s, gt=0, le=86_400)
    number("--fraction", args.fraction, gt=0, lt=1.5)
    number("--gust-deg", args.gust_deg, ge=0, le=round(math.degrees(0.5), 1))  # a session's rms_rad <= 0.5
    number("--ramp-rate-m-s2", args.ramp_rate_m_s2, gt=0, le=100)
    number("--jobs", args.jobs, int, ge=0, le=1024)
    if args.log:
        from wingtunnel.cli._options import output_file

        output_file(args.log, "--log")
    model = load_model(args.model)
    safety, fl = model_safety_config(model)
    u_f = fl.flutter_speed_m_s
    if u_f is None or fl.first_instability != "flutter":
        raise ConfigError(f"--model: {args.model!r} has no flutter speed below the analysis limit")
    cfg = validate_safety_config(safety)
    limit_m = cfg["displacement"]["limit_m"]
    ctls = ["off", "lqg"] if args.controller == "both" else [args.controller]
    jobs: list[tuple[Any, dict[str, Any]]] = []
    for s in range(args.ramp_seeds):
        jobs.append(
            (
                _ramp_job,
                {
                    "model": args.model,
                    "seed": args.seed_base + 1000 + s,
                    "safety": safety,
                    "limit_m": limit_m,
                    "flutter_speed_m_s": float(u_f),
                    "rate": args.ramp_rate_m_s2,
                    "gust_deg": args.gust_deg,
                },
            )
        )
    for s in range(args.seeds):
        for c in ctls:
            jobs.append(
                (
                    _gust_job,
                    {
                        "model": args.model,
                        "seed": args.seed_base + s,
                        "controller": c,
                        "safety": safety,
                        "airspeed_m_s": args.fraction * u_f,
                        "duration_s": args.duration_s,
                        "gust_deg": args.gust_deg,
                    },
                )
            )
    n_jobs = args.jobs or os.cpu_count() or 1
    bar = _Bar(len(jobs))
    results: list[dict[str, Any]] = []
    t0 = time.monotonic()
    log = open(args.log, "a", encoding="utf-8") if args.log else None

    def done(r: dict[str, Any]) -> None:
        results.append(r)
        if log is not None:
            log.write(json.dumps(r) + "\n")
            log.flush()
        bar.step(f"{r['kind']} {r.get('controller', '')} {r['seed']}")

    try:
        if n_jobs == 1:
            for f, a in jobs:
                done(f(a))
        else:
            with mp.get_context("spawn").Pool(n_jobs) as pool:
                for r in pool.imap_unordered(_call, jobs):
                    done(r)
    finally:
        if log is not None:
            log.close()
    results.sort(key=lambda r: (r["kind"], r.get("controller", ""), r["seed"]))
    bar.close()
    gust = [r for r in results if r["kind"] == "gust"]
    ramps = [r for r in results if r["kind"] == "ramp"]
    summary: dict[str, Any] = {
        "model": args.model,
        "stowed_flutter_speed_m_s": u_f,
        "gust_deg": args.gust_deg,
        "gust_airspeed_m_s": args.fraction * u_f,
        "gust_duration_s": args.duration_s,
        "gust_runs": {
            c: {
                "runs": sum(r["controller"] == c for r in gust),
                "false_alarms": sum(r["deployed"] for r in gust if r["controller"] == c),
                "causes": sorted({r["cause"] for r in gust if r["controller"] == c and r["cause"]}),
                "max_tip_m": max((r["max_tip_m"] for r in gust if r["controller"] == c), default=None),
            }
            for c in ctls
        }
        if args.seeds
        else {},
        "ramp_runs": {
            "runs": len(ramps),
            "ramp_rate_m_s2": args.ramp_rate_m_s2,
            "deployed": sum(r["deploy_s"] is not None for r in ramps),
            "by_growth": sum(r["cause"] == "growth" for r in ramps),
            "before_limit": sum(r["before_limit"] for r in ramps),
            "causes": sorted({r["cause"] for r in ramps if r["cause"]}),
            "latency_s": _stats([r["latency_s"] for r in ramps if r["latency_s"] is not None]),
        },
        "wall_s": time.monotonic() - t0,
        "runs": results,
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"model {args.model}: stowed flutter speed {u_f:.2f} m/s; gust {args.gust_deg:g} deg")
    for c, g in summary["gust_runs"].items():
        print(
            f"gusts at {args.fraction:g} U_f, controller {c}: {g['false_alarms']} false alarms in "
            f"{g['runs']} x {args.duration_s:g} s (causes: {', '.join(g['causes']) or '-'}); "
            f"max tip {1e3 * (g['max_tip_m'] or 0):.1f} mm"
        )
    rr = summary["ramp_runs"]
    if rr["runs"]:
        lat = rr["latency_s"]
        lat_text = (
            f"latency min/median/max {lat['min']:.2f}/{lat['median']:.2f}/{lat['max']:.2f} s"
            if lat
            else "no deploy"
        )
        print(
            f"ramps at {args.ramp_rate_m_s2:g} m/s^2: {rr['deployed']}/{rr['runs']} deployed, "
            f"{rr['by_growth']} by growth, {rr['before_limit']} before the limit; {lat_text}"
        )
    return 0
