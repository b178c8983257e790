"""The run-time LQG compensator the controller node executes once per sample.

One step (current-estimate form, the sample just taken is used; see :mod:`wingtunnel.control.design`)::

    innovation  e  = y - C xb                  (entries of missing sensors set to 0)
    estimate    xh = xb + M_S e                (M_S: update gain of the sensor subset S that delivered)
    command     u  = -K xh
    limits      u  = clip(u, u_prev - r dt, u_prev + r dt)      rate limit r per actuator
                u  = clip(u, -u_limit, u_limit)                  saturation
    prediction  xb = Phi xh + Gamma u          (the command actually applied: anti-windup)

Every array is allocated in the constructor; a step runs its products as NumPy kernels with ``out=``
arguments and allocates no array (the per-actuator limits and the sensor mask are read as a few Python
floats and flags). ``step`` returns the compensator's own command buffer: copy it if you keep it past the
next call. A node that applies something else than the returned command (safety clamp, actuator fault) calls
:meth:`LQGCompensator.output` and then :meth:`LQGCompensator.advance` with the command really applied.

If the estimate ever becomes non-finite (garbage input with the loop open) it is restarted from zero and the
command is 0 for that step (:attr:`LQGCompensator.divergences` counts it): the compensator never emits NaN.

Missing samples: pass ``valid`` (bool array over the sensors, or the bit mask ``sum(2^i)`` of the valid
sensors as an ``int``). A non-finite value in ``y`` is treated as missing too.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wingtunnel.control.design import LQGDesign
from wingtunnel.errors import DesignError

__all__ = ["MATRIX_NAMES", "LQGCompensator"]

FloatArray = NDArray[np.float64]

#: Matrices a compensator holds and a gain schedule interpolates, with their LQGDesign attribute names.
MATRIX_NAMES = ("Phi", "Gamma", "C", "K", "M", "u_limit", "rate_limit_per_s")


class LQGCompensator:
    """Discrete LQG compensator with saturation, rate limits, anti-windup and missing-sample handling.

    Parameters
    ----------
    design
        Result of :func:`wingtunnel.control.design.design_lqg` (or one point of a gain schedule).

    Attributes
    ----------
    actuators, sensors
        Input names of the command vector and output names of the measurement vector, in order.
    rate_hz
        The rate the design is for; call :meth:`step` at exactly this rate.
    matrices
        The arrays the step uses (``MATRIX_NAMES``); a gain schedule writes interpolated values into them in
        place (:meth:`wingtunnel.control.schedule.GainSchedule.interpolate_into`).
    """

    def __init__(self, design: LQGDesign) -> None:
        self.actuators: tuple[str, ...] = tuple(design.actuators)
        self.sensors: tuple[str, ...] = tuple(design.sensors)
        self.state_names: tuple[str, ...] = tuple(design.state_names)
        self.rate_hz = float(design.rate_hz)
        self.dt_s = 1.0 / self.rate_hz
        n, m, p = design.Phi.shape[0], design.Gamma.shape[1], design.C.shape[0]
        self.n_states, self.n_inputs, self.n_sensors = n, m, p
        self.matrices: dict[str, FloatArray] = {k: np.array(getattr(design, k), dtype=float, copy=True)
                                                for k in MATRIX_NAMES}
        mm = self.matrices
        self._Phi, self._Gamma, self._C, self._K = mm["Phi"], mm["Gamma"], mm["C"], mm["K"]
        self._M_all = mm["M"]
        self._M = [self._M_all[i] for i in range(2 ** p)]  # views made once
        self._u_limit = mm["u_limit"]
        self._rate = mm["rate_limit_per_s"]
        self._full = 2 ** p - 1
        self._invalid = [np.array([not (b >> i & 1) for i in range(p)], dtype=bool) for b in range(2 ** p)]
        self._zeros_p = np.zeros(p)
        self._xb = np.zeros(n)
        self._xu = np.zeros(n + m)          # [xh; u] so that the time update is one product
        self._xh = self._xu[:n]
        self._u = self._xu[n:]
        self._PG = np.zeros((n, n + m))      # [Phi Gamma]
        self._negK = np.zeros((m, n))
        self._tmp_n = np.zeros(n)
        self._yp = np.zeros(p)
        self._e = np.zeros(p)
        self._finite = np.ones(p, dtype=bool)
        self._u_prev = np.zeros(m)
        self._du_list: list[float] = [0.0] * m  # the limits as Python floats (refresh)
        self._limit_list: list[float] = [0.0] * m
        self.refresh()
        self.steps = 0
        self.missing_samples = 0
        self.divergences = 0
        self.last_valid_bits = self._full

    # ------------------------------------------------------------------ state
    def reset(self, x0: ArrayLike | None = None, u0: ArrayLike | None = None) -> None:
        """Zero (or set) the prior estimate and the previous command; clear the counters."""
        self._xb[:] = 0.0 if x0 is None else np.asarray(x0, dtype=float)
        self._u_prev[:] = 0.0 if u0 is None else np.asarray(u0, dtype=float)
        self._u[:] = self._u_prev
        self._xh[:] = self._xb
        self.steps = self.missing_samples = self.divergences = 0

    @property
    def estimate(self) -> FloatArray:
        """Current a-posteriori state estimate ``xh`` (a view; valid after :meth:`output`)."""
        return self._xh

    @property
    def prior(self) -> FloatArray:
        """Prior estimate ``xb`` for the next sample (a view)."""
        return self._xb

    @property
    def command(self) -> FloatArray:
        """Last command (a view)."""
        return self._u

    # ------------------------------------------------------------------ step
    def step(self, y: FloatArray, valid: FloatArray | int | None = None) -> FloatArray:
        """Measurement ``y`` (in :attr:`sensors` order) -> limited command ``u`` (same buffer every call)."""
        u = self.output(y, valid)
        self.advance(u)
        return u

    def output(self, y: FloatArray, valid: FloatArray | int | None = None) -> FloatArray:
        """Measurement update and limited command, without the time update (then call :meth:`advance`)."""
        if valid is None:
            bits = self._full
        elif isinstance(valid, int | np.integer):
            bits = int(valid) & self._full
        else:
            bits = 0
            flags = valid.tolist() if isinstance(valid, np.ndarray) else valid
            for i in range(self.n_sensors):  # p <= 8 flags: Python reads beat NumPy element reads
                if flags[i]:
                    bits |= 1 << i
        e = self._e
        np.dot(self._C, self._xb, out=self._yp)
        np.subtract(y, self._yp, out=e)
        if not math.isfinite(np.dot(e, e)):
            np.isfinite(e, out=self._finite)
            for i in range(self.n_sensors):
                if not self._finite[i]:
                    bits &= ~(1 << i)
        if bits != self._full:
            np.copyto(e, self._zeros_p, where=self._invalid[bits])
            self.missing_samples += 1
        self.last_valid_bits = bits
        np.dot(self._M[bits], e, out=self._tmp_n)
        np.add(self._xb, self._tmp_n, out=self._xh)
        u = self._u
        np.dot(self._negK, self._xh, out=u)
        if not math.isfinite(np.dot(u, u)):
            # the estimate diverged (e.g. garbage measurements with the loop open): restart it, command 0
            self._xb[:] = 0.0
            self._xh[:] = 0.0
            u[:] = 0.0
            self.divergences += 1
        # rate limit, then saturation: per actuator in Python floats (m <= 3: six NumPy calls on 2-element
        # arrays cost ~4x this); for every command this can produce (finite, limits > 0) the same IEEE
        # results as np.maximum / np.minimum
        du, limit = self._du_list, self._limit_list
        for i, (v, prev) in enumerate(zip(u.tolist(), self._u_prev.tolist(), strict=True)):
            lo = prev - du[i]
            if v < lo:
                v = lo
            hi = prev + du[i]
            if v > hi:
                v = hi
            lim = limit[i]
            if v < -lim:
                v = -lim
            if v > lim:
                v = lim
            u[i] = v
        return u

    def advance(self, u_applied: FloatArray) -> None:
        """Time update with the command actually applied (anti-windup)."""
        if u_applied is not self._u:
            np.copyto(self._u, u_applied)
        np.dot(self._PG, self._xu, out=self._xb)
        np.copyto(self._u_prev, self._u)
        self.steps += 1

    # ------------------------------------------------------------------ matrices
    def load(self, design: LQGDesign) -> None:
        """Copy another design's matrices into this compensator (same actuators, sensors, states and rate)."""
        if (tuple(design.actuators) != self.actuators or tuple(design.sensors) != self.sensors
                or tuple(design.state_names) != self.state_names or float(design.rate_hz) != self.rate_hz):
            raise DesignError("compensator: design has other actuators, sensors, states or rate")
        for k in MATRIX_NAMES:
            np.copyto(self.matrices[k], getattr(design, k))
        self.refresh()

    def refresh(self) -> None:
        """Recompute the derived arrays after :attr:`matrices` were written in place (gain schedules do)."""
        n = self.n_states
        self._PG[:, :n] = self._Phi
        self._PG[:, n:] = self._Gamma
        np.negative(self._K, out=self._negK)
        self._du_list[:] = (self._rate * self.dt_s).tolist()  # rate limit per step
        self._limit_list[:] = self._u_limit.tolist()
