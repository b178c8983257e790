"""Read wingtunnel / rosbag2 MCAP bags with the ``mcap`` library's reader.

:class:`BagReader` opens a bag directory (``metadata.yaml`` + ``*.mcap``) or a bare ``.mcap`` file and yields
:class:`BagMessage` ``(topic, typename, log_time_ns, publish_time_ns, data, msg)`` in log-time order, messages
decoded with the Jazzy typestore. :func:`iter_records_tolerant` walks a file sequentially and stops cleanly at
a truncated tail (a recording killed mid-chunk); :mod:`wingtunnel.bags.repair` uses it.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader, breakup_chunk

from wingtunnel.bags.metadata import (
    METADATA_FILENAME,
    BagMetadata,
    load_metadata,
    qos_from_rosbag2,
    read_metadata_map,
)
from wingtunnel.errors import ConfigError
from wingtunnel.msgs import typestore
from wingtunnel.transport.port import QoS

__all__ = ["MCAP_MAGIC", "BagMessage", "BagReader", "BagTopic", "TolerantScan", "decodable",
           "iter_records_tolerant", "not_mcap_reason", "storage_files"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes an MCAP file begins and ends with."""
_MIN_COMPLETE_BYTES = 8 + 17 + 29 + 8
"""Magic, the smallest Header record, the Footer record, magic: a complete MCAP file is at least this long."""


def not_mcap_reason(path: Path | str) -> str:
    """Why ``path`` is not an MCAP file at all (its first bytes are not the MCAP magic), or ``""`` when it
    begins as one — or is too short to tell (an empty file, a recording torn within its first 8 bytes)."""
    with open(path, "rb") as fh:
        head = fh.read(len(MCAP_MAGIC))
    if MCAP_MAGIC.startswith(head):
        return ""
    return f"not an MCAP file (it does not begin with the MCAP magic; first bytes {head!r})"


@dataclass(frozen=True)
class BagMessage:
    """One recorded message. ``log_time_ns`` = receive time, ``publish_time_ns`` = send time."""

    topic: str
    typename: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes

    @property
    def msg(self) -> Any:
        """The decoded typestore dataclass; :class:`ConfigError` naming the topic and the type for a type
        outside the Jazzy typestore (e.g. a package's own message in a rosbag2 bag)."""
        try:
            decode = _decoder(self.typename)
        except ConfigError as exc:
            raise ConfigError(f"topic {self.topic}: {exc}") from None
        return decode(self.data)


def decodable(typename: str) -> bool:
    """Whether messages of ``typename`` can be decoded (the type is in the Jazzy typestore)."""
    return typename in typestore.TYPESTORE.types


@cache
def _decoder(typename: str) -> Callable[[bytes], Any]:
    """The fast generated CDR decoder of ``typename`` (same dataclasses as rosbags'), else rosbags'."""
    if not decodable(typename):
        raise ConfigError(f"message type {typename!r} is not in the Jazzy typestore: it cannot be decoded")
    try:
        from wingtunnel.msgs.cdr import decoder
        return decoder(typename)
    except Exception:  # type not supported by the generator
        return lambda data: typestore.deserialize(data, typename)


@dataclass(frozen=True)
class BagTopic:
    """A topic as the MCAP summary describes it."""

    name: str
    typename: str
    message_count: int
    qos: QoS
    type_hash: str


