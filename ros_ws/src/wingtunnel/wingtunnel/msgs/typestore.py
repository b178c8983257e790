"""The one source of ROS 2 message definitions: rosbags' Jazzy typestore.

DDS types (``wingtunnel.transport.dds``), MCAP schemas (``wingtunnel.bags``) and in-process messages all come
from :data:`TYPESTORE`. rosbags' Jazzy store carries the common_interfaces messages but not
the services we use, so ``std_srvs/srv/Trigger`` and rcl_interfaces' parameter services
(``rcl_interfaces/srv/GetParameters`` ...) are registered here from their verbatim ``.srv`` texts
(:data:`SERVICE_FILES`, files beside this module), each split into ``<srv>_Request`` and ``<srv>_Response`` as
rosidl does.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["TYPESTORE", "deserialize", "msg_class", "msgdef", "serialize", "type_hash"]


#: Services not in rosbags' store: type name -> its verbatim ``.srv`` file beside this module.
SERVICE_FILES: dict[str, str] = {
    "std_srvs/srv/Trigger": "Trigger.srv",
    **{f"rcl_interfaces/srv/{n}": f"rcl_interfaces/{n}.srv" for n in (
        "ListParameters", "GetParameters", "GetParameterTypes", "DescribeParameters", "SetParameters",
        "SetParametersAtomically")},
}


def _srv_types(srv: str, text: str) -> dict[str, Any]:
    pkg = srv.split("/")[0]
    # a bare message type (``ParameterValue[] values``) is the service's own package's message
    lines = [re.sub(r"^(\s*)([A-Z]\w*)", rf"\1{pkg}/\2", ln) for ln in text.splitlines()
             if not ln.lstrip().startswith("#")]
    request, response = "\n".join(lines).split("---")
    # rosidl gives an empty request structure one uint8 member named structure_needs_at_least_one_member.
    if not request.strip():
        request = "uint8 structure_needs_at_least_one_member"
    types: dict[str, Any] = {}
    types.update(get_types_from_msg(request, f"{srv}_Request"))
    types.update(get_types_from_msg(response, f"{srv}_Response"))
    return types


def _build() -> Typestore:
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    here = Path(__file__).parent
    for srv, fname in SERVICE_FILES.items():
        types.update(_srv_types(srv, (here / fname).read_text(encoding="utf-8")))
    # rosbags normalises "pkg/srv/Name" to "pkg/srv/msg/Name"; keep the rosidl names.
    store.register({name.replace("/srv/msg/", "/srv/"): value for name, value in types.items()})
    return store


TYPESTORE: Typestore = _build()


def msg_class(typename: str) -> Any:
    """The dataclass of ``typename`` (e.g. ``sensor_msgs/msg/Range``)."""
    try:
        return TYPESTORE.types[typename]
    except KeyError:
        raise KeyError(f"unknown message type {typename!r}") from None


def serialize(msg: Any, typename: str) -> bytes:
    """CDR bytes of ``msg`` (little-endian, 4-byte encapsulation header), as on the wire and in bags."""
    return bytes(TYPESTORE.serialize_cdr(msg, typename))


def deserialize(data: bytes | bytearray | memoryview, typename: str) -> Any:
    """Inverse of :func:`serialize`."""
    return TYPESTORE.deserialize_cdr(bytes(data), typename)


@cache
def msgdef(typename: str) -> str:
    """Full concatenated ``ros2msg`` definition text, as rosbag2 stores it in MCAP schemas."""
    text, _ = TYPESTORE.generate_msgdef(typename, ros_version=2)
    return text


@cache
def type_hash(typename: str) -> str:
    """The ROS 2 Jazzy ``RIHS01_<sha256>`` type hash of ``typename``, exactly as rosidl computes it.

    One function for DDS USER_DATA, bag channel metadata and metadata.yaml: it is
    :func:`wingtunnel.msgs.hashes.ros_type_hash` (rosbags' hash, corrected for ``char`` fields).
    """
    from wingtunnel.msgs.hashes import ros_type_hash  # hashes imports this module

    return ros_type_hash(typename)
