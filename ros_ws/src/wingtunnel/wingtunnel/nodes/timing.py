"""Loop timing measured by the node itself: period jitter, wake-up lateness, overruns, latency.

A node's periodic callback calls :meth:`LoopTimer.begin` first and :meth:`LoopTimer.end` last, with the
node clock. The loop's deadlines are absolute (``t0 + k * period``, ``t0`` = first call), so lateness does not
accumulate; a *deadline miss* is a callback that starts more than one period after its deadline (periods were
skipped) or whose work ends after the next deadline. Samples go to preallocated ring buffers
(:class:`Ring`), so the loop does not allocate; percentiles are computed only when diagnostics are reported.
"""

from __future__ import annotations

import os
import time

import numpy as np

__all__ = ["CpuMeter", "LoopTimer", "Ring", "udp_drops"]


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
        self.period_jitter = Ring(capacity)  # |actual period - nominal|
        self.lateness = Ring(capacity)  # start - deadline
        self.exec_ns = Ring(capacity)
        self._first_ns = 0

    def begin(self, now_ns: int) -> None:
        if self.t0_ns is None:
            self.t0_ns = now_ns
            self._first_ns = now_ns
            self.k = 0
        else:
            self.k += 1
            due = self.t0_ns + self.k * self.period_ns
            late = now_ns - due
            if late >= self.period_ns:  # whole periods skipped: count and resynchronise
                skipped = late // self.period_ns
                self.deadline_misses += int(skipped)
                self.k += int(skipped)
                late -= int(skipped) * self.period_ns
            self.lateness.add(late)
            self.period_jitter.add(abs(now_ns - self.last_start_ns - self.period_ns))
        self.last_start_ns = now_ns
        self.ticks += 1

    def end(self, now_ns: int) -> None:
        self.exec_ns.add(now_ns - self.last_start_ns)
        assert self.t0_ns is not None
        next_due = self.t0_ns + (self.k + 1) * self.period_ns
        if now_ns > next_due:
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
