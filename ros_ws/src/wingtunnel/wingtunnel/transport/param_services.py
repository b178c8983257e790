"""ROS 2 parameter services for nodes that are not rclpy nodes (issue 16, item 3).

Every rclpy node serves ``~/list_parameters``, ``~/get_parameters``, ``~/get_parameter_types``,
``~/describe_parameters``, ``~/set_parameters`` and ``~/set_parameters_atomically``
(``rcl_interfaces/srv/*``), which ``ros2 param list/get/describe/set`` call. :func:`serve_parameters` gives a
port node the same six, from the parameters in force (its schema validated them at start) — written once
against the port, so a dds node serves them exactly as an inproc one would.

* Names are ROS's flat, dotted names of the nested schema (``airspeed.airspeed_m_s``); values the form ROS
  parameters hold (:func:`~wingtunnel.transport.params.ros_parameter_value`: a list of dicts is its YAML
  text); a null (no value) is ``PARAMETER_NOT_SET``.
* ``list_parameters`` follows rclpy's ``prefixes`` / ``depth`` rules.
* ``describe_parameters``: type, the schema's doc as description, its accepted range as
  ``additional_constraints``, ``read_only: true``.
* ``set_parameters`` is **refused** for every parameter, with the reason: a node's parameters are validated
  together at start and the loops are built from them (a new laser period, model or gain schedule cannot be
  swapped under a running real-time loop); restart the node with the new value.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from wingtunnel.config.schema import Field
from wingtunnel.msgs.convert import make
from wingtunnel.transport.params import NOT_A_ROS_VALUE, flatten, ros_parameter_value

__all__ = ["PARAMETER_SERVICES", "parameter_table", "serve_parameters"]

#: service suffix -> rcl_interfaces service type
PARAMETER_SERVICES: dict[str, str] = {
    "list_parameters": "rcl_interfaces/srv/ListParameters",
    "get_parameters": "rcl_interfaces/srv/GetParameters",
    "get_parameter_types": "rcl_interfaces/srv/GetParameterTypes",
    "describe_parameters": "rcl_interfaces/srv/DescribeParameters",
    "set_parameters": "rcl_interfaces/srv/SetParameters",
    "set_parameters_atomically": "rcl_interfaces/srv/SetParametersAtomically",
}

# rcl_interfaces/msg/ParameterType
NOT_SET, BOOL, INTEGER, DOUBLE, STRING = 0, 1, 2, 3, 4
BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY = 6, 7, 8, 9
SEP = "."

_FIELDS_OF_VALUE = {
    BOOL: "bool_value",
    INTEGER: "integer_value",
    DOUBLE: "double_value",
    STRING: "string_value",
    BOOL_ARRAY: "bool_array_value",
    INTEGER_ARRAY: "integer_array_value",
    DOUBLE_ARRAY: "double_array_value",
    STRING_ARRAY: "string_array_value",
}


def _fields(schema: Sequence[Field], prefix: str = "") -> dict[str, Field]:
    out: dict[str, Field] = {}
    for f in schema:
        kind = f.kind if isinstance(f.kind, str) else f.kind.__name__
        if kind == "dict" and f.fields:
            out.update(_fields(f.fields, f"{prefix}{f.name}{SEP}"))
        else:
            out[f"{prefix}{f.name}"] = f
    return out


def _type_of(field: Field | None, ros_value: Any) -> int:
    if ros_value is NOT_A_ROS_VALUE:
        return NOT_SET
    if isinstance(ros_value, bool):
        return BOOL
    if isinstance(ros_value, int):
        return INTEGER
    if isinstance(ros_value, float):
        return DOUBLE
    if isinstance(ros_value, str):
        return STRING
    if isinstance(ros_value, list):
        item = field.item if field is not None else float
        kind = item if isinstance(item, str) else item.__name__
        if ros_value:
            first = ros_value[0]
            kind = (
                "bool"
                if isinstance(first, bool)
                else "int"
                if isinstance(first, int)
                else "str"
                if isinstance(first, str)
                else "float"
            )
        return {"bool": BOOL_ARRAY, "int": INTEGER_ARRAY, "str": STRING_ARRAY}.get(kind, DOUBLE_ARRAY)
    return STRING


def parameter_table(
    schema: Sequence[Field], values: Mapping[str, Any]
) -> dict[str, tuple[int, Any, Field | None]]:
    """Flat name -> (ROS parameter type, ROS value, schema field) of the parameters in force."""
    fields = _fields(schema)
    out: dict[str, tuple[int, Any, Field | None]] = {}
    for name, v in flatten(dict(values)).items():
        r = ros_parameter_value(v)
        out[name] = (_type_of(fields.get(name), r), r, fields.get(name))
    return out


def _value_msg(kind: int, value: Any) -> Any:
    import numpy as np

    kw: dict[str, Any] = {"type": kind}
    if kind == INTEGER_ARRAY:
        kw[_FIELDS_OF_VALUE[kind]] = np.asarray(value, dtype=np.int64)
    elif kind == DOUBLE_ARRAY:
        kw[_FIELDS_OF_VALUE[kind]] = np.asarray(value, dtype=np.float64)
    elif kind == BOOL_ARRAY:
        kw[_FIELDS_OF_VALUE[kind]] = list(value)
    elif kind != NOT_SET:
        kw[_FIELDS_OF_VALUE[kind]] = value
    return make("rcl_interfaces/msg/ParameterValue", **kw)


def _list(names: Sequence[str], prefixes: Sequence[str], depth: int) -> tuple[list[str], list[str]]:
    """rclpy's ``list_parameters`` rule (rclpy/parameter_service.py)."""
    out_names: list[str] = []
    out_prefixes: list[str] = []
    dotted = []
    for name in names:
        if SEP in name:
            dotted.append(name)
        elif prefixes:
            out_names.extend(name for p in prefixes if name.startswith(p))
        else:
            out_names.append(name)
    if depth == 1:
        return out_names, out_prefixes
    if depth != 0:
        dotted = [n for n in dotted if n.count(SEP) < depth]
    for name in dotted:
        full = SEP.join(name.split(SEP)[:-1])
        if prefixes:
            for p in prefixes:
                if name.startswith(p + SEP):
                    out_names.append(name)
                    for q in (full, p):
                        if q not in out_prefixes:
                            out_prefixes.append(q)
        else:
            if full not in out_prefixes:
                out_prefixes.append(full)
            out_names.append(name)
    return out_names, out_prefixes


