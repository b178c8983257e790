"""``wingtunnel bag info|export|repair|record``: tools for session bags (rosbag2 directories with MCAP)."""

from __future__ import annotations

import argparse
import json
import sys

HELP = "bag tools: info (topics, counts, rates), export --csv, repair a killed recording, record (dds)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="bag_command", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="topics, types, counts, rates and duration (like ros2 bag info)")
    info.add_argument("bag", help="bag directory (metadata.yaml + .mcap) or .mcap file")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    exp = sub.add_parser("export", help="export messages, one CSV per topic with flat columns (a topic of a "
                         "type outside the Jazzy typestore is skipped with a warning, or an error if named "
                         "with --topics)")
    exp.add_argument("bag")
    exp.add_argument("--csv", required=True, metavar="DIR", help="output directory for the CSV files")
    exp.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics (default: all)")
    exp.add_argument("--json", action="store_true", help="print {topic: csv path} as JSON")
    rep = sub.add_parser("repair",
                         help="rebuild a complete bag (mcap + metadata.yaml) from a killed recording; "
                         "a complete file only gets a missing or unreadable metadata.yaml written anew")
    rep.add_argument("bag", help="bag directory")
    rep.add_argument("--no-keep-partial", action="store_true",
                     help="delete the torn original instead of keeping it as <file>.partial")
    rep.add_argument("--force", action="store_true", help="rewrite even a complete file")
    rep.add_argument("--json", action="store_true")
    rec = sub.add_parser("record", help="record session topics from DDS into a bag (own process, like "
                         "ros2 bag record); prints the per-topic counts at the end")
    rec.add_argument("bag", help="bag directory to create")
    rec.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics (default: the session topic table)")
    rec.add_argument("--sensors", nargs="*", default=None, metavar="SENSOR",
                     help="laser sensor names for /wing/laser/<sensor>")
    rec.add_argument("--duration-s", type=float, default=None, help="stop after this long (wall clock)")
    rec.add_argument("--backend", default="dds", choices=["dds", "rclpy", "inproc"], help="transport backend")
    rec.add_argument("--use-sim-time", action="store_true",
                     help="receive times from /clock (default: system clock, as ros2 bag record)")
    rec.add_argument("--domain-id", type=int, default=None, help="DDS domain (default: ROS_DOMAIN_ID)")
    rec.add_argument("--node-params", nargs="*", default=[], metavar="NODE=FILE.json",
                     help="parameters of the session's nodes, stored in the bag for `wingtunnel replay`")
    rec.add_argument("--realtime-priority", type=int, default=0, metavar="P",
                     help="SCHED_FIFO priority 1..99 where permitted, set before any thread starts "
                     "(0: ordinary)")
    rec.add_argument("--receive-priority", type=int, default=0, metavar="P",
                     help="SCHED_FIFO priority of the DDS receive threads, set once they run (0: as the "
                     "process); a session sets them above its nodes so that a busy machine delays the "
                     "recording instead of overflowing its socket")
    rec.add_argument("--json", action="store_true", help="print the final counts as one JSON object")


def run(args: argparse.Namespace) -> int:
    if args.bag_command == "info":
        from wingtunnel.bags.info import bag_info, format_info
        info = bag_info(args.bag)
        print(json.dumps(info) if args.json else format_info(info))
        return 0
    if args.bag_command == "export":
        from wingtunnel.bags.export import export_csv
        from wingtunnel.cli._options import output_dir

        output_dir(args.csv, "--csv")

        def warn(line: str) -> None:
            print(f"wingtunnel bag export: warning: {line}", file=sys.stderr)

        paths = export_csv(args.bag, args.csv, args.topics, warn=warn)
        if args.json:
            print(json.dumps({t: str(p) for t, p in paths.items()}))
        else:
            for t, p in paths.items():
                print(f"{t} -> {p}")
        return 0
    if args.bag_command == "repair":
        from wingtunnel.bags.repair import repair_bag
        report = repair_bag(args.bag, keep_partial=not args.no_keep_partial, force=args.force)
        if args.json:
            print(json.dumps(report.as_dict()))
        elif not report.repaired and report.metadata_rewritten:
            print(f"{report.bag_dir}: {report.mcap_file} is complete ({report.messages_recovered} messages); "
                  f"metadata.yaml rewritten ({report.metadata_rewritten})")
        elif not report.repaired:
            print(f"{report.bag_dir}: {report.mcap_file} is complete ({report.messages_recovered} messages); "
                  "nothing to repair")
        elif report.was_complete:  # --force on a complete file: read to its end, nothing discarded
            print(f"{report.bag_dir}: rewrote {report.mcap_file}, which was complete "
                  f"({report.messages_recovered} messages, nothing discarded)")
        else:
            print(f"{report.bag_dir}: recovered {report.messages_recovered} messages "
                  f"(discarded {report.bytes_discarded} bytes of torn tail: {report.tail_error or 'none'})")
            for t, n in sorted(report.counts.items()):
                print(f"  {t}: {n}")
            if report.partial_kept:
                print(f"  original kept as {report.partial_kept}")
        return 0
    if args.bag_command == "record":
        from wingtunnel.bags.recorder import record_main
        return record_main(args)
    print(f"unknown bag action {args.bag_command}", file=sys.stderr)  # pragma: no cover
    return 2
