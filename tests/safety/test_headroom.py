"""Headroom of the displacement limit (safety/headroom.py): closed forms on a scalar model, and the default
limit against the wing's lasers."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import quad

from wingtunnel.safety.headroom import growth_during_deploy, max_limit_m
from wingtunnel.safety.schema import validate_safety_config
from wingtunnel.sim.stopper import min_jerk


class _Scalar:
    """x' = (a(U) - b p) x: one real mode whose growth rate falls linearly with the stopper position."""

    def __init__(self, b: float) -> None:
        self.b = b

    def state_space(self, airspeed_m_s: float, *, stopper_position: float) -> SimpleNamespace:
        return SimpleNamespace(A=np.array([[0.1 * airspeed_m_s - self.b * stopper_position]]))


def test_constant_growth_rate_gives_exp_sigma_t() -> None:
    h = growth_during_deploy(_Scalar(0.0), 30.0, travel_time_s=0.1, persistence_s=0.003)
    assert h.sigma_stowed_1_s == pytest.approx(3.0)
    assert h.growth_factor == pytest.approx(math.exp(3.0 * 0.103), rel=1e-9)
    assert h.stable_at_position is None


def test_growth_stops_where_the_moving_mass_stabilises() -> None:
    a, b, T = 3.0, 6.0, 0.1  # stable beyond p = 0.5
    exact, _ = quad(lambda t: max(a - b * min_jerk(t / T), 0.0), 0.0, T, points=[0.05])
    h = growth_during_deploy(_Scalar(b), 30.0, travel_time_s=T, persistence_s=0.0, n_points=401)
    assert h.growth_factor == pytest.approx(math.exp(exact), rel=1e-4)
    assert h.stable_at_position == pytest.approx(0.5, abs=0.01)
    lim = max_limit_m(_Scalar(b), 30.0, 0.05, travel_time_s=T, persistence_s=0.0, n_points=401)
    assert lim == pytest.approx(0.05 / h.growth_factor)


@pytest.fixture(scope="module")
def wing():  # type: ignore[no-untyped-def]
    from wingtunnel.model.registry import load_model
    from wingtunnel.safety.harness import model_safety_config
    from wingtunnel.sim.sensors import LaserSpec

    model = load_model("wing-baseline")
    _, fl = model_safety_config(model)
    return model, float(fl.flutter_speed_m_s), 0.5 * LaserSpec("tip_te").measurement_range_m


def test_default_limit_keeps_the_deploy_inside_the_laser_range_up_to_1_10_flutter_speed(wing) -> None:  # type: ignore[no-untyped-def]
    """docs/safety.md: the default limit (limit * growth during persistence + travel <= the lasers' half
    range) holds from the stowed flutter speed to 1.10 x it, and not at 1.2 x (where a lower limit is
    needed)."""
    model, u_f, half_range = wing
    d = validate_safety_config({})["displacement"]
    persistence_s = d["persistence_samples"] / 1000.0
    for ratio in (1.0, 1.05, 1.10):
        assert d["limit_m"] <= max_limit_m(model, ratio * u_f, half_range, persistence_s=persistence_s)
    assert d["limit_m"] > max_limit_m(model, 1.2 * u_f, half_range, persistence_s=persistence_s)
    # below the stowed flutter speed nothing grows: the whole range is available
    assert growth_during_deploy(model, 0.95 * u_f).growth_factor == pytest.approx(1.0)


def test_default_session_has_no_warning_and_a_fast_session_warns_with_the_bound() -> None:
    from wingtunnel.config.session import load_session
    from wingtunnel.nodes.session_run import limit_warnings

    assert limit_warnings(load_session()) == []  # 57 m/s: inside the headroom
    fast = load_session(None, {"airspeed": {"kind": "constant", "airspeed_m_s": 63.0}})
    (w,) = limit_warnings(fast)
    assert w.startswith("stopper.displacement_limit_m: 0.04 m leaves no headroom at 63.0 m/s")
    bound = float(w.split("at most ")[1].split(" m")[0])
    lowered = load_session(None, {"airspeed": {"kind": "constant", "airspeed_m_s": 63.0},
                                  "stopper": {"displacement_limit_m": bound}})
    assert limit_warnings(lowered) == []  # the bound it gives is enough


def test_session_cli_prints_the_warning_on_stderr_and_in_the_json() -> None:
    import json
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "wingtunnel", "session", "--backend", "inproc", "--duration-s", "0.05",
         "--airspeed-m-s", "63", "--controller", "off", "--no-bag", "--json"],
        capture_output=True, text=True, timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert "wingtunnel session: warning: stopper.displacement_limit_m: 0.04 m" in res.stderr
    assert json.loads(res.stdout)["warnings"][0].startswith("stopper.displacement_limit_m")
