"""``wingtunnel cost-curves``: thesis-style cost curves (sec. 2.3, 5.5) for every actuator combination."""

from __future__ import annotations

import argparse
import json
import sys

from wingtunnel.cli._control_args import (
    add_model_arguments,
    check_stopper,
    in_tunnel_range,
    model_overrides,
    named_options,
    parse_list,
    tunnel_top_m_s,
)
from wingtunnel.cli._options import number, output_file

_RHO_DECADES = (-30, 30)  # log10 rho: beyond, the Riccati equations lose every digit

HELP = "state cost vs control cost over a rho sweep for all actuator combinations (LQR or LQG), log-log plot"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_model_arguments(p)
    p.add_argument("--airspeed-m-s", type=float, metavar="U",
                   help="airspeed (default: 0.99 x the open-loop flutter speed; the typical section: 1.71, "
                   "non-dimensional, the thesis's first design point)")
    p.add_argument("--stopper", choices=["stowed", "deployed"], default="stowed",
                   help="stopper position (deployed: wing models with a flutter stopper; default stowed)")
    p.add_argument("--lqg-noise-percent", type=float, metavar="N",
                   help="LQG with measurement noise N %% of each sensor maximum (default: LQR)")
    p.add_argument("--sensors", metavar="S[,S...]",
                   help="LQG sensors, with --lqg-noise-percent (default: all)")
    p.add_argument("--actuators", metavar="A[,A...]", help="actuators to combine (default: all)")
    p.add_argument("--rho-decades", metavar="HI:LO", default=None,
                   help="log10 rho range (default 2:-8 as the thesis; 2:-16 when perf outputs are in metres)")
    p.add_argument("--points-per-decade", type=int, default=4, metavar="N",
                   help="rho values per decade, 1..100 (default 4)")
    p.add_argument("--plot", metavar="FILE.png", required=True, help="write the figure here")
    p.add_argument("--json", action="store_true", help="print the curves as one JSON object")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from wingtunnel.control.cost import cost_curves
    from wingtunnel.control.design import check_airspeed
    from wingtunnel.control.performance import open_loop_flutter_speed
    from wingtunnel.control.plots import plot_cost_curves
    from wingtunnel.errors import ConfigError, DesignError
    from wingtunnel.model.registry import load_model

    output_file(args.plot, "--plot")
    number("--points-per-decade", args.points_per_decade, int, ge=1, le=100)
    number("--airspeed-m-s", args.airspeed_m_s)  # finite
    if args.airspeed_m_s is not None:
        try:
            check_airspeed(args.airspeed_m_s, "--airspeed-m-s")  # the design's rule: U > 0
        except DesignError as exc:
            raise ConfigError(str(exc)) from None
        if not in_tunnel_range(args.airspeed_m_s):
            raise ConfigError(f"--airspeed-m-s: expected a number <= {tunnel_top_m_s():g} (the tunnel's "
                              f"range, plant_sim's airspeed_m_s), got {args.airspeed_m_s:g}")
    number("--lqg-noise-percent", args.lqg_noise_percent, gt=0)
    if args.sensors is not None and args.lqg_noise_percent is None:
        raise ConfigError(f"--sensors {args.sensors}: applies with --lqg-noise-percent only (the LQR curves "
                          "use the full state)")
    model = load_model(args.config, model_overrides(args))
    sp = 1.0 if args.stopper == "deployed" else 0.0
    if args.airspeed_m_s is not None:
        u = float(args.airspeed_m_s)
    elif model.speed_unit == "nondim":
        u = 1.71
    else:
        uf = open_loop_flutter_speed(model, stopper_position=sp, max_airspeed=200.0)
        if uf is None:
            raise ConfigError("--airspeed-m-s: no flutter below 200 m/s to default to; give one")
        u = 0.99 * uf
    check_stopper(model, args.stopper, u)
    ss = model.state_space(u, stopper_position=sp)
    metres = all(s.unit == "m" for s in ss.outputs if s.name.startswith("perf_"))
    text = args.rho_decades or ("2:-16" if metres else "2:-8")
    try:
        hi, lo = (float(x) for x in text.split(":"))
        if not (_RHO_DECADES[0] <= lo < hi <= _RHO_DECADES[1]):  # also refuses NaN and infinity
            raise ValueError
    except ValueError:
        raise ConfigError(f"--rho-decades: expected HI:LO with HI > LO, both within {_RHO_DECADES[0]}.."
                          f"{_RHO_DECADES[1]}, got {text!r}") from None
    rhos = np.logspace(hi, lo, round((hi - lo) * args.points_per_decade) + 1)
    kw: dict[str, object] = {}
    if args.lqg_noise_percent is not None:
        kw = {"noise_percent": args.lqg_noise_percent, "sensors": parse_list(args.sensors, "sensors")}
    with named_options("actuators", "sensors"):
        curves = cost_curves(ss, parse_list(args.actuators, "actuators"), rhos, **kw)
        ref = cost_curves(ss, parse_list(args.actuators, "actuators"), rhos) if kw else []
    for c, what in [*((c, "") for c in curves), *((c, " (LQR reference)") for c in ref)]:
        if c.error is not None:  # a curve without a point: say why instead of nulls and an empty plot
            print(f"wingtunnel cost-curves: warning: curve {c.label}{what} has no point: {c.error}",
                  file=sys.stderr)
    method = (f"LQG, {args.lqg_noise_percent:g} % measurement noise" if kw else "LQR (full state)")
    unit = "" if model.speed_unit == "nondim" else " m/s"
    title = (f"{model.name}: cost curves at U = {u:.4g}{unit}, {args.stopper} stopper, {method}; "
             f"rho = 1e{hi:g} ... 1e{lo:g}")
    path = plot_cost_curves([c for c in curves if len(c.actuators) >= 1], args.plot, title=title,
                            reference=[c for c in ref if len(c.actuators) == 1])
    if args.json:
        print(json.dumps({"model": model.name, "config_hash": model.config_hash, "airspeed_m_s": u,
                          "stopper": args.stopper, "method": "lqg" if kw else "lqr",
                          "noise_percent": args.lqg_noise_percent, "plot": str(path),
                          "curves": [c.to_json() for c in curves]}))
    else:
        n = len(curves)
        print(f"{model.name}: {n} cost curve{'s' if n != 1 else ''} (one per actuator combination), "
              f"{method}, U = {u:.4g}{unit}, {args.stopper} stopper, {len(rhos)} rho values "
              f"1e{hi:g} ... 1e{lo:g}; plot: {path}")
    return 0
