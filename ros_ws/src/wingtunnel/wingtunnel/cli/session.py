"""``wingtunnel session``: run a closed-loop wind-tunnel session (plant, controller, stopper), record it."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

HELP = "run a closed-loop session (plant_sim, controller, stopper; separate processes on dds) and record it"

GUSTS = ("none", "white", "dryden", "one-minus-cosine", "sine")
DEFAULT_HOST = "127.0.0.1"  # wingtunnel.live.server.DEFAULT_HOST (not imported: --help stays fast)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "session",
        nargs="?",
        metavar="SESSION.yaml",
        help="session file (default: the built-in session-default)",
    )
    p.add_argument(
        "--backend",
        choices=["auto", "dds", "inproc", "rclpy"],  # the session schema's backend choices (tested)
        default=None,
        help="transport (default: the file's; auto = rclpy where it imports, else dds)",
    )
    p.add_argument("--duration-s", type=float, default=None, metavar="S", help="session length")
    p.add_argument("--controller", choices=["off", "lqg"], default=None, help="controller on (lqg) or off")
    p.add_argument("--actuators", default=None, metavar="A,...", help="actuator set, e.g. piezo_inboard,flap")
    p.add_argument("--rho", default=None, metavar="RHO",
                   help="control weight of the design at start: auto (default) or a number > 0")
    air = p.add_mutually_exclusive_group()
    air.add_argument("--airspeed-m-s", type=float, default=None, metavar="U", help="constant airspeed")
    air.add_argument("--ramp-m-s", default=None, metavar="U0:U1", help="airspeed ramp over the session")
    p.add_argument("--gust", choices=GUSTS, default=None, help="gust type")
    p.add_argument("--seed", type=int, default=None, help="seed of gusts and sensor noise")
    p.add_argument(
        "--bag", default=None, metavar="DIR",
        help="record the bag in DIR (default: the file's; ./bags/<YYYYmmdd-HHMMSS>)"
    )
    p.add_argument("--no-bag", action="store_true", help="do not record")
    p.add_argument(
        "--report", action="store_true", help="write a report (PNG + HTML) from the bag afterwards"
    )
    p.add_argument("--report-out", default=None, metavar="DIR",
                   help="report directory, with --report (default: the bag's)")
    p.add_argument(
        "--foxglove",
        nargs="?",
        const=8765,
        type=int,
        default=None,
        metavar="PORT",
        help="live view: serve the session to Foxglove on ws://HOST:PORT (default 8765)",
    )
    p.add_argument("--foxglove-host", default=None, metavar="HOST",
                   help="live view address, with --foxglove: a loopback one (default 127.0.0.1)")
    p.add_argument("--secure", default=None, metavar="KEYSTORE",
                   help="DDS Security: every process in its enclave of KEYSTORE, enforced (dds backend, "
                   "after ./dev.sh setup --secure, or rclpy; not inproc)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Session-file overrides for the command-line options given."""
    from wingtunnel.errors import ConfigError

    o: dict[str, Any] = {}
    if args.duration_s is not None:
        o["duration_s"] = args.duration_s
    if args.backend is not None:
        o["backend"] = args.backend
    if args.seed is not None:
        o["seed"] = args.seed
    ctl: dict[str, Any] = {}
    if args.controller is not None:
        ctl["enabled"] = args.controller == "lqg"
    if args.actuators is not None:
        ctl["actuators"] = [a.strip() for a in args.actuators.split(",") if a.strip()]
        if not ctl["actuators"]:
            raise ConfigError("--actuators: expected a comma-separated list of actuator names")
    if args.rho is not None:
        ctl["rho"] = args.rho
    if ctl:
        o["controller"] = ctl
    if args.airspeed_m_s is not None:
        o["airspeed"] = {"kind": "constant", "airspeed_m_s": args.airspeed_m_s}
    if args.ramp_m_s is not None:
        try:
            u0, u1 = (float(x) for x in args.ramp_m_s.split(":"))
        except ValueError:
            raise ConfigError(f"--ramp-m-s: expected U0:U1 in m/s, got {args.ramp_m_s!r}") from None
        o["airspeed"] = {
            "kind": "ramp",
            "start_m_s": u0,
            "end_m_s": u1,
            "ramp_start_s": 0.0,
            "ramp_end_s": -1.0,
        }  # -1: the session duration, filled in below
    if args.gust is not None:
        o["gust"] = {"type": args.gust}
    bag: dict[str, Any] = {}
    if args.bag is not None:  # where to record: also when the file records no bag
        bag["dir"] = args.bag
        bag["enabled"] = True
    if args.no_bag:
        bag["enabled"] = False
    if bag:
        o["bag"] = bag
    if args.secure is not None:
        o["security"] = {"keystore": args.secure}
    return o


