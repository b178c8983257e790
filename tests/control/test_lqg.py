"""The run-time compensator: equivalence with a textbook filter, limits, anti-windup, missing samples."""

from __future__ import annotations

import tracemalloc

import control
import numpy as np
import pytest

from wingtunnel.control.design import DesignParameters, design_lqg
from wingtunnel.control.lqg import LQGCompensator
from wingtunnel.errors import DesignError


def _design(plant, **kw):
    params = DesignParameters(actuators=("piezo_inboard", "piezo_outboard"), rate_hz=500.0, rho=1e-3, **kw)
    return design_lqg(plant, 6.0, params)


def test_matches_predictor_form_kalman_filter_from_python_control(plant) -> None:
    d = _design(plant, command_limits={"piezo_inboard": 1e9, "piezo_outboard": 1e9})
    comp = LQGCompensator(d)
    # textbook one-step predictor with python-control's gain: xp+ = Phi xp + Gamma u + L (y - C xp)
    L, _, _ = control.dlqe(d.Phi, np.eye(d.n_states), d.C, d.Qd, d.V)
    rng = np.random.default_rng(1)
    xp = np.zeros(d.n_states)
    for _ in range(200):
        y = rng.normal(scale=1e-3, size=2)
        u = comp.step(y).copy()
        # the compensator's command uses the current estimate xp + M (y - C xp)
        u_ref = -d.K @ (xp + d.M[-1] @ (y - d.C @ xp))
        np.testing.assert_allclose(u, u_ref, rtol=1e-6, atol=1e-12)
        xp = d.Phi @ xp + d.Gamma @ u + L @ (y - d.C @ xp)
        np.testing.assert_allclose(comp.prior, xp, rtol=1e-6, atol=1e-14)


def test_saturation_rate_limit_and_anti_windup(plant) -> None:
    d = _design(plant, command_limits={"piezo_inboard": 5.0}, rate_limits_per_s={"piezo_outboard": 100.0})
    comp = LQGCompensator(d)
    du_max = 100.0 / 500.0
    prev = np.zeros(2)
    hit_limit = hit_rate = False
    for k in range(100):
        y = np.array([5e-3, -5e-3]) * (1 if k % 20 < 10 else -1)
        xb = comp.prior.copy()
        u = comp.step(y).copy()
        assert abs(u[0]) <= 5.0 + 1e-12
        assert abs(u[1] - prev[1]) <= du_max + 1e-12
        # the prediction used the limited command (anti-windup)
        xh = xb + d.M[-1] @ (y - d.C @ xb)
        np.testing.assert_allclose(comp.prior, d.Phi @ xh + d.Gamma @ u, rtol=1e-10, atol=1e-15)
        unlimited = -d.K @ xh
        # rate limit about the previous command, then saturation (as np.maximum / np.minimum would)
        du = comp.matrices["rate_limit_per_s"] * comp.dt_s
        lim = comp.matrices["u_limit"]
        unlimited_own = -comp.matrices["K"] @ comp.estimate  # the estimate the compensator used
        rate_limited = np.minimum(np.maximum(unlimited_own, prev - du), prev + du)
        expected = np.minimum(np.maximum(rate_limited, -lim), lim)
        assert u.tobytes() == expected.tobytes(), (u, expected)  # bitwise
        hit_limit |= abs(unlimited[0]) > 5.0 and abs(u[0]) == pytest.approx(5.0)
        hit_rate |= abs(unlimited[1] - prev[1]) > du_max and abs(u[1] - prev[1]) == pytest.approx(du_max)
        prev = u
    assert hit_limit and hit_rate   # both limits were exercised


