"""Laser quantisation / out-of-range convention, actuator limits, stopper motion, tunnel speed-down."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wingtunnel.sim.actuators import ActuatorBank, ActuatorSpec
from wingtunnel.sim.sensors import LaserSensor, LaserSpec
from wingtunnel.sim.stopper import StopperMechanism
from wingtunnel.sim.tunnel import AirspeedProfile, Tunnel


def test_laser_quantisation_and_range() -> None:
    s = LaserSensor(
        LaserSpec("tip", standoff_m=0.1, measurement_range_m=0.04, noise_std_m=0.0, resolution_m=1e-4), seed=0
    )
    assert s.measure(0.00123) == pytest.approx(0.1012, abs=1e-12)
    assert s.measure(-0.00126) == pytest.approx(0.0987, abs=1e-12)
    assert s.measure(0.0199) == pytest.approx(0.1199)
    assert s.measure(0.0211) == math.inf  # beyond max_range: +inf (REP 117), not clipped
    assert s.measure(-0.0211) == -math.inf  # closer than min_range: -inf
    s.set_fault(True)
    assert math.isnan(s.measure(0.0))


def test_laser_noise_std() -> None:
    s = LaserSensor(LaserSpec("tip", noise_std_m=1e-4, resolution_m=0.0), seed=4)
    r = np.array([s.measure(0.0) for _ in range(20000)]) - 0.1
    assert r.std() == pytest.approx(1e-4, rel=0.03)


def test_actuator_slew_and_limit() -> None:
    bank = ActuatorBank(
        [ActuatorSpec("piezo_inboard", 200.0, 4.0e4), ActuatorSpec("flap", math.radians(1), 1.0)]
    )
    bank.set_command(np.array([500.0, 0.1]))
    out = [bank.step(1e-3).copy() for _ in range(10)]
    assert out[0][0] == pytest.approx(40.0)
    assert out[4][0] == pytest.approx(200.0)
    assert out[9][0] == pytest.approx(200.0)  # saturated at 200 V
    assert out[0][1] == pytest.approx(1e-3)
    assert out[9][1] == pytest.approx(1e-2)  # rate limited (1 rad/s), not yet at the 1 deg limit
    assert [bank.step(1e-3).copy() for _ in range(20)][-1][1] == pytest.approx(math.radians(1))
    bank.set_command(np.array([np.nan, 0.0]))  # NaN keeps the previous command
    assert bank.command[0] == 500.0


def test_stopper_min_jerk_travel() -> None:
    m = StopperMechanism(0.1)
    assert m.position(0) == 0.0
    m.command(1_000_000_000, True)
    assert m.position(1_000_000_000) == 0.0
    assert m.position(1_050_000_000) == pytest.approx(0.5)
    assert m.position(1_100_000_000) == pytest.approx(1.0)
    # smooth: velocity zero at both ends (finite differences of the quintic 10t^3-15t^4+6t^5)
    dp = m.position(1_000_100_000) - m.position(1_000_000_000)
    assert dp < 1e-6
    assert m.position(1_025_000_000) == pytest.approx(10 * 0.25**3 - 15 * 0.25**4 + 6 * 0.25**5)


def test_tunnel_ramp_and_speed_down() -> None:
    t = Tunnel(
        AirspeedProfile(kind="ramp", start_m_s=10.0, end_m_s=30.0, ramp_start_s=0.0, ramp_end_s=10.0),
        speed_down_rate_m_s2=4.0,
    )
    assert t.airspeed(5_000_000_000) == pytest.approx(20.0)
    t.request(5_000_000_000, 0.0)
    assert t.airspeed(6_000_000_000) == pytest.approx(16.0)
    assert t.airspeed(20_000_000_000) == 0.0
    steps = AirspeedProfile(kind="steps", steps=((0.0, 5.0), (2.0, 10.0)))
    assert steps.airspeed(1.0) == 5.0 and steps.airspeed(2.5) == 10.0


def test_a_simulator_without_actuator_specs_has_the_session_plants_and_the_designs_limits() -> None:
    """The safety batch's plant (a PlantSimulator without actuator specs) fell back to a second set of
    defaults: piezo slew 4e4 V/s and flap 60 deg/s, where the session's plant and the control design use the
    amplifier's 0.2 V/us and 10 rad/s (review): its LQG-on figures came from another plant."""
    from wingtunnel.config.schema import validate
    from wingtunnel.nodes import plant_sim
    from wingtunnel.nodes.models import load_node_model
    from wingtunnel.sim.plant import PlantOptions, PlantSimulator

    bare = PlantSimulator(load_node_model("wing-baseline", {}),
                          PlantOptions(profile=AirspeedProfile(airspeed_m_s=40.0)))
    node = plant_sim.build_simulator(validate({}, plant_sim.PARAMETERS, "plant_sim"))
    assert bare.input_names == node.input_names
    assert bare.actuators._lim == node.actuators._lim and bare.actuators._rate == node.actuators._rate
    rate = dict(zip(bare.input_names, bare.actuators._rate, strict=True))
    limit = dict(zip(bare.input_names, bare.actuators._lim, strict=True))
    assert rate["piezo_inboard"] == pytest.approx(0.2e6)  # 0.2 V/us
    assert limit["piezo_inboard"] == 200.0 and limit["flap"] == pytest.approx(math.radians(1.0), rel=1e-4)
