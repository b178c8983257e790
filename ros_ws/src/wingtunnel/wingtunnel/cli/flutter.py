"""``wingtunnel flutter CONFIG``: first instability (flutter or divergence) of a model, V-g/V-f plots.

The eigenvalue sweep of the model's own state space (one-pole Theodorsen approximation) decides
``first_instability`` and the speeds (refined by bisection,
:func:`wingtunnel.model.analysis.find_instabilities`).
Where the model offers the frequency-domain data (typical section, beam; wing if it exposes its strips), the
JSON also carries ``exact_theodorsen``: the p-k result with the exact Theodorsen function, so the
approximation's error is visible. For the typical section the speeds are non-dimensional ``U/(b omega_alpha)``
(``*_nondim`` keys; the ``*_m_s`` keys are null) and the reversal speed of section 2.3 is added.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from wingtunnel.cli.modes import add_model_arguments, model_from_args, progress

HELP = "flutter and divergence speeds of a model, V-g / V-f / root-locus plot"

__all__ = ["HELP", "add_arguments", "analyse", "run"]

_DEFAULT_MAX = {"nondim": 3.5}
_DEFAULT_MAX_BEAM_M_S = 300.0
_DEFAULT_MAX_M_S = 150.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_model_arguments(p)
    p.add_argument("--max-speed-m-s", dest="max_speed", type=float, default=None, metavar="U",
                   help="upper end of the airspeed sweep (non-dimensional U/(b omega_alpha) for the typical "
                        "section)")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="write V-g and V-f diagrams and the root locus to this PNG")
    p.add_argument("--speeds", type=int, default=400, metavar="N",
                   help="number of sweep speeds (default 400)")


def _max_speed(model: Any, requested: float | None) -> float:
    from wingtunnel.errors import ConfigError

    if requested is not None:
        if not (requested > 0 and math.isfinite(requested)):
            raise ConfigError(f"--max-speed-m-s: expected a number > 0, got {requested!r}")
        return float(requested)
    if model.speed_unit in _DEFAULT_MAX:
        return _DEFAULT_MAX[model.speed_unit]
    if type(model).__name__ == "BeamModel":
        return _DEFAULT_MAX_BEAM_M_S
    return _DEFAULT_MAX_M_S


def _round(x: float | None, digits: int = 6) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), digits)


def analyse(model: Any, *, max_speed: float, n_speeds: int = 400) -> tuple[dict[str, Any], Any, Any]:
    """Flutter analysis of ``model``: (JSON dict, FlutterResult with sweep, exact p-k result or None)."""
    from wingtunnel.model.analysis import find_instabilities
    from wingtunnel.model.theodorsen import exact_pk

    nondim = model.speed_unit == "nondim"
    progress(f"wingtunnel flutter: sweeping {n_speeds} speeds up to {max_speed:g} {model.speed_unit} ...")
    res = find_instabilities(model, max_speed_m_s=max_speed, n_speeds=n_speeds,
                             tol_m_s=1e-4 if nondim else 0.01, keep_sweep=True)
    if nondim and callable(getattr(model, "divergence_speed", None)):
        # section 2.3: divergence is static (1 - qbar C_M_alpha = 0). Past steady-aerodynamics flutter the
        # coalesced poles reach the real axis (thesis: "drives the poles down to the real axis") before
        # that, which an eigenvalue-sign test would report as divergence.
        vd = float(model.divergence_speed())
        vd_opt = vd if vd <= max_speed else None
        vf = res.flutter_speed_m_s
        first = ("none" if vf is None and vd_opt is None else
                 "flutter" if vd_opt is None or (vf is not None and vf <= vd_opt) else "divergence")
        res = dataclasses.replace(res, divergence_speed_m_s=vd_opt, first_instability=first)
    progress("wingtunnel flutter: exact-Theodorsen p-k check ...")
    pk = exact_pk(model, max_speed=max_speed)
    out: dict[str, Any] = {"first_instability": res.first_instability}
    if nondim:
        out.update({
            "flutter_speed_m_s": None, "flutter_frequency_hz": None, "divergence_speed_m_s": None,
            "flutter_speed_nondim": _round(res.flutter_speed_m_s),
            "flutter_frequency_nondim": (None if res.flutter_frequency_hz is None
                                         else _round(2 * math.pi * res.flutter_frequency_hz)),
            "divergence_speed_nondim": _round(res.divergence_speed_m_s),
        })
        if hasattr(model, "reversal_speed"):
            out["reversal_speed_nondim"] = _round(model.reversal_speed())
            out["steady_flutter_speed_eq_2_8_nondim"] = _round(model.steady_flutter_speed())
            out["aero"] = model.params.aero
        out["speed_unit"] = "nondim U/(b omega_alpha)"
    else:
        out.update({
            "flutter_speed_m_s": _round(res.flutter_speed_m_s, 3),
            "flutter_frequency_hz": _round(res.flutter_frequency_hz, 4),
            "divergence_speed_m_s": _round(res.divergence_speed_m_s, 3),
            "speed_unit": "m/s",
        })
    coal = res.coalescing_modes or _coalescing_modes(model, res)
    out["coalescing_modes"] = list(coal) if coal else None
    out["max_speed"] = max_speed
    if pk is not None:
        w = pk.flutter_frequency
        vf_pk, vd_pk = pk.flutter_speed, pk.divergence_speed
        first_pk = ("none" if vf_pk is None and vd_pk is None else
                    "flutter" if vd_pk is None or (vf_pk is not None and vf_pk <= vd_pk) else "divergence")
        out["exact_theodorsen"] = {
            "method": "p-k, exact Theodorsen C(k)",
            "first_instability": first_pk,
            "flutter_speed": _round(pk.flutter_speed, 4),
            ("flutter_frequency_nondim" if nondim else "flutter_frequency_hz"):
                None if w is None else _round(w if nondim else w / (2 * math.pi), 5),
            "divergence_speed": _round(pk.divergence_speed, 4),
        }
    out["model"] = model.name
    out["config_hash"] = model.config_hash
    return out, res, pk


def run(args: argparse.Namespace) -> int:
    from wingtunnel.errors import ConfigError

    if args.speeds < 10:
        raise ConfigError(f"--speeds: expected an integer >= 10, got {args.speeds}")
    plot_path = None
    if args.plot is not None:
        from wingtunnel.cli._options import output_file

        if Path(args.plot).suffix.lower() != ".png":
            raise ConfigError(f"--plot: expected a .png file name, got {args.plot!r}")
        plot_path = output_file(args.plot, "--plot")
    model = model_from_args(args)
    max_speed = _max_speed(model, args.max_speed)
    out, res, pk = analyse(model, max_speed=max_speed, n_speeds=args.speeds)
    if plot_path is not None:
        progress(f"wingtunnel flutter: writing {plot_path} ...")
        plot_flutter(model, res, pk, plot_path)
        out["plot"] = str(plot_path)
    if args.json:
        print(json.dumps(out))
        return 0
    _print_human(out)
    return 0


def _print_human(out: dict[str, Any]) -> None:
    nondim = out["speed_unit"].startswith("nondim")
    unit = "(U/(b omega_alpha))" if nondim else "m/s"
    print(f"{out['model']}: first instability: {out['first_instability']}")
    if nondim:
        print(f"  flutter speed      {out['flutter_speed_nondim']} {unit}, omega/omega_alpha "
              f"{out['flutter_frequency_nondim']}")
        print(f"  divergence speed   {out['divergence_speed_nondim']}")
        if "reversal_speed_nondim" in out:
            print(f"  flap reversal      {out['reversal_speed_nondim']}")
            print(f"  eq. 2.8 (steady)   {out['steady_flutter_speed_eq_2_8_nondim']}")
    else:
        print(f"  flutter speed      {out['flutter_speed_m_s']} m/s at {out['flutter_frequency_hz']} Hz")
        print(f"  divergence speed   {out['divergence_speed_m_s']} m/s")
    if out.get("coalescing_modes"):
        print(f"  coalescing modes   {out['coalescing_modes']}")
    ex = out.get("exact_theodorsen")
    if ex:
        print(f"  exact Theodorsen (p-k): flutter {ex['flutter_speed']}, divergence {ex['divergence_speed']}")
    if "plot" in out:
        print(f"  plot: {out['plot']}")


_MAX_PLOTTED_MODES = 4


def _structural_branches(model: Any, sweep: Any, limit: int | None = _MAX_PLOTTED_MODES) -> list[int]:
    """Sweep branches that start near an in-vacuo natural frequency (the lowest structural modes)."""
    import numpy as np

    fn = np.asarray(model.natural_frequencies_hz(), dtype=float)
    lam0 = sweep.eigenvalues[0]
    out = []
    for j in sweep.oscillatory_branches(min_frequency_hz=1e-6):
        f0 = abs(lam0[j].imag) / (2 * math.pi)
        if np.min(np.abs(fn - f0) / np.maximum(fn, 1e-12)) < 0.2:
            out.append(j)
    return out[: len(fn) if limit is None else min(len(fn), limit)]


def _coalescing_modes(model: Any, res: Any) -> tuple[int, int] | None:
    """1-based structural modes of the branch that flutters and of its nearest neighbour in frequency."""
    import numpy as np

    sw = res.sweep
    if res.flutter_speed_m_s is None or sw is None:
        return None
    branches = _structural_branches(model, sw, limit=None)
    if len(branches) < 2:
        return None
    k = min(int(np.searchsorted(sw.speeds, res.flutter_speed_m_s)), len(sw.speeds) - 1)
    row = sw.eigenvalues[k]
    j = max(branches, key=lambda b: row[b].real)
    near = min((b for b in branches if b != j), key=lambda b: abs(abs(row[b].imag) - abs(row[j].imag)))
    return tuple(sorted((branches.index(j) + 1, branches.index(near) + 1)))  # type: ignore[return-value]


def plot_flutter(model: Any, res: Any, pk: Any, path: Path) -> None:
    """V-g (damping ratio), V-f (frequency) and root locus of the structural branches, with the instability
    speeds marked and, where available, the exact-Theodorsen p-k branches dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    sw = res.sweep
    nondim = model.speed_unit == "nondim"
    v_label = r"airspeed $U/(b\,\omega_\alpha)$ [-]" if nondim else "airspeed [m/s]"
    f_scale = 2 * math.pi if nondim else 1.0
    f_label = r"frequency $\omega/\omega_\alpha$ [-]" if nondim else "frequency [Hz]"
    branches = _structural_branches(model, sw)
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2), constrained_layout=True)
    ax_g, ax_f, ax_rl = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for n, j in enumerate(branches):
        c = colors[n % len(colors)]
        lam = sw.eigenvalues[:, j]
        f0 = sw.frequency_hz[0, j] * f_scale
        label = f"mode {n + 1} ({f0:.3g}{'' if nondim else ' Hz'} at low speed)"
        ax_g.plot(sw.speeds, -sw.damping_ratio[:, j], color=c, label=label)
        ax_f.plot(sw.speeds, sw.frequency_hz[:, j] * f_scale, color=c, label=label)
        sc = ax_rl.scatter(lam.real, np.abs(lam.imag), c=sw.speeds, s=6, cmap="viridis")
    if pk is not None:
        for n in range(min(pk.poles.shape[1], max(len(branches), 1))):
            lam = pk.poles[:, n]
            mag = np.maximum(np.abs(lam), 1e-12)
            ax_g.plot(pk.speeds, lam.real / mag, "k--", lw=0.8,
                      label="exact Theodorsen, p-k (unsteady)" if n == 0 else None)
            ax_f.plot(pk.speeds, np.abs(lam.imag) / (1.0 if nondim else 2 * math.pi), "k--", lw=0.8,
                      label="exact Theodorsen, p-k (unsteady)" if n == 0 else None)
    v_unit = "" if nondim else " m/s"
    for ax in (ax_g, ax_f):
        if res.flutter_speed_m_s is not None:
            ax.axvline(res.flutter_speed_m_s, color="tab:red", ls=":",
                       label=f"flutter {res.flutter_speed_m_s:.4g}{v_unit}")
        if res.divergence_speed_m_s is not None:
            ax.axvline(res.divergence_speed_m_s, color="tab:purple", ls="-.",
                       label=f"divergence {res.divergence_speed_m_s:.4g}{v_unit}")
        ax.set_xlabel(v_label)
        ax.grid(True, alpha=0.3)
    ax_g.axhline(0.0, color="k", lw=0.6)
    ax_g.set_ylabel(r"$\sigma/|\lambda| = -\zeta$ [-]  (> 0 unstable)")
    ax_g.set_title("V-g diagram")
    ax_f.set_ylabel(f_label)
    ax_f.set_title("V-f diagram")
    ax_g.legend(fontsize=8, loc="lower left")
    ax_f.legend(fontsize=8, loc="best")
    ax_rl.axvline(0.0, color="k", lw=0.6)
    ax_rl.set_xlabel(r"Re $\lambda$ [1/$\tau$]" if nondim else r"Re $\lambda$ [1/s]")
    ax_rl.set_ylabel(r"Im $\lambda$ [rad/$\tau$]" if nondim else r"Im $\lambda$ [rad/s]")
    ax_rl.set_title("root locus (structural modes)")
    ax_rl.grid(True, alpha=0.3)
    if branches:
        cb = fig.colorbar(sc, ax=ax_rl)
        cb.set_label(v_label)
    first = res.first_instability
    fig.suptitle(f"{model.name}: first instability {first}"
                 + ("" if not nondim else r"  (time $\tau = \omega_\alpha t$)"))
    fig.savefig(path, dpi=110)
    plt.close(fig)
