"""End to end: ``wingtunnel session --foxglove 0 --report`` on inproc.

A WebSocket client connects to the running session's live server, subscribes to the tip laser, and every
message it receives is byte-identical to (and decodes, with rosbags, to the values of) the message with the
same stamp in the bag the session recorded; the session's report is written next to the bag.
"""

from __future__ import annotations

import asyncio
import json
import sys
from pathlib import Path

import websockets
from live_session import LiveSession
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from test_live_server import LASER, RANGE, SUBPROTOCOLS, Client

STORE = get_typestore(Stores.ROS2_JAZZY)


def test_live_view_of_a_running_session_matches_its_bag(tmp_path: Path):
    bag = tmp_path / "bag"
    cmd = [sys.executable, "-m", "wingtunnel", "session", "--backend", "inproc", "--duration-s", "3",
           "--bag", str(bag), "--foxglove", "0", "--report", "--json"]
    sess = LiveSession(cmd)
    try:
        url = sess.url

        async def run() -> list[tuple[int, int, bytes]]:
            async with websockets.connect(url, subprotocols=SUBPROTOCOLS) as ws:
                c = Client(ws)
                await c.handshake({LASER, "/wing/command", "/stopper/state", "/diagnostics"})
                await c.subscribe(LASER, 3)
                return await c.messages(200, timeout_s=60)

        got = asyncio.run(run())
        out = sess.communicate()
    finally:
        sess.kill()
    assert sess.proc.returncode == 0, sess.stderr_tail()
    summary = json.loads(out)
    assert Path(summary["report"]["png"]).exists() and Path(summary["report"]["html"]).exists()
    assert summary["foxglove"]["errors"] == {}

    recorded: dict[int, tuple[int, bytes]] = {}
    with AnyReader([bag], default_typestore=STORE) as r:
        conns = [c for c in r.connections if c.topic == LASER]
        for _, t, raw in r.messages(connections=conns):
            msg = STORE.deserialize_cdr(bytes(raw), RANGE)
            recorded[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = (t, bytes(raw))
    assert len(got) == 200
    for sub_id, t_ns, payload in got:
        live = STORE.deserialize_cdr(payload, RANGE)
        stamp = live.header.stamp.sec * 10**9 + live.header.stamp.nanosec
        log_time, raw = recorded[stamp]
        assert sub_id == 3
        assert payload == raw  # the same CDR bytes as the bag
        assert STORE.deserialize_cdr(raw, RANGE).range == live.range
        assert t_ns == log_time  # live log time = bag log time (simulated)
