"""State machine: latched deploy, stopper supervision, reset refused while a condition holds, airspeed."""

from __future__ import annotations

import pytest

from wingtunnel.safety.api import Supervisor

MS = 1e-3


def _kinds(sup: Supervisor) -> list[tuple[str, str | None]]:
    return [(e.kind, e.cause) for e in sup.events]


def _stopper(t_ms: int, deploy_ms: int, travel_ms: int = 100) -> float:
    """Plant-like stopper feedback: linear travel from the deploy command (independent of the supervisor)."""
    if t_ms < deploy_ms:
        return 0.0
    return min(1.0, (t_ms - deploy_ms) / travel_ms)


def test_manual_deploy_full_sequence_and_latch() -> None:
    sup = Supervisor({"sensors": ["a"]})
    deploy_ms = None
    states = []
    for k in range(1000):
        manual = k == 200
        pos = _stopper(k, deploy_ms) if deploy_ms is not None else 0.0
        out = sup.step(k * MS, laser_m=[0.0], manual_deploy=manual, stopper_position=pos)
        if out.deploy and deploy_ms is None:
            deploy_ms = k
        states.append(out.state)
    assert deploy_ms == 200
    assert _kinds(sup) == [
        ("trigger", "manual"),
        ("deploy", "manual"),
        ("deploying", "manual"),
        ("deployed", "manual"),
    ]
    t = {e.kind: e.t_s for e in sup.events}
    # position >= 0.02 at 202 ms (2 % of 100 ms), >= 0.98 at 298 ms
    assert t["deploying"] == pytest.approx(0.202) and t["deployed"] == pytest.approx(0.298)
    assert states[199] == "armed" and states[200] == "triggered" and states[-1] == "deployed"
    assert out.deploy and out.speed_down and out.cause == "manual"


def test_reset_refused_while_displacement_holds_then_accepted() -> None:
    sup = Supervisor({"sensors": ["a"], "displacement": {"limit_m": 0.01, "persistence_samples": 3}})
    x = [0.0] * 100 + [0.015] * 400 + [0.0] * 100
    for k, v in enumerate(x):
        out = sup.step(k * MS, laser_m=[v], stopper_position=1.0 if k > 105 else 0.0, reset=k in (300, 550))
    refused = [e for e in sup.events if e.kind == "reset_refused"]
    assert len(refused) == 1 and refused[0].cause == "displacement_limit"
    assert refused[0].t_s == pytest.approx(0.300)
    assert ("reset", None) in _kinds(sup)
    # third over-limit sample (index 102) fires
    assert next(e.t_s for e in sup.events if e.kind == "deploy") == pytest.approx(0.102)
    assert out.state == "armed" and not out.deploy and not out.speed_down


def test_displacement_persistence_count_exact() -> None:
    for n in (1, 4, 10):
        sup = Supervisor({"sensors": ["a", "b"], "displacement": {"limit_m": 0.01, "persistence_samples": n}})
        # sensor b: isolated exceedances shorter than n never fire; then a run starting at 500
        for k in range(700):
            vb = 0.02 if (k % 50 == 0 and k < 400) or k >= 500 else 0.0
            sup.step(k * MS, laser_m=[0.0, vb])
        if n == 1:
            assert sup.events[0].t_s == pytest.approx(0.0)
        else:
            assert sup.events[0].t_s == pytest.approx((500 + n - 1) * MS)
            assert sup.events[0].detail == "sensor b"


def test_out_of_range_reading_counts_as_beyond_limit_nan_does_not() -> None:
    sup = Supervisor(
        {"sensors": ["a"], "displacement": {"persistence_samples": 2}, "sensor_watchdog": {"enabled": False}}
    )
    seq = [0.0, float("inf"), float("nan"), float("inf"), 0.0]
    for k, v in enumerate(seq):
        sup.step(k * MS, laser_m=[v])
    # inf, (nan ignored), inf -> two consecutive over-limit readings at index 3
    assert sup.events[0].cause == "displacement_limit" and sup.events[0].t_s == pytest.approx(0.003)


