"""No silent loss: SIGKILL mid-write leaves a file readable up to the last complete chunk; repair completes
it; Ctrl-C (SIGINT) closes the bag cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from bag_synth import JAZZY
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

# The child writes laser readings k = 0, 1, 2, ... (range = k * 1e-6, log time = k ms) forever. After
# `flush_after` messages it forces a chunk boundary and says "ready"; the parent then kills it. Every message
# it ever wrote is therefore known: a prefix k = 0..n-1 of that sequence.
CHILD = textwrap.dedent("""
    import sys
    from wingtunnel.bags.writer import BagWriter
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T, H, R = (ts.types[n] for n in ("builtin_interfaces/msg/Time", "std_msgs/msg/Header",
                                        "sensor_msgs/msg/Range"))
    flush_after = int(sys.argv[2])
    with BagWriter(sys.argv[1], chunk_size_bytes=4096, chunk_interval_s=0.05) as w:
        w.add_topic("/stopper/state", "sensor_msgs/msg/JointState")  # declared, never written
        k = 0
        while True:
            t = k * 1_000_000
            msg = R(header=H(stamp=T(sec=t // 10**9, nanosec=t % 10**9), frame_id="tip_le"),
                    radiation_type=1, field_of_view=0.0, min_range=-1.0, max_range=1.0,
                    range=k * 1e-6, variance=0.0)
            w.write("/wing/laser/tip_le", msg, t)
            k += 1
            if k == flush_after:
                w.flush()
                print("ready", flush=True)
""")


def _start(tmp_path: Path, flush_after: int) -> tuple[subprocess.Popen[str], Path]:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    bag = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, str(script), str(bag), str(flush_after)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.strip() == "ready", line
    return proc, bag


def _ks(messages: list[float]) -> list[int]:
    return [round(r * 1e6) for r in messages]


def test_sigkill_leaves_readable_prefix_and_repair_completes(tmp_path: Path) -> None:
    from wingtunnel.bags.reader import BagReader, TolerantScan, iter_records_tolerant
    from wingtunnel.bags.repair import repair_bag
    from wingtunnel.errors import ConfigError

    proc, bag = _start(tmp_path, flush_after=3000)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    mcap_file = bag / "killed_0.mcap"
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(ConfigError, match="repair"):
        _ = BagReader(bag).topics  # no summary: refused with a pointer to repair

    # the partial file: every complete chunk readable, messages a gap-free prefix of what was written
    scan = TolerantScan({}, {}, [], False, 0)
    ranges = [JAZZY.deserialize_cdr(bytes(m.data), "sensor_msgs/msg/Range").range
              for ch, _, m in iter_records_tolerant(mcap_file, scan) if ch.topic == "/wing/laser/tip_le"]
    assert not scan.complete
    n = len(ranges)
    assert n >= 3000
    assert _ks(ranges) == list(range(n))

    report = repair_bag(bag)
    assert report.repaired and report.messages_recovered == n
    assert (bag / "metadata.yaml").exists() and (bag / "killed_0.mcap.partial").exists()
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        assert reader.message_count == n
        topics = {c.topic for c in reader.connections}
        assert topics == {"/wing/laser/tip_le", "/stopper/state"}  # the message-less topic survives
        got = [reader.deserialize(raw, c.msgtype).range for c, _, raw in reader.messages()]
        assert reader.duration == (n - 1) * 1_000_000 + 1
    assert _ks(got) == list(range(n))
    with open(mcap_file, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == n

    # a second repair finds nothing to do
    again = repair_bag(bag)
    assert again.was_complete and not again.repaired


def test_sigint_closes_bag_cleanly(tmp_path: Path) -> None:
    proc, bag = _start(tmp_path, flush_after=500)
    proc.send_signal(signal.SIGINT)
    try:
        assert proc.wait(timeout=30) != 0  # KeyboardInterrupt, after the context manager closed the bag
    finally:  # a child that did not stop writes forever: never leave it running (it once ate a core)
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert (bag / "metadata.yaml").exists()
    with open(bag / "killed_0.mcap", "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        n = summary.statistics.message_count
        assert any(r.name == "rosbag2" for r in reader.iter_metadata())
    assert n >= 500
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        got = [reader.deserialize(raw, c.msgtype).range for c, _, raw in reader.messages()
               if c.topic == "/wing/laser/tip_le"]
    assert _ks(got) == list(range(n))


def test_repair_cli_on_killed_bag(tmp_path: Path) -> None:
    proc, bag = _start(tmp_path, flush_after=200)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "bag", "repair", str(bag), "--json",
                          "--no-keep-partial"], capture_output=True, text=True, check=True)
    import json
    report = json.loads(out.stdout)
    assert report["repaired"] and report["messages_recovered"] >= 200
    assert sorted(p.name for p in bag.iterdir()) == ["killed_0.mcap", "metadata.yaml"]
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        assert reader.message_count == report["messages_recovered"]


def test_repair_dot_inside_the_bag_directory_names_the_file_after_the_directory(tmp_path: Path) -> None:
    """`bag repair .` run inside the bag directory named the rebuilt file `_0.mcap` (the name of Path('.')
    is empty; review): rosbag2 names a bag's first file after its directory."""
    proc, bag = _start(tmp_path, flush_after=200)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "bag", "repair", ".", "--no-keep-partial"],
                         capture_output=True, text=True, cwd=bag)
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in bag.iterdir()) == ["killed_0.mcap", "metadata.yaml"]
    import yaml
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["killed_0.mcap"]
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        assert reader.message_count == meta["message_count"] >= 200


