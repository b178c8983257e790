"""Argument helpers shared by ``wingtunnel design`` and ``wingtunnel cost-curves``."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from wingtunnel.errors import ConfigError, WingtunnelError

__all__ = ["add_model_arguments", "check_stopper", "in_tunnel_range", "model_overrides", "named_options",
           "parse_airspeeds", "parse_list", "tunnel_top_m_s"]


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """CONFIG and the common model overrides."""
    p.add_argument("config", metavar="CONFIG",
                   help="built-in model name (typical-section, wing-baseline, ...) or a YAML file")
    p.add_argument("--fiber-deg", type=float, metavar="DEG", help="override the ply fiber angle")
    p.add_argument("--sweep-deg", type=float, metavar="DEG", help="override the geometric sweep")
    p.add_argument("--aero", choices=["steady", "unsteady"], help="typical section aerodynamics")


def model_overrides(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in ("fiber_deg", "sweep_deg", "aero"):
        v = getattr(args, key, None)
        if v is not None:
            out[key] = v
    return out


def parse_list(text: str | None, what: str) -> list[str] | None:
    """``"a,b"`` -> ``["a", "b"]`` (None stays None)."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise ConfigError(f"--{what}: expected a comma-separated list, got {text!r}")
    return items


def parse_airspeeds(text: str) -> list[float]:
    """``U`` or ``U0:U1:N`` (N evenly spaced airspeeds from U0 to U1)."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            vals = [float(parts[0])]
        elif len(parts) == 3:
            u0, u1, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 2 or not u1 > u0:
                raise ValueError
            vals = [u0 + (u1 - u0) * i / (n - 1) for i in range(n)]
        else:
            raise ValueError
    except ValueError:
        raise ConfigError(
            f"--airspeed-m-s: expected U or U0:U1:N with U1 > U0 and N >= 2, got {text!r}") from None
    if not all(in_tunnel_range(v) for v in vals):
        raise ConfigError(f"--airspeed-m-s: expected airspeeds > 0 and <= {tunnel_top_m_s():g} (the tunnel's "
                          f"range, plant_sim's airspeed_m_s), got {text!r}")
    return vals


def tunnel_top_m_s() -> float:
    """The highest airspeed a session's tunnel runs (plant_sim's ``airspeed_m_s`` bound): one bound for the
    design commands and the session."""
    from wingtunnel.nodes.plant_sim import AIRSPEED_M_S

    return float(AIRSPEED_M_S.le) if AIRSPEED_M_S.le is not None else math.inf


def in_tunnel_range(v: float) -> bool:
    """``True`` for a finite design airspeed ``0 < v <=`` :func:`tunnel_top_m_s`."""
    return math.isfinite(v) and 0 < v <= tunnel_top_m_s()


def check_stopper(model: Any, stopper: str, airspeed: float) -> None:
    """Refuse ``--stopper deployed`` for a model whose state space does not depend on the stopper position
    (the typical section, the plate, a beam): its results are the stowed ones, labelled deployed."""
    if stopper != "deployed":
        return
    import numpy as np

    a = model.state_space(airspeed, stopper_position=0.0)
    b = model.state_space(airspeed, stopper_position=1.0)
    if all(np.array_equal(getattr(a, m), getattr(b, m)) for m in ("A", "B", "G", "C", "D")):
        raise ConfigError(f"--stopper deployed: model {model.name} has no flutter stopper (its state space "
                          "does not depend on the stopper position)")


@contextmanager
def named_options(*keys: str) -> Iterator[None]:
    """Report an error about the design key ``keys[i]`` (``sensors: unknown sensor 'x'; known: ...``) as one
    about the option the user typed (``--sensors: ...``)."""
    try:
        yield
    except WingtunnelError as exc:
        msg = str(exc)
        for key in keys:
            if msg.startswith(f"{key}:"):
                raise ConfigError(f"--{key.replace('_', '-')}{msg[len(key):]}") from None
        raise