def _check_storage(bag_dir: Path) -> None:
    """Refuse, with the fix, what rosbag2 can write but this reader does not: sqlite3 storage, whole-file
    compression (``ros2 bag record --compression-mode file``: ``*.mcap.zstd``)."""
    info = read_metadata_map(bag_dir)  # ConfigError naming metadata.yaml when it is unreadable
    storage = str(info.get("storage_identifier", "mcap") or "mcap")
    if storage != "mcap":
        raise ConfigError(f"bag {str(bag_dir)!r}: storage_identifier {storage!r} in metadata.yaml; only mcap "
                          f"bags are read (record with `ros2 bag record -s mcap`, or `ros2 bag convert` it)")
    mode = str(info.get("compression_mode", "") or "").upper()
    if mode == "FILE" and not any(bag_dir.glob("*.mcap")):
        fmt = info.get("compression_format", "") or "?"
        raise ConfigError(f"bag {str(bag_dir)!r}: compression_mode FILE ({fmt}) is not read; decompress the "
                          f"files in place first (`zstd -d {bag_dir}/*.mcap.zstd`)")


def storage_files(path: Path | str) -> list[Path]:
    """The MCAP files of a bag directory (from ``metadata.yaml`` when present) or ``[path]`` for a file.

    A whole-file-compressed rosbag2 bag (``*.mcap.zstd``) reads once its files are decompressed next to it.
    """
    p = Path(path)
    if p.is_file():
        if p.suffix == ".db3" or p.name.endswith((".mcap.zstd", ".mcap.lz4")):
            raise ConfigError(f"bag file {str(p)!r}: only uncompressed .mcap files are read "
                              f"(record with `ros2 bag record -s mcap`)")
        return [p]
    if not p.is_dir():
        raise ConfigError(f"bag {str(p)!r}: no such bag directory or .mcap file")
    if (p / METADATA_FILENAME).exists():
        _check_storage(p)
        meta = load_metadata(p)
        files = [p / f.path.removesuffix(".zstd").removesuffix(".lz4") for f in meta.files]
        if files and all(f.exists() for f in files):
            return files
    files = sorted(p.glob("*.mcap"))
    if not files:
        raise ConfigError(f"bag {str(p)!r}: contains no .mcap file")
    return files


def _qos_of(channel: Channel) -> QoS:
    import yaml
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        profiles = []
    return qos_from_rosbag2(profiles[0]) if profiles else QoS()


