"""The bench's machine-wide CPU (``CpuShare.busy_cores``) against what the busy processes measured themselves.

``/proc/stat`` is tick-sampled: a loop on the tick's millisecond grid reads fully busy or fully idle by its
phase (docs/benchmarks.md, "Twenty-fourth session"), so the bench counts the tasks' own run times instead.
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from wingtunnel.bench.common import CpuShare

#: A child that runs ``period_us`` loops, busy ``busy_us`` of each on absolute deadlines, for ``dur_s``, then
#: prints its own CPU seconds (``time.process_time``: the scheduler's run time of the process).
_PERIODIC = """
import sys, time
busy_ns, period_ns, dur_s = int(sys.argv[1]) * 1000, int(sys.argv[2]) * 1000, float(sys.argv[3])
t0 = time.monotonic_ns(); nxt = t0
while time.monotonic_ns() - t0 < dur_s * 1e9:
    nxt += period_ns
    end = time.monotonic_ns() + busy_ns
    while time.monotonic_ns() < end:
        pass
    d = nxt - time.monotonic_ns()
    if d > 0:
        time.sleep(d / 1e9)
print(time.process_time())
"""


def _child_cpu_s(busy_us: int, period_us: int, dur_s: float) -> float:
    out = subprocess.run([sys.executable, "-c", _PERIODIC, str(busy_us), str(period_us), str(dur_s)],
                         capture_output=True, text=True, check=True, timeout=60)
    return float(out.stdout.strip())


def test_busy_cores_counts_a_reaped_child_by_its_own_cpu_time() -> None:
    share = CpuShare()
    t0 = time.monotonic()
    child = _child_cpu_s(2000, 2000, 0.6)  # busy all the time: ~0.6 s
    wall = time.monotonic() - t0
    busy_s = share.busy_cores() * wall
    assert child > 0.4
    assert busy_s >= 0.95 * child  # the child's time is in, whatever else ran
    assert busy_s <= 2.0 * wall + 0.05  # and no more than two cores' worth


def test_busy_cores_measures_a_millisecond_loop_that_the_tick_samples_alias() -> None:
    """0.3 ms busy of every 1 ms for 2 s: ~0.3 core by the child's own clock; /proc/stat can read 0 or 1."""
    share = CpuShare()
    t0 = time.monotonic()
    child = _child_cpu_s(300, 1000, 2.0)
    wall = time.monotonic() - t0
    busy_s = share.busy_cores() * wall
    assert child == pytest.approx(0.3 * 2.0, rel=0.35)  # the loop did what it says
    assert busy_s >= 0.95 * child
    # the rest of the machine (this test process, the interpreter's start-up) adds little on an idle one
    assert busy_s <= child + 0.5 * wall
