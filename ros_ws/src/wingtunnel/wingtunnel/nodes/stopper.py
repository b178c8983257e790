"""stopper node (first version): deploy the flutter stopper on a displacement limit or on request.

Subscribes ``/wing/laser/<sensor>``; serves ``/stopper/deploy`` (std_srvs/Trigger, manual deploy); publishes
``/stopper/command`` (latched: ``stopper_deploy`` 0.0 at start, 1.0 on deploy), ``/tunnel/speed_request`` on
deploy, ``/safety/state`` (10 Hz) and ``/diagnostics`` (1 Hz). The decision is
:class:`wingtunnel.safety.logic.StopperLogic`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wingtunnel.config.schema import Field
from wingtunnel.msgs import topics as tp
from wingtunnel.nodes import messages as mk
from wingtunnel.nodes.models import laser_names
from wingtunnel.nodes.subscriber_gate import GATE_FIELDS, SubscriberGate
from wingtunnel.nodes.timing import LoopTimer
from wingtunnel.safety.logic import DeployDecision, StopperLogic, StopperLogicConfig
from wingtunnel.safety.schema import validate_safety_config
from wingtunnel.transport.port import Node

__all__ = ["NODE_NAME", "PARAMETERS", "StopperNode", "StopperPorts", "effective_displacement", "setup"]

NODE_NAME = "stopper"

PARAMETERS: tuple[Field, ...] = (
    Field("sensors", "list", [], item=str, doc="laser sensors subscribed (empty: every laser of the model)"),
    Field("model", str, "wing-baseline", doc="model whose lasers are used when sensors is empty"),
    Field("model_overrides", dict, {}, doc="model overrides"),
    Field(
        "monitored_sensors",
        "list",
        [],
        item=str,
        doc="sensors the stopper watches, every trigger (v1: the limit only) (empty: all)",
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
    Field(
        "logic",
        str,
        "supervisor",
        choices=("supervisor", "v1"),
        doc="supervisor: the safety package's Supervisor (every trigger); v1: the first version, "
        "displacement limit and manual only (safety/logic.py, kept to replay bags recorded with it)",
    ),
    Field("safety", dict, {}, doc="supervisor: configuration overrides (safety schema keys)"),
    Field("tick_period_s", float, 0.001, gt=0, le=1, doc="supervisor: watchdog tick period"),
    Field("state_period_s", float, 0.1, gt=0, le=60),
    Field("diagnostics_period_s", float, 1.0, gt=0, le=60),
    *GATE_FIELDS,
)


def effective_displacement(params: Mapping[str, Any]) -> tuple[float, int]:
    """Displacement limit [m] and persistence [samples] the stopper applies for its parameters (either
    logic): ``safety.displacement`` overrides, else ``displacement_limit_m`` / ``persistence_samples``, else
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
    """The stopper node's wiring, the same for both logics (v1 here, supervisor in
    :mod:`wingtunnel.nodes.stopper_supervisor`): the publishers of ``/stopper/command`` (latched),
    ``/tunnel/speed_request``, ``/safety/state`` and ``/diagnostics``, the input subscriptions and the
    ``/stopper/deploy`` and ``/stopper/reset`` services; :meth:`start` serves them and publishes
    ``stopper_deploy`` 0.0."""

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

    def subscribe(self, topic: str, cb: Any) -> None:
        spec = tp.topic_spec(topic)
        self.node.create_subscription(spec.typename, topic, cb, spec.qos)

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


class StopperNode:
    def __init__(self, node: Node, params: dict[str, Any]) -> None:
        self.node = node
        self.p = params
        limit, persist = effective_displacement(params)
        self.logic = StopperLogic(
            StopperLogicConfig(
                displacement_limit_m=limit,
                persistence_samples=persist,
                monitored_sensors=tuple(params["monitored_sensors"]),
                speed_down_target_m_s=params["speed_down_target_m_s"],
            )
        )

        self.ports = StopperPorts(node, params)
        self.counts = {"readings": 0, "invalid": 0, "published": 0}
        # only the monitored sensors are needed (fewer subscriptions, less CPU on a real-time host)
        sensors = (
            list(params["monitored_sensors"])
            or list(params["sensors"])
            or laser_names(params["model"], params["model_overrides"])
        )
        for sensor in sensors:
            self.ports.subscribe(tp.laser_topic(sensor), self._make_cb(sensor))
        self.ports.start(self._on_trigger, self._on_reset)
        self.loop = LoopTimer(round(params["state_period_s"] * 1e9))
        self._diag_every = max(1, round(params["diagnostics_period_s"] / params["state_period_s"]))
        self._tick = 0
        self.timer = node.create_timer(params["state_period_s"], self._on_timer)

    def _make_cb(self, sensor: str) -> Any:
        def cb(msg: Any) -> None:
            d = self.logic.on_range(
                mk.stamp_ns(msg.header), sensor, float(msg.range), float(msg.min_range), float(msg.max_range)
            )
            if d is not None:
                self._deploy(d)

        return cb

    def _on_trigger(self, request: Any, response: Any) -> Any:
        d = self.logic.manual(self.node.now_ns())
        if d is not None:
            self._deploy(d)
            response.success = True
            response.message = "stopper deploy commanded"
        else:
            response.success = False
            response.message = "stopper already deployed"
        return response

    def _on_reset(self, request: Any, response: Any) -> Any:
        response.success = False
        response.message = "the v1 stopper logic has no reset (latched); use logic: supervisor"
        return response

    def _deploy(self, d: DeployDecision) -> None:
        now = self.node.now_ns()
        self.ports.command(now, True)
        self.ports.speed_request(now, self.p["speed_down_target_m_s"])
        self.counts["published"] += 2
        self.node.log("warn", f"stopper deploy: {d.cause} {d.sensor} {d.value_m:.4g}")
        self._publish_state(now)

    def _publish_state(self, now: int) -> None:
        d = self.logic.decision
        values: dict[str, object] = {
            "state": "deployed" if d else "armed",
            "cause": d.cause if d else "",
            "sensor": d.sensor if d else "",
            "deploy_t_s": d.t_ns * 1e-9 if d else "",
        }
        self.ports.state(now, values, 1 if d else 0, ("deployed: " + d.cause) if d else "armed")

    def _on_timer(self) -> None:
        now = self.node.now_ns()
        if not self.ports.periodic_open(now):
            return
        self.loop.begin(now)
        self._publish_state(now)
        self._tick += 1
        if self._tick % self._diag_every == 0:
            self.ports.diagnostics(now, self.summary())
        self.loop.end(self.node.now_ns())

    def summary(self) -> dict[str, Any]:
        d = self.logic.decision
        out: dict[str, Any] = {
            "readings": self.logic.readings,
            "invalid_readings": self.logic.invalid_readings,
            "deployed": d is not None,
            "cause": d.cause if d else None,
            "deploy_t_ns": d.t_ns if d else None,
        }
        out.update(self.loop.summary())
        return out

    def close(self) -> dict[str, Any]:
        self.timer.cancel()
        return self.ports.close_summary(self.summary())


def setup(node: Node, params: dict[str, Any]) -> Any:
    if params["logic"] == "supervisor":
        from wingtunnel.nodes.stopper_supervisor import SupervisorStopperNode

        return SupervisorStopperNode(node, params)
    return StopperNode(node, params)
