"""controller node: runs the scheduled LQG compensator at a fixed rate on the laser readings.

Subscribes ``/wing/laser/<sensor>`` (the compensator's sensors), ``/tunnel/airspeed`` and ``/stopper/state``
(the schedule variables); publishes ``/wing/command`` (JointState, names = actuators, ``header.stamp`` = the
newest sample time used) and ``/diagnostics``.

Each period (default 500 Hz): the newest *valid* reading of every sensor is used; the compensator gets the
mask of sensors that delivered a new sample this period (the others count as ``stale`` and the compensator
uses the update gain of the sensor subset that did deliver). NaN, +/-inf (out of range, REP 117) and readings
with inconsistent range fields are rejected and counted per sensor. The compensator's matrices are
re-interpolated by the schedule when the measured airspeed or the stopper position moved (its state estimate
is kept), so the deployed schedule takes over as the mass travels; ``deploy_switches`` counts crossings of
``deployed_threshold``. Mode ``off`` publishes zero commands (so the plant and the safety node see a live
controller).

On a wall clock (``phase_offset_s`` > 0) the loop's deadlines are moved, once, to just after the late tail of
the samples' arrival; from then on a period's command goes out as soon as every sensor's sample of the
period's instant has arrived (``triggered_commands``), and the deadline computes it only for a period whose
samples are late (``deadline_commands``): one command per period either way, sample-to-command latency is
the arrival delay plus one step instead of the late tail for every sample.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wingtunnel.config.schema import Field
from wingtunnel.errors import ConfigError
from wingtunnel.msgs import topics as tp
from wingtunnel.nodes import messages as mk
from wingtunnel.nodes.compensator import Compensator, Schedule, ZeroCompensator, load_schedule
from wingtunnel.nodes.models import published_lasers, waking_sensor
from wingtunnel.nodes.subscriber_gate import GATE_FIELDS, SubscriberGate
from wingtunnel.nodes.timing import LoopTimer, Ring, timer_lateness_ns
from wingtunnel.transport.port import Node

__all__ = ["NODE_NAME", "PARAMETERS", "ControllerNode", "setup"]

NODE_NAME = "controller"


def _rho_check(v: Any) -> str | None:
    """'auto', or a number > 0 (also as a string, as ``--rho`` gives it); no NaN, infinity or bool."""
    if isinstance(v, str) and v.strip().lower() == "auto":
        return None
    bad = f"expected 'auto' or a number > 0, got {v!r}"
    if isinstance(v, bool) or not isinstance(v, str | int | float):
        return bad
    try:
        x = float(v)
    except ValueError:
        return bad
    return None if math.isfinite(x) and x > 0 else bad


PARAMETERS: tuple[Field, ...] = (
    Field("mode", str, "flutter", choices=("off", "vibration", "flutter"), doc="control mode"),
    Field("rate_hz", float, 500.0, choices=(250.0, 500.0, 1000.0), doc="loop rate"),
    Field("actuators", "list", ["piezo_inboard", "piezo_outboard"], item=str, doc="actuator set"),
    Field("sensors", "list", [], item=str, doc="laser sensors used (empty: the compensator's)"),
    Field("compensator", str, "lqg", doc="'lqg' (gain schedule) or module:function factory"),
    Field("model", str, "wing-baseline", doc="model the schedule is designed on"),
    Field("model_overrides", dict, {}, doc="model overrides"),
    Field("schedule_file", str, "", doc="gain-schedule file (empty: design at start)"),
    Field("schedule_airspeeds_m_s", "list", [], ge=0, doc="design airspeeds when designing at start"),
    Field("gust_rms_rad", float, 0.0017453292519943296, ge=0,
          doc="design gust: RMS of the gust angle of attack [rad] (its intensity follows, "
          "control.weights.gust_intensity)"),
    Field(
        "rho",
        "any",
        "auto",
        check=_rho_check,
        doc="control weight when designing at start: 'auto' (each grid point takes the most authority whose "
        "predicted commands stay within the limits at 3 sigma, docs/control.md) or a number > 0",
    ),
    Field(
        "schedule_save_path",
        str,
        "",
        doc="write the gain schedule in use to this .npz (sessions: for the predicted suppression; '' none)",
    ),
    Field(
        "deployed_threshold",
        float,
        0.5,
        gt=0,
        le=1,
        doc="stopper position counted as deployed (deploy_switches; the schedule itself is interpolated on "
        "the position)",
    ),
    Field(
        "initial_airspeed_m_s", float, 0.0, ge=0, doc="schedule airspeed before the first airspeed message"
    ),
    Field("diagnostics_period_s", float, 1.0, gt=0, le=60),
    Field("phase_lock", bool, True, doc="start the loop at the first laser sample (low, steady latency)"),
    Field(
        "phase_offset_s",
        float,
        0.0,
        ge=0,
        le=0.1,
        doc="with phase_lock: the loop's deadlines fall this long after the late tail (99th percentile) of "
        "the laser samples' arrival (arrival - stamp, over arrivals phase_samples .. 2 phase_samples; on a "
        "wall clock each tick then finds the sample of its period; 0 = lock on the first arrival, as on "
        "simulated time)",
    ),
    Field("phase_samples", int, 2000, ge=10, le=100_000, doc="laser arrivals the phase is measured over"),
    Field(
        "sample_trigger",
        bool,
        True,
        doc="with phase_lock and phase_offset_s > 0 (a wall clock), once the phase is measured: a period's "
        "command goes out as soon as every sensor's sample of its instant is in, and its deadline only "
        "sends one (with the newest samples) when they are not",
    ),
    Field("sample_timeout_s", float, 0.05, gt=0, le=60, doc="no laser sample this long: a sensor dropout"),
    *GATE_FIELDS,
)


class ControllerNode:
    def __init__(self, node: Node, params: dict[str, Any], schedule: Schedule | None = None) -> None:
        self.node = node
        self.p = params
        self.schedule = schedule if schedule is not None else load_schedule(params)
        sched = self.schedule
        self.sensor_names = list(sched.sensor_names)
        if params["sensors"] and list(params["sensors"]) != self.sensor_names:
            raise ConfigError(
                f"{node.name}.sensors: the compensator uses {self.sensor_names}, got {params['sensors']}"
            )
        self.actuator_names = list(sched.actuator_names)
        n_y, n_u = len(self.sensor_names), len(self.actuator_names)
        self.y = np.zeros(n_y)
        self._have = np.zeros(n_y, dtype=bool)
        self._new = np.zeros(n_y, dtype=bool)
        self._stamps = [0] * n_y  # each sensor's newest sample stamp [ns]
        self._have_all = False
        self.rejects = np.zeros(n_y, dtype=np.int64)
        self.stale = np.zeros(n_y, dtype=np.int64)
        self.received = np.zeros(n_y, dtype=np.int64)
        self.airspeed_m_s = params["initial_airspeed_m_s"]
        self.stopper_position = 0.0
        self.stopper_deployed = False
        self.deploy_switches = 0
        self.schedule_updates = 0
        self.schedule_in_range = True  # the latest interpolation lay inside the schedule's grid
        self.out_of_schedule_updates = 0
        self._zero = ZeroCompensator(n_u)
        self.comp: Compensator = self._zero if params["mode"] == "off" else sched.compensator()
        self._sched_v = math.nan
        self._sched_p = math.nan
        self._update_schedule()
        # the sample set's last laser wakes the node; the others are dispatched just before it (waking_sensor)
        waking = waking_sensor(self.sensor_names, published_lasers(params))
        for i, sensor in enumerate(self.sensor_names):
            topic = tp.laser_topic(sensor)
            spec = tp.topic_spec(topic)
            node.create_subscription(spec.typename, topic, self._make_laser_cb(i), spec.qos,
                                     wake=waking in (None, sensor))
        for topic, cb in (("/tunnel/airspeed", self._on_airspeed), ("/stopper/state", self._on_stopper)):
            spec = tp.topic_spec(topic)
            # read at the next compensator step (a laser or the deadline wakes it): no wake-up of their own
            node.create_subscription(spec.typename, topic, cb, spec.qos, wake=False)
        spec = tp.topic_spec("/wing/command")
        self._pub_cmd = node.create_publisher(spec.typename, "/wing/command", spec.qos)
        spec = tp.topic_spec("/diagnostics")
        self._pub_diag = node.create_publisher(spec.typename, "/diagnostics", spec.qos)
        pubs = {"/wing/command": self._pub_cmd, "/diagnostics": self._pub_diag}
        self._gate = SubscriberGate(node.name, pubs, params["wait_for_subscribers"], node.now_ns(),
                                    round(params["wait_for_subscribers_s"] * 1e9))
        period_ns = round(1e9 / params["rate_hz"])
        self.loop = LoopTimer(period_ns)
        self.latency = Ring()
        self.compute = Ring()  # compensator step + publish [ns], from the tick's or the sample's callback
        self.commands = 0
        self.no_sample_ticks = 0
        self._started = False
        self._last_rx_ns: int | None = None
        self.sample_gap_max_ns = 0
        self.sample_dropouts = 0
        self._in_dropout = False
        self._diag_every = max(1, round(params["diagnostics_period_s"] * params["rate_hz"]))
        self._period_s = period_ns * 1e-9
        self.timer: Any = None
        # phase measurement (wall clock): arrivals phase_samples .. 2 phase_samples, then one re-phase
        rephase = params["phase_lock"] and params["phase_offset_s"] > 0
        self._arrivals = np.zeros(params["phase_samples"], dtype=np.int64)
        self._phase_skip = params["phase_samples"]
        self._phase_max = 2 * params["phase_samples"] if rephase else 0
        self.arrival_delay_p99_us = 0.0
        self._phase_n = 0
        self._restart_stats = False
        self.phase_late_us = 0.0
        # sample trigger (after the re-phase): period k's instant is grid0 + k period; its command goes out
        # when every sensor's sample of that instant is in (_on_sample_set), or at its deadline otherwise
        self._trigger = bool(params["sample_trigger"]) and rephase
        self._grid0: int | None = None
        self._lock_ns = 0
        self._last_period = -1
        self.triggered_commands = 0
        self.deadline_commands = 0
        if not params["phase_lock"]:
            self.timer = node.create_timer(self._period_s, self._on_timer)

    def _start_loop(self) -> None:
        """Phase lock: the loop's absolute deadlines start at the first laser sample's arrival, so each
        period begins just after a sample set came in (sample-to-command latency ~ transport + execution,
        not a random fraction of the sample period)."""
        self.timer = self.node.create_timer(self._period_s, self._on_timer)

    def _note_arrival(self, now: int, stamp: int) -> None:
        """Delays ``arrival - stamp`` of laser samples ``phase_samples`` .. ``2 phase_samples`` (after the
        start-up transient); then :meth:`_rephase` once."""
        k = self._phase_n - self._phase_skip
        self._phase_n += 1
        if k < 0:
            return
        self._arrivals[k] = now - stamp
        if k + 1 == self._arrivals.shape[0]:
            self._rephase(stamp)

    def _rephase(self, stamp: int) -> None:
        """Move the loop's deadlines to ``phase_offset_s`` after the late tail of the samples' arrival.

        ``arrival - stamp`` (node clock minus the plant's stamp: transport, the plant's own publishing and
        any offset between two hosts' clocks) has a 99th percentile ``d99``. Samples are taken on the plant's
        grid ``stamp + k T``, so at ``stamp + k T + d99`` (node clock) nearly every period's samples are in:
        the loop's deadlines move there (plus the offset), and its statistics restart (the one shifted
        period is start-up, not a missed deadline).
        """
        d = self._arrivals
        d99 = float(np.percentile(d, 99))
        self.phase_late_us = (d99 - float(np.percentile(d, 50))) / 1e3
        self.arrival_delay_p99_us = d99 / 1e3
        if self.timer is not None:
            self.timer.cancel()
        first = int(stamp + d99 + self.p["phase_offset_s"] * 1e9)
        self.timer = self.node.create_timer(self._period_s, self._on_timer, first_due_ns=first)
        self._restart_stats = True
        if self._trigger:
            self._grid0 = stamp
            self._lock_ns = first - stamp
            self._last_period = -1

    # -- inputs ---------------------------------------------------------------------------------------
    def _make_laser_cb(self, i: int) -> Any:
        received, rejects, y, stamp, have, new = (
            self.received, self.rejects, self.y, self._stamps, self._have, self._new
        )
        isfinite = math.isfinite
        now_ns = self.node.now_ns

        def cb(msg: Any) -> None:
            received[i] += 1
            if self.timer is None:
                self._start_loop()
            r, lo, hi = float(msg.range), float(msg.min_range), float(msg.max_range)
            if not (isfinite(r) and isfinite(lo) and isfinite(hi) and lo <= r <= hi and lo < hi):
                rejects[i] += 1
                return
            y[i] = r - 0.5 * (lo + hi)
            st = msg.header.stamp
            s = stamp[i] = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            have[i] = True
            new[i] = True
            now = self._last_rx_ns = now_ns()
            if self._phase_n < self._phase_max:
                self._note_arrival(now, s)
            if self._grid0 is not None and min(stamp) >= s:  # (set by the re-phase, perhaps just now)
                self._on_sample_set(s)

        return cb

    def _on_airspeed(self, msg: Any) -> None:
        v = float(msg.twist.linear.x)
        if math.isfinite(v):
            self.airspeed_m_s = v

    def _on_stopper(self, msg: Any) -> None:
        for name, value in zip(msg.name, msg.position, strict=False):
            if name == "stopper_position" and math.isfinite(value):
                self.stopper_position = float(min(max(value, 0.0), 1.0))
                deployed = bool(value >= self.p["deployed_threshold"])
                if deployed != self.stopper_deployed:
                    self.stopper_deployed = deployed
                    self.deploy_switches += 1

    def _update_schedule(self) -> None:
        """Re-interpolate the compensator when airspeed or stopper position moved (estimate kept)."""
        if self.comp is self._zero:
            return
        v, pos = self.airspeed_m_s, self.stopper_position
        if abs(v - self._sched_v) > 0.01 or abs(pos - self._sched_p) > 1e-3 or math.isnan(self._sched_v):
            inside = self.schedule.update(self.comp, v, pos) is not False  # None: the schedule cannot say
            self._sched_v, self._sched_p = v, pos
            self.schedule_updates += 1
            if not inside:
                self.out_of_schedule_updates += 1
                if self.schedule_in_range:  # once per excursion: the compensator is clamped to the edge
                    self.node.log("warn", f"airspeed {v:.3g} m/s outside the gain schedule's grid: its edge "
                                  "design is used")
            self.schedule_in_range = inside

    # -- the loop --------------------------------------------------------------------------------------
    def _on_timer(self) -> None:
        node = self.node
        now = node.now_ns()
        if not self._gate.opened and not self._gate.is_open(now):
            return  # no command before every subscriber of the session has matched (wait_for_subscribers)
        late = timer_lateness_ns(self.timer)
        self.loop.begin(now, late)
        last = self._last_rx_ns
        if last is not None:
            gap = now - last
            if gap > self.sample_gap_max_ns:
                self.sample_gap_max_ns = gap
            if gap > self.p["sample_timeout_s"] * 1e9:
                if not self._in_dropout:
                    self.sample_dropouts += 1
                    self._in_dropout = True
                    node.log("warn", f"no laser sample for {gap / 1e6:.0f} ms")
                    self.publish_diagnostics(now)  # unhealthy, at once: the stopper counts it
            elif self._in_dropout:
                self._in_dropout = False
                self.publish_diagnostics(now)  # healthy again
        have_all = self._have_all or bool(self._have.all())  # once complete, it stays complete
        self._have_all = have_all
        if (not self._started and have_all) or self._restart_stats:
            # loop statistics from the first complete sample set on (start-up of the other nodes excluded),
            # and again from the re-phased loop's first tick
            if self._restart_stats:  # latency too: the figures are the re-phased loop's (docs/runtime.md)
                self.latency = Ring()
                self.compute = Ring()
            self._started = True
            self._restart_stats = False
            self.loop = LoopTimer(self.loop.period_ns)
            self.loop.begin(now, late)
        if not have_all:
            self.no_sample_ticks += 1
            self._command(now, self._zero.step(self.y), now, False)
        else:
            if self._grid0 is not None:
                # this tick's period: its deadline is grid0 + k period + the lock delay
                due = now - (late or 0)
                k = (due - self._lock_ns - self._grid0 + self.loop.period_ns // 2) // self.loop.period_ns
                if k <= self._last_period:  # its command went out when its samples came in
                    self.loop.end(node.now_ns())
                    return
                self._last_period = k
                if now - (self._last_rx_ns or 0) <= 2 * self.loop.period_ns:
                    self.deadline_commands += 1  # samples are still coming: this period's set was late
            self._compensate(now)
        self.loop.end(node.now_ns())

    def _on_sample_set(self, stamp: int) -> None:
        """Every sensor has a sample at ``stamp`` or later: if ``stamp`` is the instant of a period whose
        command has not gone out, compute and send it now instead of at the period's deadline."""
        period = self.loop.period_ns
        k, r = divmod(stamp - self._grid0 + period // 4, period)  # type: ignore[operator]
        if k <= self._last_period or r >= period // 2 or not self._started:
            return  # not a period's instant (500 Hz: every other 1 kHz sample), or its command is out
        self._last_period = k
        self.triggered_commands += 1
        self._compensate(self.node.now_ns())

    def _compensate(self, now: int) -> None:
        """One compensator step on the newest samples, published as the period's command."""
        new = self._new.tolist()  # p <= 8 flags: Python reads are cheaper than NumPy reductions
        fresh = any(new)
        if not all(new):
            for i, v in enumerate(new):
                if not v:
                    self.stale[i] += 1
        self._update_schedule()
        u = self.comp.step(self.y, self._new)  # sensors without a new sample this period: missing
        self._new[:] = False
        self._command(now, u, max(self._stamps), fresh)
        self.compute.add(self.node.now_ns() - now)

    def _command(self, now: int, u: Any, stamp: int, fresh: bool) -> None:
        node = self.node
        self._pub_cmd.publish(mk.joint_state(stamp, self.actuator_names, u))
        self.commands += 1
        if fresh:  # sample-to-command latency, only for commands computed from a new sample
            self.latency.add(node.now_ns() - stamp)
        # with the first command, then every diagnostics period: a safety node learns the mode (off) at once
        if (self.commands - 1) % self._diag_every == 0:
            self.publish_diagnostics(now)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = dict(self.loop.summary())
        out.update(
            {
                "mode": self.p["mode"],
                "schedule_updates": self.schedule_updates,
                "schedule_in_range": self.schedule_in_range,
                "out_of_schedule_updates": self.out_of_schedule_updates,
                "deploy_switches": self.deploy_switches,
                "commands": self.commands,
                "no_sample_ticks": self.no_sample_ticks,
                "latency_p99_us": self.latency.percentile(99) / 1e3,
                "latency_max_us": self.latency.max() / 1e3,
                "compute_p99_us": self.compute.percentile(99) / 1e3,
                "rejects": int(self.rejects.sum()),
                "stale": int(self.stale.sum()),
                "received": int(self.received.sum()),
                "airspeed_m_s": self.airspeed_m_s,
                "stopper_deployed": self.stopper_deployed,
                "stopper_position": self.stopper_position,
                "sample_gap_max_ms": self.sample_gap_max_ns / 1e6,
                "sample_dropouts": self.sample_dropouts,
                "phase_spread_us": self.phase_late_us,
                "arrival_delay_p99_us": self.arrival_delay_p99_us,
                "triggered_commands": self.triggered_commands,
                "deadline_commands": self.deadline_commands,
            }
        )
        for i, s in enumerate(self.sensor_names):
            out[f"rejects.{s}"] = int(self.rejects[i])
        return out

    def publish_diagnostics(self, now: int) -> None:
        """The loop's summary; level ERROR while no valid laser sample arrived for ``sample_timeout_s`` (the
        compensator then only predicts: a safety node counts the controller as not OK), else OK. Published
        every diagnostics period and at once when that changes. Before, the level was always OK."""
        if self._in_dropout:
            level, message = 2, f"no valid laser sample for more than {self.p['sample_timeout_s'] * 1e3:g} ms"
        else:
            level, message = 0, "OK"
        st = mk.diagnostic_status(f"{self.node.name}: loop", self.summary(), level, message,
                                  hardware_id="controller")
        self._pub_diag.publish(mk.diagnostic_array(now, [st]))

    def close(self) -> dict[str, Any]:
        """Stop the loop; a sample gap still open at the end (the plant stopped first) is not a dropout."""
        if self.timer is not None:
            self.timer.cancel()
        ended = self._in_dropout
        if ended:
            self.sample_dropouts -= 1
            self._in_dropout = False
        out = self.summary()
        out["samples_ended_before_close"] = ended
        out["published_by_topic"] = mk.published_counts(
            {"/wing/command": self._pub_cmd, "/diagnostics": self._pub_diag}
        )
        return out


def setup(node: Node, params: dict[str, Any]) -> ControllerNode:
    return ControllerNode(node, params)
