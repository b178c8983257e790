"""Controller step: the compensator the controller node runs, against the same products bare in NumPy.

*Ours* is the :class:`~wingtunnel.control.lqg.LQGCompensator` that ``wingtunnel.nodes.lqg_schedule`` hands the
controller node (loaded from the saved gain schedule, interpolated at the benchmark condition), called as the
node calls it: ``comp.step(y, new)`` with the bool mask of fresh sensors. *Tick* is the whole controller-node
timer callback on the inproc backend (sample bookkeeping, schedule check, the step, JointState build and
publish, loop timing). The *floor* is the step's linear algebra alone with preallocated outputs::

    yp = C xb;  e = y - yp;  xh = xb + M e;  u = -K xh;  xb = [Phi Gamma] [xh; u]

The three are timed interleaved (one of each per iteration, ``perf_counter_ns``) so that they see the same
machine load; the garbage collector is off during the measurement, as in the node processes.
"""

from __future__ import annotations

import gc
import time
from typing import Any

import numpy as np

from wingtunnel.bench.common import AIRSPEED_M_S, Fixture, pstats

__all__ = ["bench_controller_step"]


def _controller_node(fx: Fixture, rate_hz: float) -> Any:
    from wingtunnel.nodes import controller as cn
    from wingtunnel.transport.inproc import InprocBackend

    fx.schedule(rate_hz)
    cfg = fx.session_config("inproc", 1.0, rate_hz)
    from wingtunnel.config.session import node_parameters

    params = node_parameters(cfg, fx.sensors)["controller"]
    params["sensors"] = fx.sensors
    be = InprocBackend()
    node = be.create_node(cn.NODE_NAME, parameters=params)
    values = node.declare_parameters(cn.PARAMETERS)
    return be, cn.setup(node, values)


def bench_controller_step(fx: Fixture, rate_hz: float = 1000.0, n: int = 20000) -> dict[str, Any]:
    """Timings [us] of the compensator step, of the node tick and of the bare-NumPy floor."""
    be, ctl = _controller_node(fx, rate_hz)
    comp = ctl.comp
    p, m = comp.n_sensors, comp.n_inputs
    rng = np.random.default_rng(7)
    ys = rng.normal(0.0, 1e-4, size=(n, p))
    new = np.ones(p, dtype=bool)
    # the node tick: fill the node's measurement as its laser callbacks would
    ctl._have[:] = True
    ctl._stamps[:] = [0] * p
    # floor: the same matrices, bare
    mats = comp.matrices
    C = np.ascontiguousarray(mats["C"])
    M = np.ascontiguousarray(mats["M"][-1])
    negK = np.ascontiguousarray(-mats["K"])
    PG = np.ascontiguousarray(np.hstack([mats["Phi"], mats["Gamma"]]))
    nx = C.shape[1]
    xb = np.zeros(nx)
    xu = np.zeros(nx + m)
    xh, u = xu[:nx], xu[nx:]
    yp, e, t = np.zeros(p), np.zeros(p), np.zeros(nx)
    dot, sub, add = np.dot, np.subtract, np.add
    clock = time.perf_counter_ns
    ours = np.empty(n, dtype=np.int64)
    tick = np.empty(n, dtype=np.int64)
    floor = np.empty(n, dtype=np.int64)
    warm = min(1000, n)
    gc.collect()
    gc.disable()
    try:
        for k in range(-warm, n):
            y = ys[k % n]
            t0 = clock()
            comp.step(y, new)
            t1 = clock()
            dot(C, xb, out=yp)
            sub(y, yp, out=e)
            dot(M, e, out=t)
            add(xb, t, out=xh)
            dot(negK, xh, out=u)
            dot(PG, xu, out=xb)
            t2 = clock()
            ctl.y[:] = y
            ctl._new[:] = True
            t3 = clock()
            ctl._on_timer()
            t4 = clock()
            if k >= 0:
                ours[k] = t1 - t0
                floor[k] = t2 - t1
                tick[k] = t4 - t3
    finally:
        gc.enable()
    overhead = np.empty(1000, dtype=np.int64)
    for k in range(1000):
        a = clock()
        overhead[k] = clock() - a
    ctl.close()
    be.shutdown()
    s_ours, s_floor, s_tick = pstats(ours, 1e-3), pstats(floor, 1e-3), pstats(tick, 1e-3)
    return {
        "controller_step_us": s_ours,
        "controller_step_floor_us": s_floor,
        "controller_tick_us": s_tick,
        "controller_step_ratio_p50": s_ours["p50"] / s_floor["p50"],
        "controller_step_ratio_p99": s_ours["p99"] / s_floor["p99"],
        "controller_step_info": {
            "rate_hz": rate_hz,
            "airspeed_m_s": AIRSPEED_M_S,
            "n_states": int(comp.n_states),
            "n_sensors": int(p),
            "n_inputs": int(m),
            "samples": int(n),
            "timer_overhead_ns_p50": float(np.percentile(overhead, 50)),
        },
    }
