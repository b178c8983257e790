"""Two identical inproc sessions record identical bags; NaN/invalid readings are rejected and counted;
manual deploy through the Trigger service; the recorded stamps follow the simulated clock."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import toy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sessions import toy_session

from wingtunnel.msgs.typestore import msg_class
from wingtunnel.nodes import controller, plant_sim, stopper
from wingtunnel.nodes import messages as mk
from wingtunnel.nodes.session_run import run_session
from wingtunnel.transport.inproc import InprocBackend

V_TEST = toy.flutter_speed(toy.make_model()) + 1.0


def _messages(bag: Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_same_inproc_session_twice_gives_identical_bags(tmp_path: Path) -> None:
    runs = []
    for i in range(2):
        s = run_session(toy_session(V_TEST, duration_s=1.0, bag_dir=str(tmp_path / f"run{i}")), "inproc")
        runs.append(_messages(Path(s["bag"])))
    a, b = runs
    assert len(a) > 1000
    assert a == b
    topics = {t for t, _, _ in a}
    assert {"/wing/laser/tip_le", "/wing/command", "/wing/true_state", "/clock", "/diagnostics"} <= topics
    other = run_session(
        toy_session(V_TEST, duration_s=1.0, seed=2, bag_dir=str(tmp_path / "seed2")), "inproc"
    )
    assert _messages(Path(other["bag"])) != a


def _inproc_nodes() -> tuple[InprocBackend, object, object, object]:
    be = InprocBackend()
    cfg = toy_session(V_TEST, duration_s=2.0)
    from wingtunnel.config.session import node_parameters

    params = node_parameters(cfg)
    objs = []
    for name, mod in (("plant_sim", plant_sim), ("controller", controller), ("stopper", stopper)):
        node = be.create_node(mod.NODE_NAME, parameters=params[name])
        objs.append(mod.setup(node, node.declare_parameters(mod.PARAMETERS)))
    return be, objs[0], objs[1], objs[2]


def test_controller_rejects_nan_and_out_of_range_readings_and_keeps_control() -> None:
    be, plant, ctl, stop = _inproc_nodes()
    be.spin(500_000_000)
    laser = plant.sim.lasers[0]
    laser.set_fault(True)  # tip_le -> NaN for 40 ms: 40 readings at 1 kHz
    be.spin(540_000_000)
    laser.set_fault(False)
    be.spin(1_000_000_000)
    keep = laser.max_range_m
    laser.max_range_m = laser.min_range_m + 1e-6  # everything beyond range: +inf (REP 117) for 20 ms
    be.spin(1_020_000_000)
    laser.max_range_m = keep
    be.spin(2_000_000_000)
    s = ctl.summary()
    assert s["rejects.tip_le"] == 60
    assert s["rejects.tip_te"] == 0
    assert s["received"] == 2 * 2000
    assert plant.sim.tip_max_abs_m < 0.01
    summary = stop.summary()
    # the supervisor skips a 40 ms NaN burst (< the 50 ms invalid timeout) but takes out-of-range (+inf)
    # as beyond the limit, whatever the range: it deploys 3 samples (its persistence) into the +inf run
    kinds = [(e["kind"], e["cause"]) for e in stop.sup.event_dicts()]
    assert ("trigger", "sensor_invalid") not in kinds
    assert summary["cause"] == "displacement_limit"
    assert summary["deploy_t_ns"] == pytest.approx(1_003_000_000, abs=1_000_000)


def test_manual_deploy_through_trigger_service() -> None:
    be, plant, ctl, stop = _inproc_nodes()
    be.spin(300_000_000)
    req = msg_class("std_srvs/srv/Trigger_Request")(structure_needs_at_least_one_member=0)
    resp = be.call_service("/stopper/deploy", req)
    assert resp.success
    be.spin(500_000_000)
    assert plant.stopper_command_s == pytest.approx(0.3)
    assert plant.sim.stopper_position == pytest.approx(1.0)  # 100 ms travel done
    assert ctl.stopper_deployed and ctl.schedule_updates >= 2
    again = be.call_service("/stopper/deploy", req)
    assert not again.success
    assert stop.summary()["cause"] == "manual"
    assert math.isfinite(plant.summary()["max_tip_displacement_m"])


def test_a_late_plant_tick_delivers_every_sample_stamped_at_its_instant() -> None:
    """A wall-clock plant whose timer runs late (a missed deadline) publishes every laser sample it passed,
    each stamped with its own sample instant; before the fix it published one sample per tick, stamped with
    the tick time, and the skipped samples were lost (the safety monitor saw gaps)."""
    be = InprocBackend()
    cfg = toy_session(V_TEST, duration_s=2.0, controller=False)
    from wingtunnel.config.session import node_parameters

    params = node_parameters(cfg)["plant_sim"]
    node = be.create_node(plant_sim.NODE_NAME, parameters=params)
    plant = plant_sim.setup(node, node.declare_parameters(plant_sim.PARAMETERS))
    stamps: list[int] = []

    class Stamps:  # the first laser's publisher: notes each sample's stamp
        def publish(self, m: Any) -> None:
            stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)

    _, frame, ls, var = plant._laser_out[0]
    plant._laser_out[0] = (Stamps(), frame, ls, var)
    for t_ms in (1, 2, 6, 7, 7.4, 8):  # tick at 6 ms is 3 periods late; 7.4 ms: early, no sample instant
        be._now = round(t_ms * 1e6)
        plant._on_timer()
    assert stamps == [k * 1_000_000 for k in range(1, 9)]
    assert plant.sim.t_ns == 8_000_000 and plant.counts["sim_lag_steps"] == 0


def test_reset_service_is_refused_while_a_condition_holds_and_retracts_when_accepted() -> None:
    """Issue 6 item 2: the deploy is latched until an explicit reset (/stopper/reset, std_srvs/Trigger),
    refused while the deploy is in progress or a trigger condition holds; an accepted reset retracts."""
    be, plant, _, stop = _inproc_nodes()
    req = msg_class("std_srvs/srv/Trigger_Request")(structure_needs_at_least_one_member=0)
    be.spin(300_000_000)
    assert be.call_service("/stopper/deploy", req).success
    busy = be.call_service("/stopper/reset", req)  # the mass is still travelling
    assert not busy.success and "deploy in progress" in busy.message
    be.spin(600_000_000)
    assert plant.sim.stopper_position == pytest.approx(1.0)
    # a condition that holds: the tip laser reads NaN for longer than the invalid timeout
    plant.sim.lasers[0].set_fault(True)
    be.spin(700_000_000)
    held = be.call_service("/stopper/reset", req)
    assert not held.success and "sensor_invalid" in held.message
    plant.sim.lasers[0].set_fault(False)
    be.spin(800_000_000)
    ok = be.call_service("/stopper/reset", req)
    assert ok.success, ok.message
    be.spin(1_000_000_000)
    assert stop.sup.state == "armed" and plant.sim.stopper_position == pytest.approx(0.0)  # retracted
    assert not be.call_service("/stopper/reset", req).success  # nothing to reset


def test_a_command_gap_still_open_at_the_end_of_the_run_is_reported() -> None:
    """The plant's command_gap_max_ms counts a dropout that lasts to the end of the run (before, only gaps
    closed by a later command were measured: a controller that died for good showed its last 2 ms gap)."""
    be, plant, ctl, _ = _inproc_nodes()
    be.spin(500_000_000)
    ctl.timer.cancel()  # the controller stops commanding at 0.5 s and never comes back
    be.spin(2_000_000_000)
    s = plant.summary()
    assert plant.finished and s["command_dropouts"] == 1
    assert s["command_gap_max_ms"] == pytest.approx(1500.0, abs=5.0)


def test_a_first_command_before_the_subscribers_matched_does_not_start_the_run() -> None:
    """The plant starts its simulation on the first command, but not before every subscriber of its topics
    has matched (``wait_for_subscribers``): a command that came first started the run without a late
    recorder, which lost the first 68 laser samples (a fresh-clone CI run and the Jazzy matrix)."""
    be = InprocBackend()
    cfg = toy_session(V_TEST, duration_s=2.0, controller=False)
    from wingtunnel.config.session import node_parameters
    from wingtunnel.msgs import topics as tp

    params = node_parameters(cfg)["plant_sim"]
    params.update(wait_for_command_s=5.0, wait_for_subscribers={tp.laser_topic("tip_le"): 1})
    node = be.create_node(plant_sim.NODE_NAME, parameters=params)
    plant = plant_sim.setup(node, node.declare_parameters(plant_sim.PARAMETERS))
    cmd = be.create_node("controller").create_publisher("sensor_msgs/msg/JointState", "/wing/command")
    cmd.publish(mk.joint_state(0, ("piezo_inboard",), (0.0,)))  # the first command, before any subscriber
    be.spin(300_000_000)
    assert plant.t_start_ns is None and plant.counts["commands"] == 1  # still holding
    got: list[Any] = []
    late = be.create_node("recorder")  # the late subscriber
    spec = tp.topic_spec(tp.laser_topic("tip_le"))
    late.create_subscription(spec.typename, spec.name, got.append, spec.qos)
    be.spin(600_000_000)
    assert plant.t_start_ns is not None and plant.t_start_ns >= 300_000_000
    assert len(got) == plant._laser_pubs[0].published > 0  # the late subscriber has every sample


def test_an_outsiders_commands_do_not_feed_the_stopper_controller_watchdog() -> None:
    """Commands the plant rejects (joint ``a``, which the model does not have) used to feed the stopper's
    controller watchdog: with an outsider publishing them at 100 Hz, a controller that stopped for good never
    timed out (found by the two-namespace test, nineteenth session). The stopper now counts a command only if
    the plant would apply it (``nodes.commands``), and deploys within the watchdog's timeout."""
    be, plant, ctl, stop = _inproc_nodes()
    outsider = be.create_node("outsider")
    pub = outsider.create_publisher("sensor_msgs/msg/JointState", "/wing/command")
    outsider.create_timer(0.01, lambda: pub.publish(mk.joint_state(outsider.now_ns(), ["a"], [1.0])))
    be.spin(500_000_000)
    assert not stop.summary()["deployed"]
    ctl.timer.cancel()  # the controller stops at 0.5 s; the outsider goes on
    be.spin(800_000_000)
    s = stop.close()
    assert s["deployed"] and s["cause"] == "controller_timeout", s["events"]
    timeout_s = stop.sup.controller_watchdog.timeout_ns * 1e-9
    assert 0.5 + timeout_s <= s["deploy_t_ns"] * 1e-9 <= 0.5 + timeout_s + 0.01
    assert s["commands_rejected"] >= 70 and plant.counts["commands_rejected"] >= 70  # both rejected them
    assert s["commands_received"] == ctl.commands  # every controller command, none of the outsider's


