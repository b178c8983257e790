"""``wingtunnel bag export --csv DIR``: one CSV per topic with flat columns.

Column ``t_s`` is the log (receive) time in seconds; then every field of the message, flattened with dots:
nested messages by field name (``header.stamp.sec``), arrays by index (``position.0``) — or by name where the
message has a parallel ``name`` list (JointState: ``position.piezo_inboard``), where the elements carry a
``name`` (DiagnosticStatus: ``status.safety.level``) or are key/value pairs (``status.safety.values.cause``).
The columns of a topic are the union over all its messages, in order of first appearance; a cell a message
does not have stays empty.

A topic whose type is not in the Jazzy typestore (a rosbag2 bag with a package's own messages) cannot be
decoded: exporting every topic skips it with a warning line (a one-line error when that leaves none); naming
it in ``topics`` is a one-line error.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from wingtunnel.bags.reader import BagReader, decodable
from wingtunnel.errors import ConfigError
from wingtunnel.msgs.typestore import TYPESTORE

__all__ = ["csv_name", "export_csv", "flatten"]


def _is_msg(obj: Any) -> bool:
    return hasattr(obj, "__dataclass_fields__")


def _fields(msg: Any) -> list[str]:
    """Message fields in definition order (rosbags' dataclasses also carry constants and __msgtype__)."""
    try:
        return [name for name, _ in TYPESTORE.fielddefs[msg.__msgtype__][1]]
    except (KeyError, AttributeError):
        return [f.name for f in dataclasses.fields(msg) if not f.name.startswith("__")]


def _float32_fields(msg: Any) -> set[str]:
    typename = getattr(msg, "__msgtype__", "")
    try:
        defs = TYPESTORE.fielddefs[typename][1]
    except KeyError:
        return set()
    return {name for name, (kind, detail) in defs
            if int(kind) == 1 and isinstance(detail, tuple) and detail[0] == "float32"}


def _scalar(value: Any, float32: bool = False) -> Any:
    if isinstance(value, np.float32) or (float32 and isinstance(value, float)):
        v32 = np.float32(value)
        return str(v32) if math.isfinite(value) else str(float(value))
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, bool):
        return int(value)
    return value


def flatten(msg: Any, prefix: str = "", out: dict[str, Any] | None = None) -> dict[str, Any]:
    """Flat ``{column: value}`` of a typestore message (see the module docstring for the naming)."""
    if out is None:
        out = {}
    if not _is_msg(msg):
        out[prefix.rstrip(".")] = _scalar(msg)
        return out
    fields = _fields(msg)
    f32 = _float32_fields(msg)
    names = getattr(msg, "name", None)
    index_names = (list(names) if isinstance(names, list | tuple) and names
                   and all(isinstance(n, str) for n in names) else None)
    for fname in fields:
        value = getattr(msg, fname)
        key = f"{prefix}{fname}"
        if isinstance(value, np.ndarray | list | tuple):
            if index_names is not None and fname == "name":
                continue  # the names are in the column headers
            _flatten_sequence(list(value), key, index_names, out)
        elif _is_msg(value):
            flatten(value, key + ".", out)
        else:
            out[key] = _scalar(value, fname in f32)
    return out


def _flatten_sequence(items: list[Any], key: str, index_names: list[str] | None, out: dict[str, Any]) -> None:
    if index_names is not None and len(items) == len(index_names):
        labels = index_names
    elif items and all(_is_msg(x) and isinstance(getattr(x, "name", None), str) for x in items):
        labels = [x.name for x in items]
    else:
        labels = [str(i) for i in range(len(items))]
    if len(set(labels)) != len(labels):
        labels = [str(i) for i in range(len(items))]
    for label, item in zip(labels, items, strict=True):
        if _is_msg(item) and _fields(item) == ["key", "value"]:
            out[f"{key}.{item.key}"] = _scalar(item.value)
        elif _is_msg(item):
            flatten(item, f"{key}.{label}.", out)
        else:
            out[f"{key}.{label}"] = _scalar(item)


def csv_name(topic: str) -> str:
    """File name of ``topic``'s CSV: ``/wing/laser/tip_le`` -> ``wing.laser.tip_le.csv``."""
    return topic.strip("/").replace("/", ".") + ".csv"


def _warn(line: str) -> None:
    print(f"warning: {line}", file=sys.stderr)


def export_csv(bag: Path | str, out_dir: Path | str, topics: Iterable[str] | None = None, *,
               warn: Callable[[str], None] = _warn) -> dict[str, Path]:
    """Write one CSV per topic of ``bag`` into ``out_dir``; returns ``{topic: path}``.

    With ``topics`` None (every topic), a topic of a type outside the Jazzy typestore is skipped and
    ``warn`` gets one line naming it and its type (:class:`ConfigError` when no topic is left); such a topic
    named in ``topics`` is a :class:`ConfigError`.
    """
    reader = BagReader(bag)
    wanted = sorted(reader.topics) if topics is None else list(topics)
    unknown = [t for t in wanted if t not in reader.topics]
    if unknown:
        raise ConfigError(f"--topics: {unknown[0]!r} is not in the bag; bag topics: {sorted(reader.topics)}")
    foreign = [t for t in wanted if not decodable(reader.topics[t].typename)]
    if foreign and topics is not None:
        t = foreign[0]
        raise ConfigError(f"--topics: {t}: message type {reader.topics[t].typename!r} is not in the Jazzy "
                          f"typestore; it cannot be decoded to CSV")
    if foreign and len(foreign) == len(wanted):
        types = sorted({reader.topics[t].typename for t in foreign})
        raise ConfigError(f"no topic of the bag can be decoded to CSV: their types ({', '.join(types)}) are "
                          f"not in the Jazzy typestore")
    for t in foreign:
        warn(f"skipped {t}: message type {reader.topics[t].typename!r} is not in the Jazzy typestore "
             f"(it cannot be decoded to CSV)")
    wanted = [t for t in wanted if t not in foreign]
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--csv {str(out)!r}: cannot create ({exc.strerror})") from None
    columns: dict[str, dict[str, None]] = {t: {"t_s": None} for t in wanted}
    for m in reader.messages(wanted):
        columns[m.topic].update(dict.fromkeys(flatten(m.msg)))
    paths: dict[str, Path] = {}
    handles = {}
    writers = {}
    try:
        for t in wanted:
            paths[t] = out / csv_name(t)
            handles[t] = open(paths[t], "w", newline="", encoding="utf-8")
            writers[t] = csv.DictWriter(handles[t], fieldnames=list(columns[t]), restval="")
            writers[t].writeheader()
        for m in reader.messages(wanted):
            row = flatten(m.msg)
            row["t_s"] = repr(m.log_time_ns / 1e9)
            writers[m.topic].writerow(row)
    finally:
        for h in handles.values():
            h.close()
    return paths
