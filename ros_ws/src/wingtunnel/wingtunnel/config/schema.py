"""One configuration schema mechanism for every YAML and every parameter set in wingtunnel.

A schema is a tuple of :class:`Field`. :func:`validate` checks a mapping against it and returns a plain
dict with defaults filled in. Every failure is a :class:`~wingtunnel.errors.ConfigError` whose one-line
message names the full key path and the accepted range, for example::

    wing.semispan_m: expected a number > 0, got -1.0

Unknown keys are errors (with the closest known key suggested), NaN and infinity are refused for numbers,
and booleans are never accepted where a number is expected.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from wingtunnel.errors import ConfigError

__all__ = ["REQUIRED", "Field", "load_yaml", "validate", "yaml_value"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()
"""Sentinel default: the key must be given."""


@dataclass(frozen=True)
class Field:
    """One key of a schema.

    Parameters
    ----------
    name
        Key name; carries its SI unit as a suffix (``airspeed_m_s``, ``flap_rad``, ``voltage_v``).
    kind
        ``float``, ``int``, ``bool``, ``str``, ``list`` (of floats unless ``item`` says otherwise),
        ``dict`` (nested schema in ``fields``) or ``any``.
    default
        Value used when the key is absent; :data:`REQUIRED` makes it mandatory.
    gt, ge, lt, le
        Bounds for numbers (and for every element of a number list).
    choices
        Allowed values for strings (or any kind).
    fields
        Nested schema for ``dict`` fields, or for each element of a ``list`` of dicts.
    item
        Element kind of a ``list``: ``float`` (default), ``int``, ``str`` or ``dict``.
    length
        Required list length, or ``None``.
    check
        Extra validator ``f(value) -> str | None`` returning an error text (without the key) or ``None``; a
        text starting with ``[i]`` names an element of a list (``steps[1]: ...``).
    doc
        One-line description for generated documentation.
    """

    name: str
    kind: type | str
    default: Any = REQUIRED
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: Sequence[Any] | None = None
    fields: tuple[Field, ...] | None = None
    item: type | str = float
    length: int | None = None
    check: Callable[[Any], str | None] | None = None
    doc: str = ""
    nullable: bool = field(default=False)

    def range_text(self) -> str:
        """Human text of the accepted range, e.g. ``a number > 0 and <= 90``."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) if isinstance(c, str) else str(c) for c in self.choices)
        kind = self.kind if isinstance(self.kind, str) else self.kind.__name__
        base = {"float": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
                "list": "a list", "dict": "a mapping", "any": "a value"}.get(kind, kind)
        parts = []
        for op, val in ((">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le)):
            if val is not None:
                parts.append(f"{op} {_fmt(val)}")
        if self.kind == "list" or self.kind is list:
            item = self.item if isinstance(self.item, str) else self.item.__name__
            base = f"a list of {item}s" + (f" of length {self.length}" if self.length else "")
        text = base + (" " + " and ".join(parts) if parts else "")
        if self.nullable:
            text += " (or null)"
        return text


def _fmt(v: float) -> str:
    return f"{v:g}"


def _kind_name(kind: type | str) -> str:
    return kind if isinstance(kind, str) else kind.__name__


def _check_number(path: str, f: Field, value: Any, as_int: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r}")
    if as_int and not float(value).is_integer():
        raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r} (NaN and infinity are refused)")
    bad = ((f.gt is not None and not x > f.gt) or (f.ge is not None and not x >= f.ge)
           or (f.lt is not None and not x < f.lt) or (f.le is not None and not x <= f.le))
    if bad:
        raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r}")
    return int(value) if as_int else x


