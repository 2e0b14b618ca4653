"""The ``athena_twin`` node: surface motion in, predicted downhole loads out, in soft real time.

A thin adapter around :class:`~athena_ros.twin.core.TwinCore` (ros.md):

* parameters (:mod:`athena_ros.twin.params`) → scenario and
  :class:`~athena_ros.twin.core.TwinSettings`;
* the Float64 input topics → :meth:`TwinCore.receive`, stamped with the ROS
  clock at reception (with ``use_sim_time``: the last ``/clock`` value);
  ``surface/joint_states`` (sensor_msgs/JointState) → the same inputs, stamped
  with its header stamp (:mod:`athena_ros.twin.joint_states`);
* every input is subscribed best effort (a best-effort subscription matches
  sensor-data and reliable publishers alike); a publisher that cannot match
  (a QoS the subscription cannot accept, after ``qos_overrides``, or another
  message type) is reported on the input's ``/diagnostics`` status;
* a tick thread at ``tick_rate`` (:class:`~athena_ros.twin.realtime.TickLoop`, not an rclpy
  timer: the executor's per-wake-up cost was larger than the model's work; with wall time the
  ticks fall on the model's step grid) → :meth:`TwinCore.advance_to` the
  current ROS clock less ``input_delay`` (so a stamped input that arrives up to
  that late still takes effect at its stamp), then the new output samples and
  alarm lines are published (and recorded); the executor thread serves the
  subscriptions, services and diagnostics, one lock keeps the two off the core at once;
* a 1 Hz wall timer → ``/diagnostics`` (real-time factor, lag, overruns,
  input ages, iterations, CPU share);
* robustness (docs/ros.md "Robustness"): unknown parameter names, an unreadable
  ``--params-file`` and a bad ``--ros-args`` list exit 2 with one line;
  ``use_sim_time`` is fixed at start-up; a ``dt`` whose step costs more than
  dt at start-up warns at once (``REAL TIME``); no ``/clock`` with
  ``use_sim_time`` is an ERROR and a ``NO CLOCK`` alarm; messages the
  transport lost (gaps in the publisher's sequence numbers) are counted;
* ``record: true`` → every input (as received, at its reception time; a
  JointState keeps its header stamp inside) and every output go to a rosbag2
  MCAP bag in ``record_dir``, closed cleanly on SIGINT / SIGTERM; the bag is
  written by a recorder thread (:class:`~athena_ros.twin.realtime.BagRecorder`), so its chunk
  commits never delay a tick; the sample messages are CDR bytes built directly (twin/cdr.py);
* ``foxglove_port`` > 0 → a Foxglove WebSocket server with every topic
  (:mod:`athena_ros.ros.foxglove_view`);
* a whole number given for a double parameter (``publish_rate: 50``) is taken
  as that double, at start (``-p``, ``--params-file``) and at run time.

Run: ``athena_twin --ros-args --params-file config/twin.yaml -p scenario:=well.yaml``
(or ``athena twin ...``, or ``ros2 run athena_ros twin ...``).
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import gc
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
)
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

from athena_ros.bag import BagWriter, ScenarioRecord
from athena_ros.errors import AthenaError, InputError
from athena_ros.run import NS, Sample
from athena_ros.twin import cdr, joint_states, params, topics
from athena_ros.twin.core import ERROR, OK, US, WARN, InputKind, TwinCore, TwinSettings, window_stats
from athena_ros.twin.diagnostics import DiagnosticEntry
from athena_ros.twin.forecast import ForecastMessages, LiveForecast, forecast_messages, series_layout_label
from athena_ros.twin.messages import MessageMaker, StringMdWatch, sample_messages
from athena_ros.twin.realtime import BagRecorder, TickLoop
from athena_ros.twin.topics import QosKind, TopicSpec

NODE_NAME = "athena_twin"
#: Wall time one tick may spend stepping before it yields to the executor, s.
TICK_BUDGET = 0.05
DIAGNOSTICS_PERIOD = 1.0
#: Floor of a diagnostics window's wall time, s (a first window may be empty: no division by 0).
MIN_WINDOW_WALL = 1e-9
#: Wall time without /clock (use_sim_time) after which NO CLOCK is raised, s.
CLOCK_WAIT = 3.0
#: Samples and alarm lines the core keeps between ticks at most (a tick takes them all).
MAX_PENDING = 4096
#: History depth of the input subscriptions (QosKind.SENSOR, from the QoS table) and of the /clock subscription.
INPUT_DEPTH = topics.QOS[QosKind.SENSOR].depth
CLOCK_DEPTH = 10
#: Steps timed at start-up to see whether dt can run in real time.
STARTUP_STEPS = 20
#: The interpreter's thread switch interval in the node, s (Python's default 5 ms): the tick thread waits
#: at most this long for the GIL while the executor or recorder thread runs Python (twin/realtime.py).
SWITCH_INTERVAL = 5e-4
#: The executor's wait when nothing comes, s: how soon Ctrl-C / SIGTERM and a thread's error are seen (the
#: ticks do not depend on it; each idle wake-up costs the executor's wait-set rebuild, ~0.3 ms of Python).
SPIN_TIMEOUT = 0.2
#: The outputs' publishers take no QoS event handlers (rclpy gives each publisher two by default, an
#: incompatible-QoS and an incompatible-type warning): every handler is a waitable that the executor
#: re-adds to its wait set on each wake-up in Python, and with 22 publishers they were 42 of the node's 54
#: waitables, doubling the executor's cost per incoming message (~0.56 → 0.27 ms of CPU per wake-up, all of
#: it holding the GIL the tick thread needs).  A subscriber asking for a QoS a twin output does not offer is
#: still told: its own client library reports the incompatible publisher (rclpy and rclcpp log it), and
#: ``ros2 topic info -v`` shows both profiles (docs/ros.md "QoS").  The inputs keep their handlers: an
#: incompatible publisher of an input is counted and named in /diagnostics.
PUBLISHER_DEFAULT_EVENTS = False

_PARAM_TYPES = {str: ParameterType.PARAMETER_STRING, float: ParameterType.PARAMETER_DOUBLE,
                int: ParameterType.PARAMETER_INTEGER, bool: ParameterType.PARAMETER_BOOL}


def qos_profile(kind: QosKind) -> QoSProfile:
    """The rclpy QoS of a topic kind (:data:`athena_ros.twin.topics.QOS`, ros.md "QoS")."""
    policy = topics.QOS[kind]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=policy.depth,
        reliability=ReliabilityPolicy.RELIABLE if policy.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if policy.transient_local else DurabilityPolicy.VOLATILE,
    )


def descriptor(spec: params.ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(
        name=spec.name,
        type=_PARAM_TYPES[spec.kind],
        description=spec.description + (f" [{spec.unit}]" if spec.unit else ""),
        read_only=spec.read_only,
    )
    if spec.kind is float and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
    if spec.kind is int and spec.low is not None and spec.high is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


def live_settings(values: dict[str, Any], scenario: Any) -> TwinSettings:
    """The node's settings: those of the parameters, with bounded sample and alarm buffers."""
    return dataclasses.replace(params.settings_from(values, scenario), max_pending=MAX_PENDING)


