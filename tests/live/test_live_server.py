"""Live view: a Foxglove WebSocket client (loopback) subscribes to the laser topic and decodes what it gets.

The client speaks the Foxglove WebSocket protocol directly with ``websockets``: serverInfo / advertise JSON,
``subscribe`` op, binary message-data frames ``0x01 | uint32 subscription id | uint64 log time | payload``
(little endian). foxglove-sdk >= 0.x names the subprotocol ``foxglove.sdk.v1`` (identical wire format to
``foxglove.websocket.v1``); the client offers both, as the Foxglove app does. Payloads are decoded with
rosbags' own typestore and compared with the bag read by rosbags' AnyReader (independent of wingtunnel).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import websockets
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from wingtunnel.errors import ConfigError
from wingtunnel.live import LiveServer, attach

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / "tests" / "data" / "gusts_subcritical"
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
STORE = get_typestore(Stores.ROS2_JAZZY)
LASER = "/wing/laser/tip_le"
RANGE = "sensor_msgs/msg/Range"


class Client:
    """Minimal Foxglove WebSocket client for one test."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.server_info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}
        self.times: list[int] = []
        self.subscribed: dict[int, int] = {}  # channel id -> subscription id
        self.resubscribed = 0
        self.statuses: list[str] = []  # the server's status messages, in order

    async def handshake(self, want_topics: set[str], timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not (self.server_info and want_topics <= set(self.channels)):
            frame = await asyncio.wait_for(self.ws.recv(), max(0.1, deadline - time.monotonic()))
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    self.server_info = op
                elif op["op"] == "advertise":
                    for ch in op["channels"]:
                        self.channels[ch["topic"]] = ch

    async def subscribe(self, topic: str, sub_id: int) -> None:
        cid = self.channels[topic]["id"]
        self.subscribed[cid] = sub_id
        op = {"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": cid}]}
        await self.ws.send(json.dumps(op))

    async def on_text(self, frame: str) -> None:
        """A text frame after the handshake: the Foxglove SDK server may refuse a subscription sent right
        after the channel's advertise ("Unknown channel ID: 2", seen in the bench): subscribe again."""
        op = json.loads(frame)
        text = str(op.get("message", "")) if op.get("op") == "status" else ""
        if text:
            self.statuses.append(text)
        m = re.search(r"Unknown channel ID: (\d+)", text)
        if m and int(m.group(1)) in self.subscribed and self.resubscribed < 20:
            self.resubscribed += 1
            await asyncio.sleep(0.02)
            cid = int(m.group(1))
            sub = {"op": "subscribe", "subscriptions": [{"id": self.subscribed[cid], "channelId": cid}]}
            await self.ws.send(json.dumps(sub))

    async def messages(self, n: int, timeout_s: float = 20.0) -> list[tuple[int, int, bytes]]:
        out: list[tuple[int, int, bytes]] = []
        deadline = time.monotonic() + timeout_s
        while len(out) < n:
            frame = await asyncio.wait_for(self.ws.recv(), max(0.1, deadline - time.monotonic()))
            if isinstance(frame, str):
                await self.on_text(frame)
            elif isinstance(frame, bytes):
                if frame[0] == 0x01:
                    sub_id, t_ns = struct.unpack_from("<IQ", frame, 1)
                    out.append((sub_id, t_ns, bytes(frame[13:])))
                elif frame[0] == 0x02:
                    self.times.append(struct.unpack_from("<Q", frame, 1)[0])
        return out


