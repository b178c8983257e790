"""Lockstep in-process runs of the plant block with the safety supervisor in the loop (tests, batch studies).

The loop is the inproc session's, without transport: every laser period (1 kHz) the plant
(:class:`wingtunnel.sim.plant.PlantSimulator`) is advanced, its laser readings (``sensor_msgs/Range``
semantics: ``+/-inf`` out of range) are converted to displacements and given to the
:class:`~wingtunnel.safety.supervisor.Supervisor` together with the airspeed, the stopper position and the
controller's status; the supervisor's deploy command and speed-down request go back to the plant. With a
controller (an object with ``step(y, valid) -> u``, optionally with a gain-schedule update callback) the loop
also runs it at ``controller_rate_hz`` and reports its commands to the supervisor.

Everything is seeded; a run is a pure function of its arguments.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from wingtunnel.safety.state_machine import Event
from wingtunnel.safety.supervisor import Supervisor, displacement_from_range

__all__ = ["Controller", "RunResult", "run_case"]


class Controller(Protocol):
    def reset(self) -> None: ...

    def step(self, y: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray: ...


@dataclass
class RunResult:
    """Outcome of one run.

    ``limit_crossed_s``: first laser period at which the *true* tip displacement (plant output, no noise)
    exceeded ``limit_m`` (``None`` if never). ``tip_abs_m``: per laser period, max |true tip displacement|
    over the tip sensors (float32 to keep batches small).
    """

    events: list[Event]
    deploy_s: float | None
    cause: str | None
    limit_crossed_s: float | None
    max_tip_m: float
    rms_tip_m: float
    duration_s: float
    tip_abs_m: np.ndarray = field(repr=False)
    airspeed_m_s: np.ndarray = field(repr=False)

    def tip_max_between(self, t0_s: float, t1_s: float, rate_hz: float = 1000.0) -> float:
        a, b = round(t0_s * rate_hz), round(t1_s * rate_hz)
        seg = self.tip_abs_m[a:b]
        return float(seg.max()) if seg.size else math.nan


def run_case(
    model: Any,
    *,
    duration_s: float,
    profile: Any,
    gust_rms_rad: float,
    seed: int,
    safety: Mapping[str, Any] | None = None,
    controller: Controller | None = None,
    controller_update: Callable[[float, float], None] | None = None,
    controller_rate_hz: float = 500.0,
    limit_m: float | None = None,
    act_on_deploy: bool = True,
    laser_rate_hz: float = 1000.0,
    airspeed_step_m_s: float = 0.25,
    sensor_fault: Callable[[float], Sequence[bool]] | None = None,
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run the plant with the supervisor in the loop.

    Parameters
    ----------
    model
        An :class:`~wingtunnel.model.base.AeroelasticModel` (e.g. ``load_model("wing-baseline")``).
    duration_s
        Simulated time.
    profile
        :class:`wingtunnel.sim.tunnel.AirspeedProfile`.
    gust_rms_rad
        RMS of the white-noise gust angle of attack (:class:`wingtunnel.sim.gust.WhiteNoiseGust`), 0 for none.
    seed
        Seed of the gust and the sensor noise.
    safety
        Supervisor configuration (``sensors`` is filled in from the plant).
    controller
        ``None``: controller off (no commands, reported off).
    controller_update
        Called with ``(airspeed_m_s, stopper_position)`` before each controller step (gain schedule).
    limit_m
        Displacement of the *true* tip response reported as ``limit_crossed_s`` (default: the supervisor's
        ``displacement.limit_m``).
    act_on_deploy
        Pass the deploy command and the speed-down request to the plant.
    sensor_fault
        ``f(t_s) -> [bool per laser]``: lasers faulted at that time (NaN readings).
    progress
        Called with the simulated time every simulated second.
    """
    from wingtunnel.sim.gust import NoGust, WhiteNoiseGust
    from wingtunnel.sim.plant import PlantOptions, PlantSimulator

    dt_ns = 500_000
    gust = WhiteNoiseGust(gust_rms_rad, dt_ns * 1e-9, seed) if gust_rms_rad > 0 else NoGust()
    sim = PlantSimulator(
        model,
        PlantOptions(dt_ns=dt_ns, profile=profile, gust=gust, seed=seed, airspeed_step_m_s=airspeed_step_m_s),
    )
    names = list(sim.laser_names)
    cfg = dict(safety or {})
    cfg["sensors"] = names
    sup = Supervisor(cfg)
    if limit_m is None:
        limit_m = float(sup.config["displacement"]["limit_m"])
    ranges = [(s.min_range_m, s.max_range_m) for s in sim.lasers]
    tip_rows = [names.index(n) for n in sim.tip_names]
    n_l = len(names)
    buf = np.zeros(n_l)
    period_ns = round(1e9 / laser_rate_hz)
    n_steps = round(duration_s * laser_rate_hz)
    ctl_every = max(1, round(laser_rate_hz / controller_rate_hz)) if controller is not None else 0
    if controller is not None:
        n_in = len(sim.input_names)
        u = np.zeros(n_in)
        valid_all = np.ones(n_l, dtype=bool)
    tip_abs = np.zeros(n_steps, dtype=np.float32)
    air = np.zeros(n_steps, dtype=np.float32)
    deploy_s: float | None = None
    limit_s: float | None = None
    commanded = False
    speed_req = False
    sumsq = 0.0
    for k in range(1, n_steps + 1):
        t_ns = k * period_ns
        t_s = t_ns * 1e-9
        sim.advance_to(t_ns)
        if sensor_fault is not None:
            for lz, f in zip(sim.lasers, sensor_fault(t_s), strict=True):
                lz.set_fault(bool(f))
        readings = sim.read_lasers()
        for i in range(n_l):
            buf[i] = displacement_from_range(readings[i], *ranges[i])
        d = sim.laser_displacements_m
        tip = max(abs(float(d[i])) for i in tip_rows)
        tip_abs[k - 1] = tip
        air[k - 1] = sim.airspeed_m_s
        sumsq += tip * tip
        if limit_s is None and tip > limit_m:
            limit_s = t_s
        command = False
        if controller is not None and k % ctl_every == 0:
            if controller_update is not None:
                controller_update(sim.airspeed_m_s, sim.stopper_position)
            u = controller.step(buf.copy(), valid_all)
            sim.set_command(u)
            command = True
        out = sup.step(
            t_s,
            laser_m=buf,
            airspeed_m_s=sim.airspeed_m_s,
            stopper_position=sim.stopper_position,
            command=command,
            controller_on=controller is not None if k == 1 else None,
        )
        if out.deploy and deploy_s is None:
            deploy_s = t_s
        if act_on_deploy:
            if out.deploy != commanded:
                sim.command_stopper(out.deploy)
                commanded = out.deploy
            if out.speed_down and not speed_req and out.speed_request_m_s is not None:
                sim.request_speed(out.speed_request_m_s)
                speed_req = True
        if progress is not None and k % round(laser_rate_hz) == 0:
            progress(t_s)
    return RunResult(
        events=list(sup.events),
        deploy_s=deploy_s,
        cause=sup.cause,
        limit_crossed_s=limit_s,
        max_tip_m=float(tip_abs.max()) if n_steps else 0.0,
        rms_tip_m=math.sqrt(sumsq / n_steps) if n_steps else 0.0,
        duration_s=duration_s,
        tip_abs_m=tip_abs,
        airspeed_m_s=air,
    )