def float_array(values: Any) -> Float64MultiArray:
    msg = Float64MultiArray()
    n = len(values)
    msg.layout.dim = [MultiArrayDimension(label="md", size=n, stride=n)]
    msg.data = values.tolist() if hasattr(values, "tolist") else list(values)
    return msg


def estimate_array(estimate: Any) -> Float64MultiArray:
    """``friction/estimate``: [μ, σ] per factor; dim 0 labelled with the factors, dim 1 ``value,sigma``."""
    msg = Float64MultiArray()
    factors, columns = estimate.labels
    n = len(estimate.values)
    msg.layout.dim = [MultiArrayDimension(label=factors, size=n, stride=2 * n),
                      MultiArrayDimension(label=columns, size=2, stride=2)]
    msg.data = list(estimate.data)
    return msg


def series_array(values: Any, step: float) -> Float64MultiArray:
    """A forecast series: layout label ``dt=STEP`` (s between values; twin/forecast.py series_layout_label)."""
    msg = Float64MultiArray()
    n = len(values)
    msg.layout.dim = [MultiArrayDimension(label=series_layout_label(step), size=n, stride=n)]
    msg.data = values.tolist() if hasattr(values, "tolist") else list(values)
    return msg


#: rclpy messages of the forecast topics (:func:`athena_ros.twin.forecast.forecast_messages`).
FORECAST_MESSAGES = ForecastMessages(float64=lambda x: Float64(data=x), string=lambda text: String(data=text),
                                     series=series_array)


#: rclpy messages for :func:`athena_ros.twin.messages.sample_messages` (bags get rosbags ones).
RCLPY_MESSAGES = MessageMaker(
    float64=lambda x: Float64(data=x),
    string=lambda text: String(data=text),
    float64_array=float_array,
)
#: The same messages as CDR bytes, built directly (twin/cdr.py): what the tick publishes and records.
CDR_MESSAGES = MessageMaker(float64=cdr.float64, string=cdr.string, float64_array=cdr.float64_array)


