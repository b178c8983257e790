"""Headroom of the displacement limit: how far a diverging response grows between the limit and a stopped
wing, compared with the lasers' measuring range.

When the displacement trigger fires at ``|x| = limit_m``, the response keeps growing for the trigger's
persistence and while the stopper mass travels to the leading edge: with the frozen eigenvalues of the model
along the minimum-jerk travel (:func:`wingtunnel.sim.stopper.min_jerk`), its amplitude grows by

    G(U) = exp( sigma(U, 0) t_persist + integral_0^T max(sigma(U, p(t)), 0) dt ),

with ``sigma(U, p)`` the largest real part of the eigenvalues at airspeed ``U`` and stopper position ``p``.
The peak ``limit_m * G(U)`` must stay inside the lasers' half measuring range, or the supervisor loses its
measurement (and the wing its margin) before the stopper acts. :func:`max_limit_m` gives the largest
admissible limit at an airspeed; docs/safety.md derives the default (0.04 m) from it.

This is a frozen-coefficient estimate (the eigenvalues are those of the model at each instant); the
end-to-end tests check the real transient on the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wingtunnel.sim.stopper import min_jerk

__all__ = ["Headroom", "growth_during_deploy", "limit_warning", "max_limit_m"]


@dataclass(frozen=True)
class Headroom:
    """Result of :func:`growth_during_deploy` at one airspeed."""

    airspeed_m_s: float
    sigma_stowed_1_s: float
    growth_factor: float
    stable_at_position: float | None
    """stopper position from which the model is stable at this airspeed (None: never on the travel)."""


def _sigma(model: Any, airspeed_m_s: float, position: float) -> float:
    A = model.state_space(airspeed_m_s, stopper_position=position).A
    return float(np.linalg.eigvals(A).real.max())


def growth_during_deploy(
    model: Any,
    airspeed_m_s: float,
    *,
    travel_time_s: float = 0.1,
    persistence_s: float = 0.003,
    n_points: int = 41,
) -> Headroom:
    """Amplitude growth of the least stable mode from the limit crossing to the end of the stopper travel.

    Parameters
    ----------
    model
        An aeroelastic model with a stopper (``state_space(U, stopper_position=p)``).
    airspeed_m_s
        Tunnel airspeed, held during the deploy (the speed-down only starts with it).
    travel_time_s
        Full-stroke travel time of the stopper.
    persistence_s
        Time the displacement trigger needs above the limit before it commands (samples / rate).
    n_points
        Points of the trapezoidal integration over the travel.
    """
    taus = np.linspace(0.0, 1.0, n_points)
    sig = np.array([_sigma(model, airspeed_m_s, min_jerk(float(t))) for t in taus])
    grow = np.clip(sig, 0.0, None)
    dt = travel_time_s / (n_points - 1)
    integral = float(np.sum(0.5 * (grow[1:] + grow[:-1])) * dt) + persistence_s * max(float(sig[0]), 0.0)
    stable = np.nonzero(sig < 0.0)[0]
    return Headroom(
        airspeed_m_s=float(airspeed_m_s),
        sigma_stowed_1_s=float(sig[0]),
        growth_factor=float(np.exp(integral)),
        stable_at_position=float(min_jerk(float(taus[stable[0]]))) if stable.size else None,
    )


def max_limit_m(model: Any, airspeed_m_s: float, half_range_m: float, **kwargs: Any) -> float:
    """Largest displacement limit whose peak during the deploy stays inside ``half_range_m``."""
    return half_range_m / growth_during_deploy(model, airspeed_m_s, **kwargs).growth_factor


def limit_warning(
    model: Any,
    max_airspeed_m_s: float,
    limit_m: float,
    half_range_m: float,
    *,
    travel_time_s: float = 0.1,
    persistence_s: float = 0.003,
    key: str = "stopper.displacement_limit_m",
) -> str | None:
    """One line when ``limit_m`` leaves no headroom at ``max_airspeed_m_s`` (else ``None``)."""
    u = max_airspeed_m_s
    h = growth_during_deploy(model, u, travel_time_s=travel_time_s, persistence_s=persistence_s)
    g = h.growth_factor
    peak = limit_m * g
    if peak <= half_range_m:
        return None
    return (
        f"{key}: {limit_m:g} m leaves no headroom at {u:.1f} m/s: a diverging response grows x{g:.2f} "
        f"during the trigger's persistence and the {travel_time_s * 1e3:.0f} ms stopper travel, to "
        f"{peak * 1e3:.0f} mm, beyond the lasers' +/-{half_range_m * 1e3:.0f} mm; set it to at most "
        f"{half_range_m / g:.3f} m (docs/safety.md, 'The displacement limit')"
    )
