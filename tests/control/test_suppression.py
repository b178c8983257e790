"""The predicted suppression (control/suppression.py) against independent computations.

* LTI special case (gust held one plant step, controller at the plant rate): the sampled closed loop is then
  time invariant; its covariance from python-control's ``dlyap`` on the closed loop written independently
  (``design.closed_loop_matrix``, state ``[x; xb]``) must equal the periodic computation.
* Held gust (20 steps), open loop: lifted to the hold period by hand and solved by python-control.
* Parseval: the predicted PSD integrates to the predicted variance.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from wingtunnel.control.design import DesignParameters, closed_loop_matrix, design_lqg
from wingtunnel.control.suppression import Sampling, loop_statistics, output_psd, rms_tolerance_db
from wingtunnel.errors import DesignError

U = 6.0  # below the two-mode plant's flutter speed


def _zoh(A, B, dt):
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def test_lti_case_matches_python_control_closed_loop(plant) -> None:
    dt = 1.0 / 2000.0
    ss = plant.state_space(U)
    d = design_lqg(
        plant,
        U,
        DesignParameters(
            actuators=("piezo_inboard", "piezo_outboard"), rate_hz=2000.0, rho=1e-3, sensor_noise_rms=1e-4
        ),
    )
    sigma, noise = 0.01, 2e-4
    s = Sampling(
        gust_rms_rad=sigma,
        gust_bandwidth_hz=1.0 / (2 * dt),
        plant_dt_s=dt,
        sensor_period_s=dt,
        laser_noise_m=noise,
        laser_resolution_m=0.0,
    )
    pred = loop_statistics(ss, s, d)
    # independent: x+ = Phi x + Gam u + Gd g, u = -K xh, the closed loop of design.closed_loop_matrix
    Phi, BG = _zoh(ss.A, np.hstack([ss.B, ss.G]), dt)
    Gam, Gd = BG[:, :2], BG[:, 2:]
    rows = ss.output_index(list(d.sensors))
    Cp = ss.C[rows, :]
    Acl = closed_loop_matrix(Phi, Gam, Cp, d)
    M = d.M[-1]
    F = d.Phi - d.Gamma @ d.K
    n = ss.A.shape[0]
    Bw = np.block([[Gd, -Gam @ d.K @ M], [np.zeros((n, 1)), F @ M]])
    W = np.diag([sigma**2, noise**2, noise**2])
    X = ct.dlyap(Acl, Bw @ W @ Bw.T)
    for r in rows:
        var = float(ss.C[r] @ X[:n, :n] @ ss.C[r])
        name = ss.output_names[r][len("laser_") :]
        assert pred.laser_rms_m[name] == pytest.approx(math.sqrt(var + noise**2), rel=1e-6)
    cz = ss.C[ss.output_index(["perf_mode1"])[0]]
    assert pred.output_rms["perf_mode1"] == pytest.approx(math.sqrt(cz @ X[:n, :n] @ cz), rel=1e-6)
    Cu = np.hstack([-d.K @ M @ Cp, -d.K @ (np.eye(n) - M @ d.C)])
    Su = Cu @ X @ Cu.T + d.K @ M @ W[1:, 1:] @ M.T @ d.K.T
    for i, a in enumerate(d.actuators):
        assert pred.command_rms[a] == pytest.approx(math.sqrt(Su[i, i]), rel=1e-6)


def test_held_gust_open_loop_matches_lifted_python_control(plant) -> None:
    dt, hold = 5e-4, 20
    ss = plant.state_space(U)
    s = Sampling(
        gust_rms_rad=0.02, gust_bandwidth_hz=1.0 / (2 * hold * dt), plant_dt_s=dt, sensor_period_s=dt
    )
    pred = loop_statistics(ss, s, None)
    Ad, Gd = _zoh(ss.A, ss.G, dt)
    S = [np.zeros_like(Gd)]  # S_k: response after k steps to a unit held gust
    for _ in range(hold):
        S.append(Ad @ S[-1] + Gd)
    AH = np.linalg.matrix_power(Ad, hold)
    P0 = ct.dlyap(AH, 0.02**2 * S[hold] @ S[hold].T)
    Pk = [
        np.linalg.matrix_power(Ad, k) @ P0 @ np.linalg.matrix_power(Ad, k).T + 0.02**2 * S[k] @ S[k].T
        for k in range(hold)
    ]
    c = ss.C[ss.output_index(["perf_mode1"])[0]]
    var = np.mean([c @ P @ c for P in Pk])
    assert pred.output_rms["perf_mode1"] == pytest.approx(math.sqrt(var), rel=1e-6)


def test_psd_integrates_to_the_variance(plant) -> None:
    ss = plant.state_space(U)
    d = design_lqg(plant, U, DesignParameters(actuators=("piezo_inboard", "piezo_outboard"), rho=1e-3))
    s = Sampling(gust_rms_rad=0.02)
    pred = loop_statistics(ss, s, d)
    f = np.linspace(0.0, 500.0, 20001)
    S = output_psd(ss, s, d, "laser_le", f)
    var = float(np.sum(0.5 * (S[1:] + S[:-1]) * np.diff(f)))
    assert math.sqrt(var) == pytest.approx(pred.laser_rms_m["le"], rel=2e-3)


def test_tolerance_shrinks_with_the_record_and_unstable_loop_is_refused(plant) -> None:
    ss = plant.state_space(U)
    s = Sampling(gust_rms_rad=0.02)
    t10 = rms_tolerance_db(ss, s, None, ["perf_mode1"], 10.0)
    t40 = rms_tolerance_db(ss, s, None, ["perf_mode1"], 40.0)
    assert t10 / t40 == pytest.approx(2.0, rel=1e-6)  # 1 / sqrt(T)
    from wingtunnel.nodes.models import load_node_model

    wing = load_node_model("wing-baseline")
    with pytest.raises(DesignError, match="not stable"):  # above the wing's 53.5 m/s flutter speed
        loop_statistics(wing.state_space(57.0), Sampling(), None)
