"""The plant simulator: the model follows the stopper position in time and the airspeed ramp; truth stats."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from test_zoh import Oscillator

from wingtunnel.sim.plant import PlantOptions, PlantSimulator
from wingtunnel.sim.sensors import LaserSpec
from wingtunnel.sim.tunnel import AirspeedProfile


def test_model_follows_the_stopper_travel_in_time() -> None:
    model = Oscillator()
    sim = PlantSimulator(
        model,
        PlantOptions(
            profile=AirspeedProfile(airspeed_m_s=10.0),
            stopper_step=0.02,
            lasers=[LaserSpec("tip", noise_std_m=0.0, resolution_m=0.0)],
        ),
    )
    sim.advance_to(10_000_000)
    model.calls.clear()
    sim.command_stopper(True)
    sim.advance_to(10_000_000 + 120_000_000)
    ps = [p for _, p in model.calls]
    assert sim.stopper_position == pytest.approx(1.0)
    assert len(ps) >= 40 and all(0.0 < p <= 1.0 for p in ps)
    assert ps == sorted(ps)  # rebuilt step by step along the stroke, never frozen
    assert any(0.45 < p < 0.55 for p in ps)


def test_free_response_through_a_model_switch_has_no_state_jump() -> None:
    model = Oscillator()
    x0 = [1e-3, 0.0]
    sim = PlantSimulator(
        model,
        PlantOptions(
            profile=AirspeedProfile(kind="steps", steps=((0.0, 0.0), (0.1, 20.0))),
            initial_state=x0,
            lasers=[LaserSpec("tip")],
        ),
    )
    sim.advance_to(200_000_000)

    # independent: exact propagation with the two models, switch at t = 0.1 s
    def A(v: float) -> np.ndarray:
        w = model.omega(v, 0.0)
        return np.array([[0.0, 1.0], [-w * w, -2 * 0.02 * w]])

    x = expm(A(20.0) * 0.1) @ expm(A(0.0) * 0.1) @ np.array(x0)
    np.testing.assert_allclose(sim.x, x, rtol=1e-9, atol=1e-15)
    assert sim.tip_max_abs_m == pytest.approx(1e-3)
    assert 0 < sim.tip_rms_m < 1e-3


def test_sensor_reading_is_standoff_plus_displacement() -> None:
    model = Oscillator()
    sim = PlantSimulator(
        model,
        PlantOptions(
            initial_state=[2.5e-3, 0.0],
            lasers=[
                LaserSpec("tip", standoff_m=0.1, measurement_range_m=0.02, noise_std_m=0.0, resolution_m=1e-6)
            ],
        ),
    )
    assert sim.read_lasers()[0] == pytest.approx(0.1025, abs=1e-12)
    far = PlantSimulator(
        Oscillator(),
        PlantOptions(
            initial_state=[0.011, 0.0],
            lasers=[LaserSpec("tip", standoff_m=0.1, measurement_range_m=0.02, noise_std_m=0.0)],
        ),
    )
    assert far.read_lasers()[0] == math.inf  # beyond max_range (0.11 m): REP 117 +inf, not clipped


def test_the_windows_limited_fraction_counts_only_the_windows_steps() -> None:
    """An actuator at its limit in every step is limited in 100 % of the window's steps. A window started
    after construction counted the limited steps from t = 0 over the window's steps only: 192 % in one
    session's summary (review)."""
    sim = PlantSimulator(Oscillator(), PlantOptions(profile=AirspeedProfile(airspeed_m_s=10.0),
                                                    lasers=[LaserSpec("tip")]))
    sim.window_start_ns = 500_000_000
    sim.set_command(np.array([1e6]))  # far beyond the amplifier's limit: limited in every step
    sim.advance_to(1_000_000_000)
    w = sim.window()
    assert w["steps"] == pytest.approx(0.5 / sim.dt_s, abs=1)
    assert w["limited_fraction"] == pytest.approx(1.0)


def test_an_unknown_laser_or_a_wrong_initial_state_is_a_one_line_config_error() -> None:
    """A node started with them (``wingtunnel node plant_sim``) showed a traceback: they were ValueErrors;
    the session checks them before any node starts (review)."""
    from wingtunnel.errors import ConfigError

    with pytest.raises(ConfigError, match=r"lasers: 'nope' is not a laser of the model \(has: tip\)"):
        PlantSimulator(Oscillator(), PlantOptions(profile=AirspeedProfile(airspeed_m_s=10.0),
                                                  lasers=[LaserSpec("nope")]))
    with pytest.raises(ConfigError, match=r"initial_state: expected 2 values"):
        PlantSimulator(Oscillator(), PlantOptions(profile=AirspeedProfile(airspeed_m_s=10.0),
                                                  initial_state=[0.0, 0.0, 0.0]))
