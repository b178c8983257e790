"""Exact zero-order-hold discretisation of a linear model and a cache of discretisations scheduled on
airspeed and stopper position.

For ``x' = A x + B u + G w`` with ``u`` and ``w`` held constant over one step ``dt``::

    x[k+1] = Ad x[k] + Bd u[k] + Gd w[k],   [Ad  Bd Gd] = top rows of expm([[A, B, G], [0, 0, 0]] dt)

(Van Loan's block exponential). This is exact for the linear part; the only approximation of the plant
simulator is how it follows the flight condition:

**Scheduling.** The continuous model depends on airspeed ``V`` and stopper position ``p``. The plant keeps
the discretisation of the grid point nearest to the current ``(V, p)`` — ``V`` on a grid of
``airspeed_step_m_s`` (default 0.25 m/s, so the model is never more than 0.125 m/s away from the true
airspeed, 0.2 % at 57 m/s; a wing model build costs ~10 ms, so a finer grid makes ramps expensive) and
``p`` on a grid of ``stopper_step`` (default 0.02, i.e. 51 models over the travel). During a
tunnel speed-down (a safety ramp after a deploy) the plant uses the coarse airspeed grid
``coarse_airspeed_step_m_s`` (default 1 m/s), so that the ramp does not rebuild a model every 50 ms. When the
nearest grid point changes, the model is rebuilt (``model.state_space(V_grid, stopper_position=p_grid)``)
and re-discretised, and the result is cached (LRU) so that revisiting a condition is free. The states keep
their physical meaning across conditions (see :mod:`wingtunnel.model.base`), so switching matrices does not
jump the state. :meth:`ScheduledDiscretization.prewarm` builds a list of grid points up front, so that a
real-time run does not pay for model builds inside its loop.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from wingtunnel.model.base import AeroelasticModel
from wingtunnel.model.statespace import NamedStateSpace

__all__ = ["DiscreteModel", "ScheduledDiscretization", "grid_airspeed_m_s", "zoh_discretize"]

FloatArray = NDArray[np.float64]


def zoh_discretize(A: FloatArray, B: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` of ``x' = A x + B u`` over ``dt_s`` (Van Loan).

    Parameters
    ----------
    A
        (n, n) state matrix.
    B
        (n, m) input matrix (stack disturbance columns here too; they are held like inputs).
    dt_s
        Step in seconds, > 0.
    """
    if not dt_s > 0.0:
        raise ValueError(f"dt_s: expected a number > 0, got {dt_s!r}")
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt_s)
    return np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n:])


def grid_airspeed_m_s(airspeed_m_s: float, airspeed_step_m_s: float) -> float:
    """The airspeed of the grid point the plant integrates at (the nearest of ``airspeed_step_m_s``)."""
    return round(max(airspeed_m_s, 0.0) / airspeed_step_m_s) * airspeed_step_m_s


@dataclass(frozen=True)
class DiscreteModel:
    """One discretised flight condition (``Bd`` for inputs, ``Gd`` for disturbances; ``C, D, H`` as given)."""

    Ad: FloatArray
    Bd: FloatArray
    Gd: FloatArray
    C: FloatArray
    D: FloatArray
    H: FloatArray
    airspeed_m_s: float
    stopper_position: float
    continuous: NamedStateSpace


class ScheduledDiscretization:
    """ZOH discretisations of ``model`` on an (airspeed, stopper position) grid, built on demand and cached.

    Parameters
    ----------
    model
        Any :class:`~wingtunnel.model.base.AeroelasticModel`.
    dt_s
        Integration step in seconds.
    airspeed_step_m_s, stopper_step
        Grid spacings; the model used is the nearest grid point (error at most half a step).
    inputs
        Names of the input columns kept (default: all the model's inputs, in the model's order).
    air_density_kg_m3
        Passed to the model (``None``: the model's default).
    max_cached
        LRU size.
    """

    def __init__(
        self,
        model: AeroelasticModel,
        dt_s: float,
        *,
        airspeed_step_m_s: float = 0.25,
        stopper_step: float = 0.02,
        inputs: Iterable[str] | None = None,
        air_density_kg_m3: float | None = None,
        max_cached: int = 512,
        coarse_airspeed_step_m_s: float = 1.0,
    ) -> None:
        if not airspeed_step_m_s > 0 or not 0 < stopper_step <= 1:
            raise ValueError("airspeed_step_m_s must be > 0 and stopper_step in (0, 1]")
        self.model = model
        self.dt_s = float(dt_s)
        self.airspeed_step_m_s = float(airspeed_step_m_s)
        self.stopper_step = float(stopper_step)
        self.inputs = None if inputs is None else list(inputs)
        self.air_density_kg_m3 = air_density_kg_m3
        self.max_cached = int(max_cached)
        self.coarse_factor = max(1, round(coarse_airspeed_step_m_s / airspeed_step_m_s))
        self._cache: OrderedDict[tuple[int, int], DiscreteModel] = OrderedDict()
        self.builds = 0

    def key(self, airspeed_m_s: float, stopper_position: float, coarse: bool = False) -> tuple[int, int]:
        """Grid indices (in fine airspeed steps) of the point nearest to ``(airspeed_m_s, stopper_position)``.

        ``coarse``: nearest point of the coarse airspeed grid (``coarse_factor`` fine steps).
        """
        p = min(max(stopper_position, 0.0), 1.0)
        v = max(airspeed_m_s, 0.0) / self.airspeed_step_m_s
        kv = round(v / self.coarse_factor) * self.coarse_factor if coarse else round(v)
        return (kv, round(p / self.stopper_step))

    def get(self, airspeed_m_s: float, stopper_position: float, coarse: bool = False) -> DiscreteModel:
        """The discretisation for the grid point nearest to the given condition."""
        k = self.key(airspeed_m_s, stopper_position, coarse)
        hit = self._cache.get(k)
        if hit is not None:
            self._cache.move_to_end(k)
            return hit
        return self._build(k)

    def prewarm(self, points: Iterable[tuple[float, float]], coarse: bool = False) -> int:
        """Build the discretisations of ``points`` (airspeed, stopper position) now; return the new count."""
        new = 0
        for v, p in points:
            k = self.key(v, p, coarse)
            if k not in self._cache:
                self._build(k)
                new += 1
        return new

    def _build(self, k: tuple[int, int]) -> DiscreteModel:
        v = k[0] * self.airspeed_step_m_s
        p = min(k[1] * self.stopper_step, 1.0)
        ss = self.model.state_space(v, stopper_position=p, air_density_kg_m3=self.air_density_kg_m3)
        if self.inputs is not None:
            ss = ss.select(inputs=self.inputs)
        m = len(ss.inputs)
        Ad, BGd = zoh_discretize(ss.A, np.hstack([ss.B, ss.G]), self.dt_s)
        assert ss.H is not None
        dm = DiscreteModel(
            Ad=Ad,
            Bd=np.ascontiguousarray(BGd[:, :m]),
            Gd=np.ascontiguousarray(BGd[:, m:]),
            C=np.ascontiguousarray(ss.C, dtype=float),
            D=np.ascontiguousarray(ss.D, dtype=float),
            H=np.ascontiguousarray(ss.H, dtype=float),
            airspeed_m_s=v,
            stopper_position=p,
            continuous=ss,
        )
        self._cache[k] = dm
        self.builds += 1
        if len(self._cache) > self.max_cached:
            self._cache.popitem(last=False)
        return dm
