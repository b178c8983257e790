"""Predicted vibration suppression: the RMS (and PSD) a session measures, from the loop the simulator runs.

One measure for design and session (issue 14). The prediction is the **exact second-order statistics of the
sampled-data loop** the plant simulator and the controller node make, not a continuous-time idealisation:

* the plant advances by exact zero-order-hold steps of ``plant_dt_s`` (0.5 ms; :mod:`wingtunnel.sim.zoh`);
* the white gust is an independent Gaussian sample of RMS ``gust_rms_rad`` held for ``1 / (2 B)`` (10 ms, 20
  plant steps; :mod:`wingtunnel.model.disturbance`) — not white noise of intensity ``W``;
* each laser reading is the true displacement plus Gaussian noise ``noise_std_m`` and a quantisation of
  ``resolution_m`` (variance ``res^2 / 12``), one reading per ``sensor_period_s`` (1 ms);
* the controller samples the newest readings every ``1 / rate_hz`` (2 ms), its command is applied from that
  instant and held (zero transport delay: the lockstep session's timing), with the compensator's linear
  equations (saturation and rate limits are not modelled: a session reports how often it hit them).

The loop is then a linear **periodic** system on the plant step, of period ``N = lcm(gust hold, controller
period, sensor period)`` steps, with state ``[x; g; xb; u]`` (plant state, held gust, compensator prior,
held command). Its periodic steady-state covariance (``P_{k+1} = F_k P_k F_k' + Q_k``, solved on the
one-period map with a discrete Lyapunov equation, then propagated over the period) gives the time-averaged
variance of every output: exactly what a long session's RMS converges to. The PSD of an output is the
Fourier transform of its time-averaged autocorrelation at the sensor instants (computed by propagating the
same maps; :func:`output_psd`).

Quantities (the session's ``suppression`` block reports the same ones, measured):

* ``laser_rms_m``: each laser as published (displacement = range - middle of range; noise included);
* ``tip_rms_m``: the plant's tip-displacement figure: true (noise-free) displacement, mean square over every
  plant step and over the tip sensors, then the root;
* ``output_rms``: noise-free RMS of every model output, ``perf_mode1`` / ``perf_mode2`` (modal amplitudes,
  m) included;
* ``command_rms`` and ``command_rate_rms_per_s`` (RMS of ``(u_k - u_{k-1}) / T``): what the saturation and
  rate limits see.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wingtunnel.control.design import LQGDesign
from wingtunnel.control.discretize import zoh
from wingtunnel.control.mateqn import dlyap
from wingtunnel.errors import DesignError
from wingtunnel.model.disturbance import DEFAULT_GUST_BANDWIDTH_HZ, white_gust_hold_s
from wingtunnel.model.statespace import NamedStateSpace

__all__ = [
    "Prediction",
    "Sampling",
    "loop_statistics",
    "output_psd",
    "plant_state_space",
    "predict",
    "predicted_pair",
    "reduction_db",
    "rms_tolerance_db",
]

FloatArray = NDArray[np.float64]

#: The laser defaults of the simulator (:class:`wingtunnel.sim.sensors.LaserSpec`).
SIM_LASER_NOISE_M = 10e-6
SIM_LASER_RESOLUTION_M = 1e-6


@dataclass(frozen=True)
class Sampling:
    """How the simulator samples and disturbs the loop (defaults: the plant node's defaults).

    Parameters
    ----------
    gust_rms_rad
        RMS of the held white gust angle of attack (0.1 deg).
    gust_bandwidth_hz
        The gust is held ``1 / (2 B)`` per sample.
    plant_dt_s, sensor_period_s
        Plant integration step and laser sample period (a multiple of it).
    laser_noise_m, laser_resolution_m
        Noise RMS and quantisation step per laser (a number for all, or per laser name without ``laser_``).
    controller_phase_steps
        Plant steps from a gust-hold boundary to a controller instant (the time-averaged RMS hardly depends
        on it).
    """

    gust_rms_rad: float = math.radians(0.1)
    gust_bandwidth_hz: float = DEFAULT_GUST_BANDWIDTH_HZ
    plant_dt_s: float = 5e-4
    sensor_period_s: float = 1e-3
    laser_noise_m: float | Mapping[str, float] = SIM_LASER_NOISE_M
    laser_resolution_m: float | Mapping[str, float] = SIM_LASER_RESOLUTION_M
    controller_phase_steps: int = 0

    def steps(self, rate_hz: float | None) -> tuple[int, int, int]:
        """(gust hold, sensor period, controller period) in plant steps; the period must be whole steps."""
        dt = self.plant_dt_s
        if not (math.isfinite(dt) and dt > 0):
            raise DesignError(f"sampling.plant_dt_s: expected a number > 0, got {dt!r}")
        hold = max(1, round(white_gust_hold_s(self.gust_bandwidth_hz) / dt))
        ns = _whole(self.sensor_period_s / dt, "sampling.sensor_period_s", "the plant step")
        nc = ns if rate_hz is None else _whole(1.0 / (rate_hz * dt), "controller period", "the plant step")
        if nc % ns:
            raise DesignError(
                f"controller period ({nc} plant steps) is not a multiple of the sensor period ({ns})"
            )
        return hold, ns, nc

    def noise_var(self, laser: str) -> float:
        """Variance of one reading's error: noise plus quantisation (``res^2 / 12``)."""

        def pick(v: float | Mapping[str, float], default: float) -> float:
            return float(v.get(laser, default)) if isinstance(v, Mapping) else float(v)

        s = pick(self.laser_noise_m, SIM_LASER_NOISE_M)
        r = pick(self.laser_resolution_m, SIM_LASER_RESOLUTION_M)
        return s * s + r * r / 12.0


def _whole(x: float, what: str, of: str) -> int:
    k = round(x)
    if k < 1 or abs(x - k) > 1e-6 * max(1.0, x):
        raise DesignError(f"{what}: expected a whole number of {of}s, got {x:g}")
    return k


@dataclass(frozen=True)
class Prediction:
    """Predicted time-averaged RMS of one loop (open loop when ``actuators`` is empty)."""

    airspeed_m_s: float
    closed_loop: bool
    laser_rms_m: dict[str, float]
    tip_rms_m: float
    output_rms: dict[str, float]
    command_rms: dict[str, float] = field(default_factory=dict)
    command_rate_rms_per_s: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "airspeed_m_s": self.airspeed_m_s,
            "closed_loop": self.closed_loop,
            "laser_rms_m": dict(self.laser_rms_m),
            "tip_rms_m": self.tip_rms_m,
            "mode1_rms": self.output_rms.get("perf_mode1"),
            "output_rms": dict(self.output_rms),
            "command_rms": dict(self.command_rms),
            "command_rate_rms_per_s": dict(self.command_rate_rms_per_s),
        }


