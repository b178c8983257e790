"""Out-of-range laser readings in the suppression block: counted per laser and said, not dropped silently.

The plant skips readings that are not finite (``+/-inf`` out of range, ``nan`` faulted) from a laser's RMS.
The block gives each laser's counts (``samples`` in the RMS, ``out_of_range``, ``faulted``, ``readings``) and
a note when the RMS leaves readings out or has none. Independent numbers: the published ranges read back
with rosbags from the bag, over the same window.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import toy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sessions import toy_session

from wingtunnel.cli.session import format_summary
from wingtunnel.nodes.session_run import run_session
from wingtunnel.sim.statistics import WindowStatistics

SETTLE_S = 1.0


def _run(dv_m_s: float, bag: Path) -> dict:
    """The toy, controller and stopper off, ``dv_m_s`` above its flutter speed: the response grows out of the
    lasers' measuring range."""
    v = toy.flutter_speed(toy.make_model()) + dv_m_s
    cfg = toy_session(v, controller=False, stopper=False, duration_s=3.0, suppression={"settle_s": SETTLE_S},
                      bag_dir=str(bag))
    return run_session(cfg, "inproc")


def _bag_ranges(bag: Path) -> dict[str, np.ndarray]:
    """Per laser: the published displacement readings (range - middle of range) from the window's start."""
    out: dict[str, list[float]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic.startswith("/wing/laser/")]
        for con, _, raw in r.messages(connections=conns):
            m = r.deserialize(raw, con.msgtype)
            if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec >= SETTLE_S - 1e-9:
                out.setdefault(con.topic.rsplit("/", 1)[1], []).append(
                    m.range - 0.5 * (m.min_range + m.max_range))
    return {k: np.array(v) for k, v in out.items()}


def test_out_of_range_readings_are_counted_per_laser_and_noted(tmp_path: Path) -> None:
    s = _run(0.5, tmp_path / "bag")
    sup = s["suppression"]
    ranges = _bag_ranges(Path(s["bag"]))
    assert set(ranges) == set(sup["laser_rms_m"]) == {"tip_le", "tip_te"}
    for name, d in ranges.items():
        e = sup["laser_rms_m"][name]
        ok = np.isfinite(d)
        n_inf, n_nan = int(np.isinf(d).sum()), int(np.isnan(d).sum())
        assert 0 < n_inf < d.size and n_nan == 0  # some readings left the range, some did not
        assert e["readings"] == d.size and e["samples"] == int(ok.sum())
        assert e["out_of_range"] == n_inf and e["faulted"] == 0
        assert math.isclose(e["measured"], float(np.sqrt(np.mean(d[ok] ** 2))), rel_tol=1e-6)  # float32
        note = (f"{name}: {n_inf} of {d.size} readings out of range: its RMS is of the {int(ok.sum())} "
                "in-range ones, an underestimate")
        assert note in sup["notes"], sup["notes"]
        assert f"note: {note}" in format_summary(s)


def test_no_in_range_reading_gives_no_rms_and_says_why(tmp_path: Path) -> None:
    s = _run(5.0, tmp_path / "bag")
    sup = s["suppression"]
    for name, d in _bag_ranges(Path(s["bag"])).items():
        e = sup["laser_rms_m"][name]
        assert not np.isfinite(d).any() and np.isinf(d).all()
        assert e["measured"] is None and e["samples"] == 0
        assert e["out_of_range"] == e["readings"] == d.size
        assert f"{name}: no in-range reading ({d.size} of {d.size} readings out of range): no measured RMS" \
            in sup["notes"], sup["notes"]


def test_window_statistics_count_out_of_range_and_faulted_readings_per_laser() -> None:
    w = WindowStatistics(["a", "b"], [0.1, 0.1], [], [], start_ns=10)
    w.add_readings(0, [math.inf, math.nan])  # before the window: not counted
    for r in ([0.11, math.inf], [-math.inf, math.nan], [0.08, 0.1]):
        w.add_readings(20, r)
    s = w.summary()
    assert s["laser_samples"] == {"a": 2, "b": 1}
    assert s["laser_out_of_range"] == {"a": 1, "b": 1}
    assert s["laser_faulted"] == {"a": 0, "b": 1}
    assert s["invalid_readings"] == 3
    assert math.isclose(s["laser_rms_m"]["a"], math.sqrt((0.01**2 + 0.02**2) / 2), rel_tol=1e-9)


def test_a_stopper_deployed_before_the_window_is_said_to_be_deployed_not_moving() -> None:
    """Above flutter with the controller off the stopper deploys within the first second; the window opens
    at 2 s with the mass at the leading edge. The note said "the stopper moved in the window" (review)."""
    v = toy.flutter_speed(toy.make_model()) + 0.5
    cfg = toy_session(v, controller=False, stopper=True, duration_s=4.0, suppression={"settle_s": 2.0})
    s = run_session(cfg, "inproc")
    assert s["stopper_deployed"] and s["stopper_deployed_at_s"] + 0.1 < 2.0, s["stopper_deployed_at_s"]
    notes = s["suppression"]["notes"]
    assert ("the stopper was deployed throughout the window: the prediction is for the stowed stopper"
            in notes), notes
    assert not any("stopper moved" in n for n in notes), notes
