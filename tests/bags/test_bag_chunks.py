"""A bag's chunks stay small, so that closing one (compressing it on the recording thread) holds up the
messages behind it only briefly: with 512 KiB chunks a default dds session's recorder stalled 10-25 ms at
every close (its log times jumped, and a replay of the bag saw a sensor dropout that the live stopper never
saw). Read back with the mcap library's own reader (its summary's chunk indexes)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader

from wingtunnel.bags.writer import BagWriter
from wingtunnel.msgs.cdr import encoder
from wingtunnel.msgs.topics import laser_topic, topic_spec
from wingtunnel.nodes import messages as mk

CHUNK_BOUND_BYTES = 64 * 1024
"""The most a chunk close may compress (docs/benchmarks.md, twelfth session: ~1 ms of CPU)."""


def test_default_chunks_hold_at_most_64_kib_of_a_session_stream(tmp_path: Path) -> None:
    topic = laser_topic("tip_le")
    spec = topic_spec(topic)
    enc = encoder(spec.typename)
    t0 = 1_765_000_000_000_000_000
    bag = tmp_path / "bag"
    with BagWriter(bag) as w:  # defaults, as the recorder uses them; the wall-clock bound does not fire
        w.add_topic(topic, spec.typename, spec.qos)
        for k in range(20_000):  # 20 s of one laser at 1 kHz (~1.5 MB)
            t = t0 + k * 1_000_000
            w.write_cdr(topic, enc(mk.range_msg(t, "laser_tip_le", 0.1, 0.05, 0.15, 1e-10)), t)
    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 20_000
    sizes = [c.uncompressed_size for c in summary.chunk_indexes]
    assert len(sizes) > 10  # the stream spans many chunks
    record = max(sizes) - CHUNK_BOUND_BYTES
    # a chunk closes after the message that takes it over the bound: at most one message record beyond it
    assert record <= 200, f"largest chunk {max(sizes)} bytes: more than {CHUNK_BOUND_BYTES} + one message"


# A session run as `wingtunnel session ...` in a process whose wall clock runs 20 times fast: to the code in
# that process, a machine 20 times slower (or as busy as a loaded 2-core VM at its worst).
SLOW_MACHINE = """
import sys, time
real = time.monotonic
time.monotonic = lambda: 20.0 * real()
from wingtunnel.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("controller", ["off", "lqg"])
def test_the_same_inproc_session_twice_writes_the_same_bytes_however_fast_the_machine_runs(
        tmp_path: Path, controller: str) -> None:
    """docs/runtime.md: the same session file and seed give byte-identical inproc bags. They did not: chunks
    were also cut every chunk_interval_s of wall clock, so where they fell depended on how fast the machine
    ran the session, and an LQG session recorded its controller's schedule_save_path, a temporary file with
    a new name on every run (review). Same bag name in two parent directories (the name is in the file)."""
    import subprocess
    import sys

    args = ["session", "--backend", "inproc", "--controller", controller, "--duration-s", "3"]
    runs = {"fast": [sys.executable, "-m", "wingtunnel"], "slow": [sys.executable, "-c", SLOW_MACHINE]}
    files = {}
    for name, prefix in runs.items():
        bag = tmp_path / name / "same"
        p = subprocess.run([*prefix, *args, "--bag", str(bag)], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        files[name] = (bag / "same_0.mcap").read_bytes(), (bag / "metadata.yaml").read_bytes()
    with open(tmp_path / "fast" / "same" / "same_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 5  # several chunks, cut by size and by time
    # the 1 s chunk interval is on the messages' log time (simulated): no chunk spans more than that
    assert all(c.message_end_time - c.message_start_time <= 1_000_000_000 for c in summary.chunk_indexes)
    assert files["fast"][0] == files["slow"][0]
    assert files["fast"][1] == files["slow"][1]
