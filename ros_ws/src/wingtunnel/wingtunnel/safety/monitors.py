"""Online growth / damping estimators of the tip response (plain numpy, fixed-size buffers).

The chain for one laser sensor is::

    raw samples (1 kHz, indexed) -> Decimator (block average, short losses held, gap detection)
        -> DC blocker (removes the static deflection) -> ArDampingEstimator  (modal damping ratio)
                                                      -> EnvelopeEstimator   (log-envelope growth rate)

:class:`ArDampingEstimator` fits an autoregressive model ``y_k = sum_j theta_j y_{k-j}`` by recursive least
squares with exponential forgetting (time constant ``window_s``); the roots ``z`` of its characteristic
polynomial give continuous poles ``s = ln(z) * fs``, from which the damping ratio ``zeta = -Re(s)/|s|``
and the natural frequency ``|s| / 2 pi`` of every mode in a frequency band follow. The least damped mode is
reported; a negative damping ratio means the response diverges (growth rate ``Re(s) > 0``).

For a free (decaying, neutral or growing) oscillation in measurement noise the estimate is accurate (tests:
within a few 1e-3 of the true damping ratio). For a stationary response to broadband forcing (gusts) the
least-squares AR fit of an ARMA process is biased towards *more* damping — the safe direction for a deploy
trigger, but it means the number is a divergence detector, not a flutter-test damping-trend estimate. Once the
response diverges, the growing free oscillation dominates and the estimate becomes accurate again.

:class:`EnvelopeEstimator` is an independent check: the least-squares slope of the log mean square over the
last ``n_blocks`` blocks, halved, is the growth rate of the envelope in 1/s.

All state is preallocated; a sample costs a handful of in-place numpy operations and no allocation of
arrays. Everything is deterministic: the same samples give the same numbers, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.linalg import _umath_linalg

_solve1 = _umath_linalg.solve1
_eigvals = _umath_linalg.eigvals

__all__ = ["ArDampingEstimator", "DcBlocker", "Decimator", "EnvelopeEstimator", "GrowthMonitor"]


class Decimator:
    """Block average of ``decimation`` consecutive raw samples, aligned on the absolute sample index.

    Up to ``max_hold`` consecutive lost or invalid samples are bridged by holding the last valid sample
    (samples skipped by a late publisher, short NaN bursts: with a 5-sample block at 1 kHz, holding for
    at most 4 ms moves a 7 Hz signal's block average by at most a few degrees of phase). A longer loss is a
    :attr:`gap` (the consumer reads and clears it): the blocks it touches give no value. Duplicated or
    out-of-order indices are ignored. Fixed state, no allocation.
    """

    def __init__(self, decimation: int, max_hold: int | None = None) -> None:
        if decimation < 1:
            raise ValueError("decimation must be >= 1")
        self.decimation = int(decimation)
        self.max_hold = self.decimation - 1 if max_hold is None else int(max_hold)
        if self.max_hold < 0:
            raise ValueError("max_hold must be >= 0")
        self.reset()

    def reset(self) -> None:
        """Forget everything (the next value starts a new block)."""
        self.gap = False
        self.value = math.nan
        self.held = 0
        self._block = -(2**62)
        self._sum = 0.0
        self._n = 0
        self._broken = True
        self._last = -(2**62)
        self._last_value = math.nan

    def _add(self, index: int, value: float) -> bool:
        d = self.decimation
        b = index // d
        if b != self._block:
            self._block = b
            self._sum = 0.0
            self._n = 0
            self._broken = index % d != 0  # joined mid-block
        self._sum += value
        self._n += 1
        if index % d == d - 1:
            if self._broken or self._n != d:
                self.gap = True
                return False
            self.value = self._sum / d
            return True
        return False

    def push(self, index: int, value: float, valid: bool) -> bool:
        """Add raw sample ``index``; return ``True`` when a complete block value is in :attr:`value`."""
        if index <= self._last or not valid:
            return False  # duplicate, out of order, or invalid (bridged like a lost sample)
        ready = False
        missing = index - self._last - 1
        if missing > self.max_hold:
            if self._last > -(2**62):
                self.gap = True
            self._block = -(2**62)  # restart: the block of ``index`` is broken unless it starts there
        else:
            held = self._last_value
            for j in range(self._last + 1, index):
                ready = self._add(j, held) or ready
            self.held += missing
        ready = self._add(index, value) or ready
        self._last = index
        self._last_value = value
        return ready


class DcBlocker:
    """First-order high-pass ``y = x - m``, ``m += alpha (x - m)``, started at the first input."""

    def __init__(self, corner_hz: float, fs_hz: float) -> None:
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * corner_hz / fs_hz)
        self.reset()

    def reset(self) -> None:
        self._m = math.nan

    def __call__(self, x: float) -> float:
        if self._m != self._m:  # NaN: first sample
            self._m = x
        self._m += self.alpha * (x - self._m)
        return x - self._m


class ArDampingEstimator:
    """Recursive least-squares AR model with exponential forgetting; modal damping of its poles.

    Parameters
    ----------
    order
        AR order ``p`` (2 per mode plus some to absorb noise).
    fs_hz
        Rate of the samples given to :meth:`update`.
    window_s
        Forgetting time constant: ``lambda = 1 - 1/(window_s * fs_hz)``.
    band_min_hz, band_max_hz
        Only complex poles with natural frequency in this band are reported.
    """

    def __init__(
        self, order: int, fs_hz: float, window_s: float, band_min_hz: float, band_max_hz: float
    ) -> None:
        self.p = int(order)
        self.fs_hz = float(fs_hz)
        n_window = window_s * fs_hz
        if n_window < 2 * self.p:
            raise ValueError("window too short for the AR order")
        self.lam = 1.0 - 1.0 / n_window
        self.n_window = math.ceil(n_window)
        self.band = (2 * math.pi * band_min_hz, 2 * math.pi * band_max_hz)
        p = self.p
        self._R = np.zeros((p, p))
        self._r = np.zeros(p)
        self._tmp = np.zeros((p, p))
        self._tmpv = np.zeros(p)
        self._hist = np.zeros(2 * p)
        self._companion = np.zeros((p, p))
        self._companion[np.arange(1, p), np.arange(p - 1)] = 1.0
        self._eye = np.eye(p)
        self.reset()

    def reset(self) -> None:
        """Forget the fit and the history."""
        self._R.fill(0.0)
        self._r.fill(0.0)
        self._hist.fill(0.0)
        self._w = 0
        self._fill = 0
        self.n_updates = 0
        self.energy = 0.0
        self.weight = 0.0

    def gap(self) -> None:
        """Samples were lost: the next ``order`` samples refill the regressor before fitting resumes."""
        self._fill = 0

    @property
    def ready(self) -> bool:
        """``True`` once a full window of regressions has been accumulated."""
        return self.n_updates >= self.n_window

    @property
    def rms(self) -> float:
        """Exponentially weighted RMS of the samples fitted (same window)."""
        return math.sqrt(self.energy / self.weight) if self.weight > 0 else 0.0

    def update(self, y: float) -> None:
        """Add one sample."""
        p = self.p
        lam = self.lam
        if self._fill >= p:
            phi = self._hist[self._w : self._w + p]  # y_{k-1} ... y_{k-p}
            np.multiply(phi[:, None], phi, out=self._tmp)  # np.outer, without its Python wrapper
            self._R *= lam
            self._R += self._tmp
            np.multiply(phi, y, out=self._tmpv)
            self._r *= lam
            self._r += self._tmpv
            self.energy = lam * self.energy + y * y
            self.weight = lam * self.weight + 1.0
            self.n_updates += 1
        w = (self._w - 1) % p
        self._hist[w] = y
        self._hist[w + p] = y
        self._w = w
        self._fill += 1

    def coefficients(self) -> np.ndarray:
        """Current AR coefficients ``theta`` (``y_k = sum theta_j y_{k-j}``), a new array."""
        R = self._R
        ridge = 1e-10 * (float(R.trace()) / self.p + 1e-300)
        # np.linalg.solve's own kernel (the same LAPACK call, same result) without its Python checks: the
        # fit runs 50 times a second per monitored sensor
        theta = _solve1(R + ridge * self._eye, self._r, signature="dd->d")
        if not math.isfinite(theta.sum()):  # singular or non-finite: np.linalg.solve says so (raises)
            return np.linalg.solve(R + ridge * self._eye, self._r)
        return theta

    def poles(self) -> np.ndarray:
        """Continuous-time poles ``s`` [1/s] of the current AR model (complex, upper half plane only)."""
        self._companion[0, :] = self.coefficients()
        z = _eigvals(self._companion, signature="d->D")  # np.linalg.eigvals's kernel (complex result)
        z = z[(z.imag > 0) & (np.abs(z) > 1e-12)]
        return np.log(z) * self.fs_hz

    def estimate(self) -> tuple[float, float, float]:
        """Least damped in-band mode: ``(damping_ratio, natural_frequency_hz, growth_rate_1_s)``.

        ``nan`` for all three when no complex pole lies in the band or the window is not yet full.
        """
        if not self.ready:
            return math.nan, math.nan, math.nan
        s = self.poles()
        wn = np.abs(s)
        keep = (wn >= self.band[0]) & (wn <= self.band[1])
        if not np.any(keep):
            return math.nan, math.nan, math.nan
        s = s[keep]
        wn = wn[keep]
        zeta = -s.real / wn
        i = int(np.argmin(zeta))
        return float(zeta[i]), float(wn[i] / (2 * math.pi)), float(s[i].real)


class EnvelopeEstimator:
    """Growth rate of the envelope: least-squares slope of log mean square over ``n_blocks`` blocks.

    Parameters
    ----------
    block_samples
        Samples per block.
    n_blocks
        Blocks in the regression window (>= 3).
    fs_hz
        Sample rate.
    """

    def __init__(self, block_samples: int, n_blocks: int, fs_hz: float) -> None:
        if block_samples < 1 or n_blocks < 3:
            raise ValueError("need block_samples >= 1 and n_blocks >= 3")
        self.block_samples = int(block_samples)
        self.n_blocks = int(n_blocks)
        self.block_s = block_samples / fs_hz
        i = np.arange(n_blocks, dtype=float)
        i -= i.mean()
        # slope of log(ms) per block, oldest block first; growth rate = slope / (2 * block_s)
        self._weights = i / float(np.dot(i, i)) / (2.0 * self.block_s)
        self._log = np.zeros(2 * n_blocks)
        self.reset()

    def reset(self) -> None:
        self._log.fill(0.0)
        self._idx = self.n_blocks - 1
        self._filled = 0
        self._sum = 0.0
        self._count = 0
        self._pos = 0

    def update(self, y: float | None) -> None:
        """Add one sample (``None``: a gap). A gap counts as one lost decimated sample, whatever its length
        (:meth:`GrowthMonitor.push` calls this once per gap): after a gap longer than a decimated sample
        the blocks' time base runs short by the rest of it. Gaps longer than the sensor watchdog's timeout
        (100 ms) deploy or fault anyway; shorter ones shift it by at most that."""
        if y is not None:
            self._sum += y * y
            self._count += 1
        self._pos += 1
        if self._pos >= self.block_samples:
            if self._count > 0:
                ms = self._sum / self._count
                v = math.log(ms + 1e-300)
                k = (self._idx + 1) % self.n_blocks
                self._log[k] = v
                self._log[k + self.n_blocks] = v
                self._idx = k
                self._filled += 1
            self._sum = 0.0
            self._count = 0
            self._pos = 0

    @property
    def ready(self) -> bool:
        return self._filled >= self.n_blocks

    def growth_rate_1_s(self) -> float:
        """Envelope growth rate [1/s] (``nan`` until ``n_blocks`` blocks were seen)."""
        if not self.ready:
            return math.nan
        k = self._idx + 1
        return float(np.dot(self._weights, self._log[k : k + self.n_blocks]))


class GrowthMonitor:
    """Decimator + DC blocker + AR damping + envelope growth for one sensor.

    Parameters
    ----------
    fs_hz
        Raw sample rate.
    decimation, ar_order, window_s, highpass_hz, band_min_hz, band_max_hz, envelope_block_s, envelope_blocks
        See the ``growth`` section of :data:`wingtunnel.safety.schema.SAFETY_SCHEMA`.
    """

    def __init__(
        self,
        fs_hz: float,
        *,
        decimation: int = 5,
        ar_order: int = 8,
        window_s: float = 1.0,
        highpass_hz: float = 0.5,
        band_min_hz: float = 2.0,
        band_max_hz: float = 40.0,
        envelope_block_s: float = 0.1,
        envelope_blocks: int = 10,
        baseline_s: float = 20.0,
    ) -> None:
        self.fs_hz = float(fs_hz)
        fs_dec = self.fs_hz / decimation
        self.fs_dec_hz = fs_dec
        self.decimator = Decimator(decimation)
        self.dc = DcBlocker(highpass_hz, fs_dec)
        self.ar = ArDampingEstimator(ar_order, fs_dec, window_s, band_min_hz, band_max_hz)
        self.envelope = EnvelopeEstimator(max(1, round(envelope_block_s * fs_dec)), envelope_blocks, fs_dec)
        self.damping_ratio = math.nan
        self.frequency_hz = math.nan
        self.growth_rate_1_s = math.nan
        self.envelope_growth_1_s = math.nan
        self.amplitude_m = 0.0
        self.amplitude_ratio = math.nan
        self._lam_slow = 1.0 - 1.0 / (baseline_s * fs_dec)
        self._e_slow = 0.0
        self._w_slow = 0.0

    def reset(self) -> None:
        self._e_slow = 0.0
        self._w_slow = 0.0
        self.decimator.reset()
        self.dc.reset()
        self.ar.reset()
        self.envelope.reset()

    def push(self, index: int, value_m: float, valid: bool) -> None:
        """Add raw sample number ``index`` (``index = round(t * fs)``)."""
        ok = valid and math.isfinite(value_m)
        dec = self.decimator
        if dec.push(index, value_m if ok else 0.0, ok):
            if dec.gap:
                dec.gap = False
                self.ar.gap()
                self.envelope.update(None)
            y = self.dc(dec.value)
            self.ar.update(y)
            self.envelope.update(y)
            self._e_slow = self._lam_slow * self._e_slow + y * y
            self._w_slow = self._lam_slow * self._w_slow + 1.0
        elif dec.gap:
            dec.gap = False
            self.ar.gap()
            self.envelope.update(None)

    @property
    def baseline_ready(self) -> bool:
        """``True`` once the slow window holds ``baseline_s`` of history (63 % of its asymptotic weight).

        Before that the "baseline" is the mean over the short history, which a response diverging since the
        start of monitoring keeps pace with (its ratio stays near 1.2-1.4 for growth rates of 1-2 1/s), so
        the ratio says nothing yet."""
        return self._w_slow * (1.0 - self._lam_slow) >= 1.0 - math.exp(-1.0)

    def evaluate(self) -> None:
        """Refresh :attr:`damping_ratio`, :attr:`frequency_hz`, :attr:`growth_rate_1_s`,
        :attr:`envelope_growth_1_s`, :attr:`amplitude_m` (RMS * sqrt 2 over the AR window) and
        :attr:`amplitude_ratio` (that RMS over the RMS of the slow ``baseline_s`` window)."""
        self.damping_ratio, self.frequency_hz, self.growth_rate_1_s = self.ar.estimate()
        self.envelope_growth_1_s = self.envelope.growth_rate_1_s()
        self.amplitude_m = math.sqrt(2.0) * self.ar.rms
        slow = math.sqrt(self._e_slow / self._w_slow) if self._w_slow > 0 else 0.0
        self.amplitude_ratio = self.ar.rms / slow if slow > 0 else math.nan
