"""A session (dds, and rclpy where it imports) stopped from outside, as a script, systemd or a CI runner
stops it (real processes).

SIGTERM and SIGHUP to the ``wingtunnel session`` process do what Ctrl-C does: every node stopped, the bag
closed (``metadata.yaml``, everything published recorded), the summary printed (exit status 130). A session
process killed outright (SIGKILL) leaves no node running: the nodes and the recorder watch their parent
(``nodes/lifeline.py``) and the bag is still closed.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import toy
import yaml
from rosbags.rosbag2 import Reader
from sessions import toy_session

pytestmark = [pytest.mark.dds, pytest.mark.slow]

HERE = Path(__file__).resolve().parent
V_FLUTTER = toy.flutter_speed(toy.make_model())


def _start(tmp_path: Path, backend: str) -> tuple[subprocess.Popen[str], Path]:
    domain = random.Random(os.getpid() * 31 + time.time_ns()).randint(100, 230)
    cfg = toy_session(V_FLUTTER - 8.0, backend=backend, duration_s=600.0, gust_rms_rad=0.002, limit_m=0.04,
                      dds={"domain_id": domain})
    bag = tmp_path / "bag"
    cfg["bag"] = {"enabled": True, "dir": str(bag)}
    f = tmp_path / "session.yaml"
    f.write_text(yaml.safe_dump(json.loads(json.dumps(cfg))), encoding="utf-8")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), env.get("PYTHONPATH", "")])
    # the session's working directory (node logs, parameter files) under this test's tmp_path: a session
    # killed outright cannot remove it, and CI runs left one in /tmp each
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env["TMPDIR"] = str(tmpdir)
    # its own process group: whatever this test does, the group can be cleaned up at the end
    sess = subprocess.Popen([sys.executable, "-m", "wingtunnel", "session", str(f), "--json"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    return sess, bag


def _running_children(sess: subprocess.Popen[str], bag: Path,
                      timeout_s: float = 90.0) -> list[psutil.Process]:
    """The session's node and recorder processes, once the loop runs (the bag file grows)."""
    t_end = time.monotonic() + timeout_s
    mcap = bag / f"{bag.name}_0.mcap"
    while time.monotonic() < t_end:
        assert sess.poll() is None, sess.stderr.read() if sess.stderr else ""
        kids = psutil.Process(sess.pid).children()
        if len(kids) >= 4 and mcap.is_file() and mcap.stat().st_size > 200_000:
            return kids
        time.sleep(0.2)
    raise AssertionError("the session's loop did not start")


def _cleanup(sess: subprocess.Popen[str], kids: list[psutil.Process]) -> None:
    for p in kids:
        if p.is_running():
            p.kill()
    if sess.poll() is None:
        os.killpg(sess.pid, signal.SIGKILL)
        sess.wait()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_stop_every_node_close_the_bag_and_print_the_summary(
        tmp_path: Path, sig: signal.Signals, wall_backend: str) -> None:
    sess, bag = _start(tmp_path, wall_backend)
    kids: list[psutil.Process] = []
    try:
        kids = _running_children(sess, bag)
        sess.send_signal(sig)  # the session process only, as `kill` or systemd would
        out, err = sess.communicate(timeout=60)
        assert sess.returncode == 130, err[-2000:]
        _, alive = psutil.wait_procs(kids, timeout=5)
        assert alive == [], [p.cmdline() for p in alive]
    finally:
        _cleanup(sess, kids)
    summary = json.loads(out)
    assert summary["interrupted"] and summary["bag"] == str(bag) and summary["backend"] == wall_backend
    assert (bag / "metadata.yaml").is_file()
    rows = {r["topic"]: r for r in summary["topics"]}
    lasers = [r for t, r in rows.items() if t.startswith("/wing/laser/")]
    assert lasers and all(r["recorded"] > 500 for r in lasers)  # the loop ran for seconds
    for topic, r in rows.items():  # nothing lost on the way out: every message published is in the bag
        if r["published"] is not None:
            assert r["recorded"] == r["published"], (topic, r, summary.get("recorder"))  # socket_drops
    # and an independent reader (rosbags) reads the closed bag with the same counts
    with Reader(bag) as reader:
        counted: dict[str, int] = {}
        for conn, _, _ in reader.messages():
            counted[conn.topic] = counted.get(conn.topic, 0) + 1
    assert counted == {t: r["recorded"] for t, r in rows.items() if r["recorded"]}


def test_sigkill_of_the_session_leaves_no_node_running(tmp_path: Path, wall_backend: str) -> None:
    sess, bag = _start(tmp_path, wall_backend)
    kids: list[psutil.Process] = []
    try:
        kids = _running_children(sess, bag)
        names = [" ".join(p.cmdline()[2:5]) for p in kids]
        sess.kill()
        sess.wait(timeout=10)
        _, alive = psutil.wait_procs(kids, timeout=15)
        assert alive == [], (names, [p.cmdline() for p in alive])
    finally:
        _cleanup(sess, kids)
    assert any("bag record" in n for n in names) and sum("node" in n for n in names) == 3, names
    # the recorder was stopped by SIGTERM (its parent died), not killed: the bag is complete
    assert (bag / "metadata.yaml").is_file()
