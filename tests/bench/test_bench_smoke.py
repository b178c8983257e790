"""Smoke test of ``wingtunnel bench --quick --json``: it runs and prints the JSON contract with numbers.

The figures themselves are not asserted (they depend on the machine and its load); the goal verdicts are
checked against the bounds of issues 7 and 13 written out here, independently of wingtunnel.bench.goals.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import psutil
import pytest

REPO = Path(__file__).resolve().parents[2]

CONTRACT = {
    "controller_step_us": ("p50", "p99", "max"),
    "controller_step_floor_us": ("p50", "p99"),
    "lockstep_speed_x": ("no_recording", "recording", "numpy_floor", "numpy_floor_session_rates",
                         "numpy_floor_with_messages", "dlsim", "forced_response"),
    "design_s": ("ours", "python_control"),
}
LOOP_KEYS = ("jitter_p99_us", "deadline_miss_fraction", "latency_p99_us")
NODES = ("plant_sim", "controller", "stopper")


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v))


@pytest.fixture(scope="module")
def quick_result() -> dict:
    env = dict(os.environ)
    env.setdefault("PYTHONPATH", str(REPO / "ros_ws" / "src" / "wingtunnel"))
    proc = subprocess.run(
        [sys.executable, "-m", "wingtunnel", "bench", "--quick", "--json"],
        capture_output=True, text=True, timeout=300, env=env, cwd=REPO, check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, "--json prints exactly one JSON object on stdout"
    assert "bench:" in proc.stderr  # progress lines go to stderr
    return json.loads(lines[0])


@pytest.mark.dds
@pytest.mark.slow
def test_quick_json_contract(quick_result: dict) -> None:
    r = quick_result
    for key, fields in CONTRACT.items():
        for f in fields:
            assert _number(r[key][f]), (key, f, r[key].get(f))
    assert _number(r["sweep_400_s"]) and r["sweep_400_s"] > 0
    from wingtunnel.security.session import secure_binding

    secure = secure_binding() is not None
    assert set(r["dds_loop"]) == {"500", "1000", "500_foxglove"} | ({"500_secure"} if secure else set())
    cost = r["security_cost"]
    if secure:  # issue 15: the same default session with DDS Security, side by side
        assert r["dds_loop"]["500_secure"]["secure"] is True and r["dds_loop"]["500"]["secure"] is False
        assert set(cost["cpu_fraction_secure"]) == set(cost["cpu_fraction_open"]) == {*NODES, "recorder"}
        assert cost["cpu_total_secure"] == pytest.approx(sum(cost["cpu_fraction_secure"].values()))
        assert _number(cost["latency_p99_us_secure"]) and cost["latency_p99_us_secure"] > 0
        assert cost["messages_lost_secure"] is not None
    else:
        assert "skipped" in cost
    fg = r["dds_loop"]["500_foxglove"]
    # the live-view run: the bridge's CPU is counted; a client got tip laser samples, checked against the bag
    assert set(fg["cpu_fraction"]) == {*NODES, "recorder", "foxglove_bridge"}
    assert set(fg["foxglove_client"]["topics"]) == {"/wing/laser/tip_le", "/wing/laser/tip_te"}
    assert fg["foxglove_client"]["error"] is None
    assert fg["foxglove_received"] > 0 and fg["foxglove_missing"] >= 0
    assert fg["cpu_floor_fraction"] == r["dds_loop"]["500"]["cpu_floor_fraction"]  # the same session's floors
    for rate, loop in r["dds_loop"].items():
        for f in LOOP_KEYS:
            assert _number(loop[f]), (rate, f)
        assert 0.0 <= loop["deadline_miss_fraction"] <= 1.0
        # the machine's CPU from the tasks' own times holds at least the nodes' (each ran the session through)
        assert loop["machine_busy_cores"] * loop["session_wall_s"] >= 0.8 * loop["duration_s"] * sum(
            loop["cpu_fraction"].values()), rate
        assert loop["periods"] > 0  # the controller loop really ran
        # a deploy says why and when (the session summary's cause and time)
        assert (loop["stopper_cause"] is None) == (loop["stopper_deployed_at_s"] is None) == (
            not loop["stopper_deployed"]), rate
        if rate in ("500_foxglove", "500_secure"):
            continue
        # issue 13: each process's CPU beside its DDS floor (same keys), the recorder included
        assert not loop["floor_failures"], loop["floor_failures"]
        assert set(loop["cpu_fraction"]) == set(loop["cpu_floor_fraction"]) == {*NODES, "recorder"}
        for k, v in loop["cpu_floor_fraction"].items():
            assert _number(v) and 0.0 < v < 2.0, (rate, k, v)
            assert loop["floor"][k]["taken"] > 0 or (k == "plant_sim" and loop["floor"][k]["written"] > 0)
        # the floor's bare processes took every sample their node would have (same topics and rates)
        assert loop["floor"]["recorder"]["taken"] > loop["floor"]["controller"]["taken"]
        assert loop["messages_recorded"] <= loop["messages_published"] + 10  # published counts are known
        assert loop["messages_lost"] == sum(max(0, t["published"] - t["recorded"]) for t in loop["topics"]
                                            if t["published"] is not None)
    for node in NODES:
        assert _number(r["peak_rss_mb"][node]) and r["peak_rss_mb"][node] > 0
    # each node's CPU split by thread: its own Python (main) and the DDS library's threads, summing to the
    # process's CPU as psutil measured it (10 ms ticks per thread over a 2 s run)
    loop = r["dds_loop"]["500"]
    for node in NODES:
        threads = loop["cpu_threads"][node]
        assert threads["main"] > 0.0, (node, threads)
        assert any(k.startswith("recv") for k in threads), (node, threads)  # Cyclone's receive thread
        assert sum(threads.values()) == pytest.approx(loop["cpu_fraction"][node], abs=0.05), (node, threads)
    # the lockstep bound: the floor at session rates plus the session's messages alone, timed in the same run
    ls, info = r["lockstep_speed_x"], r["lockstep_info"]
    assert ls["numpy_floor_with_messages"] < ls["numpy_floor_session_rates"]
    assert r["lockstep_ratio_to_floor"]["floor_with_messages"] == pytest.approx(
        ls["numpy_floor_with_messages"] / ls["numpy_floor_session_rates"])
    assert info["messages_per_s"] > 5000 and info["deliveries_per_s"] > info["messages_per_s"]
    assert 0.0 < r["machine_busy_cores"] <= 1.05 * psutil.cpu_count()
    assert len(r["load_avg_before"]) == 3 and all(_number(x) for x in r["load_avg_before"])
    assert r["quick"] is True


@pytest.mark.dds
@pytest.mark.slow
def test_the_report_names_a_deploy_and_its_cause(quick_result: dict) -> None:
    import copy

    from wingtunnel.bench.goals import format_report

    r = copy.deepcopy(quick_result)
    r["dds_loop"]["1000"].update(stopper_deployed=True, stopper_cause="controller_timeout",
                                 stopper_deployed_at_s=7.25)
    lines = [ln for ln in format_report(r).splitlines() if "DEPLOYED" in ln]
    assert len(lines) == 1 and "controller_timeout" in lines[0] and "7.25 s" in lines[0]
    assert "DEPLOYED" not in format_report(quick_result) or any(
        d["stopper_deployed"] for d in quick_result["dds_loop"].values())


@pytest.mark.dds
@pytest.mark.slow
def test_quick_goal_verdicts_follow_the_issue_bounds(quick_result: dict) -> None:
    r = quick_result
    loop = r["dds_loop"]["1000"]
    floor = r["lockstep_speed_x"]["numpy_floor_session_rates"]
    expected = {
        "dds 1 kHz deadline misses": loop["deadline_miss_fraction"] < 0.005,
        "dds 1 kHz period jitter p99": loop["jitter_p99_us"] < 200.0,
        "dds 1 kHz sample-to-command latency p99": loop["latency_p99_us"] < 1000.0,
        "lockstep without recording / numpy floor at session rates":
            r["lockstep_speed_x"]["no_recording"] >= 0.5 * floor,
        "lockstep with recording / numpy floor at session rates":
            r["lockstep_speed_x"]["recording"] >= 0.3 * floor,
        "controller step p99": r["controller_step_us"]["p99"] < 50.0,
        "controller step / numpy floor (p50)":
            r["controller_step_us"]["p50"] / r["controller_step_floor_us"]["p50"] < 3.0,
    }
    for key, label, misses in (("500", "dds 500 Hz", 0.001), ("1000", "dds 1 kHz", 0.005)):
        d = r["dds_loop"][key]
        expected[f"{label} deadline misses"] = d["deadline_miss_fraction"] < misses
        expected[f"{label} all processes CPU, recorder on"] = sum(d["cpu_fraction"].values()) <= 1.0
        expected[f"{label} worst node CPU / its DDS floor"] = all(
            d["cpu_fraction"][k] <= 3.0 * v for k, v in d["cpu_floor_fraction"].items())
        expected[f"{label} messages lost (published - recorded)"] = d["messages_lost"] == 0
    expected["foxglove client: tip laser samples it did not get"] = (
        r["dds_loop"]["500_foxglove"]["foxglove_missing"] == 0)
    got = {g["goal"]: g["verdict"] for g in r["goals"]}
    assert got["dds 500 Hz 60 s deadline misses"] == "n/a"  # the minute-long run is not in --quick
    for name, ok in expected.items():
        assert got[name] == ("PASS" if ok else "MISS"), name


def test_peak_rss_is_at_least_the_current_rss() -> None:
    from wingtunnel.bench.node_probe import peak_rss_mb

    assert peak_rss_mb() >= psutil.Process().memory_info().rss / 2**20 * 0.99


def test_tick_misses_counts_a_constructed_schedule() -> None:
    """1000 periods of 1 ms, ticks 5 us after each deadline; two periods without a tick, one tick that
    ends 1.2 ms after it started (past its period), one tick 400 us late that still ends in time."""
    import numpy as np

    from wingtunnel.bench.node_probe import tick_misses

    P = 1_000_000
    k = np.array([i for i in range(1000) if i not in (100, 101)])
    start = 7_000_000_000 + k * P + 5_000
    start[k == 500] += 400_000
    end = start + 150_000
    end[k == 200] = start[k == 200] + 1_200_000
    r = tick_misses(start.astype(np.int64), end.astype(np.int64), P)
    assert r["periods"] == 1000
    assert r["skipped"] == 2
    assert r["overruns"] == 1
    assert r["miss_fraction"] == 3 / 1000


def test_tick_misses_with_timer_deadlines() -> None:
    """Deadlines given: the timer jumped two deadlines once (skipped 2), one callback ended past its next
    deadline (overrun), one started 1.5 periods late but the timer had not skipped (counted as overrun: it
    ended after the next deadline)."""
    import numpy as np

    from wingtunnel.bench.node_probe import tick_misses

    P = 2_000_000
    k = np.array([i for i in range(500) if i not in (50, 51)])
    due = 10**9 + k * P
    start = due + 8_000
    end = start + 120_000
    end[k == 100] = due[k == 100] + P + 1
    start[k == 300] = due[k == 300] + 3 * P // 2
    end[k == 300] = start[k == 300] + 120_000
    r = tick_misses(start, end, P, due)
    assert r["source"] == "timer deadlines"
    assert (r["periods"], r["skipped"], r["overruns"]) == (500, 2, 2)


def test_foxglove_client_comparison_counts_missing_and_duplicate_samples() -> None:
    """Published stamps 0..99 ms; the client got 10..90 ms without 50 and 51, and 70 twice: its window is
    10..90 (81 published), 2 missing, 1 duplicate; a topic it got nothing of has no window."""
    from wingtunnel.bench.foxglove_client import compare_with_published

    ms = 1_000_000
    published = {"/a": [k * ms for k in range(100)], "/b": [k * ms for k in range(100)]}
    got = [k * ms for k in range(10, 91) if k not in (50, 51)] + [70 * ms]
    r = compare_with_published({"/a": got, "/b": []}, published)
    assert r["/a"] == {"received": 80, "published_in_window": 81, "missing": 2, "duplicates": 1,
                       "window_s": 0.08}
    assert r["/b"]["received"] == 0 and r["/b"]["missing"] is None


def test_foxglove_client_subscribes_again_when_the_server_refuses_a_fresh_channel() -> None:
    """The Foxglove SDK server can answer a subscribe sent right after a channel's advertise with
    ``Unknown channel ID`` (seen in 2 of 3 bench runs: the client then got nothing of that topic). A fake
    server that refuses channel 2 once: the client subscribes to it again and gets both topics."""
    import asyncio
    import json
    import struct
    import threading

    import websockets
    from websockets.asyncio.server import serve

    from wingtunnel.bench.foxglove_client import FoxgloveCounter
    from wingtunnel.msgs.cdr import encoder
    from wingtunnel.nodes import messages as mk

    topics = {1: "/wing/laser/tip_le", 2: "/wing/laser/tip_te"}
    enc = encoder("sensor_msgs/msg/Range")
    refused: list[int] = []
    ready = threading.Event()
    port: list[int] = []
    stop: list[asyncio.Event] = []

    async def handler(ws: websockets.asyncio.server.ServerConnection) -> None:
        await ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": cid, "topic": t, "encoding": "cdr", "schemaName": "sensor_msgs/msg/Range",
             "schemaEncoding": "ros2msg", "schema": ""} for cid, t in topics.items()]}))
        subscribed: dict[int, int] = {}  # channel -> subscription id
        async for text in ws:
            op = json.loads(text)
            for sub in op["subscriptions"]:
                if sub["channelId"] == 2 and not refused:
                    refused.append(2)
                    status = {"op": "status", "level": 2, "message": "Unknown channel ID: 2"}
                    await ws.send(json.dumps(status))
                else:
                    subscribed[sub["channelId"]] = sub["id"]
            if len(subscribed) == 2:
                for k in range(5):
                    for sid in subscribed.values():
                        data = enc(mk.range_msg(k * 1_000_000, "laser", 0.1, 0.05, 0.15))
                        await ws.send(b"\x01" + struct.pack("<IQ", sid, k) + data)
                await ws.close()
                return

    async def main() -> None:
        stop.append(asyncio.Event())
        async with serve(handler, "127.0.0.1", 0) as server:
            port.append(next(iter(server.sockets)).getsockname()[1])
            ready.set()
            await stop[0].wait()

    loop = asyncio.new_event_loop()
    th = threading.Thread(target=loop.run_until_complete, args=(main(),), daemon=True)
    th.start()
    assert ready.wait(10)
    client = FoxgloveCounter(f"ws://127.0.0.1:{port[0]}", list(topics.values()), connect_timeout_s=10)
    client.start()
    client.join(10)
    loop.call_soon_threadsafe(stop[0].set)
    th.join(5)
    assert client.error is None
    assert refused == [2] and client.resubscribed == 1
    assert client.stamps == {t: [k * 1_000_000 for k in range(5)] for t in topics.values()}


def test_the_bench_sessions_run_the_default_sessions_controller(tmp_path: Path) -> None:
    """The sessions the bench measures are the default session: the same configuration but for the saved
    schedule file, and that schedule is the controller design a default session makes at start (``rho``
    auto, each grid point choosing its own weight). Before, the bench designed with a fixed rho of 1e-4,
    the design default before ``rho: auto`` became the session's."""
    from wingtunnel.bench.common import AIRSPEED_M_S, Fixture
    from wingtunnel.config.session import load_session, node_parameters
    from wingtunnel.control.schedule import load_schedule

    fx = Fixture(quick=True, workdir=tmp_path)
    sched, path = fx.schedule(500.0)
    cfg = fx.session_config("dds", 5.0, 500.0)
    default = load_session(None, {"backend": "dds", "duration_s": 5.0,
                                  "controller": {"schedule_airspeeds_m_s": [AIRSPEED_M_S]}})
    assert cfg["controller"]["schedule_file"] == str(path)
    cfg["controller"]["schedule_file"] = ""
    cfg["bag"] = default["bag"]
    assert cfg == default
    assert default["controller"]["rho"] == "auto"
    # the saved file is the node's own design of the default parameters: rho chosen per point and
    # configuration (the header records the choices), the session's grid and actuators
    saved = load_schedule(path)
    assert "rho_auto" in saved.header and "rho_auto" in sched.header
    params = node_parameters(default, fx.sensors)["controller"]
    assert list(saved.airspeeds_m_s) == params["schedule_airspeeds_m_s"] == [AIRSPEED_M_S]
    assert list(saved.actuators) == params["actuators"]
    assert set(saved.header["configurations"]) == {"stowed", "deployed"}