def lqg_controller(
    model: Any,
    model_name: str,
    airspeed_m_s: float,
    *,
    rate_hz: float = 500.0,
    actuators: Sequence[str] = ("piezo_inboard", "piezo_outboard"),
) -> tuple[Controller, Callable[[float, float], None]]:
    """The controller node's LQG gain schedule (:mod:`wingtunnel.nodes.lqg_schedule`) as a harness
    controller: all plant lasers in, every model input out (NaN = inputs it does not drive).

    The schedule is designed at start on ``airspeed_m_s`` +/- 10 m/s (the node's default grid).
    """
    from wingtunnel.config.schema import validate
    from wingtunnel.nodes.controller import PARAMETERS
    from wingtunnel.nodes.lqg_schedule import lqg_schedule

    ss = model.state_space(airspeed_m_s)
    lasers = [n[len("laser_") :] for n in ss.output_names if n.startswith("laser_")]
    params = validate(
        {
            "model": model_name,
            "sensors": lasers,
            "actuators": list(actuators),
            "rate_hz": rate_hz,
            "initial_airspeed_m_s": airspeed_m_s,
        },
        PARAMETERS,
        "controller",
    )
    sched = lqg_schedule(params)
    comp = sched.compensator()
    y_idx = np.array([lasers.index(s) for s in sched.sensor_names], dtype=int)
    u_idx = np.array([list(ss.input_names).index(a) for a in sched.actuator_names], dtype=int)
    u_full = np.full(len(ss.input_names), math.nan)

    class _Lqg:
        def reset(self) -> None:
            comp.reset()

        def step(self, y: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
            ok = np.isfinite(y[y_idx])
            yy = np.where(ok, y[y_idx], 0.0)
            u = comp.step(yy, ok)
            u_full[u_idx] = u
            return u_full

    def update(v: float, p: float) -> None:
        sched.update(comp, v, p)

    return _Lqg(), update


def model_safety_config(model: Any, *, limit_m: float | None = None) -> tuple[dict[str, Any], Any]:
    """Supervisor configuration derived from a model's stowed flutter analysis, and that analysis.

    - ``airspeed.stowed_flutter_speed_m_s``: the model's open-loop flutter speed (stopper stowed);
    - ``growth.band_min_hz/band_max_hz``: half to twice the flutter frequency (the modes that coalesce);
    - ``growth.sensors``: the tip sensors (``tip*`` laser outputs), else every laser.

    This is what the batch and the end-to-end tests use, and what a stopper node should do for a model.
    """
    from wingtunnel.model.analysis.flutter import find_instabilities

    fl = find_instabilities(model)
    ss = model.state_space(0.0)
    lasers = [n[len("laser_") :] for n in ss.output_names if n.startswith("laser_")]
    tips = [n for n in lasers if n.startswith("tip")] or lasers
    cfg: dict[str, Any] = {"growth": {"sensors": tips}}
    if fl.flutter_speed_m_s is not None and fl.first_instability == "flutter":
        cfg["airspeed"] = {"stowed_flutter_speed_m_s": float(fl.flutter_speed_m_s)}
        if fl.flutter_frequency_hz is not None:
            f = float(fl.flutter_frequency_hz)
            cfg["growth"]["band_min_hz"] = 0.5 * f
            cfg["growth"]["band_max_hz"] = 2.0 * f
    if limit_m is not None:
        cfg["displacement"] = {"limit_m": float(limit_m)}
    return cfg, fl
