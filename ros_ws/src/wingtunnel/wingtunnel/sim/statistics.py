"""Window statistics of a run: what the session's ``suppression`` block measures (issue 14).

Running sums over a time window that starts at ``start_ns`` of simulated time (after the start-up
transient): each laser's displacement *as published* (``range - (min + max) / 2``, noise included; readings
that are not finite are skipped and counted per laser: ``+/-inf`` out of range, ``nan`` faulted), and the
model's outputs (``perf_mode1`` ... modal amplitudes)
at the instants ``/wing/true_state`` is published. Fixed buffers, no allocation per sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["WindowStatistics"]


class WindowStatistics:
    """Sums of squares from ``start_ns`` on.

    Parameters
    ----------
    laser_names, laser_centres_m
        Published lasers and the middle of each one's measuring range (displacement = range - centre).
    output_names, output_rows
        Model outputs summarised at the true-state instants, and their rows in the simulator's ``y``.
    start_ns
        Window start (simulated time).
    """

    def __init__(
        self,
        laser_names: Sequence[str],
        laser_centres_m: Sequence[float],
        output_names: Sequence[str],
        output_rows: Sequence[int],
        start_ns: int,
    ) -> None:
        self.laser_names = list(laser_names)
        self._centres = [float(c) for c in laser_centres_m]
        self._laser_ss = [0.0] * len(self.laser_names)
        self._laser_n = [0] * len(self.laser_names)
        self._laser_out = [0] * len(self.laser_names)  # out of range (+/-inf)
        self._laser_nan = [0] * len(self.laser_names)  # faulted (nan)
        self.invalid_readings = 0
        self.output_names = list(output_names)
        self._rows = np.asarray(output_rows, dtype=int)
        self._out_ss = np.zeros(len(self.output_names))
        self._out_tmp = np.zeros(len(self.output_names))
        self.output_samples = 0
        self.start_ns = int(start_ns)
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.airspeed_range_m_s = [math.inf, -math.inf]
        self.stopper_max = 0.0
        self.stopper_min = math.inf

    def add_readings(self, t_ns: int, readings: Sequence[float]) -> None:
        """One sample of every laser (ranges in m, as published)."""
        if t_ns < self.start_ns:
            return
        if self.first_ns is None:
            self.first_ns = t_ns
        self.last_ns = t_ns
        ss, n, c = self._laser_ss, self._laser_n, self._centres
        for i, r in enumerate(readings):
            if math.isfinite(r):
                d = r - c[i]
                ss[i] += d * d
                n[i] += 1
            else:
                self.invalid_readings += 1
                if r != r:
                    self._laser_nan[i] += 1
                else:
                    self._laser_out[i] += 1

    def add_outputs(self, t_ns: int, y: NDArray[np.float64]) -> None:
        """The model outputs at one true-state instant (``y``: the simulator's output vector)."""
        if t_ns < self.start_ns:
            return
        tmp = self._out_tmp
        np.take(y, self._rows, out=tmp)
        np.multiply(tmp, tmp, out=tmp)
        np.add(self._out_ss, tmp, out=self._out_ss)
        self.output_samples += 1

    def add_condition(self, t_ns: int, airspeed_m_s: float, stopper_position: float) -> None:
        """The flight condition at one instant (the prediction holds for one airspeed, stopper stowed)."""
        if t_ns < self.start_ns:
            return
        r = self.airspeed_range_m_s
        if airspeed_m_s < r[0]:
            r[0] = airspeed_m_s
        if airspeed_m_s > r[1]:
            r[1] = airspeed_m_s
        if stopper_position > self.stopper_max:
            self.stopper_max = stopper_position
        if stopper_position < self.stopper_min:
            self.stopper_min = stopper_position

    def summary(self) -> dict[str, Any]:
        """RMS per laser and per output over the window (None where nothing was summed)."""

        def rms(ss: float, n: int) -> float | None:
            return math.sqrt(ss / n) if n else None

        span = (
            None if self.first_ns is None or self.last_ns is None else (self.last_ns - self.first_ns) * 1e-9
        )
        return {
            "start_s": self.start_ns * 1e-9,
            "span_s": span,
            "laser_rms_m": {
                nm: rms(s, k)
                for nm, s, k in zip(self.laser_names, self._laser_ss, self._laser_n, strict=True)
            },
            "laser_samples": dict(zip(self.laser_names, self._laser_n, strict=True)),  # the RMS's (finite)
            "laser_out_of_range": dict(zip(self.laser_names, self._laser_out, strict=True)),
            "laser_faulted": dict(zip(self.laser_names, self._laser_nan, strict=True)),
            "invalid_readings": self.invalid_readings,
            "output_rms": {
                nm: rms(float(s), self.output_samples)
                for nm, s in zip(self.output_names, self._out_ss, strict=True)
            },
            "output_samples": self.output_samples,
            "airspeed_min_m_s": None
            if math.isinf(self.airspeed_range_m_s[0])
            else self.airspeed_range_m_s[0],
            "airspeed_max_m_s": None
            if math.isinf(self.airspeed_range_m_s[1])
            else self.airspeed_range_m_s[1],
            "stopper_position_max": self.stopper_max,
            "stopper_position_min": self.stopper_min if self.stopper_min <= self.stopper_max else None,
        }