def _locked(method: Any) -> Any:
    """Run a callback of the executor thread under the node's lock (the tick thread holds it while it ticks)."""

    @functools.wraps(method)
    def run(self: TwinNode, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            return method(self, *args, **kwargs)

    return run


class TwinNode(Node):
    """The live twin (see the module docstring)."""

    def __init__(self, *, context: Context | None = None, cli_args: Sequence[str] | None = None) -> None:
        super().__init__(NODE_NAME, context=context, cli_args=list(cli_args) if cli_args else None)
        #: Serialises the tick thread and the executor's callbacks on the core (twin/realtime.py).
        self._lock = threading.RLock()
        self._loop: TickLoop | None = None
        self._recorder: BagRecorder | None = None
        self._retype_overrides()
        self.add_pre_set_parameters_callback(self._retype_changes)
        for spec in params.PARAMS:
            self.declare_parameter(spec.name, spec.default, descriptor(spec))
        # rclpy silently ignores overrides (-p, --params-file) of undeclared names: refuse them
        params.check_unknown(getattr(self, "_parameter_overrides", {}), "--ros-args")
        values = {spec.name: self.get_parameter(spec.name).value for spec in params.PARAMS}
        from athena_ros.scenario import load_scenario

        self.scenario_path = params.resolve_scenario_path(str(values["scenario"]))
        self.scenario = load_scenario(self.scenario_path, live=True)
        self.settings = live_settings(values, self.scenario)
        self.core = TwinCore(self.scenario, self.settings)
        #: forecast_rate > 0: the background forecast (twin/forecast.py), started and published by the tick.
        self._forecast = LiveForecast.from_params(values, self.scenario, self.settings)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        step_cost = self.core.measure_step_cost(STARTUP_STEPS)
        if not self.core.check_real_time(step_cost):
            self.get_logger().warning(
                f"dt {self.settings.dt:g} s cannot run in real time here: one model step costs "
                f"{step_cost / US:.0f} µs (median of {STARTUP_STEPS} at start-up); the twin will fall behind "
                "and skip model time. Raise dt or coarsen the mesh (solver.element_length)."
            )

        self.input_delay_ns = round(float(values["input_delay"]) * NS)
        self._pub: dict[str, Any] = {}
        for topic in topics.OUTPUTS + (topics.DIAGNOSTICS,):
            self._pub[topic.name] = self.create_publisher(self._msg_class(topic), topic.name, qos_profile(topic.qos),
                                                          event_callbacks=PublisherEventCallbacks(use_default_callbacks=PUBLISHER_DEFAULT_EVENTS))
        self._resolved = {spec.name: self.resolve_topic_name(spec.name) for spec in topics.ALL_TOPICS}
        self.view: Any = None
        self._view_md = False  # a Foxglove client subscribed to string/md: send it again (server thread sets it)
        #: string/md again when nodes enter or leave at the surface (published at start, then on a change).
        self._md_watch = StringMdWatch(initial=self.core.topology_version)
        if int(values["foxglove_port"]) > 0:
            from athena_ros.ros.foxglove_view import FoxgloveView

            self.view = FoxgloveView({self._resolved[t.name]: t for t in topics.ALL_TOPICS},
                                     host=str(values["foxglove_host"]), port=int(values["foxglove_port"]),
                                     name=self.get_fully_qualified_name(), on_subscribe=self._on_view_subscribe)
        # Our own /clock subscription: knows that a clock exists even when it reads 0 (bags from t = 0).
        self._clock_ns: int | None = None
        self._clock_wall: float | None = None  # monotonic time of the last /clock
        self._started_wall = time.monotonic()
        if self.sim_time:
            # depth 10, not the inputs' 100: the executor takes one message per subscription per cycle, so on
            # a loaded machine a queue of /clock (100 Hz from athena play) lags behind the player by up to its
            # length (with 100: a second, stamps of JointStates then looked a second ahead of the clock);
            # 10 keeps it within 0.1 s and in step with Float64 inputs of the same rate (stamped on arrival)
            self.create_subscription(ClockMsg, "/clock", self._on_clock,
                                     QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=CLOCK_DEPTH,
                                                reliability=ReliabilityPolicy.BEST_EFFORT,
                                                durability=DurabilityPolicy.VOLATILE))
        self._last_sequence: dict[str, int] = {}
        #: Each input subscription's QoS (after qos_overrides) and what its event callbacks reported.
        self._input_qos: dict[str, QoSProfile] = {}
        self._qos_events: dict[str, dict[str, Any]] = {}
        self._joints = _JointStateStats()
        for kind in InputKind:
            self._subscribe_input(kind.topic, Float64, self._input_callback(kind))
        self._joint_sub = self._subscribe_input(topics.JOINT_STATES, JointState, self._on_joint_state)

        self.bag: BagWriter | None = None
        self.bag_path: Path | None = None
        if values["record"]:
            stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S_%f")
            self.bag_path = Path(str(values["record_dir"])) / f"{self.scenario_path.stem}_{stamp}"
            self.bag = BagWriter(self.bag_path, custom_data={"scenario": str(self.scenario_path), "node": NODE_NAME},
                                 scenario=ScenarioRecord.read(self.scenario_path),
                                 max_bag_size=int(values["record_max_size"]),
                                 max_bag_duration=float(values["record_max_duration"]))
            self.bag.open()
            for topic in topics.ALL_TOPICS:
                self.bag.add_topic(self._resolved[topic.name], topic.msgtype, topic.qos)
            self._recorder = BagRecorder(self.bag)  # written from its own thread, off the tick

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        tick_rate = float(values["tick_rate"])
        self._tick_period = 1.0 / tick_rate
        self._tick_priority = int(values["tick_priority"])
        #: Model steps a tick takes (wall time: ticks fall on the step grid, twin/realtime.py).
        self._tick_steps = max(1, round(self._tick_period / self.settings.dt))
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics, clock=self._steady)
        self._lags: deque[float] = deque(maxlen=10_000)
        self._tick_periods: deque[float] = deque(maxlen=10_000)
        #: Wall time of each tick callback and of its advance_to (s), for the window's cost split.
        self._tick_costs: deque[float] = deque(maxlen=10_000)
        self._tick_cpu = 0.0  # the tick thread's CPU time in ticks, s (a loaded machine inflates wall times)
        self._advance_wall = 0.0
        self._last_tick_wall: float | None = None
        self._last_clock: int | None = None
        self._window = self._window_start()
        self.ticks = 0
        self.last_diagnostics: dict[str, float] = {}
        self.get_logger().info(
            f"scenario {self.scenario_path} ({self.scenario.name}): {self.core.node_md.size} nodes, "
            f"dt {self.settings.dt:g} s, publish {1 / self.settings.publish_interval:g} Hz, "
            f"{'sim' if self.sim_time else 'wall'} time, input_delay {self.input_delay_ns / NS:g} s"
            + (f", recording to {self.bag_path}" if self.bag_path else "")
            + (f", Foxglove on ws://{self.view.host}:{self.view.port}" if self.view is not None else "")
        )

    # -- helpers
    @staticmethod
    def _msg_class(spec: TopicSpec) -> type:
        return {topics.FLOAT64: Float64, topics.STRING: String, topics.FLOAT64_ARRAY: Float64MultiArray,
                topics.DIAGNOSTIC_ARRAY: DiagnosticArray}[spec.msgtype]

    def now_ns(self) -> int | None:
        """The ROS clock (ns); None while waiting for the first ``/clock`` in sim time."""
        if self.sim_time:
            return self._clock_ns
        return time.time_ns()  # ROS time without sim time is the system clock (rcl's RCL_ROS_TIME): cheaper

    def target_ns(self, now: int) -> int:
        """Where the model is advanced to at clock ``now``: ``input_delay`` behind it."""
        return now - self.input_delay_ns

    # -- parameters: whole numbers for doubles
    def _retype_overrides(self) -> None:
        """``-p publish_rate:=50`` / ``publish_rate: 50`` arrive as integers; rclpy would refuse them for a
        double parameter: take them as the double (params.as_declared) before the parameters are declared."""
        overrides = getattr(self, "_parameter_overrides", None)
        if not isinstance(overrides, dict):
            return
        for name, override in list(overrides.items()):
            spec = params.BY_NAME.get(name)
            if spec is not None and spec.kind is float and override.type_ is Parameter.Type.INTEGER:
                overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(override.value))

    @staticmethod
    def _retype_changes(changes: list[Parameter]) -> list[Parameter]:
        """The same at run time (``ros2 param set /athena_twin publish_rate 50``): rclpy's pre-set callback."""
        out = []
        for p in changes:
            spec = params.BY_NAME.get(p.name)
            if spec is not None and spec.kind is float and p.type_ is Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    # -- input subscriptions and their QoS
    def _subscribe_input(self, spec: TopicSpec, msg_class: type, callback: Any) -> Any:
        """A best-effort subscription (``qos_overrides`` may change its reliability, history, depth) with
        event callbacks that note publishers it cannot match."""
        qos = qos_profile(spec.qos)
        name = spec.name
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda info: self._on_incompatible_qos(name, info),
            incompatible_type=lambda info: self._on_incompatible_type(name, info),
        )
        subscription = self.create_subscription(msg_class, name, callback, qos, raw=True, event_callbacks=events,
                                                qos_overriding_options=QoSOverridingOptions.with_default_policies())
        self._input_qos[name] = qos  # rclpy applied the overrides to this profile in place
        return subscription

    def _take_joint_states(self) -> None:
        """Every JointState waiting in the subscription's queue, now (before the tick steps the model).

        The executor takes one message per subscription per cycle, between the ticks; on a loaded machine
        queued JointStates then waited while the tick stepped the model past their stamps (they were
        late).  Taken here, a JointState delivered before the tick takes effect at its stamp, whatever
        the load, as long as it arrives within ``input_delay`` of its stamp."""
        sub = self._joint_sub
        for _ in range(INPUT_DEPTH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self._on_joint_state(*taken)

    def _on_incompatible_qos(self, topic: str, info: Any) -> None:
        event = self._qos_events.setdefault(topic, {})
        event["qos"] = int(info.total_count)
        policy = getattr(info, "last_policy_kind", None)
        event["policy"] = str(getattr(policy, "name", policy)).removeprefix("RMW_QOS_POLICY_").lower()
        self.get_logger().warning(
            f"{topic}: a publisher's QoS is incompatible with this subscription ({event['policy']}); "
            "its messages never arrive", throttle_duration_sec=10.0)

    def _on_incompatible_type(self, topic: str, info: Any) -> None:
        self._qos_events.setdefault(topic, {})["type"] = int(info.total_count)
        self.get_logger().warning(f"{topic}: a publisher has another message type; its messages never arrive",
                                  throttle_duration_sec=10.0)

    def unmatched_publishers(self, spec: TopicSpec) -> list[str]:
        """Why each publisher of input ``spec`` cannot reach the node (another type, or a QoS the
        subscription cannot accept), from the ROS graph; empty when every one matches."""
        topic = self._resolved[spec.name]
        qos = self._input_qos.get(spec.name)
        out = []
        for info in self.get_publishers_info_by_topic(topic):
            who = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            if info.topic_type != spec.msgtype:
                out.append(f"{who} publishes {info.topic_type}, not {spec.msgtype}")
                continue
            if qos is not None:
                compatibility, reason = qos_check_compatible(info.qos_profile, qos)
                if compatibility == QoSCompatibility.ERROR:
                    out.append(f"{who}: QoS incompatible with the subscription ({reason.strip()})")
        return out

    def _on_view_subscribe(self, topic: str) -> None:
        if topic == self._resolved[topics.STRING_MD.name]:
            self._view_md = True

    def _window_start(self) -> dict[str, float]:
        return {"wall": time.monotonic(), "cpu": time.process_time(), "model": self.core.model_time,
                "clock": float(self.now_ns() or 0), "ticks": 0.0, "skipped": float(self.core.skipped_ns),
                "steps": float(self.core.steps), "step_wall": self.core.step_wall_time,
                "advance_wall": self._advance_wall, "tick_cpu": self._tick_cpu}

    def _on_clock(self, msg: ClockMsg) -> None:
        self._clock_ns = int(msg.clock.sec) * NS + int(msg.clock.nanosec)
        self._clock_wall = time.monotonic()

    @_locked
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """Run-time changes: each checked against its range and the rules between them (params.py).

        ``use_sim_time`` is refused: switching the clock under a running twin would freeze it
        (no /clock) or jump its model time.  (This callback runs before rclpy's own, which would
        already have switched the clock.)
        """
        updates: dict[str, Any] = {}
        for p in changes:
            if p.name == "use_sim_time":
                if bool(p.value) != self.sim_time:
                    return SetParametersResult(
                        successful=False,
                        reason="use_sim_time can only be chosen at start-up (--ros-args -p use_sim_time:=true): "
                               "switching the clock of a running twin would freeze or jump its model time",
                    )
                continue
            spec = params.BY_NAME.get(p.name)
            if spec is None:
                continue
            problem = spec.check(p.value)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
            updates[p.name] = p.value
        if updates:
            values = {spec.name: self.get_parameter(spec.name).value for spec in params.PARAMS}
            values.update(updates)
            try:
                settings = live_settings(values, self.scenario)
            except InputError as err:
                return SetParametersResult(successful=False, reason=str(err))
            self.settings = settings
            self.core.settings = settings
        return SetParametersResult(successful=True)

    def _publish(self, spec: TopicSpec, msg: Any, stamp_ns: int) -> None:
        """Publish (and record) one message: an rclpy message, or its CDR bytes (:data:`CDR_MESSAGES`)."""
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        self._pub[spec.name].publish(data)
        topic = self._resolved[spec.name]
        if self._recorder is not None:
            self._recorder.write_raw(topic, stamp_ns, data)
        if self.view is not None:
            self.view.log(topic, data, stamp_ns)

    # -- callbacks
    def _input_callback(self, kind: InputKind) -> Any:
        topic = self._resolved[kind.value]

        def on_message(data: bytes, info: Any) -> None:
            value = deserialize_message(data, Float64).data
            with self._lock:
                now = self.now_ns()
                self._count_lost(kind.topic, info, (kind,))
                self._receive(kind, value, now if self.core.started else None)
                self._record_input(topic, data, now)

        return on_message

    def _receive(self, kind: InputKind, value: float, stamp: int | None) -> None:
        rejection = self.core.receive(kind, value, stamp)
        if rejection is not None:
            self.get_logger().warning(f"rejected {kind.value}: {rejection.reason}", throttle_duration_sec=1.0)

    def _record_input(self, topic: str, data: bytes, now: int | None) -> None:
        """An input as received: into the bag at its reception time, and to the live view."""
        stamp = now if now is not None else 0
        if self._recorder is not None:
            self._recorder.write_raw(topic, stamp, data)
        if self.view is not None:
            self.view.log(topic, data, stamp)

    @_locked
    def _on_joint_state(self, data: bytes, info: Any) -> None:
        """``surface/joint_states``: its inputs at its header stamp (joint_states.effective_stamp)."""
        now = self.now_ns()
        msg = deserialize_message(data, JointState)
        found = joint_states.joint_state_inputs(msg)
        self._count_lost(topics.JOINT_STATES, info, tuple(kind for kind, _ in found.values))
        stamp: int | None = None
        if now is not None and self.core.started:
            stamp, why = joint_states.effective_stamp(found.stamp_ns, now)
            if why is not None:
                self._joints.replaced += 1
                self._joints.last_replaced = why
                self.get_logger().warning(f"{topics.JOINT_STATES.name}: {why}", throttle_duration_sec=5.0)
            elif found.values and stamp < self.core.model_stamp_ns:
                self._joints.late += 1
        self._joints.note(found, now)
        if found.problems or found.unknown:
            self.get_logger().warning(
                f"{topics.JOINT_STATES.name}: " + "; ".join(
                    list(found.problems) + ([f"unknown joints {', '.join(found.unknown)} ignored"]
                                            if found.unknown else [])), throttle_duration_sec=10.0)
        for kind, value in found.values:
            self._receive(kind, value, stamp)
        self._record_input(self._resolved[topics.JOINT_STATES.name], data, now)
        if self.view is not None:  # the Float64 input channels also show the values taken from here
            for kind, value in found.values:
                self.view.log(self._resolved[kind.value], serialize_message(Float64(data=value)),
                              stamp if stamp is not None else (now or 0))

    def _count_lost(self, spec: TopicSpec, info: Any, kinds: tuple[InputKind, ...]) -> None:
        """Count the messages the transport dropped: gaps in the publisher's sequence numbers.

        A full subscription queue (a burst) overwrites the oldest messages; DDS numbers every
        message of a writer, so a jump of the number is that many lost.  The numbers of two
        publishers on one topic interleave, so gaps count only while the topic has one publisher;
        a number going back is a new publisher (the count restarts, nothing is counted).  The loss
        is counted on each of ``kinds`` (a lost JointState: on the inputs the message just taken
        carries) and, for ``surface/joint_states``, on its own status.
        """
        sequence = info.get("publication_sequence_number") if isinstance(info, dict) else None
        if not isinstance(sequence, int):
            return
        last = self._last_sequence.get(spec.name)
        self._last_sequence[spec.name] = sequence
        if last is not None and sequence > last + 1 and self.count_publishers(self._resolved[spec.name]) <= 1:
            lost = sequence - last - 1
            if spec is topics.JOINT_STATES:
                self._joints.dropped += lost
            for kind in kinds:
                self.core.count_dropped(kind, lost)

    def _tick(self) -> None:
        tick_begin = time.perf_counter()
        cpu_begin = time.thread_time()
        wall = time.monotonic()
        if self._last_tick_wall is not None:
            self._tick_periods.append(wall - self._last_tick_wall)
        self._last_tick_wall = wall
        now = self.now_ns()
        if self.sim_time:
            self._check_clock(wall)
        if now is None:
            self._publish_alarms()
            return
        if not self.core.started:
            # model time 0 is the clock now (as the replay's is the bag's first message); it steps once
            # the clock is input_delay past it
            self.core.start(now)
            self._publish(topics.STRING_MD, float_array(self.core.node_md), now)
            self._window = self._window_start()
        else:
            if self._last_clock is not None and now < self._last_clock:
                self.get_logger().warning(
                    f"the clock went backwards by {(self._last_clock - now) / NS:.3f} s; holding the model until "
                    "it catches up", throttle_duration_sec=5.0)
            self._take_joint_states()
            # a clock behind the model holds it (advance_to takes no step then)
            begin = time.perf_counter()
            self.core.advance_to(self.target_ns(now), deadline=begin + TICK_BUDGET)
            self._advance_wall += time.perf_counter() - begin
        self._last_clock = now
        self.ticks += 1
        samples = self.core.pop_samples()
        for sample in samples:
            self._publish_sample(sample)
        for residual in self.core.pop_residuals():  # measured − predicted (twin/residuals.py)
            self._publish(topics.BY_NAME[residual.topic], Float64(data=residual.value), residual.stamp_ns)
        for estimate in self.core.pop_estimates():  # live calibration (twin/calibration.py)
            self._publish(topics.FRICTION_ESTIMATE, estimate_array(estimate), estimate.stamp_ns)
        if self._view_md and self.view is not None:
            self._view_md = False
            self.view.log(self._resolved[topics.STRING_MD.name], serialize_message(float_array(self.core.node_md)),
                          self.core.model_stamp_ns)
        if samples and self.view is not None:
            self.view.time(samples[-1].stamp_ns)
        if self._forecast is not None:
            self._forecast_tick()
        self._publish_alarms()
        after = self.now_ns()
        if after is not None:
            self._lags.append(max(0, self.target_ns(after) - self.core.model_stamp_ns) / NS)
        self._tick_costs.append(time.perf_counter() - tick_begin)
        self._tick_cpu += time.thread_time() - cpu_begin

    def _forecast_tick(self) -> None:
        """Start a forecast when one is due (a fork of the engine, now); publish one that has finished."""
        assert self._forecast is not None
        self._forecast.tick(self.core)
        done = self._forecast.take()
        if done is not None:
            stamp, result = done  # stamped with the model time it starts from
            for spec, msg in forecast_messages(result, FORECAST_MESSAGES):
                self._publish(spec, msg, stamp)

    def _publish_alarms(self) -> None:
        for event in self.core.pop_alarms():
            stamp = event.stamp_ns if event.stamp_ns > 0 else time.time_ns()  # before the first /clock: wall
            self._publish(topics.ALARMS, String(data=event.line), stamp)
            if event.raised:
                self.get_logger().warning(event.line)
            else:
                self.get_logger().info(event.line)

    def _check_clock(self, wall: float) -> None:
        """use_sim_time: ``NO CLOCK`` while no /clock came for :data:`CLOCK_WAIT` s (never, or not lately)."""
        since = self._clock_wall if self._clock_wall is not None else self._started_wall
        quiet = wall - since
        if quiet <= CLOCK_WAIT:
            self.core.set_condition("NO CLOCK", False, stamp_ns=self.now_ns())
            return
        if self._clock_wall is None:
            text = (f"use_sim_time is true and no /clock has arrived in {quiet:.0f} s: the model is not running; "
                    "start the clock source (e.g. athena play) or run with use_sim_time:=false")
            self.get_logger().error(text, throttle_duration_sec=10.0)
        else:
            text = f"no /clock for {quiet:.0f} s: model time is held (the clock source paused or ended)"
        self.core.set_condition("NO CLOCK", True, text, self.now_ns())

    def _publish_sample(self, s: Sample) -> None:
        """One output sample on its topics: the messages of :func:`athena_ros.twin.messages.sample_messages`
        (after ``string/md`` when the sample's nodes are not those of the last one published)."""
        md = self._md_watch.due(s)
        if md is not None:
            self._publish(topics.STRING_MD, float_array(md), s.stamp_ns)
            self._view_md = True
        for spec, msg in sample_messages(s, CDR_MESSAGES):
            self._publish(spec, msg, s.stamp_ns)

    def window_values(self) -> dict[str, float]:
        """Timing over the last diagnostics window: RTF vs the ROS clock and the wall, CPU share, lag."""
        w = self._window
        now = self._window_start()
        wall = max(now["wall"] - w["wall"], MIN_WINDOW_WALL)
        clock = (now["clock"] - w["clock"]) / NS
        model = now["model"] - w["model"]
        skipped = (now["skipped"] - w["skipped"]) / NS
        lags = list(self._lags)
        periods = list(self._tick_periods)
        costs = sorted(self._tick_costs)
        self._lags.clear()
        self._tick_periods.clear()
        self._tick_costs.clear()
        self._window = now
        steps = now["steps"] - w["steps"]
        values = {
            "real_time_factor": model / clock if clock > 0 else 0.0,
            "wall_real_time_factor": model / wall,
            "cpu_share": (now["cpu"] - w["cpu"]) / wall,
            "window_s": wall,
            "window_clock_s": clock,
            "window_skipped_s": skipped,
            "tick_rate_hz": len(periods) / wall,
        }
        if steps > 0:
            values["window_step_cost_us"] = (now["step_wall"] - w["step_wall"]) / steps / US
            # the whole of advance_to per step: engine + the twin core's own work (inputs, checks, samples)
            values["window_advance_cost_us"] = (now["advance_wall"] - w["advance_wall"]) / steps / US
        if costs:
            values["tick_cost_mean_us"] = sum(costs) / len(costs) / US
            values["tick_cpu_mean_us"] = (now["tick_cpu"] - w["tick_cpu"]) / len(costs) / US
            values["tick_cost_p99_us"] = costs[min(len(costs) - 1, int(0.99 * len(costs)))] / US
        values.update(window_stats(lags))
        if periods:
            values["tick_period_p99_s"] = float(sorted(periods)[min(len(periods) - 1, int(0.99 * len(periods)))])
        return values

    @_locked
    def _publish_diagnostics(self) -> None:
        now = self.now_ns()
        if now is None or not self.core.started:
            self._publish_waiting()
            return
        values = self.window_values()
        self.last_diagnostics = values
        cost = values.get("window_step_cost_us")
        if cost is not None and "REAL TIME" in self.core.active_alarms and values["window_skipped_s"] == 0.0:
            self.core.check_real_time(cost * US, stamp_ns=now)  # clears it once steps fit (never raises it)
        values["input_delay_s"] = self.input_delay_ns / NS
        values["tick_priority"] = float(self._loop.applied_priority if self._loop is not None else 0)
        values["late_inputs"] = float(self.core.late_inputs)
        # the core lives input_delay behind the clock: its lag and the inputs' ages are taken there
        entries = self.core.diagnostics(self.target_ns(now), values)
        if self.sim_time and "NO CLOCK" in self.core.active_alarms:
            timing = entries[0]
            entries[0] = timing._replace(level=max(timing.level, 1),
                                         message=self.core.active_alarms["NO CLOCK"] + "; " + timing.message)
        entries.insert(1 + len(InputKind), self._joints.entry(now))
        entries = self._with_unmatched_publishers(entries)
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, NS)
        msg.status = [self._status(e) for e in entries]
        self._publish(topics.DIAGNOSTICS, msg, now)

    def _publish_waiting(self) -> None:
        """Before the model starts (use_sim_time, no /clock yet): one timing status, stamped with wall time."""
        waiting = self.core.active_alarms.get("NO CLOCK")
        level = ERROR if waiting else OK
        text = waiting or "waiting for the first /clock (use_sim_time)"
        active = self.core.active_alarms
        entries = [
            DiagnosticEntry(level, "athena_twin: timing", text, {"model_time_s": "0", "started": "false"}),
            DiagnosticEntry(ERROR if waiting else (1 if active else OK), "athena_twin: alarms",
                            f"{len(active)} active" if active else "none", dict(active)),
        ]
        entries = self._with_unmatched_publishers(entries)
        stamp = time.time_ns()
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NS)
        msg.status = [self._status(e) for e in entries]
        self._publish(topics.DIAGNOSTICS, msg, stamp)

    def _with_unmatched_publishers(self, entries: list[DiagnosticEntry]) -> list[DiagnosticEntry]:
        """Each input's status says which publishers cannot reach it (ERROR: their data never arrives);
        an input without a status of its own (before the model starts) gets one."""
        by_name = {e.name: i for i, e in enumerate(entries)}
        for spec in topics.INPUTS:
            problems = self.unmatched_publishers(spec)
            events = self._qos_events.get(spec.name, {})
            if not problems and not events:
                continue
            name = f"athena_twin: input {spec.name}"
            index = by_name.get(name)
            if index is None:
                entries.insert(len(entries) - 1, DiagnosticEntry(OK, name, "", {}))
                index = len(entries) - 2
                by_name = {e.name: i for i, e in enumerate(entries)}
            entry = entries[index]
            extra = {**entry.values, "unmatched_publishers": str(len(problems)),
                     "incompatible_qos_events": str(events.get("qos", 0)),
                     "incompatible_type_events": str(events.get("type", 0))}
            if "policy" in events:
                extra["last_incompatible_policy"] = str(events["policy"])
            level, text = entry.level, entry.message
            if problems:
                level = ERROR
                text = (text + "; " if text else "") + (
                    f"{len(problems)} publisher{'s' if len(problems) > 1 else ''} cannot reach the twin: "
                    + "; ".join(problems))
            entries[index] = entry._replace(level=level, message=text, values=extra)
        return entries

    @staticmethod
    def _status(e: DiagnosticEntry) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([e.level]),
            name=e.name,
            message=e.message,
            hardware_id=e.hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in e.values.items()],
        )

    # -- the tick thread (twin/realtime.py)
    def start_ticking(self) -> None:
        """Start the tick thread (idempotent); :meth:`close` stops it."""
        if self._loop is None:
            self._loop = TickLoop(self._tick, self._tick_delay, self._lock, priority=self._tick_priority,
                                  warn=self.get_logger().warning)
            self._loop.start()

    def _tick_delay(self) -> float:
        """Seconds until the next tick: at ``tick_rate``, and with wall time on the model's step grid.

        Wall time: when the clock less ``input_delay`` reaches the end of the step that completes this
        tick's :attr:`_tick_steps` steps (never more than a tick period away, 0 when the model is behind).
        Sim time (and before the start): a tick period after the last tick began.
        """
        if self.sim_time or not self.core.started or self._last_tick_wall is None:
            last = self._last_tick_wall
            return self._tick_period if last is None else self._tick_period - (time.monotonic() - last)
        due = self.core.model_stamp_ns + self._tick_steps * self.settings.dt_ns
        ahead = (due - self.target_ns(time.time_ns())) / NS
        return min(max(ahead, 0.0), self._tick_period)

    def check_threads(self) -> None:
        """Raise an error that stopped the tick or the recorder thread (in the main loop's thread)."""
        if self._loop is not None and self._loop.error is not None:
            raise self._loop.error
        if self._recorder is not None:
            self._recorder.check()

    def close(self) -> None:
        """Stop the tick thread and the live view and finish the bag (idempotent)."""
        if self._forecast is not None:
            self._forecast.close()
        if self._loop is not None:
            self._loop.stop()
        if self.core.calibrator is not None:
            self.core.calibrator.close()  # its worker process (twin/calibration.py)
        if self.view is not None:
            self.view.close()
        if self._recorder is not None and self.bag is not None and self.bag.is_open:
            self._recorder.close()
            self.get_logger().info(f"bag closed: {self.bag_path} ({self.bag.message_count} messages)")


