"""Wall-clock timers of the dds backend on a fake monotonic clock: absolute deadlines, overrun accounting."""

from __future__ import annotations

from typing import Any

import pytest

import wingtunnel.transport.dds as dds_mod
from wingtunnel.transport.dds import DdsBackend

pytestmark = pytest.mark.dds


class FakeClock:
    def __init__(self, t0: int) -> None:
        self.t = t0

    def monotonic_ns(self) -> int:
        return self.t


def test_deadlines_are_absolute_and_overruns_skip_whole_periods(monkeypatch: Any, domain_id: int) -> None:
    be = DdsBackend(domain_id=domain_id)
    try:
        clock = FakeClock(1_000_000_000)
        monkeypatch.setattr(dds_mod.time, "monotonic_ns", clock.monotonic_ns)

        def fake_wait(timeout_ns: int) -> int:  # the WaitSet "sleeps" exactly until the deadline
            clock.t += timeout_ns
            return 0

        monkeypatch.setattr(be._loop, "wait", fake_wait)  # the backend's one wait (WaitSet, triggered drains)
        node = be.create_node("loop")
        period = 2_000_000
        starts: list[int] = []

        def work() -> None:
            starts.append(clock.t)
            clock.t += 100_000 + (2 * period + 300_000 if len(starts) == 3 else 0)  # 3rd call overruns

        timer = node.create_timer(period / 1e9, work)
        t0 = 1_000_000_000
        be._spin(t0 + 20 * period + 1)
        # deadlines t0 + k P; the 3rd callback runs 2.2 P (ends at 5.2 P), so deadlines 4 and 5 are skipped
        expected = [t0 + k * period for k in (1, 2, 3, *range(6, 21))]
        assert starts == expected
        assert timer.stats.missed == 2
        assert timer.stats.fired == len(expected)
        assert timer.stats.max_late_ns == 0  # every callback started exactly on its deadline
    finally:
        be.shutdown()
