"""``surface/joint_states``: a stamped sensor_msgs/JointState as the twin's inputs (no rclpy).

The live node (:mod:`athena_ros.ros.node`) and the offline replay
(:mod:`athena_ros.replay`) both turn a JointState into inputs with
:func:`joint_state_inputs` and choose its stamp with :func:`effective_stamp`,
so a bag of JointStates drives the twin the same way live and offline.

Joints and fields (SI, REP 103; the sign conventions of the Float64 topics):

============  ========================  ==========================  =======================
joint         ``position``              ``velocity``                ``effort``
============  ========================  ==========================  =======================
``winch``     depth counter, m          line speed, m/s, + into     measured hook load, N
                                        the hole
``top_drive`` (not used)                rotary speed, rad/s, +      measured surface
                                        clockwise from above        torque, N·m
============  ========================  ==========================  =======================

* Any joint, any array may be missing: an array is either empty or as long
  as ``name`` (the JointState convention); an array of another length is
  malformed and ignored as a whole (:attr:`JointStateInputs.problems`).
  Other joint names are ignored (listed in :attr:`JointStateInputs.unknown`).
* A NaN entry means "no value" (the JointState convention for a field a joint
  does not report) and is ignored; ±Inf is passed on, so the twin rejects and
  counts it like any implausible value.
* When the winch has both a finite ``position`` and ``velocity``, the depth
  counter drives the model (it does not drift) and the velocity is not used:
  feeding both would switch the twin between velocity and depth-counter mode
  at every message.
* Stamp: the header stamp is the model time of the values (they take effect
  for the steps that start at or after it).  :func:`effective_stamp` replaces
  an unset stamp (0) and one more than :data:`MAX_STAMP_AHEAD` ahead of the
  clock (a rig clock not synchronised with the twin's) with the arrival time,
  and says why.  A stamp the model has already passed takes effect at once
  (the twin core counts it as late).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from athena_ros.twin.core import NS, InputKind

WINCH = "winch"
TOP_DRIVE = "top_drive"
#: Joint names the twin reads.
JOINTS: tuple[str, ...] = (WINCH, TOP_DRIVE)
#: (joint, field) → the input it is.  The top drive's position (an angle) is not used.
FIELDS: Mapping[tuple[str, str], InputKind] = {
    (WINCH, "position"): InputKind.WINCH_POSITION,
    (WINCH, "velocity"): InputKind.WINCH_VELOCITY,
    (WINCH, "effort"): InputKind.HOOKLOAD,
    (TOP_DRIVE, "velocity"): InputKind.TOP_DRIVE_SPEED,
    (TOP_DRIVE, "effort"): InputKind.TORQUE,
}
#: The field that carries each input (the inverse of :data:`FIELDS`).
SOURCE: Mapping[InputKind, tuple[str, str]] = {kind: key for key, kind in FIELDS.items()}
_ARRAYS = ("position", "velocity", "effort")
#: A header stamp more than this far ahead of the clock (s) is not believed: the arrival time is used.
MAX_STAMP_AHEAD = 1.0


class JointStateInputs(NamedTuple):
    """What one JointState says: its header stamp (ns; 0 = unset), the inputs in it, and what was ignored."""

    stamp_ns: int
    values: tuple[tuple[InputKind, float], ...]
    unknown: tuple[str, ...] = ()
    problems: tuple[str, ...] = ()


def header_stamp_ns(msg: Any) -> int:
    """The header stamp of a JointState (rclpy or rosbags message), ns."""
    stamp = msg.header.stamp
    return int(stamp.sec) * NS + int(stamp.nanosec)


def joint_state_inputs(msg: Any) -> JointStateInputs:
    """The inputs of a decoded JointState (an rclpy message or a rosbags one): see the module docstring."""
    names = [str(n) for n in msg.name]
    arrays: dict[str, Sequence[float]] = {}
    problems: list[str] = []
    for field in _ARRAYS:
        values = getattr(msg, field)
        if len(values) == 0:
            continue
        if len(values) != len(names):
            problems.append(f"{field} has {len(values)} entries for {len(names)} names: ignored")
            continue
        arrays[field] = values
    found: dict[InputKind, float] = {}
    unknown: list[str] = []
    for index, name in enumerate(names):
        if name not in JOINTS:
            unknown.append(name)
            continue
        for field, values in arrays.items():
            kind = FIELDS.get((name, field))
            if kind is None:
                continue
            value = float(values[index])
            if not math.isnan(value):
                found[kind] = value
    if InputKind.WINCH_POSITION in found and math.isfinite(found[InputKind.WINCH_POSITION]):
        found.pop(InputKind.WINCH_VELOCITY, None)  # the depth counter drives; see the module docstring
    ordered = tuple((kind, found[kind]) for kind in InputKind if kind in found)
    return JointStateInputs(header_stamp_ns(msg), ordered, tuple(unknown), tuple(problems))


def effective_stamp(header_ns: int, clock_ns: int) -> tuple[int, str | None]:
    """The stamp the twin uses for a JointState stamped ``header_ns`` arriving at ``clock_ns``,
    and why it is not the header stamp (None when it is)."""
    if header_ns <= 0:
        return int(clock_ns), "unset header stamp: arrival time used"
    ahead = header_ns - clock_ns
    if ahead > round(MAX_STAMP_AHEAD * NS):
        return int(clock_ns), (f"header stamp {ahead / NS:.3f} s ahead of the clock (more than "
                               f"{MAX_STAMP_AHEAD:g} s: clocks not synchronised?): arrival time used")
    return int(header_ns), None


# --------------------------------------------------------------------------- making JointStates (bags, tests)


def joint_state(stamp_ns: int, joints: Mapping[str, Mapping[str, float]]) -> Any:
    """A rosbags sensor_msgs/JointState: ``{"winch": {"velocity": -1.5, "effort": 2e4}, ...}``.

    An array is filled only if some joint has that field (NaN for the joints that do not)."""
    from athena_ros import bag as bags

    types = bags.typestore().types
    names = list(joints)
    arrays = {}
    for field in _ARRAYS:
        if any(field in fields for fields in joints.values()):
            arrays[field] = np.array([float(joints[n].get(field, math.nan)) for n in names], dtype=np.float64)
        else:
            arrays[field] = np.array([], dtype=np.float64)
    sec, nanosec = divmod(int(stamp_ns), NS)
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                                          frame_id="")
    return types["sensor_msgs/msg/JointState"](header=header, name=names, **arrays)


def joint_state_bag(source: str | Path, out: str | Path, *, latency_ns: int = 0,
                    topic: str | None = None) -> int:
    """Rewrite the Float64 inputs of bag ``source`` as one JointState per time into bag ``out``.

    Every message of ``surface/winch/velocity`` … ``surface/torque`` at bag time t becomes a field of
    the JointState stamped t, written at log time ``t + latency_ns`` (a recorder receives it a little
    later); other topics are left out.  Returns the number of JointStates written.
    """
    from athena_ros import bag as bags
    from athena_ros.twin import topics

    name = topic or topics.JOINT_STATES.bag_name
    kinds = {kind.topic: kind for kind in InputKind}
    groups: dict[int, dict[str, dict[str, float]]] = {}
    for m in bags.iter_bag(source, decode=False):
        spec = topics.match_topic(m.topic, topics.FLOAT_INPUTS)
        if spec is None or m.msgtype != spec.msgtype:
            continue
        joint, field = SOURCE[kinds[spec]]
        groups.setdefault(m.timestamp_ns, {}).setdefault(joint, {})[field] = float(bags.decode(m).data)
    with bags.BagWriter(out, flush_interval=math.inf, custom_data={"source": f"joint_state_bag {source}"}) as bag:
        bag.add_topic(name, topics.JOINT_STATE, topics.JOINT_STATES.qos)
        for stamp in sorted(groups):
            bag.write(name, stamp + int(latency_ns), joint_state(stamp, _ordered(groups[stamp])))
    return len(groups)


def _ordered(joints: Mapping[str, Mapping[str, float]]) -> dict[str, Mapping[str, float]]:
    return {name: joints[name] for name in JOINTS if name in joints}


def inputs_text(values: Iterable[tuple[InputKind, float]]) -> str:
    """``surface/winch/velocity = -1.5, surface/hookload = 2e+04`` (log lines)."""
    return ", ".join(f"{kind.value} = {value:g}" for kind, value in values)
