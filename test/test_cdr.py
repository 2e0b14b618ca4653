"""twin/cdr.py: the sample messages' CDR bytes equal rclpy's serialisation (padding aside) and decode back."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64, Float64MultiArray, String

from athena_ros.ros.node import float_array
from athena_ros.twin import cdr


def _same_but_padding(ours: bytes, reference: bytes, padding: list[range]) -> None:
    assert len(ours) == len(reference)
    pad = {i for r in padding for i in r}
    assert all(b == 0 for i, b in enumerate(ours) if i in pad)
    assert bytes(b for i, b in enumerate(ours) if i not in pad) == bytes(
        b for i, b in enumerate(reference) if i not in pad)


@pytest.mark.parametrize("value", [0.0, -1.5, 123456.789, 1e300, -math.inf])
def test_float64_is_rclpys(value: float) -> None:
    assert cdr.float64(value) == serialize_message(Float64(data=value))


def test_float64_nan_decodes_to_nan() -> None:
    assert math.isnan(deserialize_message(cdr.float64(math.nan), Float64).data)


@pytest.mark.parametrize("text", ["", "none", "latched", "firing", "ü€ jar"])
def test_string_is_rclpys(text: str) -> None:
    assert cdr.string(text) == serialize_message(String(data=text))
    assert deserialize_message(cdr.string(text), String).data == text


@pytest.mark.parametrize("n", [1, 2, 3, 164, 1003])
def test_profile_is_rclpys_float_array(n: int) -> None:
    values = np.random.default_rng(n).normal(scale=1e4, size=n)
    ours = cdr.float64_array(values)
    reference = serialize_message(float_array(values))
    # after the 4-byte header: dim count 4, label length 4, "md\0" 3 + 1 padding, size/stride/offset 12,
    # data count 4 = 28 bytes, then 4 bytes of padding to the float64 alignment (offset 32 from the header)
    _same_but_padding(ours, reference, [range(4 + 15, 4 + 16), range(4 + 28, 4 + 32)])
    assert len(ours) == 4 + 32 + 8 * n
    msg = deserialize_message(ours, Float64MultiArray)
    assert np.array_equal(np.asarray(msg.data), values)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [("md", n, n)]
    assert msg.layout.data_offset == 0


def test_profile_of_a_strided_view_is_its_values() -> None:
    values = np.arange(20.0)[::2]
    msg = deserialize_message(cdr.float64_array(values), Float64MultiArray)
    assert list(msg.data) == list(values)
