"""The generated fast CDR codec agrees byte for byte with rosbags' serializer on every session type."""

from __future__ import annotations

import random

import numpy as np
import pytest
from test_dds_types import SESSION_TYPES, _random_msg

from wingtunnel.msgs.cdr import decoder, encoder
from wingtunnel.msgs.convert import make
from wingtunnel.msgs.typestore import TYPESTORE, serialize

EXTRA_TYPES = ["sensor_msgs/msg/Imu", "sensor_msgs/msg/CameraInfo", "std_msgs/msg/Float64MultiArray",
               "sensor_msgs/msg/PointCloud2", "geometry_msgs/msg/PoseWithCovarianceStamped"]


@pytest.mark.parametrize("typename", SESSION_TYPES + EXTRA_TYPES)
def test_encoder_equals_rosbags_and_decoder_inverts(typename: str) -> None:
    rng = random.Random("cdr" + typename)
    enc, dec = encoder(typename), decoder(typename)
    for _ in range(30):
        msg = _random_msg(typename, rng)
        data = enc(msg)
        assert data == serialize(msg, typename)
        back = dec(data)
        assert serialize(back, typename) == data
        ref = TYPESTORE.deserialize_cdr(data, typename)
        assert repr(back) == repr(ref)


def test_empty_sequences_followed_by_misaligned_fields() -> None:
    # JointState with no names but positions, and the reverse: alignment after empty sequences
    for kw in ({"name": [], "position": np.array([1.5])}, {"name": ["a"], "position": np.zeros(0)},
               {"name": ["abc"], "position": np.zeros(0), "velocity": np.array([2.0])}):
        msg = make("sensor_msgs/msg/JointState", **kw)
        assert encoder("sensor_msgs/msg/JointState")(msg) == serialize(msg, "sensor_msgs/msg/JointState")


def test_big_endian_input_is_decoded_by_rosbags() -> None:
    msg = make("sensor_msgs/msg/Range", range=0.5)
    big = bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/Range", little_endian=False))
    assert big[1] == 0
    assert decoder("sensor_msgs/msg/Range")(big).range == 0.5


@pytest.mark.parametrize("n", [0, 1, 64, 65, 300])
def test_float64_sequences_of_any_length_decode_as_rosbags(n: int) -> None:
    # short float64 sequences are read with one struct call, long ones with numpy: both as rosbags
    rng = np.random.default_rng(n)
    msg = make("sensor_msgs/msg/JointState", name=[f"j{i}" for i in range(n % 7)],
               position=rng.standard_normal(n), velocity=np.full(n, np.nan), effort=np.zeros(0))
    data = encoder("sensor_msgs/msg/JointState")(msg)
    back = decoder("sensor_msgs/msg/JointState")(data)
    ref = TYPESTORE.deserialize_cdr(data, "sensor_msgs/msg/JointState")
    for field in ("position", "velocity", "effort"):
        got, want = getattr(back, field), getattr(ref, field)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert got.tobytes() == want.tobytes()
