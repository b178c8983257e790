"""Timer bookkeeping shared by the backends: absolute deadlines, lateness, deadline misses.

Every backend timer exposes ``timer.stats`` (:class:`TimerStats`). On inproc the lateness is always zero; on
the wall-clock backends it is ``start of callback - deadline``. A *deadline miss* is a callback that starts
more than one period late, i.e. one or more whole periods were skipped (``next += period`` until the deadline
is in the future again, as ros2_control counts overruns). Lateness samples live in a preallocated ring buffer
(no allocation in the loop).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["PeriodicTimer", "TimerStats", "apply_reset", "first_deadline", "timer_period_ns"]


def first_deadline(now_ns: int, period_ns: int, first_due_ns: int | None) -> int:
    """The first deadline of a timer created at ``now_ns``: ``now + period``, or with ``first_due_ns`` the
    earliest ``first_due_ns + k period`` after ``now`` (same clock)."""
    if first_due_ns is None:
        return now_ns + period_ns
    if first_due_ns > now_ns:
        return first_due_ns
    return first_due_ns + ((now_ns - first_due_ns) // period_ns + 1) * period_ns


def timer_period_ns(period_s: float) -> int:
    """A timer period in integer nanoseconds; ``ValueError`` for a period that is not > 0."""
    period_ns = round(period_s * 1e9)
    if period_ns <= 0:
        raise ValueError(f"timer period must be > 0 s, got {period_s!r}")
    return period_ns


def apply_reset(heap: list[tuple[int, int, Any]]) -> None:
    """The timer on top of a scheduler's ``heap`` of ``(deadline, order, timer)`` was reset: its next deadline
    becomes the reset instant + its period (the order, creation order among equal deadlines, is kept)."""
    _, order, timer = heap[0]
    due = timer._restart_at + timer.period_ns
    timer._restart_at = -1
    heapq.heapreplace(heap, (due, order, timer))


class PeriodicTimer:
    """The timer object every backend hands out (:class:`wingtunnel.transport.port.Timer`).

    The backend's scheduler owns the deadlines; this holds the period, the callback, the cancel flag and the
    :class:`TimerStats` (``stats_capacity`` lateness samples kept).
    """

    __slots__ = ("_cancelled", "_clock", "_restart_at", "callback", "period_ns", "period_s", "stats")

    def __init__(self, period_ns: int, callback: Callable[[], None], stats_capacity: int = 8192,
                 clock: Callable[[], int] | None = None) -> None:
        self.period_ns = period_ns
        self.period_s = period_ns / 1e9
        self.callback = callback
        self._cancelled = False
        self._clock = clock
        self._restart_at = -1  # >= 0: reset() at that instant of the scheduler's clock, not yet applied
        self.stats = TimerStats(period_ns, capacity=stats_capacity)

    def cancel(self) -> None:
        self._cancelled = True

    def reset(self) -> None:
        """Restart the period now (the scheduler moves the deadline to now + period when it next looks at
        this timer: a reset costs no wake-up)."""
        if self._clock is not None:
            self._restart_at = self._clock()

    def is_canceled(self) -> bool:
        return self._cancelled


class TimerStats:
    """Lateness and miss counters of one periodic timer.

    Attributes
    ----------
    period_ns
        Nominal period.
    fired
        Callbacks run.
    missed
        Deadlines skipped because the loop was more than a period late.
    last_due_ns, last_start_ns
        Deadline and actual start (same clock as the timer) of the latest callback.
    """

    __slots__ = ("_buf", "_n", "fired", "last_due_ns", "last_start_ns", "max_late_ns", "missed", "period_ns")

    def __init__(self, period_ns: int, capacity: int = 8192) -> None:
        self.period_ns = period_ns
        self.fired = 0
        self.missed = 0
        self.last_due_ns = 0
        self.last_start_ns = 0
        self.max_late_ns = 0
        self._buf = np.zeros(capacity, dtype=np.int64)
        self._n = 0

    def record(self, due_ns: int, start_ns: int) -> None:
        """Note one callback start."""
        late = start_ns - due_ns
        self.fired += 1
        self.last_due_ns = due_ns
        self.last_start_ns = start_ns
        if late > self.max_late_ns:
            self.max_late_ns = late
        buf = self._buf
        buf[self._n % buf.shape[0]] = late
        self._n += 1

    def lateness_ns(self) -> np.ndarray:
        """The recent lateness samples (up to the ring capacity), oldest first."""
        n, cap = self._n, self._buf.shape[0]
        if n <= cap:
            return self._buf[:n].copy()
        i = n % cap
        return np.concatenate([self._buf[i:], self._buf[:i]])

    def jitter_p99_us(self) -> float:
        """99th percentile of the recent callback lateness, microseconds (0 when nothing ran)."""
        lat = self.lateness_ns()
        return float(np.percentile(lat, 99)) / 1e3 if lat.size else 0.0

    def as_dict(self) -> dict[str, float]:
        """Summary for diagnostics."""
        return {"period_ns": float(self.period_ns), "fired": float(self.fired), "missed": float(self.missed),
                "max_late_us": self.max_late_ns / 1e3, "jitter_p99_us": self.jitter_p99_us()}
