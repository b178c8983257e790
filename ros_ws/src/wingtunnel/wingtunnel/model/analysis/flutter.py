"""First instability of an aeroelastic model: flutter and divergence speeds, frequency, coalescing modes."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wingtunnel.model.analysis.sweep import EigenSweep, _state_space, eigen_sweep
from wingtunnel.model.base import AeroelasticModel

__all__ = ["FlutterResult", "find_instabilities"]

FloatArray = NDArray[np.float64]

#: Eigenvalues with |Im| below this [rad/s] count as real (divergence) rather than oscillatory.
_REAL_TOL = 1e-6


@dataclass
class FlutterResult:
    """Outcome of :func:`find_instabilities` (speeds in the model's unit, None when not found)."""

    first_instability: str
    flutter_speed_m_s: float | None
    flutter_frequency_hz: float | None
    divergence_speed_m_s: float | None
    coalescing_modes: tuple[int, ...] | None
    unstable_mode: int | None
    speed_unit: str = "m/s"
    max_speed_m_s: float = 0.0
    sweep: EigenSweep | None = field(default=None, repr=False)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("sweep")
        d["coalescing_modes"] = list(self.coalescing_modes) if self.coalescing_modes else None
        return d


def _growth(lam: NDArray[np.complex128], det_sign0: float = 1.0, imag_min: float = 0.0,
            imag_max: float = np.inf) -> tuple[float, float, float]:
    """(max Re of oscillatory eigenvalues, its |Im|, divergence indicator > 0 when det(A) changed sign).

    Divergence is a real eigenvalue passing through zero, which flips the sign of det(A) = prod(lambda); a
    complex pair that crosses (flutter) or later splits into two real roots on the right does not. Roots
    with |Im| below ``imag_min`` (e.g. the slow complex pair two real roots can form after divergence) do
    not count as flutter.
    """
    scale = 1e-9 * (1.0 + np.abs(lam))
    re = lam.real - scale
    osc = np.abs(lam.imag) > _REAL_TOL * (1.0 + np.abs(lam.real))
    flut = osc & (np.abs(lam.imag) > imag_min) & (np.abs(lam.imag) < imag_max)
    ro = re[flut]
    fo = float(np.max(ro)) if ro.size else -np.inf
    imag = float(np.abs(lam[flut][np.argmax(ro)].imag)) if ro.size else 0.0
    sign = float(np.prod(np.sign(lam[~osc].real))) if np.any(~osc) else 1.0
    return fo, imag, (1.0 if sign != det_sign0 else -1.0)


def _eigs(model: AeroelasticModel, U: float, s: float | None, rho: float | None) -> NDArray[np.complex128]:
    return np.linalg.eigvals(_state_space(model, U, s, rho).A).astype(np.complex128)


def _bisect(model: AeroelasticModel, lo: float, hi: float, which: int, s: float | None, rho: float | None,
            tol: float, sign0: float, window: tuple[float, float]) -> tuple[float, float]:
    """Smallest unstable speed in (lo, hi] for the predicate ``which`` (0 flutter, 2 divergence)."""
    imag = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        g = _growth(_eigs(model, mid, s, rho), sign0, *window)
        if g[which] > 0:
            hi, imag = mid, g[1]
        else:
            lo = mid
    g = _growth(_eigs(model, hi, s, rho), sign0, *window)
    return hi, (g[1] if which == 0 else imag)


def _stable_start(eigs: Callable[[float], NDArray[np.complex128]], speeds: FloatArray) -> FloatArray:
    """``speeds``, preceded by lower speeds (halving) down to a stable one when its first speed is unstable.

    The first row is the sweep's reference: the sign of det(A) that a divergence flips, and the structural
    branches (lightly damped, oscillatory). A grid whose first speed is already past an instability (a
    coarse grid, or a long one: 10 speeds to 1000 m/s start at 100 m/s) took that unstable row as its
    reference and so could not see the first instability; it reported a later one. A model unstable at every
    speed keeps its grid.
    """
    u = float(speeds[0])
    lower: list[float] = []
    for _ in range(60):
        lam = eigs(u)
        if float(np.max(lam.real - 1e-9 * (1.0 + np.abs(lam)))) <= 0.0:
            return np.concatenate([lower[::-1], speeds]) if lower else speeds
        u *= 0.5
        lower.append(u)
    return speeds


def _first_flutter_crossing(lam: NDArray[np.complex128], branches: list[int]) -> tuple[int, int] | None:
    """(row, branch) of the first structural branch (oscillatory since the lowest speed) to cross Re = 0.

    Complex pairs formed later from real roots (after divergence) are not flutter.
    """
    best: tuple[int, int] | None = None
    for j in branches:
        im = lam[:, j].imag
        re = lam[:, j].real - 1e-9 * (1.0 + np.abs(lam[:, j]))
        alive = np.cumprod(im > 0.05 * im[0]).astype(bool)
        ks = np.flatnonzero(alive & (re > 0))
        if ks.size and (best is None or ks[0] < best[0]):
            best = (int(ks[0]), j)
    return best


def find_instabilities(model: AeroelasticModel, *, max_speed_m_s: float = 150.0, n_speeds: int = 400,
                       stopper_position: float | None = None, air_density_kg_m3: float | None = None,
                       tol_m_s: float = 0.01, keep_sweep: bool = True) -> FlutterResult:
    """Sweep ``n_speeds`` speeds in (0, max], then bisect the first flutter and divergence crossings.

    When the grid's first speed is already unstable, lower speeds are swept first, halving down to a stable
    one (:func:`_stable_start`), so that the first instability is found whatever the grid.

    Flutter: an oscillatory eigenvalue crosses into the right half plane; divergence: a real one passes
    through zero (det(A) changes sign). Speeds are refined by bisection to ``tol_m_s``.
    Flutter is looked for on the structural branches only (lightly damped and oscillatory from the lowest
    speed on): after divergence two real roots can join into a slow complex pair, which is not flutter.
    ``coalescing_modes`` are
    the 1-based in-vacuo modes (ordered by frequency at the lowest speed) of the branch that goes unstable
    and of the branch closest to it in frequency at flutter.
    """
    cache: dict[float, NDArray[np.complex128]] = {}

    def eigs(u: float) -> NDArray[np.complex128]:  # each speed once: a refined sweep reuses its rows
        lam = cache.get(u)
        if lam is None:
            lam = cache[u] = _eigs(model, u, stopper_position, air_density_kg_m3)
        return lam

    speeds = _stable_start(eigs, np.linspace(max_speed_m_s / n_speeds, max_speed_m_s, n_speeds))
    while True:
        sw = eigen_sweep(model, speeds, eigvals=eigs)
        branches = sw.oscillatory_branches()
        lam = sw.eigenvalues
        best = _first_flutter_crossing(lam, branches)
        # the bisection below follows the branch by its frequency, between two rows of the sweep: over a
        # bracket wider than 1 % of its speed the frequency can leave the rows' window in between (seen: 10
        # speeds to 1000 m/s bracketed the wing's flutter by 50 and 100 m/s, where mode 1 is at 5.9 and 4.4
        # Hz, and at 6.6 Hz on the way: the bisection found 75.8 m/s instead of 53.49). Such a bracket is
        # swept finer first, and the branches tracked again
        if best is None or best[0] == 0:
            break
        lo_u, hi_u = float(speeds[best[0] - 1]), float(speeds[best[0]])
        if hi_u - lo_u <= 0.01 * hi_u:
            break
        speeds = np.concatenate([speeds[:best[0]], np.linspace(lo_u, hi_u, 22)[1:-1], speeds[best[0]:]])
    first_row = sw.eigenvalues[0]
    real0 = np.abs(first_row.imag) <= _REAL_TOL * (1.0 + np.abs(first_row.real))
    sign0 = float(np.prod(np.sign(first_row[real0].real))) if np.any(real0) else 1.0
    vf = vd = ff = None
    unstable = coal = None
    if best is not None:
        k, j = best
        lo = 0.0 if k == 0 else float(speeds[k - 1])
        ims = [lam[k, j].imag] + ([lam[k - 1, j].imag] if k > 0 else [])
        window = (0.7 * min(ims), 1.3 * max(ims))
        vf, fim = _bisect(model, lo, float(speeds[k]), 0, stopper_position, air_density_kg_m3, tol_m_s,
                          sign0, window)
        ff = fim / (2.0 * np.pi)
        unstable = branches.index(j) + 1
        others = [b for b in branches if b != j]
        if others:
            near = min(others, key=lambda b: abs(lam[k, b].imag - lam[k, j].imag))
            coal = tuple(sorted((unstable, branches.index(near) + 1)))
    growth = [_growth(row, sign0) for row in lam]
    hits = [k for k, g in enumerate(growth) if g[2] > 0]
    if hits:
        k = hits[0]
        lo = 0.0 if k == 0 else float(speeds[k - 1])
        vd, _ = _bisect(model, lo, float(speeds[k]), 2, stopper_position, air_density_kg_m3, tol_m_s, sign0,
                        (0.0, np.inf))
    if vf is None and vd is None:
        first = "none"
    elif vd is None or (vf is not None and vf <= vd):
        first = "flutter"
    else:
        first = "divergence"
    return FlutterResult(first_instability=first, flutter_speed_m_s=vf, flutter_frequency_hz=ff,
                         divergence_speed_m_s=vd, coalescing_modes=coal, unstable_mode=unstable,
                         speed_unit=model.speed_unit, max_speed_m_s=max_speed_m_s,
                         sweep=sw if keep_sweep else None)
