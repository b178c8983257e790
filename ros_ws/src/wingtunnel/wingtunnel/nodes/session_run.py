"""Run a whole session: plant_sim, controller and stopper (and the bag recorder) on one backend.

- **inproc**: every node in this process, lockstep on simulated time (deterministic, as fast as the
  computer allows). Creation order fixes the event order: recorder, plant_sim, controller, stopper, so at
  each instant the controller sees the laser samples the plant published at that instant.
- **dds** (and rclpy): one process per node (``wingtunnel node NAME --backend dds``) plus the recorder
  (``wingtunnel bag record``), on loopback with a session-private ``ROS_DOMAIN_ID``. The plant holds its
  simulation at t = 0 (publishing samples) until the first controller command arrives, so the run starts
  with the loop closed; it stops itself after ``duration_s`` of simulated time, then the session stops the
  other processes with SIGINT and collects their JSON summaries.

The summary (:func:`summarize`) is what ``wingtunnel session --json`` prints.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from wingtunnel.config.session import node_parameters
from wingtunnel.errors import ConfigError
from wingtunnel.nodes.lifeline import PARENT_ENV, signals_as_interrupt, signals_handled
from wingtunnel.nodes.models import laser_names
from wingtunnel.nodes.realtime import (
    bridge_priority,
    bridge_receive_priority,
    receive_priority,
    recorder_priority,
)

__all__ = [
    "detection_latency_s",
    "flutter_onset_s",
    "model_sensor_names",
    "run_session",
    "stowed_flutter_speed_m_s",
    "summarize",
]

Progress = Callable[[float, float], None]


def model_sensor_names(cfg: dict[str, Any]) -> list[str]:
    """Laser names of the session: the listed sensors, else every laser of the model."""
    if cfg["sensors"]:
        return [s["name"] for s in cfg["sensors"]]
    try:
        return laser_names(cfg["model"], cfg["model_overrides"])
    except ConfigError as exc:
        raise ConfigError(f"session.{exc}") from None


def flutter_onset_s(airspeed: dict[str, Any], flutter_speed_m_s: float) -> float | None:
    """First time the airspeed profile is at or above ``flutter_speed_m_s`` (``None``: it never is).

    A ramp through the flutter speed crosses it at ``ramp_start_s + (V_f - start) / (end - start) *
    (ramp_end_s - ramp_start_s)``; a constant airspeed above it, or a ramp starting above it, gives 0; steps
    give the time of the first step at or above it (the first step's airspeed holds from t = 0).
    """
    a, v_f = airspeed, flutter_speed_m_s
    if a["kind"] == "constant":
        return 0.0 if a["airspeed_m_s"] >= v_f else None
    if a["kind"] == "ramp":
        if a["start_m_s"] >= v_f:
            return 0.0
        if a["end_m_s"] < v_f:
            return None
        f = (v_f - a["start_m_s"]) / (a["end_m_s"] - a["start_m_s"])
        return float(a["ramp_start_s"] + f * (a["ramp_end_s"] - a["ramp_start_s"]))
    steps = [(float(t), float(v)) for t, v in a["steps"]]
    return next((0.0 if i == 0 else t for i, (t, v) in enumerate(steps) if v >= v_f), None)


def stowed_flutter_speed_m_s(cfg: dict[str, Any]) -> float | None:
    """The session model's open-loop flutter speed with the stopper stowed (``None``: no flutter found), from
    :func:`wingtunnel.safety.harness.model_safety_config` (the stopper supervisor's own airspeed trigger)."""
    from wingtunnel.nodes.models import load_node_model
    from wingtunnel.safety.harness import model_safety_config

    cfg_safety, _ = model_safety_config(load_node_model(cfg["model"], cfg["model_overrides"]))
    v = cfg_safety.get("airspeed", {}).get("stowed_flutter_speed_m_s")
    return None if v is None else float(v)


def detection_latency_s(cfg: dict[str, Any], deployed_at_s: float | None) -> float | None:
    """Deploy command time (simulated, as the plant received it) minus the onset of growth
    (:func:`flutter_onset_s` at the stowed flutter speed); ``None`` without a deploy or without an onset in
    the profile. Negative: the stopper deployed before the airspeed reached the flutter speed."""
    if deployed_at_s is None:
        return None
    v_f = stowed_flutter_speed_m_s(cfg)
    onset = None if v_f is None else flutter_onset_s(cfg["airspeed"], v_f)
    return None if onset is None else float(deployed_at_s) - onset


def limit_warnings(cfg: dict[str, Any]) -> list[str]:
    """Warnings about the session's safety settings (one line each): the stopper's displacement limit
    without headroom at the profile's highest airspeed (:func:`wingtunnel.safety.headroom.limit_warning`)."""
    st = cfg["stopper"]
    if not st["enabled"] or st["logic"] != "supervisor":
        return []
    from wingtunnel.nodes import plant_sim
    from wingtunnel.nodes.models import load_node_model
    from wingtunnel.nodes.stopper import effective_displacement
    from wingtunnel.safety.headroom import limit_warning

    limit, persist = effective_displacement(st)
    # the session's lasers (validated: each has its range), else the model's with the default range
    default_range = next(f.default for f in plant_sim.LASER_FIELDS if f.name == "measurement_range_m")
    ranges = [s["measurement_range_m"] for s in cfg["sensors"]] or [default_range]
    prof = plant_sim.make_profile(cfg["airspeed"])
    try:
        model = load_node_model(cfg["model"], cfg["model_overrides"])
        w = limit_warning(model, prof.extremes()[1], float(limit), 0.5 * min(ranges),
                          travel_time_s=st["travel_time_s"],
                          persistence_s=persist * cfg["plant"]["sensor_period_ns"] * 1e-9)
    except TypeError:  # a model without a flutter stopper (no stopper_position): nothing to check
        return []
    return [] if w is None else [w]


def _first_deploy_cause(stopper: dict[str, Any]) -> str | None:
    """Cause of the stopper's first deploy (the one ``stopper_deployed_at_s`` times); after a reset and a
    second deploy the stopper's own ``cause`` is the latest one."""
    first = next((e for e in stopper.get("events") or [] if e.get("kind") == "deploy"), None)
    return (first.get("cause") if first else stopper.get("cause")) or None


def _tip_figure(plant: dict[str, Any], key: str) -> float | None:
    v = plant.get(key, float("nan"))
    return None if v is None else float(v)


def summarize(
    backend: str,
    cfg: dict[str, Any],
    plant: dict[str, Any],
    controller: dict[str, Any],
    stopper: dict[str, Any],
    bag: dict[str, Any] | None,
) -> dict[str, Any]:
    """The session summary from the nodes' final summaries."""
    deployed_at = plant.get("stopper_command_s")
    deployed = bool(stopper.get("deployed") or deployed_at is not None)
    return {
        "backend": backend,
        "model": cfg["model"],
        "duration_s": float(plant.get("sim_time_s", 0.0)),
        # None (no tip laser published) with the plant's reason in tip_note
        "max_tip_displacement_m": _tip_figure(plant, "max_tip_displacement_m"),
        "rms_tip_displacement_m": _tip_figure(plant, "rms_tip_displacement_m"),
        "tip_lasers": (plant.get("window") or {}).get("tip_names"),
        "tip_note": (plant.get("window") or {}).get("tip_note"),
        "stopper_deployed": deployed,
        "stopper_deployed_at_s": None if deployed_at is None else float(deployed_at),
        "stopper_cause": _first_deploy_cause(stopper) if deployed else None,
        "detection_latency_s": detection_latency_s(cfg, deployed_at),
        "airspeed_final_m_s": plant.get("airspeed_m_s"),
        "controller": {
            "mode": controller.get("mode"),
            "rate_hz": float(controller.get("rate_hz", 0.0)),
            "deadline_misses": int(controller.get("deadline_misses", 0)),
            "jitter_p99_us": float(controller.get("jitter_p99_us", 0.0)),
            "latency_p99_us": float(controller.get("latency_p99_us", 0.0)),
            "rejects": int(controller.get("rejects", 0)),
            "sample_dropouts": int(controller.get("sample_dropouts", 0)),
            # wall clock, after the re-phase: commands sent as their sample set came in / at the deadline
            "commands_on_samples": int(controller.get("triggered_commands", 0)),
            "commands_at_deadline": int(controller.get("deadline_commands", 0)),
        },
        "plant": {
            k: plant.get(k)
            for k in (
                "rate_hz",
                "deadline_misses",
                "jitter_p99_us",
                "sim_lag_steps",
                "command_latency_p99_us",
                "command_dropouts",
                "command_gap_max_ms",
                "model_builds",
                "actuator_saturations",
            )
        },
        "bag": None if bag is None else bag.get("bag"),
        "topics": None if bag is None else bag.get("rows"),
    }


def merged_published(summaries: dict[str, dict[str, Any]]) -> dict[str, int]:
    """Messages published per topic by all nodes (from their ``published_by_topic``)."""
    out: dict[str, int] = {}
    for summ in summaries.values():
        for topic, n in (summ.get("published_by_topic") or {}).items():
            out[topic] = out.get(topic, 0) + int(n)
    return out


def _default_bag_dir() -> Path:
    return Path("bags") / time.strftime("%Y%m%d-%H%M%S")


def _bag_dir(cfg: dict[str, Any]) -> Path | None:
    if not cfg["bag"]["enabled"]:
        return None
    return Path(cfg["bag"]["dir"]) if cfg["bag"]["dir"] else _default_bag_dir()


def _preflight(bag: Path, cfg: dict[str, Any], sensors: list[str]) -> None:
    try:
        from wingtunnel.bags.preflight import TopicLoad, preflight
        from wingtunnel.msgs.topics import all_topics
    except ImportError:  # pragma: no cover - bags package absent
        return
    loads = [TopicLoad(t.name, t.typename, t.rate_hz, sequence_len=16) for t in all_topics(tuple(sensors))]
    preflight(bag, cfg["duration_s"], loads)


def run_session(
    cfg: dict[str, Any],
    backend: str,
    *,
    progress: Progress | None = None,
    live: tuple[int, str] | None = None,
    node_command: Callable[..., list[str]] | None = None,
) -> dict[str, Any]:
    """Run the validated session ``cfg`` on ``backend`` ("inproc", "dds", "rclpy"); return the summary."""
    mixed = {f"dds.{n}_backend": cfg["dds"][f"{n}_backend"] for n in ("plant_sim", "controller", "stopper")
             if cfg["dds"][f"{n}_backend"]}
    if mixed and backend == "inproc":
        key = next(iter(mixed))
        raise ConfigError(f"session.{key}: a node's own backend needs a dds or rclpy session, not inproc")
    for key, value in [("backend", backend), *mixed.items()]:
        if value == "rclpy":
            from wingtunnel.transport import rclpy_available

            if not rclpy_available():
                raise ConfigError(f"session.{key}: rclpy does not import here (source a ROS 2 Jazzy setup); "
                                  "use dds or inproc")
    if cfg["security"]["keystore"] and backend == "inproc":
        raise ConfigError("session.security.keystore: a secure session needs the dds or rclpy backend, not "
                          "inproc (one process: nothing goes on a network)")
    sensors = model_sensor_names(cfg)
    params = node_parameters(cfg, sensors)
    params["controller"]["sensors"] = [] if params["controller"]["compensator"] != "lqg" else sensors
    bag = _bag_dir(cfg)
    if bag is not None:
        _preflight(bag, cfg, sensors)
    keystore: Path | None = None
    domain: int | None = cfg["dds"]["domain_id"]
    if cfg["security"]["keystore"]:
        from wingtunnel.security.session import preflight

        processes = (["plant_sim", "controller"] + (["stopper"] if cfg["stopper"]["enabled"] else [])
                     + (["recorder"] if bag is not None else []) + (["live"] if live else []))
        keystore, domain = preflight(cfg["security"]["keystore"], {"backend": backend, **mixed}, processes,
                                     cfg["dds"]["domain_id"], free_domain_id())
    with tempfile.TemporaryDirectory(prefix="wingtunnel-schedule-") as work:
        schedule = Path(work) / "controller.schedule.npz"
        if params["controller"]["compensator"] == "lqg" and params["controller"]["mode"] != "off":
            params["controller"]["schedule_save_path"] = str(schedule)  # what ran, for the prediction
            if progress is not None and not params["controller"]["schedule_file"]:
                # the longest part of the start-up, seconds with nothing else to show (a user's progress)
                n = len(params["controller"]["schedule_airspeeds_m_s"])
                print(f"wingtunnel session: the controller designs its LQG schedule ({n} airspeeds, stopper "
                      "stowed and deployed) before the run starts ...", file=sys.stderr)
        with signals_as_interrupt():  # SIGTERM / SIGHUP stop a session as Ctrl-C does
            if backend == "inproc":
                out = _run_inproc(cfg, params, sensors, bag, progress, live)
            else:
                existed = bag is not None and bag.exists()
                try:
                    out = _run_processes(cfg, params, sensors, bag, backend, progress, live, node_command,
                                         keystore, domain)
                except BaseException:
                    if bag is not None and not _run_recorded(bag):
                        from wingtunnel.bags.writer import remove_bag_files

                        remove_bag_files(bag, keep_dir=existed)  # as on inproc: no stub bag
                    raise
        if schedule.is_file() and out.get("bag") and Path(out["bag"]).is_dir():
            import shutil

            from wingtunnel.report.prediction import SCHEDULE_FILE

            shutil.copyfile(schedule, Path(out["bag"]) / SCHEDULE_FILE)  # the report's prediction reads it
        if not out.get("interrupted"):
            from wingtunnel.nodes.session_suppression import suppression_block

            out["suppression"] = suppression_block(cfg, params, out["nodes"].get("plant_sim", {}), schedule)
    return out


def _as_recorded(name: str, values: dict[str, Any]) -> dict[str, Any]:
    """The parameters of node ``name`` as an inproc session records them: the controller's
    ``schedule_save_path`` (a temporary file of the session, another name on every run) as the name of the
    copy the session leaves in the bag directory (:data:`wingtunnel.report.prediction.SCHEDULE_FILE`), so
    that the same session file and seed record the same bytes."""
    if name != "controller" or not values.get("schedule_save_path"):
        return values
    from wingtunnel.report.prediction import SCHEDULE_FILE

    return {**values, "schedule_save_path": SCHEDULE_FILE}


def _run_recorded(bag: Path) -> bool:
    """Whether the bag of a wall-clock session that failed has any of its run: a ``/wing/command`` (the
    plant holds its simulation at t = 0 until the first command arrives, and the controller sends none
    before every subscriber of its commands has matched). The recorder process has been stopped and has
    closed the bag (or was killed: the scan stops at a torn tail). No bag directory: nothing to keep."""
    from wingtunnel.bags.reader import iter_records_tolerant

    if not bag.is_dir():
        return False
    return any(channel.topic == "/wing/command"
               for f in sorted(bag.glob("*.mcap")) for channel, _, _ in iter_records_tolerant(f))


def _run_inproc(
    cfg: dict[str, Any],
    params: dict[str, dict[str, Any]],
    sensors: list[str],
    bag: Path | None,
    progress: Progress | None,
    live: tuple[int, str] | None = None,
) -> dict[str, Any]:
    from wingtunnel.nodes import controller, plant_sim, stopper
    from wingtunnel.transport.inproc import InprocBackend

    be = InprocBackend()
    recorder = None
    if bag is not None:
        from wingtunnel.bags.recorder import BagRecorder

        recorder = BagRecorder(be, bag, sensors=sensors, custom_data={"wingtunnel_backend": "inproc"})
    params["plant_sim"]["publish_clock"] = True
    objs: dict[str, Any] = {}
    server = tap = None
    try:
        for name, mod in (("plant_sim", plant_sim), ("controller", controller), ("stopper", stopper)):
            if name == "stopper" and not cfg["stopper"]["enabled"]:
                continue
            node = be.create_node(mod.NODE_NAME, parameters=params[name])
            values = node.declare_parameters(mod.PARAMETERS)
            if recorder is not None:
                recorder.set_node_parameters(mod.NODE_NAME, _as_recorded(name, values))
            objs[name] = mod.setup(node, values)
        if live is not None:  # live view: a subscriber node only; paced to wall time so it can be watched
            from wingtunnel.live import LiveServer, attach

            server = LiveServer(live[0], live[1])
            tap = attach(be, server, sensors=sensors)
            print(f"foxglove: open {server.url}", file=sys.stderr)
    except BaseException:
        # failed (or Ctrl-C) before the run started: no stub bag (a 0-message mcap and its metadata.yaml)
        # that passes as a recording and blocks a rerun into the same directory
        if server is not None:
            server.close()
        if recorder is not None:
            recorder.discard()
        be.shutdown()
        raise
    end_ns = round(cfg["duration_s"] * 1e9)
    chunk = 100_000_000 if live is None else 20_000_000
    t = 0
    wall0 = time.monotonic()
    foxglove: Any = None
    try:
        while t < end_ns:
            t = min(end_ns, t + chunk)
            be.spin(t)
            if live is not None:
                ahead = t * 1e-9 - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(ahead)
            if progress is not None:
                progress(t * 1e-9, cfg["duration_s"])
    finally:
        if tap is not None and server is not None:
            foxglove = tap.close()
            server.close()
    summaries = {k: o.close() for k, o in objs.items()}
    bag_info = None
    if recorder is not None:
        rows = recorder.close(published=merged_published(summaries))
        bag_info = {"bag": str(recorder.bag_dir), "rows": [r.as_dict() for r in rows]}
    be.shutdown()
    out = summarize(
        "inproc", cfg, summaries["plant_sim"], summaries["controller"], summaries.get("stopper", {}), bag_info
    )
    out["nodes"] = summaries
    if foxglove is not None:
        out["foxglove"] = foxglove
    return out


def wall_clock_parameters(cfg: dict[str, Any], params: dict[str, dict[str, Any]]) -> None:
    """What a session on a wall clock (node processes) adds to the node parameters ``params`` of ``cfg``
    (in place): the plant waits for the first command up to the start timeout and builds its speed-down
    models before the loop, and the controller ticks just after the lasers of each period arrive. The
    bringup YAML (``ros2 launch``) carries the same values (tested)."""
    params["plant_sim"]["wait_for_command_s"] = cfg["dds"]["start_timeout_s"]
    for name in ("controller", "stopper"):
        params[name]["wait_for_subscribers_s"] = cfg["dds"]["start_timeout_s"]
    params["plant_sim"]["prewarm_speed_down"] = True  # no model builds inside the real-time loop
    if not params["controller"].get("phase_offset_s"):
        params["controller"]["phase_offset_s"] = cfg["dds"]["controller_phase_offset_s"]


def expected_subscribers(params: dict[str, dict[str, Any]], sensors: list[str], *, stopper: bool,
                         recorder: bool, bridge: bool, publisher: str = "plant_sim") -> dict[str, int]:
    """Topic -> number of processes of this session that subscribe to it, for the topics ``publisher``
    publishes (each node holds its first periodic message until all have matched: the bag then has every
    message the session publishes). From the topic table's ``SUBSCRIBES``."""
    from wingtunnel.msgs import topics as tp

    monitored = list(params["stopper"].get("monitored_sensors") or []) or sensors
    lists = [tp.subscribed_topics("plant_sim", sensors, monitored),
             tp.subscribed_topics("controller", sensors, monitored)]
    if stopper:
        lists.append(tp.subscribed_topics("stopper", sensors, monitored))
    recorded = tp.subscribed_topics("recorder", sensors, monitored)
    lists += [recorded] * int(recorder)
    if bridge:  # the live bridge reads the fast topics only once a client wants them: those do not gate
        from wingtunnel.live.tap import BRIDGE_LAZY_ABOVE_HZ, read_from_start

        lists.append([t for t in recorded if read_from_start(tp.topic_spec(t), BRIDGE_LAZY_ABOVE_HZ)])
    counts: dict[str, int] = {}
    for topics in lists:
        for t in topics:
            if tp.topic_spec(t).publisher in (publisher, "*"):  # what that node publishes
                counts[t] = counts.get(t, 0) + 1
    return counts


def session_env(domain_id: int) -> dict[str, str]:
    """Node process environment: private domain, 1 BLAS thread (the caller sets the loopback Cyclone's
    ``CYCLONEDDS_URI``)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env[PARENT_ENV] = str(os.getpid())  # the children stop when this process dies (nodes.lifeline)
    env.pop("CYCLONEDDS_URI", None)
    env.update({"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"})
    return env


def free_domain_id() -> int:
    """A domain id unlikely to collide with another session on this host (from the pid)."""
    return 100 + os.getpid() % 100


def default_node_command(
    name: str, backend: str, params_file: Path, summary_file: Path, realtime_priority: int = 0
) -> list[str]:
    """Command line of one node process."""
    return [
        sys.executable,
        "-m",
        "wingtunnel",
        "node",
        name,
        "--backend",
        backend,
        "--params",
        str(params_file),
        "--summary",
        str(summary_file),
        "--realtime-priority",
        str(realtime_priority),
    ]


def _run_processes(
    cfg: dict[str, Any],
    params: dict[str, dict[str, Any]],
    sensors: list[str],
    bag: Path | None,
    backend: str,
    progress: Progress | None,
    live: tuple[int, str] | None = None,
    command: Callable[..., list[str]] | None = None,
    keystore: Path | None = None,
    domain_id: int | None = None,
) -> dict[str, Any]:
    """The session's processes; ``keystore`` (checked by the caller): each runs in its enclave; in domain
    ``domain_id`` (default ``dds.domain_id``, else a free one)."""
    command = command or node_command  # module global: monkeypatching it still works
    domain = domain_id if domain_id is not None else (
        cfg["dds"]["domain_id"] if cfg["dds"]["domain_id"] is not None else free_domain_id())
    env = session_env(domain)

    def env_of(process: str, process_backend: str, workdir: Path) -> dict[str, str]:
        """The process's environment: the session's, in its enclave when the session is secure."""
        if keystore is None:
            return env
        from wingtunnel.security.session import enclave_env

        return {**env, **enclave_env(keystore, process, process_backend, workdir, env.get("PYTHONPATH", ""))}

    print(f"wingtunnel session: {backend} domain {domain} (manual deploy / reset: wingtunnel stopper "
          f"deploy|reset --domain-id {domain}{' --secure KEYSTORE' if keystore is not None else ''})",
          file=sys.stderr)
    if keystore is None:
        from wingtunnel.transport.cyclone_config import tools_config

        tools = tools_config()  # every process of the session is on the loopback configuration: tools too
        if tools is not None:
            print(f"wingtunnel session: ROS 2 tools: ROS_DOMAIN_ID={domain} CYCLONEDDS_URI=file://{tools} "
                  "ros2 topic list", file=sys.stderr)
    start_timeout = cfg["dds"]["start_timeout_s"]
    rt_prio = cfg["dds"]["realtime_priority"]  # both wall-clock backends: the loops are ours on each
    wall_clock_parameters(cfg, params)
    for name in ("plant_sim", "controller", "stopper"):
        params[name]["wait_for_subscribers"] = expected_subscribers(
            params, sensors, stopper=cfg["stopper"]["enabled"], recorder=bag is not None,
            bridge=live is not None, publisher=name)
    interrupted = False
    with tempfile.TemporaryDirectory(prefix="wingtunnel-session-") as tmp:
        tmpd = Path(tmp)
        # every process on the session's loopback Cyclone configuration, rclpy ones too: rmw's own default
        # (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) advertises the host's first other interface, which a
        # loopback-only participant (a ROS tool set up as docs/ros2.md says, a secure dds node) drops
        from wingtunnel.transport.cyclone_config import loopback_config, write_config

        xml = write_config(loopback_config(), tmpd / "cyclonedds.xml")
        env["CYCLONEDDS_URI"] = "file://" + str(xml.resolve())
        procs: dict[str, subprocess.Popen[bytes]] = {}
        rec: subprocess.Popen[bytes] | None = None
        bridge: subprocess.Popen[bytes] | None = None
        order = (
            ["stopper", "controller", "plant_sim"]
            if cfg["stopper"]["enabled"]
            else ["controller", "plant_sim"]
        )
        for name in order:
            (tmpd / f"{name}.params.json").write_text(json.dumps(params[name]), encoding="utf-8")
        try:
            rec_backend = "dds" if keystore is None or backend == "dds" else "rclpy"
            if bag is not None:
                cmd = [
                    sys.executable,
                    "-m",
                    "wingtunnel",
                    "bag",
                    "record",
                    str(bag),
                    "--backend",
                    # also for rclpy sessions: the recorder speaks the rmw_cyclonedds wire format; a secure
                    # rclpy session's recorder is an rclpy process in its enclave
                    rec_backend,
                    "--json",
                    "--sensors",
                    *sensors,
                    # just below the nodes, set by the recorder itself before its threads start
                    "--realtime-priority",
                    str(recorder_priority(rt_prio)),
                    # its DDS receive threads above the nodes: a busy machine delays the recording, its
                    # socket does not overflow (nodes.realtime.receive_priority)
                    "--receive-priority",
                    str(receive_priority(rt_prio)),
                    "--node-params",
                    *(f"{n}={tmpd / f'{n}.params.json'}" for n in order),
                ]
                rec = subprocess.Popen(
                    cmd, env=env_of("recorder", rec_backend, tmpd), stdout=subprocess.PIPE,
                    stderr=(tmpd / "bag_recorder.log").open("wb")
                )
            if live is not None:  # Foxglove bridge process, like the recorder
                cmd = [
                    sys.executable,
                    "-m",
                    "wingtunnel.live",
                    "--backend",
                    backend,
                    "--port",
                    str(live[0]),
                    "--host",
                    live[1],
                    "--sensors",
                    *sensors,
                    # a lossless subscriber like the recorder, so real-time too, just below it (issue 13)
                    "--realtime-priority",
                    str(bridge_priority(rt_prio)),
                    "--receive-priority",
                    str(bridge_receive_priority(rt_prio)),
                ]
                bridge = subprocess.Popen(
                    cmd, env=env_of("live", backend, tmpd), stdout=subprocess.PIPE,
                    stderr=(tmpd / "foxglove.log").open("wb")
                )
                line = bridge.stdout.readline().decode() if bridge.stdout else ""
                try:
                    print(f"foxglove: open {json.loads(line)['url']}", file=sys.stderr)
                except (ValueError, KeyError):
                    print(f"foxglove: bridge did not start ({_log_tail(tmpd, 'foxglove')})", file=sys.stderr)
            for name in order:
                pf = tmpd / f"{name}.params.json"
                node_backend = cfg["dds"][f"{name}_backend"] or backend
                procs[name] = subprocess.Popen(
                    command(name, node_backend, pf, tmpd / f"{name}.summary.json", rt_prio),
                    env=env_of(name, node_backend, tmpd),
                    stdout=subprocess.DEVNULL,
                    stderr=(tmpd / f"{name}.log").open("wb"),
                )
            plant = procs["plant_sim"]
            t0 = time.monotonic()
            limit = start_timeout + 3.0 * cfg["duration_s"] + 30.0
            try:
                interrupted = _wait_for_plant(plant, procs, tmpd, cfg, t0, limit, progress)
            except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: stop every process, keep the summary
                interrupted = True
            if interrupted:
                print("wingtunnel session: interrupted: stopping the nodes, closing the bag", file=sys.stderr)
            elif plant.returncode != 0:
                raise ConfigError(
                    f"session: plant_sim exited with {plant.returncode}: {_log_tail(tmpd, 'plant_sim')}"
                )
            else:
                time.sleep(0.3)  # let the last messages reach the recorder
        finally:
            # the nodes first (each publishes its last diagnostics as it stops), then the recorder and the
            # bridge, so that everything published is also recorded; a second Ctrl-C does not cut this short
            with signals_handled((signal.SIGINT, signal.SIGTERM, signal.SIGHUP), signal.SIG_IGN):
                _stop_processes(list(procs.values()))
                time.sleep(0.2 if rec is not None else 0.0)
                _stop_processes([x for x in (rec, bridge) if x is not None])
        summaries: dict[str, dict[str, Any]] = {}
        for name in procs:
            f = tmpd / f"{name}.summary.json"
            summaries[name] = json.loads(f.read_text()) if f.is_file() else {}
        bag_info = None
        if rec is not None:
            out = rec.stdout.read().decode() if rec.stdout else ""
            try:
                bag_info = json.loads(out.strip().splitlines()[-1])
            except (ValueError, IndexError):
                bag_info = {"bag": str(bag), "rows": None}
            recorder_figures = {k: bag_info.get(k)
                                for k in ("cpu_s", "run_wall_s", "cpu_fraction", "socket_drops", "realtime",
                                          "receive_realtime")}
            if bag_info.get("rows"):
                from wingtunnel.bags.recorder import reconcile

                rows2 = reconcile(bag_info["rows"], merged_published(summaries))
                bag_info["rows"] = [r.as_dict() for r in rows2]
        foxglove = None
        if bridge is not None and bridge.stdout is not None:
            try:
                foxglove = json.loads(bridge.stdout.read().decode().strip().splitlines()[-1])
            except (ValueError, IndexError):
                foxglove = None
    result = summarize(
        backend, cfg, summaries["plant_sim"], summaries["controller"], summaries.get("stopper", {}), bag_info
    )
    if interrupted:
        result["interrupted"] = True
    result["nodes"] = summaries
    if rec is not None:
        result["recorder"] = recorder_figures
    if foxglove is not None:
        result["foxglove"] = foxglove
    if keystore is not None:
        result["security"] = {"keystore": str(keystore), "strategy": "Enforce", "backend": backend}
    return result


def _wait_for_plant(plant: subprocess.Popen[bytes], procs: dict[str, subprocess.Popen[bytes]], tmpd: Path,
                    cfg: dict[str, Any], t0: float, limit: float, progress: Progress | None) -> bool:
    """Wait for the plant process to end its run (the session's length); a node failing on its way is a
    one-line error. Returns ``False`` (not interrupted)."""
    while plant.poll() is None:
        el = time.monotonic() - t0
        if el > limit:
            raise ConfigError(
                f"session: the plant did not finish within {limit:.0f} s (see dds.start_timeout_s)"
            )
        for name, p in procs.items():
            if name != "plant_sim" and p.poll() is not None and p.returncode not in (0, None):
                err = _log_tail(tmpd, name)
                raise ConfigError(f"session: node {name} exited with {p.returncode}: {err}")
        if progress is not None:
            progress(min(el, cfg["duration_s"]), cfg["duration_s"])
        time.sleep(0.1)
    return False


def _stop_processes(procs: list[subprocess.Popen[bytes]], timeout_s: float = 15.0) -> None:
    """SIGINT to each process still running (a clean stop: summary written, bag closed), then wait; one
    that does not stop within ``timeout_s`` is killed."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _log_tail(tmpd: Path, name: str) -> str:
    f = tmpd / f"{name}.log"
    text = f.read_text(errors="replace").strip() if f.is_file() else ""
    return text.splitlines()[-1] if text else "(no output)"


node_command = default_node_command  # name kept for tests and tools
