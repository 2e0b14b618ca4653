"""The twin's topics, message types, units and QoS (ros.md "Topics"), as data.

No rclpy here: the node, the player, the bag writer and the offline replay
all read this one table.  Names are relative (REP 103/144); a bag stores them
resolved, with a leading ``/``.  Units are SI (REP 103).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple


class QosKind(enum.Enum):
    """The three QoS profiles of ros.md "QoS".

    * ``SENSOR``: a best-effort subscription, depth 100; it matches both
      sensor-data (best effort) and reliable publishers (every input: motion,
      measurements, joint states).
    * ``RELIABLE``: reliable, volatile, keep last 10 (outputs).
    * ``LATCHED``: reliable, transient-local, keep last 1 (``string/md``).
    """

    SENSOR = "sensor"
    RELIABLE = "reliable"
    LATCHED = "latched"


class QosPolicy(NamedTuple):
    """What a :class:`QosKind` is on the wire: the node's profile, and the offered profile a bag records."""

    reliable: bool  # else best effort
    transient_local: bool  # else volatile
    depth: int  # keep last ``depth`` (the node's subscriptions and publishers)
    recorded_depth: int  # the offered depth a bag's metadata records (rosbag2 writes the publisher's)


#: The QoS table (ros.md "QoS"), the one place: the node's rclpy profiles
#: (:func:`athena_ros.ros.node.qos_profile`) and the bags' offered profiles
#: (:func:`athena_ros.bag.qos_profiles`) are read from it.  Depth 100 for the inputs: two seconds of a
#: 50 Hz input wait for a node that stalls (GC, a loaded machine) before the oldest are overwritten.
QOS: Mapping[QosKind, QosPolicy] = {
    QosKind.SENSOR: QosPolicy(reliable=False, transient_local=False, depth=100, recorded_depth=10),
    QosKind.RELIABLE: QosPolicy(reliable=True, transient_local=False, depth=10, recorded_depth=10),
    QosKind.LATCHED: QosPolicy(reliable=True, transient_local=True, depth=1, recorded_depth=1),
}


class Role(enum.Enum):
    INPUT = "input"
    MEASUREMENT = "measurement"
    OUTPUT = "output"
    SYSTEM = "system"


FLOAT64 = "std_msgs/msg/Float64"
STRING = "std_msgs/msg/String"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK = "rosgraph_msgs/msg/Clock"
JOINT_STATE = "sensor_msgs/msg/JointState"


@dataclass(frozen=True, kw_only=True)
class TopicSpec:
    """One topic of the contract: relative ``name``, ROS ``msgtype``, SI ``unit``, QoS and role."""

    name: str
    msgtype: str
    role: Role
    qos: QosKind
    unit: str
    meaning: str

    @property
    def bag_name(self) -> str:
        """The name as a bag recorded from the root namespace stores it."""
        return self.name if self.name.startswith("/") else "/" + self.name


def _input(name: str, unit: str, meaning: str, role: Role = Role.INPUT, msgtype: str = FLOAT64) -> TopicSpec:
    """An input: subscribed best effort, so that sensor-data and reliable publishers both reach the twin."""
    return TopicSpec(name=name, msgtype=msgtype, role=role, qos=QosKind.SENSOR, unit=unit, meaning=meaning)


def _output(name: str, msgtype: str, unit: str, meaning: str, qos: QosKind = QosKind.RELIABLE) -> TopicSpec:
    return TopicSpec(name=name, msgtype=msgtype, role=Role.OUTPUT, qos=qos, unit=unit, meaning=meaning)


WINCH_VELOCITY = _input("surface/winch/velocity", "m/s", "cable / pipe speed at surface, + into the hole")
WINCH_POSITION = _input("surface/winch/position", "m", "depth counter, + into the hole")
TOP_DRIVE_SPEED = _input("surface/top_drive/speed", "rad/s", "rotary speed, + clockwise from above")
HOOKLOAD_MEASURED = _input("surface/hookload", "N", "measured hook load", Role.MEASUREMENT)
TORQUE_MEASURED = _input("surface/torque", "N*m", "measured surface torque", Role.MEASUREMENT)
#: Stamped surface state (athena_ros.twin.joint_states): joint ``winch`` (position = depth counter,
#: velocity = line speed, effort = measured hook load), joint ``top_drive`` (velocity = rotary
#: speed, effort = measured torque); its header stamp is the model time of its values.
JOINT_STATES = _input("surface/joint_states", "m, m/s, N; rad/s, N*m",
                      "winch: position = depth counter, velocity = line speed, effort = measured hook load; "
                      "top_drive: velocity = rotary speed, effort = measured torque; header stamp = model time",
                      msgtype=JOINT_STATE)

DOWNHOLE_TENSION = _output("downhole/tension", FLOAT64, "N", "effective tension at the downhole probe")
DOWNHOLE_TORQUE = _output("downhole/torque", FLOAT64, "N*m", "torque at the bottom")
HOOKLOAD_PREDICTED = _output("surface/hookload/predicted", FLOAT64, "N", "predicted hook load")
TORQUE_PREDICTED = _output("surface/torque/predicted", FLOAT64, "N*m", "predicted surface torque")
JAR_STATUS = _output("jar/status", STRING, "", "none, latched, firing, open, closed")
JAR_FORCE = _output("jar/force", FLOAT64, "N", "axial force through the jar")
STRING_TENSION = _output("string/tension", FLOAT64_ARRAY, "N", "effective tension per node, top to bottom")
STRING_TORQUE = _output("string/torque", FLOAT64_ARRAY, "N*m", "torque per node, top to bottom")
STRING_MD = _output("string/md", FLOAT64_ARRAY, "m",
                    "current measured depth of each node, top to bottom; republished when nodes enter or leave "
                    "at the surface (payout / pull-in)", QosKind.LATCHED)