def bag_messages(topic: str) -> list[tuple[int, bytes, Any]]:
    with AnyReader([BAG], default_typestore=STORE) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [(t, bytes(raw), r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages(connections=conns)]


@pytest.mark.skipif(not BAG.exists(), reason="reference bag tests/data/gusts_subcritical not present")
def test_client_receives_the_bag_laser_messages():
    laser = bag_messages(LASER)[:600]
    other = bag_messages("/tunnel/airspeed")
    with LiveServer(port=0) as server:
        assert server.url.startswith("ws://127.0.0.1:")
        server.advertise(LASER, RANGE)
        server.advertise("/tunnel/airspeed", "geometry_msgs/msg/TwistStamped")

        async def run() -> tuple[Client, list[tuple[int, int, bytes]]]:
            async with websockets.connect(server.url, subprotocols=SUBPROTOCOLS) as ws:
                assert ws.subprotocol in SUBPROTOCOLS
                c = Client(ws)
                await c.handshake({LASER, "/tunnel/airspeed"})
                await c.subscribe(LASER, 42)
                await asyncio.sleep(0.3)  # the subscription reaches the server's channel sinks
                for t, raw, _ in laser:
                    server.tap(LASER, RANGE, raw, t)
                for t, raw, _ in other:  # not subscribed: must not arrive
                    server.tap("/tunnel/airspeed", "geometry_msgs/msg/TwistStamped", raw, t)
                got = await c.messages(len(laser))
                return c, got

        client, got = asyncio.run(run())
    ch = client.channels[LASER]
    assert (ch["encoding"], ch["schemaEncoding"], ch["schemaName"]) == ("cdr", "ros2msg", RANGE)
    parsed = get_types_from_msg(ch["schema"].split("\n====", 1)[0], RANGE)
    assert [f[0] for f in parsed[RANGE][1]] == [f[0] for f in STORE.fielddefs[RANGE][1]]
    assert "time" in client.server_info["capabilities"]
    assert [g[0] for g in got] == [42] * len(laser)
    assert [g[1] for g in got] == [t for t, _, _ in laser]
    for (_, _, payload), (_, raw, msg) in zip(got, laser, strict=True):
        assert payload == raw
        dec = STORE.deserialize_cdr(payload, RANGE)
        assert dec.range == msg.range and dec.header.stamp.nanosec == msg.header.stamp.nanosec
        assert dec.header.frame_id == "laser_tip_le"
    assert server.counts["/tunnel/airspeed"] == 0 and server.counts[LASER] == len(laser)


@contextlib.contextmanager
def one_cpu() -> Iterator[None]:
    """Every thread of this process on one CPU (Linux), restored after."""
    tids = [int(t) for t in os.listdir("/proc/self/task")]
    before = {t: os.sched_getaffinity(t) for t in tids}
    cpu = min(os.sched_getaffinity(0))
    for t in tids:
        os.sched_setaffinity(t, {cpu})
    try:
        yield
    finally:
        for t, cpus in before.items():
            try:
                os.sched_setaffinity(t, cpus)
            except OSError:  # the thread ended
                pass


@pytest.mark.skipif(not BAG.exists(), reason="reference bag tests/data/gusts_subcritical not present")
def test_a_burst_longer_than_the_sdk_default_backlog_reaches_the_client_whole():
    """After a stall the bridge forwards its readers' backlog in one burst. With the SDK's default per-client
    backlog (1024 messages) such a burst lost its oldest part before the client was sent it (seen in the
    wall-clock live test: hundreds of consecutive tip samples missing at the client, not at the bridge)."""
    laser = bag_messages(LASER)
    burst = [(i, laser[i % len(laser)][1]) for i in range(6000)]  # 3 s of both tip lasers
    with LiveServer(port=0) as server:
        server.advertise(LASER, RANGE)

        async def run() -> list[tuple[int, int, bytes]]:
            async with websockets.connect(server.url, subprotocols=SUBPROTOCOLS, max_size=None) as ws:
                c = Client(ws)
                await c.handshake({LASER})
                await c.subscribe(LASER, 7)
                await asyncio.sleep(0.3)
                with one_cpu():  # the server's sender threads wait while the burst is logged (a busy host)
                    for t, raw in burst:  # as fast as the bridge's drain loop calls it
                        server.tap(LASER, RANGE, raw, t)
                out: list[tuple[int, int, bytes]] = []
                while len(out) < len(burst):
                    try:
                        out += await c.messages(1, timeout_s=3.0)
                    except TimeoutError:  # nothing more for 3 s
                        break
                return out

        got = asyncio.run(run())
    assert len(got) == len(burst), f"{len(burst) - len(got)} of {len(burst)} messages lost"
    assert [g[1] for g in got] == [t for t, _ in burst]
    assert all(g[2] == raw for g, (_, raw) in zip(got, burst, strict=True))


def test_attach_feeds_a_running_inproc_session():
    """Messages published on an inproc backend reach the client with the values published and sim time."""
    from wingtunnel.msgs.typestore import msg_class
    from wingtunnel.transport import create_backend

    Range, Header = msg_class(RANGE), msg_class("std_msgs/msg/Header")
    Time = msg_class("builtin_interfaces/msg/Time")
    be = create_backend("inproc")
    with LiveServer(port=0) as server:
        tap = attach(be, server, sensors=["tip_le", "tip_te"])
        node = be.create_node("fake_plant")
        pub = node.create_publisher(RANGE, LASER)
        sent: list[tuple[int, float]] = []

        def tick() -> None:
            t = node.now_ns()
            x = 0.1 + 0.01 * math.sin(2 * math.pi * 7.0 * t * 1e-9)
            value = float(struct.unpack("<f", struct.pack("<f", x))[0])  # float32 field
            sent.append((t, value))
            header = Header(Time(t // 10**9, t % 10**9), "laser_tip_le")
            pub.publish(Range(header, 1, 0.001, 0.05, 0.15, value, 0.0))

        node.create_timer(0.001, tick)
        be.spin(100_000_000)  # nobody listens yet: nothing is serialized or sent
        assert server.counts[LASER] == 0 and server.dropped_unsubscribed > 0
        n_before = len(sent)

        async def run() -> tuple[Client, list[tuple[int, int, bytes]]]:
            async with websockets.connect(server.url, subprotocols=SUBPROTOCOLS) as ws:
                c = Client(ws)
                await c.handshake(set(server.topics()))
                await c.subscribe(LASER, 5)
                await asyncio.sleep(0.3)
                spinner = threading.Thread(target=be.spin, args=(400_000_000,))
                spinner.start()
                got = await c.messages(300)
                await asyncio.to_thread(spinner.join, 30)
                return c, got

        client, got = asyncio.run(run())
        summary = tap.close()
    assert "/wing/laser/tip_te" in client.channels and "/diagnostics" in client.channels
    expected = sent[n_before:n_before + 300]
    assert [g[1] for g in got] == [t for t, _ in expected]
    assert [STORE.deserialize_cdr(g[2], RANGE).range for g in got] == [v for _, v in expected]
    assert client.times and all(100_000_000 <= t <= 400_000_000 for t in client.times)
    assert summary["errors"] == {} and summary["sent"][LASER] >= 300


def test_loopback_only_and_bad_port():
    with pytest.raises(ConfigError, match="loopback"):
        LiveServer(port=0, host="0.0.0.0")
    with pytest.raises(ConfigError, match="port"):
        LiveServer(port=70000)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        busy = s.getsockname()[1]
        with pytest.raises(ConfigError, match=str(busy)):
            LiveServer(port=busy)


def test_bridge_process_serves_all_topics_and_stops_on_sigint():
    p = subprocess.Popen([sys.executable, "-m", "wingtunnel.live", "--backend", "inproc", "--port", "0",
                          "--sensors", "tip_le", "tip_te"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout is not None
        first = json.loads(p.stdout.readline())
        assert first["url"] == f"ws://127.0.0.1:{first['port']}"

        async def run() -> Client:
            async with websockets.connect(first["url"], subprotocols=SUBPROTOCOLS) as ws:
                c = Client(ws)
                await c.handshake({LASER, "/wing/laser/tip_te", "/wing/command", "/stopper/state"})
                return c

        client = asyncio.run(run())
        from wingtunnel.msgs.topics import all_topics

        assert set(client.channels) == {t.name for t in all_topics(("tip_le", "tip_te"))}
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1])["errors"] == {}


@pytest.mark.dds
def test_bridge_process_on_dds_forwards_published_lasers():
    """``python -m wingtunnel.live --backend dds``: Range messages published on a private loopback domain
    reach the WebSocket client in order, with the values published."""
    import os
    import random

    from wingtunnel.msgs.typestore import msg_class
    from wingtunnel.transport import create_backend

    domain = random.Random(os.getpid() * 31 + 7).randint(100, 230)
    env = dict(os.environ)
    for key in ("CYCLONEDDS_URI", "ROS_DOMAIN_ID"):
        env.pop(key, None)
    cmd = [sys.executable, "-m", "wingtunnel.live", "--backend", "dds", "--domain-id", str(domain),
           "--port", "0", "--sensors", "tip_le"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    be = create_backend("dds", domain_id=domain)
    Range, Header = msg_class(RANGE), msg_class("std_msgs/msg/Header")
    Time = msg_class("builtin_interfaces/msg/Time")
    node = be.create_node("fake_plant")
    pub = node.create_publisher(RANGE, LASER)
    stop = threading.Event()
    sent: dict[int, float] = {}

    def publish() -> None:
        k = 0
        while not stop.is_set():
            k += 1
            value = float(struct.unpack("<f", struct.pack("<f", 0.1 + 1e-4 * k))[0])
            sent[k] = value
            pub.publish(Range(Header(Time(0, k * 1000), "laser_tip_le"), 1, 0.001, 0.05, 0.15, value, 0.0))
            time.sleep(0.005)

    try:
        assert p.stdout is not None
        first = json.loads(p.stdout.readline())

        async def run() -> list[tuple[int, int, bytes]]:
            async with websockets.connect(first["url"], subprotocols=SUBPROTOCOLS) as ws:
                c = Client(ws)
                await c.handshake({LASER})
                await c.subscribe(LASER, 9)
                return await c.messages(50, timeout_s=60)

        publisher = threading.Thread(target=publish)
        publisher.start()
        got = asyncio.run(run())
    finally:
        stop.set()
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        try:
            p.communicate(timeout=30)
        finally:
            if p.poll() is None:
                p.kill()
        be.shutdown()
    decoded = [STORE.deserialize_cdr(g[2], RANGE) for g in got]
    ks = [d.header.stamp.nanosec // 1000 for d in decoded]
    assert ks == sorted(ks) and len(set(ks)) == len(ks)
    assert [d.range for d in decoded] == [sent[k] for k in ks]
    assert p.returncode == 0


def test_a_lazy_tap_reads_a_fast_topic_only_once_a_client_subscribes_to_it():
    """``attach(..., lazy_above_hz=100)`` (the bridge process): the lasers (1 kHz) have no reader until a
    client subscribes to one; the airspeed (100 Hz, the server's time source) and the events are read from
    the start. After the client's subscribe, :meth:`LiveTap.poll` creates that laser's reader only, and
    its messages reach the client."""
    from wingtunnel.msgs.typestore import msg_class
    from wingtunnel.transport import create_backend

    Range, Header = msg_class(RANGE), msg_class("std_msgs/msg/Header")
    Time = msg_class("builtin_interfaces/msg/Time")
    be = create_backend("inproc")
    with LiveServer(port=0) as server:
        tap = attach(be, server, sensors=["tip_le", "tip_te"], lazy_above_hz=100.0)
        lasers = {"/wing/laser/tip_le", "/wing/laser/tip_te"}
        assert "/tunnel/airspeed" in tap.subscribed and "/stopper/command" in tap.subscribed
        assert not lasers & set(tap.subscribed) and "/wing/command" not in tap.subscribed
        assert lasers <= set(server.topics())  # advertised all the same: a client can pick them
        assert tap.poll() == []
        node = be.create_node("fake_plant")
        pub = node.create_publisher(RANGE, LASER)

        def tick() -> None:
            t = node.now_ns()
            pub.publish(Range(Header(Time(t // 10**9, t % 10**9), "laser_tip_le"), 1, 0.001, 0.05, 0.15,
                              0.1, 0.0))

        node.create_timer(0.001, tick)

        async def run() -> list[tuple[int, int, bytes]]:
            async with websockets.connect(server.url, subprotocols=SUBPROTOCOLS) as ws:
                c = Client(ws)
                await c.handshake(set(server.topics()))
                await c.subscribe(LASER, 5)
                deadline = time.monotonic() + 10
                while LASER not in server.requested() and time.monotonic() < deadline:
                    await asyncio.sleep(0.01)
                assert tap.poll() == [LASER]
                assert tap.poll() == []  # once
                spinner = threading.Thread(target=be.spin, args=(300_000_000,))
                spinner.start()
                got = await c.messages(100)
                await asyncio.to_thread(spinner.join, 30)
                return got

        got = asyncio.run(run())
        summary = tap.close()
    assert LASER in summary["read"] and "/wing/laser/tip_te" not in summary["read"]
    assert len(got) == 100 and all(g[0] == 5 for g in got)