def _check_value(path: str, f: Field, value: Any) -> Any:
    if value is None and f.nullable:
        return None
    kind = _kind_name(f.kind)
    if kind == "float":
        out: Any = _check_number(path, f, value, as_int=False)
    elif kind == "int":
        out = _check_number(path, f, value, as_int=True)
    elif kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        out = value
    elif kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r}")
        out = value
    elif kind == "dict":
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path}: expected a mapping, got {value!r}")
        out = validate(value, f.fields or (), path) if f.fields is not None else dict(value)
    elif kind == "list":
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r}")
        if f.length is not None and len(value) != f.length:
            raise ConfigError(f"{path}: expected {f.range_text()}, got {len(value)} elements")
        item_field = Field(name=f.name, kind=f.item, gt=f.gt, ge=f.ge, lt=f.lt, le=f.le,
                           choices=f.choices, fields=f.fields)
        out = [_check_value(f"{path}[{i}]", item_field, v) for i, v in enumerate(value)]
        if f.check is not None:
            msg = f.check(out)
            if msg:
                raise ConfigError(_check_text(path, msg))
        return out
    elif kind == "any":
        out = value
    else:  # pragma: no cover - programming error in a schema
        raise TypeError(f"unknown field kind {kind!r} for {path}")
    if f.choices is not None and kind != "list" and out not in f.choices:
        hint = difflib.get_close_matches(str(out), [str(c) for c in f.choices], n=1)
        extra = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ConfigError(f"{path}: expected {f.range_text()}, got {value!r}{extra}")
    if f.check is not None:
        msg = f.check(out)
        if msg:
            raise ConfigError(_check_text(path, msg))
    return out


def _check_text(path: str, msg: str) -> str:
    """A check's error text after the key path (``[i]...`` names an element: ``steps[1]: ...``)."""
    return f"{path}{msg}" if msg.startswith("[") else f"{path}: {msg}"


def validate(data: Mapping[str, Any] | None, fields: Sequence[Field], where: str = "") -> dict[str, Any]:
    """Validate ``data`` against ``fields`` and return a new dict with defaults filled in.

    Parameters
    ----------
    data
        The mapping to check (``None`` counts as empty).
    fields
        The schema.
    where
        Key path prefix used in error messages (``"wing"`` gives ``wing.semispan_m: ...``).

    Raises
    ------
    ConfigError
        On an unknown key, a missing required key, a wrong type or a value out of range.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or 'configuration'}: expected a mapping, got {data!r}")
    known = {f.name: f for f in fields}
    prefix = f"{where}." if where else ""
    for key in data:
        if key not in known:
            hint = difflib.get_close_matches(str(key), list(known), n=1)
            extra = f" (did you mean {hint[0]!r}?)" if hint else ""
            allowed = ", ".join(sorted(known))
            raise ConfigError(f"{prefix}{key}: unknown key{extra}; known keys: {allowed}")
    out: dict[str, Any] = {}
    for f in fields:
        path = prefix + f.name
        if f.name in data:
            out[f.name] = _check_value(path, f, data[f.name])
        elif f.default is REQUIRED:
            raise ConfigError(f"{path}: missing required key ({f.range_text()})")
        elif f.kind == "dict" and f.fields is not None and f.default is None and not f.nullable:
            out[f.name] = validate({}, f.fields, path)
        else:
            default = f.default
            out[f.name] = (list(default) if isinstance(default, list)
                           else dict(default) if isinstance(default, dict) else default)
    return out


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``9.77e6`` and ``1e-3`` as floats (YAML 1.2 style; PyYAML's 1.1 rule
    wants a dot and a signed exponent and would return the string ``'9.77e6'``), and refuses a key given
    twice in one mapping (PyYAML keeps the last one silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # '<<: *anchor' merges may be overridden by the mapping's own keys
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = key in first
                except TypeError:
                    continue  # an unhashable key: SafeLoader's own error
                if seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {key!r} (first given at line {first[key] + 1})", key_node.start_mark)
                first[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def yaml_value(text: str, what: str | None = None) -> Any:
    """One YAML value given as text (``NODE.KEY=VALUE`` options, ROS parameter strings), read as a session
    file is read: ``1e-3`` is a float, as in every YAML file wingtunnel loads (plain ``yaml.safe_load``
    returns the string ``'1e-3'``). Bad syntax: a one-line :class:`ConfigError` naming ``what``, or the
    ``yaml.YAMLError`` itself when ``what`` is ``None``."""
    try:
        return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        if what is None:
            raise
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{what}: not a YAML value ({first}): {text!r}") from None


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path`` with one-line errors for a missing file or bad syntax."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such configuration file")
    try:
        data = yaml.load(p.read_text(encoding="utf-8"), Loader=_Loader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{p}: invalid YAML{where}: {problem}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a YAML mapping at the top level, got {type(data).__name__}")
    return data
