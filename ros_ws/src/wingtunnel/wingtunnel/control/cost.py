"""Thesis-style cost analysis (sec. 2.3, 5.5): state cost versus control cost over a rho sweep.

For every rho a continuous LQR design ``u = -K x`` (or ``u = -K xh`` with a Kalman-Bucy filter for LQG) is
closed around the plant driven by the gust (white, intensity ``W = sigma^2``) and the steady-state covariance
``X`` of the closed loop is found from the Lyapunov equation. Then::

    state cost   = E[z'z]            = trace(Q X_xx)                 (actual states)
    control cost = E[u' R0 u]        = trace(R0 K X_hat K')          (commanded controls)

with ``Q = Cz'Cz`` (normalised performance outputs) and ``R0 = diag(1/u_max^2)`` - the weights of the LQ cost
functional without rho, so both costs are in "fractions of maximum squared". For LQG the measurement noise is
``noise_percent`` of each sensor's maximum (sec. 2.3: 1, 5, 25 %) as RMS per sample at ``rate_hz``, i.e. the
continuous intensity ``V = sigma_v^2 / rate_hz``; the filter's process noise is the gust alone (thesis).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wingtunnel.control.mateqn import lyap
from wingtunnel.control.statefbk import lqr
from wingtunnel.control.stochsys import lqe
from wingtunnel.control.weights import (
    actuator_combinations,
    actuator_maxima,
    check_actuators,
    gust_intensity,
    input_weight,
    sensor_maxima,
    sensor_outputs,
    state_weight,
)
from wingtunnel.errors import DesignError
from wingtunnel.model.statespace import NamedStateSpace

__all__ = ["DEFAULT_RHOS", "CostCurve", "cost_curve", "cost_curves", "cost_point", "open_loop_state_cost"]

FloatArray = NDArray[np.float64]

#: The thesis's sweep, rho = 10^2 ... 10^-8 (figures 2.8, 2.10, 2.12), 4 points per decade.
DEFAULT_RHOS: FloatArray = np.logspace(2, -8, 41)


@dataclass(frozen=True)
class CostCurve:
    """One curve: ``state_cost[i]``, ``control_cost[i]`` at ``rho[i]`` (NaN where the design failed);
    ``error``: why, when no point of the curve is finite (the first failed design's message), else None."""

    actuators: tuple[str, ...]
    rho: FloatArray
    state_cost: FloatArray
    control_cost: FloatArray
    method: str                      # "lqr" or "lqg"
    noise_percent: float | None = None
    sensors: tuple[str, ...] | None = None
    error: str | None = None

    @property
    def label(self) -> str:
        return "+".join(self.actuators)

    def to_json(self) -> dict[str, object]:
        def clean(a: FloatArray) -> list[float | None]:
            return [None if not math.isfinite(v) else float(v) for v in a]
        return {"actuators": list(self.actuators), "method": self.method, "noise_percent": self.noise_percent,
                "sensors": None if self.sensors is None else list(self.sensors), "rho": clean(self.rho),
                "state_cost": clean(self.state_cost), "control_cost": clean(self.control_cost),
                "error": self.error}


def open_loop_state_cost(ss: NamedStateSpace, *, gust_rms: float | None = None) -> float:
    """``trace(Q X)`` of the uncontrolled plant (raises DesignError if it is unstable)."""
    Q, _, _ = state_weight(ss, [ss.input_names[0]])
    g = ss.G[:, [ss.disturbance_names.index("gust_aoa")]]
    w_gust = gust_intensity(ss, gust_rms)
    return float(np.trace(Q @ lyap(ss.A, g @ g.T * w_gust, what="open loop")))


def cost_point(ss: NamedStateSpace, actuators: Sequence[str], rho: float, *, gust_rms: float | None = None,
               noise_percent: float | None = None, sensors: Sequence[str] | None = None,
               rate_hz: float = 500.0) -> tuple[float, float]:
    """State and control cost of one design (LQR if ``noise_percent`` is None, else LQG)."""
    acts = check_actuators(ss, actuators)
    u_max = actuator_maxima(ss, acts)
    Q, N, Rz = state_weight(ss, acts)
    R0 = input_weight(u_max, 1.0)
    B = ss.B[:, ss.input_index(acts)]
    K = lqr(ss.A, B, Q, rho * R0 + Rz, N).K
    g = ss.G[:, [ss.disturbance_names.index("gust_aoa")]]
    W = np.array([[gust_intensity(ss, gust_rms)]])
    if noise_percent is None:
        X = lyap(ss.A - B @ K, g @ W @ g.T, what="LQR closed loop")
        return float(np.trace(Q @ X)), float(np.trace(R0 @ K @ X @ K.T))
    sens = sensor_outputs(ss, sensors)
    C = ss.C[ss.output_index(sens), :]
    sig_v = noise_percent / 100.0 * sensor_maxima(ss, sens)
    V = np.diag(sig_v ** 2 / rate_hz)
    L = lqe(ss.A, g, C, W, V).L
    n = ss.A.shape[0]
    Acl = np.block([[ss.A, -B @ K], [L @ C, ss.A - B @ K - L @ C]])
    Bn = np.block([[g, np.zeros((n, len(sens)))], [np.zeros((n, 1)), L]])
    Wn = np.zeros((1 + len(sens), 1 + len(sens)))
    Wn[0, 0] = W[0, 0]
    Wn[1:, 1:] = V
    X = lyap(Acl, Bn @ Wn @ Bn.T, what="LQG closed loop")
    return float(np.trace(Q @ X[:n, :n])), float(np.trace(R0 @ K @ X[n:, n:] @ K.T))


def cost_curve(ss: NamedStateSpace, actuators: Sequence[str],
               rhos: Sequence[float] | FloatArray = DEFAULT_RHOS, *, gust_rms: float | None = None,
               noise_percent: float | None = None,
               sensors: Sequence[str] | None = None, rate_hz: float = 500.0) -> CostCurve:
    """One cost curve over ``rhos``; points whose design fails its checks are NaN (and when every point
    fails, the curve's ``error`` is the first failure's message)."""
    acts = tuple(check_actuators(ss, actuators))
    if noise_percent is not None:  # user errors first, so that the loop only meets design failures
        sensor_maxima(ss, sensor_outputs(ss, sensors))
        if not (math.isfinite(noise_percent) and noise_percent > 0):
            raise DesignError(f"noise_percent: expected a number > 0, got {noise_percent!r}")
    gust_intensity(ss, gust_rms)  # validates gust_rms before the loop
    r = np.asarray(rhos, dtype=float)
    if not np.all(np.isfinite(r) & (r > 0)):
        raise DesignError("rho: expected numbers > 0")
    sc, cc = np.full(r.size, np.nan), np.full(r.size, np.nan)
    first_error: str | None = None
    for i, rho in enumerate(r):
        try:
            sc[i], cc[i] = cost_point(ss, acts, float(rho), gust_rms=gust_rms, noise_percent=noise_percent,
                                      sensors=sensors, rate_hz=rate_hz)
        except (DesignError, np.linalg.LinAlgError) as exc:  # this rho fails its checks: NaN
            if first_error is None:
                first_error = f"rho {rho:g}: {exc}"
    finite = bool(np.any(np.isfinite(sc) & np.isfinite(cc)))
    return CostCurve(actuators=acts, rho=r, state_cost=sc, control_cost=cc,
                     method="lqr" if noise_percent is None else "lqg", noise_percent=noise_percent,
                     sensors=None if noise_percent is None else tuple(sensor_outputs(ss, sensors)),
                     error=None if finite else first_error or "no finite cost at any rho")


def cost_curves(ss: NamedStateSpace, actuators: Sequence[str] | None = None,
                rhos: Sequence[float] | FloatArray = DEFAULT_RHOS, **kw: object) -> list[CostCurve]:
    """Curves for every combination of ``actuators`` (default: all the model's inputs)."""
    acts = list(ss.input_names if actuators is None else check_actuators(ss, actuators))
    return [cost_curve(ss, c, rhos, **kw) for c in actuator_combinations(acts)]  # type: ignore[arg-type]
