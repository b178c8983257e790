"""What a user does with the bag of a session on a wall clock (node processes; dds, and rclpy where it
imports): read it with an independent reader, replay it through fresh nodes, report it.

The session: the toy model just above its flutter speed with the controller off, so the stopper deploys and
the replay has a decision to reproduce. Independent numbers: rosbags' own message counts and the recorded
``/stopper/command``; the flutter speed from the toy model's eigenvalues.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import toy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sessions import toy_session

from wingtunnel.nodes.session_run import run_session

pytestmark = [pytest.mark.dds, pytest.mark.slow]

HERE = Path(__file__).resolve().parent
V_FLUTTER = toy.flutter_speed(toy.make_model())


@pytest.fixture
def session_bag(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, wall_backend: str) -> tuple[Path, dict]:
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    domain = random.Random(os.getpid() * 41 + time.time_ns()).randint(100, 230)
    bag = tmp_path / "bag"
    cfg = toy_session(V_FLUTTER + 1.0, controller=False, backend=wall_backend, duration_s=3.0,
                      bag_dir=str(bag), dds={"domain_id": domain})
    return bag, run_session(cfg, wall_backend)


def _wingtunnel(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "wingtunnel", *args], capture_output=True, text=True,
                          timeout=300)


def test_bag_of_a_wall_clock_session_reads_replays_and_reports(session_bag: tuple[Path, dict],
                                                              wall_backend: str, tmp_path: Path) -> None:
    bag, summary = session_bag
    assert summary["backend"] == wall_backend
    assert summary["stopper_deployed"] and summary["stopper_cause"] == "displacement_limit"
    # every message published is in the bag, by rosbags' count
    counted: dict[str, int] = {}
    deploy_stamps: list[float] = []
    laser_lag: list[tuple[float, float]] = []  # (header stamp, recorder's receive time - stamp) [s]
    laser_ns: list[int] = []  # header stamps [ns], exact
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, log_ns, raw in reader.messages():
            counted[conn.topic] = counted.get(conn.topic, 0) + 1
            if conn.topic.startswith("/wing/laser/"):
                st = reader.deserialize(raw, conn.msgtype).header.stamp
                stamp = st.sec + 1e-9 * st.nanosec
                laser_lag.append((stamp, log_ns * 1e-9 - stamp))
                laser_ns.append(st.sec * 1_000_000_000 + st.nanosec)
            if conn.topic == "/stopper/command":
                m = reader.deserialize(raw, conn.msgtype)
                if float(m.position[0]) == 1.0:
                    deploy_stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
    rows = {r["topic"]: r for r in summary["topics"]}
    assert counted == {t: r["recorded"] for t, r in rows.items() if r["recorded"]}
    for topic, r in rows.items():
        if r["published"] is not None:
            assert r["recorded"] == r["published"], topic
    assert deploy_stamps, "no deploy command in the bag"
    # replayed through a fresh stopper: the same decisions, at nearly the recorded instants. A wall-clock
    # bag's inputs are replayed at the recorder's receive times (quantised to the replay's grid), so the
    # replay is not bit-exact, as `wingtunnel replay` documents; transient states between two /safety/state
    # messages may differ, and exit status 1 says so. The live stopper decided a laser period or less after
    # the trigger sample's stamp; the replay decides when the recorder received it. So the two may differ by
    # a laser period plus the recorder's own lag, measured here from the bag (the recorder runs below the
    # stopper's priority: at load ~2 it took a sample 2.15 ms after the stopper had decided on it).
    rep = _wingtunnel("replay", str(bag), "--fast", "--json")
    assert rep.returncode in (0, 1), rep.stderr[-2000:]
    res = json.loads(rep.stdout)

    def decisions(events: list[dict]) -> list[tuple[str, str, float]]:
        return [(e["kind"], e["cause"], e["t_s"]) for e in events if e["kind"] in ("deploy", "speed_request")]

    recorded, replayed = decisions(res["recorded_events"]), decisions(res["replayed_events"])
    assert [d[:2] for d in replayed] == [d[:2] for d in recorded] and recorded, (recorded, replayed)
    assert recorded[0][:2] == ("deploy", "displacement_limit")
    for a, b in zip(recorded, replayed, strict=True):
        lag = max((g for st, g in laser_lag if a[2] - 5e-3 <= st <= a[2]), default=0.0)
        assert abs(a[2] - b[2]) < 1e-3 + max(lag, 0.0) + 1e-4, (recorded, replayed, lag)
    assert res["recorded_events"][-1]["kind"] == res["replayed_events"][-1]["kind"] == "state:deployed"
    # and reported
    out = tmp_path / "report"
    res = _wingtunnel("report", str(bag), "--out", str(out), "--no-model-modes", "--json")
    assert res.returncode == 0, res.stderr[-2000:]
    assert (out / "report.png").stat().st_size > 10_000 and (out / "report.html").is_file()
    # the report's time series are on the bag's log times (the recorder's receive times): their sample rate
    # is the lasers' own, from the header stamps rosbags read (a recorder taking its samples in 5 ms
    # batches made the median log-time step ~100x too short, and the PSD's frequency axis with it)
    from wingtunnel.report.data import load_session
    from wingtunnel.report.figure import tip_psd

    laser_hz = 1e9 / float(np.median(np.diff(np.unique(np.array(laser_ns, dtype=np.int64)))))
    data = load_session(bag, resolve_model=False)
    for sensor in data.laser_displacement_m:
        # not the log times' median step: on a busy machine they come in bursts (seen: 1091 Hz for the 1 kHz
        # lasers, rclpy session, whole suite with Jazzy, nineteenth session); the stamps are the samples' own
        assert abs(data.laser_sample_rate_hz[sensor] / laser_hz - 1.0) < 1e-6, (sensor, laser_hz)
        psd = tip_psd(data, sensor)
        assert psd is not None and abs(psd[0][-1] / (laser_hz / 2) - 1.0) < 0.05, (sensor, psd and psd[0][-1])
