"""stopper node: its parameters and wiring; the decisions are the safety supervisor's
(:mod:`wingtunnel.nodes.stopper_supervisor`, :class:`wingtunnel.safety.supervisor.Supervisor`).

Subscribes the monitored ``/wing/laser/<sensor>`` topics and the supervisor's other inputs; serves
``/stopper/deploy`` and ``/stopper/reset`` (std_srvs/Trigger); publishes ``/stopper/command`` (latched:
``stopper_deploy`` 0.0 at start, 1.0 on deploy), ``/tunnel/speed_request`` on deploy, ``/safety/state``
and ``/diagnostics``. The first version's logic (displacement limit and manual only, ``logic: v1``) was
retired in issue 13: the stopper is one code path.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wingtunnel.config.schema import Field
from wingtunnel.msgs import topics as tp
from wingtunnel.nodes import messages as mk
from wingtunnel.nodes.plant_fields import SENSOR_PERIOD_NS, STOPPER_TRAVEL_TIME_S
from wingtunnel.nodes.subscriber_gate import GATE_FIELDS, SubscriberGate
from wingtunnel.safety.schema import validate_safety_config
from wingtunnel.transport.port import Node

__all__ = ["NODE_NAME", "PARAMETERS", "RETIRED_VALUES", "StopperPorts", "effective_displacement", "setup"]

NODE_NAME = "stopper"

RETIRED_VALUES: dict[str, dict[Any, Any]] = {"logic": {"v1": "supervisor"}}
"""Parameter values a bag may have recorded that the node no longer has -> what a replay uses instead."""


def _logic_check(v: Any) -> str | None:
    if v == "v1":
        return ("'v1' was retired: the stopper runs the safety supervisor only (a bag recorded with v1 "
                "replays through the supervisor)")
    return None if v == "supervisor" else "expected 'supervisor'"

PARAMETERS: tuple[Field, ...] = (
    Field("sensors", "list", [], item=str, doc="laser sensors subscribed (empty: every laser of the model)"),
    Field("model", str, "wing-baseline", doc="model whose lasers are used when sensors is empty"),
    Field("model_overrides", dict, {}, doc="model overrides"),
    Field(
        "monitored_sensors",
        "list",
        [],
        item=str,
        doc="sensors the stopper watches, with every trigger (empty: all)",
    ),
    Field(
        "displacement_limit_m",
        float,
        None,
        gt=0,
        le=1,
        nullable=True,
        doc="deploy when |displacement| exceeds this (null: the safety schema's displacement.limit_m)",
    ),
    Field(
        "persistence_samples",
        int,
        None,
        ge=1,
        le=100_000,
        nullable=True,
        doc="consecutive readings over the limit (null: the safety schema's "
        "displacement.persistence_samples)",
    ),
    Field("speed_down_target_m_s", float, 0.0, ge=0, le=200, doc="airspeed requested on deploy"),
    # the plant's (a session copies them): the supervisor's laser sample rate, its stopper travel time
    SENSOR_PERIOD_NS,
    STOPPER_TRAVEL_TIME_S,
    Field(
        "logic",
        str,
        "supervisor",
        check=_logic_check,
        doc="'supervisor' (the only one): the safety package's Supervisor, every trigger; the first version, "
        "v1, was retired",
    ),
    Field("safety", dict, {}, doc="supervisor: configuration overrides (safety schema keys)"),
    Field("tick_period_s", float, 0.001, gt=0, le=1, doc="supervisor: watchdog tick period"),
    Field("state_period_s", float, 0.1, gt=0, le=60),
    Field("diagnostics_period_s", float, 1.0, gt=0, le=60),
    *GATE_FIELDS,
)


def effective_displacement(params: Mapping[str, Any]) -> tuple[float, int]:
    """Displacement limit [m] and persistence [samples] the stopper applies for its parameters:
    ``safety.displacement`` overrides, else ``displacement_limit_m`` / ``persistence_samples``, else
    the safety schema's defaults. Also for parameter mappings read back from a bag (missing keys allowed)."""
    d = validate_safety_config({})["displacement"]
    safety = params.get("safety")
    over = safety.get("displacement", {}) if isinstance(safety, Mapping) else {}
    over = over if isinstance(over, Mapping) else {}
    limit = over.get("limit_m", params.get("displacement_limit_m"))
    persist = over.get("persistence_samples", params.get("persistence_samples"))
    return (
        float(d["limit_m"] if limit is None else limit),
        int(d["persistence_samples"] if persist is None else persist),
    )


