"""End to end on the wing-baseline model with the plant block in a lockstep inproc loop.

Independent numbers: the stowed flutter speed comes from the model's eigenvalue analysis (not from the
supervisor); "the limit" is the *true* tip displacement of the plant (noise-free output), compared with the
deploy time the supervisor reports.
"""

from __future__ import annotations

import math

import pytest

from wingtunnel.safety.harness import lqg_controller, model_safety_config, run_case

GUST_RAD = math.radians(0.1)  # the session default: RMS of the gust angle of attack, white to 50 Hz


@pytest.fixture(scope="module")
def wing() -> tuple[object, dict, object]:
    from wingtunnel.model.registry import load_model

    model = load_model("wing-baseline")
    cfg, fl = model_safety_config(model)  # the default displacement limit (0.04 m)
    assert fl.first_instability == "flutter" and 40.0 < fl.flutter_speed_m_s < 70.0
    return model, cfg, fl


def test_ramp_through_flutter_growth_deploys_before_limit_then_decays(wing: tuple) -> None:
    from wingtunnel.sim.tunnel import AirspeedProfile

    model, cfg, fl = wing
    u_f = fl.flutter_speed_m_s
    rate = 0.5
    u0, u1 = 0.94 * u_f, 1.08 * u_f
    ramp_s = (u1 - u0) / rate
    prof = AirspeedProfile(kind="ramp", start_m_s=u0, end_m_s=u1, ramp_start_s=0.0, ramp_end_s=ramp_s)
    r = run_case(
        model,
        duration_s=ramp_s + 3.0,
        profile=prof,
        gust_rms_rad=GUST_RAD,
        seed=7,
        safety=cfg,
    )
    assert r.deploy_s is not None and r.cause == "growth", r.events[:3]
    assert r.limit_crossed_s is None or r.deploy_s < r.limit_crossed_s
    # the deploy comes near the flutter speed, not far below it
    u_deploy = float(r.airspeed_m_s[round(r.deploy_s * 1000) - 1])
    assert u_deploy > 0.97 * u_f
    # after the deploy the oscillation decays: 2..3 s later the tip is below 6 mm (the deployed wing's own
    # gust response reaches ~5 mm) and below its level in the second before the deploy
    before = r.tip_max_between(r.deploy_s - 1.0, r.deploy_s)
    after = r.tip_max_between(r.deploy_s + 2.0, r.deploy_s + 3.0)
    assert after < 6e-3 and after < before
    kinds = [e.kind for e in r.events]
    assert kinds[:2] == ["trigger", "deploy"] and "deployed" in kinds and "fault" not in kinds


def test_ramp_without_growth_trigger_hits_the_limit(wing: tuple) -> None:
    """Control experiment: the same ramp with the growth trigger off deploys only on the limit, later."""
    from wingtunnel.sim.tunnel import AirspeedProfile

    model, cfg, fl = wing
    u_f = fl.flutter_speed_m_s
    u0, u1 = 0.94 * u_f, 1.08 * u_f
    ramp_s = (u1 - u0) / 0.5
    prof = AirspeedProfile(kind="ramp", start_m_s=u0, end_m_s=u1, ramp_start_s=0.0, ramp_end_s=ramp_s)
    off = {**cfg, "growth": {**cfg["growth"], "enabled": False}}
    r = run_case(
        model,
        duration_s=ramp_s + 1.0,
        profile=prof,
        gust_rms_rad=GUST_RAD,
        seed=7,
        safety=off,
    )
    assert r.cause == "displacement_limit"
    assert r.limit_crossed_s is not None and r.deploy_s is not None and r.deploy_s >= r.limit_crossed_s


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["off", "lqg"])
def test_no_deploy_60s_gusts_at_80_percent(wing: tuple, controller: str) -> None:
    from wingtunnel.sim.tunnel import AirspeedProfile

    model, cfg, fl = wing
    u = 0.8 * fl.flutter_speed_m_s
    ctl, upd = lqg_controller(model, "wing-baseline", u) if controller == "lqg" else (None, None)
    r = run_case(
        model,
        duration_s=60.0,
        profile=AirspeedProfile(kind="constant", airspeed_m_s=u),
        gust_rms_rad=GUST_RAD,
        seed=3,
        safety=cfg,
        controller=ctl,
        controller_update=upd,
    )
    assert r.deploy_s is None, r.events[:3]
    assert r.events == []
    if controller == "off":
        # the growth trigger's amplitude gate (RMS * sqrt 2 >= min_amplitude_m) was open: it is the damping
        # estimate that stayed quiet, not the gate
        from wingtunnel.safety.schema import validate_safety_config

        gate = validate_safety_config()["growth"]["min_amplitude_m"]
        assert r.rms_tip_m * math.sqrt(2.0) > gate


@pytest.mark.parametrize(
    ("burst_s", "reaction", "expect"),
    [(0.03, "deploy", None), (0.2, "deploy", "deploy"), (0.2, "fault", "fault")],
)
def test_nan_burst_on_a_tip_laser_below_flutter(
    wing: tuple, burst_s: float, reaction: str, expect: str | None
) -> None:
    """Issue 6 (c): a NaN burst on tip_te at 0.9 x the flutter speed. Shorter than the invalid timeout
    (50 ms) it is skipped; longer, the configured reaction comes 50 ms after the burst started (deploy, or
    fault = speed-down without deploying)."""
    from wingtunnel.sim.tunnel import AirspeedProfile

    model, cfg, fl = wing
    on_s = 2.0
    safety = {**cfg, "sensor_watchdog": {"reaction": reaction}}
    r = run_case(
        model,
        duration_s=3.0,
        profile=AirspeedProfile(kind="constant", airspeed_m_s=0.9 * fl.flutter_speed_m_s),
        gust_rms_rad=GUST_RAD,
        seed=5,
        safety=safety,
        sensor_fault=lambda t: [False, on_s <= t < on_s + burst_s, False, False],
    )
    if expect is None:
        assert r.events == [] and r.deploy_s is None
        return
    first = r.events[0]
    assert (first.kind, first.cause) == ("trigger", "sensor_invalid")
    # the first NaN is the sample at on_s, the last valid one at on_s - 1 ms; the watchdog expires at the
    # first 1 ms step strictly later than (last valid + 50 ms)
    assert first.t_s == pytest.approx(on_s - 0.001 + 0.050 + 0.001, abs=1e-9)
    kinds = [e.kind for e in r.events]
    if expect == "deploy":
        assert r.deploy_s == pytest.approx(first.t_s) and "deployed" in kinds
    else:
        assert r.deploy_s is None and "fault" in kinds and "deploy" not in kinds
        assert float(r.airspeed_m_s[-1]) < 0.9 * fl.flutter_speed_m_s  # the speed-down was requested