def test_lasers_that_never_deliver_in_a_run_deploy_on_sensor_timeout() -> None:
    """The stopper's watchdog tick used to start with the first laser reading: lasers that never delivered
    left the supervisor unstepped, so no trigger of any kind could fire (found in review: a wing above
    flutter diverged unchecked). The plant's first airspeed (its run has started) now starts it too."""
    be, plant, _, stop = _inproc_nodes()
    class Dead:  # a laser publisher that never delivers
        def publish(self, msg: Any) -> None:
            pass

    plant._laser_out = [(Dead(), *rest) for _, *rest in plant._laser_out]  # dead from the start
    be.spin(1_000_000_000)
    s = stop.close()
    assert stop.readings == 0
    assert s["deployed"] and s["cause"] == "sensor_timeout", s["events"]
    sw = stop.sup.sensor_watchdog
    window_s = (sw.grace_ns + sw.timeout_ns) * 1e-9
    assert window_s <= s["deploy_t_ns"] * 1e-9 <= window_s + 0.01  # grace + timeout after the run's start


def _fault_only_nodes() -> tuple[InprocBackend, Any, Any]:
    """The toy session below flutter with the sensor watchdog's reaction ``fault`` (speed-down, no deploy)."""
    be = InprocBackend()
    cfg = toy_session(V_TEST - 3.0, duration_s=3.0, gust_rms_rad=0.001)
    from wingtunnel.config.session import node_parameters

    params = node_parameters(cfg)
    params["stopper"]["safety"] = {"sensor_watchdog": {"reaction": "fault"}}
    objs = []
    for name, mod in (("plant_sim", plant_sim), ("controller", controller), ("stopper", stopper)):
        node = be.create_node(mod.NODE_NAME, parameters=params[name])
        objs.append(mod.setup(node, node.declare_parameters(mod.PARAMETERS)))
    be.spin(300_000_000)
    plant, stop = objs[0], objs[2]
    plant.sim.lasers[0].set_fault(True)  # NaN for 200 ms: sensor_invalid -> fault (speed-down only)
    be.spin(500_000_000)
    plant.sim.lasers[0].set_fault(False)
    be.spin(600_000_000)
    assert stop.sup.state == "fault" and not stop.sup.deploy and plant.counts["speed_requests"] == 1
    return be, plant, stop


