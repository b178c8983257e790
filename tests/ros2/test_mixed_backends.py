"""Mixed backends in one session: plant on one backend, controller and stopper on the other (dds <-> rclpy).

Controller off above the open-loop flutter speed: the flutter seen by the stopper on the other backend makes
it deploy, and the plant receives the deploy and the speed-down request, and the controller's commands.
Real-time holding of the LQG loop is not asserted (the rclpy side runs far below the session rates on a
busy machine; docs/ros2.md). Runs where rclpy imports; skipped elsewhere (CI).
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from wingtunnel.transport import rclpy_available

pytestmark = [pytest.mark.rclpy, pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)")]

PARAMS = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "wingtunnel_bringup" / "config" \
    / "session.param.yaml"


def _node(node: str, backend: str, domain_id: int, env: dict[str, str], *params: str,
          ready: Path | None = None) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "wingtunnel.transport.runner", node, "--backend", backend,
           "--domain-id", str(domain_id), "--params-file", str(PARAMS), "--json"]
    for p in params:
        cmd += ["-p", p]
    if ready is not None:
        cmd += ["--ready-file", str(ready)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _summary(proc: subprocess.Popen[str], timeout_s: float) -> dict[str, Any]:
    out, err = proc.communicate(timeout=timeout_s)
    assert proc.returncode == 0, err[-3000:]
    summary: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    return summary


@pytest.mark.parametrize("plant_backend", ["dds", "rclpy"])
def test_mixed_backends_stopper_deploys_on_flutter(plant_backend: str, tmp_path: Path,
                                                   ros_env: dict[str, str], domain_id: int) -> None:
    other = "rclpy" if plant_backend == "dds" else "dds"
    ready = {n: tmp_path / f"{n}.ready" for n in ("controller", "stopper")}
    # "off" quoted: -p values are YAML, where a bare off is False
    peers = {"controller": _node("controller", other, domain_id, ros_env, "mode='off'",
                                 "initial_airspeed_m_s=58.0", ready=ready["controller"]),
             "stopper": _node("stopper", other, domain_id, ros_env, ready=ready["stopper"])}
    plant: subprocess.Popen[str] | None = None
    try:
        end = time.monotonic() + 90
        while not all(r.exists() for r in ready.values()):
            assert all(p.poll() is None for p in peers.values()) and time.monotonic() < end, "peers not ready"
            time.sleep(0.1)
        # the reference bag flutter_onset_controller_off's excitation: a 1-cosine gust at 58 m/s
        plant = _node("plant_sim", plant_backend, domain_id, ros_env, "duration_s=3.0",
                      "airspeed.kind=constant", "airspeed.airspeed_m_s=58.0", "gust.type=one-minus-cosine",
                      "gust.amplitude_rad=0.0005", "gust.start_s=0.1", "gust.duration_s=0.1")
        p_sum = _summary(plant, 240)
        for p in peers.values():
            p.send_signal(signal.SIGINT)
        c_sum, s_sum = _summary(peers["controller"], 60), _summary(peers["stopper"], 60)
    finally:
        for proc in [*peers.values(), plant]:
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert p_sum["backend"] == plant_backend and c_sum["backend"] == s_sum["backend"] == other
    assert p_sum["finished"] is True
    assert c_sum["commands"] > 0 and p_sum["commands"] > 0  # controller -> plant across backends
    # 58 m/s is above 1.05 x the stowed flutter speed (53.5 m/s) with the controller reporting itself off:
    # the supervisor's airspeed trigger (controller diagnostics and airspeed crossed backends to get there)
    assert s_sum["readings"] > 0 and s_sum["deployed"] is True and s_sum["cause"] == "airspeed"
    # stopper -> plant across backends: the mass moved to deployed and the tunnel was asked to slow down
    assert p_sum["stopper_position"] == 1.0 and p_sum["speed_requests"] >= 1
    assert p_sum["max_tip_displacement_m"] < 0.04  # deployed before the oscillation reached the limit


def _figures(s: dict[str, Any]) -> dict[str, Any]:
    sup = s["suppression"]
    return {"deployed": s["stopper_deployed"], "cause": s["stopper_cause"],
            "tip_rms_m": sup["tip_rms_m"], "mode1_rms": sup["mode1_rms"], "tolerance_db": sup["tolerance_db"],
            "backends": {n: s["nodes"][n]["backend"] for n in ("plant_sim", "controller", "stopper")}}


@pytest.mark.parametrize("plant_backend", ["dds", "rclpy"])
def test_mixed_default_session_keeps_the_decisions_and_closed_loop_figures(plant_backend: str,
                                                                          domain_id: int) -> None:
    """The default session (LQG at 57 m/s, above open-loop flutter, bag on) with the plant on one backend and
    the controller and stopper on the other (``dds.<node>_backend``): the same safety decision as the
    single-backend session (no deploy, no trigger) and the same closed-loop figures, i.e. the measured tip
    and mode-1 RMS within the derived 3-sigma tolerance of the design's prediction, as on dds. The loop
    timing figures (latency, jitter) are the transports' own and are not compared."""
    from wingtunnel.config.session import load_session
    from wingtunnel.nodes.session_run import run_session

    other = "rclpy" if plant_backend == "dds" else "dds"
    cfg = load_session(None, {"backend": plant_backend, "bag": {"enabled": False},
                              "dds": {"domain_id": domain_id, "controller_backend": other,
                                      "stopper_backend": other}})
    s = run_session(cfg, plant_backend)
    f = _figures(s)
    assert f["backends"] == {"plant_sim": plant_backend, "controller": other, "stopper": other}
    assert not f["deployed"] and s["nodes"]["stopper"]["events"] == [], s["nodes"]["stopper"]["events"][:3]
    assert s["max_tip_displacement_m"] < 0.04
    for key, tol_key in (("tip_rms_m", "tip"), ("mode1_rms", "mode1")):
        m, tol = f[key], f["tolerance_db"][tol_key]
        err_db = 20 * math.log10(m["measured"] / m["predicted_closed_loop"])
        assert abs(err_db) <= tol, (key, m, tol)