def check_options(args: argparse.Namespace) -> None:
    """Refuse options that contradict each other or apply only with another one, before anything starts
    (they were ignored, or --no-bag --report ran the whole session to say there was no report)."""
    from wingtunnel.errors import ConfigError

    if args.no_bag and args.bag is not None:
        raise ConfigError(f"--bag {args.bag}: contradicts --no-bag")
    if args.no_bag and args.report:
        raise ConfigError("--report: needs the session's bag, and --no-bag records none")
    if args.report_out is not None and not args.report:
        raise ConfigError(f"--report-out {args.report_out}: applies with --report only")
    if args.foxglove_host is not None and args.foxglove is None:
        raise ConfigError(f"--foxglove-host {args.foxglove_host}: applies with --foxglove only")
    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        raise ConfigError(f"--foxglove {args.foxglove}: expected a port 0..65535")
    if args.foxglove_host is not None:
        from wingtunnel.live.server import is_loopback

        if not is_loopback(args.foxglove_host):
            raise ConfigError(f"--foxglove-host {args.foxglove_host}: expected a loopback address "
                              "(127.0.0.1, ::1, localhost): the live view has no authentication")
    if args.report_out is not None:
        from wingtunnel.cli._options import output_dir

        output_dir(args.report_out, "--report-out")


def resolve_backend(name: str) -> str:
    if name != "auto":
        return name
    from wingtunnel.transport import rclpy_available

    return "rclpy" if rclpy_available() else "dds"


class _Bar:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self) -> None:
        self.enabled = sys.stderr.isatty()

    def __call__(self, t_s: float, total_s: float) -> None:
        if not self.enabled:
            return
        f = 0.0 if total_s <= 0 else min(1.0, t_s / total_s)
        n = int(f * 30)
        sys.stderr.write(f"\rsession [{'#' * n}{'.' * (30 - n)}] {t_s:6.1f}/{total_s:.1f} s")
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _stopper_text(s: dict[str, Any]) -> str:
    if not s["stopper_deployed"]:
        return "not deployed"
    at = s["stopper_deployed_at_s"]
    text = ("deployed" if at is None else f"deployed at {at:.3f} s") + f" ({s.get('stopper_cause')})"
    latency = s.get("detection_latency_s")
    return text if latency is None else text + f", detection latency {latency:.3f} s"


def _tip_text(s: dict[str, Any]) -> str:
    mx, rms = s["max_tip_displacement_m"], s["rms_tip_displacement_m"]
    if mx is None or rms is None:
        return f"  tip displacement: {s.get('tip_note') or 'no tip figure (the plant reported none)'}"
    return f"  tip displacement: max {mx * 1e3:.3f} mm, rms {rms * 1e3:.3f} mm"


def _db(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.1f} dB"


def _suppression_text(sup: dict[str, Any]) -> str:
    w = sup["window_s"]
    head = f"suppression ({sup['airspeed_m_s'] or 0:.1f} m/s, {w[0]:.1f}-{(w[1] or 0):.1f} s): "
    parts = []
    for key, label, tol in (("tip", "tip RMS", "tip"), ("mode1", "mode-1 RMS", "mode1")):
        rms = sup[f"{key}_rms_m" if key == "tip" else "mode1_rms"]
        red = sup[f"{key}_reduction_db"]
        t = sup["tolerance_db"].get(tol)
        def mm(x: float | None) -> str:
            return "n/a" if x is None else f"{x * 1e3:.3f} mm"
        pc = rms["predicted_closed_loop"]
        if rms["measured"] is None and pc is None and rms["predicted_open_loop"] is None:
            parts.append(f"{label} n/a")  # the notes say why
            continue
        pred = f"predicted {mm(pc)} closed / {mm(rms['predicted_open_loop'])} open loop" if pc is not None \
            else f"predicted {mm(rms['predicted_open_loop'])} open loop"
        parts.append(f"{label} {mm(rms['measured'])} ({pred}), reduction {_db(red['measured'])} measured / "
                     f"{_db(red['predicted'])} predicted" + ("" if t is None else f" (+/-{t:.1f})"))
    sat = sup.get("saturated_fraction")
    text = head + "; ".join(parts)
    if sat is not None:
        text += f"; actuators limited {100 * sat:.2f} % of steps"
    return text + "".join(f"\n    note: {n}" for n in sup.get("notes") or [])


