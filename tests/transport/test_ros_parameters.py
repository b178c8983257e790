"""Issue 16, item 1: every field of every node schema passes through ROS 2's parameter layer.

ROS parameters hold bool, int, float, str and homogeneous arrays; a session's values also include null (use
the default), empty lists, lists of dicts (lasers) and of lists (airspeed steps). ``ros_parameter_value`` maps
each to what ROS holds; the node parses list/dict fields given as YAML text back. The first tests run
everywhere (the mapping, then our own read-back rule); the last declares the default session's real
parameters on real rclpy nodes and compares the values in force with the inproc ones (skipped where rclpy
does not import).
"""

from __future__ import annotations

import os
from typing import Any

import pytest
import yaml

from wingtunnel.config.schema import Field, validate
from wingtunnel.config.session import load_session, node_parameters
from wingtunnel.nodes import controller, plant_sim, stopper
from wingtunnel.nodes.session_run import model_sensor_names
from wingtunnel.transport import rclpy_available
from wingtunnel.transport.params import (
    NOT_A_ROS_VALUE,
    flatten,
    parse_yaml_fields,
    resolve_parameters,
    ros_parameter_value,
    unflatten,
)

MODULES = (plant_sim, controller, stopper)
ROS_SCALARS = (bool, int, float, str)


def _session_params() -> dict[str, dict[str, Any]]:
    cfg = load_session(None)
    return node_parameters(cfg, model_sensor_names(cfg))


def _ros_holds(v: Any) -> bool:
    if isinstance(v, ROS_SCALARS):
        return True
    if isinstance(v, list):
        return not v or any(all(type(x) is t for x in v) for t in ROS_SCALARS)
    return False


@pytest.mark.parametrize("mod", MODULES, ids=lambda m: m.NODE_NAME)
def test_every_schema_value_maps_to_a_ros_value_and_back(mod) -> None:
    params = _session_params()[mod.NODE_NAME]
    awkward = dict(params)
    if mod is plant_sim:  # nested lists in a dict field and a list of dicts
        awkward["airspeed"] = {"kind": "steps", "steps": [[0.0, 20.0], [5, 40.5]]}
        awkward["lasers"] = [{"name": "tip_le", "noise_std_m": 2e-5}, {"name": "tip_te"}]
    for source in ({}, params, awkward):  # schema defaults, the default session's values, awkward ones
        inproc = validate(source, mod.PARAMETERS, mod.NODE_NAME)
        ros = {}
        for k, v in flatten(inproc).items():
            r = ros_parameter_value(v)
            if r is NOT_A_ROS_VALUE:
                assert v is None
                continue
            assert _ros_holds(r), (k, r)
            ros[k] = r
        back = resolve_parameters(
            mod.NODE_NAME, mod.PARAMETERS, None, parse_yaml_fields(mod.PARAMETERS, unflatten(ros))
        )
        assert back == inproc


def test_mapping_of_the_awkward_values() -> None:
    assert ros_parameter_value(None) is NOT_A_ROS_VALUE
    assert ros_parameter_value([]) == []
    assert ros_parameter_value([0, 2.5]) == [0.0, 2.5]
    assert yaml.safe_load(ros_parameter_value([[0.0, 20.0], [5.0, 40.0]])) == [[0.0, 20.0], [5.0, 40.0]]
    lasers = [{"name": "tip_le", "noise_std_m": 1e-5}]
    assert yaml.safe_load(ros_parameter_value(lasers)) == lasers


@pytest.mark.rclpy
@pytest.mark.skipif(not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy)")
def test_default_session_parameters_on_real_rclpy_nodes(domain_id: int, tmp_path) -> None:
    from wingtunnel.transport.cyclone_config import dds_environment, loopback_config
    from wingtunnel.transport.rclpy_backend import RclpyBackend

    env = dds_environment(loopback_config(), domain_id, path=tmp_path / "cyclone.xml")
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    be = RclpyBackend(domain_id=domain_id)
    try:
        params = _session_params()
        for mod in MODULES:
            node = be.create_node(mod.NODE_NAME, parameters=params[mod.NODE_NAME])
            got = node.declare_parameters(mod.PARAMETERS)
            assert got == validate(params[mod.NODE_NAME], mod.PARAMETERS, mod.NODE_NAME)
            # every value in force is a ROS parameter of the node (what `ros2 param get` reads)
            for k, v in flatten(got).items():
                r = ros_parameter_value(v)
                if r is NOT_A_ROS_VALUE:  # declared without a value: ros2 param get says "not set"
                    assert node.ros.get_parameter(k).type_ == node.ros.get_parameter(k).Type.NOT_SET
                    continue
                value = node.ros.get_parameter(k).value
                assert (
                    list(value) if isinstance(value, list | tuple) or hasattr(value, "tolist") else value
                ) == r, k
    finally:
        be.shutdown()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def test_values_given_as_text_read_exponents_as_a_session_file_does() -> None:
    """``replay --param``, the node runner's ``-p`` and list/dict parameters passed as ROS strings used plain
    ``yaml.safe_load``, which reads ``1e-3`` as the string ``'1e-3'`` (YAML 1.1); the session files' loader
    reads a float (review). ``-p`` with bad YAML was a traceback; now one line naming the key."""
    import argparse

    from wingtunnel.cli.replay import _param
    from wingtunnel.errors import WingtunnelError
    from wingtunnel.transport.runner import _parse_value

    assert yaml.safe_load("1e-3") == "1e-3"  # what the old path returned
    assert _param("stopper.displacement_limit_m=3e-2") == ("stopper", "displacement_limit_m", 0.03)
    assert _parse_value("airspeed.airspeed_m_s", "2.2e1") == 22.0
    fields = (Field("limits", "list", [1.0]), Field("table", "dict", None))
    out = parse_yaml_fields(fields, {"limits": "[1e-3, 2]", "table": "{a: 5e2}"})
    assert out == {"limits": [0.001, 2], "table": {"a": 500.0}}
    with pytest.raises(WingtunnelError, match=r"--param k: not a YAML value .*'\[1,'"):
        _parse_value("k", "[1,")
    with pytest.raises(argparse.ArgumentTypeError, match="not a YAML value"):
        _param("stopper.x=[1,")
