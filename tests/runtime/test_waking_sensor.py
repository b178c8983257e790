"""The sensor that wakes the controller and the stopper (``nodes.models.waking_sensor``) is the one the
plant publishes last in each sample set: checked against the plant node's own publishing, observed inproc
(where a subscriber's callback runs at the publish), for the wing's default lasers and a reordered list."""

from __future__ import annotations

from typing import Any

import pytest

from wingtunnel.config.session import node_parameters, validate_session
from wingtunnel.nodes import plant_sim
from wingtunnel.nodes.models import published_lasers, waking_sensor
from wingtunnel.transport.inproc import InprocBackend


def _publish_order(sensors: list[str] | None) -> tuple[list[list[str]], dict[str, Any]]:
    """The laser topics of each sample instant in the order the plant node published them."""
    cfg: dict[str, Any] = {"duration_s": 0.01, "controller": {"enabled": False}, "bag": {"enabled": False}}
    if sensors is not None:
        cfg["sensors"] = [{"name": s} for s in sensors]
    params = node_parameters(validate_session(cfg))
    params["controller"]["sensors"] = [x["name"] for x in params["plant_sim"]["lasers"]] or params["stopper"][
        "sensors"]  # as run_session hands them to an LQG controller
    be = InprocBackend()
    node = be.create_node(plant_sim.NODE_NAME, parameters=params["plant_sim"])
    plant_sim.setup(node, node.declare_parameters(plant_sim.PARAMETERS))
    seen: dict[int, list[str]] = {}
    probe = be.create_node("probe")
    for name in ("tip_le", "tip_te", "mid_le", "mid_te"):
        def cb(msg: Any, name: str = name) -> None:
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            seen.setdefault(stamp, []).append(name)
        probe.create_subscription("sensor_msgs/msg/Range", f"/wing/laser/{name}", cb)
    be.spin(5_000_000)
    return list(seen.values()), params


@pytest.mark.parametrize("order", [None, ["mid_te", "tip_te", "mid_le", "tip_le"]])
def test_the_waking_sensor_is_published_last_of_each_set(order: list[str] | None) -> None:
    sets, params = _publish_order(order)
    assert len(sets) >= 4
    published = sets[0]
    assert all(s == published for s in sets)  # the same order every sample
    for name in ("controller", "stopper"):
        assert published_lasers(params[name]) == published
    monitored = params["stopper"]["monitored_sensors"] or published
    for used in (published, list(monitored), ["tip_le", "tip_te"], ["mid_le", "tip_le", "mid_te"]):
        w = waking_sensor(used, published_lasers(params["stopper"]))
        assert w == [s for s in published if s in used][-1]
    assert waking_sensor(["tip_le"], published) is None  # one sensor: it wakes anyway
    assert waking_sensor(["tip_le", "nowhere"], published) is None  # not published by this plant
