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
