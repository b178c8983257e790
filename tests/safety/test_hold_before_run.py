"""A plant that holds its simulation at t = 0 before the run (a wall-clock session waits seconds for the
controller's first command) publishes its frozen readings meanwhile. The stopper must not take that hold for
motion: a baseline of seconds of frozen readings made a stable response building up from rest look like growth
(seen as a growth deploy 0.3 s into the default dds session; tests/safety/test_e2e_dds.py).

The response here is independent of the project's model: a lightly damped (zeta 0.03, 8 Hz) second-order mode
driven by white noise from rest, discretised with scipy, RMS 2 mm; it never grows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.signal import cont2discrete

from wingtunnel.nodes import messages as mk
from wingtunnel.nodes import stopper
from wingtunnel.nodes.stopper_supervisor import supervisor_config
from wingtunnel.safety.supervisor import Supervisor
from wingtunnel.transport.inproc import InprocBackend
from wingtunnel.transport.params import resolve_parameters

SENSORS = ["tip_le", "tip_te"]
HOLD_S, RUN_S = 3.0, 3.0


def _stable_response(seed: int, n: int) -> np.ndarray:
    w, zeta = 2 * np.pi * 8.0, 0.03
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    Ad, Bd, Cd, _, _ = cont2discrete((A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))),
                                     1e-3)
    u = np.random.default_rng(seed).standard_normal((n, 2))
    x, out = np.zeros((2, 2)), np.zeros((n, 2))
    for k in range(n):
        out[k] = (Cd @ x)[0]
        x = Ad @ x + Bd @ u[k : k + 1]
    return out / out[n // 2 :].std() * 2e-3


def _params() -> dict[str, Any]:
    return resolve_parameters("stopper", stopper.PARAMETERS, {"sensors": SENSORS}, {})


def _step(sup: Supervisor, t: float, y: np.ndarray) -> Any:
    return sup.step(t, laser_m=y, laser_present=np.ones(2, bool), laser_t_s=np.full(2, t), airspeed_m_s=30.0,
                    command=True, command_t_s=t, stopper_position=0.0, controller_on=True,
                    controller_healthy=True)


@pytest.mark.parametrize("seed", range(4))
def test_supervisor_restarted_after_a_hold_sees_no_growth(seed: int) -> None:
    y = _stable_response(seed, int(RUN_S * 1000))
    held = Supervisor(supervisor_config(_params(), SENSORS))
    restarted = Supervisor(supervisor_config(_params(), SENSORS))
    causes: dict[str, list[str]] = {"held": [], "restarted": []}
    for k in range(int(HOLD_S * 1000)):  # the frozen readings of the hold
        for sup in (held, restarted):
            _step(sup, k * 1e-3, np.zeros(2))
    restarted.restart_monitoring()
    for k, v in enumerate(y):
        t = HOLD_S + k * 1e-3
        for name, sup in (("held", held), ("restarted", restarted)):
            out = _step(sup, t, v)
            if out.deploy and not causes[name]:
                causes[name].append(str(out.cause))
    assert causes["restarted"] == []


def test_the_unrestarted_supervisor_false_alarms_after_a_hold() -> None:
    """The case the restart exists for: the same hold and response, without the restart, deploy on growth
    for most seeds (this is what the stopper node did before it restarted monitoring at the run's start)."""
    fired = 0
    for seed in range(4):
        sup = Supervisor(supervisor_config(_params(), SENSORS))
        for k in range(int(HOLD_S * 1000)):
            _step(sup, k * 1e-3, np.zeros(2))
        y = _stable_response(seed, int(RUN_S * 1000))
        fired += any(_step(sup, HOLD_S + k * 1e-3, v).deploy for k, v in enumerate(y))
    assert fired >= 3


def test_stopper_node_restarts_monitoring_at_the_first_airspeed_after_a_hold() -> None:
    """End to end on the node: frozen lasers stamped before the plant's first /tunnel/airspeed, then the run.
    No deploy, and the readings of the hold were seen (the node did not simply ignore lasers)."""
    be = InprocBackend()
    player = be.create_node("plant_sim")
    lasers = {s: player.create_publisher("sensor_msgs/msg/Range", f"/wing/laser/{s}") for s in SENSORS}
    air = player.create_publisher("geometry_msgs/msg/TwistStamped", "/tunnel/airspeed")
    cmd = player.create_publisher("sensor_msgs/msg/JointState", "/wing/command")
    y = _stable_response(0, int(RUN_S * 1000))
    k = [0]

    def tick() -> None:  # the plant: hold, then run (airspeed from the run's first instant on)
        i, now = k[0], be.now_ns()
        running = i >= HOLD_S * 1000
        v = y[i - int(HOLD_S * 1000)] if running else np.zeros(2)
        for j, s in enumerate(SENSORS):
            lasers[s].publish(mk.range_msg(now, s, 0.1 + float(v[j]), 0.05, 0.15))
        if running:
            air.publish(mk.twist_stamped(now, 30.0))
        cmd.publish(mk.joint_state(now, ("piezo_inboard",), (0.0,)))
        k[0] += 1

    player.create_timer(1e-3, tick)
    node = be.create_node("stopper")
    params = node.declare_parameters(stopper.PARAMETERS, {"sensors": SENSORS, "monitored_sensors": SENSORS})
    obj = stopper.setup(node, params)
    be.spin(round((HOLD_S + RUN_S) * 1e9))
    summary = obj.close()
    assert summary["readings"] >= 2 * (HOLD_S + RUN_S) * 1000 - 4
    assert not summary["deployed"], summary["events"][:3]
