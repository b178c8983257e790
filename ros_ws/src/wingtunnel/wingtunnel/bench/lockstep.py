"""Lockstep speed: simulated seconds per wall second of a whole inproc session (plant_sim, controller,
stopper nodes in one process on simulated time), with and without the bag recorder, against stepping the same
closed loop without the stack.

Session speed is measured in the steady state: from the session's first progress report (after its first
0.1 s of simulated time; set-up — model, schedule load, prewarm — is excluded and reported apart) to its
last. The comparisons run the **same closed-loop discrete system on the same horizon**: the plant (the
model at the benchmark airspeed, exact ZOH over the controller period with the gust held over it) closed with
the linear part of the compensator the session's controller uses (no saturation), state ``[x; xb]``
(:func:`wingtunnel.control.design.closed_loop_matrix`), driven by the white gust sequence:

- ``numpy_floor``: a Python loop of ``z = Acl z + Bcl w[k]`` with preallocated NumPy outputs;
- ``numpy_floor_session_rates``: a Python loop doing the arithmetic the session does per controller period
  (plant steps at 2 kHz, laser outputs at 1 kHz, one compensator update), still without messages;
- ``numpy_floor_with_messages``: that loop's time plus the time of building the session's messages alone
  and handing each to a reader per node that subscribes to it (:func:`messages_alone`: no node logic, no
  transport, the garbage collector off). Every inproc session does at least this much (the same messages
  to within one per topic at the run's ends, ``tests/bench/test_dds_floor.py``), so this is an upper bound
  on its lockstep speed with the design's in-process messages (rosbags dataclasses built by the nodes' own
  builders) and no other cost at all;
- ``dlsim``: ``scipy.signal.dlsim((Acl, Bcl, Ccl, 0, dt), w)``;
- ``forced_response``: python-control ``forced_response(ss(Acl, Bcl, Ccl, 0, dt), T, w)``.
"""

from __future__ import annotations

import gc
import math
import shutil
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wingtunnel.bench.common import AIRSPEED_M_S, Fixture, log

__all__ = ["bench_lockstep", "closed_loop_system", "messages_alone"]


def _session_speed(fx: Fixture, duration_s: float, rate_hz: float, bag: Path | None) -> dict[str, float]:
    from wingtunnel.nodes.session_run import run_session

    cfg = fx.session_config("inproc", duration_s, rate_hz, bag_dir=bag)
    marks: list[tuple[float, float, float]] = []

    def progress(t_s: float, total_s: float) -> None:
        marks.append((t_s, time.perf_counter(), time.process_time()))

    t0 = time.perf_counter()
    run_session(cfg, "inproc", progress=progress)
    total = time.perf_counter() - t0
    (s0, w0, c0), (s1, w1, c1) = marks[0], marks[-1]
    speed = (s1 - s0) / (w1 - w0) if w1 > w0 else float("inf")
    cpu_speed = (s1 - s0) / (c1 - c0) if c1 > c0 else float("inf")
    return {"speed_x": speed, "cpu_speed_x": cpu_speed, "setup_s": w0 - t0, "total_wall_s": total,
            "total_speed_x": duration_s / total}


