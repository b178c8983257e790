"""Run one wingtunnel node in its own process on the dds or rclpy backend (or attach it to any backend).

Node modules (``wingtunnel.nodes.plant_sim``, ``.controller``, ``.stopper``) expose ``NODE_NAME``,
``PARAMETERS`` (a schema) and ``setup(node, params) -> logic`` (``logic.close() -> dict`` optional).

The one node runner: :func:`run_node` is what the ament entry points (:func:`main_for`) and ``wingtunnel
node`` (the ``wingtunnel session`` node processes, through :mod:`wingtunnel.nodes.process`) both run; a node
whose logic turns ``finished`` (the plant after ``duration_s`` of simulated time) ends its process.

Command line (also what the ament entry points use)::

    python -m wingtunnel.transport.runner plant_sim --backend dds --domain-id 57 \\
        --params-file session.param.yaml -p airspeed.airspeed_m_s=22.0 --duration-s 5 --json

dds options: ``--domain-id`` (default ``ROS_DOMAIN_ID`` or 0), ``--interface NAME`` / ``--peer ADDR``
(repeatable; default loopback ``lo`` + 127.0.0.1, or ``CYCLONEDDS_URI`` when set and no interface is
given), ``--use-sim-time``. SIGINT/SIGTERM stop the node cleanly; ``--json`` prints the node summary
(``logic.close()`` plus the backend timer statistics) as one JSON object on stdout; ``--ready-file PATH`` is
written once the node is set up (lets a parent process wait for readiness without parsing output).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import signal
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from wingtunnel.config.schema import yaml_value
from wingtunnel.errors import WingtunnelError
from wingtunnel.transport.params import load_ros_params

__all__ = ["NODE_MODULES", "load_node_module", "main", "main_for", "run_node", "start_node"]

NODE_MODULES: dict[str, str] = {
    "plant_sim": "wingtunnel.nodes.plant_sim",
    "controller": "wingtunnel.nodes.controller",
    "stopper": "wingtunnel.nodes.stopper",
}


def load_node_module(node: str | ModuleType) -> ModuleType:
    """The node module for ``plant_sim``/``controller``/``stopper``, a dotted module path, or a module."""
    if isinstance(node, ModuleType):
        return node
    return importlib.import_module(NODE_MODULES.get(node, node))


def start_node(backend: Any, node: str | ModuleType, parameters: Mapping[str, Any] | None = None,
               values: Mapping[str, Any] | None = None, node_name: str | None = None,
               namespace: str = "/") -> tuple[Any, Any]:
    """Create the node on ``backend``, declare its parameters, run its ``setup``; return ``(node, logic)``.

    ``parameters`` are overrides (parameter file / command line; they win), ``values`` the node code's
    defaults (e.g. from a session file).
    """
    mod = load_node_module(node)
    name = node_name or mod.NODE_NAME
    port_node = backend.create_node(name, namespace, parameters=parameters)
    params = port_node.declare_parameters(mod.PARAMETERS, values)
    logic = mod.setup(port_node, params)
    return port_node, logic


def _timer_stats(port_node: Any) -> dict[str, Any]:
    timers = getattr(port_node, "_timers", [])
    out = {}
    for i, t in enumerate(timers):
        st = getattr(t, "stats", None)
        if st is not None:
            out[f"timer{i}"] = st.as_dict()
    return out


def _spin(be: Any, logic: Any, duration_s: float | None, stopped: list[bool]) -> None:
    """Spin for ``duration_s`` of wall time (``None``: until stopped); a node logic object with a
    ``finished`` attribute (plant_sim after its simulated ``duration_s``) ends the run when it turns true."""
    end = None if duration_s is None else time.monotonic() + duration_s
    if stopped[0]:  # a signal arrived during setup
        return
    if not hasattr(logic, "finished"):
        if end is None:
            be.spin()
        else:
            be.spin_for(duration_s)
        return
    while not logic.finished and not stopped[0]:
        left = None if end is None else end - time.monotonic()
        if left is not None and left <= 0:
            break
        be.spin_for(0.1 if left is None else min(0.1, left))


def run_node(node: str | ModuleType, backend: str = "dds", parameters: Mapping[str, Any] | None = None,
             values: Mapping[str, Any] | None = None, duration_s: float | None = None,
             node_name: str | None = None, backend_options: Mapping[str, Any] | None = None,
             ready_file: str | Path | None = None, freeze_gc: bool = True, *,
             summary: str | Path | None = None, realtime_priority: int = 0,
             disable_gc: bool = False) -> dict[str, Any]:
    """Run one node until ``duration_s`` of wall time elapsed (``None``: until SIGINT/SIGTERM) or until its
    logic reports ``finished`` (plant_sim after its simulated ``duration_s``); return its summary.

    The summary is ``logic.close()`` (after a last ``logic.publish_diagnostics`` where the node has one) plus
    ``backend_timers``, ``backend`` and ``realtime`` (the scheduling obtained); it is also written as JSON to
    ``summary`` when given. ``realtime_priority`` > 0 asks for SCHED_FIFO before the backend starts its
    threads (they inherit it) and locks the memory after set-up
    (:func:`wingtunnel.nodes.realtime.make_realtime`, best effort). ``freeze_gc`` collects and freezes the
    garbage collector after set-up; ``disable_gc`` also disables it for the run (no collection pause in a
    control period; re-enabled on exit).
    """
    from wingtunnel.nodes.lifeline import die_with_parent
    from wingtunnel.nodes.realtime import lock_current_memory, make_realtime, minimal_timer_slack
    from wingtunnel.transport import create_backend

    die_with_parent()  # started by a session: stop (SIGTERM, a clean stop) when the session process dies
    minimal_timer_slack()  # before the backend starts its threads, which inherit it
    rt = make_realtime(realtime_priority)
    be = create_backend(backend, **dict(backend_options or {}))
    previous = {}
    stopped = [False]
    in_setup = [True]

    def _stop(signum: int, frame: Any) -> None:
        stopped[0] = True
        be.stop()
        if in_setup[0]:  # setup (e.g. a controller design) can take long: abort it
            raise SystemExit(128 + signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, _stop)
        except ValueError:  # not the main thread
            pass
    result: dict[str, Any] = {}
    logic: Any = None
    port_node: Any = None
    try:
        port_node, logic = start_node(be, node, parameters, values, node_name)
        in_setup[0] = False
        if rt != "none":
            lock_current_memory()  # after set-up: the loop's pages stay resident
        if freeze_gc or disable_gc:
            gc.collect()
            gc.freeze()
        if disable_gc:
            gc.disable()
        if ready_file is not None:
            Path(ready_file).write_text(str(time.time_ns()), encoding="utf-8")
        _spin(be, logic, duration_s, stopped)
    finally:
        if disable_gc:
            gc.enable()
        try:
            if logic is not None:
                publish = getattr(logic, "publish_diagnostics", None)
                if publish is not None:
                    publish(port_node.now_ns())
                out = logic.close() if hasattr(logic, "close") else None
                if isinstance(out, Mapping):
                    result.update(out)
                be.spin_for(0.05)  # the last messages leave
            if port_node is not None:
                result["backend_timers"] = _timer_stats(port_node)
            result["backend"] = be.name
            result["realtime"] = rt
        finally:
            if summary is not None and logic is not None:
                Path(summary).write_text(json.dumps(result, default=str), encoding="utf-8")
            be.shutdown()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return result


def _parse_value(key: str, text: str) -> Any:
    """``-p KEY=VALUE``'s value as YAML (as the parameter files are read); a syntax error is one line."""
    return yaml_value(text, f"--param {key}")


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Run one wingtunnel node in this process.")
    p.add_argument("node", help="plant_sim | controller | stopper | a module path")
    p.add_argument("--backend", choices=("dds", "rclpy"), default="dds")
    p.add_argument("--name", default=None, help="node name (default: the module's NODE_NAME)")
    p.add_argument("--params-file", action="append", default=[],
                   help="ROS 2 parameter YAML (<node>: ros__parameters: ...), repeatable")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter override (dotted key, YAML value), repeatable")
    p.add_argument("--duration-s", type=float, default=None)
    p.add_argument("--domain-id", type=int, default=None)
    p.add_argument("--interface", action="append", default=[], help="Cyclone network interface (dds)")
    p.add_argument("--peer", action="append", default=[], help="Cyclone unicast peer address (dds)")
    p.add_argument("--use-sim-time", action="store_true")
    p.add_argument("--spin-margin-us", type=float, default=0.0)
    p.add_argument("--ready-file", default=None)
    p.add_argument("--json", action="store_true", help="print the node summary as one JSON object")
    return p


