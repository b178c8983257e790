"""Gain-schedule files: round trip, refusal of mismatches and damage, interpolation rules."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wingtunnel.control.design import DesignParameters, design_lqg
from wingtunnel.control.lqg import LQGCompensator
from wingtunnel.control.performance import closed_loop_spectral_radius
from wingtunnel.control.schedule import build_schedule, load_schedule, save_schedule
from wingtunnel.errors import ConfigError

PARAMS = DesignParameters(actuators=("piezo_inboard", "piezo_outboard"), rate_hz=400.0, rho=1e-3)


@pytest.fixture
def sched(plant):
    return build_schedule(plant, [4.0, 6.0, 8.0], PARAMS)


def test_round_trip_and_header(plant, sched, tmp_path) -> None:
    path = save_schedule(sched, tmp_path / "s")
    assert path.suffix == ".npz"
    back = load_schedule(path, config_hash=plant.config_hash, rate_hz=400.0,
                         actuators=["piezo_inboard", "piezo_outboard"], sensors=["le", "te"])
    assert back.header["config_hash"] == plant.config_hash
    assert back.configurations == {"stowed": 0.0, "deployed": 1.0}
    assert back.params == PARAMS
    for k, v in sched.arrays.items():
        np.testing.assert_array_equal(back.arrays[k], v)
    # the grid point is exactly the design at that point
    d6 = design_lqg(plant, 6.0, PARAMS, stopper_position=1.0)
    got = back.design_at(6.0, 1.0)
    for k in ("Phi", "Gamma", "C", "K", "M"):
        np.testing.assert_allclose(getattr(got, k), getattr(d6, k), rtol=1e-12, atol=1e-300)


def test_mismatches_are_refused(plant, sched, tmp_path) -> None:
    path = save_schedule(sched, tmp_path / "s.npz")
    with pytest.raises(ConfigError, match="config hash"):
        load_schedule(path, config_hash="ffffffffffffffff")
    with pytest.raises(ConfigError, match="designed for 400 Hz, controller runs at 500 Hz"):
        load_schedule(path, rate_hz=500.0)
    with pytest.raises(ConfigError, match="actuators"):
        load_schedule(path, actuators=["flap"])
    with pytest.raises(ConfigError, match="no such gain-schedule file"):
        load_schedule(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a gain-schedule file"):
        load_schedule(tmp_path / "junk.npz")


def test_damaged_file_is_refused(sched, tmp_path) -> None:
    sched.arrays["stowed.K"][1, 0, 0] *= 1.001
    path = save_schedule(sched, tmp_path / "bad.npz")
    with pytest.raises(ConfigError, match="digest"):
        load_schedule(path)
    # and an old format version
    hdr = dict(sched.header, version=99)
    with (tmp_path / "v.npz").open("wb") as fh:
        np.savez(fh, header=np.array(json.dumps(hdr)), **sched.arrays)
    with pytest.raises(ConfigError, match="version 99"):
        load_schedule(tmp_path / "v.npz")


def test_interpolation_rules(plant, sched) -> None:
    a, b = sched.design_at(6.0, 0.0), sched.design_at(8.0, 0.0)
    mid = sched.design_at(7.0, 0.0)
    np.testing.assert_allclose(mid.K, 0.5 * (a.K + b.K), rtol=1e-12)
    np.testing.assert_allclose(mid.M, 0.5 * (a.M + b.M), rtol=1e-12)
    q = sched.design_at(6.5, 0.0)
    np.testing.assert_allclose(q.Phi, 0.75 * a.Phi + 0.25 * b.Phi, rtol=1e-12)
    dep = sched.design_at(6.0, 1.0)
    half = sched.design_at(6.0, 0.5)
    np.testing.assert_allclose(half.K, 0.5 * (a.K + dep.K), rtol=1e-12)
    # in place, into a running compensator, same numbers
    comp = LQGCompensator(sched.design_at(4.0))
    comp.step(np.array([1e-3, 0.0]))
    prior = comp.prior.copy()
    assert sched.interpolate_into(comp, 6.5, 0.0) is True
    np.testing.assert_allclose(comp.matrices["Phi"], q.Phi, rtol=1e-12)
    np.testing.assert_allclose(comp.matrices["K"], q.K, rtol=1e-12)
    np.testing.assert_array_equal(comp.prior, prior)        # the estimate survives a gain change
    # outside the grid: nearest end, flagged
    assert sched.interpolate_into(comp, 12.0, 0.0) is False
    np.testing.assert_allclose(comp.matrices["K"], b.K, rtol=1e-12)
    # the interpolated compensator stabilises the plant between grid points
    assert closed_loop_spectral_radius(plant.state_space(7.0), mid) < 1.0


def test_the_default_sessions_schedule_stabilises_the_wing_down_to_the_speed_down_target() -> None:
    """A speed-down takes the tunnel below the grid made for the profile (50-65 m/s in the default session),
    where the schedule clamps to its 50 m/s design. Stopper stowed (a fault's speed-down, or a reset while
    the tunnel is slow), that design is unstable on the wing below ~27 m/s: the tip grew to 38 mm (review).
    The session's grid now reaches down to the speed-down target; the interpolated compensator must keep the
    closed loop stable at every airspeed down to the lowest design point, stowed and deployed."""
    from wingtunnel.config.session import load_session, node_parameters
    from wingtunnel.nodes.lqg_schedule import lqg_schedule
    from wingtunnel.nodes.models import laser_names, load_node_model

    cfg = load_session(None)
    lasers = laser_names(cfg["model"], cfg["model_overrides"])
    params = node_parameters(cfg, sensors=lasers)["controller"]
    grid = params["schedule_airspeeds_m_s"]
    assert grid[0] <= max(2.5, cfg["stopper"]["speed_down_target_m_s"]) and max(grid) >= 57.0
    params.update(sensors=lasers, schedule_save_path="")
    schedule = lqg_schedule(params).schedule
    model = load_node_model(cfg["model"], cfg["model_overrides"])
    for position in (0.0, 1.0):
        for airspeed in np.arange(grid[0], 66.0, 1.5):
            r = closed_loop_spectral_radius(model.state_space(float(airspeed), stopper_position=position),
                                            schedule.design_at(float(airspeed), position))
            assert r < 1.0, (airspeed, position, r)
