"""``wingtunnel modes CONFIG``: in-vacuo natural frequencies of a model.

Also holds the model options shared with ``wingtunnel flutter`` (:func:`add_model_arguments`,
:func:`model_from_args`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

HELP = "natural frequencies of a model (built-in name or YAML file)"

__all__ = ["HELP", "add_arguments", "add_model_arguments", "model_from_args", "overrides_from_args", "run"]

#: CLI option -> override key of wingtunnel.model.registry.load_model, type, metavar, help
_OPTIONS: tuple[tuple[str, str, Any, str, str], ...] = (
    ("--fiber-deg", "fiber_deg", float, "DEG",
     "ply angle of the [theta/theta/0]s laminate [deg] (plate, wing)"),
    ("--sweep-deg", "sweep_deg", float, "DEG", "geometric sweep, positive aft [deg] (plate, wing, beam)"),
    ("--taper", "taper", float, "RATIO", "taper ratio tip/root chord (wing)"),
    ("--stopper", "stopper", str, "{stowed,deployed}", "flutter-stopper position (wing)"),
    ("--stopper-mass-kg", "stopper_mass_kg", float, "KG", "flutter-stopper mass [kg] (wing)"),
    ("--air-density-kg-m3", "air_density_kg_m3", float, "RHO", "air density [kg/m^3]"),
    ("--aero", "aero", str, "{steady,unsteady}", "typical section aerodynamics"),
)

_CHOICES = {"stopper": ("stowed", "deployed"), "aero": ("steady", "unsteady")}


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """CONFIG and the model options common to ``modes`` and ``flutter`` (the sweep's are flutter's own)."""
    p.add_argument("config", metavar="CONFIG",
                   help="built-in name (typical-section, plate-3x12, wing-ch5, wing-baseline) or YAML path")
    for flag, key, kind, metavar, text in _OPTIONS:
        p.add_argument(flag, dest=key, type=kind, default=None, metavar=metavar, help=text)
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_model_arguments(p)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The registry overrides given on the command line (validated choices, finite numbers)."""
    from wingtunnel.errors import ConfigError

    out: dict[str, Any] = {}
    for flag, key, kind, _, _ in _OPTIONS:
        value = getattr(args, key, None)
        if value is None:
            continue
        if key in _CHOICES and value not in _CHOICES[key]:
            raise ConfigError(f"{flag}: expected one of {', '.join(_CHOICES[key])}, got {value!r}")
        if kind is float and not math.isfinite(value):
            raise ConfigError(f"{flag}: expected a finite number, got {value!r}")
        out[key] = value
    return out


def model_from_args(args: argparse.Namespace) -> Any:
    """Load the model named by ``args.config`` with the command-line overrides."""
    from wingtunnel.model.registry import load_model

    return load_model(args.config, overrides_from_args(args))


def progress(message: str) -> None:
    """Progress line on stderr, only when stderr is a terminal."""
    if sys.stderr.isatty():
        print(message, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    model = model_from_args(args)
    freqs = np.asarray(model.natural_frequencies_hz(), dtype=float)
    out: dict[str, Any] = {
        "frequencies_hz": [float(f) for f in freqs],
        "model": model.name,
        "speed_unit": model.speed_unit,
        "config_hash": model.config_hash,
    }
    if model.speed_unit == "nondim":
        out["frequencies_nondim"] = [float(2.0 * math.pi * f) for f in freqs]
        out["note"] = ("typical section: time is tau = omega_alpha t, so frequencies_hz are cycles per unit "
                       "tau and frequencies_nondim are omega/omega_alpha")
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{model.name}: natural frequencies (in vacuo)")
    for i, f in enumerate(freqs, start=1):
        extra = f"  omega/omega_alpha = {2 * math.pi * f:.5f}" if model.speed_unit == "nondim" else ""
        print(f"  mode {i}: {f:10.4f} Hz{extra}")
    return 0
