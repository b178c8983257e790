"""The controller's sample trigger (wall-clock sessions): once the loop is re-phased, a period's command goes
out as soon as every sensor's sample of the period's instant is in, and the period's deadline computes it
only when they are not. Run inproc with a phase offset, as a dds session sets it: on simulated time the
samples arrive at their own instant, so the sample-to-command latency is exactly the time the command waited
after its samples."""

from __future__ import annotations

import itertools
from typing import Any

import pytest
import toy
from sessions import toy_session

from wingtunnel.config.session import node_parameters
from wingtunnel.nodes import controller, plant_sim
from wingtunnel.transport.inproc import InprocBackend

V_TEST = toy.flutter_speed(toy.make_model()) + 1.0
OFFSET_S = 5e-4  # the deadline: half a 500 Hz period after the samples (a dds session's default is 100 us)


def _run(sample_trigger: bool, *, fault: tuple[int, int] | None = None,
         end_ns: int = 1_000_000_000) -> tuple[dict[str, Any], list[int]]:
    be = InprocBackend()
    params = node_parameters(toy_session(V_TEST, duration_s=1.0, stopper=False))
    params["controller"].update(phase_offset_s=OFFSET_S, phase_samples=100, sample_trigger=sample_trigger)
    nodes: dict[str, Any] = {}
    for name, mod in (("plant_sim", plant_sim), ("controller", controller)):
        node = be.create_node(mod.NODE_NAME, parameters=params[name])
        nodes[name] = mod.setup(node, node.declare_parameters(mod.PARAMETERS))
    stamps: list[int] = []

    def on_command(msg: Any) -> None:
        stamps.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))

    be.create_node("probe").create_subscription("sensor_msgs/msg/JointState", "/wing/command", on_command)
    if fault is None:
        be.spin(end_ns)
    else:  # tip_le -> NaN (rejected by the controller) from fault[0] to fault[1]
        laser = nodes["plant_sim"].sim.lasers[0]
        be.spin(fault[0])
        laser.set_fault(True)
        be.spin(fault[1])
        laser.set_fault(False)
        be.spin(1_000_000_000)
    return nodes["controller"].summary(), stamps


def test_each_command_goes_out_when_its_samples_are_in_and_uses_the_same_samples() -> None:
    on, stamps_on = _run(True)
    off, stamps_off = _run(False)
    # re-phased after 200 arrivals (2 sensors, 0.1 s); from then on every period's samples were in at once
    assert on["deadline_commands"] == 0
    assert on["triggered_commands"] == pytest.approx(450, abs=3)
    assert on["latency_p99_us"] == 0.0  # the command went out at its samples' instant
    # without the trigger each command waits for the deadline, the offset after its samples
    assert off["triggered_commands"] == off["deadline_commands"] == 0
    assert off["latency_p99_us"] == pytest.approx(OFFSET_S * 1e6, abs=1.0)
    # the same samples in both: one command per period, stamped with its own period's instant
    late = [s for s in stamps_on if 200_000_000 < s < 1_000_000_000]  # (at 1 s only the trigger's is out)
    assert late == [s for s in stamps_off if 200_000_000 < s < 1_000_000_000]
    assert len(late) == 399 and len(set(late)) == len(late)
    assert {b - a for a, b in itertools.pairwise(late)} == {2_000_000}


def test_deadline_commands_after_the_plant_stopped_are_not_counted_as_late_samples() -> None:
    # the plant's run is 1 s: from then on every period's command comes from its deadline, with no sample
    s, _ = _run(True, end_ns=1_200_000_000)
    assert s["triggered_commands"] == pytest.approx(450, abs=3)
    assert s["deadline_commands"] <= 2  # the periods just after the last sample, not the 100 without any
    assert s["commands"] >= 590  # the loop went on: 0.2 s more at 500 Hz


def test_the_printed_summary_gives_the_share_of_commands_sent_on_their_samples() -> None:
    from wingtunnel.cli.session import _trigger_text

    assert _trigger_text({"commands_on_samples": 0, "commands_at_deadline": 0}) == ""  # simulated time
    text = _trigger_text({"commands_on_samples": 997, "commands_at_deadline": 3})
    assert text == ", 99.7 % of commands sent on their samples (3 at the deadline)"


def test_a_period_whose_samples_are_missing_gets_its_command_at_its_deadline() -> None:
    s, stamps = _run(True, fault=(500_000_000, 540_000_000))
    assert s["rejects.tip_le"] == 40
    # 40 ms without a valid tip_le sample: 20 periods whose command the deadline sent
    assert s["deadline_commands"] == pytest.approx(20, abs=1)
    assert s["triggered_commands"] + s["deadline_commands"] == pytest.approx(450, abs=3)
    late = [t for t in stamps if t > 200_000_000]
    assert len(late) == len(set(late)) == pytest.approx(400, abs=2)  # still one command per period