def test_forced_repair_never_replaces_the_kept_original_and_discards_nothing_of_a_complete_file(
        tmp_path: Path) -> None:
    """`bag repair --force` on a repaired bag moved the complete file over `<file>.partial`, the torn
    recording kept by the first repair; and it said "discarded 8 bytes of torn tail: none" of a complete file
    (the 8 bytes are its closing magic; review)."""
    import json

    proc, bag = _start(tmp_path, flush_after=200)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    cli = [sys.executable, "-m", "wingtunnel", "bag", "repair", str(bag)]
    first = json.loads(subprocess.run([*cli, "--json"], capture_output=True, text=True, check=True).stdout)
    assert first["repaired"] and first["partial_kept"] == "killed_0.mcap.partial"
    torn = (bag / "killed_0.mcap.partial").read_bytes()
    repaired = (bag / "killed_0.mcap").read_bytes()
    forced = json.loads(subprocess.run([*cli, "--force", "--json"], capture_output=True, text=True,
                                       check=True).stdout)
    assert forced["was_complete"] and forced["bytes_discarded"] == 0
    assert forced["messages_recovered"] == first["messages_recovered"]
    assert (bag / "killed_0.mcap.partial").read_bytes() == torn  # the torn recording is still there
    assert forced["partial_kept"] not in ("", "killed_0.mcap.partial")
    assert (bag / forced["partial_kept"]).read_bytes() == repaired
    text = subprocess.run([*cli, "--force"], capture_output=True, text=True, check=True).stdout
    assert "torn tail" not in text and "discarded 8" not in text
    assert (bag / "killed_0.mcap.partial").read_bytes() == torn
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        assert reader.message_count == first["messages_recovered"]


def test_unclosed_writer_is_finished_at_interpreter_exit(tmp_path: Path) -> None:
    # a session that dies of an exception (or Ctrl-C) before reaching close(): atexit finishes the bag
    script = tmp_path / "crash.py"
    script.write_text(textwrap.dedent("""
        import sys
        from wingtunnel.bags.writer import BagWriter
        from rosbags.typesys import Stores, get_typestore
        ts = get_typestore(Stores.ROS2_JAZZY)
        w = BagWriter(sys.argv[1])
        for k in range(100):
            w.write("/clock", ts.types["rosgraph_msgs/msg/Clock"](
                clock=ts.types["builtin_interfaces/msg/Time"](sec=0, nanosec=k * 1000)), k * 1000)
        raise RuntimeError("session crashed")
    """))
    bag = tmp_path / "crashed"
    proc = subprocess.run([sys.executable, str(script), str(bag)], capture_output=True, text=True)
    assert proc.returncode == 1 and "session crashed" in proc.stderr
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        assert reader.message_count == 100
        assert sum(1 for _ in reader.messages()) == 100
