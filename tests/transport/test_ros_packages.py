"""The ament_python packages under ros_ws/src: manifests, entry points, launch and parameter YAML.

Static checks everywhere; a real ``colcon build`` + ``ros2 run`` where ROS 2 and colcon exist.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from wingtunnel.config.schema import validate
from wingtunnel.transport import rclpy_available
from wingtunnel.transport.params import load_ros_params
from wingtunnel.transport.runner import load_node_module

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "ros_ws" / "src"
NODE_PKGS = {"plant_sim_node": "plant_sim", "controller_node": "controller", "stopper_node": "stopper"}
PARAMS = SRC / "wingtunnel_bringup" / "config" / "session.param.yaml"


def _manifest(pkg: str) -> ET.Element:
    return ET.parse(SRC / pkg / "package.xml").getroot()


@pytest.mark.parametrize("pkg", [*NODE_PKGS, "wingtunnel_bringup"])
def test_package_xml_format3_ament_python(pkg: str) -> None:
    root = _manifest(pkg)
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.findtext("export/build_type") == "ament_python"
    assert (SRC / pkg / "resource" / pkg).is_file()
    cfg = (SRC / pkg / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in cfg and f"install_scripts=$base/lib/{pkg}" in cfg
    setup = (SRC / pkg / "setup.py").read_text()
    assert "share/ament_index/resource_index/packages" in setup and '"share/" + package_name' in setup


@pytest.mark.parametrize("pkg", list(NODE_PKGS))
def test_node_package_depends_on_rclpy_and_the_messages_it_uses(pkg: str) -> None:
    deps = {e.text for e in _manifest(pkg).findall("exec_depend")}
    assert "rclpy" in deps
    # message packages of every topic the node module touches, found in its source text
    from wingtunnel.msgs.topics import SERVICES, TOPICS
    src = Path(load_node_module(NODE_PKGS[pkg]).__file__ or "").read_text()
    used = {spec.typename.split("/")[0] for spec in TOPICS.values()
            if spec.publisher == NODE_PKGS[pkg] or f'"{spec.name}"' in src}
    used |= {"diagnostic_msgs"}  # /diagnostics from every node
    if pkg == "stopper_node":
        used |= {s.srv_typename.split("/")[0] for s in SERVICES.values()}
    missing = used - deps
    assert not missing, f"{pkg}/package.xml lacks exec_depend {sorted(missing)}"


@pytest.mark.parametrize("pkg", list(NODE_PKGS))
def test_console_entry_point_calls_the_runner(pkg: str) -> None:
    setup = ast.parse((SRC / pkg / "setup.py").read_text())
    text = ast.unparse(setup)
    assert "{package_name} = {package_name}.main:main" in text or f"{pkg} = {pkg}.main:main" in text
    main = (SRC / pkg / pkg / "main.py").read_text()
    assert f'main_for("{NODE_PKGS[pkg]}", backend="rclpy")' in main


@pytest.mark.parametrize("node", list(NODE_PKGS.values()))
def test_bringup_parameters_validate_against_node_schemas(node: str) -> None:
    params = load_ros_params(PARAMS, node)
    assert params, f"no {node} section in {PARAMS.name}"
    validate(params, load_node_module(node).PARAMETERS, node)  # raises ConfigError on a bad key/value


# launch-only keys of the bringup YAML: the launch has no session start timeout (the plant waits longer for
# the controller's design) and no recorder whose matching the plant would wait for
_LAUNCH_ONLY = {"plant_sim": {"wait_for_command_s", "wait_for_subscribers"}, "controller": set(),
                "stopper": set()}


def _leaves(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out.update(_leaves(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


@pytest.mark.parametrize("node", list(NODE_PKGS.values()))
def test_bringup_parameters_equal_the_default_session(node: str) -> None:
    """`ros2 launch wingtunnel_bringup session.launch.py` runs the same session as `wingtunnel session`: every
    parameter in force on the launched node (the bringup YAML over the node's schema defaults) equals the one
    the default session gives that node on a wall-clock backend (a 10x smaller gust there was a bug; so were
    the launched stopper watching all four lasers, the controller designing another airspeed grid and the
    plant's suppression window starting at t = 0)."""
    from wingtunnel.config.session import load_session, node_parameters
    from wingtunnel.nodes.models import laser_names
    from wingtunnel.nodes.session_run import wall_clock_parameters

    cfg = load_session()
    params = node_parameters(cfg, laser_names(cfg["model"], cfg["model_overrides"]))
    wall_clock_parameters(cfg, params)
    module = load_node_module(node)
    expected = _leaves(validate(params[node], module.PARAMETERS, node))
    launched = _leaves(validate(load_ros_params(PARAMS, node), module.PARAMETERS, node))
    for key in sorted(set(expected) | set(launched)):
        if key.split(".")[0] in _LAUNCH_ONLY[node]:
            continue
        value, want = launched.get(key, "<absent>"), expected.get(key, "<absent>")
        same = value == pytest.approx(want) if isinstance(value, float) else value == want
        assert same, f"{node}.{key}: bringup {value!r} != session {want!r}"


def test_launch_file_starts_the_three_nodes_with_the_yaml() -> None:
    text = (SRC / "wingtunnel_bringup" / "launch" / "session.launch.py").read_text()
    tree = ast.parse(text)
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)
    for pkg, name in NODE_PKGS.items():
        assert f'("{pkg}", "{name}")' in text
    assert "session.param.yaml" in text and "launch_ros.actions import Node" in text


@pytest.mark.rclpy
@pytest.mark.slow
@pytest.mark.skipif(not rclpy_available() or shutil.which("colcon") is None or shutil.which("ros2") is None,
                    reason="needs a sourced ROS 2 Jazzy with colcon")
def test_colcon_build_and_ros2_run(tmp_path: Path, domain_id: int) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    argv = ["colcon", "build", "--base-paths", str(SRC), "--build-base", str(tmp_path / "build"),
            "--install-base", str(tmp_path / "install")]
    res = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for pkg in [*NODE_PKGS, "wingtunnel_bringup"]:
        assert (tmp_path / "install" / pkg / "share" / pkg / "package.xml").is_file()
    assert not (tmp_path / "install" / "wingtunnel").exists()  # core package is COLCON_IGNOREd
    assert (tmp_path / "install" / "wingtunnel_bringup" / "share" / "wingtunnel_bringup" / "launch"
            / "session.launch.py").is_file()
    # the core package (and its dependencies) must be importable by the Python the entry scripts use; on a
    # ROS machine it is pip-installed there; here we lend it this interpreter's site-packages
    core = str(SRC / "wingtunnel")
    env["PYTHONPATH"] = os.pathsep.join([core, sysconfig.get_paths()["purelib"], env.get("PYTHONPATH", "")])
    setup = tmp_path / "install" / "local_setup.bash"
    cmd = f". {setup} && ros2 run stopper_node stopper_node --duration-s 2 --json"
    run = subprocess.run(["bash", "-c", cmd], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-3000:]
    assert '"backend": "rclpy"' in run.stdout
