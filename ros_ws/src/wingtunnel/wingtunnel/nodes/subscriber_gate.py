"""Hold a node's periodic publishing until its session's subscribers have matched.

A reader that matches a writer after it wrote misses what was written (volatile durability): a recorder
that comes up a few hundred ms after a node loses that node's first messages. A node given
``wait_for_subscribers`` (topic -> number of subscribing processes, from the topic table: the session's
``expected_subscribers``) publishes nothing periodic until every such topic has that many matched readers,
for at most a timeout. Safety commands are never held (the stopper's deploy is not gated).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wingtunnel.config.schema import Field
from wingtunnel.errors import ConfigError

__all__ = ["GATE_FIELDS", "SubscriberGate"]

#: The parameters of a node with a gate (the plant's timeout is its ``wait_for_command_s``).
GATE_FIELDS: tuple[Field, ...] = (
    Field(
        "wait_for_subscribers",
        dict,
        {},
        doc="topic -> number of subscribers: publish nothing periodic until each topic has them matched "
        "(at most wait_for_subscribers_s), so that a recorder has every message the node publishes",
    ),
    Field("wait_for_subscribers_s", float, 30.0, ge=0, le=600, doc="longest wait for wait_for_subscribers"),
)


class SubscriberGate:
    """Open once every publisher in ``expected`` has its number of matched subscribers and the first
    messages published after that were acknowledged by all of them, or ``timeout_ns`` after ``created_ns``
    (then open for good).

    Why the acknowledgement: a writer counts a reader as matched as soon as it has discovered it, but the
    reader may discover the writer only later; what the writer publishes meanwhile is delivered once the
    reader has matched, from the writer's keep-last history. At the session's laser QoS (depth 10, 1 kHz) a
    reader that matched 60 ms after the writer lost 50 samples (seen: 1906 of 1966 recorded). So the gate,
    once the counts are there, lets one round of messages out and holds again until every gated writer
    reports them acknowledged (a reader acknowledges only once it has matched the writer): what the node
    publishes from then on reaches every subscriber.

    Parameters
    ----------
    node_name
        For the error naming a topic the node does not publish.
    publishers
        Topic -> publisher (``get_subscription_count()``; a backend without it never holds;
        ``all_acked()``, where absent everything counts as acknowledged).
    expected
        Topic -> number of subscribers to wait for.
    created_ns, timeout_ns
        When the node came up, and the longest wait (node clock).
    """

    __slots__ = ("_deadline_ns", "_pending", "_probe", "opened")

    def __init__(self, node_name: str, publishers: Mapping[str, Any], expected: Mapping[str, Any],
                 created_ns: int, timeout_ns: int) -> None:
        unknown = sorted(set(expected) - set(publishers) - {"/clock"})
        if unknown:
            raise ConfigError(f"{node_name}.wait_for_subscribers: {unknown[0]!r} is not a topic this node "
                              f"publishes (one of {', '.join(sorted(publishers))})")
        self._pending = [(publishers[t], int(n)) for t, n in expected.items()
                         if t in publishers and int(n) > 0
                         and hasattr(publishers[t], "get_subscription_count")]
        self._probe: list[Any] | None = None  # the gated writers, once their counts were there
        self._deadline_ns = created_ns + timeout_ns
        self.opened = not self._pending

    def is_open(self, now_ns: int) -> bool:
        """Whether the node may publish now (checks the pending topics until it opens for good)."""
        if self.opened:
            return True
        if now_ns >= self._deadline_ns:
            self.opened = True
            return True
        if self._probe is None:
            gated = [pub for pub, _ in self._pending]
            self._pending = [(pub, n) for pub, n in self._pending if pub.get_subscription_count() < n]
            if self._pending:
                return False
            self._probe = [pub for pub in gated if hasattr(pub, "all_acked")]
            if not self._probe:
                self.opened = True
            return True  # one round goes out: the probe
        self.opened = all(pub.all_acked() for pub in self._probe)
        return self.opened
