"""`wingtunnel bag info` and `wingtunnel bag export --csv` against independent counts (rosbags) and the
written values."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from bag_synth import JAZZY, NAMES, TYPES, SyntheticBag
from rosbags.highlevel import AnyReader


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "wingtunnel", *args], capture_output=True, text=True)


def _rosbags_counts(path: Path) -> tuple[dict[str, int], int, int]:
    counts: dict[str, int] = {}
    with AnyReader([path], default_typestore=JAZZY) as reader:
        for conn, _, _ in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
        return counts, reader.start_time, reader.end_time


def test_info_json_matches_independent_count(synthetic_bag: SyntheticBag) -> None:
    out = _cli("bag", "info", str(synthetic_bag.path), "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    counts, start, end = _rosbags_counts(synthetic_bag.path)
    assert {t["name"]: t["count"] for t in info["topics"]} == counts
    assert {t["name"]: t["type"] for t in info["topics"]} == TYPES
    assert info["message_count"] == sum(counts.values())
    assert info["start_ns"] == start
    assert info["duration_s"] == pytest.approx((end - 1 - start) / 1e9)  # rosbags' end_time is last + 1
    assert info["metadata_mismatch"] == []
    rates = {t["name"]: t["rate_hz"] for t in info["topics"]}
    assert rates["/wing/laser/tip_le"] == pytest.approx(1000.0)
    assert rates["/wing/command"] == pytest.approx(500.0)
    assert rates["/safety/state"] == pytest.approx(10.0)
    assert info["ros_distro"] == "jazzy"


def test_info_rates_of_an_unchunked_mcap(synthetic_bag: SyntheticBag, tmp_path: Path) -> None:
    """An MCAP written without chunks (mcap's `use_chunking=False`, a valid file other writers produce) has
    no chunk index: every rate showed 0.00 Hz (review). The same messages give the same rates."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    unchunked = tmp_path / "unchunked.mcap"
    with open(next(synthetic_bag.path.glob("*.mcap")), "rb") as src, open(unchunked, "wb") as dst:
        writer = Writer(dst, use_chunking=False)
        writer.start(profile="ros2", library="test")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in make_reader(src).iter_messages(log_time_order=True):
            assert schema is not None
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()
    out = _cli("bag", "info", str(unchunked), "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["chunk_count"] == 0
    rates = {t["name"]: t["rate_hz"] for t in info["topics"]}
    assert rates["/wing/laser/tip_le"] == pytest.approx(1000.0)
    assert rates["/wing/command"] == pytest.approx(500.0)
    assert rates["/safety/state"] == pytest.approx(10.0)


def test_info_text_lists_every_topic(synthetic_bag: SyntheticBag) -> None:
    out = _cli("bag", "info", str(synthetic_bag.path))
    assert out.returncode == 0, out.stderr
    counts, _, _ = _rosbags_counts(synthetic_bag.path)
    assert f"Messages:          {sum(counts.values())}" in out.stdout
    for topic, n in counts.items():
        line = next(ln for ln in out.stdout.splitlines() if f"Topic: {topic} " in ln)
        assert f"Count: {n:>7}" in line and f"Type: {TYPES[topic]}" in line


def test_info_of_missing_bag_is_one_line_error(tmp_path: Path) -> None:
    out = _cli("bag", "info", str(tmp_path / "nope"))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_export_csv_columns_and_values(synthetic_bag: SyntheticBag, tmp_path: Path) -> None:
    out = _cli("bag", "export", str(synthetic_bag.path), "--csv", str(tmp_path / "csv"), "--json")
    assert out.returncode == 0, out.stderr
    files = json.loads(out.stdout)
    assert set(files) == set(TYPES)
    counts, _, _ = _rosbags_counts(synthetic_bag.path)
    rows = {}
    for topic, path in files.items():
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            rows[topic] = (reader.fieldnames, list(reader))
        assert len(rows[topic][1]) == counts[topic]

    cols, data = rows["/wing/command"]
    assert cols == ["t_s", "header.stamp.sec", "header.stamp.nanosec", "header.frame_id",
                    *[f"position.{n}" for n in NAMES]]
    for row, (log_t, _, msg) in zip(data, synthetic_bag.written["/wing/command"], strict=True):
        assert float(row["t_s"]) == pytest.approx(log_t / 1e9, abs=1e-12)
        assert [float(row[f"position.{n}"]) for n in NAMES] == list(msg.position)

    cols, data = rows["/wing/laser/tip_le"]
    assert cols == ["t_s", "header.stamp.sec", "header.stamp.nanosec", "header.frame_id", "radiation_type",
                    "field_of_view", "min_range", "max_range", "range", "variance"]
    assert [float(r["range"]) for r in data] == pytest.approx(
        [m.range for _, _, m in synthetic_bag.written["/wing/laser/tip_le"]], rel=1e-6, abs=1e-9)
    assert data[0]["min_range"] == "-0.05"  # float32 printed at float32 precision

    cols, data = rows["/safety/state"]
    assert "status.stopper: safety.values.cause" in cols and "status.stopper: safety.level" in cols
    assert data[-1]["status.stopper: safety.values.cause"] == "displacement_limit"
    assert data[0]["status.stopper: safety.values.state"] == "armed"

    cols, _ = rows["/clock"]
    assert cols == ["t_s", "clock.sec", "clock.nanosec"]


def test_export_unknown_topic_is_config_error(synthetic_bag: SyntheticBag, tmp_path: Path) -> None:
    out = _cli("bag", "export", str(synthetic_bag.path), "--csv", str(tmp_path), "--topics", "/nope")
    assert out.returncode == 2 and "/nope" in out.stderr


def test_export_skips_a_topic_of_a_type_outside_the_jazzy_typestore(tmp_path: Path) -> None:
    """A rosbag2 bag with a package's own message type (here my_pkg/msg/Reading, defined only by the bag's
    schema): `bag export --csv` crashed with a KeyError traceback (review). Exporting every topic skips it
    with a warning line naming topic and type; asking for it with --topics is a one-line error."""
    import struct

    from wingtunnel.bags.writer import BagWriter

    bag = tmp_path / "custom"
    with BagWriter(bag) as w:
        w.add_topic("/my/reading", "my_pkg/msg/Reading", schema_text="int32 value\n",
                    type_hash="RIHS01_" + "0" * 64)
        for k in range(5):
            w.write_cdr("/my/reading", b"\x00\x01\x00\x00" + struct.pack("<i", k), k * 10**6)
            w.write("/clock", JAZZY.types["rosgraph_msgs/msg/Clock"](
                clock=JAZZY.types["builtin_interfaces/msg/Time"](sec=0, nanosec=k * 10**6)), k * 10**6)
    out = _cli("bag", "export", str(bag), "--csv", str(tmp_path / "csv"), "--json")
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    warnings = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(warnings) == 1 and "warning" in warnings[0]
    assert "/my/reading" in warnings[0] and "my_pkg/msg/Reading" in warnings[0]
    files = json.loads(out.stdout)
    assert list(files) == ["/clock"]
    with open(files["/clock"], newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 5
    named = _cli("bag", "export", str(bag), "--csv", str(tmp_path / "csv2"), "--topics", "/my/reading")
    assert named.returncode == 2 and "Traceback" not in named.stderr
    lines = [ln for ln in named.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "/my/reading" in lines[0] and "my_pkg/msg/Reading" in lines[0]
