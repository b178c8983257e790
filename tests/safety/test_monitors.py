"""Growth / damping estimators against signals of known damping ratio and growth rate (closed forms)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from safety_synth import FS_HZ, damped_sinusoid, modal_noise_response, white

from wingtunnel.safety.monitors import ArDampingEstimator, Decimator, EnvelopeEstimator, GrowthMonitor


def _run(x: np.ndarray, **kw: float) -> GrowthMonitor:
    m = GrowthMonitor(FS_HZ, **kw)  # type: ignore[arg-type]
    for k, v in enumerate(x):
        m.push(k, float(v), True)
    m.evaluate()
    return m


@pytest.mark.parametrize("freq_hz", [4.0, 9.0, 17.0, 30.0])
@pytest.mark.parametrize("zeta", [0.03, 0.01, 0.0, -0.01, -0.03])
def test_damping_of_free_oscillation_in_noise(zeta: float, freq_hz: float) -> None:
    """Damped, undamped, growing sinusoids (+ 10 um sensor noise, + static offset): damping within 0.004."""
    t = np.arange(0, 3.0, 1 / FS_HZ)
    # amplitude 2 mm at the end of the record, whatever the damping
    a_end = 2e-3
    a0 = a_end / math.exp(-zeta * 2 * math.pi * freq_hz * t[-1])
    x = damped_sinusoid(t, a0, zeta, freq_hz) + white(t.size, 10e-6, 1) + 3e-3
    m = _run(x)
    assert m.damping_ratio == pytest.approx(zeta, abs=0.004)
    assert m.frequency_hz == pytest.approx(freq_hz, rel=0.01)
    sigma = -zeta * 2 * math.pi * freq_hz
    assert m.growth_rate_1_s == pytest.approx(sigma, abs=0.004 * 2 * math.pi * freq_hz)


def test_least_damped_of_two_modes_is_reported() -> None:
    t = np.arange(0, 3.0, 1 / FS_HZ)
    x = damped_sinusoid(t, 4e-3, 0.05, 5.0) + damped_sinusoid(t, 1e-3, -0.01, 14.0) + white(t.size, 10e-6, 2)
    m = _run(x)
    assert m.frequency_hz == pytest.approx(14.0, rel=0.01)
    assert m.damping_ratio == pytest.approx(-0.01, abs=0.004)


@pytest.mark.parametrize("sigma_1_s", [-1.0, 0.0, 0.8, 2.0])
def test_envelope_growth_rate(sigma_1_s: float) -> None:
    """Log-envelope slope of ``exp(sigma t) sin(wt)`` equals sigma (block mean squares of a sinusoid)."""
    fs = 200.0
    t = np.arange(0, 3.0, 1 / fs)
    # 10 Hz with 0.1 s blocks: whole periods per block, so the block mean square is exact up to the slope
    x = np.exp(sigma_1_s * t) * np.sin(2 * np.pi * 10.0 * t)
    e = EnvelopeEstimator(block_samples=20, n_blocks=10, fs_hz=fs)
    for v in x:
        e.update(float(v))
    assert e.growth_rate_1_s() == pytest.approx(sigma_1_s, abs=0.05)


def test_ar_estimator_exact_on_noise_free_ar2() -> None:
    """A noise-free discrete AR(2) sequence: the recursive fit recovers its pole, so zeta is exact."""
    fs, f, zeta = 200.0, 8.0, 0.02
    wn = 2 * np.pi * f
    s = complex(-zeta * wn, wn * math.sqrt(1 - zeta**2))
    z = np.exp(s / fs)
    a1, a2 = 2 * z.real, -(abs(z) ** 2)
    y = np.zeros(600)
    y[0], y[1] = 0.0, 1.0
    for k in range(2, y.size):
        y[k] = a1 * y[k - 1] + a2 * y[k - 2]
    est = ArDampingEstimator(2, fs, 1.0, 1.0, 50.0)
    for v in y:
        est.update(float(v))
    zr, fr, sr = est.estimate()
    assert zr == pytest.approx(zeta, abs=1e-6)
    assert fr == pytest.approx(f, rel=1e-6)
    assert sr == pytest.approx(-zeta * wn, rel=1e-4)


def test_estimate_is_nan_until_window_full_and_out_of_band() -> None:
    est = ArDampingEstimator(4, 200.0, 1.0, 2.0, 40.0)
    for k in range(50):
        est.update(math.sin(0.3 * k))
    assert math.isnan(est.estimate()[0])
    # a 70 Hz oscillation is outside a 2..40 Hz band
    est2 = ArDampingEstimator(2, 200.0, 1.0, 2.0, 40.0)
    for k in range(400):
        est2.update(math.sin(2 * math.pi * 70.0 * k / 200.0))
    assert math.isnan(est2.estimate()[0])


def test_decimator_blocks_holds_short_losses_and_flags_long_ones() -> None:
    d = Decimator(5)
    out = [d.push(k, float(k), True) for k in range(10)]
    assert out == [False] * 4 + [True] + [False] * 4 + [True]
    assert d.value == pytest.approx(np.mean(np.arange(5, 10)))
    d.gap = False
    # sample 12 lost: held at sample 11's value
    res = [d.push(k, float(k), True) for k in (10, 11, 13, 14)]
    assert res == [False] * 3 + [True] and not d.gap
    assert d.value == pytest.approx((10 + 11 + 11 + 13 + 14) / 5)
    # an invalid sample (17) is bridged the same way; duplicates are ignored
    res = [d.push(k, 1.0, k != 17) for k in (15, 16, 16, 17, 18, 19)]
    assert res[-1] and d.value == 1.0 and not d.gap and d.held == 2
    # a loss crossing a block boundary: 23..26 lost (4 = max_hold), the block 20..24 ends on a held sample
    res = [d.push(k, 2.0, True) for k in (20, 21, 22, 27, 28, 29)]
    assert res == [False, False, False, True, False, True] and not d.gap
    # 5 lost (30..34, the whole block): a gap; the next block is whole again
    res = [d.push(k, 3.0, True) for k in range(35, 45)]
    assert d.gap and res == ([False] * 4 + [True]) * 2 and d.value == 3.0
    d.gap = False
    # 7 lost (45..51): resuming mid-block at 52, that block gives no value, the next is whole
    res = [d.push(k, 4.0, True) for k in range(52, 60)]
    assert d.gap and res == [False] * 7 + [True] and d.value == 4.0


def test_decimator_without_holding_flags_every_loss() -> None:
    d = Decimator(5, max_hold=0)
    res = [d.push(k, 1.0, True) for k in (0, 1, 2, 4, 5, 6, 7, 8, 9)]
    assert d.gap and res[-1] and not any(res[:-1])


def test_dropouts_do_not_corrupt_the_estimate() -> None:
    """Lost samples (1 in 50 missing) and NaN bursts: the estimate of a known damping stays within 0.005."""
    t = np.arange(0, 4.0, 1 / FS_HZ)
    x = damped_sinusoid(t, 1e-3 / math.exp(-0.01 * 2 * math.pi * 9 * 4.0), 0.01, 9.0) + white(t.size, 1e-5, 3)
    rng = np.random.default_rng(7)
    lost = rng.random(t.size) < 0.02
    nan = np.zeros(t.size, dtype=bool)
    for start in rng.integers(0, t.size - 30, 8):
        nan[start : start + 25] = True
    m = GrowthMonitor(FS_HZ)
    for k, v in enumerate(x):
        if lost[k]:
            continue
        m.push(k, math.nan if nan[k] else float(v), not nan[k])
    m.evaluate()
    assert m.damping_ratio == pytest.approx(0.01, abs=0.005)


def test_stationary_gust_response_is_not_called_diverging() -> None:
    """Broadband-forced response at subcritical damping: the estimate never goes below zero."""
    y = modal_noise_response((0.02, 0.01), (5.0, 13.0), (2e-3, 1e-3), 20.0, seed=3)
    y += white(y.size, 10e-6, 3)
    m = GrowthMonitor(FS_HZ)
    worst = math.inf
    for k, v in enumerate(y):
        m.push(k, float(v), True)
        if k % 20 == 0 and k > 3000:
            m.evaluate()
            worst = min(worst, m.damping_ratio)
    assert 0.0 < worst < 1.0
