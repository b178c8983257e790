"""Actuator limits and dynamics between the controller's command and the model's input.

- Piezo amplifier (``piezo_*`` inputs): output follows the command at most at the amplifier's slew rate
  and saturates at ``+/- limit`` (defaults 2e5 V/s and 200 V, :func:`model_actuator_specs`).
- Flap servo command (``flap``): the wing model carries the servo dynamics in its states; the command is
  limited to ``+/- 1 deg`` and rate limited (10 rad/s by default).

Each channel is a saturated rate limiter stepped once per plant step; the result is held over the step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ActuatorBank", "ActuatorSpec", "model_actuator_specs"]


@dataclass(frozen=True)
class ActuatorSpec:
    """Limit (same unit as the input) and rate limit (unit per second) of one channel."""

    name: str
    limit: float
    rate_limit_per_s: float


def model_actuator_specs(ss: Any, overrides: Mapping[str, Any] | None = None) -> list[ActuatorSpec]:
    """Limits per model input (in ``ss.input_names`` order) — the ones the control design assumes (one
    source of truth): the model's own (``meta`` ``input_limit`` / ``flap_limit_rad`` ...,
    :func:`wingtunnel.control.weights.model_limits`), else the control package's ``ACTUATOR_MAXIMA`` /
    ``DEFAULT_RATE_LIMITS``; ``overrides`` (the plant node's ``piezo_limit_v``, ``piezo_slew_v_s``,
    ``flap_limit_rad``, ``flap_rate_rad_s``; ``None`` or absent: the model's) on top.

    Until the twentieth session a simulator built without specs (the safety batch's) fell back to a second
    set of defaults (piezo slew 4e4 V/s, flap 60 deg/s) instead of the design's 2e5 V/s and 10 rad/s.
    """
    from wingtunnel.control.weights import ACTUATOR_MAXIMA, DEFAULT_RATE_LIMITS, model_limits

    o = overrides or {}
    lim, rate = model_limits(ss)
    out = []
    for name in ss.input_names:
        limit = lim.get(name, ACTUATOR_MAXIMA.get(name, math.inf))
        slew = rate.get(name, DEFAULT_RATE_LIMITS.get(name, math.inf))
        if name.startswith("piezo"):
            limit = o["piezo_limit_v"] if o.get("piezo_limit_v") is not None else limit
            slew = o["piezo_slew_v_s"] if o.get("piezo_slew_v_s") is not None else slew
        elif name.endswith("flap"):
            limit = o["flap_limit_rad"] if o.get("flap_limit_rad") is not None else limit
            slew = o["flap_rate_rad_s"] if o.get("flap_rate_rad_s") is not None else slew
        out.append(ActuatorSpec(name, float(limit), float(slew)))
    return out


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
