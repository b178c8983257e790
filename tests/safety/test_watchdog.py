"""Watchdog timing exact to the configured timeout (integer-millisecond schedules, computed independently)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wingtunnel.safety.api import Supervisor

MS = 1e-3


def _first(sup: Supervisor, kind: str, cause: str) -> float | None:
    for e in sup.events:
        if e.kind == kind and e.cause == cause:
            return e.t_s
    return None


@pytest.mark.parametrize("timeout_ms", [10, 37, 50, 200])
def test_controller_command_timeout_exact(timeout_ms: int) -> None:
    """Commands every 2 ms until t = 1 s, steps every 1 ms: deploy at the first step after 1 s + timeout."""
    sup = Supervisor({"sensors": ["tip"], "controller_watchdog": {"timeout_s": timeout_ms * MS}})
    last_cmd_ms = 1000
    for k in range(0, 2000):
        sup.step(k * MS, laser_m=[0.0], command=(k % 2 == 0 and k <= last_cmd_ms))
    expected_ms = last_cmd_ms + timeout_ms + 1  # strictly later than last + timeout, on the 1 ms grid
    assert _first(sup, "deploy", "controller_timeout") == pytest.approx(expected_ms * MS, abs=1e-12)
    assert sup.cause == "controller_timeout"


def test_controller_watchdog_not_armed_without_commands_and_disarmed_when_off() -> None:
    sup = Supervisor({"sensors": ["tip"]})
    for k in range(2000):
        sup.step(k * MS, laser_m=[0.0])
    assert not sup.deploy
    sup2 = Supervisor({"sensors": ["tip"]})
    for k in range(2000):
        # the controller runs until 0.5 s, then reports itself off: no commands expected
        sup2.step(k * MS, laser_m=[0.0], command=k < 500, controller_on=False if k == 500 else None)
    assert not sup2.deploy


def test_an_off_controllers_commands_do_not_rearm_the_watchdog() -> None:
    """A controller in mode off still sends (zero) commands; each used to re-arm the watchdog its status had
    disarmed, so an off controller that stopped deployed the stopper on controller_timeout (review)."""
    sup = Supervisor({"sensors": ["tip"]})
    for k in range(2000):
        # off from the start (its status once a second), zero commands every 2 ms until 0.5 s, then none
        sup.step(k * MS, laser_m=[0.0], command=k % 2 == 0 and k < 500,
                 controller_on=False if k % 1000 == 0 else None)
    assert not sup.deploy and not sup.controller_watchdog.armed, sup.event_dicts()
    sup2 = Supervisor({"sensors": ["tip"]})
    for k in range(2000):  # switched on at 0.2 s (its status says so): its commands arm the watchdog again
        on = False if k == 0 else True if k == 200 else None
        sup2.step(k * MS, laser_m=[0.0], command=k % 2 == 0 and k < 500, controller_on=on)
    assert _first(sup2, "deploy", "controller_timeout") == pytest.approx((498 + 100 + 1) * MS, abs=1e-12)


def test_controller_timeout_fault_reaction() -> None:
    sup = Supervisor({"sensors": ["tip"], "controller_watchdog": {"reaction": "fault", "timeout_s": 0.05}})
    for k in range(1000):
        out = sup.step(k * MS, laser_m=[0.0], command=k < 300)
    assert out.state == "fault" and not out.deploy and out.speed_down
    assert _first(sup, "fault", "controller_timeout") == pytest.approx((300 - 1 + 50 + 1) * MS)


@pytest.mark.parametrize("timeout_ms", [5, 20, 64])
def test_sensor_dropout_timeout_exact(timeout_ms: int) -> None:
    """Sensor b stops after t = 0.500 s: sensor_timeout at 0.500 + timeout + 1 ms; a keeps delivering."""
    sup = Supervisor({"sensors": ["a", "b"], "sensor_watchdog": {"timeout_s": timeout_ms * MS}})
    for k in range(1000):
        present = [True, k <= 500]
        sup.step(k * MS, laser_m=[0.0, 0.0], laser_present=present)
    assert _first(sup, "deploy", "sensor_timeout") == pytest.approx((500 + timeout_ms + 1) * MS)
    assert "b" in next(e.detail for e in sup.events if e.kind == "trigger")


def test_sensor_startup_grace() -> None:
    """No sample ever: the clock starts at the first step + grace."""
    sup = Supervisor({"sensors": ["a"], "sensor_watchdog": {"timeout_s": 0.02, "startup_grace_s": 0.1}})
    for k in range(1000, 1500):
        sup.step(k * MS)
    assert _first(sup, "deploy", "sensor_timeout") == pytest.approx((1000 + 100 + 20 + 1) * MS)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 0.2])
def test_invalid_readings_persisting(bad: float) -> None:
    """NaN / inf / implausible readings from t = 0.300 s on: sensor_invalid at 0.299 + timeout + 1 ms.

    (The last valid reading is at 0.299 s; inf/implausible values may also trip the displacement limit first,
    so only the sensor_invalid trigger time is checked.)
    """
    sup = Supervisor(
        {
            "sensors": ["a"],
            "sensor_watchdog": {"invalid_timeout_s": 0.025},
            "displacement": {"enabled": False},
        }
    )
    for k in range(600):
        sup.step(k * MS, laser_m=[bad if k >= 300 else 0.0])
    assert _first(sup, "trigger", "sensor_invalid") == pytest.approx((299 + 25 + 1) * MS)
    assert sup.cause == "sensor_invalid"


def test_nan_burst_shorter_than_timeout_is_tolerated() -> None:
    """Bursts of 20 NaN samples (20 ms) with a 25 ms invalid timeout: no reaction, samples counted."""
    sup = Supervisor({"sensors": ["a"], "sensor_watchdog": {"invalid_timeout_s": 0.025}})
    x = 1e-3 * np.sin(2 * np.pi * 8 * np.arange(3000) * MS)
    for k in range(3000):
        burst = (k % 500) >= 480
        sup.step(k * MS, laser_m=[math.nan if burst else x[k]])
    assert not sup.deploy and sup.events == []
    assert int(sup.sensor_watchdog.n_invalid[0]) == 6 * 20


def test_flagged_invalid_counts_as_invalid() -> None:
    sup = Supervisor(
        {"sensors": ["a"], "sensor_watchdog": {"invalid_timeout_s": 0.01, "startup_grace_s": 0.0}}
    )
    for k in range(100):
        sup.step(k * MS, laser_m=[0.0], laser_valid=[k < 50])
    assert _first(sup, "trigger", "sensor_invalid") == pytest.approx((49 + 10 + 1) * MS)


def test_dropout_fault_reaction() -> None:
    sup = Supervisor({"sensors": ["a"], "sensor_watchdog": {"reaction": "fault"}})
    for k in range(300):
        out = sup.step(k * MS, laser_m=[0.0] if k < 150 else None)
    assert out.state == "fault" and not out.deploy and out.speed_down and out.speed_request_m_s == 0.0