def reduction_db(open_rms: float | None, closed_rms: float | None) -> float | None:
    """``20 log10(open / closed)`` (None when either is missing or not positive)."""
    if open_rms is None or closed_rms is None or not (open_rms > 0 and closed_rms > 0):
        return None
    return 20.0 * math.log10(open_rms / closed_rms)


@dataclass
class _Loop:
    """The periodic system: per-step maps ``F[k]``, noise covariances ``Q[k]``, and the output rows."""

    F: list[FloatArray]
    Q: list[FloatArray]
    ns: int
    nc: int
    Cy: FloatArray  # all model outputs on the augmented state (noise-free)
    output_names: list[str]
    u_slice: slice
    ctl_steps: list[int]
    du_rows: FloatArray | None  # u_new - u_old on the augmented state before a controller instant
    du_noise: FloatArray | None


def _build_loop(ss: NamedStateSpace, sampling: Sampling, design: LQGDesign | None) -> _Loop:
    rate = None if design is None else float(design.rate_hz)
    hold, ns, nc = sampling.steps(rate)
    n = ss.A.shape[0]
    if "gust_aoa" not in ss.disturbance_names:
        raise DesignError("prediction: the model has no gust_aoa disturbance")
    g_col = ss.G[:, [ss.disturbance_names.index("gust_aoa")]]
    acts = [] if design is None else list(design.actuators)
    cols = ss.input_index(acts) if acts else []
    Bsel = ss.B[:, cols] if acts else np.zeros((n, 0))
    Ad, BG = zoh(ss.A, np.hstack([Bsel, g_col]), sampling.plant_dt_s)
    m = len(acts)
    Bd, Gd = BG[:, :m], BG[:, m:]
    nc_x = 0 if design is None else design.Phi.shape[0]
    dim = n + 1 + nc_x + m
    ix, ig = slice(0, n), n
    ixb, iu = slice(n + 1, n + 1 + nc_x), slice(n + 1 + nc_x, dim)
    period = math.lcm(hold, nc, ns)
    # plant step: x <- Ad x + Bd u + Gd g
    Fp = np.eye(dim)
    Fp[ix, ix] = Ad
    Fp[ix, iu] = Bd
    Fp[ix, ig] = Gd[:, 0]
    # gust resample: g <- new sample
    Fg = np.eye(dim)
    Fg[ig, ig] = 0.0
    Qg = np.zeros((dim, dim))
    Qg[ig, ig] = sampling.gust_rms_rad**2
    Fc = Ec = Vs = np.zeros((0, 0))  # the controller's map, with a design
    du_rows = du_noise = None
    if design is not None:
        rows = ss.output_index([s if s.startswith("laser_") else f"laser_{s}" for s in design.sensors])
        Cs = ss.C[rows, :]
        Mfull = design.M[-1]
        I_MC = np.eye(nc_x) - Mfull @ design.C
        Fcl = design.Phi - design.Gamma @ design.K
        # xh = (I - M C) xb + M Cs x + M v ; xb <- (Phi - Gamma K) xh ; u <- -K xh
        Fc = np.eye(dim)
        Fc[ixb, :] = 0.0
        Fc[iu, :] = 0.0
        Fc[ixb, ix] = Fcl @ Mfull @ Cs
        Fc[ixb, ixb] = Fcl @ I_MC
        Fc[iu, ix] = -design.K @ Mfull @ Cs
        Fc[iu, ixb] = -design.K @ I_MC
        Ec = np.zeros((dim, len(rows)))
        Ec[ixb, :] = Fcl @ Mfull
        Ec[iu, :] = -design.K @ Mfull
        names = [ss.output_names[r][len("laser_") :] for r in rows]
        Vs = np.diag([sampling.noise_var(s) for s in names])
        du_rows = Fc[iu, :].copy()
        du_rows[:, iu] -= np.eye(m)
        du_noise = Ec[iu, :].copy()
    F: list[FloatArray] = []
    Q: list[FloatArray] = []
    ctl_steps = []
    for k in range(period):
        Fk = np.eye(dim)
        Qk = np.zeros((dim, dim))
        if k % hold == 0:
            Fk = Fg @ Fk
            Qk = Fg @ Qk @ Fg.T + Qg
        if design is not None and (k - sampling.controller_phase_steps) % nc == 0:
            ctl_steps.append(k)
            Qk = Fc @ Qk @ Fc.T + Ec @ Vs @ Ec.T
            Fk = Fc @ Fk
        Qk = Fp @ Qk @ Fp.T
        Fk = Fp @ Fk
        F.append(Fk)
        Q.append(0.5 * (Qk + Qk.T))
    Cy = np.zeros((ss.C.shape[0], dim))
    Cy[:, ix] = ss.C
    if ss.H is not None and ss.H.shape[1]:
        Cy[:, ig] = ss.H[:, ss.disturbance_names.index("gust_aoa")]
    return _Loop(
        F=F,
        Q=Q,
        ns=ns,
        nc=nc,
        Cy=Cy,
        output_names=list(ss.output_names),
        u_slice=iu,
        ctl_steps=ctl_steps,
        du_rows=du_rows,
        du_noise=None if du_noise is None else du_noise @ Vs @ du_noise.T,
    )


