"""rosbag2 bag metadata (``metadata.yaml`` version 9) and the QoS YAML rosbag2 stores per topic.

Layout follows the Jazzy sources of rosbag2 (https://github.com/ros2/rosbag2, branch ``jazzy``):

- ``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` — ``convert<BagMetadata>::encode`` key order
  (version, storage_identifier, duration{nanoseconds}, starting_time{nanoseconds_since_epoch}, message_count,
  topics_with_message_count, compression_format, compression_mode, relative_file_paths, files, custom_data,
  ros_distro) and ``convert<TopicMetadata>`` (name, type, serialization_format, offered_qos_profiles,
  type_description_hash); from version 9 ``offered_qos_profiles`` is a YAML *list of maps*, not a string.
- ``rosbag2_storage/src/rosbag2_storage/qos.cpp`` — ``convert<rclcpp::QoS>::encode``: in version >= 9 the
  policies are the strings of ``rmw_qos_*_policy_to_str`` (``keep_last``, ``reliable``, ``transient_local``,
  ``automatic`` ...); durations are ``{sec, nsec}``; ``serialize_rclcpp_qos_vector(..., version=9)`` is the
  YAML dump stored in the MCAP channel metadata ``offered_qos_profiles``.
- ``rosbag2_storage/src/rosbag2_storage/metadata_io.cpp`` — the file wraps the map in
  ``rosbag2_bagfile_information``; ``rosbag2_storage_mcap/src/mcap_storage.cpp`` (``update_metadata``) stores
  the *unwrapped* map as ``serialized_metadata`` in an MCAP metadata record named ``rosbag2``.

With MCAP storage the chunk compression is internal to the storage plugin, so rosbag2 leaves
``compression_format`` and ``compression_mode`` empty (as in rosbag2's own MCAP test bags).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from wingtunnel.errors import ConfigError
from wingtunnel.transport.port import QoS

__all__ = [
    "METADATA_FILENAME",
    "METADATA_VERSION",
    "REPAIR_HINT",
    "ROS_DISTRO",
    "BagMetadata",
    "FileInfo",
    "TopicInfo",
    "load_metadata",
    "qos_from_rosbag2",
    "qos_to_rosbag2",
    "qos_yaml",
    "read_metadata_map",
]

METADATA_FILENAME = "metadata.yaml"
REPAIR_HINT = "; `wingtunnel bag repair` rewrites it from the MCAP file"
"""The end of every error about an unusable metadata.yaml."""
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE_IDENTIFIER = "mcap"

# rmw's RMW_DURATION_INFINITE as rosbag2 writes it (rmw/types.h: {9223372036, 854775807}).
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


def qos_to_rosbag2(qos: QoS) -> dict[str, Any]:
    """One entry of ``offered_qos_profiles`` in the version 9 encoding (rmw policy strings)."""
    return {
        "history": qos.history,
        "depth": int(qos.depth),
        "reliability": qos.reliability,
        "durability": qos.durability,
        "deadline": dict(_INFINITE),
        "lifespan": dict(_INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


_V8_HISTORY = {1: "keep_last", 2: "keep_all"}
_V8_RELIABILITY = {1: "reliable", 2: "best_effort"}
_V8_DURABILITY = {1: "transient_local", 2: "volatile"}


def qos_from_rosbag2(entry: Mapping[str, Any]) -> QoS:
    """Inverse of :func:`qos_to_rosbag2`; also accepts the integer enums of version <= 8."""

    def pick(key: str, table: Mapping[int, str], default: str) -> Any:
        value = entry.get(key, default)
        if isinstance(value, int):
            return table.get(value, default)
        return str(value) if str(value) in table.values() else default

    return QoS(depth=int(entry.get("depth", 10)) or 10,
               reliability=pick("reliability", _V8_RELIABILITY, "reliable"),
               durability=pick("durability", _V8_DURABILITY, "volatile"),
               history=pick("history", _V8_HISTORY, "keep_last"))


def qos_yaml(profiles: Sequence[QoS]) -> str:
    """The MCAP channel metadata value ``offered_qos_profiles`` (YAML of the version 9 list)."""
    return _dump([qos_to_rosbag2(q) for q in profiles]).rstrip("\n")


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, width=1 << 16)


@dataclass
class TopicInfo:
    """One topic of a bag (``topics_with_message_count`` entry)."""

    name: str
    typename: str
    qos: QoS
    type_hash: str
    message_count: int = 0
    serialization_format: str = "cdr"

    def to_yaml_dict(self) -> dict[str, Any]:
        return {
            "topic_metadata": {
                "name": self.name,
                "type": self.typename,
                "serialization_format": self.serialization_format,
                "offered_qos_profiles": [qos_to_rosbag2(self.qos)],
                "type_description_hash": self.type_hash,
            },
            "message_count": int(self.message_count),
        }


@dataclass
class FileInfo:
    """One storage file of a bag (``files`` entry)."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class BagMetadata:
    """The content of ``metadata.yaml`` (and of the ``rosbag2`` MCAP record)."""

    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: list[TopicInfo]
    files: list[FileInfo]
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO
    version: int = METADATA_VERSION
    storage_identifier: str = STORAGE_IDENTIFIER

    def to_yaml_dict(self) -> dict[str, Any]:
        """The unwrapped map (``convert<BagMetadata>::encode`` order)."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [t.to_yaml_dict() for t in self.topics],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in self.files],
            "files": [{"path": f.path,
                       "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                       "duration": {"nanoseconds": int(f.duration_ns)},
                       "message_count": int(f.message_count)} for f in self.files],
            "custom_data": dict(self.custom_data) if self.custom_data else None,
            "ros_distro": self.ros_distro,
        }

    def serialized(self) -> str:
        """YAML stored as ``serialized_metadata`` in the MCAP ``rosbag2`` record (unwrapped)."""
        return _dump(self.to_yaml_dict())

    def file_text(self) -> str:
        """Text of ``metadata.yaml`` (wrapped in ``rosbag2_bagfile_information``)."""
        return _dump({"rosbag2_bagfile_information": self.to_yaml_dict()})

    def write(self, bag_dir: Path) -> Path:
        """Write ``metadata.yaml`` atomically (temporary file + rename) into ``bag_dir``."""
        path = Path(bag_dir) / METADATA_FILENAME
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(self.file_text(), encoding="utf-8")
        tmp.replace(path)
        return path

    @classmethod
    def from_yaml_dict(cls, info: Mapping[str, Any]) -> BagMetadata:
        """The inverse of :meth:`to_yaml_dict`. Raises :class:`ConfigError` naming the key that is missing or
        not of its type (e.g. ``missing starting_time.nanoseconds_since_epoch``)."""
        if not isinstance(info, Mapping):
            raise ConfigError(f"expected a map, got {type(info).__name__}")
        topics = []
        for i, entry in enumerate(_list(info, "topics_with_message_count")):
            where = f"topics_with_message_count[{i}]"
            tm = _get(entry, "topic_metadata", where=where)
            profiles = (tm.get("offered_qos_profiles") or []) if isinstance(tm, Mapping) else []
            if isinstance(profiles, str):  # version <= 8: YAML string
                try:
                    profiles = yaml.safe_load(profiles) or []
                except yaml.YAMLError:
                    raise ConfigError(f"{where}.topic_metadata.offered_qos_profiles: not YAML") from None
            if not isinstance(profiles, list) or not all(isinstance(p, Mapping) for p in profiles):
                raise ConfigError(f"{where}.topic_metadata.offered_qos_profiles: expected a list of maps")
            try:
                qos = qos_from_rosbag2(profiles[0]) if profiles else QoS()
            except (TypeError, ValueError):
                raise ConfigError(f"{where}.topic_metadata.offered_qos_profiles: not a QoS profile") from None
            topics.append(TopicInfo(str(_get(tm, "name", where=f"{where}.topic_metadata")),
                                    str(_get(tm, "type", where=f"{where}.topic_metadata")), qos,
                                    str(tm.get("type_description_hash", "")),
                                    _int(entry.get("message_count", 0), f"{where}.message_count"),
                                    str(tm.get("serialization_format", "cdr"))))
        files = []
        for i, f in enumerate(_list(info, "files")):
            where = f"files[{i}]"
            files.append(FileInfo(str(_get(f, "path", where=where)),
                                  _int(_get(f, "starting_time", "nanoseconds_since_epoch", where=where),
                                       f"{where}.starting_time.nanoseconds_since_epoch"),
                                  _int(_get(f, "duration", "nanoseconds", where=where),
                                       f"{where}.duration.nanoseconds"),
                                  _int(_get(f, "message_count", where=where), f"{where}.message_count")))
        if not files:
            files = [FileInfo(str(p), 0, 0, 0) for p in _list(info, "relative_file_paths")]
        custom = info.get("custom_data") or {}
        if not isinstance(custom, Mapping):
            raise ConfigError(f"custom_data: expected a map, got {type(custom).__name__}")
        return cls(starting_time_ns=_int(_get(info, "starting_time", "nanoseconds_since_epoch"),
                                         "starting_time.nanoseconds_since_epoch"),
                   duration_ns=_int(_get(info, "duration", "nanoseconds"), "duration.nanoseconds"),
                   message_count=_int(_get(info, "message_count"), "message_count"),
                   topics=topics, files=files,
                   custom_data={str(k): str(v) for k, v in custom.items()},
                   ros_distro=str(info.get("ros_distro", "") or ""),
                   version=_int(_get(info, "version"), "version"),
                   storage_identifier=str(info.get("storage_identifier", STORAGE_IDENTIFIER)))


def _get(data: Any, *keys: str, where: str = "") -> Any:
    """``data[k0][k1]...``, or a :class:`ConfigError` naming the first key that is missing."""
    value = data
    for i, key in enumerate(keys):
        if not isinstance(value, Mapping) or key not in value:
            path = ".".join(keys[:i + 1])
            raise ConfigError(f"missing {where + '.' if where else ''}{path}")
        value = value[key]
    return value


def _int(value: Any, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ConfigError(f"{key}: expected an integer, got {value!r}")
    try:
        return int(value)
    except ValueError:
        raise ConfigError(f"{key}: expected an integer, got {value!r}") from None


def _list(info: Mapping[str, Any], key: str) -> list[Any]:
    value = info.get(key) or []
    if not isinstance(value, list):
        raise ConfigError(f"{key}: expected a list, got {type(value).__name__}")
    return value


def read_metadata_map(bag_dir: Path | str) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` map of ``bag_dir/metadata.yaml``.

    Raises
    ------
    ConfigError
        One line naming the file and what is wrong with it: unreadable, not YAML, empty, not a rosbag2
        metadata file (no ``rosbag2_bagfile_information`` map).
    """
    path = Path(bag_dir) / METADATA_FILENAME
    where = f"bag {str(bag_dir)!r}: {METADATA_FILENAME}"
    hint = REPAIR_HINT
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{where}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{where}: not UTF-8 text{hint}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or type(exc).__name__
        at = f"line {mark.line + 1}: " if mark is not None else ""
        raise ConfigError(f"{where}: not valid YAML ({at}{problem}){hint}") from None
    if data is None:
        raise ConfigError(f"{where}: empty{hint}")
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise ConfigError(f"{where}: no rosbag2_bagfile_information map (not a rosbag2 metadata file){hint}")
    return info


def load_metadata(bag_dir: Path | str) -> BagMetadata:
    """Read ``bag_dir/metadata.yaml``; :class:`ConfigError` (one line) when it is unreadable or incomplete."""
    info = read_metadata_map(bag_dir)
    try:
        return BagMetadata.from_yaml_dict(info)
    except ConfigError as exc:
        raise ConfigError(f"bag {str(bag_dir)!r}: {METADATA_FILENAME}: {exc}{REPAIR_HINT}") from None
