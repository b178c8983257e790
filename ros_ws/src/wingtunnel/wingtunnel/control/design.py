"""One LQG design at one flight condition: discrete LQR + current-estimate Kalman filter at the rate.

Steps (everything at the controller period ``dt = 1/rate_hz``, zero-order hold, with every state the model has
— structure, aerodynamic lags, flap servo):

1. ``Q, N`` from the performance outputs and ``R = rho diag(1/u_max^2)`` (:mod:`wingtunnel.control.weights`),
   turned into the exact sampled-data weights (:func:`~wingtunnel.control.discretize.discrete_cost`);
   discrete LQR gain ``K`` (``u[k] = -K xh[k]``).
2. Process noise ``Qd`` = sampled gust noise (intensity :func:`~wingtunnel.control.weights.gust_intensity`,
   ``sigma^2 / (2 B)`` for a gust of RMS ``sigma`` white to ``B`` = 50 Hz) **plus a model-error term**: white
   noise on every selected actuator input of intensity ``(model_error_fraction * u_max)^2`` [unit^2 s]. It
   stands for actuator-gain and model errors, keeps the filter from trusting the model blindly (the
   loop-transfer-recovery idea of Doyle & Stein: noise at the plant input) and makes the design robust to the
   airspeed mismatch of a gain schedule. Set it to 0 for the thesis's pure-gust filter.
3. Measurement noise ``V = diag(sigma_i^2)`` per sample: ``sensor_noise_rms`` in the output's unit (default
   :data:`~wingtunnel.control.weights.DEFAULT_LASER_NOISE_RMS_M` for laser outputs in metres), or
   ``sensor_noise_percent`` of each sensor's maximum (sec. 2.3).
4. Steady-state a-priori covariance ``P`` (DARE) and gain ``M`` of the full sensor set, and an update gain
   for **every subset** ``S`` of the sensors (columns of missing sensors zero), indexed by the bit mask
   ``sum(2^i for valid sensor i)``: the subset's own steady-state current-estimate gain (its own DARE), so
   that the estimator stays stable however long the other sensors stay missing (the exact one-step gain
   from the full-set prior, ``P C_S' (C_S P C_S' + V_S)^-1``, is optimal for a single dropout but can make
   the estimator unstable when repeated: e.g. a wing tip trailing-edge laser alone). Subsets that cannot
   detect the plant's unstable modes fall back to that one-step gain (``LQGDesign.one_step_subsets``).
5. Check: the discrete closed loop of plant and compensator at the design point must be stable.

For models with a non-dimensional time (typical section, ``meta["time_unit"] == "1/omega_alpha"``) the rate
is per unit of that time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from wingtunnel.control.discretize import check_rate, discrete_cost, discrete_noise, zoh
from wingtunnel.control.statefbk import dlqr, lqr
from wingtunnel.control.stochsys import dlqe_current, update_gain
from wingtunnel.control.weights import (
    DEFAULT_LASER_NOISE_RMS_M,
    DEFAULT_RATE_LIMITS,
    actuator_maxima,
    check_actuators,
    gust_intensity,
    input_weight,
    model_limits,
    sensor_maxima,
    sensor_outputs,
    state_weight,
)
from wingtunnel.errors import DesignError
from wingtunnel.model.base import AeroelasticModel
from wingtunnel.model.statespace import NamedStateSpace

__all__ = ["MAX_SENSORS", "DesignParameters", "LQGDesign", "check_airspeed", "closed_loop_matrix",
           "design_lqg", "design_lqr_continuous", "measurement_noise_rms", "with_rho"]

FloatArray = NDArray[np.float64]

#: Most sensors a compensator takes (2^p update gains are precomputed).
MAX_SENSORS = 8


@dataclass(frozen=True)
class DesignParameters:
    """Everything a design depends on besides the model and the flight condition.

    Parameters
    ----------
    actuators
        Subset of the model's inputs, e.g. ``("piezo_inboard", "flap")``.
    sensors
        Output names (``laser_`` prefix optional); ``None``: every laser output.
    rate_hz
        Controller rate, 100 ... 2000 Hz (default 500).
    rho
        Scalar control weight (thesis eq. 2.10); default 1e-4, a conservative value: with the 0.1 deg gust
        white to 50 Hz wing-baseline's three-actuator design uses about a tenth of the piezo authority there
        (~20 V RMS); the largest-reduction designs within the limits are at 1e-7...1e-6 (docs/control.md).
    gust_rms_rad
        RMS gust angle of attack sigma [rad]; ``None``: the model's default (wing 0.1 deg, typical section
        1 deg). The filter's intensity is :func:`~wingtunnel.control.weights.gust_intensity`.
    sensor_noise_rms
        Measurement noise RMS per sample in the sensors' unit (``None``: see ``sensor_noise_percent``, else
        5e-5 m for lasers).
    sensor_noise_percent
        Measurement noise as percent of each sensor's maximum (used when ``sensor_noise_rms`` is None).
    model_error_fraction
        Model-error process noise on each actuator input, fraction of its maximum (see module docstring).
    actuator_maxima
        Overrides of the R normalisation, per actuator.
    command_limits
        Saturation per actuator (default: the limit the model states, e.g. the wing's flap servo limit,
        else the actuator's maximum: 200 V per piezo bank).
    rate_limits_per_s
        Command slew limit per actuator and second (default: the model's, else
        :data:`~wingtunnel.control.weights.DEFAULT_RATE_LIMITS`).
    performance_weights
        Weight per ``perf_*`` output (default 1 each).
    """

    actuators: tuple[str, ...]
    sensors: tuple[str, ...] | None = None
    rate_hz: float = 500.0
    rho: float = 1e-4
    gust_rms_rad: float | None = None
    sensor_noise_rms: float | None = None
    sensor_noise_percent: float | None = None
    model_error_fraction: float = 0.05
    actuator_maxima: Mapping[str, float] = field(default_factory=dict)
    command_limits: Mapping[str, float] = field(default_factory=dict)
    rate_limits_per_s: Mapping[str, float] = field(default_factory=dict)
    performance_weights: Mapping[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        """Plain JSON-able dict (recorded in gain-schedule headers)."""
        sensors = None if self.sensors is None else list(self.sensors)
        rl = {k: (None if math.isinf(v) else v) for k, v in self.rate_limits_per_s.items()}
        return {"actuators": list(self.actuators), "sensors": sensors,
                "rate_hz": self.rate_hz, "rho": self.rho, "gust_rms_rad": self.gust_rms_rad,
                "sensor_noise_rms": self.sensor_noise_rms, "sensor_noise_percent": self.sensor_noise_percent,
                "model_error_fraction": self.model_error_fraction,
                "actuator_maxima": dict(self.actuator_maxima), "command_limits": dict(self.command_limits),
                "rate_limits_per_s": rl,
                "performance_weights": dict(self.performance_weights)}

    @classmethod
    def from_json(cls, d: Mapping[str, object]) -> DesignParameters:
        """Inverse of :meth:`to_json`."""
        def fmap(key: str) -> dict[str, float]:
            v = d.get(key) or {}
            assert isinstance(v, Mapping)
            return {str(k): (math.inf if x is None else float(x)) for k, x in v.items()}
        sensors = d.get("sensors")
        acts = d["actuators"]
        assert isinstance(acts, list)
        def opt(key: str) -> float | None:
            v = d.get(key)
            return None if v is None else float(v)  # type: ignore[arg-type]
        return cls(actuators=tuple(str(a) for a in acts),
                   sensors=None if sensors is None else tuple(str(s) for s in sensors),  # type: ignore[attr-defined]
                   rate_hz=float(d.get("rate_hz", 500.0)),  # type: ignore[arg-type]
                   rho=float(d.get("rho", 1e-4)),  # type: ignore[arg-type]
                   gust_rms_rad=opt("gust_rms_rad"), sensor_noise_rms=opt("sensor_noise_rms"),
                   sensor_noise_percent=opt("sensor_noise_percent"),
                   model_error_fraction=float(d.get("model_error_fraction", 0.05)),  # type: ignore[arg-type]
                   actuator_maxima=fmap("actuator_maxima"), command_limits=fmap("command_limits"),
                   rate_limits_per_s=fmap("rate_limits_per_s"),
                   performance_weights=fmap("performance_weights"))


@dataclass(frozen=True)
class LQGDesign:
    """A discrete LQG compensator's matrices (all in physical units).

    ``xh = xb + M_S (y - C xb)``, ``u = sat(-K xh)``, ``xb <- Phi xh + Gamma u``.

    Attributes
    ----------
    Phi, Gamma, C
        Compensator model (n, n), (n, m), (p, n).
    K
        Discrete LQR gain (m, n).
    M
        Update gains for every sensor subset, shape (2^p, n, p); ``M[-1]`` is the all-sensor gain.
    P, Z
        A-priori and a-posteriori error covariances (n, n) of the all-sensor filter.
    u_max, u_limit, rate_limit_per_s
        R normalisation, saturation and slew limit per actuator (m,).
    V, Qd
        Measurement noise covariance (p, p) and the filter's process noise (n, n).
    """

    Phi: FloatArray
    Gamma: FloatArray
    C: FloatArray
    K: FloatArray
    M: FloatArray
    P: FloatArray
    Z: FloatArray
    V: FloatArray
    Qd: FloatArray
    u_max: FloatArray
    u_limit: FloatArray
    rate_limit_per_s: FloatArray
    state_names: tuple[str, ...]
    actuators: tuple[str, ...]
    sensors: tuple[str, ...]
    rate_hz: float
    airspeed_m_s: float
    stopper_position: float
    params: DesignParameters
    config_hash: str = ""
    one_step_subsets: tuple[int, ...] = ()

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]


def measurement_noise_rms(ss: NamedStateSpace, sensors: Sequence[str],
                          params: DesignParameters) -> FloatArray:
    """Noise RMS per sample of each sensor output (see :class:`DesignParameters`)."""
    if params.sensor_noise_rms is not None:
        if not (math.isfinite(params.sensor_noise_rms) and params.sensor_noise_rms > 0):
            raise DesignError(f"sensor_noise_rms: expected a number > 0, got {params.sensor_noise_rms!r}")
        return np.full(len(sensors), float(params.sensor_noise_rms))
    if params.sensor_noise_percent is not None:
        pct = float(params.sensor_noise_percent)
        if not (math.isfinite(pct) and pct > 0):
            raise DesignError(f"sensor_noise_percent: expected a number > 0, got {pct!r}")
        return pct / 100.0 * sensor_maxima(ss, sensors)
    units = {s.name: s.unit for s in ss.outputs}
    if all(units[s] == "m" for s in sensors):
        return np.full(len(sensors), DEFAULT_LASER_NOISE_RMS_M)
    return 0.01 * sensor_maxima(ss, sensors)  # 1 % of the maximum (sec. 2.3) for non-dimensional outputs


def _limits(names: Sequence[str], given: Mapping[str, float], default: Mapping[str, float] | FloatArray,
            label: str) -> FloatArray:
    for k in given:
        if k not in names:
            raise DesignError(f"{label}: unknown actuator {k!r}; known: {', '.join(names)}")
    out = []
    for i, a in enumerate(names):
        if a in given:
            v = float(given[a])
        elif isinstance(default, Mapping):
            v = float(default.get(a, math.inf))
        else:
            v = float(default[i])
        if not v > 0:
            raise DesignError(f"{label}.{a}: expected a number > 0, got {v!r}")
        out.append(v)
    return np.array(out)


def design_lqr_continuous(ss: NamedStateSpace, actuators: Sequence[str], rho: float,
                          u_max: FloatArray | None = None,
                          performance_weights: Mapping[str, float] | None = None) -> FloatArray:
    """Continuous LQR gain (m, n) for the thesis's analyses (``u = -K x``)."""
    acts = check_actuators(ss, actuators)
    um = actuator_maxima(ss, acts) if u_max is None else u_max
    Q, N, Rz = state_weight(ss, acts, performance_weights)
    B = ss.B[:, ss.input_index(acts)]
    return lqr(ss.A, B, Q, input_weight(um, rho) + Rz, N).K


def check_airspeed(airspeed_m_s: float, what: str = "airspeed") -> float:
    """``airspeed_m_s`` if it is a number > 0 (a design airspeed), else a DesignError naming ``what``."""
    if not (math.isfinite(airspeed_m_s) and airspeed_m_s > 0):
        raise DesignError(f"{what}: expected a number > 0, got {airspeed_m_s!r} (at zero airspeed the "
                          "aerodynamic lag states are not stabilisable)")
    return float(airspeed_m_s)


def design_lqg(model: AeroelasticModel | NamedStateSpace, airspeed_m_s: float, params: DesignParameters, *,
               stopper_position: float = 0.0) -> LQGDesign:
    """Discrete LQG design at one airspeed (see module docstring).

    Raises
    ------
    DesignError
        One line naming the bad parameter or the failed check.
    """
    rate = check_rate(params.rate_hz)
    dt = 1.0 / rate
    check_airspeed(airspeed_m_s)
    if isinstance(model, NamedStateSpace):
        ss, config_hash = model, str(model.meta.get("config_hash", ""))
    else:
        ss = model.state_space(airspeed_m_s, stopper_position=stopper_position)
        config_hash = model.config_hash
    acts = check_actuators(ss, params.actuators)
    sens = sensor_outputs(ss, params.sensors)
    if len(sens) > MAX_SENSORS:
        raise DesignError(f"sensors: expected at most {MAX_SENSORS}, got {len(sens)}")
    if not (math.isfinite(params.model_error_fraction) and params.model_error_fraction >= 0):
        raise DesignError(
            f"model_error_fraction: expected a number >= 0, got {params.model_error_fraction!r}")
    u_max = actuator_maxima(ss, acts, params.actuator_maxima)
    lim_model, rate_model = model_limits(ss)
    lim_default = np.array([lim_model.get(a, float(u)) for a, u in zip(acts, u_max, strict=True)])
    u_limit = _limits(acts, params.command_limits, lim_default, "command_limits")
    rate_lim = _limits(acts, params.rate_limits_per_s, {**DEFAULT_RATE_LIMITS, **rate_model},
                       "rate_limits_per_s")
    cols = ss.input_index(acts)
    rows = ss.output_index(sens)
    A, B = ss.A, ss.B[:, cols]
    C = ss.C[rows, :]
    if np.any(np.abs(ss.D[np.ix_(rows, cols)]) > 0):
        raise DesignError("sensors: outputs with direct feedthrough from the actuators are not supported")
    # 1. regulator
    Phi, Gamma = zoh(A, B, dt)
    K = _regulator_gain(ss, acts, params, u_max, Phi, Gamma)
    # 2. process noise: gust + model error at the actuator inputs
    g_idx = ss.disturbance_names.index("gust_aoa") if "gust_aoa" in ss.disturbance_names else None
    w_gust = gust_intensity(ss, params.gust_rms_rad)
    Gw_cols = []
    Wdiag = []
    if g_idx is not None:
        Gw_cols.append(ss.G[:, [g_idx]])
        Wdiag.append(w_gust)
    if params.model_error_fraction > 0:
        Gw_cols.append(B)
        Wdiag.extend((params.model_error_fraction * u_max) ** 2)
    if not Gw_cols:
        raise DesignError("Kalman filter: no process noise (no gust_aoa and model_error_fraction = 0)")
    Qd = discrete_noise(A, np.hstack(Gw_cols), np.diag(Wdiag), dt)
    # 3. measurement noise
    sig_v = measurement_noise_rms(ss, sens, params)
    V = np.diag(sig_v ** 2)
    kal = dlqe_current(Phi, C, Qd, V)
    # 4. every sensor subset
    p = len(sens)
    Ms = np.zeros((2 ** p, A.shape[0], p))
    one_step: list[int] = []
    for bits in range(1, 2 ** p):
        idx = [i for i in range(p) if bits >> i & 1]
        if bits == 2 ** p - 1:
            Ms[bits] = kal.M
            continue
        try:   # the subset's own steady-state filter: stable even if the other sensors stay missing
            sub = dlqe_current(Phi, C[idx, :], Qd, V[np.ix_(idx, idx)], method="sda")
            assert sub.M is not None
            Ms[bits][:, idx] = sub.M
        except DesignError:  # subset cannot see the unstable modes: optimal one-step update instead
            Ms[bits][:, idx] = update_gain(kal.P, C[idx, :], V[np.ix_(idx, idx)])
            one_step.append(bits)
    design = LQGDesign(Phi=Phi, Gamma=Gamma, C=C, K=K, M=Ms, P=kal.P, Z=kal.Z, V=V, Qd=Qd, u_max=u_max,
                       u_limit=u_limit, rate_limit_per_s=rate_lim, state_names=tuple(ss.state_names),
                       actuators=tuple(acts), sensors=tuple(sens), rate_hz=rate,
                       airspeed_m_s=float(airspeed_m_s), stopper_position=float(stopper_position),
                       params=params, config_hash=config_hash, one_step_subsets=tuple(one_step))
    # 5. closed-loop check on the design plant
    rad = float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(Phi, Gamma, C, design)))))
    if not rad < 1.0:
        raise DesignError(f"LQG: closed loop at the design point not stable (spectral radius {rad:.6f})")
    return design


