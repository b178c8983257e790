"""The stopper's supervisor steps pair one sample set's lasers when its inputs are dispatched as the dds
backend does with ``wake=False`` readers: at a wake-up, the deferred readers first in the order they were
subscribed, then the reader that woke the process. A controller status (``/diagnostics``, which stepped the
supervisor at once) used to be dispatched between the two lasers of a set; from then on every step paired
one laser's sample with the other's previous one (review of 2fdf769). Subscribing the other inputs before
the lasers mended that for one dispatch order; the status now waits for the next step, so no order splits
a set (the ``reversed`` case failed with the status stepping at once)."""

from __future__ import annotations

from typing import Any

import pytest

from wingtunnel.nodes import messages as mk
from wingtunnel.nodes import stopper as stopper_node
from wingtunnel.nodes.stopper_supervisor import SupervisorStopperNode
from wingtunnel.transport.inproc import InprocBackend

PERIOD_NS = 1_000_000


class DeferredDispatch:
    """Subscriptions of one node recorded in order; :meth:`wake` dispatches as dds does."""

    def __init__(self, node: Any, order: str) -> None:
        self.node = node
        self.order = order
        self.subs: list[tuple[str, Any, bool]] = []
        self.pending: dict[str, list[Any]] = {}
        inner = node.create_subscription

        def create_subscription(typename: str, topic: str, cb: Any, qos: Any = None, *,
                                wake: bool = True) -> Any:
            self.subs.append((topic, cb, wake))
            return inner("std_msgs/msg/Empty", "/unused" + topic, lambda m: None)  # keeps the node's view

        node.create_subscription = create_subscription

    def arrive(self, topic: str, msg: Any) -> None:
        self.pending.setdefault(topic, []).append(msg)

    def wake(self) -> None:
        subs = self.subs if self.order == "subscribed" else self.subs[::-1]
        for woken in (False, True):
            for topic, cb, wake in subs:
                if wake == woken:
                    for msg in self.pending.pop(topic, []):
                        cb(msg)


def _stopper(order: str) -> tuple[DeferredDispatch, SupervisorStopperNode, list[tuple[float, ...]]]:
    """A stopper on the tip lasers with ``DeferredDispatch(order)``, and the list that collects the stamps of
    the lasers each supervisor step got."""
    be = InprocBackend()
    params = {"monitored_sensors": ["tip_le", "tip_te"], "sensors": ["tip_le", "tip_te", "mid_le", "mid_te"]}
    node = be.create_node(stopper_node.NODE_NAME, parameters=params)
    dispatch = DeferredDispatch(node, order)
    st = SupervisorStopperNode(node, node.declare_parameters(stopper_node.PARAMETERS))
    steps: list[tuple[float, ...]] = []
    step = st.sup.step

    def spy(t_s: float, **kw: Any) -> Any:
        if kw.get("laser_present") is not None:
            steps.append(tuple(kw["laser_t_s"][kw["laser_present"]]))
        return step(t_s, **kw)

    st.sup.step = spy  # type: ignore[method-assignment]
    return dispatch, st, steps


@pytest.mark.parametrize("order", ["subscribed", "reversed"])
def test_a_controller_status_between_two_lasers_of_a_set_does_not_split_the_sets(order: str) -> None:
    dispatch, st, steps = _stopper(order)
    woken = [t for t, _, w in dispatch.subs if w]
    assert woken == ["/wing/laser/tip_te"]  # the set's last laser wakes the node
    status = mk.diagnostic_array(0, [mk.diagnostic_status("controller: loop", {"mode": "flutter"},
                                                         hardware_id="controller")])
    for k in range(1, 40):
        stamp = k * PERIOD_NS
        dispatch.arrive("/wing/laser/tip_le", mk.range_msg(stamp, "laser_tip_le", 0.1, 0.05, 0.15, 1e-10))
        if k % 10 == 5:  # the controller's status arrives after tip_le, before tip_te
            dispatch.arrive("/diagnostics", status)
        dispatch.arrive("/wing/laser/tip_te", mk.range_msg(stamp, "laser_tip_te", 0.1, 0.05, 0.15, 1e-10))
        dispatch.wake()
    pairs = [s for s in steps if len(s) == 2]
    assert len(pairs) >= 38, steps[:6]
    assert all(a == b for a, b in pairs), [p for p in pairs if p[0] != p[1]][:3]
    assert st.sup.controller_on is True and st.sup.controller_healthy is True  # the status got in


@pytest.mark.parametrize("cause", ["watchdog", "lost"])
def test_a_set_split_by_a_watchdog_step_or_a_lost_sample_does_not_mispair_the_later_sets(cause: str) -> None:
    """A watchdog tick that steps the supervisor between a set's two lasers (the timer woke the node after
    tip_le, before tip_te), or a lost tip_le sample, left one laser of the next set pending: every later step
    then paired tip_te's sample with the next instant's tip_le (review of the eighteenth session). A reading
    of another sample instant now steps what is in first."""
    dispatch, st, steps = _stopper("subscribed")
    for k in range(1, 40):
        stamp = k * PERIOD_NS
        if not (cause == "lost" and k == 5):
            dispatch.arrive("/wing/laser/tip_le", mk.range_msg(stamp, "laser_tip_le", 0.1, 0.05, 0.15, 1e-10))
        if cause == "watchdog" and k == 5:
            dispatch.wake()  # the timer's wake-up: the deferred tip_le is dispatched, then the tick steps
            st._step(st._now_s())
        dispatch.arrive("/wing/laser/tip_te", mk.range_msg(stamp, "laser_tip_te", 0.1, 0.05, 0.15, 1e-10))
        dispatch.wake()
    later = [s for s in steps if s and s[0] > 6 * PERIOD_NS * 1e-9]
    assert len(later) == 33, steps[:12]  # sets 7 .. 39, each one step
    bad = [s for s in later if len(s) != 2 or s[0] != s[1]]
    assert not bad, bad[:3]