class BagReader:
    """Read a complete bag (directory or ``.mcap``). Messages come in log-time order."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.files = storage_files(self.path)

    @cached_property
    def metadata(self) -> BagMetadata | None:
        """``metadata.yaml`` of the bag directory, or ``None`` for a bare file / a missing file."""
        if self.path.is_dir() and (self.path / METADATA_FILENAME).exists():
            return load_metadata(self.path)
        return None

    def _summaries(self) -> Iterator[Any]:
        for f in self.files:
            try:
                wrong = not_mcap_reason(f)
                size = f.stat().st_size
            except OSError as exc:
                raise ConfigError(f"bag {str(f)!r}: cannot read ({exc.strerror})") from None
            if wrong:  # nothing to repair: say what it is not
                raise ConfigError(f"bag {str(f)!r}: {wrong}")
            if size < _MIN_COMPLETE_BYTES:  # the footer cannot be there (get_summary seeks before the start)
                what = "empty file" if size == 0 else f"{size} bytes, shorter than an MCAP header and footer"
                raise ConfigError(f"bag {str(f)!r}: not a complete MCAP file ({what}); "
                                  f"try `wingtunnel bag repair`")
            with open(f, "rb") as fh:
                try:
                    summary = make_reader(fh).get_summary()
                except (McapError, struct.error, EOFError, ValueError, OSError) as exc:
                    why = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                    raise ConfigError(f"bag {str(f)!r}: not a complete MCAP file ({why}); "
                                      f"try `wingtunnel bag repair`") from None
            if summary is None:
                raise ConfigError(f"bag {str(f)!r}: MCAP file has no summary; try `wingtunnel bag repair`")
            yield summary

    @cached_property
    def topics(self) -> dict[str, BagTopic]:
        """Topics with counts from the MCAP Statistics record(s)."""
        out: dict[str, BagTopic] = {}
        for summary in self._summaries():
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, ch in summary.channels.items():
                schema = summary.schemas.get(ch.schema_id)
                typename = schema.name if schema is not None else ""
                n = int(counts.get(cid, 0))
                prev = out.get(ch.topic)
                if prev is not None:
                    n += prev.message_count
                out[ch.topic] = BagTopic(ch.topic, typename, n, _qos_of(ch),
                                         ch.metadata.get("topic_type_hash", ""))
        return out

    @cached_property
    def statistics(self) -> Statistics:
        stats = [s.statistics for s in self._summaries()]
        if any(s is None for s in stats):
            raise ConfigError(f"bag {str(self.path)!r}: MCAP file without Statistics record")
        first = stats[0]
        assert first is not None
        if len(stats) == 1:
            return first
        return Statistics(
            message_count=sum(s.message_count for s in stats if s),
            schema_count=first.schema_count, channel_count=first.channel_count,
            attachment_count=sum(s.attachment_count for s in stats if s),
            metadata_count=sum(s.metadata_count for s in stats if s),
            chunk_count=sum(s.chunk_count for s in stats if s),
            message_start_time=min(s.message_start_time for s in stats if s),
            message_end_time=max(s.message_end_time for s in stats if s),
            channel_message_counts={})

    def mcap_metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records by name; records of one name are merged."""
        out: dict[str, dict[str, str]] = {}
        for f in self.files:
            with open(f, "rb") as fh:
                for rec in make_reader(fh).iter_metadata():
                    out.setdefault(rec.name, {}).update(rec.metadata)
        return out

    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order, optionally only ``topics`` and ``start_ns <= log_time < end_ns``."""
        wanted = None if topics is None else list(topics)
        for f in self.files:
            with open(f, "rb") as fh:
                reader = make_reader(fh)
                for schema, channel, message in reader.iter_messages(
                        topics=wanted, start_time=start_ns, end_time=end_ns, log_time_order=True):
                    yield BagMessage(channel.topic, schema.name if schema else "", message.log_time,
                                     message.publish_time, bytes(message.data))

    def __iter__(self) -> Iterator[BagMessage]:
        return self.messages()


@dataclass
class TolerantScan:
    """What a sequential scan of a possibly truncated MCAP file found."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    metadata: list[Metadata]
    complete: bool
    """True when the file ended with a footer (it was closed properly)."""
    good_bytes: int
    """Offset after the last record read completely."""
    error: str = ""


def iter_records_tolerant(path: Path | str, scan: TolerantScan | None = None
                          ) -> Iterator[tuple[Channel, Schema | None, Message]]:
    """Yield ``(channel, schema, message)`` of every complete chunk of ``path``, in file order.

    Stops without raising at a truncated or corrupt tail; fills ``scan`` (schemas, channels, metadata,
    whether the file was complete) as it goes.
    """
    if scan is None:
        scan = TolerantScan({}, {}, [], False, 0)
    with open(path, "rb") as fh:
        reader = StreamReader(fh, emit_chunks=True)
        records = reader.records
        while True:
            try:
                rec = next(records)
            except StopIteration:
                scan.complete = True
                return
            except (McapError, struct.error, EOFError, ValueError, OSError) as exc:
                scan.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                return
            except Exception as exc:  # zstd errors and the like on a torn chunk
                scan.error = f"{type(exc).__name__}: {exc}"
                return
            if isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except Exception as exc:
                    scan.error = f"corrupt chunk: {type(exc).__name__}: {exc}"
                    return
            else:
                inner = [rec]
            for r in inner:
                if isinstance(r, Schema):
                    scan.schemas[r.id] = r
                elif isinstance(r, Channel):
                    scan.channels[r.id] = r
                elif isinstance(r, Metadata):
                    scan.metadata.append(r)
                elif isinstance(r, Message):
                    ch = scan.channels.get(r.channel_id)
                    if ch is None:
                        continue
                    yield ch, scan.schemas.get(ch.schema_id), r
            scan.good_bytes = fh.tell()
