"""Issue 16, item 3: ROS parameter services on nodes that are not rclpy nodes.

* inproc (the port, no DDS): every node schema's parameters in force are listed, got, described, and a set is
  refused with its reason; ``list_parameters``' prefixes/depth rule on the plant's nested parameters.
* dds, on the wire: our own client in another participant reads a running dds stopper's parameters.
* where ROS 2 is sourced: the real ``ros2 param list/get/describe/set`` against a dds node, and the list
  compared with an rclpy node declaring the same parameters (rclpy's own list rule as the reference).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from wingtunnel.config.schema import validate
from wingtunnel.config.session import load_session, node_parameters
from wingtunnel.msgs.convert import make
from wingtunnel.nodes import controller, plant_sim, stopper
from wingtunnel.nodes.session_run import model_sensor_names
from wingtunnel.transport.inproc import InprocBackend
from wingtunnel.transport.param_services import serve_parameters
from wingtunnel.transport.params import NOT_A_ROS_VALUE, flatten, ros_parameter_value

MODULES = (plant_sim, controller, stopper)


def _params() -> dict[str, dict[str, Any]]:
    cfg = load_session(None)
    return node_parameters(cfg, model_sensor_names(cfg))


def _value(v: Any) -> Any:
    kind = int(v.type)
    field = {
        1: "bool_value",
        2: "integer_value",
        3: "double_value",
        4: "string_value",
        6: "bool_array_value",
        7: "integer_array_value",
        8: "double_array_value",
        9: "string_array_value",
    }.get(kind)
    if field is None:
        return NOT_A_ROS_VALUE
    x = getattr(v, field)
    return x.tolist() if hasattr(x, "tolist") else (list(x) if isinstance(x, list | tuple) else x)


def _call(be: InprocBackend, node: str, srv: str, **kw: Any) -> Any:
    name = {
        "list_parameters": "ListParameters",
        "get_parameters": "GetParameters",
        "describe_parameters": "DescribeParameters",
        "set_parameters": "SetParameters",
        "get_parameter_types": "GetParameterTypes",
    }[srv]
    return be.call_service(f"/{node}/{srv}", make(f"rcl_interfaces/srv/{name}_Request", **kw))


@pytest.mark.parametrize("mod", MODULES, ids=lambda m: m.NODE_NAME)
def test_inproc_services_serve_the_parameters_in_force(mod) -> None:
    be = InprocBackend()
    node = be.create_node(mod.NODE_NAME)
    values = validate(_params()[mod.NODE_NAME], mod.PARAMETERS, mod.NODE_NAME)
    serve_parameters(node, mod.PARAMETERS, values)
    flat = flatten(values)
    names = list(_call(be, mod.NODE_NAME, "list_parameters", prefixes=[], depth=0).result.names)
    assert sorted(names) == sorted(flat)
    got = _call(be, mod.NODE_NAME, "get_parameters", names=names).values
    for n, v in zip(names, got, strict=True):
        want = ros_parameter_value(flat[n])
        assert _value(v) == want or (want is NOT_A_ROS_VALUE and _value(v) is NOT_A_ROS_VALUE), n
    d = _call(be, mod.NODE_NAME, "describe_parameters", names=names[:3]).descriptors
    assert [x.name for x in d] == names[:3] and all(x.read_only for x in d)
    field = next(f for f in mod.PARAMETERS if f.name == names[0])
    assert d[0].description == field.doc and d[0].additional_constraints == field.range_text()
    res = _call(
        be,
        mod.NODE_NAME,
        "set_parameters",
        parameters=[
            make(
                "rcl_interfaces/msg/Parameter", name=names[0], value=make("rcl_interfaces/msg/ParameterValue")
            )
        ],
    )
    assert not res.results[0].successful and "read-only while the node runs" in res.results[0].reason
    unknown = _call(be, mod.NODE_NAME, "get_parameter_types", names=["no_such"])
    assert list(unknown.types) == [0]


def test_list_rule_on_nested_parameters() -> None:
    be = InprocBackend()
    node = be.create_node("plant_sim")
    values = validate(_params()["plant_sim"], plant_sim.PARAMETERS, "plant_sim")
    serve_parameters(node, plant_sim.PARAMETERS, values)
    top = _call(be, "plant_sim", "list_parameters", prefixes=[], depth=1).result
    assert "dt_ns" in top.names and not any("." in n for n in top.names) and list(top.prefixes) == []
    air = _call(be, "plant_sim", "list_parameters", prefixes=["airspeed"], depth=0).result
    # rclpy's rule (rclpy/parameter_service.py): dotted names under "airspeed.", and undotted names that
    # merely start with "airspeed" (airspeed_step_m_s) too
    want = [
        n for n in flatten(values) if n.startswith("airspeed.") or ("." not in n and n.startswith("airspeed"))
    ]
    assert sorted(air.names) == sorted(want) and "airspeed_step_m_s" in want
    assert list(air.prefixes) == ["airspeed"]


@pytest.mark.dds
def test_dds_node_parameters_read_on_the_wire(domain_id: int, tmp_path: Path) -> None:
    from wingtunnel.transport.dds import DdsBackend

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "wingtunnel.transport.runner",
            "stopper",
            "--backend",
            "dds",
            "--domain-id",
            str(domain_id),
            "--duration-s",
            "60",
            "-p",
            "persistence_samples=7",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    be = DdsBackend(domain_id=domain_id)
    try:
        node = be.create_node("param_reader")
        cli = node.create_client("rcl_interfaces/srv/GetParameters", "/stopper/get_parameters")
        end = time.monotonic() + 60
        while not cli.service_is_ready() and time.monotonic() < end:
            be.spin_for(0.05)
        assert cli.service_is_ready()
        replies: list[Any] = []
        cli.call_async(
            make(
                "rcl_interfaces/srv/GetParameters_Request",
                names=["persistence_samples", "logic", "displacement_limit_m"],
            ),
            replies.append,
        )
        while not replies and time.monotonic() < end:
            be.spin_for(0.05)
        assert replies
        assert [_value(v) for v in replies[0].values] == [7, "supervisor", NOT_A_ROS_VALUE]
    finally:
        be.shutdown()
        proc.terminate()
        proc.wait(timeout=30)


def _ros2(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["ros2", *args, "--no-daemon", "--spin-time", "3"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )


@pytest.mark.rclpy
@pytest.mark.skipif(shutil.which("ros2") is None, reason="ros2 CLI not on PATH (no ROS 2 Jazzy sourced)")
def test_ros2_param_against_a_dds_node_as_against_an_rclpy_node(domain_id: int, tmp_path: Path) -> None:
    from wingtunnel.transport.cyclone_config import dds_environment, loopback_config

    env = {**os.environ, **dds_environment(loopback_config(), domain_id, path=tmp_path / "cyclone.xml")}
    procs = []
    try:
        for backend, name in (("dds", "stopper"), ("rclpy", "stopper_ros")):
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "wingtunnel.transport.runner",
                        "stopper",
                        "--backend",
                        backend,
                        "--domain-id",
                        str(domain_id),
                        "--duration-s",
                        "90",
                        "--name",
                        name,
                    ],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        time.sleep(5)
        ours = _ros2("param", "list", "/stopper", env=env)
        ref = _ros2("param", "list", "/stopper_ros", env=env)
        assert ours.returncode == 0, ours.stderr
        internal = {"use_sim_time", "start_type_description_service"}
        ref_names = [ln.strip() for ln in ref.stdout.splitlines() if ln.strip() not in internal]
        assert [ln.strip() for ln in ours.stdout.splitlines()] == ref_names
        get = _ros2("param", "get", "/stopper", "logic", env=env)
        assert "supervisor" in get.stdout, get.stdout + get.stderr
        desc = _ros2("param", "describe", "/stopper", "logic", env=env)
        assert "Read only: true" in desc.stdout
        st = _ros2("param", "set", "/stopper", "logic", "supervisor", env=env)
        assert "read-only while the node runs" in st.stdout + st.stderr
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=30)
