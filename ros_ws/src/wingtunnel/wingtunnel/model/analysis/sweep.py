"""Eigenvalue sweeps over airspeed with branch tracking (V-g and V-f data)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from wingtunnel.model.base import AeroelasticModel
from wingtunnel.model.statespace import NamedStateSpace

__all__ = ["EigenSweep", "eigen_sweep", "track_eigenvalues"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class EigenSweep:
    """Tracked eigenvalues: ``eigenvalues[k, j]`` is branch j at ``speeds[k]`` (rad/s).

    Branches keep their identity across speeds (nearest-neighbour assignment with linear prediction).
    ``speed_unit`` is the model's (m/s, or nondim for the typical section).
    """

    speeds: FloatArray
    eigenvalues: ComplexArray
    speed_unit: str = "m/s"

    @property
    def frequency_hz(self) -> FloatArray:
        """V-f data: |Im| / 2 pi per branch (for nondim models: the same in model units / 2 pi)."""
        return np.abs(self.eigenvalues.imag) / (2.0 * np.pi)

    @property
    def damping_ratio(self) -> FloatArray:
        """V-g data: zeta = -Re / |lambda| (g ~ 2 zeta); positive is stable."""
        mag = np.abs(self.eigenvalues)
        return np.where(mag > 0, -self.eigenvalues.real / np.where(mag > 0, mag, 1.0), 0.0)

    def oscillatory_branches(self, min_frequency_hz: float = 1e-6,
                             max_damping_ratio: float = 0.3) -> list[int]:
        """Lightly damped branches with Im > 0 at the first speed, by frequency (modes 1, 2, ...).

        Heavily damped oscillatory roots (e.g. a flap servo with damping ratio 0.7, or a real root with a
        rounding-error imaginary part) are not structural modes and are left out of the numbering. The
        frequency floor only separates those from real roots: it is in the sweep's own unit of time (for
        the non-dimensional typical section, tau = omega_alpha t, where the plunge mode sits at
        omega_h / omega_alpha / 2 pi = 0.032), so a floor of a dimensional size would drop a mode there.
        """
        lam0 = self.eigenvalues[0]
        idx = [j for j in range(lam0.size) if lam0[j].imag > 2 * np.pi * min_frequency_hz
               and -lam0[j].real < max_damping_ratio * abs(lam0[j])]
        return sorted(idx, key=lambda j: lam0[j].imag)


def track_eigenvalues(eigs: Sequence[ComplexArray]) -> ComplexArray:
    """Order each row of eigenvalues to continue the branches of the previous rows."""
    rows = [np.asarray(e, dtype=np.complex128) for e in eigs]
    out = np.empty((len(rows), rows[0].size), dtype=np.complex128)
    first = rows[0]
    out[0] = first[np.lexsort((first.real, first.imag))]
    for k in range(1, len(rows)):
        pred = out[k - 1] if k < 2 else 2 * out[k - 1] - out[k - 2]
        scale = np.abs(out[k - 1]) + 1.0
        cost = np.abs(pred[:, None] - rows[k][None, :]) / scale[:, None]
        r, c = linear_sum_assignment(cost)
        out[k, r] = rows[k][c]
    return out


def eigen_sweep(model: AeroelasticModel, speeds: Sequence[float] | FloatArray, *,
                stopper_position: float | None = None,
                air_density_kg_m3: float | None = None,
                eigvals: Callable[[float], ComplexArray] | None = None) -> EigenSweep:
    """Eigenvalues of ``model.state_space(V).A`` for each speed, tracked into branches.

    ``eigvals(V)``: those eigenvalues, when the caller has them already (a sweep refined around a bracket
    reuses its rows); else computed here.
    """
    v = np.asarray(speeds, dtype=float)
    if eigvals is None:
        def eigvals(U: float) -> ComplexArray:
            ss = _state_space(model, U, stopper_position, air_density_kg_m3)
            return np.linalg.eigvals(ss.A).astype(np.complex128)
    eigs = [eigvals(float(U)) for U in v]
    return EigenSweep(speeds=v, eigenvalues=track_eigenvalues(eigs), speed_unit=model.speed_unit)


def _state_space(model: AeroelasticModel, U: float, stopper_position: float | None,
                 rho: float | None) -> NamedStateSpace:
    """``model.state_space``; a None stopper position leaves the model's own default (its configuration)."""
    if stopper_position is None:
        return model.state_space(U, air_density_kg_m3=rho)
    return model.state_space(U, stopper_position=stopper_position, air_density_kg_m3=rho)