def test_reset_refused_while_deploying() -> None:
    sup = Supervisor({"sensors": ["a"]})
    sup.step(0.0, laser_m=[0.0], manual_deploy=True)
    sup.step(0.01, laser_m=[0.0], stopper_position=0.5, reset=True)
    assert sup.state == "deploying"
    assert sup.events[-1].kind == "reset_refused" and sup.events[-1].detail == "deploy in progress"


def test_stopper_not_moving_is_a_fault_and_deploy_stays_commanded() -> None:
    sup = Supervisor({"sensors": ["a"], "stopper": {"deploy_timeout_s": 0.3}})
    for k in range(600):
        out = sup.step(k * MS, laser_m=[0.0], manual_deploy=k == 100, stopper_position=0.0)
    assert out.state == "fault" and out.deploy and out.speed_down
    fault = [e for e in sup.events if e.kind == "fault"]
    assert fault[0].cause == "stopper_timeout" and fault[0].t_s == pytest.approx(0.401)


def test_without_feedback_deployed_after_travel_time() -> None:
    sup = Supervisor({"sensors": ["a"], "stopper": {"feedback": False, "travel_time_s": 0.1}})
    for k in range(400):
        sup.step(k * MS, laser_m=[0.0], manual_deploy=k == 50)
    t = {e.kind: e.t_s for e in sup.events}
    assert t["deploying"] == pytest.approx(0.050) and t["deployed"] == pytest.approx(0.150)


@pytest.mark.parametrize(
    ("controller", "expect"), [("off", True), ("unhealthy", True), ("silent", True), ("ok", False)]
)
def test_airspeed_trigger_only_when_controller_not_ok(controller: str, expect: bool) -> None:
    cfg = {
        "sensors": ["a"],
        "airspeed": {"stowed_flutter_speed_m_s": 30.0, "fraction": 0.9, "persistence_samples": 5},
        # a silent controller (never heard from) counts as not OK after the grace, here 0.5 s
        "controller_watchdog": {"enabled": False, "startup_grace_s": 0.5},
    }
    sup = Supervisor(cfg)
    for k in range(1000):
        u = 20.0 + 10.0 * k / 1000  # ramp 20 -> 30 m/s; threshold 27 m/s reached at k = 700
        cmd = controller in ("ok", "unhealthy")
        sup.step(
            k * MS,
            laser_m=[0.0],
            airspeed_m_s=u,
            command=cmd,
            controller_on=False if controller == "off" else None,
            controller_healthy=False if controller == "unhealthy" else (True if cmd else None),
        )
    assert sup.deploy is expect
    if expect:
        # first sample strictly above 27 m/s is k = 701; the 5th consecutive is k = 705
        assert sup.events[0].cause == "airspeed" and sup.events[0].t_s == pytest.approx(0.705)


def test_silent_controller_counts_as_not_ok_only_after_the_startup_grace() -> None:
    """A controller not heard from at all is not yet "not OK" during controller_watchdog.startup_grace_s
    (2 s default: DDS discovery of the controller can lag the plant's); a command or a status ends the grace
    at once. Found on dds: the default session deployed on `airspeed` 1.3 s into a run in which the
    stopper had not yet received the controller's first command."""
    cfg = {"sensors": ["a"], "airspeed": {"stowed_flutter_speed_m_s": 30.0, "fraction": 0.9,
                                          "persistence_samples": 5}}
    silent = Supervisor(cfg)
    for k in range(3000):
        silent.step(k * MS, laser_m=[0.0], airspeed_m_s=31.0)
    assert silent.events[0].cause == "airspeed"
    assert silent.events[0].t_s == pytest.approx(2.005)  # 5 samples after the 2 s grace
    heard = Supervisor(cfg)  # its first command, then silence: the command watchdog, not the grace
    for k in range(3000):
        heard.step(k * MS, laser_m=[0.0], airspeed_m_s=31.0, command=k == 10)
    first = heard.events[0]
    assert first.cause == "controller_timeout" and first.t_s == pytest.approx(0.111)
    air = next(e for e in heard.events if e.kind == "trigger" and e.cause == "airspeed")
    assert air.t_s == pytest.approx(0.115)  # 5 airspeed samples with stale commands, long before 2 s


