"""The suppression block's tip figure: one definition of "tip" for measured, predicted and tolerance.

The plant sums the tip figure over its own tip lasers (the published lasers named ``tip*``) and reports them
(``tip_names`` in its window); the prediction and the tolerance use the same set. A session that publishes
no tip laser has no tip figure (null, with a note), not the mid lasers called "tip". Independent numbers:
the prediction function called directly with the tip lasers the session published, and the true tip
displacement read with rosbags from ``/wing/true_state`` times the model's C row.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import toy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sessions import toy_session

from wingtunnel.cli.session import format_summary
from wingtunnel.config.session import load_session
from wingtunnel.control.schedule import load_schedule
from wingtunnel.control.suppression import Sampling, plant_state_space, predict, rms_tolerance_db
from wingtunnel.nodes.models import load_node_model
from wingtunnel.nodes.session_run import run_session
from wingtunnel.report.prediction import SCHEDULE_FILE

V = 48.0
DURATION_S, SETTLE_S = 4.0, 2.0


def _wing_session(sensors: list[str], bag: Path | None = None, controller: bool = False) -> dict:
    cfg = load_session(
        None,
        {
            "duration_s": DURATION_S,
            "seed": 1,
            "airspeed": {"kind": "constant", "airspeed_m_s": V},
            "gust": {"type": "white", "rms_rad": math.radians(0.1)},
            "sensors": [{"name": n} for n in sensors],
            "controller": {"enabled": controller},
            "stopper": {"enabled": False, "monitored_sensors": sensors},
            "suppression": {"settle_s": SETTLE_S},
            "bag": {"enabled": bag is not None, "dir": str(bag or "")},
        },
    )
    return run_session(cfg, "inproc")


def _true_rms(bag: Path, output: str, t0_s: float) -> float:
    """RMS over the window of ``output`` from the bag's /wing/true_state (rosbags), the model's C row."""
    ss = plant_state_space(load_node_model("wing-baseline"), V)
    c = ss.C[ss.output_names.index(output)]
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c_ for c_ in r.connections if c_.topic == "/wing/true_state"]
        rows = []
        for con, _, raw in r.messages(connections=conns):
            m = r.deserialize(raw, con.msgtype)
            if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec >= t0_s - 1e-9:
                rows.append(np.asarray(m.position))
    return float(np.sqrt(np.mean((np.array(rows) @ c) ** 2)))


@pytest.mark.parametrize("controller", [False, True], ids=["off", "on"])
def test_tip_figure_measured_predicted_and_tolerance_use_the_published_tip_lasers(
    tmp_path: Path, controller: bool
) -> None:
    bag = tmp_path / "bag"
    s = _wing_session(["tip_le", "mid_le"], bag, controller)
    sup = s["suppression"]
    model = load_node_model("wing-baseline")
    design = load_schedule(bag / SCHEDULE_FILE).design_at(V, 0.0) if controller else None
    loop = "closed_loop" if controller else "open_loop"
    for d, key in ((None, "open_loop"), (design, loop)):
        expected = predict(model, V, Sampling(), d, tip_sensors=["tip_le"])  # tip_le alone, as published
        both = predict(model, V, Sampling(), d, tip_sensors=["tip_le", "tip_te"])
        assert sup["tip_rms_m"][f"predicted_{key}"] == pytest.approx(expected.tip_rms_m, rel=1e-9)
        assert abs(both.tip_rms_m / expected.tip_rms_m - 1) > 0.01  # both tip lasers: another figure
    tip = sup["tip_rms_m"]
    # measured: the plant's figure over every step; rosbags' over the 200 Hz true state, the same laser
    assert tip["measured"] == pytest.approx(_true_rms(bag, "laser_tip_le", SETTLE_S), rel=0.02)
    span = sup["window_s"][1] - sup["window_s"][0]
    ss = plant_state_space(model, V)
    assert sup["tolerance_db"]["tip"] == pytest.approx(
        rms_tolerance_db(ss, Sampling(), design, ["laser_tip_le"], span), rel=1e-6)
    assert sup["notes"] == []
    assert s["nodes"]["plant_sim"]["window"]["tip_names"] == ["tip_le"] == s["tip_lasers"]


def test_no_tip_laser_published_gives_no_tip_figure_and_says_why() -> None:
    s = _wing_session(["mid_le", "mid_te"])
    sup = s["suppression"]
    assert sup["tip_rms_m"] == {"measured": None, "predicted_open_loop": None, "predicted_closed_loop": None}
    assert sup["tip_reduction_db"] == {"measured": None, "predicted": None}
    assert sup["tolerance_db"]["tip"] is None
    assert any(n.startswith("no tip figure: no tip laser is published") for n in sup["notes"]), sup["notes"]
    # the mid lasers keep their own entries; mode 1 keeps its figure and its tolerance
    assert set(sup["laser_rms_m"]) == {"mid_le", "mid_te"}
    assert sup["mode1_rms"]["measured"] > 0 and sup["tolerance_db"]["mode1"] is not None
    # the session's own tip line: no figure, the plant's reason
    assert s["rms_tip_displacement_m"] is None and s["max_tip_displacement_m"] is None
    assert s["tip_lasers"] == [] and s["tip_note"].startswith("no tip figure")
    text = format_summary(s)
    assert "tip displacement: no tip figure: no tip laser is published (lasers: mid_le, mid_te" in text
    assert "tip RMS n/a" in text


def test_a_tolerance_that_cannot_be_computed_says_why() -> None:
    """Above the toy's flutter speed with the controller off there is no steady state: the tolerance is
    null with a note (it was dropped silently), and the toy has no perf_mode1: no mode-1 figure, a note."""
    v = toy.flutter_speed(toy.make_model()) + 2.0
    cfg = toy_session(v, controller=False, stopper=False, duration_s=1.0, gust_rms_rad=0.001)
    s = run_session(cfg, "inproc")
    sup = s["suppression"]
    assert sup["tolerance_db"] == {"tip": None, "mode1": None}
    notes = sup["notes"]
    assert any(n.startswith("tolerance_db (tip): not computed: ") and "not stable" in n for n in notes), notes
    assert "no mode-1 figure: the model has no perf_mode1 output" in notes