def test_a_deploy_after_a_fault_only_reaction_is_supervised_and_cannot_be_reset_mid_travel() -> None:
    """A deploy commanded in the fault state used to leave the state at fault: no deploying/deployed events,
    no stopper timeout, and a reset was accepted while the mass travelled (it went back; review)."""
    be, plant, stop = _fault_only_nodes()
    req = msg_class("std_srvs/srv/Trigger_Request")(structure_needs_at_least_one_member=0)
    assert be.call_service("/stopper/deploy", req).success
    be.spin(620_000_000)
    assert 0.0 < plant.sim.stopper_position < 1.0  # travelling
    busy = be.call_service("/stopper/reset", req)
    assert not busy.success and "deploy in progress" in busy.message
    be.spin(900_000_000)
    assert plant.sim.stopper_position == pytest.approx(1.0)
    kinds = [(e["kind"], e["cause"]) for e in stop.sup.event_dicts() if e["kind"].startswith("deploy")]
    assert kinds == [("deploy", "manual"), ("deploying", "manual"), ("deployed", "manual")], kinds
    assert stop.sup.cause == "manual" and stop.sup.machine.fault_cause == "sensor_invalid"
    assert dict(stop.sup.status_values())["fault_cause"] == "sensor_invalid"


def test_an_accepted_reset_after_a_fault_only_speed_down_rearms_the_speed_down() -> None:
    """After a fault's speed-down and an accepted reset, the next deploy did not ask the tunnel to slow down
    (the node's sent-flag was cleared only when a deploy was retracted; review)."""
    be, plant, _ = _fault_only_nodes()
    req = msg_class("std_srvs/srv/Trigger_Request")(structure_needs_at_least_one_member=0)
    ok = be.call_service("/stopper/reset", req)
    assert ok.success, ok.message
    be.spin(800_000_000)
    assert be.call_service("/stopper/deploy", req).success
    be.spin(1_000_000_000)
    assert plant.counts["speed_requests"] == 2