def _periodic_covariances(loop: _Loop, what: str) -> list[FloatArray]:
    """``P_k`` (covariance of the augmented state at plant step ``k`` of the period, before that step)."""
    dim = loop.F[0].shape[0]
    Phi = np.eye(dim)
    S = np.zeros((dim, dim))
    for Fk, Qk in zip(loop.F, loop.Q, strict=True):
        Phi = Fk @ Phi
        S = Fk @ S @ Fk.T + Qk
    P0 = dlyap(Phi, 0.5 * (S + S.T), what=what)
    Ps = [P0]
    for Fk, Qk in zip(loop.F[:-1], loop.Q[:-1], strict=True):
        P = Fk @ Ps[-1] @ Fk.T + Qk
        Ps.append(0.5 * (P + P.T))
    return Ps


def loop_statistics(
    ss: NamedStateSpace,
    sampling: Sampling,
    design: LQGDesign | None = None,
    *,
    tip_sensors: Sequence[str] | None = None,
) -> Prediction:
    """Predicted time-averaged RMS of the loop (``design`` None: open loop) at the model's condition.

    Raises
    ------
    DesignError
        The loop is unstable there (no steady state), or the sampling is inconsistent.
    """
    loop = _build_loop(ss, sampling, design)
    v = float(ss.airspeed_m_s)
    Ps = _periodic_covariances(loop, "closed loop" if design is not None else "open loop")
    Cy = loop.Cy
    var_all = np.mean([np.einsum("ij,jk,ik->i", Cy, P, Cy) for P in Ps], axis=0)
    var_samples = np.mean(
        [np.einsum("ij,jk,ik->i", Cy, P, Cy) for k, P in enumerate(Ps) if k % loop.ns == 0], axis=0
    )
    names = loop.output_names
    lasers = [nm for nm in names if nm.startswith("laser_")]
    laser_rms = {
        nm[len("laser_") :]: math.sqrt(
            max(float(var_samples[names.index(nm)]), 0.0) + sampling.noise_var(nm[len("laser_") :])
        )
        for nm in lasers
    }
    tips = (
        list(tip_sensors)
        if tip_sensors
        else [nm[len("laser_") :] for nm in lasers if nm.startswith("laser_tip")]
    )
    tips = tips or [nm[len("laser_") :] for nm in lasers]
    tip_var = float(np.mean([var_all[names.index(f"laser_{t}")] for t in tips])) if tips else math.nan
    out_rms = {nm: math.sqrt(max(float(var_all[i]), 0.0)) for i, nm in enumerate(names)}
    cmd: dict[str, float] = {}
    cmd_rate: dict[str, float] = {}
    if design is not None:
        iu = loop.u_slice
        var_u = np.mean([np.diag(P[iu, iu]) for P in Ps], axis=0)
        dt_c = loop.nc * sampling.plant_dt_s
        assert loop.du_rows is not None and loop.du_noise is not None
        var_du = np.mean(
            [np.diag(loop.du_rows @ Ps[k] @ loop.du_rows.T + loop.du_noise) for k in loop.ctl_steps], axis=0
        )
        cmd = {a: math.sqrt(max(float(x), 0.0)) for a, x in zip(design.actuators, var_u, strict=True)}
        cmd_rate = {
            a: math.sqrt(max(float(x), 0.0)) / dt_c for a, x in zip(design.actuators, var_du, strict=True)
        }
    return Prediction(
        airspeed_m_s=v,
        closed_loop=design is not None,
        laser_rms_m=laser_rms,
        tip_rms_m=math.sqrt(max(tip_var, 0.0)),
        output_rms=out_rms,
        command_rms=cmd,
        command_rate_rms_per_s=cmd_rate,
    )