class _JointStateStats:
    """What ``surface/joint_states`` brought: counts for its ``/diagnostics`` status."""

    def __init__(self) -> None:
        self.received = 0
        self.values = 0
        self.replaced = 0  # stamps replaced by the arrival time (unset, or too far ahead)
        self.late = 0  # stamps the model had already passed (taken at once)
        self.dropped = 0
        self.malformed = 0
        self.unknown: set[str] = set()
        self.last_replaced = ""
        self.last_arrival: int | None = None
        self.last_stamp: int | None = None

    def note(self, found: joint_states.JointStateInputs, now: int | None) -> None:
        self.received += 1
        self.values += len(found.values)
        self.malformed += bool(found.problems)
        if len(self.unknown) < 16:
            self.unknown.update(found.unknown)
        self.last_arrival = now
        self.last_stamp = found.stamp_ns

    def entry(self, now: int) -> DiagnosticEntry:
        name = f"athena_twin: input {topics.JOINT_STATES.name}"
        values = {"received": str(self.received), "values": str(self.values), "stamps_replaced": str(self.replaced),
                  "late": str(self.late), "dropped": str(self.dropped), "malformed": str(self.malformed),
                  "unknown_joints": ", ".join(sorted(self.unknown)) or "none",
                  "age_s": "never" if self.last_arrival is None else f"{max(0, now - self.last_arrival) / NS:.6f}",
                  "last_stamp_s": "none" if self.last_stamp is None else f"{self.last_stamp / NS:.9f}"}
        if not self.received:
            return DiagnosticEntry(OK, name, "no data yet (optional: the Float64 topics work alone)", values)
        level, notes = OK, []
        if self.replaced:
            level = WARN
            notes.append(f"{self.replaced} stamps replaced by the arrival time ({self.last_replaced})")
        if self.late:
            notes.append(f"{self.late} stamps the model had passed (taken at once: raise input_delay)")
        if self.malformed:
            notes.append(f"{self.malformed} messages with malformed arrays")
        if self.dropped:
            notes.append(f"{self.dropped} lost by the transport")
        return DiagnosticEntry(level, name, "; ".join(["ok", *notes]), values)