def _regulator_gain(ss: NamedStateSpace, acts: Sequence[str], params: DesignParameters, u_max: FloatArray,
                    Phi: FloatArray, Gamma: FloatArray) -> FloatArray:
    """Discrete LQR gain of the sampled-data cost (step 1 of the module docstring)."""
    cols = ss.input_index(acts)
    A, B = ss.A, ss.B[:, cols]
    Q, N, Rz = state_weight(ss, acts, params.performance_weights)
    R = input_weight(u_max, params.rho) + Rz
    Qd_c, Rd, Nd = discrete_cost(A, B, Q, R, N, 1.0 / params.rate_hz)
    return dlqr(Phi, Gamma, Qd_c, Rd, Nd).K


def with_rho(design: LQGDesign, ss: NamedStateSpace, rho: float) -> LQGDesign:
    """The same design with another control weight: only the regulator changes (the Kalman filter does not
    depend on rho), so this costs one Riccati equation instead of a design. ``ss``: the design's condition.

    Raises
    ------
    DesignError
        The Riccati equation fails or the closed loop at the design point is not stable.
    """
    if not (math.isfinite(rho) and rho > 0):
        raise DesignError(f"rho: expected a number > 0, got {rho!r}")
    params = replace(design.params, rho=float(rho))
    K = _regulator_gain(ss, design.actuators, params, design.u_max, design.Phi, design.Gamma)
    out = replace(design, K=K, params=params)
    Acl = closed_loop_matrix(design.Phi, design.Gamma, design.C, out)
    rad = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if not rad < 1.0:
        raise DesignError(f"LQG: closed loop at the design point not stable (spectral radius {rad:.6f})")
    return out


def closed_loop_matrix(Phi_p: FloatArray, Gamma_p: FloatArray, C_p: FloatArray, d: LQGDesign,
                       bits: int | None = None) -> FloatArray:
    """Discrete closed loop of a plant ``(Phi_p, Gamma_p, C_p)`` with the (linear, unsaturated) compensator.

    State ``[x; xb]`` (plant state, compensator prior estimate)::

        u     = -K (I - M C) xb - K M C_p x
        x+    = Phi_p x + Gamma_p u
        xb+   = (Phi - Gamma K) ((I - M C) xb + M C_p x)
    """
    M = d.M[-1] if bits is None else d.M[bits]
    n = d.Phi.shape[0]
    I_MC = np.eye(n) - M @ d.C
    F = d.Phi - d.Gamma @ d.K
    top = np.hstack([Phi_p - Gamma_p @ d.K @ M @ C_p, -Gamma_p @ d.K @ I_MC])
    bot = np.hstack([F @ M @ C_p, F @ I_MC])
    return np.vstack([top, bot])
