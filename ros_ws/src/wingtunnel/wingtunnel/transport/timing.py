"""Timer bookkeeping shared by the backends: absolute deadlines, lateness, deadline misses.

Every backend timer exposes ``timer.stats`` (:class:`TimerStats`). On inproc the lateness is always zero; on
the wall-clock backends it is ``start of callback - deadline``. A *deadline miss* is a callback that starts
more than one period late, i.e. one or more whole periods were skipped (``next += period`` until the deadline
is in the future again, as ros2_control counts overruns). Lateness samples live in a preallocated ring buffer
(no allocation in the loop).
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

__all__ = ["DeadlineLoop", "PeriodicTimer", "TimerStats", "apply_reset", "first_deadline", "next_due",
           "timer_period_ns"]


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


def next_due(heap: list[tuple[int, int, Any]], now: int) -> tuple[int, int, Any] | None:
    """The ``(deadline, order, timer)`` on top of a scheduler's ``heap`` if it is due at ``now`` (cancelled
    timers dropped, reset ones rescheduled on the way), else ``None``. The caller runs it and reschedules."""
    while heap and heap[0][0] <= now:
        timer = heap[0][2]
        if timer._cancelled:
            heapq.heappop(heap)
        elif timer._restart_at >= 0:
            apply_reset(heap)
        else:
            return heap[0]
    return None


class _StopFlag(Protocol):
    def is_set(self) -> bool: ...


class DeadlineLoop:
    """The wall-clock scheduler of the dds and rclpy backends: timers on absolute deadlines of the monotonic
    clock (``next += period``; a callback finishing after its next deadline counts the skipped deadlines as
    misses), and between deadlines a wait on the backend's transport that dispatches what arrives.

    Parameters
    ----------
    wait
        ``wait(timeout_ns) -> int``: wait up to ``timeout_ns`` for data, dispatch what arrived, return how
        many samples (the backend's WaitSet; must return early when its stop condition is triggered).
    housekeeping
        ``housekeeping(now_ns)``, run when ``now >= next_housekeeping_ns``; it sets the next instant.
    margin_ns
        Wake this long before a deadline and poll the rest (lower jitter, more CPU); 0 = off.
    """

    __slots__ = ("_order", "heap", "housekeeping", "margin_ns", "next_housekeeping_ns", "wait")

    def __init__(self, wait: Callable[[int], int], housekeeping: Callable[[int], None],
                 margin_ns: int = 0) -> None:
        self.wait = wait
        self.housekeeping = housekeeping
        self.margin_ns = margin_ns
        self.next_housekeeping_ns = 0
        self.heap: list[tuple[int, int, Any]] = []
        self._order = itertools.count()

    def add(self, timer: PeriodicTimer, due_mono_ns: int) -> None:
        """Schedule ``timer`` with its first deadline at ``due_mono_ns`` (monotonic clock)."""
        heapq.heappush(self.heap, (due_mono_ns, next(self._order), timer))

    def run(self, stop: _StopFlag, until_mono_ns: int | None = None, once: bool = False) -> None:
        """Run timers and dispatch data until ``stop`` is set or the monotonic clock reaches
        ``until_mono_ns``; ``once``: return after the first wait that reaches it."""
        heap = self.heap
        mono = time.monotonic_ns
        margin = self.margin_ns
        wait = self.wait
        wait(0)
        while not stop.is_set():
            # data is dispatched by the wait below as it arrives (a transport's read conditions stay
            # triggered while samples are queued, so a sample arriving during a timer callback ends the
            # next wait at once): no separate poll of the readers per iteration
            now = mono()
            if now >= self.next_housekeeping_ns:
                self.housekeeping(now)
            while (top := next_due(heap, now)) is not None:
                due, order, timer = top
                timer.stats.record(due, now)
                timer.callback()
                nxt = due + timer.period_ns
                end = mono()
                if nxt <= end:
                    skipped = (end - nxt) // timer.period_ns + 1
                    timer.stats.missed += skipped
                    nxt += skipped * timer.period_ns
                heapq.heapreplace(heap, (nxt, order, timer))
                now = end
            if until_mono_ns is not None and now >= until_mono_ns:
                break
            if heap and heap[0][2]._restart_at >= 0:
                apply_reset(heap)  # before the wait: a reset timer's old deadline wakes nobody
                continue
            deadline = heap[0][0] if heap else now + 100_000_000
            if until_mono_ns is not None and until_mono_ns < deadline:
                deadline = until_mono_ns
            left = deadline - now - margin
            if left > 0 or not margin:
                wait(max(0, left))  # a timer already due: still one pass over what is ready
            else:
                while mono() < deadline and not stop.is_set():
                    wait(0)  # poll to the deadline, dispatching what arrives meanwhile
            if once and mono() >= (until_mono_ns or 0):
                wait(0)
                break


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