def predict(
    model: Any,
    airspeed_m_s: float,
    sampling: Sampling,
    design: LQGDesign | None = None,
    *,
    stopper_position: float = 0.0,
    airspeed_step_m_s: float = 0.25,
    tip_sensors: Sequence[str] | None = None,
) -> Prediction:
    """:func:`loop_statistics` of ``model`` at ``airspeed_m_s`` on the plant's airspeed grid
    (:func:`plant_state_space`)."""
    ss = plant_state_space(model, airspeed_m_s, airspeed_step_m_s, stopper_position=stopper_position)
    p = loop_statistics(ss, sampling, design, tip_sensors=tip_sensors)
    return replace(p, airspeed_m_s=float(airspeed_m_s))


def plant_state_space(model: Any, airspeed_m_s: float, airspeed_step_m_s: float = 0.25, *,
                      stopper_position: float = 0.0) -> NamedStateSpace:
    """The model the simulator integrates at ``airspeed_m_s``: the nearest point of its airspeed grid
    (:func:`wingtunnel.sim.zoh.grid_airspeed_m_s`; a step of 0: the exact airspeed)."""
    from wingtunnel.sim.zoh import grid_airspeed_m_s

    v = float(airspeed_m_s)
    v_grid = grid_airspeed_m_s(v, airspeed_step_m_s) if airspeed_step_m_s > 0 else v
    return model.state_space(v_grid, stopper_position=stopper_position)


