"""The plant simulator: blocks wired explicitly and stepped together on integer-nanosecond time.

Diagram (one step of ``dt_ns``, default 500_000 ns = 2 kHz)::

    tunnel(t) ──V──┐                        ┌── lasers (sampled by the node at 1 kHz)
    stopper(t) ─p──┼─> ZOH model(V, p) ─x,y─┤
    actuators ──u──┤                        └── true state, tip displacement statistics
    gust(t, V) ─w──┘

Each block is a small object with its parameters fixed at construction, its own state, and a ``step``;
the simulator holds the clock and calls them in a fixed order, so a run is a pure function of its inputs
and seeds. Inputs from outside (controller command, stopper command, speed request) are set between steps
with :meth:`PlantSimulator.set_command`, :meth:`command_stopper` and :meth:`request_speed`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wingtunnel.errors import ConfigError
from wingtunnel.model.base import AeroelasticModel
from wingtunnel.sim.actuators import ActuatorBank, ActuatorSpec, model_actuator_specs
from wingtunnel.sim.gust import GustSource, NoGust
from wingtunnel.sim.sensors import LaserSensor, LaserSpec
from wingtunnel.sim.stopper import StopperMechanism
from wingtunnel.sim.tunnel import AirspeedProfile, Tunnel
from wingtunnel.sim.zoh import DiscreteModel, ScheduledDiscretization

__all__ = ["PlantOptions", "PlantSimulator"]

FloatArray = NDArray[np.float64]
_dot, _add, _mul = np.dot, np.add, np.multiply


@dataclass
class PlantOptions:
    """Everything the plant needs besides the model.

    ``lasers``: sensors to simulate (names without the ``laser_`` prefix; default every ``laser_*`` output of
    the model with default parameters). ``actuators``: limits per model input (default from the names).
    ``tip_sensors``: sensors whose displacement is summarised as "tip displacement" (default: the simulated
    lasers whose names start with ``tip``; none of them: no tip figure, :attr:`PlantSimulator.tip_note`
    says why).
    """

    dt_ns: int = 500_000
    profile: AirspeedProfile = field(default_factory=AirspeedProfile)
    speed_down_rate_m_s2: float = 5.0
    gust: GustSource = field(default_factory=NoGust)
    lasers: Sequence[LaserSpec] | None = None
    actuators: Sequence[ActuatorSpec] | None = None
    stopper_travel_time_s: float = 0.1
    seed: int = 0
    airspeed_step_m_s: float = 0.25
    coarse_airspeed_step_m_s: float = 1.0
    stopper_step: float = 0.02
    air_density_kg_m3: float | None = None
    tip_sensors: Sequence[str] | None = None
    initial_state: Sequence[float] | None = None


class PlantSimulator:
    """Aeroelastic plant with tunnel, gust, actuator, stopper and laser blocks."""

    def __init__(self, model: AeroelasticModel, options: PlantOptions | None = None) -> None:
        o = options or PlantOptions()
        if o.dt_ns <= 0:
            raise ValueError("dt_ns must be > 0")
        self.model = model
        self.options = o
        self.dt_ns = int(o.dt_ns)
        self.dt_s = self.dt_ns * 1e-9
        self.tunnel = Tunnel(o.profile, o.speed_down_rate_m_s2)
        self.stopper = StopperMechanism(o.stopper_travel_time_s)
        self.gust = o.gust
        self.sched = ScheduledDiscretization(
            model,
            self.dt_s,
            airspeed_step_m_s=o.airspeed_step_m_s,
            stopper_step=o.stopper_step,
            coarse_airspeed_step_m_s=o.coarse_airspeed_step_m_s,
            air_density_kg_m3=o.air_density_kg_m3,
        )
        v0 = self.tunnel.airspeed(0)
        dm = self.sched.get(v0, 0.0)
        ss = dm.continuous
        self.state_names = ss.state_names
        self.input_names = ss.input_names
        self.output_names = ss.output_names
        laser_outputs = [n[len("laser_") :] for n in ss.output_names if n.startswith("laser_")]
        specs = list(o.lasers) if o.lasers is not None else [LaserSpec(n) for n in laser_outputs]
        for s in specs:
            if s.name not in laser_outputs:
                raise ConfigError(
                    f"lasers: {s.name!r} is not a laser of the model (has: {', '.join(laser_outputs)})"
                )
        rng = np.random.SeedSequence(o.seed)
        seeds = rng.generate_state(len(specs) + 1)
        self.lasers = [LaserSensor(s, int(seeds[i])) for i, s in enumerate(specs)]
        self.laser_names = [s.name for s in specs]
        self._laser_rows = np.array(ss.output_index([f"laser_{n}" for n in self.laser_names]), dtype=int)
        tips = (
            list(o.tip_sensors)
            if o.tip_sensors is not None
            else [n for n in self.laser_names if n.startswith("tip")]
        )
        self.tip_names = tips  # empty: no tip figure (tip_note), rather than other lasers called "tip"
        self._tip_rows = np.array(ss.output_index([f"laser_{n}" for n in self.tip_names]), dtype=int)
        defaults = model_actuator_specs(ss)
        by_name = {a.name: a for a in (o.actuators if o.actuators is not None else defaults)}
        self.actuators = ActuatorBank([by_name.get(d.name, d) for d in defaults])
        n, q = ss.n_states, len(ss.outputs)
        self.x = np.zeros(n) if o.initial_state is None else np.array(o.initial_state, dtype=float)
        if self.x.shape != (n,):
            raise ConfigError(f"initial_state: expected {n} values (the model's states), got {self.x.shape}")
        self.y = np.zeros(q)
        self._tmp = np.zeros(n)
        self._tmp2 = np.zeros(n)
        self._mats_for: DiscreteModel | None = None
        self._Ad = self._Bd = dm.Ad
        self._g: FloatArray | None = None
        self.w = 0.0
        self.t_ns = 0
        self.steps = 0
        self.airspeed_m_s = v0
        self.stopper_position = 0.0
        self._dm: DiscreteModel = dm
        self._dm_flags_for: DiscreteModel | None = None
        self._cond: tuple[float, float, bool] = (v0, 0.0, False)
        self._has_D = self._has_H = False
        self._tip_list = [int(r) for r in self._tip_rows]
        self._laser_list = [int(r) for r in self._laser_rows]
        self._tip_max = 0.0
        self._tip_sumsq = 0.0
        self._window_start_ns = 0  # tip statistics of the window (window()) from here on
        self._win_tip_sumsq = 0.0
        self._win_steps = 0
        self._win_limited0: int | None = None
        self._update_outputs()

    @property
    def window_start_ns(self) -> int:
        """Start of the statistics window (:meth:`window`); setting it restarts the window's sums."""
        return self._window_start_ns

    @window_start_ns.setter
    def window_start_ns(self, t_ns: int) -> None:
        # the sums restart: the outputs computed at construction (t = 0) had already opened a window at 0, so
        # a later start counted the actuators' limited steps from t = 0 over the window's steps only (192 %)
        self._window_start_ns = int(t_ns)
        self._win_tip_sumsq = 0.0
        self._win_steps = 0
        self._win_limited0 = None

    # -- inputs from outside -------------------------------------------------------------------------------
    def set_command(self, values: FloatArray) -> None:
        """Actuator command in model input order (NaN entries keep the previous command)."""
        self.actuators.set_command(values)

    def command_stopper(self, deploy: bool) -> None:
        self.stopper.command(self.t_ns, deploy)

    def request_speed(self, target_m_s: float) -> None:
        self.tunnel.request(self.t_ns, target_m_s)

    # -- stepping -------------------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one internal step."""
        t = self.t_ns
        v = self.tunnel.airspeed(t)
        p = self.stopper.position(t)
        self.airspeed_m_s, self.stopper_position = v, p
        coarse = self.tunnel.request_active  # coarse airspeed grid during a speed-down
        cond = (v, p, coarse)
        if cond != self._cond:  # constant condition: no grid lookup at all
            self._dm = self.sched.get(v, p, coarse)
            self._cond = cond
        dm = self._dm
        if dm is not self._mats_for:
            self._set_matrices(dm)
        u = self.actuators.step(self.dt_s)
        w = self.gust.step(t, v)
        self.w = w
        # x <- Ad x + Bd u (+ Gd w): the same operations (and so the same bits) as
        # ``Ad @ x + Bd @ u + Gd[:, 0] * w``, into preallocated buffers
        tmp = self._tmp
        _dot(self._Ad, self.x, tmp)
        _dot(self._Bd, u, self._tmp2)
        _add(tmp, self._tmp2, tmp)
        g = self._g
        if g is not None:
            _mul(g, w, self._tmp2)
            _add(tmp, self._tmp2, tmp)
        self.x, self._tmp = tmp, self.x
        self.t_ns = t + self.dt_ns
        self.steps += 1
        self._update_outputs()

    def _set_matrices(self, dm: DiscreteModel) -> None:
        self._Ad, self._Bd = dm.Ad, dm.Bd
        self._g = np.ascontiguousarray(dm.Gd[:, 0]) if dm.Gd.shape[1] else None
        self._mats_for = dm

    def advance_to(self, t_ns: int) -> int:
        """Step until ``t_ns`` is reached (returns the number of steps taken)."""
        k = 0
        while self.t_ns + self.dt_ns <= t_ns:
            self.step()
            k += 1
        return k

    def _update_outputs(self) -> None:
        dm = self._dm
        y = self.y
        np.dot(dm.C, self.x, out=y)
        if dm is not self._dm_flags_for:
            self._has_D = bool(np.any(dm.D))
            self._has_H = bool(dm.H.shape[1] and np.any(dm.H))
            self._dm_flags_for = dm
        if self._has_D:
            y += dm.D @ self.actuators.applied
        if self._has_H:
            y += dm.H[:, 0] * self.w
        ms = 0.0
        tips = self._tip_list
        if tips:
            ss = 0.0
            mx = self._tip_max
            yl = y.tolist()  # one conversion instead of a NumPy scalar per row
            for r in tips:
                v = yl[r]
                ss += v * v
                if abs(v) > mx:
                    mx = abs(v)
            self._tip_max = mx
            ms = ss / len(tips)
            self._tip_sumsq += ms
        if self.t_ns >= self._window_start_ns:  # the window counts every step, with a tip laser or not
            if self._win_limited0 is None:  # the window's first output counts the step that led to it
                a = self.actuators
                self._win_limited0 = a.limited_steps - a.last_limited
            self._win_tip_sumsq += ms
            self._win_steps += 1

    # -- outputs --------------------------------------------------------------------------------------------
    @property
    def laser_displacements_m(self) -> FloatArray:
        return self.y[self._laser_rows]

    def read_lasers(self) -> list[float]:
        """One reading per laser (range in m; +/-inf out of range; nan on fault)."""
        yl = self.y.tolist()
        return [s.measure(yl[r]) for r, s in zip(self._laser_list, self.lasers, strict=True)]

    @property
    def tip_max_abs_m(self) -> float | None:
        """Largest absolute tip displacement so far, over the tip sensors (None: no tip sensor, see
        :attr:`tip_note`)."""
        return self._tip_max if self._tip_list else None

    @property
    def tip_rms_m(self) -> float | None:
        """RMS over all steps so far (and over the tip sensors) of the tip displacement (None: no tip sensor,
        see :attr:`tip_note`)."""
        if not self._tip_list:
            return None
        n = self.steps + 1
        return float(np.sqrt(self._tip_sumsq / n))

    @property
    def tip_note(self) -> str | None:
        """Why there is no tip figure (None: there is one, over :attr:`tip_names`)."""
        if self.tip_names:
            return None
        have = ", ".join(self.laser_names) or "none"
        return (f"no tip figure: no tip laser is published (lasers: {have}; the tip lasers are those named "
                "tip*)")

    def window(self) -> dict[str, Any]:
        """Tip RMS (as :attr:`tip_rms_m`, over :attr:`tip_names`; None with :attr:`tip_note` when there is
        no tip sensor) and the fraction of plant steps with an actuator at its limit or rate limit, over the
        steps from :attr:`window_start_ns` on."""
        n = self._win_steps
        lim0 = self._win_limited0
        return {
            "tip_rms_m": math.sqrt(self._win_tip_sumsq / n) if n and self._tip_list else None,
            "tip_names": list(self.tip_names),
            "tip_note": self.tip_note,
            "steps": n,
            "limited_fraction": (self.actuators.limited_steps - lim0) / n if n and lim0 is not None else None,
        }

    @property
    def time_s(self) -> float:
        return self.t_ns * 1e-9
