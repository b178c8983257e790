"""Actuator limits and dynamics between the controller's command and the model's input.

- Piezo amplifier (``piezo_*`` inputs): output follows the command at most at ``slew_rate_v_s`` (the
  amplifier's slew rate) and saturates at ``+/- limit`` (default 200 V).
- Flap servo command (``flap``): the wing model carries the servo dynamics in its states; the command is
  limited to ``+/- 1 deg`` and rate limited (``rate_limit`` rad/s).

Each channel is a saturated rate limiter stepped once per plant step; the result is held over the step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ActuatorBank", "ActuatorSpec", "default_actuator_spec"]


@dataclass(frozen=True)
class ActuatorSpec:
    """Limit (same unit as the input) and rate limit (unit per second) of one channel."""

    name: str
    limit: float
    rate_limit_per_s: float


def default_actuator_spec(
    name: str,
    *,
    piezo_limit_v: float = 200.0,
    piezo_slew_v_s: float = 4.0e4,
    flap_limit_rad: float = math.radians(1.0),
    flap_rate_rad_s: float = math.radians(60.0),
) -> ActuatorSpec:
    """Defaults for a model input name (piezo* in V, flap/te_flap/le_flap in rad, others unlimited)."""
    if name.startswith("piezo") or name.startswith("strain"):
        return ActuatorSpec(name, piezo_limit_v, piezo_slew_v_s)
    if name.endswith("flap"):
        return ActuatorSpec(name, flap_limit_rad, flap_rate_rad_s)
    return ActuatorSpec(name, math.inf, math.inf)


class ActuatorBank:
    """All input channels of the plant, in the model's input order.

    The per-step update runs on Python floats (a plant has at most a handful of inputs; NumPy's per-call
    overhead would dominate); :attr:`applied` is a NumPy array updated in place for the integrator.
    """

    def __init__(self, specs: Sequence[ActuatorSpec]) -> None:
        self.specs = tuple(specs)
        self.names = [s.name for s in specs]
        self._lim = [float(s.limit) for s in specs]
        self._rate = [float(s.rate_limit_per_s) for s in specs]
        self.command = np.zeros(len(specs))
        self.applied = np.zeros(len(specs))
        self._cmd = [0.0] * len(specs)
        self._out = [0.0] * len(specs)
        self.saturations = 0
        self.limited_steps = 0  # steps in which a channel was at its limit or its rate limit
        self.last_limited = False  # the latest step was one of them

    def set_command(self, values: NDArray[np.float64]) -> None:
        """New command vector (model input order); NaN entries are ignored (hold the previous command)."""
        for i in range(len(self._cmd)):
            v = float(values[i])
            if math.isfinite(v):
                self._cmd[i] = v
                self.command[i] = v

    def step(self, dt_s: float) -> NDArray[np.float64]:
        """Advance one step; returns the applied vector (a view, do not keep)."""
        out = self._out
        sat = lim_hit = False
        for i, c in enumerate(self._cmd):
            lim = self._lim[i]
            if c >= lim:  # at the limit counts: the controller clips its command to the same limit
                c, sat = lim, True
            elif c <= -lim:
                c, sat = -lim, True
            d = c - out[i]
            dmax = self._rate[i] * dt_s
            if d > dmax:
                d, lim_hit = dmax, True
            elif d < -dmax:
                d, lim_hit = -dmax, True
            if d != 0.0:
                out[i] += d
                self.applied[i] = out[i]
        if sat:
            self.saturations += 1
        if sat or lim_hit:
            self.limited_steps += 1
        self.last_limited = sat or lim_hit
        return self.applied
