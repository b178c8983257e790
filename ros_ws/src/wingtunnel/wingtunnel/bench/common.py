"""Shared pieces of ``wingtunnel bench``: the benchmark fixture (model, sensors, gain schedules designed once
and saved for the sessions), percentile helpers, the load average and progress lines on stderr."""

from __future__ import annotations

import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["AIRSPEED_M_S", "CpuShare", "Fixture", "ForeignRealtime", "load_avg", "log", "pstats"]

#: Flight condition of every benchmark: the default session's (above open-loop flutter, the LQG holds it).
AIRSPEED_M_S = 57.0


def log(msg: str) -> None:
    """A progress line on stderr (always: the bench is long, CI logs want them)."""
    print(f"bench: {msg}", file=sys.stderr, flush=True)


def load_avg() -> list[float]:
    """1, 5, 15 minute load averages (``os.getloadavg``)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        return [float("nan")] * 3


class CpuShare:
    """Machine-wide CPU between construction and :meth:`shares` / :meth:`busy_cores`.

    :meth:`shares` are ``/proc/stat``'s (psutil.cpu_times). Without ``CONFIG_VIRT_CPU_ACCOUNTING`` the kernel
    charges each scheduler tick (250 Hz on the bench's VM) whole to what runs at that instant, so a loop
    woken on the same millisecond grid reads fully busy or fully idle depending on its phase: a 1 kHz loop
    using 0.32 core read 1.00, 0.00 and 0.97 core in three runs (docs/benchmarks.md, "Twenty-fourth
    session"). Its user/system/idle split is no measure of a session's CPU; ``steal`` is read from the
    hypervisor's steal clock (paravirt steal time) and accumulates, so it is not sampled the same way: it is
    the time the hypervisor ran something else on our virtual CPUs, which no priority inside the guest
    protects a real-time loop from.

    :meth:`busy_cores` is the machine's CPU from the tasks' own run times, which the scheduler keeps to the
    nanosecond: this process and the children it reaped (``os.times``), every other process alive at both
    ends (its difference) and every one started since (its whole time). Only a process that is not ours and
    both started and ended in between is not counted.
    """

    def __init__(self) -> None:
        import psutil

        self._t0 = psutil.cpu_times()
        self._wall0 = time.monotonic()
        self._own0 = _own_and_reaped_cpu_s()
        self._tasks0 = _task_cpu_s()

    def shares(self) -> dict[str, float]:
        """``/proc/stat``'s shares (tick samples: see the class docstring)."""
        import psutil

        t1 = psutil.cpu_times()
        d = {k: getattr(t1, k) - getattr(self._t0, k) for k in t1._fields}
        total = sum(d.values()) or 1.0
        keep = ("user", "system", "idle", "iowait", "steal", "nice")
        return {k: round(d[k] / total, 4) for k in keep if k in d}

    def busy_cores(self) -> float:
        """Cores busy on average since construction, from the tasks' own CPU times."""
        wall = max(time.monotonic() - self._wall0, 1e-9)
        cpu = _own_and_reaped_cpu_s() - self._own0
        for pid, (created, cpu_s) in _task_cpu_s().items():
            was = self._tasks0.get(pid)
            # a pid not there at the start (or reused since: another create time) started since
            cpu += cpu_s - was[1] if was is not None and was[0] == created else cpu_s
        return round(cpu / wall, 4)


def _own_and_reaped_cpu_s() -> float:
    """This process's CPU seconds and those of the descendants it has waited for."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _task_cpu_s() -> dict[int, tuple[float, float]]:
    """``{pid: (create time, CPU seconds)}`` of every other process (psutil; unreadable ones are left out)."""
    import psutil

    me = os.getpid()
    out: dict[int, tuple[float, float]] = {}
    for proc in psutil.process_iter(["pid", "create_time", "cpu_times"]):
        info = proc.info
        ct = info.get("cpu_times")
        if info["pid"] == me or ct is None or info.get("create_time") is None:
            continue
        out[int(info["pid"])] = (float(info["create_time"]), float(ct.user + ct.system))
    return out


class ForeignRealtime:
    """Samples, once a second in a thread, the user processes running SCHED_FIFO/SCHED_RR that are not this
    process or its descendants (other sessions and tests competing with the benchmark's real-time loop)."""

    def __init__(self, interval_s: float = 1.0) -> None:
        import threading

        self.interval_s = interval_s
        self.samples: list[int] = []
        self.names: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-foreign-rt", daemon=True)

    def __enter__(self) -> ForeignRealtime:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def _count(self) -> int:
        import psutil

        me = psutil.Process()
        mine = {me.pid, *(c.pid for c in me.children(recursive=True))}
        n = 0
        for p in psutil.process_iter(["pid", "ppid", "name"]):
            pid = p.info["pid"]
            if pid in mine or pid <= 2 or p.info["ppid"] == 2:  # ours, init, kernel threads
                continue
            try:
                if os.sched_getscheduler(pid) in (os.SCHED_FIFO, os.SCHED_RR):
                    n += 1
                    self.names.add(str(p.info["name"]))
            except OSError:
                continue
        return n

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.samples.append(self._count())
            except Exception:  # never disturb the benchmark
                pass
            self._stop.wait(self.interval_s)

    def summary(self) -> dict[str, float]:
        v = self.samples or [0]
        return {"max": float(max(v)), "mean": float(sum(v) / len(v))}


def pstats(values: ArrayLike, scale: float = 1.0) -> dict[str, float]:
    """p50/p99/max (and mean) of ``values * scale``."""
    v = np.asarray(values, dtype=float) * scale
    if v.size == 0:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0, "mean": 0.0}
    return {
        "p50": float(np.percentile(v, 50)),
        "p99": float(np.percentile(v, 99)),
        "max": float(v.max()),
        "mean": float(v.mean()),
    }


@dataclass
class Fixture:
    """The model and the gain schedules every part of the bench uses (designed once per rate).

    The schedules are saved to ``workdir`` so that the session's controller node loads them
    (``schedule_file``) instead of designing at start-up.
    """

    quick: bool
    model_name: str = "wing-baseline"
    actuators: tuple[str, ...] = ("piezo_inboard", "piezo_outboard")
    workdir: Path = field(default_factory=lambda: Path(tempfile.mkdtemp(prefix="wingtunnel-bench-")))
    _model: Any = None
    _schedules: dict[float, tuple[Any, Path]] = field(default_factory=dict)

    @property
    def model(self) -> Any:
        if self._model is None:
            from wingtunnel.nodes.models import load_node_model

            self._model = load_node_model(self.model_name, {})
        return self._model

    @property
    def sensors(self) -> list[str]:
        ss = self.model.state_space(AIRSPEED_M_S)
        return [n[len("laser_"):] for n in ss.output_names if n.startswith("laser_")]

    def monitored_sensors(self, cfg: dict[str, Any]) -> list[str]:
        """The lasers the stopper of session ``cfg`` subscribes to (its monitored sensors, else every one)."""
        from wingtunnel.config.session import node_parameters

        return list(node_parameters(cfg, self.sensors)["stopper"]["monitored_sensors"]) or self.sensors

    def _session_overrides(self, backend: str, duration_s: float, rate_hz: float, *,
                           bag_dir: Path | None = None, schedule_file: str = "") -> dict[str, Any]:
        """The default session's file overrides of every bench session: the bench's model, actuators and
        airspeed, the rate, the bag. Quick mode: a one-point design grid (the condition)."""
        controller: dict[str, Any] = {"rate_hz": rate_hz, "schedule_file": schedule_file,
                                      "actuators": list(self.actuators)}
        if self.quick:
            controller["schedule_airspeeds_m_s"] = [AIRSPEED_M_S]
        return {
            "backend": backend,
            "duration_s": duration_s,
            "model": self.model_name,
            "airspeed": {"kind": "constant", "airspeed_m_s": AIRSPEED_M_S},
            "controller": controller,
            "bag": {"enabled": bag_dir is not None, "dir": "" if bag_dir is None else str(bag_dir)},
        }

    def design_parameters(self, rate_hz: float) -> Any:
        from wingtunnel.config.session import load_session
        from wingtunnel.control.design import DesignParameters

        cfg = load_session(None, {})
        return DesignParameters(
            actuators=self.actuators,
            sensors=tuple(f"laser_{s}" for s in self.sensors),
            rate_hz=rate_hz,
            gust_rms_rad=cfg["gust"]["rms_rad"] or None,
        )

    def schedule(self, rate_hz: float) -> tuple[Any, Path]:
        """(GainSchedule, saved file) at ``rate_hz``: the default session's controller design, made by the
        controller node's own code (:func:`wingtunnel.nodes.lqg_schedule.lqg_schedule`: the session's
        design grid, ``rho`` auto, stowed and deployed), so the sessions measured run the controller a
        default session runs."""
        hit = self._schedules.get(rate_hz)
        if hit is None:
            from wingtunnel.config.session import load_session, node_parameters
            from wingtunnel.nodes.lqg_schedule import lqg_schedule

            t0 = time.perf_counter()
            path = self.workdir / f"schedule-{rate_hz:g}hz.npz"
            cfg = load_session(None, self._session_overrides("dds", 1.0, rate_hz))
            params = dict(node_parameters(cfg, self.sensors)["controller"])
            params["schedule_save_path"] = str(path)
            sched = lqg_schedule(params).schedule
            log(f"gain schedule at {rate_hz:g} Hz: {len(params['schedule_airspeeds_m_s'])} airspeeds, "
                f"rho {params['rho']}, {time.perf_counter() - t0:.1f} s")
            hit = self._schedules[rate_hz] = (sched, path)
        return hit

    def session_config(self, backend: str, duration_s: float, rate_hz: float, *,
                       bag_dir: Path | None = None) -> dict[str, Any]:
        """A validated session (the default one) at ``rate_hz`` with the saved schedule."""
        from wingtunnel.config.session import load_session

        _, path = self.schedule(rate_hz)
        return load_session(None, self._session_overrides(backend, duration_s, rate_hz, bag_dir=bag_dir,
                                                          schedule_file=str(path)))
