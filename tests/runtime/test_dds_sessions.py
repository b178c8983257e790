"""Closed loop with every node in its own process (loopback, private domain), on dds and (where it imports)
rclpy."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import time
from pathlib import Path

import pytest
import toy
from sessions import toy_session

from wingtunnel.config.session import node_parameters
from wingtunnel.nodes.session_run import node_command, run_session, session_env

pytestmark = [pytest.mark.dds, pytest.mark.slow]

HERE = Path(__file__).resolve().parent
V_FLUTTER = toy.flutter_speed(toy.make_model())


@pytest.fixture
def domain_id(monkeypatch: pytest.MonkeyPatch) -> int:
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    return random.Random(os.getpid() * 31 + time.time_ns()).randint(100, 230)


def test_lqg_on_bounded_above_flutter_and_off_deploys(domain_id: int, wall_backend: str) -> None:
    on = run_session(
        toy_session(V_FLUTTER + 1.0, backend=wall_backend, duration_s=4.0, dds={"domain_id": domain_id}),
        wall_backend,
    )
    assert on["backend"] == wall_backend
    assert on["duration_s"] == pytest.approx(4.0, abs=0.01)
    assert not on["stopper_deployed"], (on["stopper_cause"], on["nodes"]["stopper"].get("events", [])[:3])
    # no trigger at all, also not before the first command (the plant holds t = 0 without publishing the
    # airspeed) or after the run (the plant's process exiting is not a sensor dropout): both deployed once
    assert on["nodes"]["stopper"]["events"] == [] and on["nodes"]["stopper"]["run_over"]
    assert on["max_tip_displacement_m"] < 0.01
    c = on["controller"]
    assert c["rate_hz"] > 300.0 and c["latency_p99_us"] > 0.0  # a real loop with real (nonzero) latency
    if wall_backend == "dds":  # the last laser of each set wakes the controller (nodes.models.waking_sensor):
        # had it woken for another, the set would complete only at the deadline
        sent = c["commands_on_samples"] + c["commands_at_deadline"]
        assert sent > 500 and c["commands_on_samples"] > 0.9 * sent, c
    off = run_session(
        toy_session(
            V_FLUTTER + 1.0, controller=False, backend=wall_backend, duration_s=3.0,
            dds={"domain_id": domain_id}
        ),
        wall_backend,
    )
    assert off["stopper_deployed"] and off["stopper_cause"] == "displacement_limit"
    assert off["airspeed_final_m_s"] < V_FLUTTER


def test_controller_killed_and_restarted(tmp_path: Path, domain_id: int, wall_backend: str) -> None:
    # 12 s: the restarted controller (a new Python process: imports, schedule, discovery) needs a few
    # seconds on a loaded 2-vCPU machine before it commands again
    cfg = toy_session(V_FLUTTER - 3.0, backend=wall_backend, duration_s=12.0, limit_m=0.05, gust_rms_rad=0.01)
    params = node_parameters(cfg)
    params["plant_sim"]["wait_for_command_s"] = 60.0
    env = session_env(domain_id)
    procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(name: str, tag: str = "") -> subprocess.Popen[bytes]:
        pf = tmp_path / f"{name}.json"
        pf.write_text(json.dumps(params[name]))
        log = (tmp_path / f"{name}{tag}.log").open("wb")
        return subprocess.Popen(
            node_command(name, wall_backend, pf, tmp_path / f"{name}{tag}.summary.json",
                         realtime_priority=20),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=log,
        )

    try:
        for name in ("stopper", "controller", "plant_sim"):
            procs[name] = start(name)
        # the plant starts when the first command arrives; wait until it has run a while
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and b"started" not in _probe(tmp_path):
            time.sleep(0.2)
        time.sleep(4.0)
        procs["controller"].send_signal(signal.SIGKILL)
        procs["controller"].wait()
        time.sleep(1.0)
        procs["controller2"] = start("controller", "2")
        assert procs["plant_sim"].wait(timeout=90) == 0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    plant = json.loads((tmp_path / "plant_sim.summary.json").read_text())
    assert plant["finished"] and plant["sim_time_s"] == pytest.approx(12.0, abs=0.01)
    assert plant["command_dropouts"] >= 1 and plant["command_gap_max_ms"] > 500.0  # reported, kept running
    stopper = json.loads((tmp_path / "stopper.summary.json").read_text())
    # the supervisor's controller watchdog saw the gap and deployed (harmless below flutter); the wing above
    # flutter with the same kill is tests/safety/test_e2e_dds.py
    assert stopper["readings"] > 0 and stopper["deployed"] and stopper["cause"] == "controller_timeout"
    ctl2 = json.loads((tmp_path / "controller2.summary.json").read_text())
    assert ctl2["commands"] > 100 and ctl2["received"] > 0
    assert not (tmp_path / "controller.summary.json").exists()  # SIGKILL: no summary from the first one


def _probe(tmp_path: Path) -> bytes:
    f = tmp_path / "plant_sim.log"
    return f.read_bytes() if f.is_file() else b""


def test_stopper_cli_deploys_and_resets_a_running_session(domain_id: int, tmp_path: Path,
                                                          wall_backend: str) -> None:
    """`wingtunnel stopper deploy|reset --domain-id N` (the dds equivalent of `ros2 service call`) against
    the stopper of a running session (dds, or rclpy: our client on the wire to an rclpy service): nothing to
    reset (exit 1), manual deploy (0), reset (0)."""
    import sys

    import yaml

    # well below flutter, light gusts, the default 40 mm limit (not the toy helper's 10 mm, which a loop
    # slowed by the CLI processes reached once), and only the manual and limit triggers on: each CLI call
    # starts a Python process (about 1 s of CPU) next to the session's nodes, and on this 2-vCPU VM that has
    # stalled
    # laser or command delivery past the watchdogs' 100 ms (a genuine stall, which they reported as a
    # sensor/controller timeout deploy); this test is about the service path, not the watchdogs
    # the session runs far longer than the CLI calls need and is ended by SIGINT once they are done (a
    # session interrupted prints its summary): the calls cannot race the session's end
    cfg = toy_session(V_FLUTTER - 8.0, backend=wall_backend, duration_s=600.0, gust_rms_rad=0.002,
                      limit_m=0.04, dds={"domain_id": domain_id})
    cfg["stopper"]["safety"] = {k: {"enabled": False} for k in
                                ("sensor_watchdog", "controller_watchdog", "airspeed", "growth")}
    session_file = tmp_path / "session.yaml"
    session_file.write_text(yaml.safe_dump(json.loads(json.dumps(cfg))), encoding="utf-8")
    # the session in its own process group: whatever fails here, its node processes are stopped
    sess = subprocess.Popen([sys.executable, "-m", "wingtunnel", "session", str(session_file), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)

    def call(action: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "wingtunnel", "stopper", action, "--domain-id", str(domain_id),
             "--timeout-s", "60", "--json"], capture_output=True, text=True, timeout=180)

    try:
        first = call("reset")  # waits for the session's stopper to come up
        assert first.returncode == 1 and "nothing to reset" in first.stdout, first.stdout + first.stderr
        dep = call("deploy")
        if dep.returncode != 0:
            out_text, err = sess.communicate(timeout=120)
            events = json.loads(out_text)["nodes"]["stopper"]["events"] if out_text.strip() else err[-2000:]
            pytest.fail(f"deploy: {dep.stdout.strip()}; the session's stopper events: {events}")
        time.sleep(1.0)  # the 100 ms travel is over
        res = call("reset")
        assert res.returncode == 0 and json.loads(res.stdout)["message"] == "reset: armed", res.stdout
        sess.send_signal(signal.SIGINT)  # the session process only: it stops its nodes itself
        out_text, err = sess.communicate(timeout=120)
    finally:
        if sess.poll() is None:
            os.killpg(sess.pid, signal.SIGINT)
            try:
                sess.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(sess.pid, signal.SIGKILL)
    assert sess.returncode == 130, err[-2000:]  # interrupted, with its summary
    out = json.loads(out_text)
    assert out["interrupted"]
    events = [(e["kind"], e["cause"]) for e in out["nodes"]["stopper"]["events"]]
    assert events.index(("deploy", "manual")) < events.index(("reset", None))
    assert out["stopper_cause"] == "manual"  # the first deploy's (re-armed, the stopper may deploy again)


def test_a_subscriber_that_never_matches_delays_the_start_but_the_loop_starts_closed(
        domain_id: int, wall_backend: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The start gates wait for one more subscriber of a laser (the plant's gate) and of the command (the
    controller's) than will ever come, as when the bridge still counted for topics it reads only later. Both
    gates open at their timeout, each from its own node's start. The plant then waits for the first command
    from its gate's opening: the simulation starts with the controller commanding. Before, it started at
    once, open-loop above flutter, until the controller's gate opened (the displacement limit deployed
    0.719 s in, 4 of 4 runs of the live test)."""
    from wingtunnel.nodes import session_run

    original = session_run.expected_subscribers

    def one_too_many(*args: object, **kw: object) -> dict[str, int]:
        counts = original(*args, **kw)  # type: ignore[arg-type]
        if kw.get("publisher", "plant_sim") == "plant_sim":
            laser = sorted(t for t in counts if t.startswith("/wing/laser/"))[0]
            counts[laser] += 1
        elif kw.get("publisher") == "controller":
            counts["/wing/command"] = counts.get("/wing/command", 0) + 1
        return counts

    monkeypatch.setattr(session_run, "expected_subscribers", one_too_many)
    t0 = time.monotonic()
    s = run_session(toy_session(V_FLUTTER + 1.0, backend=wall_backend, duration_s=3.0,
                                dds={"domain_id": domain_id, "start_timeout_s": 3.0}), wall_backend)
    assert time.monotonic() - t0 > 3.0  # the gates did hold to their timeout
    assert s["nodes"]["plant_sim"]["started_with_command"], s["plant"]
    assert not s["stopper_deployed"], (s["stopper_cause"], s["stopper_deployed_at_s"])
    assert s["max_tip_displacement_m"] < 0.01
