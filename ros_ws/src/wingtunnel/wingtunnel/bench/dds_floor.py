"""The DDS floor of a session: bare processes that write and take the session's topics, with no node logic.

For each process of a dds session (``plant_sim``, ``controller``, ``stopper`` and, when the session records,
``recorder``) one bare process writes the same topics at the same rates with payloads of the same sizes
(pre-serialized CDR of the session's own messages, written with ``ddspy_write``) and takes every sample of
the topics that node subscribes to (``ddspy_take``, the bytes dropped), on the same participant set-up, QoS
and loopback configuration as the nodes (the dds backend creates the entities; the loop is a WaitSet on
absolute deadlines). Its CPU fraction is what DDS alone costs that process: the floor each node's own CPU is
compared with in ``wingtunnel bench`` (``cpu_floor_fraction`` beside ``cpu_fraction``).

Which topics each process writes and takes comes from the topic table (:mod:`wingtunnel.msgs.topics`:
publisher and rate, and ``SUBSCRIBES``, what each node subscribes to; ``tests/bench/test_dds_floor.py``
checks it against the nodes' own subscriptions on inproc).

Run one role: ``python -m wingtunnel.bench.dds_floor ROLE PLAN.json OUT.json`` (the parent writes the plan).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

__all__ = ["ROLES", "floor_plan", "message_builders", "role_topics", "run_floor"]

ROLES = ("plant_sim", "controller", "stopper", "recorder")


def message_builders(state_names: Sequence[str], sensors: Sequence[str]) -> dict[str, Callable[[int], Any]]:
    """``{topic: build(t_ns) -> message}`` for every topic of a session: the nodes' own message builders
    with values of the session's sizes (the floor's payloads, the lockstep bound's messages)."""
    import numpy as np

    from wingtunnel.msgs import topics as tp
    from wingtunnel.nodes import messages as mk

    states = tuple(state_names)
    command = np.array([1.0, 2.0, 0.01])
    safety = {f"key_{i:02d}": f"{i * 1.2345:.5g}" for i in range(11)}  # Supervisor.status_values
    diag = {f"key_{i:02d}": f"{i * 1.2345:.5g}" for i in range(40)}
    out: dict[str, Callable[[int], Any]] = {}
    for s in sensors:
        out[tp.laser_topic(s)] = partial(mk.range_msg, frame_id=f"laser_{s}", range_m=0.1, min_range_m=0.05,
                                         max_range_m=0.15, variance_m2=1e-10)
    out["/wing/command"] = partial(mk.joint_state, names=tp.COMMAND_NAMES, position=command)
    out["/wing/actuators"] = partial(mk.joint_state, names=tp.COMMAND_NAMES, position=command)
    out["/wing/true_state"] = partial(mk.joint_state, names=states, position=np.full(len(states), 0.001))
    out["/tunnel/airspeed"] = partial(mk.twist_stamped, linear_x=57.0)
    out["/tunnel/speed_request"] = partial(mk.twist_stamped, linear_x=20.0)
    out["/tunnel/gust"] = partial(mk.joint_state, names=("gust_aoa",), position=(0.001,))
    out["/stopper/state"] = partial(mk.joint_state, names=("stopper_position",), position=(0.0,))
    out["/stopper/command"] = partial(mk.joint_state, names=("stopper_deploy",), position=(0.0,))
    out["/safety/state"] = partial(_diagnostics, name="stopper: safety", values=safety, hardware_id="stopper")
    out["/diagnostics"] = partial(_diagnostics, name="node: loop", values=diag, hardware_id="node")
    return out


def _diagnostics(t_ns: int, name: str, values: Mapping[str, str], hardware_id: str) -> Any:
    from wingtunnel.nodes import messages as mk

    return mk.diagnostic_array(t_ns, [mk.diagnostic_status(name, values, hardware_id=hardware_id)])


def _payloads(state_names: Sequence[str], sensors: Sequence[str]) -> dict[str, bytes]:
    """One CDR payload per topic, built by the nodes' own message builders (same sizes as a session)."""
    from wingtunnel.msgs import topics as tp
    from wingtunnel.msgs.cdr import encoder

    t = 1_765_000_000_123_456_789
    out = {}
    for topic, build in message_builders(state_names, sensors).items():
        data = encoder(tp.topic_spec(topic).typename)(build(t))
        out[topic] = data + b"\0" * (-len(data) % 4)
    return out