DOWNHOLE_MD = _output("downhole/md", FLOAT64, "m", "current measured depth of the tool (bottom of the string)")
ALARMS = _output("alarms", STRING, "", "human-readable alarm lines")
#: Measured − predicted at the measurement's time (athena_ros.twin.residuals).
HOOKLOAD_RESIDUAL = _output("surface/hookload/residual", FLOAT64, "N", "measured - predicted hook load")
TORQUE_RESIDUAL = _output("surface/torque/residual", FLOAT64, "N*m", "measured - predicted surface torque")
#: Live calibration (athena_ros.twin.calibration): [mu, sigma] per fitted factor, layout labels name them.
FRICTION_ESTIMATE = _output("friction/estimate", FLOAT64_ARRAY, "",
                            "rolling calibrated friction factor(s) and 1-sigma: [mu, sigma] per factor")
#: The forecast (athena_ros.twin.forecast): the twin's engine forked and projected under the current inputs held.
FORECAST_HOOKLOAD = _output("forecast/hookload", FLOAT64_ARRAY, "N",
                            "predicted hook load over the horizon from now; layout label dt=STEP (s between values)")
FORECAST_DOWNHOLE_TENSION = _output("forecast/downhole/tension", FLOAT64_ARRAY, "N",
                                    "predicted downhole tension over the horizon; layout label dt=STEP (s)")
FORECAST_DOWNHOLE_TENSION_MAX = _output("forecast/downhole/tension/max", FLOAT64, "N",
                                        "largest downhole tension within the horizon (every step)")
FORECAST_JAR_FIRE_IN = _output("forecast/jar/fire_in", FLOAT64, "s",
                               "time until the jar fires under the current motion; NaN if not within the horizon")
FORECAST_ALARMS = _output("forecast/alarms", STRING, "",
                          "limits that will be passed within the horizon, and when ('none within H s')")
DIAGNOSTICS = TopicSpec(
    name="/diagnostics",
    msgtype=DIAGNOSTIC_ARRAY,
    role=Role.SYSTEM,
    qos=QosKind.RELIABLE,
    unit="",
    meaning="real-time factor, overruns, lag, input ages, iterations (~1 Hz)",
)
CLOCK_TOPIC = TopicSpec(
    name="/clock", msgtype=CLOCK, role=Role.SYSTEM, qos=QosKind.RELIABLE, unit="s", meaning="simulated time"
)

#: Inputs that drive the model (the player and the replay feed these).
MOTION_INPUTS: tuple[TopicSpec, ...] = (WINCH_VELOCITY, WINCH_POSITION, TOP_DRIVE_SPEED)
#: Optional measurements, recorded and compared, never fed to the model.
MEASUREMENTS: tuple[TopicSpec, ...] = (HOOKLOAD_MEASURED, TORQUE_MEASURED)
#: The std_msgs/Float64 inputs: one value each, stamped on arrival (one :class:`InputKind` each).
FLOAT_INPUTS: tuple[TopicSpec, ...] = MOTION_INPUTS + MEASUREMENTS
#: Every input topic: the Float64 ones and ``surface/joint_states`` (motion and measurements, stamped).
INPUTS: tuple[TopicSpec, ...] = FLOAT_INPUTS + (JOINT_STATES,)
#: The per-sample outputs, in publishing order (``string/md`` and ``alarms`` are event-driven).
SAMPLE_OUTPUTS: tuple[TopicSpec, ...] = (
    DOWNHOLE_TENSION,
    DOWNHOLE_TORQUE,
    HOOKLOAD_PREDICTED,
    TORQUE_PREDICTED,
    JAR_STATUS,
    JAR_FORCE,
    STRING_TENSION,
    STRING_TORQUE,
    DOWNHOLE_MD,
)
#: Outputs of the measured-vs-predicted comparison and the live calibration (event-driven).
RESIDUAL_OUTPUTS: tuple[TopicSpec, ...] = (HOOKLOAD_RESIDUAL, TORQUE_RESIDUAL)
#: The forecast's outputs (``forecast_rate`` > 0), in publishing order.
FORECAST_OUTPUTS: tuple[TopicSpec, ...] = (
    FORECAST_HOOKLOAD,
    FORECAST_DOWNHOLE_TENSION,
    FORECAST_DOWNHOLE_TENSION_MAX,
    FORECAST_JAR_FIRE_IN,
    FORECAST_ALARMS,
)
OUTPUTS: tuple[TopicSpec, ...] = (SAMPLE_OUTPUTS + (STRING_MD, ALARMS) + RESIDUAL_OUTPUTS + (FRICTION_ESTIMATE,)
                                  + FORECAST_OUTPUTS)
ALL_TOPICS: tuple[TopicSpec, ...] = INPUTS + OUTPUTS + (DIAGNOSTICS,)

BY_NAME: Mapping[str, TopicSpec] = {t.name: t for t in ALL_TOPICS + (CLOCK_TOPIC,)}


def match_topic(bag_topic: str, candidates: tuple[TopicSpec, ...] = ALL_TOPICS) -> TopicSpec | None:
    """The spec a recorded topic name stands for: ``/surface/hookload`` or ``/rig1/surface/hookload``.

    A namespaced recording matches on the trailing relative name; the longest
    match wins (so ``/surface/hookload/predicted`` is not ``surface/hookload``).
    """
    best: TopicSpec | None = None
    for spec in candidates:
        relative = spec.name.lstrip("/")
        if bag_topic == spec.bag_name or bag_topic.endswith("/" + relative):
            if best is None or len(relative) > len(best.name.lstrip("/")):
                best = spec
    return best
