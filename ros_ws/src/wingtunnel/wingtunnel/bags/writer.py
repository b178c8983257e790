"""rosbag2-compatible bag writer: a directory with ``metadata.yaml`` (v9) and ``<name>_0.mcap``.

The MCAP file follows rosbag2_storage_mcap (``rosbag2_storage_mcap/src/mcap_storage.cpp``, Jazzy):

- header profile ``ros2``; one schema per type, named ``pkg/msg/Type``, encoding ``ros2msg``, data = the full
  concatenated definition (:func:`wingtunnel.msgs.typestore.msgdef`);
- one channel per topic, message encoding ``cdr``, channel metadata ``offered_qos_profiles`` (YAML, v9) and
  ``topic_type_hash`` (RIHS01), as ``MCAPStorage::create_topic`` does;
- message ``log_time`` = receive time, ``publish_time`` = send time (``MCAPStorage::write_lock_free``);
- at close a metadata record ``rosbag2`` with key ``serialized_metadata`` (``MCAPStorage::update_metadata``),
  then the summary with a Statistics record; then ``metadata.yaml`` beside it.

The file is written with the ``mcap`` library's writer under the ``ros2`` profile (``mcap-ros2-support``'s own
writer adds no channel metadata and no ``rosbag2`` record, so it is not used for writing). Chunks are
zstd-compressed and bounded both in size (``chunk_size_bytes``) and in age (``chunk_interval_s`` of the
messages' log time, which on a wall-clock session follows wall time): a process killed with SIGKILL loses at
most the chunk in progress, and ``wingtunnel bag repair`` rebuilds a complete bag from the rest. Nothing
depends on the wall clock, so an inproc session (log time = simulated time) writes the same bytes however fast
the machine runs it.
"""

from __future__ import annotations

import atexit
import contextlib
import signal
import threading
from collections.abc import Callable, Mapping
from functools import cache
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType
from mcap.writer import Writer as McapWriter

from wingtunnel import __version__
from wingtunnel.bags.mcap_append import MessageAppender
from wingtunnel.bags.metadata import BagMetadata, FileInfo, TopicInfo, qos_yaml
from wingtunnel.errors import ConfigError
from wingtunnel.msgs import typestore
from wingtunnel.transport.port import RELIABLE_QOS, QoS

__all__ = ["COMPRESSIONS", "BagWriter", "mcap_path_of", "remove_bag_files"]

COMPRESSIONS: dict[str, CompressionType] = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def _library() -> str:
    try:
        from mcap_ros2 import __version__ as ros2_version
    except ImportError:  # pragma: no cover
        ros2_version = "?"
    return f"{LIBRARY_IDENTIFIER} mcap-ros2-support/{ros2_version} wingtunnel/{__version__}"


@cache
def _encoder(typename: str) -> Callable[[Any], bytes]:
    """The fast generated CDR encoder of ``typename`` (byte-identical to rosbags'), else rosbags'."""
    try:
        from wingtunnel.msgs.cdr import encoder
        return encoder(typename)
    except Exception:  # type not supported by the generator: rosbags' serializer
        return lambda msg: typestore.serialize(msg, typename)


def mcap_path_of(bag_dir: Path) -> Path:
    """The first storage file of ``bag_dir`` as rosbag2 names it: ``<dirname>_0.mcap`` (the directory's own
    name also when it is given as ``.`` or ``..``)."""
    return Path(bag_dir) / f"{Path(bag_dir).resolve().name}_0.mcap"


def remove_bag_files(bag_dir: Path | str, *, keep_dir: bool = False) -> None:
    """Remove what a :class:`BagWriter` writes into ``bag_dir`` (its storage file, ``metadata.yaml``), then
    the directory itself if that leaves it empty (unless ``keep_dir``). Anything else in it is left alone."""
    from wingtunnel.bags.metadata import METADATA_FILENAME

    bag = Path(bag_dir)
    for f in (mcap_path_of(bag), bag / METADATA_FILENAME, bag / (METADATA_FILENAME + ".tmp")):
        with contextlib.suppress(FileNotFoundError):
            f.unlink()
    if not keep_dir:
        with contextlib.suppress(OSError):  # not empty (someone else's files), or already gone
            bag.rmdir()


_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM}

try:  # the C function itself: signal.pthread_sigmask converts every returned signal number to an enum,
    # which cost more than the system call (an inproc session with a bag holds the signals ~6000 times per
    # simulated second)
    from _signal import getsignal as _getsignal
    from _signal import pthread_sigmask as _sigmask
except ImportError:  # pragma: no cover - not CPython
    _sigmask = signal.pthread_sigmask
    _getsignal = signal.getsignal


class _SignalsHeld:
    """Block SIGINT and SIGTERM for this thread while the body runs; a pending one is delivered after it."""

    __slots__ = ("_old",)

    def __enter__(self) -> None:
        self._old = _sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)

    def __exit__(self, *exc: object) -> None:
        _sigmask(signal.SIG_SETMASK, self._old)


