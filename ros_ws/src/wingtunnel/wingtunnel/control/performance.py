"""The figures users care about for a fixed design: flutter speeds, gust-response reduction, RMS commands.

* **Open-loop flutter speed**: lowest airspeed at which an eigenvalue of the model's ``A`` reaches the right
  half plane (grid sweep, then bisection to ``tol``).
* **Closed-loop flutter speed**: the design is held fixed (compensator matrices from the design airspeed) and
  closed around the plant discretised at each airspeed; the closed loop is stable while every eigenvalue of
  :func:`~wingtunnel.control.design.closed_loop_matrix` lies inside the unit circle. Reported: the upper end
  of the stable airspeed interval that contains the design airspeed (``None`` if stable up to the search
  limit), and its lower end (a compensator designed far above may destabilise the plant at low speed).
* **Gust response** (goal PR15: 20 dB): RMS of the first performance output (first-mode displacement,
  ``perf_mode1``; typical section ``perf_plunge``) under the gust, open loop versus closed loop, from the
  discrete steady-state covariance at the controller rate (gust + the design's measurement noise), and the
  RMS of each actuator command it takes (linear, unsaturated). ``20 log10(rms_open / rms_closed)`` in dB.
  Also the reduction of the *peak* of the gust -> output frequency response (noise free), the usual reading
  of "dB of vibration suppression" at a resonance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wingtunnel.control.design import LQGDesign, closed_loop_matrix
from wingtunnel.control.discretize import discrete_noise, zoh
from wingtunnel.control.mateqn import dlyap
from wingtunnel.control.weights import gust_intensity, performance_outputs
from wingtunnel.errors import DesignError
from wingtunnel.model.base import AeroelasticModel
from wingtunnel.model.statespace import NamedStateSpace

__all__ = ["GustResponse", "StabilityInterval", "closed_loop_flutter", "closed_loop_spectral_radius",
           "design_figures", "gust_response", "open_loop_flutter_speed"]

FloatArray = NDArray[np.float64]


def _bisect(stable: Callable[[float], bool], good: float, bad: float, tol: float) -> float:
    """Boundary between a stable speed ``good`` and an unstable speed ``bad``; returns the last stable one."""
    while abs(bad - good) > tol:
        mid = 0.5 * (good + bad)
        if stable(mid):
            good = mid
        else:
            bad = mid
    return 0.5 * (good + bad)


def _speed_tol(model: AeroelasticModel, tol: float | None) -> float:
    """Bisection tolerance: ``tol``, else 0.01 m/s, or 1e-4 on the typical section's U/(b omega_alpha)
    (as ``wingtunnel flutter``; 0.01 there is 0.5 % of its flutter speed)."""
    if tol is not None:
        return tol
    return 1e-4 if getattr(model, "speed_unit", "m/s") == "nondim" else 0.01


def open_loop_flutter_speed(model: AeroelasticModel, *, stopper_position: float = 0.0,
                            max_airspeed: float, min_airspeed: float | None = None, n_grid: int = 60,
                            tol: float | None = None) -> float | None:
    """Lowest airspeed in ``[min_airspeed, max_airspeed]`` with an unstable open loop (``None``: none).

    Without ``min_airspeed``, a first grid speed that is already unstable (a long search: 60 speeds to
    4000 m/s start at 67 m/s) is not the answer: speeds halving from it down to a stable one bracket the
    crossing, which is then bisected.
    """
    tol = _speed_tol(model, tol)
    lo = max_airspeed / n_grid if min_airspeed is None else min_airspeed

    def stable(u: float) -> bool:
        ev = np.linalg.eigvals(model.state_space(u, stopper_position=stopper_position).A)
        # an undamped model (steady aerodynamics) has eigenvalues on the axis up to rounding
        return bool(np.max(ev.real) <= 1e-9 * max(1.0, float(np.max(np.abs(ev)))))

    grid = np.linspace(lo, max_airspeed, n_grid)
    prev = None
    for u in grid:
        if not stable(float(u)):
            if prev is None and min_airspeed is None:
                bad = float(u)
                for _ in range(60):
                    if stable(0.5 * bad):
                        return _bisect(stable, 0.5 * bad, bad, tol)
                    bad *= 0.5
            if prev is None:
                return float(u)
            return _bisect(stable, prev, float(u), tol)
        prev = float(u)
    return None


def closed_loop_spectral_radius(ss: NamedStateSpace, design: LQGDesign) -> float:
    """Spectral radius of the discrete closed loop of ``ss`` (plant at some airspeed) with ``design``."""
    cols = ss.input_index(design.actuators)
    rows = ss.output_index(design.sensors)
    Phi_p, Gam_p = zoh(ss.A, ss.B[:, cols], design.dt_s)
    Acl = closed_loop_matrix(Phi_p, Gam_p, ss.C[rows, :], design)
    return float(np.max(np.abs(np.linalg.eigvals(Acl))))


@dataclass(frozen=True)
class StabilityInterval:
    """Airspeeds between which the fixed design keeps the closed loop stable (``upper`` None: up to limit)."""

    lower: float | None
    upper: float | None
    search_limit: float
    design_stable: bool


def closed_loop_flutter(model: AeroelasticModel, design: LQGDesign, *, max_airspeed: float,
                        min_airspeed: float | None = None, n_grid: int = 40,
                        tol: float | None = None) -> StabilityInterval:
    """Stable airspeed interval around the design airspeed for the fixed design (see module docstring)."""
    tol = _speed_tol(model, tol)
    ud = design.airspeed_m_s
    sp = design.stopper_position

    def stable(u: float) -> bool:
        return closed_loop_spectral_radius(model.state_space(u, stopper_position=sp), design) < 1.0

    if not stable(ud):
        return StabilityInterval(None, None, max_airspeed, False)
    upper: float | None = None
    prev = ud
    for u in np.linspace(ud, max_airspeed, n_grid)[1:]:
        if not stable(float(u)):
            upper = _bisect(stable, prev, float(u), tol)
            break
        prev = float(u)
    lo_lim = 0.1 * ud if min_airspeed is None else min_airspeed
    lower: float | None = None
    prev = ud
    for u in np.linspace(ud, lo_lim, max(n_grid // 2, 2))[1:]:
        if not stable(float(u)):
            lower = _bisect(stable, prev, float(u), tol)
            break
        prev = float(u)
    return StabilityInterval(lower, upper, max_airspeed, True)


@dataclass(frozen=True)
class GustResponse:
    """Open- and closed-loop RMS of ``output`` under the gust at ``airspeed_m_s``, and the RMS commands."""

    airspeed_m_s: float
    output: str
    rms_open_loop: float
    rms_closed_loop: float
    reduction_db: float
    rms_command: dict[str, float]
    command_limit: dict[str, float]
    peak_reduction_db: float = math.nan

    @property
    def within_limits(self) -> bool:
        return all(self.rms_command[a] <= self.command_limit[a] for a in self.rms_command)


def gust_response(model: AeroelasticModel | NamedStateSpace, design: LQGDesign, airspeed_m_s: float, *,
                  output: str | None = None, gust_rms: float | None = None) -> GustResponse:
    """Gust-response RMS reduction of the fixed design at ``airspeed_m_s`` (open loop stable there)."""
    if isinstance(model, NamedStateSpace):
        ss = model
    else:
        ss = model.state_space(airspeed_m_s, stopper_position=design.stopper_position)
    out = output or performance_outputs(ss)[0]
    cz = ss.C[ss.output_index([out])[0], :]
    g = ss.G[:, [ss.disturbance_names.index("gust_aoa")]]
    w_gust = gust_intensity(ss, design.params.gust_rms_rad if gust_rms is None else gust_rms)
    dt = design.dt_s
    Qd = discrete_noise(ss.A, g, [[w_gust]], dt)
    cols = ss.input_index(design.actuators)
    rows = ss.output_index(design.sensors)
    Phi_p, Gam_p = zoh(ss.A, ss.B[:, cols], dt)
    X_ol = dlyap(Phi_p, Qd, what=f"open loop at {airspeed_m_s:g}")
    rms_ol = math.sqrt(max(float(cz @ X_ol @ cz), 0.0))
    Cp = ss.C[rows, :]
    Acl = closed_loop_matrix(Phi_p, Gam_p, Cp, design)
    n = ss.A.shape[0]
    M = design.M[-1]
    F = design.Phi - design.Gamma @ design.K
    KM = design.K @ M
    Bv = np.vstack([-Gam_p @ KM, F @ M])
    Wcl = np.zeros((2 * n, 2 * n))
    Wcl[:n, :n] = Qd
    Wcl += Bv @ design.V @ Bv.T
    X = dlyap(Acl, Wcl, what=f"closed loop at {airspeed_m_s:g}")
    rms_cl = math.sqrt(max(float(cz @ X[:n, :n] @ cz), 0.0))
    I_MC = np.eye(n) - M @ design.C
    Cu = np.hstack([-KM @ Cp, -design.K @ I_MC])
    Su = Cu @ X @ Cu.T + KM @ design.V @ KM.T
    rms_u = np.sqrt(np.maximum(np.diag(Su), 0.0))
    # peak of the gust -> output frequency response (noise free), open vs closed loop
    Gw = zoh(ss.A, g, dt)[1]
    ev = np.abs(np.linalg.eigvals(ss.A))
    ev = ev[ev > 0]
    w_lo = max(float(ev.min()) / 3.0, 1e-3) if ev.size else 1e-2
    w_hi = min(float(ev.max()) * 1.5 if ev.size else 1.0, 0.95 * math.pi / dt)
    w_hi = max(w_hi, 2 * w_lo)
    omegas = np.logspace(math.log10(w_lo), math.log10(w_hi), 600)
    Bcl = np.vstack([Gw, np.zeros_like(Gw)])
    ccl = np.concatenate([cz, np.zeros(n)])

    def peak(Am: FloatArray, Bm: FloatArray, cm: FloatArray) -> float:
        eye = np.eye(Am.shape[0])
        return max(abs(complex(cm @ np.linalg.solve(np.exp(1j * w * dt) * eye - Am, Bm)[:, 0]))
                   for w in omegas)

    if not rms_ol > 0:  # a gust so small that its variance underflows (1e-160 deg): no reduction to give
        sigma = design.params.gust_rms_rad if gust_rms is None else gust_rms
        raise DesignError(f"gust response: the open-loop RMS of {out} is zero (gust RMS {sigma!r} rad)")
    peak_db = 20.0 * math.log10(peak(Phi_p, Gw, cz) / peak(Acl, Bcl, ccl))
    if rms_cl <= 0:
        raise DesignError(f"gust response: closed-loop RMS of {out} is zero")
    return GustResponse(
        airspeed_m_s=float(airspeed_m_s), output=out, rms_open_loop=rms_ol, rms_closed_loop=rms_cl,
        reduction_db=20.0 * math.log10(rms_ol / rms_cl),
        rms_command={a: float(v) for a, v in zip(design.actuators, rms_u, strict=True)},
        command_limit={a: float(v) for a, v in zip(design.actuators, design.u_limit, strict=True)},
        peak_reduction_db=peak_db)


def design_figures(model: AeroelasticModel, design: LQGDesign, *, gust_airspeed_m_s: float | None = None,
                   max_airspeed_m_s: float | None = None, tol: float | None = None) -> dict[str, object]:
    """The user-facing figures of one fixed design as a JSON-able dict (used by ``wingtunnel design``).

    ``gust_airspeed_m_s`` defaults to the design airspeed when it is below the open-loop flutter speed,
    else 90 % of it. The flutter searches run up to ``max_airspeed_m_s`` (default 3x the design airspeed).
    """
    ud, sp = design.airspeed_m_s, design.stopper_position
    u_hi = 3.0 * ud if max_airspeed_m_s is None else float(max_airspeed_m_s)
    uf = open_loop_flutter_speed(model, stopper_position=sp, max_airspeed=u_hi, tol=tol)
    iv = closed_loop_flutter(model, design, max_airspeed=u_hi, tol=tol)
    if gust_airspeed_m_s is None:
        ug = ud if (uf is None or ud < uf) else 0.9 * uf
    else:
        ug = float(gust_airspeed_m_s)
    out: dict[str, object] = {
        "closed_loop_stable": iv.design_stable,
        "open_loop_flutter_speed_m_s": uf,
        "closed_loop_flutter_speed_m_s": iv.upper,
        "closed_loop_stable_from_m_s": iv.lower,
        "flutter_search_limit_m_s": u_hi,
        "flutter_speed_increase_percent": (None if uf is None or iv.upper is None
                                           else 100.0 * (iv.upper / uf - 1.0)),
        "gust_airspeed_m_s": ug,
    }
    try:
        g = gust_response(model, design, ug)
    except DesignError as exc:
        out.update({"gust_rms_reduction_db": None, "gust_error": str(exc), "rms_command": {}})
        return out
    out.update({
        "gust_output": g.output, "gust_rms_open_loop": g.rms_open_loop,
        "gust_rms_closed_loop": g.rms_closed_loop, "gust_rms_reduction_db": g.reduction_db,
        "gust_peak_reduction_db": g.peak_reduction_db,
        "rms_command": g.rms_command, "command_limit": g.command_limit,
        "rms_command_within_limits": g.within_limits,
    })
    return out
