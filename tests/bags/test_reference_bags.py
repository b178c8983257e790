"""Replay tests of stopper deployment on the reference bags of tests/data (made by make_reference_bags.py).

Each bag is a recorded inproc session; ``<name>.expected.json`` holds the deploy decisions the stopper took in
that session. A change of the safety logic that moves, adds or removes a deploy event fails here with a diff
of the events (expected vs replayed). If the change is intended, re-make the bags:
``.venv/bin/python tests/data/make_reference_bags.py``.
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path

import pytest
import yaml
from bag_synth import JAZZY
from rosbags.highlevel import AnyReader

from wingtunnel.bags.replay import Event, replay_bag

DATA = Path(__file__).resolve().parents[1] / "data"
CASES = sorted(DATA.glob("*.expected.json"))
DECISIONS = ("deploy", "retract")


def _events(items: list[dict]) -> list[Event]:
    return [Event(int(e["t_ns"]), e["node"], e["kind"], e["cause"]) for e in items]


def _diff(expected: list[Event], got: list[Event]) -> str:
    lines = difflib.unified_diff([e.line() for e in expected], [e.line() for e in got],
                                 "expected (reference bag)", "replayed (current code)", lineterm="")
    return "\n".join(lines)


def test_reference_bags_exist() -> None:
    names = {p.name.removesuffix(".expected.json") for p in CASES}
    assert names == {"flutter_onset_controller_off", "gusts_subcritical", "controller_failure"}


@pytest.mark.parametrize("case", CASES, ids=lambda p: p.name.removesuffix(".expected.json"))
def test_reference_bag_is_a_valid_rosbag2_bag(case: Path) -> None:
    bag = case.with_name(case.name.removesuffix(".expected.json"))
    size = sum(p.stat().st_size for p in bag.iterdir())
    assert size < 600_000  # well under 1 MB
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
        assert reader.duration - 1 == meta["duration"]["nanoseconds"]
    listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {t: n for t, n in listed.items() if n} == counts
    assert sum(counts.values()) == meta["message_count"]


@pytest.mark.parametrize("case", CASES, ids=lambda p: p.name.removesuffix(".expected.json"))
def test_replayed_deploy_decisions_match_reference(case: Path) -> None:
    expected = json.loads(case.read_text())
    bag = case.with_name(case.name.removesuffix(".expected.json"))
    want = _events(expected["deploy_events"])
    res = replay_bag(bag, ["stopper"])
    recorded = [e for e in res.recorded_events if e.kind in DECISIONS]
    replayed = [e for e in res.replayed_events if e.kind in DECISIONS]
    assert recorded == want, f"the bag no longer holds its expected.json decisions:\n{_diff(want, recorded)}"
    if replayed != want:
        pytest.fail(f"{bag.name}: deploy decisions moved\n{_diff(want, replayed)}", pytrace=False)


def test_diff_is_readable() -> None:
    a = [Event(832_000_000, "stopper", "deploy", "displacement_limit")]
    b = [Event(835_000_000, "stopper", "deploy", "displacement_limit")]
    text = _diff(a, b)
    assert "-t=0.832000 s  stopper    deploy             displacement_limit" in text
    assert "+t=0.835000 s  stopper    deploy             displacement_limit" in text


def test_moved_deploy_event_fails_against_reference() -> None:
    # what a safety-logic change looks like to the reference test: here the displacement persistence is
    # raised, so the flutter-onset deploy comes later than the reference says
    case = DATA / "flutter_onset_controller_off.expected.json"
    want = _events(json.loads(case.read_text())["deploy_events"])
    res = replay_bag(DATA / "flutter_onset_controller_off", ["stopper"],
                     param_overrides={"stopper": {"persistence_samples": 8}})
    replayed = [e for e in res.replayed_events if e.kind in DECISIONS]
    assert replayed != want
    text = _diff(want, replayed)
    assert f"-{want[0].line()}" in text and "+t=" in text


def test_waiving_the_baseline_ratio_at_start_catches_the_divergence_early() -> None:
    """The flutter-onset bag diverges from the start of the run: by default (the baseline ratio required
    from the start) only the displacement limit catches it; with ``growth.ratio_during_warmup: false`` the
    growth trigger deploys at a few mm, with the model's damping ratio (independent: the eigenvalues)."""
    import numpy as np

    from wingtunnel.nodes.models import load_node_model

    case = json.loads((DATA / "flutter_onset_controller_off.expected.json").read_text())
    assert [e["cause"] for e in case["deploy_events"]] == ["displacement_limit"]
    res = replay_bag(DATA / "flutter_onset_controller_off", ["stopper"],
                     param_overrides={"stopper": {"safety": {"growth": {"ratio_during_warmup": False}}}})
    deploy = next(e for e in res.replayed_events if e.kind == "deploy")
    assert deploy.cause == "growth" and deploy.t_ns < case["deploy_events"][0]["t_ns"] - 500_000_000
    # the damping the trigger saw against the model's least damped mode at 56 m/s (its eigenvalues): the
    # bag's tip lasers (read with rosbags) through a Supervisor with the same override
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from wingtunnel.safety.harness import model_safety_config
    from wingtunnel.safety.supervisor import Supervisor

    model = load_node_model("wing-baseline")
    cfg, _ = model_safety_config(model)
    cfg["growth"]["ratio_during_warmup"] = False
    sup = Supervisor({**cfg, "sensors": ["tip_le", "tip_te"]})
    with AnyReader([DATA / "flutter_onset_controller_off"],
                   default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic in ("/wing/laser/tip_le", "/wing/laser/tip_te")]
        for c, _, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            ts = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            sup.laser_sample(ts, c.topic.rsplit("/", 1)[1], m.range - 0.5 * (m.min_range + m.max_range),
                             stamp_s=ts)
            sup.step(ts)
    ev = next(e for e in sup.events if e.kind == "deploy")
    assert ev.cause == "growth" and ev.t_s == pytest.approx(deploy.t_ns * 1e-9, abs=2e-3)
    w = np.linalg.eigvals(model.state_space(56.0).A)
    lead = w[np.argmax(w.real)]
    zeta_model = -lead.real / abs(lead)
    zeta_seen = float(ev.detail.split("zeta ")[1].split()[0])
    assert zeta_seen == pytest.approx(zeta_model, abs=0.005)
    amplitude_m = float(ev.detail.split("amplitude ")[1].split()[0])
    assert amplitude_m < 0.01  # a few mm, against the 40 mm the default needed
