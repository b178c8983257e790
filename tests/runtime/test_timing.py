"""Loop timing statistics with a fake clock (absolute deadlines, skipped periods, overruns, jitter)."""

from __future__ import annotations

import types

import pytest

from wingtunnel.nodes.timing import LoopTimer, timer_lateness_ns
from wingtunnel.transport import timing as sched


def test_on_time_loop_has_no_jitter_or_misses() -> None:
    lt = LoopTimer(2_000_000)
    for k in range(100):
        lt.begin(10_000_000 + 2_000_000 * k)
        lt.end(10_000_000 + 2_000_000 * k + 300_000)
    s = lt.summary()
    assert s["rate_hz"] == pytest.approx(500.0)
    assert s["deadline_misses"] == 0 and s["jitter_max_us"] == 0.0
    assert s["exec_p99_us"] == pytest.approx(300.0)


def test_late_wakeups_skipped_periods_and_overruns() -> None:
    P = 1_000_000
    lt = LoopTimer(P)
    starts = [0, P + 200_000, 2 * P, 5 * P + 100_000, 6 * P]  # 2nd late by 0.2 ms; 3 periods skipped
    for i, t in enumerate(starts):
        lt.begin(t)
        lt.end(t + (1_500_000 if i == 4 else 100_000))  # last one runs past the next deadline
    s = lt.summary()
    assert s["skipped_periods"] == 2  # deadlines 3P and 4P never ran
    assert s["overruns"] == 1
    assert s["deadline_misses"] == 3
    assert s["lateness_p99_us"] == pytest.approx(200.0, rel=0.05)  # lateness of the late wake-up
    assert s["jitter_max_us"] == pytest.approx(2100.0)  # 3.1 ms period instead of 1 ms


def test_loop_counts_the_misses_its_timer_counted_after_a_late_first_tick(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A node's loop figures follow its timer's deadlines, not a grid from its first tick's start.

    The real scheduler (:class:`DeadlineLoop`) on a fake clock runs a 1 kHz callback the way the plant's is
    run: the first tick starts 5.3 ms late (start-up: the node was created 5 periods before its loop ran) and
    runs 2.4 ms (the scheduler skips those 5 deadlines and 2 more), the others
    take 0.35-0.45 ms and one in 500 runs 1.6 ms. Before the loop took the timer's lateness, its grid from
    the first start ran 0.7 ms ahead of the timer's after that first skip: it counted 6 of the 7 skipped
    deadlines and all 2994 ticks as overruns (a 60 s default session's plant reported 40041 deadline misses
    with its timer on time)."""
    clock = types.SimpleNamespace(t=0)
    monkeypatch.setattr(sched, "time", types.SimpleNamespace(monotonic_ns=lambda: clock.t))
    P = 1_000_000

    def wait(timeout_ns: int) -> int:  # nothing arrives: time passes to the deadline
        clock.t += timeout_ns
        return 0

    loop = sched.DeadlineLoop(wait, lambda now: None)
    timer = sched.PeriodicTimer(P, lambda: None)
    lt = LoopTimer(P)
    long_ticks = 0

    def tick() -> None:
        nonlocal long_ticks
        n = lt.ticks
        lt.begin(clock.t, timer_lateness_ns(timer))
        work = 2_400_000 if n == 0 else 1_600_000 if n % 500 == 499 else 350_000 + 50_000 * (n % 3)
        long_ticks += work > P
        clock.t += work
        lt.end(clock.t)

    timer.callback = tick
    loop.add(timer, 10 * P - 5_300_000)  # the first tick 5.3 ms late
    clock.t = 10 * P
    loop.run(types.SimpleNamespace(is_set=lambda: False), until_mono_ns=3010 * P)

    assert timer.stats.missed >= 5 + 2 + 5  # start-up, the first tick's two, one for each long tick after it
    s = lt.summary()
    assert s["skipped_periods"] == timer.stats.missed - 5  # the start-up deadlines are not the loop's misses
    assert s["overruns"] == long_ticks  # exactly the ticks that ran past their next deadline
    assert s["ticks"] == timer.stats.fired
    assert s["lateness_p99_us"] < 1.0  # the scheduler ran every other tick on its deadline


def test_thread_cpu_s_names_the_thread_that_used_the_cpu() -> None:
    """A thread named ``busy`` (prctl, as DDS names its threads) burns 0.3 s of CPU; /proc says it was that
    thread, not the main one."""
    import ctypes
    import threading
    import time

    from wingtunnel.nodes.realtime import thread_cpu_s

    done = threading.Event()
    seen: dict[str, float] = {}

    def busy() -> None:
        ctypes.CDLL(None).prctl(15, b"busy", 0, 0, 0)  # PR_SET_NAME
        t0 = time.thread_time()
        while time.thread_time() - t0 < 0.3:
            pass
        for _tid, (name, cpu_s) in thread_cpu_s().items():  # while this thread still exists
            seen[name] = seen.get(name, 0.0) + cpu_s
        done.set()

    main0 = thread_cpu_s()[threading.get_native_id()][1]
    th = threading.Thread(target=busy)
    th.start()
    done.wait(10.0)
    th.join()
    assert seen.get("busy", 0.0) >= 0.25  # 10 ms ticks
    assert thread_cpu_s()[threading.get_native_id()][1] - main0 < 0.2  # the main thread waited


def test_udp_drops_counts_what_the_kernel_dropped_on_this_processs_full_socket() -> None:
    """:func:`udp_drops` (read from ``/proc``) against the count it must equal: datagrams sent on loopback
    to a socket with a small receive buffer that is not read meanwhile, minus those it then reads, are the
    ones the kernel dropped. The meter starts at 0 and counts exactly those."""
    import socket

    from wingtunnel.nodes.timing import CpuMeter, udp_drops

    meter = CpuMeter()
    assert meter.figures()["socket_drops"] == 0
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        rx.bind(("127.0.0.1", 0))
        before = udp_drops()
        assert before is not None
        sent = 500
        for _ in range(sent):
            tx.sendto(b"x" * 200, rx.getsockname())
        rx.setblocking(False)
        received = 0
        while True:
            try:
                rx.recv(512)
            except BlockingIOError:
                break
            received += 1
        assert 0 < received < sent  # the buffer held some and overflowed
        assert udp_drops() - before == sent - received
        assert meter.figures()["socket_drops"] == sent - received
    finally:
        rx.close()
        tx.close()
