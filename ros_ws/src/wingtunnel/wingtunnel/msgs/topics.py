"""The topic table of a wingtunnel session: every ROS name, its message type, QoS, nominal rate and publisher.

Nodes, the bag recorder, the README table and the DDS backend all read this module; nobody spells a topic
name or type anywhere else. Laser topics are one per sensor (``/wing/laser/<sensor>``, one
``sensor_msgs/msg/Range`` each); use :func:`laser_topic` and :func:`topic_spec` for them.

Conventions (see ``docs/runtime.md`` for the node side):

- ``/wing/command`` JointState, names ``piezo_inboard, piezo_outboard, flap`` (positions V, V, rad); its
  ``header.stamp`` is the sample time of the measurement the command was computed from (latency = receive
  time - stamp).
- ``/wing/actuators`` JointState, the values applied by the plant (after slew/rate/limit), same names.
- ``/tunnel/airspeed`` and ``/tunnel/speed_request`` TwistStamped, ``twist.linear.x`` in m/s.
- ``/tunnel/gust`` JointState, name ``gust_aoa`` (rad).
- ``/stopper/command`` JointState latched (transient local, depth 1), name ``stopper_deploy``, 1.0 / 0.0.
- ``/stopper/state`` JointState, name ``stopper_position`` (fraction 0 stowed .. 1 deployed).
- ``/safety/state`` DiagnosticArray (one status: state machine state and cause in key/values).
- ``/wing/true_state`` JointState, names = the model's state names (plant truth for analysis).
- ``/diagnostics`` DiagnosticArray: loop rate, jitter, deadline misses, counts (every node).
- ``/clock`` rosgraph_msgs/Clock, published by the time master (plant_sim) on simulated time.
- service ``/stopper/deploy`` std_srvs/srv/Trigger (manual deploy).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from wingtunnel.transport.port import LATCHED_QOS, QoS

__all__ = [
    "CLOCK_QOS",
    "COMMAND_NAMES",
    "SERVICES",
    "SUBSCRIBES",
    "TOPICS",
    "ServiceSpec",
    "TopicSpec",
    "all_topics",
    "laser_topic",
    "lossless_qos",
    "qos_as_rosbag2",
    "subscribed_topics",
    "topic_spec",
    "topics_markdown",
]

COMMAND_NAMES: tuple[str, ...] = ("piezo_inboard", "piezo_outboard", "flap")
"""JointState names of ``/wing/command`` and ``/wing/actuators`` (positions in V, V, rad)."""

STREAM_QOS = QoS(depth=10, reliability="reliable", durability="volatile")
"""High-rate streams: reliable keep-last 10 (loopback; never blocks the writer for long)."""

CLOCK_QOS = QoS(depth=1, reliability="best_effort", durability="volatile")
"""As rclcpp::ClockQoS: best effort, keep last 1."""

EVENT_QOS = QoS(depth=10, reliability="reliable", durability="volatile")


@dataclass(frozen=True)
class TopicSpec:
    """One row of the topic table.

    Attributes
    ----------
    name
        ROS topic name (``/wing/command``); a ``{sensor}`` placeholder for per-sensor topics.
    typename
        Message type (``sensor_msgs/msg/JointState``).
    qos
        QoS profile used by publisher and subscribers.
    rate_hz
        Nominal publication rate; 0.0 for event-driven topics.
    publisher
        Node that publishes it (``plant_sim``, ``controller``, ``stopper``, ``*`` = every node).
    doc
        One line for the README table.
    """

    name: str
    typename: str
    qos: QoS
    rate_hz: float
    publisher: str
    doc: str = ""


@dataclass(frozen=True)
class ServiceSpec:
    """One service of the session."""

    name: str
    srv_typename: str
    server: str
    doc: str = ""


LASER_PATTERN = "/wing/laser/{sensor}"

TOPICS: dict[str, TopicSpec] = {t.name: t for t in (
    TopicSpec(LASER_PATTERN, "sensor_msgs/msg/Range", STREAM_QOS, 1000.0, "plant_sim",
              "laser displacement of one sensor, range in m; out of range per REP 117 (-inf/+inf)"),
    TopicSpec("/wing/command", "sensor_msgs/msg/JointState", STREAM_QOS, 500.0, "controller",
              "actuator command piezo_inboard [V], piezo_outboard [V], flap [rad]; stamp = sample time"),
    TopicSpec("/wing/actuators", "sensor_msgs/msg/JointState", STREAM_QOS, 200.0, "plant_sim",
              "applied actuator values after slew/rate limits, same names as /wing/command"),
    TopicSpec("/wing/true_state", "sensor_msgs/msg/JointState", STREAM_QOS, 200.0, "plant_sim",
              "plant truth, names = model state names"),
    TopicSpec("/tunnel/airspeed", "geometry_msgs/msg/TwistStamped", STREAM_QOS, 100.0, "plant_sim",
              "measured tunnel airspeed, twist.linear.x [m/s]"),
    TopicSpec("/tunnel/speed_request", "geometry_msgs/msg/TwistStamped", EVENT_QOS, 0.0, "stopper",
              "requested target airspeed, twist.linear.x [m/s] (speed-down on flutter)"),
    TopicSpec("/tunnel/gust", "sensor_msgs/msg/JointState", STREAM_QOS, 200.0, "plant_sim",
              "gust angle of attack gust_aoa [rad]"),
    TopicSpec("/stopper/command", "sensor_msgs/msg/JointState", LATCHED_QOS, 0.0, "stopper",
              "latched deploy command stopper_deploy 1.0/0.0"),
    TopicSpec("/stopper/state", "sensor_msgs/msg/JointState", STREAM_QOS, 100.0, "plant_sim",
              "stopper mass position stopper_position, fraction 0 (stowed) .. 1 (deployed)"),
    TopicSpec("/safety/state", "diagnostic_msgs/msg/DiagnosticArray", EVENT_QOS, 10.0, "stopper",
              "safety state machine state and cause"),
    TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", EVENT_QOS, 1.0, "*",
              "loop rate, period jitter, deadline misses, message counts and rejects"),
    TopicSpec("/clock", "rosgraph_msgs/msg/Clock", CLOCK_QOS, 1000.0, "plant_sim",
              "simulated time (sessions on simulated time only)"),
)}

SERVICES: dict[str, ServiceSpec] = {s.name: s for s in (
    ServiceSpec("/stopper/deploy", "std_srvs/srv/Trigger", "stopper", "manual stopper deploy"),
    ServiceSpec("/stopper/reset", "std_srvs/srv/Trigger", "stopper",
                "reset a latched deploy (refused while a trigger condition holds)"),
)}


SUBSCRIBES: dict[str, tuple[str, ...]] = {
    "plant_sim": ("/wing/command", "/stopper/command", "/tunnel/speed_request"),
    "controller": ("lasers", "/tunnel/airspeed", "/stopper/state"),
    "stopper": ("monitored_lasers", "/tunnel/airspeed", "/wing/command", "/diagnostics", "/stopper/state"),
    "recorder": ("all",),
}
"""What each process of a session subscribes to (``lasers``: every laser topic; ``monitored_lasers``: the
stopper's monitored sensors; ``all``: every topic). The DDS floor of ``wingtunnel bench`` and the plant's
wait for its subscribers read it; ``tests/bench/test_dds_floor.py`` checks it against the nodes' own
subscriptions."""


def subscribed_topics(node: str, sensors: tuple[str, ...] | list[str],
                      monitored: tuple[str, ...] | list[str]) -> list[str]:
    """Concrete topics :data:`SUBSCRIBES` names for ``node`` (``/clock`` aside)."""
    out: list[str] = []
    for item in SUBSCRIBES[node]:
        if item == "all":
            out.extend(s.name for s in all_topics(tuple(sensors)) if s.name != "/clock")
        elif item == "lasers":
            out.extend(laser_topic(s) for s in sensors)
        elif item == "monitored_lasers":
            out.extend(laser_topic(s) for s in monitored)
        else:
            out.append(item)
    return out


def laser_topic(sensor: str) -> str:
    """ROS topic name of laser ``sensor`` (model output ``laser_<sensor>``), e.g. ``/wing/laser/tip_le``."""
    if not sensor or "/" in sensor:
        raise ValueError(f"bad laser sensor name {sensor!r}")
    return LASER_PATTERN.format(sensor=sensor)


def topic_spec(name: str) -> TopicSpec:
    """The table row of topic ``name`` (laser topics resolve to the per-sensor row)."""
    spec = TOPICS.get(name)
    if spec is not None:
        return spec
    prefix = LASER_PATTERN.split("{", 1)[0]
    if name.startswith(prefix) and "/" not in name[len(prefix):] and len(name) > len(prefix):
        base = TOPICS[LASER_PATTERN]
        return TopicSpec(name, base.typename, base.qos, base.rate_hz, base.publisher, base.doc)
    raise KeyError(f"topic {name!r} is not in the wingtunnel topic table")


def all_topics(sensors: tuple[str, ...] | list[str]) -> list[TopicSpec]:
    """Every concrete topic of a session with the given laser sensors (laser rows expanded)."""
    out = [topic_spec(laser_topic(s)) for s in sensors]
    out.extend(t for n, t in TOPICS.items() if n != LASER_PATTERN)
    return out


LOSSLESS_DEPTH = 1000
"""Depth a keep-all reader announces (its history is keep-all; the depth is informational)."""

def lossless_qos(spec: TopicSpec) -> QoS:
    """The QoS of a reader that must see every sample of ``spec`` (the bag recorder, the live bridge):
    the topic's own QoS with keep-all history. History is local to the reader and takes no part in QoS
    matching, so such a reader matches every writer of the topic; it buffers through a stall of its
    process (a keep-last-10 reader at 1 kHz loses what arrives 10 ms after it stops taking)."""
    return dataclasses.replace(spec.qos, history="keep_all", depth=LOSSLESS_DEPTH)


def qos_as_rosbag2(qos: QoS) -> dict[str, Any]:
    """``qos`` as one entry of rosbag2's ``offered_qos_profiles`` (metadata.yaml v9 / MCAP channel metadata).

    Version 9 writes the rmw policies as strings (rosbag2_storage qos.cpp, ``version >= 9``): history
    ``keep_last``/``keep_all``, reliability ``reliable``/``best_effort``, durability
    ``volatile``/``transient_local``, liveliness ``automatic``; durations ``{sec, nsec}``, here rmw's
    "infinite" (the values a Cyclone endpoint with no deadline/lifespan/lease offers).
    ``wingtunnel.bags.metadata`` has its own encoder; both follow the same rosbag2 source.
    """
    infinite = {"sec": 9223372036, "nsec": 854775807}
    return {
        "history": qos.history,
        "depth": qos.depth,
        "reliability": qos.reliability,
        "durability": qos.durability,
        "deadline": dict(infinite),
        "lifespan": dict(infinite),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(infinite),
        "avoid_ros_namespace_conventions": False,
    }


def _qos_text(qos: QoS) -> str:
    hist = f"keep last {qos.depth}" if qos.history == "keep_last" else "keep all"
    return f"{qos.reliability.replace('_', ' ')}, {qos.durability.replace('_', ' ')}, {hist}"


def topics_markdown() -> str:
    """The topic and service table as Markdown (for the README)."""
    rows = ["| topic | type | QoS | rate | publisher | content |", "|---|---|---|---|---|---|"]
    for t in TOPICS.values():
        rate = f"{t.rate_hz:g} Hz" if t.rate_hz else "on event"
        pub = "every node" if t.publisher == "*" else t.publisher
        rows.append(f"| `{t.name}` | `{t.typename}` | {_qos_text(t.qos)} | {rate} | {pub} | {t.doc} |")
    for s in SERVICES.values():
        rows.append(f"| `{s.name}` (service) | `{s.srv_typename}` | services default | on call | {s.server} "
                    f"| {s.doc} |")
    return "\n".join(rows) + "\n"
