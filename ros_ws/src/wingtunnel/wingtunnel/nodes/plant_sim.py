"""plant_sim node: the simulated wing in the tunnel (wiring only; the physics is :mod:`wingtunnel.sim`).

Publishes (see :mod:`wingtunnel.msgs.topics`): ``/wing/laser/<sensor>`` Range at the sensor rate (1 kHz),
``/wing/actuators``, ``/tunnel/gust``, ``/wing/true_state`` (200 Hz), ``/tunnel/airspeed``, ``/stopper/state``
(100 Hz), ``/clock`` when ``publish_clock``, ``/diagnostics`` (1 Hz). Subscribes ``/wing/command``,
``/stopper/command`` (latched), ``/tunnel/speed_request``.

One timer at the sensor period; each tick advances the simulator by however many internal steps are due on
the node clock (exactly ``sensor_period_ns / dt_ns`` on inproc; on a wall clock a late tick catches up, up to
``max_catchup_steps``, and the steps it could not take are counted as ``sim_lag_steps``) and publishes the
lasers at every sample instant it passed. Message stamps are the node clock at the simulated instant of the
sample (the start time plus the simulated time), not the time the tick ran: a late tick delivers its
samples late, none is lost.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wingtunnel.config.schema import Field
from wingtunnel.msgs import topics as tp
from wingtunnel.nodes import messages as mk
from wingtunnel.nodes.commands import command_values
from wingtunnel.nodes.models import load_node_model
from wingtunnel.nodes.plant_fields import SENSOR_PERIOD_NS, STOPPER_TRAVEL_TIME_S
from wingtunnel.nodes.subscriber_gate import SubscriberGate
from wingtunnel.nodes.timing import LoopTimer, Ring, timer_lateness_ns
from wingtunnel.sim.actuators import ActuatorSpec, model_actuator_specs
from wingtunnel.sim.gust import DrydenGust, GustSource, NoGust, OneMinusCosineGust, SineGust, WhiteNoiseGust
from wingtunnel.sim.plant import PlantOptions, PlantSimulator
from wingtunnel.sim.sensors import LaserSpec
from wingtunnel.sim.statistics import WindowStatistics
from wingtunnel.sim.tunnel import AirspeedProfile
from wingtunnel.transport.port import Node

__all__ = [
    "AIRSPEED_FIELDS",
    "AIRSPEED_KIND_KEYS",
    "GUST_FIELDS",
    "GUST_TYPE_KEYS",
    "LASER_FIELDS",
    "NODE_NAME",
    "PARAMETERS",
    "PlantSimNode",
    "build_simulator",
    "setup",
]

NODE_NAME = "plant_sim"

GUST_TYPES = ("none", "white", "dryden", "one-minus-cosine", "sine")


#: The constant airspeed's field; a step's airspeed has the same limits.
AIRSPEED_M_S = Field("airspeed_m_s", float, 20.0, ge=0, le=200, doc="constant airspeed")
_STEP_T_S = Field("t_s", float, 0.0, ge=0, doc="step time")


def _number_in(f: Field, x: Any) -> bool:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        return False
    return not ((f.gt is not None and not x > f.gt) or (f.ge is not None and not x >= f.ge)
                or (f.lt is not None and not x < f.lt) or (f.le is not None and not x <= f.le))


def _steps_check(v: Any) -> str | None:
    """Each step ``[t_s, airspeed_m_s]``: a time >= 0 (ascending), an airspeed within the constant one's
    limits; the text names the step (``[i]: ...``)."""
    want = (f"expected [t_s, airspeed_m_s] with t_s {_STEP_T_S.range_text()} and airspeed_m_s "
            f"{AIRSPEED_M_S.range_text()}")
    prev: float | None = None
    for i, p in enumerate(v):
        if isinstance(p, str) or not isinstance(p, list | tuple) or len(p) != 2:
            return f"[{i}]: {want}, got {p!r}"
        if not (_number_in(_STEP_T_S, p[0]) and _number_in(AIRSPEED_M_S, p[1])):
            return f"[{i}]: {want}, got {list(p)!r}"
        if prev is not None and p[0] < prev:
            return f"[{i}]: step times must ascend, got t_s {p[0]!r} after {prev!r}"
        prev = p[0]
    return None


AIRSPEED_FIELDS: tuple[Field, ...] = (
    Field("kind", str, "constant", choices=("constant", "ramp", "steps"), doc="airspeed profile kind"),
    AIRSPEED_M_S,
    Field("start_m_s", float, 0.0, ge=0, le=200, doc="ramp start airspeed"),
    Field("end_m_s", float, 0.0, ge=0, le=200, doc="ramp end airspeed"),
    Field("ramp_start_s", float, 0.0, ge=0, doc="ramp start time"),
    Field("ramp_end_s", float, 10.0, gt=0, doc="ramp end time"),
    Field("steps", "list", [], item="any", check=_steps_check,
          doc="[[t_s, airspeed_m_s], ...]: times >= 0 ascending, airspeeds as airspeed_m_s"),
)

#: Airspeed keys that apply to one profile kind only: key -> the kinds it applies to.
AIRSPEED_KIND_KEYS: dict[str, tuple[str, ...]] = {
    "airspeed_m_s": ("constant",),
    **{k: ("ramp",) for k in ("start_m_s", "end_m_s", "ramp_start_s", "ramp_end_s")},
    "steps": ("steps",),
}

GUST_FIELDS: tuple[Field, ...] = (
    Field("type", str, "white", choices=GUST_TYPES, doc="gust kind"),
    Field(
        "rms_rad",
        float,
        0.0017453292519943296,
        ge=0,
        le=0.5,
        doc="white: RMS of the applied gust angle of attack (thesis sec. 5.5: 0.1 deg)",
    ),
    Field("bandwidth_hz", float, 50.0, gt=0, le=1000, doc="white: the gust is white up to this frequency"),
    Field("sigma_m_s", float, 0.2, ge=0, le=20, doc="dryden: RMS vertical gust velocity"),
    Field("length_scale_m", float, 0.5, gt=0, le=1000, doc="dryden: turbulence scale L"),
    Field("amplitude_rad", float, 0.0087266, ge=0, le=0.5, doc="one-minus-cosine / sine amplitude"),
    Field("duration_s", float, 0.1, gt=0, doc="one-minus-cosine duration"),
    Field("start_s", float, 1.0, ge=0, doc="one-minus-cosine start"),
    Field("period_s", float, 0.0, ge=0, doc="one-minus-cosine repeat period (0: once)"),
    Field("frequency_hz", float, 5.0, gt=0, le=500, doc="sine gust vane frequency"),
    Field("seed", int, 1, ge=0, doc="gust generator seed"),
)

#: Gust keys that apply to some gust types only: key -> the types it applies to (``rms_rad`` is also the
#: controller's design gust intensity, so it applies to every type).
GUST_TYPE_KEYS: dict[str, tuple[str, ...]] = {
    "bandwidth_hz": ("white",),
    "sigma_m_s": ("dryden",),
    "length_scale_m": ("dryden",),
    "amplitude_rad": ("one-minus-cosine", "sine"),
    **{k: ("one-minus-cosine",) for k in ("duration_s", "start_s", "period_s")},
    "frequency_hz": ("sine",),
}

LASER_FIELDS: tuple[Field, ...] = (
    Field("name", str, doc="sensor name (model output laser_<name>)"),
    Field("standoff_m", float, 0.1, gt=0, le=10, doc="distance to the undeformed surface, middle of range"),
    Field("measurement_range_m", float, 0.1, gt=0, le=10, doc="full measuring span"),
    Field("noise_std_m", float, 10e-6, ge=0, le=0.1, doc="Gaussian noise"),
    Field("resolution_m", float, 1e-6, ge=0, le=0.1, doc="quantisation step"),
)

PARAMETERS: tuple[Field, ...] = (
    Field("model", str, "wing-baseline", doc="model config name / YAML path / module:function"),
    Field("model_overrides", dict, {}, doc="overrides for the model config"),
    Field("dt_ns", int, 500_000, ge=10_000, le=10_000_000, doc="internal integration step (ZOH)"),
    SENSOR_PERIOD_NS,
    Field(
        "slow_decimation",
        int,
        0,
        ge=0,
        le=10_000,
        doc="airspeed / stopper state every N samples (0: from the topic table's rates)",
    ),
    Field(
        "state_decimation",
        int,
        0,
        ge=0,
        le=10_000,
        doc="true state / gust / actuators every N samples (0: from the topic table's rates)",
    ),
    Field("airspeed", "dict", None, fields=AIRSPEED_FIELDS, doc="tunnel airspeed profile"),
    Field("speed_down_rate_m_s2", float, 5.0, gt=0, le=1000, doc="rate a speed request is followed"),
    Field("gust", "dict", None, fields=GUST_FIELDS, doc="gust source"),
    Field(
        "lasers", "list", [], item="dict", fields=LASER_FIELDS, doc="laser sensors (empty: all of the model)"
    ),
    Field("tip_sensors", "list", [], item=str, doc="sensors summarised as tip displacement (empty: tip*)"),
    Field(
        "piezo_limit_v",
        float,
        None,
        gt=0,
        le=2000,
        nullable=True,
        doc="override of the piezo amplifier limit (null: the model's / control package's, 200 V)",
    ),
    Field("piezo_slew_v_s", float, None, gt=0, nullable=True, doc="override of the amplifier slew rate"),
    Field(
        "flap_limit_rad",
        float,
        None,
        gt=0,
        le=0.5,
        nullable=True,
        doc="override of the flap servo command limit (null: the model's, 1 deg)",
    ),
    Field("flap_rate_rad_s", float, None, gt=0, nullable=True, doc="override of the flap command rate limit"),
    STOPPER_TRAVEL_TIME_S,
    Field("airspeed_step_m_s", float, 0.25, gt=0, le=5, doc="airspeed grid of the model schedule"),
    Field("stopper_step", float, 0.02, gt=0, le=1, doc="stopper-position grid of the model schedule"),
    Field("coarse_airspeed_step_m_s", float, 1.0, gt=0, le=10, doc="airspeed grid during a speed-down ramp"),
    Field("prewarm_speed_down", bool, False, doc="also build the speed-down ramp's models before starting"),
    Field("seed", int, 0, ge=0, doc="sensor-noise seed"),
    Field("initial_state", "list", [], doc="initial state (empty: zero)"),
    Field("publish_clock", bool, False, doc="publish /clock (simulated time)"),
    Field("diagnostics_period_s", float, 1.0, gt=0, le=60),
    Field("max_catchup_steps", int, 40, ge=1, le=100_000),
    Field("prewarm", bool, True, doc="build the model schedule for the profile and stopper before starting"),
    Field(
        "duration_s", float, 0.0, ge=0, doc="stop simulating after this simulated time (0: run until stopped)"
    ),
    Field(
        "wait_for_command_s",
        float,
        0.0,
        ge=0,
        le=600,
        doc="hold the simulation at t=0 until the first /wing/command arrives, at most this long from the "
        "opening of the subscriber gate (lasers are published while holding, the airspeed only from the "
        "start)",
    ),
    Field("command_timeout_s", float, 0.05, gt=0, le=60, doc="command gap reported as a controller dropout"),
    Field(
        "statistics_start_s",
        float,
        0.0,
        ge=0,
        doc="simulated time from which the window statistics (RMS of every published laser, of the tip "
        "displacement and of the modal amplitudes; the session's suppression block) are summed",
    ),
    Field(
        "wait_for_subscribers",
        dict,
        {},
        doc="topic -> number of subscribers: while holding at t = 0, publish nothing until each topic has "
        "them matched (at most wait_for_command_s), so that a recorder has every sample the plant publishes",
    ),
)


def make_gust(g: dict[str, Any], dt_s: float) -> GustSource:
    """Gust block from a validated ``gust`` mapping."""
    kind = g["type"]
    if kind == "white":
        return WhiteNoiseGust(g["rms_rad"], dt_s, g["seed"], g["bandwidth_hz"])
    if kind == "dryden":
        return DrydenGust(g["sigma_m_s"], g["length_scale_m"], dt_s, g["seed"])
    if kind == "one-minus-cosine":
        return OneMinusCosineGust(g["amplitude_rad"], g["duration_s"], g["start_s"], g["period_s"])
    if kind == "sine":
        return SineGust(g["amplitude_rad"], g["frequency_hz"])
    return NoGust()


def make_profile(a: dict[str, Any]) -> AirspeedProfile:
    return AirspeedProfile(
        kind=a["kind"],
        airspeed_m_s=a["airspeed_m_s"],
        start_m_s=a["start_m_s"],
        end_m_s=a["end_m_s"],
        ramp_start_s=a["ramp_start_s"],
        ramp_end_s=a["ramp_end_s"],
        steps=tuple((float(t), float(v)) for t, v in a["steps"]),
    )


def actuator_specs(ss: Any, p: dict[str, Any]) -> list[ActuatorSpec]:
    """Limits per model input with the plant parameters' overrides
    (:func:`wingtunnel.sim.actuators.model_actuator_specs`, the same the control design assumes)."""
    return model_actuator_specs(ss, p)


def build_simulator(p: dict[str, Any]) -> PlantSimulator:
    """The :class:`PlantSimulator` described by validated plant parameters."""
    model = load_node_model(p["model"], p["model_overrides"])
    dt_s = p["dt_ns"] * 1e-9
    lasers = [LaserSpec(**d) for d in p["lasers"]] or None

    ss0 = model.state_space(0.0)
    specs = actuator_specs(ss0, p)
    opts = PlantOptions(
        dt_ns=p["dt_ns"],
        profile=make_profile(p["airspeed"]),
        speed_down_rate_m_s2=p["speed_down_rate_m_s2"],
        gust=make_gust(p["gust"], dt_s),
        lasers=lasers,
        actuators=specs,
        stopper_travel_time_s=p["stopper_travel_time_s"],
        seed=p["seed"],
        airspeed_step_m_s=p["airspeed_step_m_s"],
        coarse_airspeed_step_m_s=p["coarse_airspeed_step_m_s"],
        stopper_step=p["stopper_step"],
        tip_sensors=p["tip_sensors"] or None,
        initial_state=p["initial_state"] or None,
    )
    return PlantSimulator(model, opts)


def prewarm_points(sim: PlantSimulator) -> list[tuple[float, float]]:
    """Grid points a session will visit: the profile's airspeeds (stowed) and a stopper stroke at each end."""
    lo, hi = sim.tunnel.profile.extremes()
    dv = sim.sched.airspeed_step_m_s
    speeds = [lo + i * dv for i in range(round((hi - lo) / dv) + 1)] if hi > lo else [lo]
    strokes = [i * sim.sched.stopper_step for i in range(round(1 / sim.sched.stopper_step) + 1)]
    pts = [(v, 0.0) for v in speeds]
    for v in {lo, hi}:
        pts.extend((v, s) for s in strokes)
    return pts