def refusal(node_name: str, name: str) -> str:
    return (
        f"{node_name}: parameters are read-only while the node runs (validated together at start, the loops "
        f"are built from them); restart the node with -p {name}:=<value>"
    )


def serve_parameters(node: Any, schema: Sequence[Field], values: Mapping[str, Any]) -> list[Any]:
    """Create the six parameter services on ``node`` (a port Node) for ``values``; returns the services."""
    table = parameter_table(schema, values)
    names = list(table)
    base = node.name

    def list_cb(req: Any, resp: Any) -> Any:
        n, p = _list(names, list(req.prefixes), int(req.depth))
        return make(
            "rcl_interfaces/srv/ListParameters_Response",
            result=make("rcl_interfaces/msg/ListParametersResult", names=n, prefixes=p),
        )

    def get_cb(req: Any, resp: Any) -> Any:
        vals = [_value_msg(*table[n][:2]) if n in table else _value_msg(NOT_SET, None) for n in req.names]
        return make("rcl_interfaces/srv/GetParameters_Response", values=vals)

    def types_cb(req: Any, resp: Any) -> Any:
        import numpy as np

        t = [table[n][0] if n in table else NOT_SET for n in req.names]
        return make("rcl_interfaces/srv/GetParameterTypes_Response", types=np.asarray(t, dtype=np.uint8))

    def describe_cb(req: Any, resp: Any) -> Any:
        out = []
        for n in req.names:
            kind, _, f = table.get(n, (NOT_SET, None, None))
            out.append(
                make(
                    "rcl_interfaces/msg/ParameterDescriptor",
                    name=n,
                    type=kind,
                    description=f.doc if f is not None else "",
                    additional_constraints=f.range_text() if f is not None else "unknown parameter",
                    read_only=True,
                )
            )
        return make("rcl_interfaces/srv/DescribeParameters_Response", descriptors=out)

    def result(name: str) -> Any:
        reason = refusal(base, name) if name in table else f"{base}: no parameter {name!r}"
        return make("rcl_interfaces/msg/SetParametersResult", successful=False, reason=reason)

    def set_cb(req: Any, resp: Any) -> Any:
        return make(
            "rcl_interfaces/srv/SetParameters_Response", results=[result(p.name) for p in req.parameters]
        )

    def set_atomic_cb(req: Any, resp: Any) -> Any:
        first = req.parameters[0].name if req.parameters else ""
        return make("rcl_interfaces/srv/SetParametersAtomically_Response", result=result(first))

    callbacks: dict[str, Callable[[Any, Any], Any]] = {
        "list_parameters": list_cb,
        "get_parameters": get_cb,
        "get_parameter_types": types_cb,
        "describe_parameters": describe_cb,
        "set_parameters": set_cb,
        "set_parameters_atomically": set_atomic_cb,
    }
    return [node.create_service(PARAMETER_SERVICES[k], f"~/{k}", cb) for k, cb in callbacks.items()]
