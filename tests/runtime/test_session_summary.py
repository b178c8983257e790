"""Session summary safety fields: stopper_cause and detection_latency_s (issue 6)."""

from __future__ import annotations

import pytest
import toy
from sessions import toy_session

from wingtunnel.nodes.session_run import flutter_onset_s, run_session

V_FLUTTER = toy.flutter_speed(toy.make_model())  # independent bisection on the toy's eigenvalues


def test_flutter_onset_closed_forms() -> None:
    ramp = {"kind": "ramp", "start_m_s": 10.0, "end_m_s": 30.0, "ramp_start_s": 2.0, "ramp_end_s": 12.0}
    assert flutter_onset_s(ramp, 21.0) == pytest.approx(2.0 + 11.0 / 20.0 * 10.0)  # 7.5 s
    assert flutter_onset_s(ramp, 31.0) is None
    assert flutter_onset_s(ramp, 5.0) == 0.0
    assert flutter_onset_s({"kind": "constant", "airspeed_m_s": 25.0}, 21.0) == 0.0
    assert flutter_onset_s({"kind": "constant", "airspeed_m_s": 20.0}, 21.0) is None
    steps = {"kind": "steps", "steps": [[0.0, 10.0], [1.5, 20.0], [3.0, 22.0]]}
    assert flutter_onset_s(steps, 21.0) == 3.0
    assert flutter_onset_s(steps, 23.0) is None


def test_ramp_through_flutter_reports_cause_and_latency() -> None:
    ramp = {"kind": "ramp", "start_m_s": V_FLUTTER - 4.0, "end_m_s": V_FLUTTER + 4.0,
            "ramp_start_s": 0.5, "ramp_end_s": 4.5}  # 2 m/s per s: crosses V_flutter at 2.5 s
    # limit 20 mm: the toy's stationary gust response near flutter stays below it (at 10 mm it reached the
    # limit at the crossing itself), so the diverging response is what deploys
    cfg = toy_session(V_FLUTTER, controller=False, duration_s=6.0, gust_rms_rad=0.005, airspeed=ramp,
                      limit_m=0.02)
    s = run_session(cfg, "inproc")
    assert s["stopper_deployed"] and s["stopper_cause"] == "growth"
    latency = s["detection_latency_s"]
    # onset from the independent flutter speed; model_safety_config refines to 0.01 m/s (0.005 s here)
    assert latency == pytest.approx(s["stopper_deployed_at_s"] - 2.5, abs=0.01)
    assert latency > 0.0  # growth takes time to be seen


def test_no_deploy_gives_nulls() -> None:
    s = run_session(toy_session(V_FLUTTER - 5.0, controller=False, duration_s=1.0), "inproc")
    assert not s["stopper_deployed"]
    assert s["stopper_cause"] is None and s["detection_latency_s"] is None


def test_the_printed_summary_names_a_recorder_socket_overflow_only_when_there_was_one() -> None:
    from wingtunnel.cli.session import format_summary

    s = {"backend": "dds", "model": "wing-baseline", "duration_s": 1.0, "max_tip_displacement_m": 1e-3,
         "rms_tip_displacement_m": 5e-4, "stopper_deployed": False, "bag": "bags/x",
         "controller": {"mode": "flutter", "rate_hz": 500.0, "deadline_misses": 0, "jitter_p99_us": 10.0,
                        "latency_p99_us": 900.0, "rejects": 0},
         "topics": [{"topic": "/wing/laser/tip_le", "published": 1000, "recorded": 990, "dropped": 10}],
         "recorder": {"socket_drops": 0}}
    assert "overflowed" not in format_summary(s)
    s["recorder"]["socket_drops"] = 37
    text = format_summary(s)
    assert "recorded 990 messages of 1000 published (10 dropped)" in text
    assert "the kernel dropped 37 datagrams" in text