def _correlation(
    loop: _Loop,
    Ps: list[FloatArray],
    c_left: FloatArray,
    c_right: FloatArray,
    ns: int,
    sensor_period_s: float,
    max_lag_s: float,
) -> FloatArray:
    """``R(m) = mean_k E[l(k + m) r(k)]`` for ``m >= 0`` sensor samples, averaged over the period's sensor
    instants, until it has decayed below 1e-9 of its start (at most ``max_lag_s``)."""
    N = len(loop.F)
    K = N // ns  # sensor instants per period
    dim = loop.F[0].shape[0]
    # T[a]: map over one sensor period from sensor phase a (cyclic); Phi[b]: one whole period from phase b
    T = []
    for a in range(K):
        Ta = np.eye(dim)
        for k in range(a * ns, (a + 1) * ns):
            Ta = loop.F[k] @ Ta
        T.append(Ta)
    Phi = []
    for b in range(K):
        Pb = np.eye(dim)
        for i in range(K):
            Pb = T[(b + i) % K] @ Pb
        Phi.append(Pb)
    # v[a, r] = T(a -> a + r) P_a c_r' sits at phase b = (a + r) mod K;
    # R(j K + r) = mean_a c_l Phi_b^j v[a, r]
    groups: list[list[tuple[int, FloatArray]]] = [[] for _ in range(K)]
    for a in range(K):
        v = Ps[a * ns] @ c_right
        for r in range(K):
            groups[(a + r) % K].append((r, v))
            v = T[(a + r) % K] @ v
    Wb = [np.stack([v for _, v in g], axis=1) for g in groups]
    rb = [np.array([r for r, _ in g]) for g in groups]
    n_periods = int(max_lag_s / (K * sensor_period_s)) + 1
    R = np.zeros(n_periods * K)
    scale = 0.0
    last = R.size
    for j in range(n_periods):
        acc = np.zeros(K)
        for b in range(K):
            np.add.at(acc, rb[b], c_left @ Wb[b])
            Wb[b] = Phi[b] @ Wb[b]
        R[j * K : (j + 1) * K] = acc / K
        scale = max(scale, float(np.max(np.abs(acc))))
        if j > 10 and np.max(np.abs(acc)) < 1e-9 * scale:
            last = (j + 1) * K
            break
    return R[:last]


def output_psd(
    ss: NamedStateSpace,
    sampling: Sampling,
    design: LQGDesign | None,
    output: str,
    freqs_hz: Sequence[float],
    *,
    with_noise: bool = True,
    max_lag_s: float = 20.0,
) -> FloatArray:
    """One-sided PSD [unit^2/Hz] of ``output`` sampled at the sensor instants, time-averaged over the period.

    The Fourier transform of the averaged autocorrelation ``R(m) = mean_k E[y(k + m) y(k)]`` (sensor
    samples), propagated by the loop's own maps until it has decayed. ``with_noise`` adds the reading noise
    of a ``laser_*`` output (white at the sensor rate), as the published data has it.
    """
    loop = _build_loop(ss, sampling, design)
    Ps = _periodic_covariances(loop, "loop")
    c = loop.Cy[loop.output_names.index(output)]
    R = _correlation(loop, Ps, c, c, loop.ns, sampling.sensor_period_s, max_lag_s)
    Ts = sampling.sensor_period_s
    f = np.asarray(freqs_hz, dtype=float)
    m = np.arange(1, R.size)
    S = 2.0 * Ts * (R[0] + 2.0 * np.cos(2.0 * math.pi * np.outer(f, m) * Ts) @ R[1:])
    if with_noise and output.startswith("laser_"):
        S = S + 2.0 * Ts * sampling.noise_var(output[len("laser_") :])
    return np.asarray(np.maximum(S, 0.0))


