"""The real model and controller: wing-baseline with the control package's LQG schedule.

Independent numbers: the open-loop flutter speed from numpy eigenvalues of the model's A (bisection here),
and the gust-response reduction predicted at design time by the control package's covariance analysis
(``wingtunnel.control.performance.gust_response``), not by the runtime."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from wingtunnel.config.session import validate_session
from wingtunnel.nodes.models import load_node_model
from wingtunnel.nodes.session_run import run_session

pytestmark = pytest.mark.slow

GUST_RAD = math.radians(0.1)  # RMS of the applied AoA, white to 50 Hz (model/disturbance.py)


def _flutter_speed() -> float:
    m = load_node_model("wing-baseline")

    def unstable(v: float) -> bool:
        return bool(np.linalg.eigvals(m.state_space(v).A).real.max() > 0)

    lo, hi = 40.0, 70.0
    assert not unstable(lo) and unstable(hi)
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def _session(
    v: float, controller: bool, backend: str = "inproc", duration_s: float = 4.0, bag: str | None = None
) -> dict:
    return validate_session(
        {
            "duration_s": duration_s,
            "backend": backend,
            "airspeed": {"kind": "constant", "airspeed_m_s": v},
            "gust": {"type": "white", "rms_rad": GUST_RAD},
            "controller": {"enabled": controller},
            "bag": {"enabled": bag is not None, "dir": bag or ""},
        }
    )


def test_wing_lqg_holds_above_open_loop_flutter_and_off_deploys() -> None:
    vf = _flutter_speed()
    v = round(vf + 3.0, 1)
    on = run_session(_session(v, True), "inproc")
    assert not on["stopper_deployed"] and on["max_tip_displacement_m"] < 0.015
    off = run_session(_session(v, False), "inproc")
    # v > 1.05 x the flutter speed with the controller reporting itself off (with its first command): the
    # supervisor's airspeed trigger deploys after its 10-sample persistence at 100 Hz. Before the controller
    # published diagnostics with its first command (not 1 s later), the limit deployed first (at ~1 s).
    assert off["stopper_deployed"] and off["stopper_cause"] == "airspeed"
    assert off["stopper_deployed_at_s"] < 0.15
    assert off["airspeed_final_m_s"] < vf  # speed-down requested and followed


def _perf_mode1_rms(bag: str, v: float, skip_s: float, duration_s: float) -> float:
    ss = load_node_model("wing-baseline").state_space(v)
    cz = ss.C[ss.output_index(["perf_mode1"])[0]]
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == "/wing/true_state"]
        xs = np.array([r.deserialize(raw, c.msgtype).position for c, _, raw in r.messages(connections=conns)])
    z = xs[int(len(xs) * skip_s / duration_s) :] @ cz
    return float(np.sqrt(np.mean(z**2)))


def test_gust_rms_reduction_on_a_wall_clock_matches_design_prediction(tmp_path: Path, wall_backend: str
                                                                       ) -> None:
    """A dds or rclpy session (three processes, wall clock, transport latency) measures the closed-loop
    mode-1 RMS the design predicts for it (the session's own ``suppression`` block, whose prediction is
    tested against python-control in tests/control/test_suppression.py), within the block's derived 3-sigma
    tolerance; and the plant's own window figure is what an independent reader (rosbags) finds in
    ``/wing/true_state``."""
    v, dur = 45.0, 15.0
    bag = str(tmp_path / f"bag{time.time_ns()}")
    s = run_session(_session(v, True, wall_backend, dur, bag), wall_backend)
    assert not s["stopper_deployed"]
    sup = s["suppression"]
    m1 = sup["mode1_rms"]
    tol = sup["tolerance_db"]["mode1"]
    assert 0.1 < tol < 2.5, tol
    assert abs(20 * math.log10(m1["measured"] / m1["predicted_closed_loop"])) <= tol, (m1, tol)
    assert sup["mode1_reduction_db"]["predicted"] > 3.0   # the design suppresses, the session shows it
    # rosbags over the window (the bag also holds the frozen zero state published while the plant held at
    # t = 0, hence the loose match: those samples are few and zero)
    skip = sup["window_s"][0]
    assert _perf_mode1_rms(s["bag"], v, skip, dur) == pytest.approx(m1["measured"], rel=0.05)