def _trigger_text(c: dict[str, Any]) -> str:
    """On a wall clock: the share of commands that went out as their samples came in (the rest waited for
    their period's deadline: a sample late or rejected); nothing on simulated time."""
    on, late = int(c.get("commands_on_samples") or 0), int(c.get("commands_at_deadline") or 0)
    if on + late == 0:
        return ""
    return f", {100.0 * on / (on + late):.1f} % of commands sent on their samples ({late} at the deadline)"


def format_summary(s: dict[str, Any]) -> str:
    c = s["controller"]
    lines = [
        f"session on {s['backend']}: model {s['model']}, {s['duration_s']:.2f} s"
        + (" (interrupted: stopped before its end)" if s.get("interrupted") else ""),
        _tip_text(s),
        "  stopper: " + _stopper_text(s),
        f"  controller ({c['mode']}): {c['rate_hz']:.1f} Hz, {c['deadline_misses']} deadline misses, "
        f"jitter p99 {c['jitter_p99_us']:.0f} us, latency p99 {c['latency_p99_us']:.0f} us, "
        f"{c['rejects']} rejected readings" + _trigger_text(c),
        f"  bag: {s['bag']}",
    ]
    sup = s.get("suppression")
    if sup:
        lines.append("  " + _suppression_text(sup))
    rows = s.get("topics") or []
    pub = sum(r["published"] or 0 for r in rows if r.get("published") is not None)
    rec = sum(r["recorded"] for r in rows)
    drop = sum(r["dropped"] or 0 for r in rows if r.get("dropped") is not None)
    if rows:
        lines.append(f"  recorded {rec} messages of {pub} published ({drop} dropped)")
    sock = (s.get("recorder") or {}).get("socket_drops")
    if sock:  # the likeliest cause of a loss: the recorder did not get a core before its socket filled
        lines.append(f"  the recorder's sockets overflowed: the kernel dropped {sock} datagrams (a loaded "
                     "machine; DDS repairs only what the writers' history still holds)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from wingtunnel.config.session import load_session
    from wingtunnel.errors import ConfigError
    from wingtunnel.nodes.session_run import run_session

    check_options(args)
    o = overrides_from_args(args)
    ramp = o.get("airspeed", {}).get("ramp_end_s") == -1.0
    if ramp:
        o["airspeed"]["ramp_end_s"] = 1.0
    cfg = load_session(args.session, o)
    if ramp:
        cfg["airspeed"]["ramp_end_s"] = cfg["duration_s"]
    if args.report and not cfg["bag"]["enabled"]:
        raise ConfigError("--report: needs the session's bag, and the session file records none "
                          "(bag.enabled: false; give --bag DIR)")
    backend = resolve_backend(cfg["backend"])
    from wingtunnel.nodes.session_run import limit_warnings

    warnings = limit_warnings(cfg)
    for w in warnings:
        print(f"wingtunnel session: warning: {w}", file=sys.stderr)
    bar = _Bar()
    try:
        live = None if args.foxglove is None else (args.foxglove, args.foxglove_host or DEFAULT_HOST)
        summary = run_session(cfg, backend, progress=bar, live=live)
    finally:
        bar.done()
    if args.report:
        if summary["bag"] is None:
            print("wingtunnel session: no report without a bag (--no-bag)", file=sys.stderr)
        else:
            from wingtunnel.report import write_report

            res = write_report(summary["bag"], args.report_out)
            summary["report"] = {"png": str(res.png), "html": str(res.html)}
    if warnings:
        summary["warnings"] = warnings
    if args.json:
        print(json.dumps(summary))
    else:
        print(format_summary(summary))
    return 130 if summary.get("interrupted") else 0
