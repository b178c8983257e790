"""``python -m wingtunnel.live``: a Foxglove bridge process for a session on dds / rclpy (tests: inproc).

Subscribes the session topics on the backend (like ``wingtunnel bag record``: keep-all readers) and serves
them with :class:`~wingtunnel.live.server.LiveServer`; a high-rate topic is read only once a client
subscribes to it (:data:`~wingtunnel.live.tap.BRIDGE_LAZY_ABOVE_HZ`). Prints one JSON line
``{"url": ...}`` on stdout once listening, runs until SIGINT/SIGTERM (or ``--duration-s`` wall seconds),
then prints ``{"sent": {...}, "errors": {...}, "read": [...], "cpu_fraction": ..., "socket_drops": ...,
"realtime": "fifo:<prio>"|"none"}`` (its own CPU and its sockets' drops from the end of its set-up, as the
recorder reports them).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from collections.abc import Sequence
from typing import Any

from wingtunnel.errors import WingtunnelError
from wingtunnel.live.server import DEFAULT_HOST, DEFAULT_PORT, LiveServer
from wingtunnel.live.tap import BRIDGE_LAZY_ABOVE_HZ, BRIDGE_POLL_PERIOD_S, attach
from wingtunnel.nodes.timing import CpuMeter

__all__ = ["SPIN_SLICE_S", "build_parser", "main"]

SPIN_SLICE_S = 0.05
"""The bridge spins the backend in slices of this length and creates newly wanted readers between them."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m wingtunnel.live",
                                description="serve a session's topics over the Foxglove WebSocket protocol")
    p.add_argument("--backend", default="dds", choices=("dds", "rclpy", "inproc"))
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="TCP port (0 = any free port)")
    p.add_argument("--host", default=DEFAULT_HOST, help="bind address (loopback only)")
    p.add_argument("--sensors", nargs="*", default=["tip_le", "tip_te", "mid_le", "mid_te"],
                   help="laser sensors (/wing/laser/<sensor>)")
    p.add_argument("--domain-id", type=int, default=None, help="DDS domain (default: the environment's)")
    p.add_argument("--use-sim-time", action="store_true", help="dds: log time from /clock")
    p.add_argument("--duration-s", type=float, default=None, help="stop after this many wall seconds")
    p.add_argument("--realtime-priority", type=int, default=0,
                   help="SCHED_FIFO priority 1..99 where permitted (0: ordinary scheduling); a session gives "
                        "its bridge 10 below its nodes, 5 below its recorder")
    p.add_argument("--receive-priority", type=int, default=0,
                   help="SCHED_FIFO priority of the DDS receive threads, set once they run (0: as the "
                        "process); a session sets them at its nodes' priority")
    return p


def _spin(backend: Any, seconds: float) -> None:
    spin_for = getattr(backend, "spin_for", None)
    if callable(spin_for):
        spin_for(seconds)
    else:
        now = getattr(backend, "now_ns", None)
        t = int(now()) if callable(now) else 0
        backend.spin(until_ns=t + int(seconds * 1e9))
        time.sleep(seconds)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from wingtunnel.nodes.lifeline import die_with_parent
    from wingtunnel.nodes.realtime import ReceiveThreads, make_realtime
    from wingtunnel.transport import create_backend

    die_with_parent()  # started by a session: stop when the session process dies
    # before any thread starts (the server's, DDS's): they inherit the policy. An ordinary-priority bridge
    # beside SCHED_FIFO nodes was starved on a loaded machine until its DDS socket overflowed, and the
    # publishers' keep-last-10 history could not repair the loss (hundreds of samples missing at the client)
    realtime = make_realtime(int(args.realtime_priority))

    options: dict[str, Any] = {}
    if args.backend == "dds":
        options["use_sim_time"] = bool(args.use_sim_time)
        if args.domain_id is not None:
            options["domain_id"] = int(args.domain_id)
    try:
        server = LiveServer(args.port, args.host)
    except WingtunnelError as exc:
        print(f"wingtunnel.live: error: {exc}", file=sys.stderr)
        return 2
    backend = create_backend(args.backend, **options)
    receive = ReceiveThreads(int(args.receive_priority))
    # the high-rate topics only once a client subscribes (as Foxglove's ROS bridge): a bridge nobody
    # watches reads ~0.2k messages a second instead of ~5k, and one watching two lasers ~2k
    # dds: taken on a timer every few ms, not one wake-up per message (BRIDGE_POLL_PERIOD_S)
    tap = attach(backend, server, sensors=args.sensors, lazy_above_hz=BRIDGE_LAZY_ABOVE_HZ,
                 poll_period_s=BRIDGE_POLL_PERIOD_S if args.backend == "dds" else None)
    stop = {"flag": False}

    def on_signal(signum: int, frame: Any) -> None:
        stop["flag"] = True
        backend_stop = getattr(backend, "stop", None)
        if callable(backend_stop):
            backend_stop()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    print(json.dumps({"url": server.url, "port": server.port}), flush=True)
    t_end = None if args.duration_s is None else time.monotonic() + float(args.duration_s)
    cpu = CpuMeter()
    try:
        while not stop["flag"] and (t_end is None or time.monotonic() < t_end):
            tap.poll()  # readers for what clients subscribed meanwhile (at most one slice late)
            _spin(backend, SPIN_SLICE_S)
            receive.raise_pending()
    finally:
        result = tap.close()
        result.update(cpu.figures())  # before the shutdown closes the sockets whose drops it counts
        server.close()
        try:
            backend.shutdown()
        except Exception:  # pragma: no cover - best effort
            pass
    result["realtime"] = realtime
    result["receive_realtime"] = receive.status
    print(json.dumps(result), flush=True)
    return 0
