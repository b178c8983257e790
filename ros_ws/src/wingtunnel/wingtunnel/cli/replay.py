"""``wingtunnel replay BAG``: feed a bag's recorded inputs to fresh nodes and compare their decisions."""

from __future__ import annotations

import argparse
import json

HELP = ("replay a bag into fresh stopper/controller nodes and compare their events with the recording "
        "(exit status 1 when they differ; 2, an error, when the bag has no message on any of the nodes' "
        "input topics)")


def _param(text: str) -> tuple[str, str, object]:
    from wingtunnel.config.schema import yaml_value
    from wingtunnel.errors import ConfigError

    try:
        key, value = text.split("=", 1)
        node, name = key.split(".", 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NODE.KEY=VALUE, got {text!r}") from None
    try:
        return node, name, yaml_value(value, key)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="bag directory (or .mcap) recorded by a session")
    p.add_argument("--nodes", default="stopper", choices=["stopper", "controller", "all"],
                   help="nodes to replay (default: stopper)")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument("--rate", type=float, default=None, help="bag time / wall time (default 1.0)")
    pace.add_argument("--fast", action="store_true", help="as fast as possible")
    p.add_argument("--backend", default="inproc", choices=["inproc", "dds"],
                   help="dds: also play every recorded message onto DDS (like ros2 bag play)")
    p.add_argument("--param", action="append", default=[], type=_param, metavar="NODE.KEY=VALUE",
                   help="override a recorded node parameter (what-if replay), "
                        "e.g. stopper.persistence_samples=8")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    from wingtunnel.bags.replay import REPLAYABLE_NODES, format_result, replay_bag

    nodes = list(REPLAYABLE_NODES) if args.nodes == "all" else [args.nodes]
    rate = None if args.fast else (1.0 if args.rate is None else args.rate)
    overrides: dict[str, dict[str, object]] = {}
    for node, key, value in args.param:
        overrides.setdefault(node, {})[key] = value
    result = replay_bag(args.bag, nodes, rate=rate, backend=args.backend, param_overrides=overrides or None)
    if args.json:
        print(json.dumps(result.as_dict()))
    else:
        print(format_result(result))
    return 0 if result.identical else 1