_NOTHING_HELD = contextlib.nullcontext()


def _signals_can_interrupt() -> bool:
    """A signal handler of this process may raise in the middle of a write (Python's default SIGINT handler
    raises KeyboardInterrupt). Handlers that only set a flag (``wingtunnel bag record``, the node runner)
    cannot, and then holding the signals for every message — two system calls each — is not needed."""
    if threading.get_ident() != threading.main_thread().ident:
        return False  # Python runs signal handlers in the main thread only
    return _getsignal(signal.SIGINT) is signal.default_int_handler


class BagWriter:
    """Write one rosbag2 bag directory.

    Parameters
    ----------
    bag_dir
        Directory to create (must not exist, or be empty). The storage file is ``<dirname>_0.mcap``.
    compression
        Chunk compression: ``zstd`` (default), ``lz4`` or ``none``.
    chunk_size_bytes
        A chunk is closed once its uncompressed size exceeds this. The close (zstd, CRC, the chunk's
        message indexes) runs on the recording thread and holds up every message behind it: 64 KiB costs
        ~1 ms of CPU, 512 KiB (the previous default) 6-10 ms, seen as 10-25 ms receive stalls in a
        default session's bag (docs/benchmarks.md, twelfth session).
    chunk_interval_s
        A chunk is also closed once the log time has advanced this much since the first message after the
        previous such close (or :meth:`flush`), so a killed process loses little. Log time, not wall clock:
        the file is then a function of the messages alone.
    custom_data
        ``custom_data`` of ``metadata.yaml`` (string to string), e.g. the session config hash.

    Use as a context manager, or call :meth:`close`. Thread-safe (one lock around the MCAP writer).
    """

    def __init__(self, bag_dir: Path | str, *, compression: str = "zstd",
                 chunk_size_bytes: int = 64 * 1024, chunk_interval_s: float = 1.0,
                 custom_data: Mapping[str, str] | None = None) -> None:
        if compression not in COMPRESSIONS:
            raise ConfigError(f"compression: expected one of {sorted(COMPRESSIONS)}, got {compression!r}")
        if chunk_size_bytes <= 0 or chunk_interval_s <= 0:
            raise ConfigError("chunk_size_bytes and chunk_interval_s: expected > 0")
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists() and (not self.bag_dir.is_dir() or any(self.bag_dir.iterdir())):
            raise ConfigError(f"bag directory {str(self.bag_dir)!r}: already exists and is not empty")
        self._created_dir = not self.bag_dir.exists()
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
            self._file: BinaryIO = open(mcap_path_of(self.bag_dir), "wb")
        except OSError as exc:
            raise ConfigError(f"bag directory {str(self.bag_dir)!r}: cannot write ({exc.strerror})") from None
        self.path = mcap_path_of(self.bag_dir)
        self.compression = compression
        self.custom_data = dict(custom_data or {})
        self._mcap = McapWriter(self._file, chunk_size=chunk_size_bytes,
                                compression=COMPRESSIONS[compression])
        self._mcap.start(profile="ros2", library=_library())
        self._append = MessageAppender(self._mcap).add  # add_message, byte-identical, at ~1/3 of its cost
        self._file.flush()
        self._chunk_interval_ns = round(float(chunk_interval_s) * 1e9)
        self._chunk_t0: int | None = None  # log time that the current interval started at
        self._lock = threading.Lock()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicInfo] = {}
        self._t_min: int | None = None
        self._t_max = 0
        self._count = 0
        self._closed = False
        self.metadata: BagMetadata | None = None
        # safety net: a process leaving through an exception (Ctrl-C) that never reached close() still
        # finishes the bag at interpreter exit
        atexit.register(self.close)

    # -- topics ---------------------------------------------------------------------------------------
    def add_topic(self, name: str, typename: str, qos: QoS = RELIABLE_QOS, *,
                  schema_text: str | None = None, type_hash: str | None = None) -> None:
        """Declare topic ``name`` of ``typename`` with the publisher's QoS (idempotent for the same type).

        ``schema_text`` / ``type_hash`` default to the typestore's; repair passes the recovered ones.
        """
        with self._lock:
            self._add_topic_locked(name, typename, qos, schema_text, type_hash)

    def _add_topic_locked(self, name: str, typename: str, qos: QoS, schema_text: str | None = None,
                          type_hash: str | None = None) -> None:
        known = self._topics.get(name)
        if known is not None:
            if known.typename != typename:
                raise ConfigError(f"topic {name}: already recorded as {known.typename}, not {typename}")
            return
        self._check_open()
        schema_id = self._schemas.get(typename)
        if schema_id is None:
            text = typestore.msgdef(typename) if schema_text is None else schema_text
            schema_id = self._mcap.register_schema(typename, "ros2msg", text.encode("utf-8"))
            self._schemas[typename] = schema_id
        hash_ = typestore.type_hash(typename) if type_hash is None else type_hash
        self._channels[name] = self._mcap.register_channel(
            topic=name, message_encoding="cdr", schema_id=schema_id,
            metadata={"offered_qos_profiles": qos_yaml([qos]), "topic_type_hash": hash_})
        self._topics[name] = TopicInfo(name, typename, qos, hash_)

    def _auto_topic(self, name: str) -> None:
        from wingtunnel.msgs.topics import topic_spec
        try:
            spec = topic_spec(name)
        except KeyError:
            raise ConfigError(f"topic {name}: not declared with add_topic and not in the topic table"
                              ) from None
        self._add_topic_locked(name, spec.typename, spec.qos)

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Declared topics with their recorded counts so far."""
        return dict(self._topics)

    def counts(self) -> dict[str, int]:
        """Messages recorded per topic so far."""
        with self._lock:
            return {n: t.message_count for n, t in self._topics.items()}

    # -- messages -------------------------------------------------------------------------------------
    def write_cdr(self, topic: str, data: bytes | bytearray | memoryview, log_time_ns: int,
                  publish_time_ns: int | None = None) -> None:
        """Record already-serialized CDR ``data`` (as received on DDS).

        ``log_time_ns`` is the receive time, ``publish_time_ns`` the send time (defaults to the receive time).
        """
        log_time_ns = int(log_time_ns)
        pub = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        # Ctrl-C / SIGTERM are held back for the few lines that record one message, so that an interrupt can
        # never leave the MCAP statistics, the chunk and our per-topic counts disagreeing by one message.
        with self._lock, (_SignalsHeld() if _signals_can_interrupt() else _NOTHING_HELD):
            self._check_open()
            if topic not in self._channels:
                self._auto_topic(topic)
            self._append(self._channels[topic], log_time_ns,
                         data if isinstance(data, bytes) else bytes(data), pub)
            self._topics[topic].message_count += 1
            self._count += 1
            if self._t_min is None or log_time_ns < self._t_min:
                self._t_min = log_time_ns
            if log_time_ns > self._t_max:
                self._t_max = log_time_ns
            t0 = self._chunk_t0
            if t0 is None:
                self._chunk_t0 = log_time_ns
            elif abs(log_time_ns - t0) >= self._chunk_interval_ns:  # abs: a clock stepped back cuts too
                self._mcap.flush()
                self._chunk_t0 = None

    def write(self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None,
              typename: str | None = None) -> None:
        """Record a typestore dataclass ``msg`` (in-process messages)."""
        if typename is None:
            known = self._topics.get(topic)
            typename = known.typename if known is not None else str(msg.__msgtype__)
        if topic not in self._topics:
            with self._lock:
                try:
                    self._auto_topic(topic)
                except ConfigError:
                    self._add_topic_locked(topic, typename, RELIABLE_QOS)
            typename = self._topics[topic].typename
        self.write_cdr(topic, _encoder(typename)(msg), log_time_ns, publish_time_ns)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record now (survives a later SIGKILL; ``repair`` carries it over)."""
        if name == "rosbag2":
            raise ValueError("the rosbag2 metadata record is written by close()")
        with self._lock:
            self._check_open()
            self._mcap.add_metadata(name, {str(k): str(v) for k, v in data.items()})
            self._file.flush()

    def flush(self) -> None:
        """Close the chunk in progress and push everything to the operating system."""
        with self._lock:
            if not self._closed:
                self._mcap.flush()
                self._chunk_t0 = None

    # -- closing --------------------------------------------------------------------------------------
    def build_metadata(self) -> BagMetadata:
        """The bag metadata for what has been written so far."""
        start = self._t_min if self._t_min is not None else 0
        duration = (self._t_max - start) if self._t_min is not None else 0
        topics = [TopicInfo(t.name, t.typename, t.qos, t.type_hash, t.message_count)
                  for t in self._topics.values()]
        files = [FileInfo(self.path.name, start, duration, self._count)]
        return BagMetadata(starting_time_ns=start, duration_ns=duration, message_count=self._count,
                           topics=topics, files=files, custom_data=self.custom_data)

    def close(self) -> BagMetadata:
        """Write the ``rosbag2`` record, the summary and ``metadata.yaml``. Safe to call twice."""
        with self._lock:
            if self._closed:
                assert self.metadata is not None
                return self.metadata
            meta = self.build_metadata()
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": meta.serialized()})
            self._mcap.finish()
            self._file.close()
            self._closed = True
            meta.write(self.bag_dir)
            self.metadata = meta
        atexit.unregister(self.close)
        return meta

    def discard(self) -> None:
        """Abandon the bag: close the file without finishing it and remove it (and the bag directory, when
        this writer created it and nothing else is in it). For a recording that never started, so that no
        empty stub is left to pass as a bag or to block the next recording into the same directory."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self.metadata = self.build_metadata()  # what close() returns from now on; nothing is written
            self._file.close()
        atexit.unregister(self.close)
        remove_bag_files(self.bag_dir, keep_dir=not self._created_dir)  # a directory that was there stays

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"bag {self.bag_dir} is closed")

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
