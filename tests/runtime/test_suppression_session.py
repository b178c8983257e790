"""Issue 14: a session's measured suppression agrees with the design's prediction.

60 s inproc sessions of wing-baseline at 0.9 U_F (the flutter speed found by the model's own eigenvalues), the
default white gust, seed 3: controller off, the default controller (two piezo banks, rho auto) and all three
actuators. The measured RMS (tip figure, mode 1, every laser as published) must lie within the session's
stated ``tolerance_db`` of the prediction: 3 sigma of the RMS estimate over the 55 s window, derived from the
loop's own autocorrelation (record length and response bandwidth); the test also bounds that tolerance, so
that it cannot swallow a real difference.
"""

from __future__ import annotations

import math

import pytest

from wingtunnel.config.session import load_session
from wingtunnel.nodes.session_run import run_session, stowed_flutter_speed_m_s

pytestmark = pytest.mark.slow


def _db(a: float, b: float) -> float:
    return 20.0 * math.log10(a / b)


def _session(controller: bool, actuators: list[str] | None = None) -> dict:
    base = load_session(None, {"duration_s": 1.0})
    uf = stowed_flutter_speed_m_s(base)
    assert uf is not None and 50.0 < uf < 57.0
    ctl: dict = {"enabled": controller}
    if actuators:
        ctl["actuators"] = actuators
    cfg = load_session(
        None,
        {
            "duration_s": 60.0,
            "seed": 3,
            "airspeed": {"kind": "constant", "airspeed_m_s": 0.9 * uf},
            "controller": ctl,
            "stopper": {"enabled": False},
            "bag": {"enabled": False},
        },
    )
    return run_session(cfg, "inproc")["suppression"]


def _check(sup: dict, loop: str) -> None:
    tol = sup["tolerance_db"]
    assert 0.1 < tol["tip"] < 1.5 and 0.1 < tol["mode1"] < 1.5, tol
    for key, t in (("tip_rms_m", tol["tip"]), ("mode1_rms", tol["mode1"])):
        q = sup[key]
        assert abs(_db(q["measured"], q[f"predicted_{loop}"])) <= t, (key, q, t)
    for name, q in sup["laser_rms_m"].items():  # one laser: no stated tolerance; the tip's, doubled
        assert abs(_db(q["measured"], q[f"predicted_{loop}"])) <= 2 * tol["tip"], (name, q)
    assert sup["window_s"][0] == 5.0 and sup["window_s"][1] == pytest.approx(60.0, abs=0.01)
    assert sup["notes"] == []


def test_controller_off_measures_the_predicted_open_loop() -> None:
    sup = _session(False)
    assert sup["controller"] == "off" and sup["tip_rms_m"]["predicted_closed_loop"] is None
    _check(sup, "open_loop")
    assert abs(sup["tip_reduction_db"]["measured"]) <= sup["tolerance_db"]["tip"]


@pytest.mark.parametrize("actuators", [None, ["piezo_inboard", "piezo_outboard", "flap"]])
def test_controller_on_measures_the_predicted_closed_loop(actuators) -> None:
    sup = _session(True, actuators)
    _check(sup, "closed_loop")
    red = sup["mode1_reduction_db"]
    assert red["predicted"] > 5.0  # the design does suppress
    assert abs(red["measured"] - red["predicted"]) <= sup["tolerance_db"]["mode1"]
    assert sup["saturated_fraction"] < 0.01  # rho auto: saturation rare