def role_topics(sensors: Sequence[str], tip_sensors: Sequence[str], controller_rate_hz: float,
                recorder: bool) -> dict[str, dict[str, Any]]:
    """What each process of a session writes (``writes``: ``(topic, period_ns)``, 0 = on event) and takes
    (``takes``: topics), from the topic table (publisher and rate; what each node subscribes to,
    :data:`~wingtunnel.msgs.topics.SUBSCRIBES`)."""
    from wingtunnel.msgs import topics as tp

    specs = {s.name: s for s in tp.all_topics(tuple(sensors)) if s.name != "/clock"}
    roles: dict[str, dict[str, Any]] = {}
    for role in ROLES:
        if role == "recorder" and not recorder:
            continue
        writes = []
        for name, spec in specs.items():
            pub = spec.publisher
            if pub == role or (pub == "*" and role != "recorder"):
                rate = controller_rate_hz if name == "/wing/command" else spec.rate_hz
                writes.append((name, round(1e9 / rate) if rate > 0 else 0))
        takes = tp.subscribed_topics(role, list(sensors), list(tip_sensors))
        roles[role] = {"writes": writes, "takes": takes}
    return roles


def floor_plan(state_names: Sequence[str], sensors: Sequence[str], tip_sensors: Sequence[str],
               controller_rate_hz: float, recorder: bool) -> dict[str, Any]:
    """What each bare process writes (topic, period, payload) and takes (topics), as JSON-able data."""
    from wingtunnel.msgs import topics as tp

    payloads = _payloads(state_names, sensors)
    roles: dict[str, Any] = {}
    for role, rt in role_topics(sensors, tip_sensors, controller_rate_hz, recorder).items():
        roles[role] = {
            "writes": [{"topic": name, "typename": tp.topic_spec(name).typename, "period_ns": period_ns,
                        "payload": payloads[name].hex()} for name, period_ns in rt["writes"]],
            "takes": [{"topic": t, "typename": tp.topic_spec(t).typename} for t in rt["takes"]],
        }
    return {"roles": roles}


