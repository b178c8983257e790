"""The DDS floor's bare processes write and take what the session's nodes write and take.

The floor (``wingtunnel.bench.dds_floor``) must mirror the nodes, or its CPU figure is not their floor: its
table of subscriptions is checked here against the subscriptions the real nodes make (on inproc, with the
default session's parameters), its writes against the topic table's publishers and the nodes' rates, and its
payloads against the sizes of the nodes' own messages. The lockstep bound of ``wingtunnel bench``
(``wingtunnel.bench.lockstep.messages_alone``: the session's messages built and handed out with no node logic)
is checked against what an inproc session of the same nodes publishes and delivers.
"""

from __future__ import annotations

from collections import Counter

from wingtunnel.bench.dds_floor import floor_plan
from wingtunnel.bench.lockstep import messages_alone
from wingtunnel.config.session import load_session, node_parameters
from wingtunnel.msgs import topics as tp
from wingtunnel.nodes.models import load_node_model
from wingtunnel.transport.inproc import InprocBackend
from wingtunnel.transport.runner import start_node


def _session() -> tuple[dict, list[str], list[str]]:
    cfg = load_session(None, {"backend": "inproc"})
    model = load_node_model(cfg["plant_sim"]["model"] if "plant_sim" in cfg else "wing-baseline", {})
    ss = model.state_space(57.0)
    sensors = [n[len("laser_"):] for n in ss.output_names if n.startswith("laser_")]
    return node_parameters(cfg, sensors), sensors, list(ss.state_names)


def test_floor_takes_what_each_node_subscribes_to() -> None:
    params, sensors, states = _session()
    params["controller"]["sensors"] = sensors
    be = InprocBackend()
    subscribed: dict[str, set[str]] = {}
    for name in ("plant_sim", "controller", "stopper"):
        node, _ = start_node(be, name, None, params[name])
        subscribed[name] = {s.topic for s in node._subs}
    tips = params["stopper"]["monitored_sensors"]
    plan = floor_plan(states, sensors, tips, 500.0, recorder=True)["roles"]
    for name, topics in subscribed.items():
        assert {t["topic"] for t in plan[name]["takes"]} == topics, name
    # the recorder takes every topic of the session (the simulated-time /clock aside)
    assert {t["topic"] for t in plan["recorder"]["takes"]} == {
        s.name for s in tp.all_topics(tuple(sensors)) if s.name != "/clock"}


def test_floor_writes_the_topic_table_at_the_nodes_rates_with_the_nodes_sizes() -> None:
    _, sensors, states = _session()
    plan = floor_plan(states, sensors, ["tip_le", "tip_te"], 1000.0, recorder=False)["roles"]
    assert "recorder" not in plan
    writes = {role: {w["topic"]: w for w in r["writes"]} for role, r in plan.items()}
    for spec in tp.all_topics(tuple(sensors)):
        if spec.name == "/clock":
            continue
        owners = [role for role, w in writes.items() if spec.name in w]
        expected = ["plant_sim", "controller", "stopper"] if spec.publisher == "*" else [spec.publisher]
        assert sorted(owners) == sorted(expected), spec.name
        rate = 1000.0 if spec.name == "/wing/command" else spec.rate_hz
        for role in owners:
            period = writes[role][spec.name]["period_ns"]
            assert period == (round(1e9 / rate) if rate else 0), spec.name
    # a laser sample is as long as rosbags serializes a Range of that sensor's frame (independent CDR)
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    Range, Header, Time = (ts.types[n] for n in ("sensor_msgs/msg/Range", "std_msgs/msg/Header",
                                                 "builtin_interfaces/msg/Time"))
    ref = ts.serialize_cdr(Range(Header(Time(1, 2), f"laser_{sensors[0]}"), 1, 0.001, 0.05, 0.15, 0.1, 1e-10),
                           "sensor_msgs/msg/Range")
    laser = bytes.fromhex(writes["plant_sim"][tp.laser_topic(sensors[0])]["payload"])
    assert len(laser) == len(ref) + (-len(ref) % 4)
    true_state = bytes.fromhex(writes["plant_sim"]["/wing/true_state"]["payload"])
    assert all(s.encode() in true_state for s in states)  # every state name, as the plant publishes them


def test_lockstep_bound_builds_and_hands_out_what_an_inproc_session_does() -> None:
    params, sensors, states = _session()
    params["controller"]["sensors"] = sensors
    be = InprocBackend()
    for name in ("plant_sim", "controller", "stopper"):
        start_node(be, name, None, params[name])
    readers = {name: len(t.subs) for name, t in be._topics.items()}  # the nodes' subscriptions per topic
    counter = be.create_node("counter")
    published: Counter[str] = Counter()
    for name, t in list(be._topics.items()):
        counter.create_subscription(t.typename, name, lambda _m, n=name: published.update([n]))
    be.spin(until_ns=2_000_000_000)
    bound = messages_alone(states, sensors, params["stopper"]["monitored_sensors"], 500.0, 2.0)
    periodic = {s.name for s in tp.all_topics(tuple(sensors)) if s.rate_hz > 0 and s.name != "/clock"}
    assert set(bound["messages"]) == periodic
    for topic in periodic:
        n = bound["messages"][topic]
        assert abs(n - published[topic]) <= 1, (topic, n, published[topic])  # the instants at the ends
        assert bound["deliveries"][topic] == n * readers.get(topic, 0), topic
    assert sum(published[t] for t in periodic) > 10000  # 2 s of lasers at 1 kHz, commands, the state topics
