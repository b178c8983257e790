"""A default session's bag (wingtunnel session on inproc, shortened) opens with rosbags and with the mcap
library's reader; counts and duration agree with metadata.yaml and with the session summary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from bag_synth import JAZZY
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    from wingtunnel.config.session import load_session
    from wingtunnel.nodes.session_run import run_session

    bag = tmp_path_factory.mktemp("session") / "default"
    cfg = load_session(None, {"duration_s": 0.5, "bag": {"enabled": True, "dir": str(bag)}})
    summary = run_session(cfg, "inproc")
    return bag, summary


def test_session_bag_reads_with_rosbags(session: tuple[Path, dict[str, Any]]) -> None:
    bag, summary = session
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
        assert reader.duration - 1 == meta["duration"]["nanoseconds"]
    listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {t: n for t, n in listed.items() if n} == counts
    assert sum(counts.values()) == meta["message_count"]
    # every kind of session data is there, /clock on simulated time
    for topic in ("/clock", "/wing/command", "/wing/actuators", "/wing/true_state", "/tunnel/airspeed",
                  "/tunnel/gust", "/stopper/state", "/stopper/command", "/safety/state", "/diagnostics"):
        assert counts.get(topic, 0) > 0, topic
    assert any(t.startswith("/wing/laser/") for t in counts)
    assert meta["duration"]["nanoseconds"] <= 500_000_000
    rows = {r["topic"]: r["recorded"] for r in summary["topics"]}
    assert {t: n for t, n in rows.items() if n} == counts


def test_session_bag_reads_with_mcap_ros2(session: tuple[Path, dict[str, Any]]) -> None:
    bag, _ = session
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (path,) = meta["relative_file_paths"]
    n = 0
    with open(bag / path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for _schema, _channel, _message, ros_msg in reader.iter_decoded_messages():
            assert ros_msg is not None
            n += 1
    assert n == meta["message_count"]


@pytest.mark.slow
def test_ctrl_c_during_session_leaves_complete_bag(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    bag = tmp_path / "interrupted"
    proc = subprocess.Popen([sys.executable, "-m", "wingtunnel", "session", "--backend", "inproc",
                             "--duration-s", "600", "--controller", "off", "--bag", str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    mcap_file = bag / "interrupted_0.mcap"
    try:
        # wait (bounded) until the recording has written a few chunks, then interrupt
        end = time.monotonic() + 120
        while time.monotonic() < end and proc.poll() is None:
            if mcap_file.exists() and mcap_file.stat().st_size > 50_000:
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert (bag / "metadata.yaml").exists()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        n = sum(1 for _ in reader.messages())
    assert n == meta["message_count"] > 0


def test_the_default_sessions_controller_and_stopper_replay_identically_and_write_nothing(
        session: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """`replay --nodes all` of a default (LQG) session's bag crashed: the controller was handed the
    session's schedule_save_path, a temporary file gone after the session, and wrote to it (a file still
    there was overwritten; review). The replayed commands must equal the recorded ones."""
    from wingtunnel.bags.replay import replay_bag
    from wingtunnel.errors import ConfigError

    bag, _ = session
    res = replay_bag(bag, ["stopper", "controller"])
    stream = res.streams["/wing/command"]
    assert stream["identical"] and stream["recorded"] > 200, stream
    assert res.identical
    with pytest.raises(ConfigError, match=r"--param stopper.bogus: the stopper node has no parameter"):
        replay_bag(bag, ["stopper"], param_overrides={"stopper": {"bogus": 1}})
    with pytest.raises(ConfigError, match=r"--param controller.rate_hz: 'controller' is not replayed"):
        replay_bag(bag, ["stopper"], param_overrides={"controller": {"rate_hz": 123.0}})


def test_a_session_failing_in_set_up_leaves_no_bag_and_a_rerun_into_it_works(tmp_path: Path) -> None:
    """The recorder is created before the nodes' set-up: a set-up error (here an unknown actuator) left a
    0-message bag (mcap + metadata.yaml) that passed as a recording and made the rerun fail on "already exists
    and is not empty" (review)."""
    import subprocess
    import sys

    bag = tmp_path / "failbag"
    cmd = [sys.executable, "-m", "wingtunnel", "session", "--backend", "inproc", "--controller", "off",
           "--bag", str(bag)]
    bad = subprocess.run([*cmd, "--duration-s", "1", "--actuators", "piezo_inboard,bogus"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "bogus" in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
    assert not bag.exists()
    # a directory that was there (empty) before the failed session is kept, emptied of the stub
    (tmp_path / "kept").mkdir()
    kept = subprocess.run([*cmd[:-1], str(tmp_path / "kept"), "--duration-s", "1", "--actuators",
                           "piezo_inboard,bogus"], capture_output=True, text=True, timeout=300)
    assert kept.returncode == 2 and list((tmp_path / "kept").iterdir()) == []
    good = subprocess.run([*cmd, "--duration-s", "0.2"], capture_output=True, text=True, timeout=300)
    assert good.returncode == 0, good.stderr
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        assert sum(1 for _ in reader.messages()) == meta["message_count"] > 0
