"""cyclonedds-python IDL types generated at run time from the typestore (one source of truth).

:func:`idl_type` turns ``sensor_msgs/msg/Range`` into an ``IdlStruct`` class named
``sensor_msgs::msg::dds_::Range_`` (the name rmw_cyclonedds_cpp gives it) with every member's exact width:

============================  ==========================================
ROS field                     cyclonedds-python annotation
============================  ==========================================
bool                          ``bool``
byte, char, uint8             ``types.byte`` / ``types.uint8`` (rosidl maps both to 8-bit unsigned)
int8 .. uint64                ``types.int8`` .. ``types.uint64``
float32, float64              ``types.float32``, ``types.float64``
string / string<=N            ``str`` / ``types.bounded_str[N]``
T[N]                          ``types.array[T, N]``
T[] / T[<=N]                  ``types.sequence[T]`` / ``types.sequence[T, N]``
nested message                the generated struct of that message
============================  ==========================================

Every struct is ``@final`` (extensibility final: plain XCDR1 CDR, as ROS 2's Cyclone layer speaks it).
``tests/transport/test_dds_types.py`` checks that the generated types serialize every session message to the
same bytes as rosbags' ``serialize_cdr``.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import numpy as np
from cyclonedds.idl import IdlMeta, IdlStruct
from cyclonedds.idl import types as _types
from rosbags.interfaces import Nodetype

from wingtunnel.msgs.convert import fields_of, from_plain, to_plain
from wingtunnel.transport.names import dds_typename

t: Any = _types

__all__ = ["from_idl", "idl_service_type", "idl_type", "to_idl"]

_PRIMITIVES: dict[str, Any] = {
    # cyclonedds 0.10 (the security-capable binding, docs/security.md) has no types.byte: the same 8 bits
    "bool": bool, "byte": getattr(t, "byte", t.uint8), "char": t.uint8, "int8": t.int8, "uint8": t.uint8,
    "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
    "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64,
}


def _member_type(spec: Any) -> Any:
    kind, rest = spec
    if kind == Nodetype.BASE:
        name, bound = rest
        if name == "string":
            return t.bounded_str[bound] if bound else str
        if name not in _PRIMITIVES:
            raise TypeError(f"unsupported ROS primitive {name!r}")
        return _PRIMITIVES[name]
    if kind == Nodetype.NAME:
        return idl_type(rest)
    sub, length = rest
    inner = _member_type(sub)
    if kind == Nodetype.ARRAY:
        return t.array[inner, length]
    return t.sequence[inner, length] if length else t.sequence[inner]


def _struct(typename: str, header: bool) -> type[IdlStruct]:
    idl_name = dds_typename(typename).replace("::", ".")
    short = typename.split("/")[-1] + "_"
    bases = (IdlStruct,)
    namespace: Any = IdlMeta.__prepare__(short, bases, typename=idl_name)
    if header:
        namespace["__annotations__"]["cdds_request_guid"] = t.uint64
        namespace["__annotations__"]["cdds_request_seq"] = t.int64
    for name, spec in fields_of(typename):
        namespace["__annotations__"][name] = _member_type(spec)
    namespace["__idl_annotations__"]["extensibility"] = "final"
    cls: Any = IdlMeta(short, bases, namespace)
    return dataclasses.dataclass(cls)


@cache
def idl_type(typename: str) -> type[IdlStruct]:
    """The generated final ``IdlStruct`` class of ROS type ``typename``."""
    return _struct(typename, header=False)


@cache
def idl_service_type(typename: str) -> type[IdlStruct]:
    """DDS type of a service request/response topic as rmw_cyclonedds_cpp puts it on the wire.

    rmw_cyclonedds prefixes the payload with ``cdds_request_header_t`` (``uint64 guid; int64 seq``); it
    publishes no XTypes type information (sertype_rmw, XCDR1 only), so endpoints match by type name
    (``std_srvs::srv::dds_::Trigger_Request_``). This struct is that header followed by the fields of
    ``typename``, under the same DDS type name, so Cyclone validates the bytes we write against the right
    layout.
    """
    return _struct(typename, header=True)


def _array_out(arr: np.ndarray, prim: str) -> Any:
    return arr.tolist()


def to_idl(msg: Any, typename: str) -> Any:
    """Typestore dataclass -> instance of :func:`idl_type` ``(typename)``."""
    return to_plain(msg, typename, lambda tn, values: idl_type(tn)(**values), _array_out)


def from_idl(obj: Any, typename: str) -> Any:
    """Instance of the generated IDL type -> typestore dataclass."""
    return from_plain(obj, typename)
