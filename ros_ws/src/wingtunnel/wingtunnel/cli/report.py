"""``wingtunnel report BAG [--out DIR] [--json]``: PNG + HTML session report of a recorded bag."""

from __future__ import annotations

import argparse
import json

HELP = "plot a recorded session (PNG + HTML: airspeed, lasers, commands, stopper, PSD, loop timing)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + .mcap) or a .mcap file")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output directory for report.png and report.html (default: the bag directory)")
    p.add_argument("--no-model-modes", action="store_true",
                   help="do not load the bag's model to mark its modes on the PSD")
    p.add_argument("--json", action="store_true", help="print the paths and the summary as one JSON object")


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from wingtunnel.report import write_report

    if args.out is not None:
        from wingtunnel.cli._options import output_dir

        output_dir(args.out, "--out")
    result = write_report(args.bag, args.out, model_modes=not args.no_model_modes)
    if args.json:
        print(json.dumps(result.as_dict()))
    else:
        s = result.summary
        deploy = (f"stopper deployed at {s['stopper_deploy_t_s']:.3f} s ({s['stopper_cause']})"
                  if s["stopper_deployed"] else "stopper not deployed")
        print(f"report: {result.png}\n        {result.html}\n{s['duration_s']:.2f} s, {deploy}")
    return 0
