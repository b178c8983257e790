"""The safety supervisor: every trigger, the watchdogs and the state machine behind one ``step`` call.

It decides alone — from the laser readings, the airspeed, the arrival of controller commands, the
controller's own health report, manual requests and the stopper position — when to deploy the flutter
stopper and ask the tunnel to slow down. No transport: a node (or a replay, or a test) calls
:meth:`Supervisor.step` with what arrived since the previous call; the same inputs give the same
decisions, to the sample.

Example
-------
>>> sup = Supervisor({"sensors": ["tip_le", "tip_te"]})
>>> out = sup.step(0.001, laser_m=[0.001, -0.002], airspeed_m_s=20.0, command=True)
>>> out.state, out.deploy
('armed', False)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from wingtunnel.safety.schema import validate_safety_config
from wingtunnel.safety.state_machine import Event, SafetyStateMachine
from wingtunnel.safety.triggers import AirspeedTrigger, DisplacementLimitTrigger, GrowthTrigger
from wingtunnel.safety.watchdog import CommandWatchdog, SensorWatchdog

__all__ = ["Supervisor", "SupervisorOutput", "displacement_from_range"]

_NO_EVENTS: tuple[Event, ...] = ()


def displacement_from_range(range_m: float, min_range_m: float, max_range_m: float) -> float:
    """Displacement [m] of a ``sensor_msgs/Range`` laser reading: ``range - (min + max) / 2``.

    ``+/-inf`` (out of range, REP 117) and ``nan`` pass through unchanged (the convention of
    :mod:`wingtunnel.sim.sensors`).
    """
    if not math.isfinite(range_m):
        return range_m
    return range_m - 0.5 * (min_range_m + max_range_m)


@dataclass
class SupervisorOutput:
    """What the supervisor decided at one step. The object is reused by the next step: copy what you keep.

    Attributes
    ----------
    t_s
        Time of the step.
    deploy
        Stopper deploy command (latched until an accepted reset).
    speed_down
        Tunnel speed-down requested.
    speed_request_m_s
        Airspeed to ask the tunnel for, or ``None`` when no speed-down is requested.
    state
        ``armed``, ``triggered``, ``deploying``, ``deployed`` or ``fault``.
    cause
        The trigger that caused the deploy (or the fault), or ``None``.
    new_events
        Events of this step (empty tuple when none).
    damping_ratio, frequency_hz, growth_rate_1_s, envelope_growth_1_s, amplitude_m
        Growth estimates of the least damped monitored sensor at the latest evaluation (``nan`` before).
    """

    t_s: float = 0.0
    deploy: bool = False
    speed_down: bool = False
    speed_request_m_s: float | None = None
    state: str = "armed"
    cause: str | None = None
    new_events: tuple[Event, ...] = _NO_EVENTS
    damping_ratio: float = math.nan
    frequency_hz: float = math.nan
    growth_rate_1_s: float = math.nan
    envelope_growth_1_s: float = math.nan
    amplitude_m: float = 0.0


class Supervisor:
    """Flutter-stopper decision logic.

    Parameters
    ----------
    config
        Mapping following :data:`wingtunnel.safety.schema.SAFETY_SCHEMA` (``None`` = defaults). Validated
        here; a bad value raises a one-line :class:`~wingtunnel.errors.ConfigError`.

    Notes
    -----
    Order of processing inside :meth:`step` (fixed, so that replays agree): controller inputs, laser samples,
    airspeed, watchdogs and growth evaluation, manual request, new trigger conditions (in the order manual,
    displacement_limit, growth, airspeed, controller_timeout, sensor_timeout, sensor_invalid), stopper
    feedback, reset request.
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        cfg = validate_safety_config(config)
        self.config = cfg
        self.sensors: tuple[str, ...] = tuple(cfg["sensors"])
        n = len(self.sensors)
        self.sample_rate_hz = float(cfg["sample_rate_hz"])
        self.displacement = DisplacementLimitTrigger(cfg["displacement"], n)
        self.growth = GrowthTrigger(cfg["growth"], self.sensors, self.sample_rate_hz)
        self.airspeed = AirspeedTrigger(cfg["airspeed"])
        self.controller_watchdog = CommandWatchdog(cfg["controller_watchdog"])
        self.sensor_watchdog = SensorWatchdog(cfg["sensor_watchdog"], n)
        self.manual_enabled = bool(cfg["manual"]["enabled"])
        self.speed_down_enabled = bool(cfg["speed_down"]["enabled"])
        self.target_airspeed_m_s = float(cfg["speed_down"]["target_airspeed_m_s"])
        self.machine = SafetyStateMachine(cfg["stopper"])
        self.controller_on: bool | None = None
        self.controller_healthy: bool | None = None
        self._airspeed_m_s = math.nan  # the latest finite airspeed sample
        self._t_ns: int | None = None
        self._t0_ns: int | None = None
        self._controller_grace_ns = round(cfg["controller_watchdog"]["startup_grace_s"] * 1e9)
        self._active: dict[str, bool] = {
            c: False
            for c in (
                "manual",
                "displacement_limit",
                "growth",
                "airspeed",
                "controller_timeout",
                "sensor_timeout",
                "sensor_invalid",
            )
        }
        self._manual = False
        self._out = SupervisorOutput()
        self._one_m = np.zeros(n)
        self._one_valid = np.ones(n, dtype=bool)
        self._one_present = np.zeros(n, dtype=bool)
        self._one_t_s = np.zeros(n)
        self._index = {s: i for i, s in enumerate(self.sensors)}

    # ------------------------------------------------------------------ queries
    @property
    def events(self) -> list[Event]:
        """Every event so far, in order."""
        return self.machine.events

    @property
    def state(self) -> str:
        return self.machine.state

    @property
    def cause(self) -> str | None:
        return self.machine.cause

    @property
    def deploy(self) -> bool:
        return self.machine.deploy

    def event_dicts(self) -> list[dict[str, Any]]:
        """Events as ``{"t_s", "kind", "cause"}`` dicts."""
        return [e.as_dict() for e in self.machine.events]

    def controller_ok(self, t_ns: int) -> bool:
        """Commands fresh, controller not reported off, not reported unhealthy. A controller not heard from
        at all (no command, no status) counts as OK for ``controller_watchdog.startup_grace_s`` after the
        first step: on a distributed start the stopper may discover the controller after the plant did."""
        cw = self.controller_watchdog
        if cw.last_ns is None and self.controller_on is None and self.controller_healthy is None:
            t0 = self._t0_ns
            return t0 is not None and t_ns - t0 <= self._controller_grace_ns
        return cw.fresh(t_ns) and self.controller_on is not False and self.controller_healthy is not False

    def restart_monitoring(self) -> None:
        """The wing's motion starts now: restart the growth estimators and their baselines.

        For a plant that held its simulation at t = 0 before the run (a wall-clock session waits for the
        controller's first command, seconds with its design) and published its frozen readings meanwhile:
        those readings are no motion, and a baseline of seconds of them makes the response building up from
        rest look like growth (windowed RMS over a near-zero baseline). Measured: a 3 s hold before the
        default session's first 4 s (inproc, seeds 1-6, stopper fed offline) deployed on growth 0.2-0.4 s
        into the run in 3 of 6; without the hold in none."""
        self.growth.restart()

    def holding_causes(self) -> list[str]:
        """Trigger conditions true right now (a reset is refused while this is not empty)."""
        out = []
        if self.displacement.holding:
            out.append(self.displacement.cause)
        if self.growth.holding:
            out.append(self.growth.cause)
        if self.airspeed.holding:
            out.append(self.airspeed.cause)
        if self.controller_watchdog.holding:
            out.append(self.controller_watchdog.cause)
        if self.sensor_watchdog.holding_missing:
            out.append("sensor_timeout")
        if self.sensor_watchdog.holding_invalid:
            out.append("sensor_invalid")
        return out

    def status_values(self) -> list[tuple[str, str]]:
        """Key/value pairs for the ``/safety/state`` and ``/diagnostics`` status."""
        o = self._out
        return [
            ("state", self.state),
            ("cause", self.cause or ""),
            ("fault_cause", self.machine.fault_cause or ""),
            ("deploy", str(self.deploy).lower()),
            ("speed_down", str(self.machine.speed_down).lower()),
            ("holding", ",".join(self.holding_causes())),
            ("damping_ratio", f"{o.damping_ratio:.5g}"),
            ("frequency_hz", f"{o.frequency_hz:.5g}"),
            ("growth_rate_1_s", f"{o.growth_rate_1_s:.5g}"),
            ("amplitude_m", f"{o.amplitude_m:.5g}"),
            ("events", str(len(self.events))),
        ]

    # ------------------------------------------------------------------ step
    def step(
        self,
        t_s: float,
        *,
        laser_m: Sequence[float] | np.ndarray | None = None,
        laser_valid: Sequence[bool] | np.ndarray | None = None,
        laser_present: Sequence[bool] | np.ndarray | None = None,
        laser_t_s: Sequence[float] | np.ndarray | None = None,
        airspeed_m_s: float | None = None,
        command: bool = False,
        command_t_s: float | None = None,
        controller_on: bool | None = None,
        controller_healthy: bool | None = None,
        manual_deploy: bool = False,
        reset: bool = False,
        stopper_position: float | None = None,
    ) -> SupervisorOutput:
        """Advance to time ``t_s`` with everything that arrived since the previous step.

        Parameters
        ----------
        t_s
            Time of this step [s] (non-decreasing; simulated or bag time on replay).
        laser_m
            One displacement reading per sensor (order of ``config["sensors"]``), or ``None`` when no laser
            sample arrived. ``+/-inf`` = beyond the measuring range, ``nan`` = invalid.
        laser_valid
            Per sensor: the sensor's own validity flag (default all ``True``).
        laser_present
            Per sensor: a reading arrived in this step (default all ``True`` when ``laser_m`` is given).
        laser_t_s
            Per sensor: sample time stamp [s] (default ``t_s``); sets the sample index ``round(t*fs)`` the
            growth estimator uses to detect lost samples.
        airspeed_m_s
            Airspeed sample, or ``None`` if none arrived.
        command
            A controller command arrived.
        command_t_s
            Arrival time of the latest of those commands (default ``t_s``): a node that steps once per sample
            set keeps the controller watchdog's clock exact to the arrival.
        controller_on
            The controller reports itself on (``True``) or off (``False``); ``None`` = no news.
        controller_healthy
            The controller's diagnostics say OK (``True``) or not (``False``); ``None`` = no news.
        manual_deploy
            A manual deploy request arrived.
        reset
            An explicit reset request arrived (refused while a trigger condition holds).
        stopper_position
            Stopper mass position fraction from the plant (0 stowed .. 1 deployed), or ``None``.
        """
        t_ns = round(t_s * 1e9)
        if self._t_ns is not None and t_ns < self._t_ns:
            t_ns = self._t_ns
        self._t_ns = t_ns
        if self._t0_ns is None:
            self._t0_ns = t_ns
        m = self.machine
        n_before = len(m.events)

        # controller inputs
        if controller_on is not None:
            self.controller_on = bool(controller_on)
            if not controller_on:
                self.controller_watchdog.disarm()
        if controller_healthy is not None:
            self.controller_healthy = bool(controller_healthy)
        if command and self.controller_on is not False:
            # an off controller's (zero) commands do not re-arm the watchdog it disarmed: it may stop
            # sending them without the wing losing anything
            arrived = t_ns if command_t_s is None else min(t_ns, round(command_t_s * 1e9))
            self.controller_watchdog.command(arrived)

        # laser samples
        sw = self.sensor_watchdog
        sw.start(t_ns)
        if laser_m is not None:
            fs = self.sample_rate_hz
            for i in range(len(self.sensors)):
                if laser_present is not None and not laser_present[i]:
                    continue
                v = float(laser_m[i])
                flagged = True if laser_valid is None else bool(laser_valid[i])
                valid = sw.valid(v, flagged)
                sw.sample(i, t_ns, valid)
                self.displacement.push(i, v, flagged)
                ts = t_s if laser_t_s is None else float(laser_t_s[i])
                self.growth.push(i, round(ts * fs), v, valid)

        # airspeed and the periodic checks
        ok = self.controller_ok(t_ns)
        if airspeed_m_s is not None:
            if airspeed_m_s == airspeed_m_s:
                self._airspeed_m_s = float(airspeed_m_s)
            self.airspeed.push(float(airspeed_m_s), ok)
        self.controller_watchdog.update(t_ns)
        ok = self.controller_ok(t_ns)
        self.airspeed.refresh(ok)
        sw.update(t_ns)
        self.growth.update(t_ns)
        if manual_deploy and self.manual_enabled:
            self._manual = True

        # new trigger conditions, fixed order; details are formatted only on a rising edge
        cw = self.controller_watchdog
        if self._rise("manual", self._manual):
            m.trigger(t_ns, "manual", "deploy", "manual request")
        self._manual = False
        if self._rise("displacement_limit", self.displacement.fired):
            m.trigger(t_ns, "displacement_limit", "deploy", self._sensor_detail(self.displacement.sensor))
        if self._rise("growth", self.growth.fired):
            m.trigger(t_ns, "growth", "deploy", self._growth_detail())
        if self._rise("airspeed", self.airspeed.fired):
            m.trigger(
                t_ns,
                "airspeed",
                "deploy",
                f"airspeed {self.airspeed.airspeed_m_s:.4g} m/s > "
                f"{self.airspeed.threshold_m_s:.4g} m/s with the controller not OK",
            )
        if self._rise("controller_timeout", cw.holding):
            m.trigger(t_ns, "controller_timeout", cw.reaction, "no controller command")
        if self._rise("sensor_timeout", sw.holding_missing):
            m.trigger(t_ns, "sensor_timeout", sw.reaction, self._sensors_detail(sw.missing))
        if self._rise("sensor_invalid", sw.holding_invalid):
            m.trigger(t_ns, "sensor_invalid", sw.reaction, self._sensors_detail(sw.invalid))

        m.update(t_ns, stopper_position)
        if reset and m.reset(t_ns, self.holding_causes()):
            self.displacement.reset()
            self.growth.reset()
            self.airspeed.reset()
            self.controller_watchdog.reset()
            for c in self._active:
                self._active[c] = False

        out = self._out
        out.t_s = t_s
        out.deploy = m.deploy
        out.speed_down = m.speed_down and self.speed_down_enabled
        if out.speed_down:
            # a speed-down never asks for more than the airspeed last measured (a target above it sped the
            # tunnel up after a deploy: 71 m/s and a 257 mm tip in a review's session)
            v = self._airspeed_m_s
            target = self.target_airspeed_m_s
            out.speed_request_m_s = target if not v < target else v  # NaN (no airspeed yet): the target
        else:
            out.speed_request_m_s = None
        out.state = m.state
        out.cause = m.cause
        out.new_events = tuple(m.events[n_before:]) if len(m.events) > n_before else _NO_EVENTS
        if self.growth.enabled:
            w = self.growth.worst()
            out.damping_ratio = w.damping_ratio
            out.frequency_hz = w.frequency_hz
            out.growth_rate_1_s = w.growth_rate_1_s
            out.envelope_growth_1_s = w.envelope_growth_1_s
            out.amplitude_m = w.amplitude_m
        return out

    def laser_sample(
        self, t_s: float, sensor: str, value_m: float, *, valid: bool = True, stamp_s: float | None = None
    ) -> SupervisorOutput:
        """:meth:`step` with one reading of one sensor (for nodes that get one message per sensor).

        Parameters
        ----------
        t_s
            Step time (node clock).
        sensor
            Sensor name (one of ``config["sensors"]``).
        value_m
            Displacement [m] (see :func:`displacement_from_range`).
        valid
            The sensor's own validity flag.
        stamp_s
            Sample time stamp (default ``t_s``).
        """
        i = self._index[sensor]
        self._one_present.fill(False)
        self._one_present[i] = True
        self._one_m[i] = value_m
        self._one_valid[i] = valid
        self._one_t_s[i] = t_s if stamp_s is None else stamp_s
        return self.step(
            t_s,
            laser_m=self._one_m,
            laser_valid=self._one_valid,
            laser_present=self._one_present,
            laser_t_s=self._one_t_s,
        )

    # ------------------------------------------------------------------ helpers
    def _rise(self, cause: str, now: bool) -> bool:
        rising = now and not self._active[cause]
        self._active[cause] = now
        return rising

    def _sensor_detail(self, i: int | None) -> str:
        return f"sensor {self.sensors[i]}" if i is not None else ""

    def _sensors_detail(self, mask: np.ndarray) -> str:
        if not mask.any():
            return ""
        return "sensors " + ",".join(s for s, b in zip(self.sensors, mask, strict=True) if b)

    def _growth_detail(self) -> str:
        if not self.growth.fired or self.growth.sensor is None:
            return ""
        k = self.growth.sensor_index.index(self.growth.sensor)
        g = self.growth.monitors[k]
        return (
            f"sensor {self.sensors[self.growth.sensor]} zeta {g.damping_ratio:.4g} "
            f"f {g.frequency_hz:.4g} Hz amplitude {g.amplitude_m:.4g} m"
        )