def _backend_options(args: argparse.Namespace, ros_args: Sequence[str]) -> dict[str, Any]:
    opts: dict[str, Any] = {"domain_id": args.domain_id, "use_sim_time": args.use_sim_time}
    if args.backend == "dds":
        from wingtunnel.transport.cyclone_config import CycloneConfig
        if args.interface or args.peer:
            opts["config"] = CycloneConfig(interfaces=tuple(args.interface or ["lo"]),
                                           peers=tuple(args.peer or ["127.0.0.1"]))
        opts["spin_margin_us"] = args.spin_margin_us
    else:
        opts["args"] = [sys.argv[0], *ros_args]  # rcl skips argv[0] (the program name)
    return opts


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command-line entry; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:  # everything from --ros-args on belongs to rcl
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = build_parser(prog).parse_args(argv)
    try:
        mod = load_node_module(args.node)
        name = args.name or mod.NODE_NAME
        params: dict[str, Any] = {}
        from wingtunnel.transport.params import _deep_update, unflatten
        for f in args.params_file:
            _deep_update(params, load_ros_params(f, name))
        for item in args.param:
            key, sep, value = item.partition("=")
            if not sep:
                raise WingtunnelError(f"--param {item!r}: expected KEY=VALUE")
            _deep_update(params, unflatten({key: _parse_value(key, value)}))
        if "use_sim_time" in params:  # a ROS parameter of every node, a backend option here
            args.use_sim_time = bool(params.pop("use_sim_time")) or args.use_sim_time
        summary = run_node(mod, args.backend, parameters=params, duration_s=args.duration_s,
                           node_name=name, backend_options=_backend_options(args, ros_args),
                           ready_file=args.ready_file)
    except WingtunnelError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary, default=float))
    return 0


def main_for(node: str, backend: str = "rclpy") -> int:
    """Entry point of an ament package: ``<node> --backend <backend>`` plus the process's arguments."""
    argv = sys.argv[1:]
    if "--backend" not in argv:
        argv = ["--backend", backend, *argv]
    return main([node, *argv], prog=f"{node}_node")


if __name__ == "__main__":
    sys.exit(main())
