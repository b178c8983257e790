"""Exact Theodorsen function, its one-pole approximations, strip aerodynamics in the frequency domain and a
p-k flutter solver.

The time-domain models of wingtunnel (typical section, Ritz wing, beam) replace Theodorsen's function by a
one-pole rational approximation so that they can be written as state spaces. This module is the exact
reference: :func:`theodorsen` from Hankel functions, :func:`one_pole` for the two approximations of the
thesis, :func:`section_coefficients` for the exact 2-D lift and moment of a harmonically plunging and
pitching section, :func:`strip_aero_matrix` for the generalized forces of a set of strips (the same
:class:`wingtunnel.model.aero.StripSet` the time-domain strip theory uses) and :func:`pk_flutter` for
the p-k method on any ``M q'' + K q = rho U^2 Q(k) q`` system. The one-pole approximation's error shows
as the difference between :func:`pk_flutter` and the eigenvalue
analysis of the state-space model at the same condition.

Conventions: reduced frequency ``k = omega b / U``; harmonic motion ``exp(i omega t)``; plunge ``h``
positive *down* and pitch ``alpha`` positive nose up in the section formulas (Theodorsen, NACA 496);
strip sets use plunge positive *up* (the wing convention) and are converted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import hankel2

from wingtunnel.errors import ModelError

__all__ = [
    "ONE_POLE_TYPICAL_SECTION",
    "ONE_POLE_WING",
    "PkResult",
    "StripData",
    "divergence_speed",
    "exact_pk",
    "frequency_domain_problem",
    "one_pole",
    "pk_flutter",
    "section_coefficients",
    "strip_aero_matrix",
    "theodorsen",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Eq. 2.25 (typical section, matched at k = 0.5): C(s) = 1 - 0.4544 s / (s + 0.1902); (gain, pole).
ONE_POLE_TYPICAL_SECTION = (0.4544, 0.1902)
#: Eq. 5.7 (wing, best fit on 0 <= k <= 1): C(s) = (0.55 s + 0.15) / (s + 0.15) = 1 - 0.45 s / (s + 0.15).
ONE_POLE_WING = (0.45, 0.15)


def theodorsen(k: ArrayLike) -> ComplexArray:
    """Theodorsen's function ``C(k) = H1(2)(k) / (H1(2)(k) + i H0(2)(k)) = F + i G`` (``C(0) = 1``).

    Parameters
    ----------
    k
        Reduced frequency (>= 0), scalar or array.
    """
    kk = np.atleast_1d(np.asarray(k, dtype=float))
    if np.any(kk < 0) or not np.all(np.isfinite(kk)):
        raise ModelError("reduced frequency k: expected finite values >= 0")
    out = np.ones(kk.shape, dtype=complex)
    pos = kk > 0
    h1 = hankel2(1, kk[pos])
    h0 = hankel2(0, kk[pos])
    out[pos] = h1 / (h1 + 1j * h0)
    return out if np.ndim(k) else out[:1].reshape(())


def one_pole(k: ArrayLike, gain: float, pole: float) -> ComplexArray:
    """One-pole approximation ``C(ik) = 1 - gain * ik / (ik + pole)`` evaluated on the imaginary axis."""
    s = 1j * np.asarray(k, dtype=float)
    return np.asarray(1.0 - gain * s / (s + pole), dtype=complex)


def section_coefficients(k: float, a: float, c_of_k: complex | None = None) -> ComplexArray:
    """Exact 2-D lift and moment of a plunging and pitching flat plate (Theodorsen) for harmonic motion.

    ``L = rho U^2 b (l_h h/b + l_a alpha)``, ``M_ea = rho U^2 b^2 (m_h h/b + m_a alpha)`` with ``h``
    positive down, ``L`` positive up and the moment about the axis ``a`` semichords aft of mid-chord
    (nose up positive).

    Returns
    -------
    ndarray
        ``[[l_h, l_a], [m_h, m_a]]`` (complex).
    """
    C = complex(theodorsen(k)) if c_of_k is None else complex(c_of_k)
    ik = 1j * k
    l_h = -math.pi * k * k + 2.0 * math.pi * C * ik
    l_a = math.pi * ik + math.pi * a * k * k + 2.0 * math.pi * C * (1.0 + (0.5 - a) * ik)
    m_h = -math.pi * a * k * k + 2.0 * math.pi * (a + 0.5) * C * ik
    m_a = (-math.pi * (0.5 - a) * ik + math.pi * (0.125 + a * a) * k * k
           + 2.0 * math.pi * (a + 0.5) * C * (1.0 + (0.5 - a) * ik))
    return np.array([[l_h, l_a], [m_h, m_a]], dtype=complex)


class StripData(Protocol):
    """What :func:`strip_aero_matrix` reads from a strip set (:class:`wingtunnel.model.aero.StripSet`).

    All in wind axes: ``plunge_m`` (n_strips, n) upward displacement of the reference axis per unit
    coordinate, ``pitch_rad`` (n_strips, n) streamwise nose-up pitch, ``semichord_m``, ``width_m``,
    ``axis_semichords`` (reference axis aft of mid-chord / b) and ``lift_factor`` (cos sweep), each
    (n_strips,).
    """

    plunge_m: FloatArray
    pitch_rad: FloatArray
    semichord_m: FloatArray
    width_m: FloatArray
    axis_semichords: FloatArray
    lift_factor: FloatArray


def strip_aero_matrix(strips: StripData, k_ref: float, b_ref_m: float,
                      theodorsen_fn: Callable[[ArrayLike], ComplexArray] | None = None) -> ComplexArray:
    """Generalized aerodynamic forces ``Q = rho U^2 A(k)`` of a strip set for harmonic motion (exact C(k)).

    Parameters
    ----------
    strips
        Strips and coordinate shapes (see :class:`StripData`).
    k_ref
        Reduced frequency ``omega b_ref / U``; each strip uses ``k_ref b / b_ref``.
    b_ref_m
        Reference semichord.
    theodorsen_fn
        ``C(k)`` to use (default: exact :func:`theodorsen`; pass ``lambda k: one_pole(k, g, p)`` to see an
        approximation's effect in the frequency domain).

    Returns
    -------
    ndarray
        ``A`` (complex, ``(n, n)``) such that the generalized force is ``rho U^2 A q``.
    """
    cfun = theodorsen if theodorsen_fn is None else theodorsen_fn
    b = np.asarray(strips.semichord_m, dtype=float)
    dy = np.asarray(strips.width_m, dtype=float)
    a = np.asarray(strips.axis_semichords, dtype=float)
    fac = np.broadcast_to(np.asarray(strips.lift_factor, dtype=float), b.shape)
    H = np.asarray(strips.plunge_m, dtype=float)
    P = np.asarray(strips.pitch_rad, dtype=float)
    if H.shape != P.shape or H.ndim != 2 or H.shape[0] != b.size:
        raise ModelError(f"strips: plunge and pitch must both be (n_strips, n), got {H.shape} and {P.shape}")
    ks = k_ref * b / b_ref_m
    C = np.atleast_1d(np.asarray(cfun(ks), dtype=complex))
    ik = 1j * ks
    pi = math.pi
    l_h = -pi * ks * ks + 2.0 * pi * C * ik
    l_a = pi * ik + pi * a * ks * ks + 2.0 * pi * C * (1.0 + (0.5 - a) * ik)
    m_h = -pi * a * ks * ks + 2.0 * pi * (a + 0.5) * C * ik
    m_a = (-pi * (0.5 - a) * ik + pi * (0.125 + a * a) * ks * ks
           + 2.0 * pi * (a + 0.5) * C * (1.0 + (0.5 - a) * ik))
    hb = -H / b[:, None]  # Theodorsen's h is positive down
    lift = b[:, None] * (l_h[:, None] * hb + l_a[:, None] * P)  # (n_strips, n) per rho U^2
    moment = (b ** 2)[:, None] * (m_h[:, None] * hb + m_a[:, None] * P)
    w = (fac * dy)[:, None]
    A = (H * w).T @ lift + (P * w).T @ moment
    return A


@dataclass
class PkResult:
    """Outcome of :func:`pk_flutter`.

    Attributes
    ----------
    speeds
        Airspeeds of the sweep (model units).
    poles
        ``(n_speeds, n_modes)`` converged p-k roots ``p = sigma + i omega`` (rad per model time unit),
        one tracked branch per structural mode.
    flutter_speed, flutter_frequency
        First speed at which a branch's damping crosses zero with ``omega > 0`` (refined), and ``omega``
        there (rad per time unit); ``None`` if none in the range.
    flutter_mode
        Index of the branch that goes unstable.
    divergence_speed
        Static divergence speed (exact, ``k = 0``) or ``None`` if beyond the range.
    unstable_at_first_speed
        A branch is already unstable at the sweep's first speed: its crossing lies below the sweep and is not
        ``flutter_speed`` (:func:`exact_pk` then sweeps from lower speeds).
    """

    speeds: FloatArray
    poles: ComplexArray
    flutter_speed: float | None = None
    flutter_frequency: float | None = None
    flutter_mode: int | None = None
    divergence_speed: float | None = None
    unstable_at_first_speed: bool = False

    @property
    def damping(self) -> FloatArray:
        """V-g damping ``g = 2 sigma / |omega|`` (``2 zeta`` for light damping)."""
        w = np.abs(self.poles.imag)
        return np.where(w > 1e-12, 2.0 * self.poles.real / np.maximum(w, 1e-12), np.sign(self.poles.real))

    @property
    def frequency(self) -> FloatArray:
        """``|omega|`` of every branch (rad per time unit)."""
        return np.abs(self.poles.imag)


AeroMatrixFn = Callable[[float], ComplexArray]


def _quadratic_roots(M: FloatArray, B: FloatArray, K: FloatArray) -> ComplexArray:
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ B]])
    return np.linalg.eigvals(A).astype(complex)


def _pk_root(M: FloatArray, K: FloatArray, aero: AeroMatrixFn, rho: float, U: float, b_ref: float,
             guess: complex, k_min: float, tol: float, max_iter: int) -> complex:
    """Converge one p-k branch at speed ``U`` starting from ``guess``."""
    p = guess
    for _ in range(max_iter):
        k = max(abs(p.imag) * b_ref / U, k_min)
        Q = aero(k)
        # rho U^2 (QR + i QI) q, with i QI ~ p QI b/(U k) near harmonic motion
        Bm = -rho * U * b_ref / k * Q.imag
        Km = K - rho * U * U * Q.real
        roots = _quadratic_roots(M, Bm, Km)
        cand = roots[roots.imag >= -1e-12] if np.any(roots.imag >= -1e-12) else roots
        new = complex(cand[np.argmin(np.abs(cand - p))])
        if abs(new - p) <= tol * max(1.0, abs(p)):
            return new
        p = new
    return p


def divergence_speed(K: FloatArray, aero: AeroMatrixFn, rho: float, max_speed: float) -> float | None:
    """Lowest ``U`` with ``det(K - rho U^2 Re A(0)) = 0`` (static divergence), ``None`` past ``max_speed``."""
    A0 = aero(0.0).real
    # K q = rho U^2 A0 q  ->  generalized eigenvalues lambda = 1 / (rho U^2)
    ev = np.linalg.eigvals(np.linalg.solve(K, A0))
    lam = [e.real for e in ev if abs(e.imag) < 1e-9 * max(1.0, abs(e)) and e.real > 0]
    if not lam:
        return None
    U = math.sqrt(1.0 / (rho * max(lam)))
    return U if U <= max_speed else None


def pk_flutter(M: ArrayLike, K: ArrayLike, aero: AeroMatrixFn, *, density: float, speeds: ArrayLike,
               b_ref: float, k_min: float = 1e-6, tol: float = 1e-10, max_iter: int = 200,
               refine_tol: float = 1e-4) -> PkResult:
    """p-k flutter analysis of ``M q'' + K q = density U^2 A(k) q`` over ``speeds``.

    Parameters
    ----------
    M, K
        Structural mass and stiffness of the generalized coordinates (symmetric, positive definite).
    aero
        ``A(k)``: generalized aerodynamic force per ``density U^2`` at reduced frequency ``k`` (e.g.
        ``lambda k: strip_aero_matrix(strips, k, b_ref)``).
    density
        Air density (or the equivalent non-dimensional factor).
    speeds
        Increasing airspeeds; the first should be low enough to start the branches near the in-vacuo modes.
    b_ref
        Reference semichord of the reduced frequency.
    refine_tol
        Absolute tolerance on the refined flutter speed (model speed units).

    Returns
    -------
    PkResult
    """
    Mm = np.asarray(M, dtype=float)
    Km = np.asarray(K, dtype=float)
    U_all = np.asarray(speeds, dtype=float)
    if U_all.size < 2 or np.any(np.diff(U_all) <= 0) or U_all[0] <= 0:
        raise ModelError("p-k speeds: expected at least two increasing positive airspeeds")
    w2, _ = np.linalg.eig(np.linalg.solve(Mm, Km))
    guesses = [complex(0.0, math.sqrt(max(float(x.real), 0.0))) for x in sorted(w2.real)]
    n = len(guesses)
    poles = np.zeros((U_all.size, n), dtype=complex)
    for i, U in enumerate(U_all):
        for j in range(n):
            if i == 0:
                g = guesses[j]
            elif i == 1:
                g = complex(poles[0, j])
            else:
                g = complex(2 * poles[i - 1, j] - poles[i - 2, j])
            poles[i, j] = _pk_root(Mm, Km, aero, density, float(U), b_ref, g, k_min, tol, max_iter)
    res = PkResult(speeds=U_all, poles=poles)
    res.divergence_speed = divergence_speed(Km, aero, density, float(U_all[-1]))
    osc = poles.imag > 1e-6 * max(1.0, float(np.max(np.abs(poles.imag))))
    unstable = (poles.real > 0) & osc
    res.unstable_at_first_speed = bool(unstable[0].any())
    for i in range(1, U_all.size):
        js = [j for j in range(n) if unstable[i, j] and not unstable[i - 1, j]]
        if not js:
            continue
        j = js[0]
        lo, hi = float(U_all[i - 1]), float(U_all[i])
        p_lo, p_hi = poles[i - 1, j], poles[i, j]
        while hi - lo > refine_tol:
            mid = 0.5 * (lo + hi)
            p_mid = _pk_root(Mm, Km, aero, density, mid, b_ref, 0.5 * (p_lo + p_hi), k_min, tol, max_iter)
            if p_mid.real > 0:
                hi, p_hi = mid, p_mid
            else:
                lo, p_lo = mid, p_mid
        res.flutter_speed = hi
        res.flutter_frequency = abs(p_hi.imag)
        res.flutter_mode = j
        break
    return res


def frequency_domain_problem(
        model: object, *, theodorsen_fn: Callable[[ArrayLike], ComplexArray] | None = None,
) -> tuple[FloatArray, FloatArray, AeroMatrixFn, float, float] | None:
    """``(M, K, A, density, b_ref)`` of a model for :func:`pk_flutter`, or ``None`` if it cannot give them.

    Uses ``model.frequency_domain_aero`` (typical section, beam) or, for a Ritz wing, its
    ``mass_matrix()``, ``stiffness_matrix()`` and ``strip_set()``.
    """
    fda = getattr(model, "frequency_domain_aero", None)
    if callable(fda):
        M, K, A, rho = fda(theodorsen_fn)
        b_ref = float(getattr(model, "reference_semichord_m", 1.0))
        return np.asarray(M, float), np.asarray(K, float), A, float(rho), b_ref
    getters = [getattr(model, n, None) for n in ("strip_set", "mass_matrix", "stiffness_matrix")]
    if not all(callable(g) for g in getters):
        return None
    strips = getters[0]()  # type: ignore[misc]
    M = np.asarray(getters[1](), float)  # type: ignore[misc]
    K = np.asarray(getters[2](), float)  # type: ignore[misc]
    b_ref = float(getattr(strips, "lag_semichord_m", 0.0)) or float(np.mean(strips.semichord_m))

    def aero(k: float) -> ComplexArray:
        return strip_aero_matrix(strips, k, b_ref, theodorsen_fn)

    config = getattr(model, "config", {})
    rho = float(config.get("air_density_kg_m3", 1.225)) if isinstance(config, dict) else 1.225
    return M, K, aero, rho, b_ref


def exact_pk(model: object, *, max_speed: float, n_speeds: int = 40,
             theodorsen_fn: Callable[[ArrayLike], ComplexArray] | None = None) -> PkResult | None:
    """p-k flutter sweep of ``model`` up to ``max_speed`` with exact (default) Theodorsen aerodynamics."""
    prob = frequency_domain_problem(model, theodorsen_fn=theodorsen_fn)
    if prob is None:
        return None
    M, K, A, rho, b_ref = prob
    speeds = np.linspace(max_speed / n_speeds, max_speed, n_speeds)
    tol = 1e-4 if getattr(model, "speed_unit", "m/s") == "nondim" else 0.01
    res = pk_flutter(M, K, A, density=rho, speeds=speeds, b_ref=b_ref, refine_tol=tol, tol=1e-8)
    for _ in range(10):
        # a first speed past a crossing (a long sweep: 40 speeds to 3000 m/s start at 75 m/s, above the
        # wing's 55.6) hid it, and a later crossing was reported: sweep from lower speeds until it is seen
        if not res.unstable_at_first_speed:
            break
        speeds = np.concatenate([np.geomspace(speeds[0] / 8, speeds[0], 4)[:-1], speeds])
        res = pk_flutter(M, K, A, density=rho, speeds=speeds, b_ref=b_ref, refine_tol=tol, tol=1e-8)
    return res
