"""Node parameters on every backend: one schema (``wingtunnel.config.schema``), one precedence rule.

``declare_parameters(schema, values)`` merges, in increasing precedence:

1. the schema defaults;
2. ``values`` given by the node code (e.g. taken from a session file);
3. the node's parameter overrides given to ``Backend.create_node(parameters=...)`` (on rclpy: the launch
   file / ``--ros-args -p`` / parameter YAML), as a ROS parameter override wins over a declared default.

The merged mapping is validated with :func:`wingtunnel.config.schema.validate`; errors are one-line
:class:`~wingtunnel.errors.ConfigError` naming ``<node_name>.<key>``. Overrides must all belong to the
schema (a typo in a parameter file is an error, not silently ignored), so a node declares its whole schema in
one call.

ROS parameters are flat (``a.b`` for nested keys); :func:`flatten` / :func:`unflatten` convert between the
nested dicts of a schema with ``dict`` fields and ROS's dotted names.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from wingtunnel.config.schema import Field, load_yaml, validate
from wingtunnel.errors import ConfigError

__all__ = ["NOT_A_ROS_VALUE", "flatten", "load_ros_params", "parse_yaml_fields", "resolve_parameters",
           "ros_parameter_value", "unflatten"]


def resolve_parameters(node_name: str, schema: Sequence[Field], values: Mapping[str, Any] | None,
                       overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """Merge ``values`` and ``overrides`` (nested or dotted keys) and validate them against ``schema``."""
    merged: dict[str, Any] = {}
    for source in (values or {}), (overrides or {}):
        _deep_update(merged, unflatten(dict(source)))
    return validate(merged, schema, node_name)


def _deep_update(dst: dict[str, Any], src: Mapping[str, Any]) -> None:
    for key, value in src.items():
        if isinstance(value, Mapping) and isinstance(dst.get(key), dict):
            _deep_update(dst[key], value)
        else:
            dst[key] = dict(value) if isinstance(value, Mapping) else value


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists are kept as values)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def unflatten(data: Mapping[str, Any]) -> dict[str, Any]:
    """``{"a.b": 1}`` -> ``{"a": {"b": 1}}``; keys without dots and nested mappings pass through."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        parts = str(key).split(".")
        cur = out
        for part in parts[:-1]:
            nxt = cur.get(part)
            if not isinstance(nxt, dict):
                nxt = {}
                cur[part] = nxt
            cur = nxt
        if isinstance(value, Mapping):
            sub = cur.setdefault(parts[-1], {})
            if isinstance(sub, dict):
                _deep_update(sub, unflatten(value))
            else:
                cur[parts[-1]] = unflatten(value)
        else:
            cur[parts[-1]] = value
    return out


#: :func:`ros_parameter_value` of a value ROS parameters cannot hold at all (``None``).
NOT_A_ROS_VALUE = object()


def ros_parameter_value(value: Any) -> Any:
    """``value`` as a ROS 2 parameter can hold it.

    ROS parameters are bool, int, float, str or a *homogeneous* array of one of those. ``None`` (a session's
    null: "use the default") has no ROS value: :data:`NOT_A_ROS_VALUE`, so the node takes the schema default
    (rclpy refuses to declare a statically typed parameter from ``PARAMETER_NOT_SET``). A list that is not
    homogeneous (lists of dicts or of lists, ints mixed with floats) becomes its YAML text, which the node
    parses back for list and dict fields. An empty list stays a list.
    """
    if value is None:
        return NOT_A_ROS_VALUE
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        items = list(value)
        if not items:
            return []
        for kind in (bool, str):
            if all(isinstance(v, kind) for v in items):
                return items
        if all(isinstance(v, int) and not isinstance(v, bool) for v in items):
            return items
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in items):
            return [float(v) for v in items]
        import yaml

        return yaml.safe_dump(items, default_flow_style=True).strip()
    return value


def parse_yaml_fields(schema: Sequence[Field], values: dict[str, Any]) -> dict[str, Any]:
    """``values`` (nested) with every list- or dict-kind field given as text parsed as YAML, at any depth (the
    way :func:`ros_parameter_value` passes values ROS cannot hold)."""
    from wingtunnel.config.schema import yaml_value

    out = dict(values)
    for f in schema:
        kind = f.kind if isinstance(f.kind, str) else f.kind.__name__
        v = out.get(f.name)
        if kind in ("list", "dict") and isinstance(v, str):
            out[f.name] = v = yaml_value(v)
        if kind == "dict" and f.fields and isinstance(v, dict):
            out[f.name] = parse_yaml_fields(f.fields, v)
    return out


def load_ros_params(path: str | Path, node_name: str, namespace: str = "/") -> dict[str, Any]:
    """The parameters of ``node_name`` in a ROS 2 parameter YAML file (``<node>: ros__parameters: {...}``).

    Sections apply in ROS's order of precedence, later winning: ``/**``, ``<node>``, ``/<node>``,
    ``<ns>/<node>`` (each may also carry a leading ``/``). Unknown nodes' sections are ignored.
    """
    data = load_yaml(path)
    ns = namespace.rstrip("/")
    wanted = ["/**", "**", node_name, "/" + node_name, f"{ns}/{node_name}", f"{ns}/{node_name}".lstrip("/")]
    out: dict[str, Any] = {}
    for key in dict.fromkeys(wanted):
        section = data.get(key)
        if section is None:
            continue
        if not isinstance(section, Mapping) or "ros__parameters" not in section:
            raise ConfigError(f"{path}: {key}: expected a mapping with 'ros__parameters'")
        params = section["ros__parameters"] or {}
        if not isinstance(params, Mapping):
            raise ConfigError(f"{path}: {key}.ros__parameters: expected a mapping")
        _deep_update(out, unflatten(dict(params)))
    return out
