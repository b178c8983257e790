"""``wingtunnel design``: an LQG design (or a gain schedule) for a model and actuator set, and its figures."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from wingtunnel.cli._control_args import (
    add_model_arguments,
    check_stopper,
    model_overrides,
    named_options,
    parse_airspeeds,
    parse_list,
)
from wingtunnel.cli._options import number, output_file

HELP = "design an LQG compensator (or a gain schedule with --out) and report flutter/gust figures"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_model_arguments(p)
    p.add_argument("--airspeed-m-s", required=True, metavar="U",
                   help="design airspeed, or U0:U1:N for a gain schedule (with --out); "
                        "non-dimensional for the typical section")
    p.add_argument("--actuators", required=True, metavar="A[,A...]",
                   help="actuator subset, e.g. piezo_inboard,piezo_outboard,flap")
    p.add_argument("--sensors", metavar="S[,S...]", help="sensor subset (default: every laser)")
    p.add_argument("--rate-hz", type=float, default=500.0, help="controller rate, 100..2000 (default 500)")
    p.add_argument("--rho", default="auto",
                   help="control weight rho, or 'auto' (default): the most authority whose predicted "
                        "commands "
                        "stay within the limits at 3 sigma (docs/control.md)")
    p.add_argument("--stopper", choices=["stowed", "deployed"], default="stowed",
                   help="stopper configuration of the single design (a schedule has both; deployed: wing "
                   "models with a flutter stopper)")
    p.add_argument("--gust-airspeed-m-s", type=float, metavar="U",
                   help="where to evaluate the gust reduction (default: the design airspeed if "
                   "subcritical, else 90 %% of the open-loop flutter speed)")
    p.add_argument("--max-airspeed-m-s", type=float, metavar="U",
                   help="flutter search limit, above the design airspeed (default 3x design airspeed)")
    p.add_argument("--gust-rms-deg", type=float, metavar="DEG",
                   help="RMS gust angle of attack, white to 50 Hz (default: wing 0.1, typical section 1)")
    p.add_argument("--sensor-noise", type=float, metavar="RMS",
                   help="laser noise RMS per sample in the sensor unit (default 5e-5 m)")
    p.add_argument("--model-error", type=float, default=0.05, metavar="FRACTION",
                   help="model-error process noise, fraction of each actuator maximum (default 0.05)")
    p.add_argument("--out", metavar="FILE", help="write a gain schedule (stowed and deployed) to FILE.npz")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args: argparse.Namespace) -> int:
    import math

    from wingtunnel.errors import ConfigError
    from wingtunnel.model.registry import load_model

    speeds = parse_airspeeds(args.airspeed_m_s)
    number("--rate-hz", args.rate_hz, ge=100, le=2000)
    number("--gust-airspeed-m-s", args.gust_airspeed_m_s, gt=0)
    number("--max-airspeed-m-s", args.max_airspeed_m_s, gt=0)
    try:  # a session's rms_rad <= 0.5; > 0: the figures' gust RMS reduction is a ratio to the open-loop RMS
        number("--gust-rms-deg", args.gust_rms_deg, gt=0, le=round(math.degrees(0.5), 1))
    except ConfigError as exc:
        if args.gust_rms_deg is not None and args.gust_rms_deg == 0:
            raise ConfigError(f"{exc} (the gust response, its RMS reduction, needs a gust)") from None
        raise
    number("--sensor-noise", args.sensor_noise, gt=0)
    number("--model-error", args.model_error, ge=0)
    u_fig = speeds[len(speeds) // 2]  # the figures' design point (a schedule's middle airspeed)
    if args.max_airspeed_m_s is not None and not args.max_airspeed_m_s > u_fig:  # the search runs upwards
        raise ConfigError(f"--max-airspeed-m-s {args.max_airspeed_m_s:g}: expected a limit above the design "
                          f"airspeed {u_fig:g} (the closed-loop flutter search runs up from it)")
    if args.out:  # save_schedule appends .npz
        output_file(args.out if args.out.endswith(".npz") else args.out + ".npz", "--out")
    rho_auto = str(args.rho).strip().lower() == "auto"
    try:
        rho = 1e-4 if rho_auto else float(args.rho)
    except ValueError:
        raise ConfigError(f"--rho: expected a number > 0 or 'auto', got {args.rho!r}") from None
    if not (rho_auto or (math.isfinite(rho) and rho > 0)):
        raise ConfigError(f"--rho: expected a number > 0 or 'auto', got {args.rho!r}")
    model = load_model(args.config, model_overrides(args))
    check_stopper(model, args.stopper, u_fig)
    rho_note = None
    if rho_auto and model.speed_unit == "nondim":  # the auto criterion is the simulated wing's
        rho_auto, rho_note = False, "rho auto applies to the wing models; the typical section uses 1e-4"
    if len(speeds) > 1 and not args.out:
        raise ConfigError("--airspeed-m-s: a range U0:U1:N needs --out FILE (a gain schedule)")
    with named_options("actuators", "sensors"):
        result = _design(args, model, speeds, u_fig, rho, rho_auto, rho_note)
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k}: {v}")
    return 0


def _design(args: argparse.Namespace, model: Any, speeds: list[float], u_fig: float, rho: float,
            rho_auto: bool, rho_note: str | None) -> dict[str, Any]:
    """The design (or schedule) and its figures as the JSON result."""
    import math

    from wingtunnel.control.autorho import choose_rho
    from wingtunnel.control.design import DesignParameters, design_lqg
    from wingtunnel.control.performance import design_figures
    from wingtunnel.control.schedule import build_schedule, save_schedule
    from wingtunnel.control.suppression import Sampling, predicted_pair
    from wingtunnel.control.weights import gust_rms_rad

    acts = parse_list(args.actuators, "actuators") or []
    sensors = parse_list(args.sensors, "sensors")
    params = DesignParameters(
        actuators=tuple(acts), sensors=None if sensors is None else tuple(sensors), rate_hz=args.rate_hz,
        rho=rho, gust_rms_rad=None if args.gust_rms_deg is None else math.radians(args.gust_rms_deg),
        sensor_noise_rms=args.sensor_noise, model_error_fraction=args.model_error)
    progress = (lambda msg: print(msg, file=sys.stderr)) if sys.stderr.isatty() else None
    stopper_pos = 1.0 if args.stopper == "deployed" else 0.0
    result: dict[str, Any] = {"model": model.name, "config_hash": model.config_hash,
                                 "speed_unit": model.speed_unit}
    if args.out:
        sched = build_schedule(model, speeds, params, progress=progress, rho_auto=rho_auto)
        path = save_schedule(sched, args.out)
        result["schedule"] = {"file": str(path), "airspeeds_m_s": sched.airspeeds_m_s.tolist(),
                              "configurations": sched.configurations, "rate_hz": sched.rate_hz,
                              "interpolation": sched.header["interpolation"]}
        if rho_auto:
            result["schedule"]["rho_auto"] = sched.header["rho_auto"]
    if rho_auto:
        design, choice = choose_rho(model, u_fig, params, stopper_position=stopper_pos)
        result["rho_auto"] = choice.as_dict()
    else:
        design = design_lqg(model, u_fig, params, stopper_position=stopper_pos)
    figs = design_figures(model, design, gust_airspeed_m_s=args.gust_airspeed_m_s,
                          max_airspeed_m_s=args.max_airspeed_m_s)
    ss = model.state_space(u_fig, stopper_position=stopper_pos)
    ug = float(figs["gust_airspeed_m_s"])  # type: ignore[arg-type]
    result.update({"airspeed_m_s": u_fig, "stopper": args.stopper, "actuators": list(design.actuators),
                   "sensors": list(design.sensors), "rate_hz": design.rate_hz, "rho": design.params.rho,
                   **figs})
    if rho_note:
        result["rho_note"] = rho_note
    if model.speed_unit == "nondim":
        result["prediction"] = None
        result["prediction_error"] = ("sessions simulate the wing models; this model is on "
                                      "non-dimensional time")
    else:  # what a session at the gust airspeed measures (plant, gust and lasers at the simulator's defaults)
        sampling = Sampling(gust_rms_rad=gust_rms_rad(ss, params.gust_rms_rad))
        result["prediction"] = predicted_pair(model, ug, sampling, design, stopper_position=stopper_pos)
    return result
