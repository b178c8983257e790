"""Loop timing measured by the node itself: period jitter, wake-up lateness, overruns, latency.

A node's periodic callback calls :meth:`LoopTimer.begin` first and :meth:`LoopTimer.end` last, with the
node clock. The loop's deadlines are its timer's: ``begin(now, late_ns)`` takes the lateness the backend's
timer measured (:func:`timer_lateness_ns`), so a tick's deadline is ``now - late_ns`` and the deadlines
skipped between two ticks are the timer's own (from the first tick on: deadlines that passed before it
are start-up). Without ``late_ns`` the deadlines are ``t0 + k * period`` from the first call, which is right
only if that call was on time: a first tick 0.3 ms late puts that grid 0.7 ms ahead of the timer's after
the first skip, and every tick longer than 0.3 ms then counts as an overrun. A 60 s default session's plant
so reported 413 overruns (idle) and 40041 (a bench run) with its timer on time. A *deadline miss* is a
deadline skipped (no tick for it) or a callback whose work ends after the next deadline. Samples go to
preallocated ring buffers (:class:`Ring`), so the loop does not allocate; percentiles are computed only
when diagnostics are reported.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

__all__ = ["CpuMeter", "LoopTimer", "Ring", "timer_lateness_ns", "udp_drops"]


def udp_drops(pid: int | str = "self") -> int | None:
    """UDP datagrams the kernel has dropped on the sockets process ``pid`` holds (a full receive buffer:
    the process did not read in time), from ``/proc/<pid>/net/udp{,6}``; ``None`` where that cannot be read
    (not Linux). DDS repairs a dropped sample only while the writer's history still holds it, so a
    keep-all reader that shows drops here may have lost samples."""
    try:
        inodes = set()
        fd_dir = f"/proc/{pid}/fd"
        for fd in os.listdir(fd_dir):
            try:
                target = os.readlink(f"{fd_dir}/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
        drops = 0
        for table in ("udp", "udp6"):
            try:
                with open(f"/proc/{pid}/net/{table}", encoding="ascii") as f:
                    next(f)
                    for line in f:
                        cols = line.split()
                        if len(cols) >= 13 and cols[9] in inodes:
                            drops += int(cols[-1])
            except FileNotFoundError:
                continue
        return drops
    except (OSError, ValueError, StopIteration):
        return None


class CpuMeter:
    """This process's CPU (user + system) and wall time from the meter's creation, and the UDP datagrams
    dropped on its sockets: what a process that runs beside the nodes (the bag recorder, the live bridge)
    reports of itself at its end."""

    __slots__ = ("_cpu0", "_drops0", "_wall0")

    def __init__(self) -> None:
        self._cpu0, self._wall0 = os.times(), time.monotonic()
        self._drops0 = udp_drops()

    def figures(self) -> dict[str, float | int | None]:
        """``cpu_s``, ``run_wall_s``, ``cpu_fraction`` (cores) and ``socket_drops`` (UDP datagrams the
        kernel dropped on the process's sockets; ``None`` where unknown) so far."""
        cpu1, wall = os.times(), time.monotonic() - self._wall0
        cpu_s = (cpu1.user - self._cpu0.user) + (cpu1.system - self._cpu0.system)
        drops = udp_drops()
        return {"cpu_s": cpu_s, "run_wall_s": wall, "cpu_fraction": cpu_s / wall if wall > 0 else 0.0,
                "socket_drops": None if drops is None or self._drops0 is None else drops - self._drops0}


class Ring:
    """Fixed-capacity ring of int64 samples."""

    __slots__ = ("_buf", "n")

    def __init__(self, capacity: int = 16384) -> None:
        self._buf = np.zeros(capacity, dtype=np.int64)
        self.n = 0

    def add(self, v: int) -> None:
        self._buf[self.n % self._buf.shape[0]] = v
        self.n += 1

    def values(self) -> np.ndarray:
        return self._buf[: min(self.n, self._buf.shape[0])]

    def percentile(self, q: float) -> float:
        v = self.values()
        return float(np.percentile(v, q)) if v.size else 0.0

    def max(self) -> float:
        v = self.values()
        return float(v.max()) if v.size else 0.0


def timer_lateness_ns(timer: Any) -> int | None:
    """How late the running callback of ``timer`` (a :class:`wingtunnel.transport.port.Timer`) started after
    its deadline, as the backend's scheduler measured it (0 on inproc); ``None`` without a timer (a callback
    run by hand, as the bench's controller-tick figure does)."""
    st = getattr(timer, "stats", None)
    if st is None:
        return None
    return max(0, int(st.last_start_ns) - int(st.last_due_ns))


class LoopTimer:
    """Per-loop timing statistics (all times integer nanoseconds of the node clock)."""

    def __init__(self, period_ns: int, capacity: int = 16384) -> None:
        self.period_ns = int(period_ns)
        self.t0_ns: int | None = None
        self.k = 0
        self.ticks = 0
        self.deadline_misses = 0
        self.overruns = 0
        self.last_start_ns = 0
        self.due_ns = 0  # the running tick's deadline
        self.period_jitter = Ring(capacity)  # |actual period - nominal|
        self.lateness = Ring(capacity)  # start - deadline
        self.exec_ns = Ring(capacity)
        self._first_ns = 0

    def begin(self, now_ns: int, late_ns: int | None = None) -> None:
        """A tick starts at ``now_ns``; ``late_ns``: how late after its deadline, as its timer measured it
        (:func:`timer_lateness_ns`; ``None``: the deadlines are ``t0 + k * period`` from the first call)."""
        period = self.period_ns
        if late_ns is not None:
            due = now_ns - late_ns
            if self.t0_ns is not None:
                # deadlines between this tick's and the previous one's: periods the timer skipped
                skipped = (due - self.due_ns + period // 2) // period - 1
                if skipped > 0:
                    self.deadline_misses += int(skipped)
                self.k += 1 + max(0, int(skipped))
        elif self.t0_ns is not None:
            self.k += 1
            due = self.t0_ns + self.k * period
            late = now_ns - due
            if late >= period:  # whole periods skipped: count and resynchronise
                skipped = late // period
                self.deadline_misses += int(skipped)
                self.k += int(skipped)
                due += int(skipped) * period
        else:
            due = now_ns
        if self.t0_ns is None:
            if late_ns is not None:  # the grid point before the first start: its timer's deadlines that
                due = now_ns - late_ns % period  # passed before the loop ran at all are start-up, not misses
            self.t0_ns = due
            self._first_ns = now_ns
            self.k = 0
        else:
            self.lateness.add(now_ns - due)
            self.period_jitter.add(abs(now_ns - self.last_start_ns - period))
        self.due_ns = due
        self.last_start_ns = now_ns
        self.ticks += 1

    def end(self, now_ns: int) -> None:
        self.exec_ns.add(now_ns - self.last_start_ns)
        if now_ns > self.due_ns + self.period_ns:  # the work ran past the next deadline
            self.overruns += 1

    def rate_hz(self) -> float:
        """Measured loop rate over the whole run."""
        if self.ticks < 2:
            return 0.0
        dt = self.last_start_ns - self._first_ns
        return (self.ticks - 1) / (dt * 1e-9) if dt > 0 else 0.0

    def summary(self) -> dict[str, float]:
        """Numbers for /diagnostics and the session summary."""
        return {
            "rate_hz": self.rate_hz(),
            "ticks": float(self.ticks),
            "deadline_misses": float(self.deadline_misses + self.overruns),
            "skipped_periods": float(self.deadline_misses),
            "overruns": float(self.overruns),
            "jitter_p99_us": self.period_jitter.percentile(99) / 1e3,
            "jitter_max_us": self.period_jitter.max() / 1e3,
            "lateness_p99_us": self.lateness.percentile(99) / 1e3,
            "exec_p99_us": self.exec_ns.percentile(99) / 1e3,
        }