class _Stop:
    """SIGINT / SIGTERM → a flag the spin loop checks (so the bag is closed in order)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.signal = signum


def check_ros_args(args: Sequence[str]) -> None:
    """What rcl would refuse with a log line and a C trace, as one InputError: each ``--params-file``
    must be a readable YAML mapping and each ``-p``/``--param`` a ``name:=value``."""
    inside = False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside and arg == "--params-file":
            if i + 1 >= len(args):
                raise InputError("--params-file needs a file name")
            params.check_params_file(args[i + 1])
        elif inside and arg in ("-p", "--param"):
            rule = args[i + 1] if i + 1 < len(args) else ""
            name = rule.split(":=", 1)[0]
            if ":=" not in rule or not name:
                raise InputError(f"{arg} {rule!r}: a parameter is set as NAME:=VALUE, e.g. -p publish_rate:=50.0")


def rcl_message(err: BaseException) -> str:
    """rcl's error text on one line, without its C source locations (``, at /project/src/...``)."""
    text = " ".join(str(err).split())
    text = text.split(", at /")[0]
    return text.removeprefix("failed to initialize rcl: ")


def usage() -> str:
    """``athena_twin --help``: how to run the node and its parameters (docs/interface.md)."""
    lines = [
        "usage: athena_twin [--help] [--ros-args --params-file FILE -p NAME:=VALUE -r __ns:=/NAMESPACE ...]",
        "",
        "The athena_ros live twin node: surface motion topics in, predicted downhole loads out.",
        "Parameters (docs/interface.md):",
    ]
    for spec in params.PARAMS:
        bounds = f", [{spec.low:g}, {spec.high:g}]" if spec.low is not None and spec.high is not None else ""
        unit = f" {spec.unit}" if spec.unit else ""
        lines.append(f"  {spec.name} ({spec.kind.__name__}{unit}{bounds}, default {spec.default!r}): {spec.description}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``athena_twin [--ros-args ...]``: run the node until SIGINT / SIGTERM; 0 ok, 2 bad input, 1 failure."""
    args = list(sys.argv if argv is None else ["athena_twin", *argv])
    own_args = args[1 : args.index("--ros-args")] if "--ros-args" in args else args[1:]
    if "-h" in own_args or "--help" in own_args:
        print(usage())
        return 0
    try:
        check_ros_args(args)
    except InputError as err:
        print(f"athena_twin: error: {err}", file=sys.stderr)
        return err.exit_code
    context = Context()
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    node: TwinNode | None = None
    try:
        try:
            rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as err:  # rclpy's UnknownROSArgsError / RCLError: a bad --ros-args list
            print(f"athena_twin: error: bad ROS arguments: {rcl_message(err)}", file=sys.stderr)
            return 2
        try:
            node = TwinNode(context=context)
        except ParameterException as err:
            print(f"athena_twin: error: bad parameter: {' '.join(str(err).split())}", file=sys.stderr)
            return 2
        except AthenaError as err:
            print(f"athena_twin: error: {err}", file=sys.stderr)
            return err.exit_code
        except RuntimeError as err:  # rclpy refusing the node's arguments (e.g. unknown ROS arguments)
            print(f"athena_twin: error: bad ROS arguments: {rcl_message(err)}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        # what start-up made lives for the whole run: out of the collector's sight, so that its full
        # collections (tens of ms over rclpy, numpy, numba) do not stall ticks; a short switch interval
        # hands the GIL to the tick thread soon (SWITCH_INTERVAL)
        gc.collect()
        gc.freeze()
        sys.setswitchinterval(SWITCH_INTERVAL)
        node.start_ticking()
        while stop.signal is None and context.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
            node.check_threads()
        return 0
    except AthenaError as err:
        print(f"athena_twin: error: {err}", file=sys.stderr)
        return err.exit_code
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        for s, handler in previous.items():
            signal.signal(s, handler)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