def rms_tolerance_db(
    ss: NamedStateSpace,
    sampling: Sampling,
    design: LQGDesign | None,
    outputs: Sequence[str],
    record_s: float,
    *,
    sigmas: float = 3.0,
    max_lag_s: float = 20.0,
) -> float:
    """Statistical tolerance [dB] of a measured RMS over a record of ``record_s``: ``sigmas`` standard
    deviations of ``20 log10`` of the RMS estimate.

    The measured quantity is the root of the time-averaged mean square over ``outputs`` (one output: its RMS;
    the tip figure: the mean over the tip lasers). For a Gaussian process the variance of the time average
    of ``q = mean_i y_i^2`` over ``T`` is ``(2 / T) mean_ij int R_ij(tau)^2 dtau`` (Isserlis), with the
    cross-correlations ``R_ij`` of the loop (:func:`_correlation`). Record length and response bandwidth set
    it: a lightly damped mode (narrow band) needs a long record.
    """
    if not record_s > 0:
        raise DesignError(f"record_s: expected a number > 0, got {record_s!r}")
    loop = _build_loop(ss, sampling, design)
    Ps = _periodic_covariances(loop, "loop")
    missing = [o for o in outputs if o not in loop.output_names]
    if missing or not outputs:
        what = missing[0] if missing else "(none given)"
        raise DesignError(f"rms tolerance: the model has no output {what!r}")
    cs = [loop.Cy[loop.output_names.index(o)] for o in outputs]
    Ts = sampling.sensor_period_s
    var_mean = float(np.mean([np.mean([c @ P @ c for c in cs]) for P in Ps]))
    acc = 0.0
    for i, ci in enumerate(cs):
        for j in range(i, len(cs)):  # int R_ij^2 over all lags equals int R_ji^2: each pair once
            cj = cs[j]
            Rij = _correlation(loop, Ps, ci, cj, loop.ns, Ts, max_lag_s)
            Rji = Rij if i == j else _correlation(loop, Ps, cj, ci, loop.ns, Ts, max_lag_s)
            both = Ts * (Rij[0] ** 2 + float(np.sum(Rij[1:] ** 2)) + float(np.sum(Rji[1:] ** 2)))
            acc += both if i == j else 2.0 * both
    var_q = 2.0 / record_s * acc / len(cs) ** 2
    rel_ms = math.sqrt(var_q) / var_mean  # relative std of the mean square
    return float(sigmas * 20.0 / math.log(10.0) * 0.5 * rel_ms)


def predicted_pair(
    model: Any,
    airspeed_m_s: float,
    sampling: Sampling,
    design: LQGDesign | None,
    *,
    stopper_position: float = 0.0,
    airspeed_step_m_s: float = 0.25,
    tip_sensors: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Open- and closed-loop predictions side by side, as JSON (``design --json`` and the session use it).

    ``open_loop`` / ``closed_loop`` are :meth:`Prediction.as_dict` or None with the reason in
    ``open_loop_error`` / ``closed_loop_error`` (e.g. no steady state above the flutter speed);
    ``tip_reduction_db``, ``mode1_reduction_db`` and ``laser_reduction_db`` compare the two.
    """
    out: dict[str, Any] = {
        "airspeed_m_s": float(airspeed_m_s),
        "sampling": {
            "gust_rms_rad": sampling.gust_rms_rad,
            "gust_bandwidth_hz": sampling.gust_bandwidth_hz,
            "plant_dt_s": sampling.plant_dt_s,
            "sensor_period_s": sampling.sensor_period_s,
            "laser_noise_m": sampling.laser_noise_m,
            "laser_resolution_m": sampling.laser_resolution_m,
        },
    }
    preds: dict[str, Prediction | None] = {}
    for key, d in (("open_loop", None), ("closed_loop", design)):
        if key == "closed_loop" and design is None:
            preds[key] = None
            out[key] = None
            continue
        try:
            preds[key] = predict(
                model,
                airspeed_m_s,
                sampling,
                d,
                stopper_position=stopper_position,
                airspeed_step_m_s=airspeed_step_m_s,
                tip_sensors=tip_sensors,
            )
            out[key] = preds[key].as_dict()  # type: ignore[union-attr]
        except DesignError as exc:
            preds[key] = None
            out[key] = None
            out[f"{key}_error"] = str(exc)
    po, pc = preds["open_loop"], preds["closed_loop"]
    out["tip_reduction_db"] = reduction_db(po.tip_rms_m if po else None, pc.tip_rms_m if pc else None)
    out["mode1_reduction_db"] = reduction_db(
        po.output_rms.get("perf_mode1") if po else None, pc.output_rms.get("perf_mode1") if pc else None
    )
    out["laser_reduction_db"] = (
        {k: reduction_db(v, pc.laser_rms_m.get(k)) for k, v in po.laser_rms_m.items()} if po and pc else None
    )
    return out
