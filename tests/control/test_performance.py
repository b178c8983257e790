"""Flutter and gust figures against independent numbers: thesis/notes values, Lyapunov, Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wingtunnel.control.design import DesignParameters, design_lqg
from wingtunnel.control.discretize import zoh
from wingtunnel.control.lqg import LQGCompensator
from wingtunnel.control.mateqn import lyap
from wingtunnel.control.performance import closed_loop_flutter, gust_response, open_loop_flutter_speed

ts = pytest.importorskip("wingtunnel.model.typical_section")


def test_typical_section_open_loop_flutter_and_divergence() -> None:
    steady = ts.TypicalSectionModel(ts.TypicalSectionParameters(aero="steady"))
    # eq. 2.8 with the appendix A values gives 1.964 (notes/thesis-reading-notes.md; the text prints 1.90)
    assert open_loop_flutter_speed(steady, max_airspeed=3.5, tol=1e-5) == pytest.approx(1.964, abs=2e-3)
    # above flutter the same search started past the coalescence finds it immediately;
    # no instability below 1.9
    assert open_loop_flutter_speed(steady, max_airspeed=1.9, tol=1e-5) is None


def test_strain_pair_raises_typical_section_flutter_speed() -> None:
    m = ts.TypicalSectionModel(ts.TypicalSectionParameters(aero="unsteady"))
    uf = open_loop_flutter_speed(m, max_airspeed=4.0, tol=1e-4)
    assert uf is not None
    d = design_lqg(m, 1.71, DesignParameters(actuators=("strain_bending", "strain_torsion"), rho=1e-2))
    iv = closed_loop_flutter(m, d, max_airspeed=4.0, tol=1e-3)
    assert iv.design_stable and iv.upper is not None and iv.upper > 1.2 * uf


def test_gust_figures_match_lyapunov_and_a_monte_carlo_run(plant) -> None:
    U = 6.0
    params = DesignParameters(actuators=("piezo_inboard", "piezo_outboard"), rho=1e-3, rate_hz=500.0,
                              command_limits={"piezo_inboard": 1e9, "piezo_outboard": 1e9})
    d = design_lqg(plant, U, params)
    g = gust_response(plant, d, U)
    ss = plant.state_space(U)
    sig = math.radians(0.1)
    # 0.1 deg RMS gust, white to 50 Hz: intensity sigma^2 / (2 B) (wingtunnel.model.disturbance)
    W = sig ** 2 / (2 * 50.0)
    X = lyap(ss.A, ss.G @ ss.G.T * W)
    cz = ss.C[2]
    assert g.rms_open_loop == pytest.approx(math.sqrt(cz @ X @ cz), rel=1e-6)   # sampling keeps the variance
    assert g.reduction_db > 3.0
    # Monte Carlo: the run-time compensator on the sampled plant with white gust and laser noise
    rng = np.random.default_rng(7)
    Phi, Gam = zoh(ss.A, np.hstack([ss.B, ss.G]), d.dt_s)
    from wingtunnel.control.discretize import discrete_noise
    Qd = discrete_noise(ss.A, ss.G, [[W]], d.dt_s)
    Lq = np.linalg.cholesky(Qd + 1e-30 * np.eye(4))
    comp = LQGCompensator(d)
    x = np.zeros(4)
    z, u1 = [], []
    sv = np.sqrt(np.diag(d.V))
    for k in range(60000):
        y = ss.C[:2] @ x + sv * rng.normal(size=2)
        u = comp.step(y)
        x = Phi[:, :4] @ x + Gam[:, :2] @ u + Lq @ rng.normal(size=4)
        if k > 5000:
            z.append(cz @ x)
            u1.append(u[0])
    assert float(np.std(z)) == pytest.approx(g.rms_closed_loop, rel=0.1)
    assert float(np.std(u1)) == pytest.approx(g.rms_command["piezo_inboard"], rel=0.1)


def test_expensive_control_changes_nothing(plant) -> None:
    d = design_lqg(plant, 6.0, DesignParameters(actuators=("piezo_inboard",), rho=1e6))
    g = gust_response(plant, d, 6.0)
    assert abs(g.reduction_db) < 0.05 and g.within_limits


def test_open_loop_flutter_of_a_long_search_is_not_its_first_grid_speed() -> None:
    # 60 speeds to 4000 m/s start at 66.7 m/s, above the wing's flutter: that first unstable grid speed was
    # returned as the flutter speed (66.667, and design's "+1.55 %" instead of +26.6 %). The eigen sweep of
    # `wingtunnel flutter` (model.analysis, its own grid and bisection) is the comparison
    from wingtunnel.model.analysis import find_instabilities
    from wingtunnel.model.registry import load_model

    wing = load_model("wing-baseline")
    ref = find_instabilities(wing, max_speed_m_s=150.0, keep_sweep=False).flutter_speed_m_s
    assert ref is not None
    for vmax in (150.0, 4000.0):
        assert open_loop_flutter_speed(wing, max_airspeed=vmax) == pytest.approx(ref, abs=0.02), vmax


def test_typical_section_flutter_search_bisects_to_its_own_unit() -> None:
    # a 0.01 tolerance is 0.5 % of U_alpha = 2.19: design reported 2.19361 where `flutter` says 2.1911
    from wingtunnel.model.analysis import find_instabilities
    from wingtunnel.model.registry import load_model

    m = load_model("typical-section", {"aero": "unsteady"})
    ref = find_instabilities(m, max_speed_m_s=3.5, tol_m_s=1e-5, keep_sweep=False).flutter_speed_m_s
    assert ref is not None
    assert open_loop_flutter_speed(m, max_airspeed=5.13) == pytest.approx(ref, abs=2e-4)