def _growing_tip(sup: Any, fs_hz: float, onset_s: float = 22.0) -> float | None:
    """Feed a 7 Hz, 1 mm oscillation that starts growing at 2 1/s at ``onset_s``, sampled at ``fs_hz``;
    the deploy time after the onset (growth), or ``None``."""
    rng = np.random.default_rng(1)
    for k in range(1, int((onset_s + 3.0) * fs_hz)):
        t = k / fs_hz
        a = 1e-3 * (math.exp(2.0 * (t - onset_s)) if t > onset_s else 1.0)
        x = a * math.sin(2 * math.pi * 7.0 * t) + 1e-5 * rng.standard_normal()
        out = sup.step(t, laser_m=[x], laser_t_s=[t], command=True)
        if out.deploy:
            assert out.cause == "growth"
            return t - onset_s
    return None


@pytest.mark.parametrize("period_ms", [1, 5, 10])
def test_the_stoppers_supervisor_takes_the_plants_laser_rate_and_stopper_travel(period_ms: int) -> None:
    """The stopper's supervisor kept its 1 kHz default whatever the plant's sensor_period_ns: at 100 Hz
    every sample looked like a gap and the growth trigger never updated (review; the 10 ms case never
    deployed). Its deploy timeout ignored the session's stopper travel_time_s (a 0.6 s stopper faulted on
    stopper_timeout at 0.5 s)."""
    from wingtunnel.config.session import node_parameters

    cfg = toy_session(V_TEST)
    cfg["plant"]["sensor_period_ns"] = period_ms * 1_000_000
    cfg["stopper"].update(travel_time_s=0.6, monitored_sensors=["tip_le"])
    params = node_parameters(cfg)["stopper"]
    params["safety"] = {"displacement": {"enabled": False}, "sensor_watchdog": {"enabled": False},
                        "growth": {"band_min_hz": 3.3, "band_max_hz": 13.2}}
    node = InprocBackend().create_node(stopper.NODE_NAME, parameters=params)
    st = stopper.setup(node, node.declare_parameters(stopper.PARAMETERS))
    assert st.sup.sample_rate_hz == pytest.approx(1000.0 / period_ms)
    machine = st.sup.machine
    assert machine.travel_ns == 600_000_000 and machine.deploy_timeout_ns == 3_000_000_000
    late = _growing_tip(st.sup, 1000.0 / period_ms)
    assert late is not None and 0.0 < late < 1.5, late


