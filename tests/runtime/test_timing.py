"""Loop timing statistics with a fake clock (absolute deadlines, skipped periods, overruns, jitter)."""

from __future__ import annotations

import pytest

from wingtunnel.nodes.timing import LoopTimer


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