def _role_main(role: str, plan_file: Path, out_file: Path) -> int:
    """One bare process: create the entities, wait for the start instant, loop, write the figures."""
    from cyclonedds._clayer import ddspy_take, ddspy_write
    from cyclonedds.core import ReadCondition, WaitSet

    from wingtunnel.msgs import topics as tp
    from wingtunnel.nodes.realtime import make_realtime
    from wingtunnel.transport.dds import _ANY, DdsBackend
    from wingtunnel.transport.names import dds_topic

    plan = json.loads(plan_file.read_text(encoding="utf-8"))
    me = plan["roles"][role]
    rt = make_realtime(int(plan["realtime_priority"]) - (5 if role == "recorder" else 0))
    be = DdsBackend()
    be.create_node(f"floor_{role}")
    writers: list[tuple[Any, bytes, int]] = []
    latched: list[tuple[Any, bytes, int]] = []
    keep: list[Any] = []
    for w in me["writes"]:
        spec = tp.topic_spec(w["topic"])
        writer = be._writer(dds_topic(w["topic"]), w["typename"], spec.qos)
        keep.append(writer)  # the DataWriter object owns the DDS entity: it must outlive the loop
        writers.append((writer._ref, bytes.fromhex(w["payload"]), int(w["period_ns"])))
        if int(w["period_ns"]) == 0 and spec.qos.durability == "transient_local":
            latched.append(writers[-1])
    readers = []
    ws = WaitSet(be.participant)
    for t in me["takes"]:
        spec = tp.topic_spec(t["topic"])
        qos = spec.qos
        if role == "recorder":  # as the recorder: keep-all readers
            import dataclasses
            qos = dataclasses.replace(qos, history="keep_all")
        reader = be._reader(dds_topic(t["topic"]), t["typename"], qos)
        cond = ReadCondition(reader, _ANY)
        ws.attach(cond)
        readers.append((reader._ref, reader, cond))
    be._publish_discovery()
    # discovery first: every reader matched to its writer, then ready; the parent says when to start
    t_give_up = time.monotonic() + 60.0
    while time.monotonic() < t_give_up and not all(r[1].get_matched_publications() for r in readers):
        time.sleep(0.05)
    (out_file.parent / f"floor-{role}.ready").write_text("1", encoding="utf-8")
    go = out_file.parent / "floor.go"
    while not go.is_file() and time.monotonic() < t_give_up + 30.0:
        time.sleep(0.01)
    start_ns = int(go.read_text(encoding="utf-8")) if go.is_file() else time.monotonic_ns()
    end_ns = start_ns + int(plan["duration_s"] * 1e9)
    while time.monotonic_ns() < start_ns:
        time.sleep(0.001)
    refs = [r[0] for r in readers]
    periodic = [w for w in writers if w[2] > 0]
    for w in latched:  # the latched stopper command: once, as the stopper does at start (speed requests:
        ddspy_write(w[0], w[1])  # on event only)
    due = [start_ns] * len(periodic)
    taken = 0
    written = 0
    cpu0 = os.times()
    t0 = time.monotonic_ns()
    mono = time.monotonic_ns
    while True:
        now = mono()
        if now >= end_ns:
            break
        for k, w in enumerate(periodic):
            if due[k] <= now:
                if ddspy_write(w[0], w[1]) < 0:
                    raise RuntimeError("ddspy_write failed")
                written += 1
                due[k] += w[2]
                if due[k] <= now:  # a late loop skips periods, as the node timers do
                    due[k] += ((now - due[k]) // w[2] + 1) * w[2]
        for ref in refs:
            while True:
                samples = ddspy_take(ref, _ANY, 64)
                if isinstance(samples, int):  # an error code: the entity is gone
                    raise RuntimeError(f"ddspy_take failed ({samples})")
                taken += len(samples)
                if len(samples) < 64:
                    break
        nxt = min(due) if due else end_ns
        wait = min(nxt, end_ns) - mono()
        if wait > 0:
            ws.wait(wait)
    cpu1 = os.times()
    wall = (mono() - t0) / 1e9
    busy = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    out = {"role": role, "cpu_s": busy, "wall_s": wall, "cpu_fraction": busy / wall if wall > 0 else 0.0,
           "written": written, "taken": taken, "realtime": rt}
    out_file.write_text(json.dumps(out), encoding="utf-8")
    be.shutdown()
    return 0


def run_floor(state_names: Sequence[str], sensors: Sequence[str], tip_sensors: Sequence[str],
              controller_rate_hz: float, duration_s: float, *, recorder: bool, realtime_priority: int,
              workdir: Path, settle_s: float = 2.0) -> dict[str, Any]:
    """Run the bare processes together for ``duration_s`` (after ``settle_s`` of discovery); per-role
    figures: ``cpu_fraction``, messages written and taken."""
    from wingtunnel.nodes.session_run import free_domain_id, session_env

    plan = floor_plan(state_names, sensors, tip_sensors, controller_rate_hz, recorder)
    plan["duration_s"] = float(duration_s)
    plan["realtime_priority"] = int(realtime_priority)
    workdir.mkdir(parents=True, exist_ok=True)
    for stale in (*workdir.glob("floor-*.ready"), *workdir.glob("floor-*.json"), workdir / "floor.go"):
        stale.unlink(missing_ok=True)
    env = session_env(free_domain_id() + 1)
    plan_file = workdir / "floor-plan.json"
    plan_file.write_text(json.dumps(plan), encoding="utf-8")
    procs = {}
    for role in plan["roles"]:
        procs[role] = subprocess.Popen(
            [sys.executable, "-m", "wingtunnel.bench.dds_floor", role, str(plan_file),
             str(workdir / f"floor-{role}.json")],
            env=env, stdout=subprocess.DEVNULL, stderr=(workdir / f"floor-{role}.log").open("wb"))
    t_end = time.monotonic() + 90.0  # every process discovered its peers (or gave up)
    while time.monotonic() < t_end and not all((workdir / f"floor-{r}.ready").is_file() for r in procs):
        if any(p.poll() is not None for p in procs.values()):
            break
        time.sleep(0.05)
    time.sleep(settle_s)  # the reverse matches (writers to readers) settle too
    # written whole, then renamed: a role polling for the file never reads it half-written (an empty read
    # failed every role of one floor attempt)
    tmp = workdir / "floor.go.tmp"
    tmp.write_text(str(time.monotonic_ns() + 200_000_000), encoding="utf-8")
    os.replace(tmp, workdir / "floor.go")
    limit = duration_s + 60.0
    results: dict[str, Any] = {}
    for role, p in procs.items():
        try:
            p.wait(timeout=limit)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        f = workdir / f"floor-{role}.json"
        if f.is_file():
            results[role] = json.loads(f.read_text(encoding="utf-8"))
        else:  # the reason, for the bench's JSON (the work directory is removed afterwards)
            log_file = workdir / f"floor-{role}.log"
            text = log_file.read_text(errors="replace") if log_file.is_file() else ""
            tail = text.strip().splitlines()[-3:]
            results[role] = {"error": p.returncode, "log": " | ".join(tail)}
    return results


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 3 or args[0] not in ROLES:
        print("usage: python -m wingtunnel.bench.dds_floor ROLE PLAN.json OUT.json", file=sys.stderr)
        return 2
    return _role_main(args[0], Path(args[1]), Path(args[2]))


def floor_fractions(results: Mapping[str, Any]) -> dict[str, float]:
    """``{role: cpu_fraction}`` of :func:`run_floor`'s results."""
    return {k: float(v.get("cpu_fraction", 0.0)) for k, v in results.items() if "cpu_fraction" in v}


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