class PlantSimNode:
    """Wires a :class:`PlantSimulator` to a port node."""

    def __init__(self, node: Node, params: dict[str, Any], sim: PlantSimulator | None = None) -> None:
        self.node = node
        self.p = params
        if params["sensor_period_ns"] % params["dt_ns"]:
            from wingtunnel.errors import ConfigError

            raise ConfigError(
                f"{node.name}.sensor_period_ns: expected a multiple of dt_ns "
                f"({params['dt_ns']}), got {params['sensor_period_ns']}"
            )
        self.sim = sim or build_simulator(params)
        if params["prewarm"]:
            self.sim.sched.prewarm(prewarm_points(self.sim))
        if params["prewarm_speed_down"]:  # the whole coarse ramp down with the stopper deployed
            hi = self.sim.tunnel.profile.extremes()[1]
            step = self.sim.sched.airspeed_step_m_s * self.sim.sched.coarse_factor
            self.sim.sched.prewarm([(i * step, 1.0) for i in range(round(hi / step) + 2)], coarse=True)
        s = self.sim
        self._laser_pubs = []
        self._laser_frames = []
        for name in s.laser_names:
            topic = tp.laser_topic(name)
            self._laser_pubs.append(
                node.create_publisher(tp.topic_spec(topic).typename, topic, tp.topic_spec(topic).qos)
            )
            self._laser_frames.append(f"laser_{name}")
        self._laser_var = [ls.spec.noise_std_m**2 for ls in s.lasers]
        self._laser_out = list(zip(self._laser_pubs, self._laser_frames, s.lasers, self._laser_var,
                                   strict=True))

        def pub(topic: str) -> Any:
            spec = tp.topic_spec(topic)
            return node.create_publisher(spec.typename, topic, spec.qos)

        self._pub_act = pub("/wing/actuators")
        self._pub_gust = pub("/tunnel/gust")
        self._pub_state = pub("/wing/true_state")
        self._pub_air = pub("/tunnel/airspeed")
        self._pub_stop = pub("/stopper/state")
        self._pub_diag = pub("/diagnostics")
        self._pub_clock = pub("/clock") if params["publish_clock"] else None
        self._in_index = {n: i for i, n in enumerate(s.input_names)}
        self._cmd = np.full(len(s.input_names), np.nan)
        for topic, cb in (
            ("/wing/command", self._on_command),
            ("/stopper/command", self._on_stopper),
            ("/tunnel/speed_request", self._on_speed),
        ):
            spec = tp.topic_spec(topic)
            # read at the next tick anyway (the integration holds the latest command): no wake-up of its own
            node.create_subscription(spec.typename, topic, cb, spec.qos, wake=False)
        period_ns = params["sensor_period_ns"]
        sample_hz = 1e9 / period_ns
        self._dec: dict[str, int] = {}
        for topic, key in (
            ("/wing/actuators", "state_decimation"),
            ("/tunnel/gust", "state_decimation"),
            ("/wing/true_state", "state_decimation"),
            ("/tunnel/airspeed", "slow_decimation"),
            ("/stopper/state", "slow_decimation"),
        ):
            rate = tp.topic_spec(topic).rate_hz
            self._dec[topic] = params[key] or (max(1, round(sample_hz / rate)) if rate > 0 else 1)
        self.timer_stats = LoopTimer(period_ns)
        start_ns = round(params["statistics_start_s"] * 1e9)
        s.window_start_ns = start_ns
        perf = [n for n in s.output_names if n.startswith("perf_")]
        self.window = WindowStatistics(
            s.laser_names, [0.5 * (ls.min_range_m + ls.max_range_m) for ls in s.lasers], perf,
            [s.output_names.index(n) for n in perf], start_ns)
        self.cmd_latency = Ring()
        self.counts = {
            "published": 0,
            "commands": 0,
            "commands_rejected": 0,
            "stopper_commands": 0,
            "speed_requests": 0,
            "sim_lag_steps": 0,
        }
        self.t_start_ns: int | None = None
        self.t_created_ns = node.now_ns()
        self._gate_open_ns: int | None = None
        self.started_with_command = False
        self.finished = False
        self._last_cmd_ns: int | None = None
        self.command_gap_max_ns = 0
        self._finished_ns: int | None = None
        self.command_dropouts = 0
        self._in_dropout = False
        self.stopper_command_s: float | None = None
        self.speed_request_s: float | None = None
        self._tick = 0  # samples published
        self._steps_per_sample = params["sensor_period_ns"] // params["dt_ns"]
        self._diag_every = max(1, round(params["diagnostics_period_s"] * 1e9 / period_ns))
        self._next_diag = self._diag_every
        dur = params["duration_s"]
        self._end_ns: int | None = round(dur * 1e9) if dur > 0 else None
        self._cmd_timeout_ns = params["command_timeout_s"] * 1e9
        by_topic = {tp.laser_topic(n): p for n, p in zip(s.laser_names, self._laser_pubs, strict=True)}
        by_topic.update({"/wing/actuators": self._pub_act, "/tunnel/gust": self._pub_gust,
                         "/wing/true_state": self._pub_state, "/tunnel/airspeed": self._pub_air,
                         "/stopper/state": self._pub_stop, "/diagnostics": self._pub_diag})
        self._gate = SubscriberGate(node.name, by_topic, params["wait_for_subscribers"], self.t_created_ns,
                                    round(params["wait_for_command_s"] * 1e9))
        self.timer = node.create_timer(period_ns * 1e-9, self._on_timer)

    # -- subscriptions ----------------------------------------------------------------------------------
    def _on_command(self, msg: Any) -> None:
        now = self.node.now_ns()
        cmd = self._cmd
        cmd.fill(np.nan)
        if not command_values(msg, self._in_index, cmd):
            self.counts["commands_rejected"] += 1
            return
        self.sim.set_command(cmd)
        self.counts["commands"] += 1
        if self._last_cmd_ns is not None:
            gap = now - self._last_cmd_ns
            if gap > self.command_gap_max_ns:
                self.command_gap_max_ns = gap
        self._last_cmd_ns = now
        self.cmd_latency.add(now - mk.stamp_ns(msg.header))

    def _on_stopper(self, msg: Any) -> None:
        for name, value in zip(msg.name, msg.position, strict=False):
            if name == "stopper_deploy":
                deploy = bool(value >= 0.5)
                self.counts["stopper_commands"] += 1
                if deploy and self.stopper_command_s is None:
                    self.stopper_command_s = self.sim.time_s
                self.sim.command_stopper(deploy)

    def _on_speed(self, msg: Any) -> None:
        self.counts["speed_requests"] += 1
        if self.speed_request_s is None:
            self.speed_request_s = self.sim.time_s
        self.sim.request_speed(float(msg.twist.linear.x))

    # -- the loop --------------------------------------------------------------------------------------
    def _on_timer(self) -> None:
        node = self.node
        now = node.now_ns()
        self.timer_stats.begin(now, timer_lateness_ns(self.timer))
        s = self.sim
        may_publish = True
        if self.t_start_ns is None:
            may_publish = self._gate.is_open(now)  # its probe round, or open for good
            if self._gate.opened and self._gate_open_ns is None:
                self._gate_open_ns = now
            # the wait for the first command runs from the gate's opening, not from the node's start: a gate
            # that opened at its timeout (a subscriber never matched) had held the lasers, so the controller
            # has sent nothing yet, and its own gate (same timeout, from its own later start) may hold its
            # first commands a little longer. Started at once, the wing ran open-loop above flutter until
            # they came (seen: the limit deployed 0.719 s in)
            waited = 0 if self._gate_open_ns is None else now - self._gate_open_ns
            if self.p["wait_for_command_s"] == 0:
                self.t_start_ns = self.t_created_ns  # lockstep: simulated time starts with the node
            elif self._gate.opened and (self._last_cmd_ns is not None
                                        or waited >= self.p["wait_for_command_s"] * 1e9):
                # not before the gate is open for good: a first command that arrived before every
                # subscriber of the plant's topics had matched started the run without them (a recorder
                # 70 ms late lost the first 68 laser samples)
                # simulated time starts at this tick's deadline, not at the (late) instant it ran: the sample
                # instants t0 + k T then fall on the timer's deadlines, and each sample goes out in the tick
                # of its own instant instead of up to a period after it
                st = self.timer.stats
                self.t_start_ns = now - max(0, st.last_start_ns - st.last_due_ns)
                self.started_with_command = self._last_cmd_ns is not None
                node.log("info", "simulation started" + ("" if self._last_cmd_ns else " (no command yet)"))
        t0 = self.t_start_ns
        n_pub = 0
        if t0 is None and not may_publish:
            pass  # holding, publishing nothing until every subscriber has matched (wait_for_subscribers)
        elif t0 is None:
            # holding at t = 0: the frozen readings, stamped now (the controller's first command needs them)
            n_pub += self._publish_sample(now, running=False)
        elif not self.finished:
            lag = self.counts["sim_lag_steps"]
            due = (now - t0) // s.dt_ns - s.steps - lag
            if due > self.p["max_catchup_steps"]:  # give up steps the loop cannot catch up (counted)
                self.counts["sim_lag_steps"] += int(due - self.p["max_catchup_steps"])
                lag = self.counts["sim_lag_steps"]
                due = self.p["max_catchup_steps"]
            step = s.step
            per = self._steps_per_sample
            # every sample instant passed is published, stamped with that instant (sampled-data honesty: a
            # late tick delivers its samples late, like a DAQ's FIFO, instead of losing them); steps given up
            # count as elapsed time
            for _ in range(int(due)):
                step()
                if (s.steps + lag) % per == 0:
                    n_pub += self._publish_sample(t0 + (s.steps + lag) * s.dt_ns)
            if self._end_ns is not None and s.t_ns >= self._end_ns:
                self.finished = True
                self._finished_ns = now
                self.publish_diagnostics(now)
            last = self._last_cmd_ns
            if last is not None:
                if now - last > self._cmd_timeout_ns:
                    if not self._in_dropout:
                        self.command_dropouts += 1
                        self._in_dropout = True
                        node.log("warn", f"no /wing/command for {(now - last) / 1e6:.0f} ms")
                else:
                    self._in_dropout = False
        if self._pub_clock is not None:
            self._pub_clock.publish(mk.clock(now))
            n_pub += 1
        self.counts["published"] += n_pub
        if self._tick >= self._next_diag:
            self._next_diag += self._diag_every
            self.publish_diagnostics(now)
        self.timer_stats.end(node.now_ns())

    def _publish_sample(self, stamp: int, running: bool = True) -> int:
        """Publish the lasers and the decimated state topics at one sample instant, as one set
        (``publish_all``: on dds every message is built and serialized before the first leaves, so the set
        goes out back to back); returns the count."""
        s = self.sim
        readings = s.read_lasers()
        range_msg = mk.range_msg
        # the measuring range is read per sample: a sensor's range may be reconfigured while it runs
        out = [(pub, range_msg(stamp, frame, r, ls.min_range_m, ls.max_range_m, var))
               for (pub, frame, ls, var), r in zip(self._laser_out, readings, strict=True)]
        n_pub = len(readings)
        k = self._tick
        dec = self._dec
        win = self.window
        if running:
            win.add_readings(s.t_ns, readings)
        if k % dec["/wing/actuators"] == 0:
            out.append((self._pub_act, mk.joint_state(stamp, s.input_names, s.actuators.applied)))
            n_pub += 1
        if k % dec["/tunnel/gust"] == 0:
            out.append((self._pub_gust, mk.joint_state(stamp, ("gust_aoa",), (s.w,))))
            n_pub += 1
        if k % dec["/wing/true_state"] == 0:
            out.append((self._pub_state, mk.joint_state(stamp, s.state_names, s.x)))
            n_pub += 1
            if running:
                win.add_outputs(s.t_ns, s.y)
        # no airspeed while holding at t = 0: the tunnel is not running yet; a safety node would otherwise
        # see the profile's airspeed with no controller command yet for as long as the hold lasts
        if k % dec["/tunnel/airspeed"] == 0 and running:
            out.append((self._pub_air, mk.twist_stamped(stamp, s.airspeed_m_s)))
            n_pub += 1
            win.add_condition(s.t_ns, s.airspeed_m_s, s.stopper_position)
        if k % dec["/stopper/state"] == 0:
            out.append((self._pub_stop, mk.joint_state(stamp, ("stopper_position",), (s.stopper_position,))))
            n_pub += 1
        self.node.publish_all(out)
        self._tick = k + 1
        return n_pub

    def _command_gap_max_ns(self) -> int:
        """Longest gap between commands, counting a gap still open at the end of the run (a controller that
        died and never came back)."""
        gap = self.command_gap_max_ns
        last = self._last_cmd_ns
        if self._in_dropout and last is not None:
            end = self._finished_ns if self._finished_ns is not None else self.node.now_ns()
            gap = max(gap, end - last)
        return gap

    def summary(self) -> dict[str, Any]:
        """Figures for /diagnostics and the session summary."""
        s = self.sim
        out: dict[str, Any] = dict(self.timer_stats.summary())
        out.update(self.counts)
        out.update(
            {
                "sim_time_s": s.time_s,
                # the stamp of simulated time 0: a reader of the bag finds the statistics window with it
                "sim_start_ns": self.t_start_ns,
                "airspeed_m_s": s.airspeed_m_s,
                "stopper_position": s.stopper_position,
                "stopper_command_s": self.stopper_command_s,
                "speed_request_s": self.speed_request_s,
                "max_tip_displacement_m": s.tip_max_abs_m,
                "rms_tip_displacement_m": s.tip_rms_m,
                "model_builds": s.sched.builds,
                "actuator_saturations": s.actuators.saturations,
                "command_latency_p99_us": self.cmd_latency.percentile(99) / 1e3,
                "command_gap_max_ms": self._command_gap_max_ns() / 1e6,
                "command_dropouts": self.command_dropouts,
                "started": self.t_start_ns is not None,
                "started_with_command": self.started_with_command,
                "finished": self.finished,
            }
        )
        return out

    def publish_diagnostics(self, now: int) -> None:
        st = mk.diagnostic_status(f"{self.node.name}: loop", self.summary(), hardware_id="plant_sim")
        self._pub_diag.publish(mk.diagnostic_array(now, [st]))

    def close(self) -> dict[str, Any]:
        self.timer.cancel()
        out = self.summary()
        pubs: dict[str, Any] = {
            tp.laser_topic(n): p for n, p in zip(self.sim.laser_names, self._laser_pubs, strict=True)
        }
        pubs.update(
            {
                "/wing/actuators": self._pub_act,
                "/tunnel/gust": self._pub_gust,
                "/wing/true_state": self._pub_state,
                "/tunnel/airspeed": self._pub_air,
                "/stopper/state": self._pub_stop,
                "/diagnostics": self._pub_diag,
            }
        )
        if self._pub_clock is not None:
            pubs["/clock"] = self._pub_clock
        out["published_by_topic"] = mk.published_counts(pubs)
        out["window"] = {**self.window.summary(), **self.sim.window()}
        return out


def setup(node: Node, params: dict[str, Any]) -> PlantSimNode:
    """Runner entry point (params validated against :data:`PARAMETERS`)."""
    return PlantSimNode(node, params)
