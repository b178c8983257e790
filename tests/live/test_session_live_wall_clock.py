"""End to end: ``wingtunnel session --backend dds|rclpy --foxglove 0 --bag DIR`` (the default session, node
processes on a wall clock, the live view a bridge process beside them).

A Foxglove WebSocket client subscribes to both tip lasers while the session runs and receives until the
bridge closes. Every sample the bag holds between the first and the last stamp the client got reached the
client once, byte for byte (issue 13: Foxglove's own client had received 442 of ~8000 ``tip_le`` samples in
8 s; the bridge's keep-last-10 readers lost what arrived while it stalled). Independent reader: rosbags.
"""

from __future__ import annotations

import asyncio
import json
import struct
import sys
from pathlib import Path

import pytest
import websockets
from live_session import LiveSession
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from test_live_server import RANGE, SUBPROTOCOLS, Client

from wingtunnel.nodes.realtime import bridge_priority, recorder_priority

pytestmark = [pytest.mark.dds, pytest.mark.slow]

STORE = get_typestore(Stores.ROS2_JAZZY)
TIPS = ("/wing/laser/tip_le", "/wing/laser/tip_te")


def _stamp(msg: object) -> int:
    st = msg.header.stamp  # type: ignore[attr-defined]
    return int(st.sec) * 10**9 + int(st.nanosec)


def test_foxglove_client_of_a_wall_clock_session_gets_every_tip_sample(tmp_path: Path,
                                                                      wall_backend: str) -> None:
    bag = tmp_path / "bag"
    cmd = [sys.executable, "-m", "wingtunnel", "session", "--backend", wall_backend, "--duration-s", "4",
           "--bag", str(bag), "--foxglove", "0", "--json"]
    got: dict[str, list[bytes]] = {t: [] for t in TIPS}
    clients: list[Client] = []
    sess = LiveSession(cmd)
    try:
        url = sess.url

        async def run() -> None:
            async with websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None) as ws:
                c = Client(ws)
                clients.append(c)
                await c.handshake(set(TIPS), timeout_s=60)
                for i, topic in enumerate(TIPS):
                    await c.subscribe(topic, i)
                while True:  # until the bridge closes at the session's end
                    try:
                        frame = await asyncio.wait_for(ws.recv(), 60)
                    except websockets.ConnectionClosed:
                        return
                    if isinstance(frame, str):
                        await c.on_text(frame)
                    elif isinstance(frame, bytes) and frame[0] == 0x01:
                        sub_id = struct.unpack_from("<I", frame, 1)[0]
                        got[TIPS[sub_id]].append(bytes(frame[13:]))

        asyncio.run(run())
        out = sess.communicate()
    finally:
        sess.kill()
    assert sess.proc.returncode == 0, sess.stderr_tail()
    summary = json.loads(out)
    assert summary["foxglove"]["errors"] == {}
    # the bridge is real-time whenever the nodes are, below them: at ordinary priority beside SCHED_FIFO nodes
    # it was starved on a loaded machine until its DDS socket overflowed (hundreds of samples lost)
    node_rt = summary["nodes"]["plant_sim"]["realtime"]
    assert summary["foxglove"]["realtime"] == (
        "none" if node_rt == "none" else f"fifo:{bridge_priority(int(node_rt.split(':')[1]))}")
    # and the recorder, set by itself before its threads start (not from outside after its start)
    assert summary["recorder"]["realtime"] == (
        "none" if node_rt == "none" else f"fifo:{recorder_priority(int(node_rt.split(':')[1]))}")
    # the recorder's DDS receive threads one above the nodes (a busy machine delays its Python, its socket
    # does not overflow); the bridge's at the nodes' own priority: above the bridge's Python, but they do
    # not preempt a node (one above, beside the recorder's, the plant missed ~10x the deadlines)
    if node_rt == "none":
        assert summary["recorder"]["receive_realtime"] == summary["foxglove"]["receive_realtime"] == "none"
    else:
        prio = int(node_rt.split(":")[1])
        assert summary["recorder"]["receive_realtime"] == f"fifo:{prio + 1}"
        assert summary["foxglove"]["receive_realtime"] == f"fifo:{prio}"
        assert int(summary["foxglove"]["realtime"].split(":")[1]) < prio
    # the bridge read the lasers the client wanted and not the others (a high-rate topic is read only
    # once a client subscribes to it), and the airspeed (its time source) all along
    read = set(summary["foxglove"]["read"])
    assert set(TIPS) <= read and "/tunnel/airspeed" in read, read
    assert not {"/wing/laser/mid_le", "/wing/laser/mid_te", "/wing/command"} & read, read
    # both report what the kernel dropped on their sockets (read from /proc: an int on Linux)
    assert isinstance(summary["foxglove"]["socket_drops"], int)
    assert isinstance(summary["recorder"]["socket_drops"], int)
    assert not summary["stopper_deployed"], (summary["stopper_cause"], summary["stopper_deployed_at_s"],
                                             summary["controller"], summary["plant"])

    c_status = [(c.resubscribed, c.statuses[-3:]) for c in clients]
    recorded: dict[str, dict[int, bytes]] = {t: {} for t in TIPS}
    with AnyReader([bag], default_typestore=STORE) as r:
        for conn, _, raw in r.messages(connections=[c for c in r.connections if c.topic in TIPS]):
            recorded[conn.topic][_stamp(STORE.deserialize_cdr(bytes(raw), RANGE))] = bytes(raw)
    for topic in TIPS:
        live = {}
        for payload in got[topic]:
            stamp = _stamp(STORE.deserialize_cdr(payload, RANGE))
            assert stamp not in live, f"{topic}: sample {stamp} received twice"
            live[stamp] = payload
        assert len(live) > 1000, f"{topic}: only {len(live)} samples received"  # 4 s at 1 kHz, minus set-up
        lo, hi = min(live), max(live)
        window = {s: raw for s, raw in recorded[topic].items() if lo <= s <= hi}
        missing = sorted(set(window) - set(live))
        span = f"{(missing[0] - lo) / 1e9:.3f}..{(missing[-1] - lo) / 1e9:.3f} s" if missing else ""
        assert not missing, (f"{topic}: {len(missing)} of {len(window)} not received, first {missing[:5]}, "
                             f"at {span} of the window; "
                             f"the bridge sent {summary['foxglove'].get('sent', {}).get(topic)} "
                             f"of the bag's {len(recorded[topic])}, with "
                             f"{summary['foxglove'].get('socket_drops')} datagrams dropped on its sockets "
                             f"(recorder: "
                             f"{summary['recorder'].get('socket_drops')}); client status {c_status}")
        assert all(live[s] == raw for s, raw in window.items())  # the bag's CDR bytes, unchanged
        # the client was subscribed for the run: its window ends with the bag's last sample of the topic
        assert hi == max(recorded[topic])
