"""USER_DATA type hashes equal the ones rosidl generated for a real ROS 2 Jazzy (its share/<pkg>/*/<T>.json),
where such an install is on AMENT_PREFIX_PATH; skipped elsewhere."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from test_dds_types import SESSION_TYPES

from wingtunnel.msgs.hashes import ros_type_hash


def _rosidl_hash(typename: str) -> str | None:
    pkg, kind, name = typename.split("/")
    base = name.rsplit("_", 1)[0] if kind == "srv" else name
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        path = Path(prefix) / "share" / pkg / kind / f"{base}.json"
        if path.is_file():
            for entry in json.loads(path.read_text())["type_hashes"]:
                if entry["type_name"] == typename:
                    return str(entry["hash_string"])
    return None


PARAMETER_SERVICE_TYPES = [f"rcl_interfaces/srv/{n}_{part}" for n in (
    "ListParameters", "GetParameters", "GetParameterTypes", "DescribeParameters", "SetParameters",
    "SetParametersAtomically") for part in ("Request", "Response")]


@pytest.mark.rclpy
@pytest.mark.parametrize("typename", SESSION_TYPES + PARAMETER_SERVICE_TYPES)
def test_type_hash_matches_rosidl(typename: str) -> None:
    expected = _rosidl_hash(typename)
    if expected is None:
        pytest.skip(f"no rosidl type description of {typename} on AMENT_PREFIX_PATH")
    assert ros_type_hash(typename) == expected


def test_discovery_info_hash_maps_char_to_uint8() -> None:
    # rmw_dds_common/msg/ParticipantEntitiesInfo as rosidl hashes it in ROS 2 Jazzy (share/rmw_dds_common/msg/
    # ParticipantEntitiesInfo.json of a Jazzy build); rosbags' own hash treats Gid's char[16] as char.
    assert ros_type_hash("rmw_dds_common/msg/ParticipantEntitiesInfo") == (
        "RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e")
