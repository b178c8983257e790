"""``wingtunnel bag info``: what ``ros2 bag info`` shows, plus mean rates, from the MCAP summary."""

from __future__ import annotations

import datetime as dt
import struct
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader

from wingtunnel.bags.reader import BagReader

__all__ = ["bag_info", "format_info"]


def bag_info(path: Path | str) -> dict[str, Any]:
    """Summary of a bag: files, size, duration, counts per topic (from the MCAP Statistics record).

    ``rate_hz`` is the mean rate ``(count - 1) / (last - first)`` between the topic's own first and last
    log time (from the MCAP message indexes); ``metadata_mismatch`` lists differences between
    ``metadata.yaml`` and the MCAP summary.
    """
    reader = BagReader(path)
    stats = reader.statistics
    start = stats.message_start_time if stats.message_count else 0
    end = stats.message_end_time if stats.message_count else 0
    first, last = _topic_time_ranges(reader)
    topics = []
    for t in sorted(reader.topics.values(), key=lambda x: x.name):
        span = (last.get(t.name, 0) - first.get(t.name, 0)) / 1e9
        rate = (t.message_count - 1) / span if t.message_count > 1 and span > 0 else 0.0
        topics.append({"name": t.name, "type": t.typename, "count": t.message_count,
                       "rate_hz": rate, "serialization_format": "cdr",
                       "qos": {"reliability": t.qos.reliability, "durability": t.qos.durability,
                               "history": t.qos.history, "depth": t.qos.depth},
                       "type_hash": t.type_hash})
    mismatch: list[str] = []
    meta = reader.metadata
    if meta is not None:
        if meta.message_count != stats.message_count:
            mismatch.append(f"message_count: metadata.yaml {meta.message_count}, mcap {stats.message_count}")
        if stats.message_count and meta.duration_ns != end - start:
            mismatch.append(f"duration: metadata.yaml {meta.duration_ns} ns, mcap {end - start} ns")
        by_name = {t["name"]: t["count"] for t in topics}
        for mt in meta.topics:
            if by_name.get(mt.name) != mt.message_count:
                mismatch.append(f"{mt.name}: metadata.yaml {mt.message_count}, mcap {by_name.get(mt.name)}")
    size = sum(f.stat().st_size for f in reader.files)
    if Path(path).is_dir():
        size = sum(f.stat().st_size for f in Path(path).iterdir() if f.is_file())
    return {
        "path": str(path),
        "files": [f.name for f in reader.files],
        "bag_size_bytes": size,
        "storage_identifier": "mcap",
        "ros_distro": (meta.ros_distro if meta is not None else _distro_from_record(reader)) or "unknown",
        "duration_s": (end - start) / 1e9,
        "start_ns": start,
        "end_ns": end,
        "message_count": stats.message_count,
        "chunk_count": stats.chunk_count,
        "topics": topics,
        "metadata_mismatch": mismatch,
    }


def _distro_from_record(reader: BagReader) -> str:
    """``ros_distro`` of the MCAP ``rosbag2`` record (a bare .mcap has no metadata.yaml)."""
    import yaml
    text = reader.mcap_metadata().get("rosbag2", {}).get("serialized_metadata", "")
    try:
        data = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        return ""
    return str(data.get("ros_distro", "")) if isinstance(data, dict) else ""


def _topic_time_ranges(reader: BagReader) -> tuple[dict[str, int], dict[str, int]]:
    """First and last log time per topic from the MCAP message indexes (no message is read).

    Falls back to a pass over the messages when a file has no message indexes (or no chunks at all: an
    unchunked MCAP has its messages outside any chunk, and no chunk index to find them by).
    """
    first: dict[str, int] = {}
    last: dict[str, int] = {}

    def note(topic: str, lo: int, hi: int) -> None:
        first[topic] = min(lo, first.get(topic, lo))
        last[topic] = max(hi, last.get(topic, hi))

    for f in reader.files:
        with open(f, "rb") as fh:
            summary = make_reader(fh).get_summary()
            indexed = (summary is not None and bool(summary.chunk_indexes)
                       and all(ci.message_index_offsets for ci in summary.chunk_indexes))
            if summary is None or not indexed:
                for m in BagReader(f).messages():
                    note(m.topic, m.log_time_ns, m.log_time_ns)
                continue
            for ci in summary.chunk_indexes:
                for cid, offset in ci.message_index_offsets.items():
                    fh.seek(offset + 1 + 8 + 2)  # opcode, record length, channel id
                    (length,) = struct.unpack("<I", fh.read(4))
                    entries = np.frombuffer(fh.read(length), dtype="<u8").reshape(-1, 2)
                    if len(entries):
                        note(summary.channels[cid].topic, int(entries[:, 0].min()), int(entries[:, 0].max()))
    return first, last


def _size(n: int) -> str:
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.1f} {unit}"
        value /= 1024
    return f"{n} B"  # pragma: no cover


def _stamp(ns: int) -> str:
    t = dt.datetime.fromtimestamp(ns / 1e9, tz=dt.UTC)
    return f"{t.strftime('%b %e %Y %H:%M:%S')}.{ns % 10**9:09d} ({ns // 10**9}.{ns % 10**9:09d})"


def format_info(info: dict[str, Any]) -> str:
    """Text in the layout of ``ros2 bag info`` (with a rate column)."""
    lines = [
        f"Files:             {', '.join(info['files'])}",
        f"Bag size:          {_size(info['bag_size_bytes'])}",
        f"Storage id:        {info['storage_identifier']}",
        f"ROS Distro:        {info['ros_distro']}",
        f"Duration:          {info['duration_s']:.9f}s",
        f"Start:             {_stamp(info['start_ns'])}",
        f"End:               {_stamp(info['end_ns'])}",
        f"Messages:          {info['message_count']}",
    ]
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    twidth = max((len(t["type"]) for t in info["topics"]), default=0)
    for i, t in enumerate(info["topics"]):
        head = "Topic information: " if i == 0 else " " * 19
        lines.append(f"{head}Topic: {t['name']:<{width}} | Type: {t['type']:<{twidth}} | "
                     f"Count: {t['count']:>7} | Rate: {t['rate_hz']:9.2f} Hz | Serialization Format: cdr")
    if not info["topics"]:
        lines.append("Topic information: ")
    for m in info["metadata_mismatch"]:
        lines.append(f"warning: metadata.yaml disagrees with the MCAP summary: {m}")
    return "\n".join(lines)
