"""The gate that holds a node's periodic publishing until its session's subscribers have matched."""

from __future__ import annotations

import pytest

from wingtunnel.errors import ConfigError
from wingtunnel.nodes.subscriber_gate import SubscriberGate


class FakePub:
    def __init__(self) -> None:
        self.matched = 0

    def get_subscription_count(self) -> int:
        return self.matched


def test_opens_when_every_topic_has_its_subscribers_and_stays_open() -> None:
    a, b = FakePub(), FakePub()
    gate = SubscriberGate("n", {"/a": a, "/b": b}, {"/a": 2, "/b": 1}, created_ns=0, timeout_ns=10**9)
    assert not gate.is_open(1)
    a.matched = 2
    assert not gate.is_open(2)  # /b still has none
    b.matched = 1
    assert gate.is_open(3) and gate.opened
    a.matched = b.matched = 0  # a subscriber leaving later does not close it again
    assert gate.is_open(4)


def test_opens_at_the_timeout_without_subscribers() -> None:
    gate = SubscriberGate("n", {"/a": FakePub()}, {"/a": 1}, created_ns=100, timeout_ns=50)
    assert not gate.is_open(149)
    assert gate.is_open(150)


def test_nothing_to_wait_for_is_open_at_once() -> None:
    assert SubscriberGate("n", {"/a": FakePub()}, {}, created_ns=0, timeout_ns=10).opened
    assert SubscriberGate("n", {"/a": FakePub()}, {"/a": 0}, created_ns=0, timeout_ns=10).opened


def test_a_topic_the_node_does_not_publish_is_a_one_line_error() -> None:
    with pytest.raises(ConfigError, match=r"stopper\.wait_for_subscribers: '/wing/command' is not a topic"):
        SubscriberGate("stopper", {"/a": FakePub()}, {"/wing/command": 1}, created_ns=0, timeout_ns=10)


class AckingPub(FakePub):
    def __init__(self) -> None:
        super().__init__()
        self.acked = False

    def all_acked(self) -> bool:
        return self.acked


def test_after_the_counts_one_round_goes_out_then_it_holds_until_acknowledged() -> None:
    """A writer counts a reader as matched before the reader has matched the writer: the first round is a
    probe, and the gate opens for good only once every gated writer reports it acknowledged."""
    a, b = AckingPub(), AckingPub()
    gate = SubscriberGate("n", {"/a": a, "/b": b}, {"/a": 1, "/b": 1}, created_ns=0, timeout_ns=10**9)
    assert not gate.is_open(1)
    a.matched = b.matched = 1
    assert gate.is_open(2) and not gate.opened  # the probe round
    assert not gate.is_open(3)  # nothing acknowledged yet: hold
    a.acked = True
    assert not gate.is_open(4)  # /b not yet
    b.acked = True
    assert gate.is_open(5) and gate.opened


def test_an_unacknowledged_probe_opens_at_the_timeout() -> None:
    a = AckingPub()
    a.matched = 1
    gate = SubscriberGate("n", {"/a": a}, {"/a": 1}, created_ns=0, timeout_ns=100)
    assert gate.is_open(1) and not gate.is_open(2)
    assert gate.is_open(100) and gate.opened