class StopperPorts:
    """The stopper node's wiring (used by :mod:`wingtunnel.nodes.stopper_supervisor`): the publishers of
    ``/stopper/command`` (latched), ``/tunnel/speed_request``, ``/safety/state`` and ``/diagnostics``, the
    input subscriptions and the ``/stopper/deploy`` and ``/stopper/reset`` services; :meth:`start` serves
    them and publishes ``stopper_deploy`` 0.0."""

    TOPICS = ("/stopper/command", "/tunnel/speed_request", "/safety/state", "/diagnostics")

    def __init__(self, node: Node, params: Mapping[str, Any]) -> None:
        self.node = node
        self.pubs: dict[str, Any] = {}
        for topic in self.TOPICS:
            spec = tp.topic_spec(topic)
            self.pubs[topic] = node.create_publisher(spec.typename, topic, spec.qos)
        self.gate = SubscriberGate(node.name, self.pubs, params["wait_for_subscribers"], node.now_ns(),
                                   round(params["wait_for_subscribers_s"] * 1e9))

    def periodic_open(self, now: int) -> bool:
        """Whether the periodic ``/safety/state`` and ``/diagnostics`` may go out (``wait_for_subscribers``;
        the deploy command and the speed request are never held)."""
        return self.gate.opened or self.gate.is_open(now)

    def subscribe(self, topic: str, cb: Any, *, wake: bool = True) -> None:
        """Subscribe ``cb``; ``wake=False`` for an input read at the next supervisor step (the port's
        ``create_subscription``)."""
        spec = tp.topic_spec(topic)
        self.node.create_subscription(spec.typename, topic, cb, spec.qos, wake=wake)

    def start(self, on_trigger: Any, on_reset: Any) -> None:
        self.node.create_service("std_srvs/srv/Trigger", "/stopper/deploy", on_trigger)
        self.node.create_service("std_srvs/srv/Trigger", "/stopper/reset", on_reset)
        self.command(self.node.now_ns(), False)

    def command(self, now: int, deploy: bool) -> None:
        self.pubs["/stopper/command"].publish(
            mk.joint_state(now, ("stopper_deploy",), (1.0 if deploy else 0.0,))
        )

    def speed_request(self, now: int, airspeed_m_s: float) -> None:
        self.pubs["/tunnel/speed_request"].publish(mk.twist_stamped(now, airspeed_m_s))

    def state(self, now: int, values: dict[str, object], level: int, message: str) -> None:
        st = mk.diagnostic_status(
            f"{self.node.name}: safety", values, level=level, message=message, hardware_id="stopper"
        )
        self.pubs["/safety/state"].publish(mk.diagnostic_array(now, [st]))

    def diagnostics(self, now: int, summary: dict[str, Any]) -> None:
        st = mk.diagnostic_status(f"{self.node.name}: loop", summary, hardware_id="stopper")
        self.pubs["/diagnostics"].publish(mk.diagnostic_array(now, [st]))

    def close_summary(self, summary: dict[str, Any]) -> dict[str, Any]:
        """``summary`` with ``published_by_topic`` of the four publishers."""
        summary["published_by_topic"] = mk.published_counts(self.pubs)
        return summary


def setup(node: Node, params: dict[str, Any]) -> Any:
    from wingtunnel.nodes.stopper_supervisor import SupervisorStopperNode

    return SupervisorStopperNode(node, params)