def test_reset_refused_while_airspeed_condition_holds() -> None:
    sup = Supervisor(
        {
            "sensors": ["a"],
            "airspeed": {"stowed_flutter_speed_m_s": 30.0, "fraction": 1.0, "persistence_samples": 1},
            "controller_watchdog": {"startup_grace_s": 0.0},
        }
    )
    for k in range(300):
        u = 31.0 if k < 200 else 25.0
        sup.step(
            k * MS,
            laser_m=[0.0],
            airspeed_m_s=u,
            stopper_position=1.0 if k > 10 else 0.0,
            reset=k in (150, 250),
        )
    kinds = _kinds(sup)
    assert ("reset_refused", "airspeed") in kinds and kinds[-1] == ("reset", None)


def test_fault_reaction_then_deploy_trigger_still_deploys() -> None:
    sup = Supervisor(
        {
            "sensors": ["a"],
            "sensor_watchdog": {"reaction": "fault", "startup_grace_s": 0.0, "timeout_s": 0.02},
            "displacement": {"persistence_samples": 1},
        }
    )
    sup.step(0.0, laser_m=[0.0])
    sup.step(0.05, laser_m=None)  # dropout -> fault
    assert sup.state == "fault" and not sup.deploy
    sup.step(0.051, laser_m=[0.05])
    # the deploy is supervised like one from armed (it used to stay in fault, unsupervised); the fault's
    # cause is kept
    assert sup.deploy and sup.state == "triggered" and sup.cause == "displacement_limit"
    assert sup.machine.fault_cause == "sensor_timeout"
    assert [k for k, _ in _kinds(sup)] == ["trigger", "fault", "trigger", "deploy"]
    sup.step(0.06, stopper_position=0.5)
    sup.step(0.07, stopper_position=1.0)
    assert sup.state == "deployed"


def test_schema_errors_are_one_line_and_name_the_key() -> None:
    from wingtunnel.errors import ConfigError

    bad = [
        ({"displacement": {"limit_m": -1}}, "safety.displacement.limit_m"),
        ({"growth": {"band_max_hz": 150.0}}, "safety.growth.band_max_hz"),
        ({"growth": {"sensors": ["nope"]}}, "safety.growth.sensors"),
        ({"controller_watchdog": {"reaction": "panic"}}, "safety.controller_watchdog.reaction"),
        ({"sensors": ["a", "a"]}, "safety.sensors"),
        ({"growth": {"window_s": 0.05}}, "safety.growth.window_s"),
        ({"growht": {}}, "safety.growht"),
    ]
    for cfg, key in bad:
        with pytest.raises(ConfigError) as info:
            Supervisor(cfg)
        msg = str(info.value)
        assert msg.startswith(key) and "\n" not in msg, msg


def test_range_conversion_and_status_values() -> None:
    from wingtunnel.safety.api import displacement_from_range

    # sensor convention of the plant: range = standoff + displacement, range window centred on the standoff
    assert displacement_from_range(0.103, 0.05, 0.15) == pytest.approx(0.003)
    assert displacement_from_range(float("inf"), 0.05, 0.15) == float("inf")
    sup = Supervisor({"sensors": ["a"]})
    sup.step(0.0, laser_m=[0.0], manual_deploy=True)
    values = dict(sup.status_values())
    assert values["state"] == "triggered" and values["cause"] == "manual" and values["deploy"] == "true"
    assert sup.event_dicts()[1] == {"t_s": 0.0, "kind": "deploy", "cause": "manual"}


@pytest.mark.parametrize(("target", "expected"), [(0.0, 0.0), (20.0, 20.0), (100.0, 57.0)])
def test_a_speed_down_never_asks_for_more_than_the_measured_airspeed(target: float, expected: float) -> None:
    """A speed-down target above the airspeed sped the tunnel up after a deploy (review: 71 m/s and a
    257 mm tip with the stopper deployed); the request is the lower of the target and the airspeed."""
    sup = Supervisor({"sensors": ["a"], "speed_down": {"target_airspeed_m_s": target}})
    sup.step(0.0, laser_m=[0.0], airspeed_m_s=57.0)
    out = sup.step(0.001, laser_m=[0.0], manual_deploy=True)
    assert out.speed_down and out.speed_request_m_s == expected
