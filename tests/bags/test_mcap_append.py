"""The recorder's message path (wingtunnel.bags.mcap_append) writes exactly the file the mcap library's own
``Writer.add_message`` writes: same bytes for the same messages, over several chunks, flushes, channels and
out-of-order log times; the mcap reader reads every message back."""

from __future__ import annotations

import io

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from wingtunnel.bags.mcap_append import MessageAppender

Message = tuple[int, int, bytes, int]


def _messages(n: int = 3000, seed: int = 1) -> list[Message]:
    """(channel index, log time, data, publish time): four channels, payloads of 0..300 bytes, log times
    mostly increasing, every eleventh up to 20 ms earlier (two writers' arrivals interleave; some before
    the chunk's or the file's first)."""
    rng = np.random.default_rng(seed)
    out: list[Message] = []
    t = 1_700_000_000_000_000_000
    for k in range(n):
        t += int(rng.integers(0, 500_000))
        log = t - int(rng.integers(0, 20_000_000)) if k % 11 == 5 else t
        data = bytes(rng.integers(0, 256, size=int(rng.integers(0, 300)), dtype=np.uint8))
        out.append((int(rng.integers(0, 4)), log, data, log - int(rng.integers(0, 100_000))))
    return out


def _write(messages: list[Message], fast: bool, chunking: bool = True) -> tuple[bytes, bool]:
    f = io.BytesIO()
    w = Writer(f, chunk_size=16 * 1024, compression=CompressionType.ZSTD, use_chunking=chunking)
    w.start(profile="ros2", library="test")
    schema = w.register_schema("sensor_msgs/msg/Range", "ros2msg", b"definition")
    channels = [w.register_channel(f"/topic{i}", "cdr", schema, {"k": str(i)}) for i in range(4)]
    appender = MessageAppender(w)
    for k, (c, log, data, pub) in enumerate(messages):
        if fast:
            appender.add(channels[c], log, data, pub)
        else:
            w.add_message(channel_id=channels[c], log_time=log, data=data, publish_time=pub)
        if k % 700 == 699:
            w.flush()  # the bag writer's wall-clock chunk bound
    w.finish()
    return f.getvalue(), appender.fast


def test_the_appender_writes_the_bytes_add_message_writes() -> None:
    messages = _messages()
    reference, _ = _write(messages, fast=False)
    ours, fast = _write(messages, fast=True)
    assert fast, "the installed mcap keeps its writer state differently: the appender fell back"
    assert ours == reference


def test_the_file_reads_back_every_message_with_the_mcap_reader() -> None:
    messages = _messages(seed=2)
    ours, _ = _write(messages, fast=True)
    reader = make_reader(io.BytesIO(ours))
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(messages)
    assert summary.statistics.chunk_count > 3
    got = sorted((ch.topic, m.log_time, m.publish_time, m.data) for _, ch, m in reader.iter_messages())
    want = sorted((f"/topic{c}", log, pub, data) for c, log, data, pub in messages)
    assert got == want


def test_without_chunks_it_falls_back_to_add_message() -> None:
    messages = _messages(200, seed=3)
    reference, _ = _write(messages, fast=False, chunking=False)
    ours, fast = _write(messages, fast=True, chunking=False)
    assert not fast
    assert ours == reference