def closed_loop_system(fx: Fixture, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(Acl, Bcl, Ccl, dt): plant + linear compensator at the benchmark condition; output the lasers."""
    from wingtunnel.control.design import closed_loop_matrix
    from wingtunnel.sim.zoh import zoh_discretize

    sched, _ = fx.schedule(rate_hz)
    d = sched.design_at(AIRSPEED_M_S, 0.0)
    ss = fx.model.state_space(AIRSPEED_M_S)
    dt = 1.0 / rate_hz
    cols = ss.input_index(list(d.actuators))
    g = ss.disturbance_names.index("gust_aoa")
    Ad, BGd = zoh_discretize(ss.A, np.hstack([ss.B[:, cols], ss.G[:, [g]]]), dt)
    m = len(cols)
    Bd, Gd = BGd[:, :m], BGd[:, m:]
    rows = ss.output_index([f"laser_{s}" for s in fx.sensors])
    Cp = ss.C[rows, :]
    Acl = closed_loop_matrix(Ad, Bd, Cp, d)
    n = Ad.shape[0]
    Bcl = np.vstack([Gd, np.zeros((n, 1))])
    Ccl = np.hstack([Cp, np.zeros((Cp.shape[0], n))])
    return Acl, Bcl, Ccl, dt


def _floor(Acl: np.ndarray, Bcl: np.ndarray, w: np.ndarray) -> float:
    z = np.zeros(Acl.shape[0])
    z2 = np.zeros_like(z)
    b = np.ascontiguousarray(Bcl[:, 0])
    tmp = np.zeros_like(z)
    dot, mul, add = np.dot, np.multiply, np.add
    t0 = time.perf_counter()
    for wk in w:
        dot(Acl, z, out=z2)
        mul(b, wk, out=tmp)
        add(z2, tmp, out=z)
    return time.perf_counter() - t0


def _floor_session_rates(fx: Fixture, rate_hz: float, w: np.ndarray) -> float:
    """Per controller period: 2 kHz plant steps, 1 kHz laser outputs, one compensator update (bare)."""
    from wingtunnel.sim.zoh import zoh_discretize

    sched, _ = fx.schedule(rate_hz)
    d = sched.design_at(AIRSPEED_M_S, 0.0)
    ss = fx.model.state_space(AIRSPEED_M_S)
    cols = ss.input_index(list(d.actuators))
    g = ss.disturbance_names.index("gust_aoa")
    plant_dt = 5e-4
    Ad, BGd = zoh_discretize(ss.A, np.hstack([ss.B[:, cols], ss.G[:, [g]]]), plant_dt)
    m = len(cols)
    Bd, Gd = np.ascontiguousarray(BGd[:, :m]), np.ascontiguousarray(BGd[:, m])
    Cp = np.ascontiguousarray(ss.C[ss.output_index([f"laser_{s}" for s in fx.sensors]), :])
    steps = max(1, round(1.0 / rate_hz / plant_dt))
    sample_every = 2  # 1 kHz lasers on a 2 kHz plant
    C, M, negK = d.C, np.ascontiguousarray(d.M[-1]), np.ascontiguousarray(-d.K)
    PG = np.ascontiguousarray(np.hstack([d.Phi, d.Gamma]))
    n, p = Ad.shape[0], Cp.shape[0]
    x, x2, t1, t2 = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    y = np.zeros(p)
    xb = np.zeros(n)
    xu = np.zeros(n + m)
    xh, u = xu[:n], xu[n:]
    yp, e, tn = np.zeros(p), np.zeros(p), np.zeros(n)
    dot, mul, add, sub = np.dot, np.multiply, np.add, np.subtract
    t0 = time.perf_counter()
    for wk in w:
        for j in range(steps):
            dot(Ad, x, out=x2)
            dot(Bd, u, out=t1)
            mul(Gd, wk, out=t2)
            add(x2, t1, out=x2)
            add(x2, t2, out=x)
            if j % sample_every == 0:
                dot(Cp, x, out=y)
        dot(C, xb, out=yp)
        sub(y, yp, out=e)
        dot(M, e, out=tn)
        add(xb, tn, out=xh)
        dot(negK, xh, out=u)
        dot(PG, xu, out=xb)
    return time.perf_counter() - t0


def _reader(typename: str) -> Callable[[Any], None]:
    """What any subscriber of ``typename`` reads of each message at least: the stamp and the payload."""
    sink = [0.0]
    if typename == "sensor_msgs/msg/Range":
        def read(msg: Any) -> None:
            st = msg.header.stamp
            sink[0] = st.sec + st.nanosec + msg.range
    elif typename == "sensor_msgs/msg/JointState":
        def read(msg: Any) -> None:
            st = msg.header.stamp
            sink[0] = st.sec + st.nanosec + len(msg.name) + msg.position[0]
    elif typename == "geometry_msgs/msg/TwistStamped":
        def read(msg: Any) -> None:
            st = msg.header.stamp
            sink[0] = st.sec + st.nanosec + msg.twist.linear.x
    else:
        def read(msg: Any) -> None:
            sink[0] = len(msg.status)
    return read


def messages_alone(state_names: Sequence[str], sensors: Sequence[str], tip_sensors: Sequence[str],
                   rate_hz: float, horizon_s: float) -> dict[str, Any]:
    """Build the messages an inproc session without recording publishes over ``horizon_s`` (every periodic
    topic at its rate, with the nodes' own builders: :func:`wingtunnel.bench.dds_floor.message_builders`)
    and hand each to a reader per node that subscribes to it (:func:`~wingtunnel.bench.dds_floor.role_topics`,
    from the topic table); no node logic, no transport.

    Returns
    -------
    dict
        ``wall_s`` (the loop's wall time), ``messages`` and ``deliveries`` (``{topic: count}``).
    """
    from wingtunnel.bench.dds_floor import message_builders, role_topics
    from wingtunnel.msgs import topics as tp

    roles = role_topics(sensors, tip_sensors, rate_hz, recorder=False)
    builders = message_builders(state_names, sensors)
    tick_ns = round(1e9 / tp.TOPICS[tp.LASER_PATTERN].rate_hz)  # the sample instants (1 kHz)
    takers = [t for rt in roles.values() for t in rt["takes"]]
    writes = [(t, max(1, round(period / tick_ns))) for rt in roles.values() for t, period in rt["writes"]
              if period > 0]
    cycle = math.lcm(*(every for _, every in writes))
    plan: list[list[tuple[Callable[[int], Any], tuple[Callable[[Any], None], ...]]]] = [
        [(builders[t], tuple(_reader(tp.topic_spec(t).typename) for _ in range(takers.count(t))))
         for t, every in writes if k % every == 0]
        for k in range(cycle)
    ]
    n = round(horizon_s * 1e9 / tick_ns)
    messages = {t: 0 for t, _ in writes}
    for t, every in writes:
        messages[t] += (n - 1) // every + 1  # instants 0, every, 2 every, ... below n
    deliveries = {t: c * takers.count(t) for t, c in messages.items()}
    gc.collect()
    gc.disable()  # not even the collector's passes: the bound is what no session can beat
    try:
        t0 = time.perf_counter()
        for k in range(n):
            t_ns = k * tick_ns
            for build, readers in plan[k % cycle]:
                msg = build(t_ns)
                for read in readers:
                    read(msg)
        wall = time.perf_counter() - t0
    finally:
        gc.enable()
    return {"wall_s": wall, "messages": messages, "deliveries": deliveries}


def _messages_alone(fx: Fixture, rate_hz: float, horizon_s: float) -> dict[str, Any]:
    """:func:`messages_alone` for the bench's session (its model, lasers and the stopper's monitored ones)."""
    tips = fx.monitored_sensors(fx.session_config("inproc", horizon_s, rate_hz))
    states = fx.model.state_space(AIRSPEED_M_S).state_names
    return messages_alone(states, fx.sensors, tips, rate_hz, horizon_s)


def bench_lockstep(fx: Fixture, duration_s: float, rate_hz: float = 500.0) -> dict[str, Any]:
    """Speeds (simulated s per wall s) of the inproc session and of the comparisons on the same horizon."""
    import control
    from scipy import signal

    no_rec = _session_speed(fx, duration_s, rate_hz, None)
    log(f"inproc session {duration_s:g} s without recording: {no_rec['speed_x']:.1f}x real time "
        f"({no_rec['cpu_speed_x']:.1f}x per CPU second)")
    bag = fx.workdir / "lockstep-bag"
    rec = _session_speed(fx, duration_s, rate_hz, bag)
    shutil.rmtree(bag, ignore_errors=True)
    log(f"inproc session {duration_s:g} s with recording: {rec['speed_x']:.1f}x real time "
        f"({rec['cpu_speed_x']:.1f}x per CPU second)")
    Acl, Bcl, Ccl, dt = closed_loop_system(fx, rate_hz)
    N = round(duration_s / dt)
    sigma = fx.design_parameters(rate_hz).gust_rms_rad or 0.0
    w = np.random.default_rng(3).normal(0.0, sigma / np.sqrt(dt), size=N)  # white: intensity sigma^2 s
    horizon = N * dt
    c0 = time.process_time()
    t_floor = _floor(Acl, Bcl, w)
    c1 = time.process_time()
    t_rates = _floor_session_rates(fx, rate_hz, w)
    c2 = time.process_time()
    msgs = _messages_alone(fx, rate_hz, N * dt)
    tvec = np.arange(N) * dt
    t0 = time.perf_counter()
    signal.dlsim((Acl, Bcl, Ccl, np.zeros((Ccl.shape[0], 1)), dt), w[:, None], t=tvec)
    t_dlsim = time.perf_counter() - t0
    sys_d = control.ss(Acl, Bcl, Ccl, np.zeros((Ccl.shape[0], 1)), dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        control.forced_response(sys_d, T=tvec, U=w)
        t_fr = time.perf_counter() - t0
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    out = {
        "no_recording": no_rec["speed_x"],
        "recording": rec["speed_x"],
        "numpy_floor": horizon / t_floor,
        "numpy_floor_session_rates": horizon / t_rates,
        "numpy_floor_with_messages": horizon / (t_rates + msgs["wall_s"]),
        "dlsim": horizon / t_dlsim,
        "forced_response": horizon / t_fr,
    }
    info = {
        "duration_s": duration_s,
        "controller_rate_hz": rate_hz,
        "closed_loop_states": int(Acl.shape[0]),
        "closed_loop_spectral_radius": rho,
        "steps": int(N),
        "numpy_floor_cpu_speed_x": horizon / max(c1 - c0, 1e-9),
        "numpy_floor_session_rates_cpu_speed_x": horizon / max(c2 - c1, 1e-9),
        "messages_alone_ms_per_s": msgs["wall_s"] / horizon * 1e3,
        "messages_per_s": sum(msgs["messages"].values()) / horizon,
        "deliveries_per_s": sum(msgs["deliveries"].values()) / horizon,
        "no_recording_cpu_speed_x": no_rec["cpu_speed_x"],
        "recording_cpu_speed_x": rec["cpu_speed_x"],
        "no_recording_setup_s": no_rec["setup_s"],
        "no_recording_total_wall_s": no_rec["total_wall_s"],
        "recording_setup_s": rec["setup_s"],
        "recording_total_wall_s": rec["total_wall_s"],
    }
    log("closed loop alone: numpy {numpy_floor:.0f}x, numpy at session rates "
        "{numpy_floor_session_rates:.0f}x, dlsim {dlsim:.0f}x, "
        "forced_response {forced_response:.0f}x".format(**out))
    log("numpy at session rates plus the session's messages alone (no node logic): "
        f"{out['numpy_floor_with_messages']:.0f}x "
        f"({out['numpy_floor_with_messages'] / out['numpy_floor_session_rates']:.2f} of the floor at session "
        f"rates; {info['messages_per_s']:.0f} messages and {info['deliveries_per_s']:.0f} deliveries per "
        f"simulated s, {info['messages_alone_ms_per_s']:.1f} ms)")
    return {"lockstep_speed_x": out, "lockstep_info": info}
