"""stopper node with the safety package's Supervisor (``logic: supervisor``).

Same topics as the first version (:mod:`wingtunnel.nodes.stopper`) plus the supervisor's inputs: laser
readings (displacement from the Range convention), ``/tunnel/airspeed``, ``/wing/command`` arrivals
(controller watchdog; only commands the plant would apply, :mod:`wingtunnel.nodes.commands`), the
controller's ``/diagnostics`` (``mode`` off -> controller off; level OK -> healthy) and ``/stopper/state``.

The callbacks only note what arrived (a controller status too: its mode and health go into the next step);
the supervisor is stepped **once per plant sample**: when every
monitored sensor's reading of one sample instant is in (or a reading of another instant arrives before the
set is complete: a lost sample, or a watchdog tick or manual deploy that took part of the set), with
everything that arrived since the previous step — as
:func:`wingtunnel.safety.harness.run_case` (and so ``safety-batch``) steps it. A timer every
``tick_period_s``, kicked by every step, steps it when no step came for a period, so its watchdogs expire on
time even when the lasers stop — from the first laser sample or the plant's first airspeed on (lasers
that never deliver in a run are a sensor timeout), so that processes starting in any order do not look
like a sensor dropout — until the plant reports ``finished`` in its ``/diagnostics`` (the end of
the simulated run): from then on the supervisor is no longer stepped, so that the plant process exiting is
not taken for a sensor dropout (a deploy after the run would be reported as the session's). The
configuration is :func:`wingtunnel.safety.harness.model_safety_config` of the node's model (stowed flutter
speed and frequency -> airspeed trigger and growth band; tip sensors for growth), the node's displacement
limit and speed-down target, then the ``safety`` parameter mapping on top (safety schema keys).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from wingtunnel.msgs import topics as tp
from wingtunnel.nodes.commands import command_values, input_index
from wingtunnel.nodes.models import (
    check_monitored,
    laser_names,
    load_node_model,
    published_lasers,
    waking_sensor,
)
from wingtunnel.nodes.stopper import StopperPorts, effective_displacement
from wingtunnel.nodes.timing import LoopTimer, timer_lateness_ns
from wingtunnel.transport.port import Node

__all__ = ["SupervisorStopperNode", "supervisor_config"]


def _merge(dst: dict[str, Any], src: Mapping[str, Any]) -> dict[str, Any]:
    for k, v in src.items():
        if isinstance(v, Mapping) and isinstance(dst.get(k), dict):
            _merge(dst[k], v)
        else:
            dst[k] = dict(v) if isinstance(v, Mapping) else v
    return dst


def supervisor_config(params: dict[str, Any], sensors: list[str]) -> dict[str, Any]:
    """The Supervisor configuration for the node parameters (see module docstring)."""
    from wingtunnel.safety.harness import model_safety_config

    limit, persist = effective_displacement(params)
    cfg, _ = model_safety_config(load_node_model(params["model"], params["model_overrides"]), limit_m=limit)
    cfg["sensors"] = list(sensors)
    cfg["displacement"]["persistence_samples"] = persist
    growth = cfg.setdefault("growth", {})
    growth["sensors"] = [s for s in growth.get("sensors", sensors) if s in sensors] or list(sensors)
    cfg.setdefault("speed_down", {})["target_airspeed_m_s"] = params["speed_down_target_m_s"]
    # the plant's laser period and stopper travel (a supervisor at its 1 kHz default saw every sample of
    # slower lasers as a gap, and the growth estimate never updated; its deploy timeout ignored a slower
    # stopper): the decimation keeps the decimated rate near 200 Hz (5 at 1 kHz, the default)
    fs = 1e9 / params["sensor_period_ns"]
    cfg["sample_rate_hz"] = fs
    growth["decimation"] = max(1, round(fs / 200.0))
    travel = params["stopper_travel_time_s"]
    cfg["stopper"] = {"travel_time_s": travel, "deploy_timeout_s": 5.0 * travel}
    return _merge(cfg, params["safety"])


class SupervisorStopperNode:
    def __init__(self, node: Node, params: dict[str, Any]) -> None:
        from wingtunnel.safety.supervisor import Supervisor

        self.node = node
        self.p = params
        # the monitored sensors only (the session's tip lasers): half the callbacks of every laser
        sensors = (
            list(params["monitored_sensors"])
            or list(params["sensors"])
            or laser_names(params["model"], params["model_overrides"])
        )
        # a monitored sensor the plant does not publish would never step the supervisor: no trigger at all
        where = f"{node.name}.monitored_sensors"
        check_monitored(params["monitored_sensors"], published_lasers(params), where)
        self.sup = Supervisor(supervisor_config(params, sensors))
        self.sensors = list(self.sup.sensors)
        # inputs since the previous step (fixed buffers)
        n = len(self.sensors)
        self._m = np.zeros(n)
        self._t_s = np.zeros(n)
        self._present = np.zeros(n, dtype=bool)
        self._n_present = 0
        self._set_k = 0  # sample instant of the readings present (when _n_present > 0)
        self._command = False
        self._command_t_s = 0.0
        # a command feeds the controller watchdog only if the plant would apply it (nodes.commands)
        self._inputs = input_index(params["model"], params["model_overrides"])
        self.commands_received = 0  # such commands that reached this node (summary)
        self.commands_rejected = 0  # the others
        self._airspeed: float | None = None
        self._stopper_position: float | None = None
        self._controller_on: bool | None = None
        self._controller_healthy: bool | None = None
        self._last_step_ns = -(1 << 62)

        self.ports = StopperPorts(node, params)
        # the other inputs go into the next step (a laser set or the watchdog tick wakes the node, at least
        # every tick_period_s): they do not wake it themselves, nor step the supervisor (a command arrival or
        # a controller status is noted up to a tick late), so no dispatch order at a wake-up splits a sample
        # set; a set split anyway is closed by the next instant's reading (test_stopper_wake_order)
        self.ports.subscribe("/tunnel/airspeed", self._on_airspeed, wake=False)
        self.ports.subscribe("/wing/command", self._on_command, wake=False)
        self.ports.subscribe("/diagnostics", self._on_diagnostics, wake=False)
        self.ports.subscribe("/stopper/state", self._on_stopper_state, wake=False)
        # the set's last laser wakes the node; the others are dispatched just before it (waking_sensor)
        waking = waking_sensor(self.sensors, published_lasers(params))
        for sensor in self.sensors:
            self.ports.subscribe(tp.laser_topic(sensor), self._make_laser_cb(sensor),
                                 wake=waking in (None, sensor))
        self._deployed = False
        self._speed_sent = False
        self.run_over = False
        self.readings = 0
        self.steps = 0
        self._last_stamp_ns: int | None = None
        self._first_stamp_ns: int | None = None
        self._run_started = False
        self.deploy_stamp_ns: int | None = None
        self.deploy_t_ns: int | None = None
        self.ports.start(self._on_trigger, self._on_reset)
        # the watchdog timer is kicked (reset) by every step: it fires only when no step came for a tick
        self._tick_ns = round(params["tick_period_s"] * 1e9)
        self.timer = node.create_timer(params["tick_period_s"], self._on_watchdog)
        # /safety/state and /diagnostics on their own period; the loop figures are this loop's
        self.loop = LoopTimer(round(params["state_period_s"] * 1e9))
        self._diag_every = max(1, round(params["diagnostics_period_s"] / params["state_period_s"]))
        self._tick = 0
        self.state_timer = node.create_timer(params["state_period_s"], self._on_state_timer)

    # -- inputs -------------------------------------------------------------------------------------------
    def _now_s(self) -> float:
        return self.node.now_ns() * 1e-9

    def _make_laser_cb(self, sensor: str) -> Any:
        i = self.sensors.index(sensor)
        m, t_s, present = self._m, self._t_s, self._present
        n = len(self.sensors)
        isfinite = math.isfinite
        now_ns = self.node.now_ns
        step = self._step_inputs_now  # run_over is checked first
        fs = self.sup.sample_rate_hz

        def cb(msg: Any) -> None:
            if self.run_over:
                return
            self.readings += 1
            st = msg.header.stamp
            stamp = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            ts = stamp * 1e-9
            k = round(ts * fs)  # the reading's sample instant (as the growth monitor counts them)
            if self._n_present and (present[i] or k != self._set_k):
                # this sensor's next sample, or another instant's, before the set was complete (a lost sample,
                # or a step that took part of the set): step with what is in, so the next set starts whole
                step(now_ns() * 1e-9)
            self._set_k = k
            r = float(msg.range)
            # displacement (safety.supervisor.displacement_from_range): +/-inf and nan pass through
            m[i] = r - 0.5 * (float(msg.min_range) + float(msg.max_range)) if isfinite(r) else r
            t_s[i] = ts
            if stamp > (self._last_stamp_ns or 0):
                self._last_stamp_ns = stamp
                if self._first_stamp_ns is None:
                    self._first_stamp_ns = stamp
            present[i] = True
            self._n_present += 1
            if self._n_present == n:
                step(now_ns() * 1e-9)

        return cb

    def _on_airspeed(self, msg: Any) -> None:
        v = float(msg.twist.linear.x)
        if not self._run_started:
            # the plant publishes the airspeed only once its simulation runs: laser samples stamped before
            # the first airspeed are the frozen readings of its hold at t = 0 (no motion yet)
            self._run_started = True
            st = msg.header.stamp
            if self._first_stamp_ns is not None and self._first_stamp_ns < int(st.sec) * 1_000_000_000 + int(
                    st.nanosec):
                self.sup.restart_monitoring()
        if math.isfinite(v):
            self._airspeed = v

    def _on_command(self, msg: Any) -> None:
        if not command_values(msg, self._inputs):
            self.commands_rejected += 1
            return
        self.commands_received += 1
        self._command = True
        self._command_t_s = self._now_s()

    def _on_diagnostics(self, msg: Any) -> None:
        for st in msg.status:
            if str(st.hardware_id) == "plant_sim":
                if any(kv.key == "finished" and kv.value == "true" for kv in st.values) and not self.run_over:
                    self.run_over = True
                    self.node.log("info", "plant finished the run: safety monitoring stopped")
                continue
            if not str(st.name).startswith("controller"):
                continue
            mode = next((kv.value for kv in st.values if kv.key == "mode"), None)
            if mode is not None:  # for the next step, like every input but the lasers' sets
                self._controller_on = mode != "off"
            self._controller_healthy = int(st.level) == 0

    def _on_stopper_state(self, msg: Any) -> None:
        for name, value in zip(msg.name, msg.position, strict=False):
            if name == "stopper_position" and math.isfinite(value):
                self._stopper_position = float(value)

    def _step(self, t_s: float, **inputs: Any) -> None:
        """One supervisor step now with ``inputs`` (and whatever else arrived since the previous step), until
        the plant's run is over."""
        if not self.run_over:
            self._step_inputs_now(t_s, **inputs)

    def _step_inputs_now(self, t_s: float, **inputs: Any) -> None:
        lasers = self._n_present > 0
        out = self.sup.step(
            t_s,
            laser_m=self._m if lasers else None,
            laser_present=self._present if lasers else None,
            laser_t_s=self._t_s if lasers else None,
            airspeed_m_s=self._airspeed,
            command=self._command,
            command_t_s=self._command_t_s if self._command else None,
            stopper_position=self._stopper_position,
            controller_on=self._controller_on,
            controller_healthy=self._controller_healthy,
            **inputs,
        )
        self._present.fill(False)
        self._n_present = 0
        self._command = False
        self._airspeed = None
        self._stopper_position = None
        self._controller_on = None
        self._controller_healthy = None
        self._last_step_ns = round(t_s * 1e9)
        self.steps += 1
        self.timer.reset()  # kick the watchdog timer
        self._handle(out)

    def _on_trigger(self, request: Any, response: Any) -> Any:
        was = self._deployed
        self._step_inputs_now(self._now_s(), manual_deploy=True)  # a manual deploy goes through after the run
        response.success = bool(self._deployed and not was)
        response.message = "stopper deploy commanded" if response.success else f"state {self.sup.state}"
        return response

    def _on_reset(self, request: Any, response: Any) -> Any:
        """``/stopper/reset``: an explicit reset of the latched deploy (refused while a condition holds)."""
        out = self.sup.step(self._now_s(), reset=True)
        self._handle(out)
        refused = next((e for e in out.new_events if e.kind == "reset_refused"), None)
        accepted = any(e.kind == "reset" for e in out.new_events)
        response.success = accepted
        if accepted:
            response.message = "reset: armed"
        elif refused is not None:
            response.message = f"reset refused: {refused.detail} ({refused.cause})"
        else:
            response.message = f"nothing to reset (state {self.sup.state})"
        return response

    def _handle(self, out: Any) -> None:
        if (out.deploy == self._deployed and not out.new_events
                and (self._speed_sent or not out.speed_down or out.speed_request_m_s is None)):
            return  # nothing changed (almost every step)
        now = self.node.now_ns()
        if out.deploy and not self._deployed:
            self._deployed = True
            self.deploy_t_ns = now
            self.deploy_stamp_ns = self._last_stamp_ns
            self.ports.command(now, True)
            self.node.log("warn", f"stopper deploy: {out.cause}")
        elif not out.deploy and self._deployed:  # an accepted reset: retract
            self._deployed = False
            self.ports.command(now, False)
        if not out.speed_down:
            # the supervisor's speed-down ended (an accepted reset, a fault-only one included: clearing the
            # flag only on a retract left it set, and the next deploy sent no speed request): re-armed
            self._speed_sent = False
        elif not self._speed_sent and out.speed_request_m_s is not None:
            self._speed_sent = True
            self.ports.speed_request(now, out.speed_request_m_s)
        if out.new_events:
            self._publish_state(now)

    def _publish_state(self, now: int) -> None:
        level = 0 if self.sup.state == "armed" else 2 if self.sup.state == "fault" else 1
        message = self.sup.state + (f": {self.sup.cause}" if self.sup.cause else "")
        self.ports.state(now, dict(self.sup.status_values()), level, message)

    def _on_watchdog(self) -> None:
        """No step for a tick (the lasers stopped, or have not started): step so the watchdogs expire on
        time. The session starts with the first laser sample or the plant's first airspeed (its run has
        started: lasers that never deliver are a sensor timeout; nodes start in any order) and ends with the
        plant's run."""
        now = self.node.now_ns()
        started = self.readings or self._run_started
        if started and not self.run_over and now - self._last_step_ns >= self._tick_ns:
            self._step(self._now_s())

    def _on_state_timer(self) -> None:
        now = self.node.now_ns()
        if not self.ports.periodic_open(now):
            return
        self.loop.begin(now, timer_lateness_ns(self.state_timer))
        self._tick += 1
        self._publish_state(now)
        if self._tick % self._diag_every == 0:
            self.publish_diagnostics(now)
        self.loop.end(self.node.now_ns())

    def publish_diagnostics(self, now: int) -> None:
        self.ports.diagnostics(now, self.summary())

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "logic": "supervisor",
            "readings": self.readings,
            "deployed": self._deployed,
            "cause": self.sup.cause,
            "state": self.sup.state,
            "deploy_t_ns": self.deploy_t_ns,
            # header stamp of the newest laser sample at the deploy: the deploy "to the sample", comparable
            # with a recording whatever the replay's wall clock
            "deploy_stamp_ns": self.deploy_stamp_ns,
            "run_over": self.run_over,
            "steps": self.steps,
        }
        out.update(self.loop.summary())
        return out

    def close(self) -> dict[str, Any]:
        self.timer.cancel()
        self.state_timer.cancel()
        out = self.summary()
        out["events"] = self.sup.event_dicts()
        # the controller watchdog is armed by the first command: a stopper that never heard the controller
        # cannot see it stop (seen: two secure participants on one host that never discovered each other)
        out["commands_received"] = self.commands_received
        out["commands_rejected"] = self.commands_rejected
        return self.ports.close_summary(out)
