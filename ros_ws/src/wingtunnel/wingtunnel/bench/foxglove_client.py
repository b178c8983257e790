"""A Foxglove WebSocket client for the bench: subscribes to laser topics of a running session's live view and
keeps every sample's stamp, so the bench can say whether the client got every sample the session published.

It speaks the protocol directly (``websockets``, a dev dependency like ``control``): the server's
``advertise`` JSON, one ``subscribe`` op, binary message-data frames ``0x01 | uint32 subscription id |
uint64 log time | CDR payload`` (little endian). The payload is not decoded: the ``header.stamp`` of the
``sensor_msgs/Range`` is read in place (:func:`~wingtunnel.msgs.cdr.header_stamp_ns`) - the client should
cost what a viewer costs, not what a decoder costs.
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any, cast

from wingtunnel.msgs.cdr import header_stamp_ns

__all__ = ["FoxgloveCounter", "compare_with_published"]

SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
_FRAME = struct.Struct("<I")  # subscription id (after the opcode byte; the uint64 log time follows)
_PAYLOAD = 13  # opcode (1) + subscription id (4) + log time (8)
_UNKNOWN_CHANNEL = re.compile(r"Unknown channel ID: (\d+)")


class FoxgloveCounter(threading.Thread):
    """Connects to ``url`` (retrying until ``connect_timeout_s``), subscribes to ``topics`` and records the
    stamp [ns] of every message, until the server closes the connection or :meth:`stop` is called."""

    def __init__(self, url: str, topics: Sequence[str], connect_timeout_s: float = 60.0) -> None:
        super().__init__(name="foxglove-counter", daemon=True)
        self.url = url
        self.topics = list(topics)
        self.connect_timeout_s = connect_timeout_s
        self.stamps: dict[str, list[int]] = {t: [] for t in self.topics}
        self.error: str | None = None
        self.server_status: list[str] = []  # the server's status messages (e.g. a refused subscription)
        self.resubscribed = 0
        self._halt = threading.Event()

    def stop(self) -> None:
        self._halt.set()

    def run(self) -> None:
        try:
            asyncio.run(self._main())
        except Exception as exc:  # reported in the result, never raised into the bench
            self.error = f"{type(exc).__name__}: {exc}"

    async def _main(self) -> None:
        import websockets

        deadline = time.monotonic() + self.connect_timeout_s
        while True:
            try:
                ws = await websockets.connect(self.url, subprotocols=cast(Any, SUBPROTOCOLS), max_size=None)
                break
            except OSError:
                if time.monotonic() > deadline or self._halt.is_set():
                    raise
                await asyncio.sleep(0.05)
        async with ws:
            channels: dict[str, int] = {}
            while not all(t in channels for t in self.topics):
                frame = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
                if isinstance(frame, str):
                    op = json.loads(frame)
                    if op.get("op") == "advertise":
                        channels.update({ch["topic"]: int(ch["id"]) for ch in op["channels"]})
            subs = [{"id": i, "channelId": channels[t]} for i, t in enumerate(self.topics)]
            by_channel = {s["channelId"]: s for s in subs}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            lists = [self.stamps[t] for t in self.topics]
            unpack_frame = _FRAME.unpack_from
            while not self._halt.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    break
                if isinstance(frame, bytes) and frame and frame[0] == 0x01 and len(frame) >= _PAYLOAD + 12:
                    lists[unpack_frame(frame, 1)[0]].append(header_stamp_ns(frame, _PAYLOAD))
                elif isinstance(frame, str):
                    op = json.loads(frame)
                    if op.get("op") != "status":
                        continue
                    if len(self.server_status) < 20:
                        self.server_status.append(str(op.get("message", ""))[:200])
                    # the SDK server can refuse a subscription sent right after the channel's advertise
                    # ("Unknown channel ID: 2", seen in 2 of 3 bench runs): subscribe to it again
                    refused = _UNKNOWN_CHANNEL.search(str(op.get("message", "")))
                    sub = by_channel.get(int(refused.group(1))) if refused else None
                    if sub is not None and self.resubscribed < 50:
                        self.resubscribed += 1
                        await asyncio.sleep(0.02)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [sub]}))


def compare_with_published(received: Mapping[str, Sequence[int]],
                           published: Mapping[str, Sequence[int]]) -> dict[str, Any]:
    """Per topic: samples received; of the published samples (stamps, e.g. from the bag) in the window from
    the first to the last received stamp, those the client did not get (``missing``); samples it got twice
    (``duplicates``)."""
    out: dict[str, Any] = {}
    for topic, got in received.items():
        pub = published.get(topic, ())
        if not got:
            out[topic] = {"received": 0, "published_in_window": 0, "missing": None, "duplicates": 0,
                          "window_s": 0.0}
            continue
        lo, hi = min(got), max(got)
        window = {s for s in pub if lo <= s <= hi}
        seen = set(got)
        out[topic] = {"received": len(got), "published_in_window": len(window),
                      "missing": len(window - seen), "duplicates": len(got) - len(seen),
                      "window_s": (hi - lo) / 1e9}
    return out
