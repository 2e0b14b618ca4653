"""CDR bytes of the twin's sample messages, built directly (no message objects, no rclpy).

The live node publishes every output sample (8–9 messages, two of them the string profiles, one
float per node) at ``publish_rate`` and records the same bytes.  Building an rclpy message and
serialising it converts a profile element by element (``ndarray.tolist()``, then the message's
``array('d')``, then the C serialiser).  These encoders write the same bytes from the numpy array
in one copy.  ``rclpy.serialization.serialize_message`` is the reference: test_cdr.py checks, for
each type, the same length and the same bytes except alignment padding (Fast CDR leaves padding
bytes uninitialised; here they are 0), and that rclpy deserialises ours to the same message.

Format: XCDR1 little endian as ROS 2 (rmw_fastrtps, rosbag2) writes it: the 4-byte encapsulation
header ``00 01 00 00``, then the fields, each aligned to its own size counted from the end of the
header; a string is a uint32 length (with the terminating NUL) and its bytes; a sequence is a
uint32 count and its elements.

* ``std_msgs/Float64``: one float64 (offset 0: aligned).
* ``std_msgs/String``: one string.
* ``std_msgs/Float64MultiArray``: ``layout.dim`` (a sequence of one ``MultiArrayDimension``:
  ``label`` string, ``size`` and ``stride`` uint32), ``layout.data_offset`` uint32 (0), then
  ``data`` (uint32 count, padding to 8, the float64s): the message the node has always sent, label
  ``"md"`` and size = stride = the profile's length.
"""

from __future__ import annotations

import struct

import numpy as np

#: Encapsulation header: CDR little endian, no options.
HEADER = b"\x00\x01\x00\x00"
#: Label of the one dimension of a profile (Float64MultiArray).
PROFILE_LABEL = "md"

_FLOAT64 = struct.Struct("<4sd")
_UINT32 = struct.Struct("<I")


def _pad(offset: int, align: int) -> int:
    """Padding bytes that bring ``offset`` (from the end of the header) to a multiple of ``align``."""
    return -offset % align


def float64(value: float) -> bytes:
    """``std_msgs/Float64``."""
    return _FLOAT64.pack(HEADER, float(value))


def string(text: str) -> bytes:
    """``std_msgs/String`` (UTF-8)."""
    raw = str(text).encode("utf-8")
    return HEADER + _UINT32.pack(len(raw) + 1) + raw + b"\x00"


def _profile_prefix(n: int, label: str = PROFILE_LABEL) -> bytes:
    """Everything of a Float64MultiArray before its data's float64s (layout, count, padding)."""
    name = label.encode("utf-8") + b"\x00"
    body = _UINT32.pack(1) + _UINT32.pack(len(name)) + name
    body += b"\x00" * _pad(len(body), 4)
    body += struct.pack("<III", n, n, 0) + _UINT32.pack(n)
    body += b"\x00" * _pad(len(body), 8)
    return HEADER + body


_PREFIXES: dict[int, bytes] = {}


def float64_array(values: np.ndarray) -> bytes:
    """``std_msgs/Float64MultiArray`` of a profile (one dimension ``"md"``, size = stride = its length)."""
    data = np.ascontiguousarray(values, dtype="<f8").reshape(-1)
    n = int(data.size)
    prefix = _PREFIXES.get(n)
    if prefix is None:
        if len(_PREFIXES) > 64:  # a moving string changes its node count: keep the cache small
            _PREFIXES.clear()
        prefix = _PREFIXES[n] = _profile_prefix(n)
    return prefix + data.tobytes()
