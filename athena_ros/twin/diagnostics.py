"""The twin's ``/diagnostics``: :class:`DiagnosticEntry` records and the DiagnosticArray built from them.

:class:`~athena_ros.twin.core.TwinCore` reports its state as :class:`DiagnosticEntry` values (no ROS
types); :func:`diagnostic_array` makes the ``diagnostic_msgs/msg/DiagnosticArray`` the node publishes
and records.  Moved out of :mod:`athena_ros.bag` (issue 9): the bag module writes and reads bags and
holds no twin policy.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

import athena_ros.bag as bags
from athena_ros.twin import topics

__all__ = ["DiagnosticEntry", "diagnostic_array"]


class DiagnosticEntry(NamedTuple):
    """One diagnostic_msgs/DiagnosticStatus: level 0 OK, 1 WARN, 2 ERROR, 3 STALE."""

    level: int
    name: str
    message: str
    values: Mapping[str, str]
    hardware_id: str = "athena_twin"


def diagnostic_array(stamp_ns: int, entries: Iterable[DiagnosticEntry]) -> Any:
    """diagnostic_msgs/msg/DiagnosticArray of ``entries``."""
    types = bags.typestore().types
    header = types["std_msgs/msg/Header"](stamp=bags.time_msg(stamp_ns), frame_id="")
    status = [
        types["diagnostic_msgs/msg/DiagnosticStatus"](
            level=int(e.level),
            name=e.name,
            message=e.message,
            hardware_id=e.hardware_id,
            values=[types["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in e.values.items()],
        )
        for e in entries
    ]
    return types[topics.DIAGNOSTIC_ARRAY](header=header, status=status)
