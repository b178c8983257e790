"""``create_subscription(..., wake=False)`` on dds: the reader does not wake the loop; what it holds is
dispatched at the loop's next wake (here a timer), before that timer's callback. Real DDS on loopback: a
second participant in the process publishes from a thread while the first spins."""

from __future__ import annotations

import threading
import time

import pytest

from wingtunnel.msgs.typestore import msg_class
from wingtunnel.transport.dds import DdsBackend

pytestmark = pytest.mark.dds

TIMER_PERIOD_S = 0.2
SEND_AFTER_TICK_S = 0.05


def _range(value: float) -> object:
    stamp = msg_class("builtin_interfaces/msg/Time")(sec=0, nanosec=0)
    return msg_class("sensor_msgs/msg/Range")(
        header=msg_class("std_msgs/msg/Header")(stamp=stamp, frame_id="x"), radiation_type=1,
        field_of_view=0.0, min_range=0.0, max_range=1.0, range=value, variance=0.0)


@pytest.mark.parametrize("wake", [False, True])
def test_a_reader_without_wake_is_dispatched_with_the_next_timer(domain_id: int, wake: bool) -> None:
    sub_be = DdsBackend(domain_id=domain_id)
    pub_be = DdsBackend(domain_id=domain_id)
    try:
        node = sub_be.create_node("wake_probe")
        events: list[tuple[str, int, float]] = []
        node.create_subscription("sensor_msgs/msg/Range", "/probe/value",
                                 lambda m: events.append(("sample", time.monotonic_ns(), m.range)),
                                 wake=wake)
        ticks: list[int] = []

        def tick() -> None:
            ticks.append(time.monotonic_ns())
            events.append(("tick", ticks[-1], 0.0))

        node.create_timer(TIMER_PERIOD_S, tick)
        pub = pub_be.create_node("wake_source").create_publisher("sensor_msgs/msg/Range", "/probe/value")
        sent: list[int] = []

        def source() -> None:  # one sample SEND_AFTER_TICK_S after each tick, from the second tick on
            t_end = time.monotonic() + 5.0
            while pub.get_subscription_count() < 1 and time.monotonic() < t_end:
                time.sleep(0.005)
            seen = len(ticks)
            while len(sent) < 3 and time.monotonic() < t_end:
                if len(ticks) > seen:
                    seen = len(ticks)
                    time.sleep(SEND_AFTER_TICK_S)
                    sent.append(time.monotonic_ns())
                    pub.publish(_range(float(len(sent))))
                time.sleep(0.001)

        thread = threading.Thread(target=source)
        thread.start()
        sub_be.spin_for(8 * TIMER_PERIOD_S)  # one spin: its start and end are wakes too
        thread.join()
        samples = [e for e in events if e[0] == "sample"]
        assert [v for _, _, v in samples] == [1.0, 2.0, 3.0]
        for k, t_sent in enumerate(sent):
            t_got = samples[k][1]
            nxt = min(t for t in ticks if t > t_sent)
            if wake:  # on arrival, long before the next tick
                assert t_got - t_sent < 0.05e9
                assert nxt - t_got > 0.05e9
            else:  # with the next tick's wake, just before its callback
                assert t_got - t_sent > 0.1e9
                i = events.index(samples[k])
                assert events[i + 1][0] == "tick" and events[i + 1][1] == nxt
                assert 0 <= nxt - t_got < 0.01e9
    finally:
        pub_be.shutdown()
        sub_be.shutdown()