def test_the_controller_reports_itself_unhealthy_while_no_valid_sample_arrives() -> None:
    """The controller's /diagnostics level was always OK, so the stopper's airspeed trigger ("the controller
    not OK") could never see a controller without valid input (review). With every laser invalid for
    longer than sample_timeout_s the controller says ERROR at once, and OK again once samples are back."""
    be, plant, ctl, stop = _inproc_nodes()
    levels: list[tuple[int, int]] = []
    spec_node = be.create_node("listener")
    spec_node.create_subscription(
        "diagnostic_msgs/msg/DiagnosticArray", "/diagnostics",
        lambda m: levels.extend((spec_node.now_ns(), int(st.level)) for st in m.status
                                if st.hardware_id == "controller"))
    be.spin(500_000_000)
    assert levels and all(lv == 0 for _, lv in levels)
    for laser in plant.sim.lasers:
        laser.set_fault(True)  # NaN from 0.5 s: every sample rejected
    seen_unhealthy: list[bool] = []
    for k in range(1, 301):
        be.spin(500_000_000 + k * 1_000_000)
        seen_unhealthy.append(stop.sup.controller_healthy is False)
    for laser in plant.sim.lasers:
        laser.set_fault(False)
    be.spin(1_000_000_000)
    errors = [t for t, lv in levels if lv == 2]
    timeout_ns = round(ctl.p["sample_timeout_s"] * 1e9)
    assert errors and 500_000_000 + timeout_ns < errors[0] <= 500_000_000 + timeout_ns + 5_000_000
    assert any(seen_unhealthy)  # the stopper's supervisor took it in
    assert levels[-1][1] == 0 and levels[-1][0] < 900_000_000  # healthy again soon after the samples are back