def test_missing_samples(plant) -> None:
    d = _design(plant)
    comp = LQGCompensator(d)
    comp.step(np.array([1e-3, 2e-3]))
    xb = comp.prior.copy()
    comp.output(np.array([np.nan, 7e-3]), np.array([False, False]))
    np.testing.assert_allclose(comp.estimate, xb)            # nothing arrived: pure prediction
    comp.reset(xb)
    comp.output(np.array([np.nan, 7e-3]), np.array([False, True]))
    # sensor 2 alone: the current-estimate gain of its own steady-state filter (P2 from python-control)
    c2 = d.C[1]
    _, P2, _ = control.dlqe(d.Phi, np.eye(d.n_states), d.C[1:2], d.Qd, d.V[1:2, 1:2])
    m2 = P2 @ c2 / (c2 @ P2 @ c2 + d.V[1, 1])
    np.testing.assert_allclose(comp.estimate, xb + m2 * (7e-3 - c2 @ xb), rtol=1e-6)
    comp.reset(xb)
    comp.output(np.array([np.nan, 7e-3]))                     # NaN counts as missing
    np.testing.assert_allclose(comp.estimate, xb + m2 * (7e-3 - c2 @ xb), rtol=1e-6)
    comp.reset(xb)
    comp.output(np.array([0.0, 7e-3]), 0b10)                  # bit mask form
    np.testing.assert_allclose(comp.estimate, xb + m2 * (7e-3 - c2 @ xb), rtol=1e-6)
    assert comp.missing_samples == 1


def test_step_allocates_no_arrays(plant) -> None:
    comp = LQGCompensator(_design(plant))
    y = np.array([1e-3, -1e-3])
    mask = np.array([True, False])
    for _ in range(10):
        comp.step(y)
        comp.step(y, mask)
    tracemalloc.start()
    try:
        base, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for _ in range(2000):
            comp.step(y)
            comp.step(y, mask)
        cur, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert cur - base < 256          # nothing retained
    assert peak - base < 1024        # no array buffers (2 x 4000 steps would be far more)


def test_reset_and_load(plant) -> None:
    d1 = _design(plant)
    d2 = design_lqg(plant, 8.0, d1.params)
    comp = LQGCompensator(d1)
    comp.step(np.array([1e-3, 0.0]))
    comp.reset()
    assert not comp.prior.any() and not comp.command.any()
    comp.load(d2)
    np.testing.assert_array_equal(comp.matrices["K"], d2.K)
    other = design_lqg(plant, 8.0, DesignParameters(actuators=("piezo_inboard",)))
    with pytest.raises(DesignError, match="other actuators"):
        comp.load(other)


def test_design_errors_are_one_line(plant) -> None:
    with pytest.raises(DesignError, match="actuators: unknown actuator 'flap'"):
        design_lqg(plant, 6.0, DesignParameters(actuators=("flap",)))
    with pytest.raises(DesignError, match=r"rate_hz: expected a number >= 100 and <= 2000"):
        design_lqg(plant, 6.0, DesignParameters(actuators=("piezo_inboard",), rate_hz=50.0))
    with pytest.raises(DesignError, match="sensors: unknown sensor 'tip'"):
        design_lqg(plant, 6.0, DesignParameters(actuators=("piezo_inboard",), sensors=("tip",)))
    with pytest.raises(DesignError, match="rho: expected a number > 0"):
        design_lqg(plant, 6.0, DesignParameters(actuators=("piezo_inboard",), rho=0.0))


def test_never_emits_nan(plant) -> None:
    comp = LQGCompensator(_design(plant))
    with np.errstate(all="ignore"):
        u = comp.step(np.array([1e308, -1e308]))
        assert np.all(np.isfinite(u))
        for _ in range(3):
            u = comp.step(np.array([1e300, 1e300]))
            assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= comp.matrices["u_limit"])
    assert comp.divergences >= 1


def test_every_subset_estimator_is_stable(plant) -> None:
    d = _design(plant)
    n = d.n_states
    assert d.one_step_subsets == ()
    for bits in range(1, 4):
        E = d.Phi @ (np.eye(n) - d.M[bits] @ d.C)
        assert np.max(np.abs(np.linalg.eigvals(E))) < 1.0, bin(bits)


def test_zero_airspeed_is_refused_clearly(plant) -> None:
    with pytest.raises(DesignError, match="airspeed: expected a number > 0"):
        design_lqg(plant, 0.0, DesignParameters(actuators=("piezo_inboard",)))
