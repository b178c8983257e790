"""Safety end to end on real node processes (dds, and rclpy where it imports): the three nodes as separate
processes on loopback (private domain), the real wing-baseline model, the session's default stopper (the
Supervisor).

Independent numbers: the stowed flutter speed from numpy eigenvalues of the model (bisection here, not the
supervisor's analysis), the laser readings and the deploy command read back from the bag with rosbags, and
the kill time taken by this test's own clock.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from wingtunnel.config.session import load_session, node_parameters
from wingtunnel.nodes.models import laser_names, load_node_model
from wingtunnel.nodes.session_run import node_command, run_session, session_env, wall_clock_parameters
from wingtunnel.safety.schema import validate_safety_config

pytestmark = [pytest.mark.dds, pytest.mark.slow]

LIMIT_M = validate_safety_config({})["displacement"]["limit_m"]
TIMEOUT_S = validate_safety_config({})["controller_watchdog"]["timeout_s"]


def _flutter_speed() -> float:
    m = load_node_model("wing-baseline")

    def unstable(v: float) -> bool:
        return bool(np.linalg.eigvals(m.state_space(v).A).real.max() > 0)

    lo, hi = 40.0, 70.0
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


@pytest.fixture
def domain_id() -> int:
    return random.Random(os.getpid() * 37 + time.time_ns()).randint(100, 230)


def _bag_series(bag: Path) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], list[tuple[float, float]]]:
    """Tip laser displacements (header stamp [s], displacement [m]) and /stopper/command (stamp, value)."""
    lasers: dict[str, list[tuple[float, float]]] = {}
    cmd: list[tuple[float, float]] = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [
            c for c in r.connections if c.topic.startswith("/wing/laser/tip") or c.topic == "/stopper/command"
        ]
        for c, _, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            if c.topic == "/stopper/command":
                cmd.append((t, float(m.position[0])))
            else:
                d = float(m.range) - 0.5 * (float(m.min_range) + float(m.max_range))
                lasers.setdefault(c.topic, []).append((t, d))
    out = {k: (np.array([a for a, _ in v]), np.array([b for _, b in v])) for k, v in lasers.items()}
    return out, cmd


def test_ramp_through_flutter_growth_deploys_before_the_limit_then_decays(
    tmp_path: Path, domain_id: int, wall_backend: str
) -> None:
    """Issue 6 (a) on a wall clock: controller off, 0.5 m/s^2 through the stowed flutter speed, the default
    gust."""
    u_f = _flutter_speed()
    u0, u1, rate = 0.94 * u_f, 1.08 * u_f, 0.5
    ramp_s = (u1 - u0) / rate
    bag = tmp_path / "ramp"
    cfg = load_session(None, {
        "backend": wall_backend, "duration_s": 1.0 + ramp_s + 3.0, "seed": 7,
        "airspeed": {"kind": "ramp", "start_m_s": u0, "end_m_s": u1, "ramp_start_s": 1.0,
                     "ramp_end_s": 1.0 + ramp_s},
        "controller": {"enabled": False}, "dds": {"domain_id": domain_id},
        "bag": {"enabled": True, "dir": str(bag)}})
    s = run_session(cfg, wall_backend)
    assert s["stopper_deployed"] and s["stopper_cause"] == "growth", s
    lasers, cmd = _bag_series(bag)
    t_deploy = next(t for t, v in cmd if v == 1.0)
    t0 = min(t[0] for t, _ in lasers.values())  # first laser sample: simulated t = 0 (wall clock on dds)
    # crossing of the stowed flutter speed, from the profile and the independent flutter speed
    t_cross = t0 + 1.0 + (u_f - u0) / rate
    assert t_deploy - t_cross < 5.0  # detected within seconds of the onset, not at the end of the ramp
    # deployed before any tip laser saw the limit
    first_over = [t[np.abs(d) > LIMIT_M][0] for t, d in lasers.values() if np.any(np.abs(d) > LIMIT_M)]
    assert not first_over or t_deploy < min(first_over)
    # then the oscillation decays: 2..3 s after the deploy the tip is below 6 mm (the deployed wing's own
    # gust response reaches ~5 mm) and below its level in the second before the deploy; an early deploy
    # (small growth yet) leaves little to decay, so no ratio is asked
    tip = [(t, np.abs(d)) for t, d in lasers.values()]
    before = max(float(a[(t > t_deploy - 1.0) & (t <= t_deploy)].max()) for t, a in tip)
    after = max(float(a[(t > t_deploy + 2.0) & (t <= t_deploy + 3.0)].max()) for t, a in tip)
    assert after < 6e-3 and after < before, (before, after)
    assert s["airspeed_final_m_s"] < u_f  # speed-down requested and followed


def test_controller_killed_above_flutter_deploys_within_the_watchdog_timeout(
    tmp_path: Path, domain_id: int, wall_backend: str
) -> None:
    """Issue 6 (b): the default session (LQG at 57 m/s, above the 53.5 m/s open-loop flutter speed) on dds;
    the controller process is SIGKILLed mid-session; the stopper deploys on ``controller_timeout`` within the
    watchdog timeout of the kill, and the wing survives it."""
    u_f = _flutter_speed()
    cfg = load_session(None, {"backend": wall_backend, "duration_s": 10.0, "dds": {"domain_id": domain_id}})
    assert cfg["airspeed"]["airspeed_m_s"] > u_f
    params = node_parameters(cfg, laser_names(cfg["model"], cfg["model_overrides"]))
    wall_clock_parameters(cfg, params)
    params["plant_sim"]["wait_for_command_s"] = 120.0
    env = session_env(domain_id)
    procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(name: str) -> subprocess.Popen[bytes]:
        pf = tmp_path / f"{name}.json"
        pf.write_text(json.dumps(params[name]))
        return subprocess.Popen(
            node_command(name, wall_backend, pf, tmp_path / f"{name}.summary.json", realtime_priority=20),
            env=env, stdout=subprocess.DEVNULL, stderr=(tmp_path / f"{name}.log").open("wb"))

    def log(name: str) -> bytes:
        f = tmp_path / f"{name}.log"
        return f.read_bytes() if f.is_file() else b""

    try:
        for name in ("stopper", "controller", "plant_sim"):
            procs[name] = start(name)
        deadline = time.monotonic() + 150
        while time.monotonic() < deadline and b"simulation started" not in log("plant_sim"):
            assert all(p.poll() is None for p in procs.values()), log("controller")[-2000:]
            time.sleep(0.1)
        assert b"simulation started" in log("plant_sim")
        time.sleep(4.0)  # LQG holding the wing above flutter
        t_kill = time.time_ns() * 1e-9
        procs["controller"].send_signal(signal.SIGKILL)
        procs["controller"].wait()
        assert procs["plant_sim"].wait(timeout=60) == 0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    stopper: dict[str, Any] = json.loads((tmp_path / "stopper.summary.json").read_text())
    plant: dict[str, Any] = json.loads((tmp_path / "plant_sim.summary.json").read_text())
    events = [(round(e["t_s"] - t_kill, 4), e["kind"], e["cause"]) for e in stopper["events"]]
    assert stopper["deployed"] and stopper["cause"] == "controller_timeout", events
    deploy = next(e for e in stopper["events"] if e["kind"] == "deploy")
    delay = deploy["t_s"] - t_kill
    print(f"controller killed: deploy {delay * 1e3:.1f} ms later")
    # the last command left at most one 2 ms period before the kill; the watchdog fires at last + timeout
    assert TIMEOUT_S - 0.01 < delay < TIMEOUT_S + 0.05, delay
    assert plant["stopper_command_s"] is not None
    assert plant["max_tip_displacement_m"] < LIMIT_M  # the stopper caught it before the limit
    assert math.isfinite(plant["airspeed_m_s"]) and plant["airspeed_m_s"] < u_f  # slowed down
