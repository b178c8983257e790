"""What the controller node needs from a compensator, and how it finds one.

A :class:`Schedule` owns the designs; it hands out one :class:`Compensator` (created once, so its state
estimate survives schedule changes — the models' states keep their meaning across conditions) and writes the
matrices for the current flight condition into it (:meth:`Schedule.update`, airspeed and stopper position;
the control package interpolates linearly between grid points and between stowed and deployed). The node
calls ``step(y, valid)`` once per period with the measurement vector in ``sensor_names`` order
(displacements in m) and the mask of sensors that delivered a new valid sample, and gets the command in
``actuator_names`` order.

``compensator`` parameter of the controller: ``"lqg"`` (:mod:`wingtunnel.nodes.lqg_schedule`, the
control-design package's gain schedule) or ``"module:function"``, a factory ``f(params: dict) -> Schedule``
(tests, plug-ins).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from wingtunnel.errors import ConfigError

__all__ = ["Compensator", "Schedule", "ZeroCompensator", "load_schedule"]


class Compensator(Protocol):
    def reset(self) -> None: ...

    def step(self, y: NDArray[np.float64], valid: NDArray[np.bool_] | None = None) -> NDArray[np.float64]: ...


class Schedule(Protocol):
    sensor_names: Sequence[str]
    actuator_names: Sequence[str]

    def compensator(self) -> Compensator: ...

    def update(self, comp: Compensator, airspeed_m_s: float, stopper_position: float) -> bool | None:
        """Re-interpolate ``comp``; ``False`` when the condition lies outside the schedule's grid (clamped),
        ``None`` when the schedule cannot say."""
        ...


class ZeroCompensator:
    """Mode ``off``: zero command."""

    def __init__(self, n_u: int) -> None:
        self._u = np.zeros(n_u)

    def reset(self) -> None:
        return None

    def step(self, y: NDArray[np.float64], valid: NDArray[np.bool_] | None = None) -> NDArray[np.float64]:
        return self._u


def load_schedule(params: dict[str, Any]) -> Schedule:
    """The schedule named by ``params['compensator']``."""
    ref = params["compensator"]
    if ref == "lqg":
        from wingtunnel.nodes.lqg_schedule import lqg_schedule

        return lqg_schedule(params)
    if ":" not in ref:
        raise ConfigError(f"controller.compensator: expected 'lqg' or 'module:function', got {ref!r}")
    modname, func = ref.split(":", 1)
    try:
        factory = getattr(importlib.import_module(modname), func)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"controller.compensator: cannot import {ref!r} ({exc})") from None
    return factory(params)
