"""Rebuild a complete bag from a recording that was killed (no summary, no ``metadata.yaml``).

A :class:`~wingtunnel.bags.writer.BagWriter` closes a chunk at least every ``chunk_interval_s`` of log time; a
process killed with SIGKILL leaves the header and every finished chunk on disk, and a torn tail.
:func:`repair_bag` reads the file sequentially up to the last complete chunk, writes a new complete MCAP
(same schemas, channel metadata and messages, a ``rosbag2`` record, summary and Statistics) and
``metadata.yaml``. The torn original is kept beside it as ``<file>.partial`` unless ``keep_partial=False``
(``<file>.partial.1`` ... when an earlier repair's ``.partial`` is there: that one is never replaced).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.records import Channel, Schema

from wingtunnel.bags.metadata import METADATA_FILENAME, REPAIR_HINT, load_metadata, qos_from_rosbag2
from wingtunnel.bags.reader import TolerantScan, iter_records_tolerant, not_mcap_reason
from wingtunnel.bags.writer import BagWriter, mcap_path_of
from wingtunnel.errors import ConfigError
from wingtunnel.transport.port import QoS

__all__ = ["RepairReport", "repair_bag"]


@dataclass
class RepairReport:
    """What :func:`repair_bag` did."""

    bag_dir: str
    mcap_file: str
    was_complete: bool
    repaired: bool
    messages_recovered: int
    counts: dict[str, int] = field(default_factory=dict)
    bytes_discarded: int = 0
    tail_error: str = ""
    partial_kept: str = ""
    metadata_rewritten: str = ""
    """Why ``metadata.yaml`` of a complete file was (re)written: it was missing or unreadable."""

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


def _storage_file(bag_dir: Path) -> Path:
    expected = mcap_path_of(bag_dir)
    if expected.exists():
        return expected
    files = sorted(bag_dir.glob("*.mcap"))
    if len(files) != 1:
        raise ConfigError(f"bag {str(bag_dir)!r}: expected one .mcap file, found {len(files)}")
    return files[0]


def repair_bag(bag_dir: Path | str, *, keep_partial: bool = True, force: bool = False) -> RepairReport:
    """Make ``bag_dir`` a complete bag again; returns what was recovered.

    A file that already ends with a footer is left alone (only a missing or unreadable ``metadata.yaml`` is
    written anew), unless ``force``.
    """
    bag = Path(bag_dir)
    if not bag.is_dir():
        raise ConfigError(f"bag {str(bag)!r}: not a bag directory")
    src = _storage_file(bag)
    wrong = not_mcap_reason(src)
    if wrong:  # not a torn recording: "repairing" it would make an empty bag (and drop the file)
        raise ConfigError(f"bag {str(bag)!r}: {src.name} is {wrong}; nothing to repair, the file is left "
                          f"as it is")
    scan = TolerantScan({}, {}, [], False, 0)
    probe = sum(1 for _ in iter_records_tolerant(src, scan))
    if scan.complete and not force:
        report = RepairReport(str(bag), src.name, True, False, probe)
        problem = _metadata_problem(bag)
        if problem:  # an unreadable metadata.yaml is as good as none: written anew from the file
            report.metadata_rewritten = problem
            _rewrite(bag, src, report, keep_partial=False, in_place_ok=True)
        return report

    # a complete file (--force) was read to its end: its last 8 bytes, the closing magic, are no record
    discarded = 0 if scan.complete else max(0, src.stat().st_size - scan.good_bytes)
    report = RepairReport(str(bag), src.name, scan.complete, True, 0, bytes_discarded=discarded,
                          tail_error=scan.error)
    _rewrite(bag, src, report, keep_partial=keep_partial, in_place_ok=False)
    return report


def _metadata_problem(bag: Path) -> str:
    """Why ``bag``'s metadata.yaml cannot be used ("" when it can)."""
    if not (bag / METADATA_FILENAME).exists():
        return f"{METADATA_FILENAME} was missing"
    try:
        load_metadata(bag)
    except ConfigError as exc:
        return str(exc).removesuffix(REPAIR_HINT).removeprefix(f"bag {str(bag)!r}: ")
    return ""


def _unused(path: Path) -> Path:
    """``path``, or ``path.1``, ``path.2`` ... the first that does not exist (an earlier repair's
    ``.partial`` is the torn recording itself: a later ``--force`` must not replace it)."""
    k = 0
    candidate = path
    while candidate.exists():
        k += 1
        candidate = path.with_name(f"{path.name}.{k}")
    return candidate


def _qos(text: str) -> QoS:
    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        profiles = []
    return qos_from_rosbag2(profiles[0]) if profiles else QoS()


def _rewrite(bag: Path, src: Path, report: RepairReport, *, keep_partial: bool, in_place_ok: bool) -> None:
    work = bag / ".repair"
    if work.exists():
        shutil.rmtree(work)
    tmp_bag = work / bag.resolve().name  # its storage file gets the bag's name, also for `bag repair .`
    scan = TolerantScan({}, {}, [], False, 0)
    custom: dict[str, str] = {}
    writer = BagWriter(tmp_bag, chunk_interval_s=3600.0)
    declared: set[str] = set()

    def declare(channel: Channel, schema: Schema | None) -> bool:
        if channel.topic in declared:
            return True
        if schema is None:
            return False
        qos = _qos(channel.metadata.get("offered_qos_profiles", ""))
        writer.add_topic(channel.topic, schema.name, qos, schema_text=schema.data.decode("utf-8"),
                         type_hash=channel.metadata.get("topic_type_hash", ""))
        declared.add(channel.topic)
        return True

    try:
        for channel, schema, message in iter_records_tolerant(src, scan):
            if declare(channel, schema):
                writer.write_cdr(channel.topic, message.data, message.log_time, message.publish_time)
        for channel in scan.channels.values():  # topics that never got a message into a finished chunk
            declare(channel, scan.schemas.get(channel.schema_id))
        for rec in scan.metadata:
            if rec.name != "rosbag2":
                writer.add_metadata(rec.name, rec.metadata)
            else:
                try:
                    old = yaml.safe_load(rec.metadata.get("serialized_metadata", "")) or {}
                    custom = {str(k): str(v) for k, v in (old.get("custom_data") or {}).items()}
                except (yaml.YAMLError, AttributeError):
                    pass
        writer.custom_data = {**custom, "wingtunnel_repaired": "true"} if report.repaired else custom
    finally:
        meta = writer.close()
    report.messages_recovered = meta.message_count
    report.counts = {t.name: t.message_count for t in meta.topics}
    final = mcap_path_of(bag)
    if report.repaired:
        if keep_partial:
            partial = _unused(src.with_name(src.name + ".partial"))  # never over an earlier original
            src.replace(partial)
            report.partial_kept = partial.name
        else:
            src.unlink()
        writer.path.replace(final)
    elif in_place_ok:
        final = src  # complete file kept as is; metadata only
    meta.files[0].path = final.name
    meta.write(bag)
    shutil.rmtree(work, ignore_errors=True)
