"""The ``athena_twin`` node: surface motion in, predicted downhole loads out, in soft real time.

A thin adapter around :class:`~athena_ros.ros.twin.TwinCore` (ros.md):

* parameters (:mod:`athena_ros.ros.params`) → scenario and
  :class:`~athena_ros.ros.twin.TwinSettings`;
* input topics → :meth:`TwinCore.receive`, stamped with the ROS clock at
  reception (with ``use_sim_time``: the last ``/clock`` value);
* a steady (wall) timer at ``tick_rate`` → :meth:`TwinCore.advance_to` the
  current ROS clock, then the new output samples and alarm lines are
  published (and recorded);
* a 1 Hz wall timer → ``/diagnostics`` (real-time factor, lag, overruns,
  input ages, iterations, CPU share);
* ``record: true`` → every input (as received, stamped with its reception
  time) and every output go to a rosbag2 MCAP bag in ``record_dir``, closed
  cleanly on SIGINT / SIGTERM.

Run: ``athena_twin --ros-args --params-file config/twin.yaml -p scenario:=well.yaml``
(or ``athena twin ...``, or ``ros2 run athena_ros twin ...``).
"""

from __future__ import annotations

import datetime
import signal
import sys
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

from athena_ros.bag import BagWriter, DiagnosticEntry
from athena_ros.errors import AthenaError
from athena_ros.ros import params, topics
from athena_ros.ros.topics import QosKind, TopicSpec
from athena_ros.ros.twin import NS, InputKind, Sample, TwinCore, window_stats

NODE_NAME = "athena_twin"
#: Wall time one tick may spend stepping before it yields to the executor, s.
TICK_BUDGET = 0.05
DIAGNOSTICS_PERIOD = 1.0

_PARAM_TYPES = {str: ParameterType.PARAMETER_STRING, float: ParameterType.PARAMETER_DOUBLE,
                bool: ParameterType.PARAMETER_BOOL}


def qos_profile(kind: QosKind) -> QoSProfile:
    """The rclpy QoS of a topic kind (ros.md "QoS")."""
    if kind is QosKind.SENSOR:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    if kind is QosKind.LATCHED:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def descriptor(spec: params.ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(
        name=spec.name,
        type=_PARAM_TYPES[spec.kind],
        description=spec.description + (f" [{spec.unit}]" if spec.unit else ""),
        read_only=spec.read_only,
    )
    if spec.kind is float and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
    return d


def float_array(values: Any) -> Float64MultiArray:
    msg = Float64MultiArray()
    n = len(values)
    msg.layout.dim = [MultiArrayDimension(label="md", size=n, stride=n)]
    msg.data = values.tolist() if hasattr(values, "tolist") else list(values)
    return msg


class TwinNode(Node):
    """The live twin (see the module docstring)."""

    def __init__(self, *, context: Context | None = None, cli_args: Sequence[str] | None = None) -> None:
        super().__init__(NODE_NAME, context=context, cli_args=list(cli_args) if cli_args else None)
        for spec in params.PARAMS:
            self.declare_parameter(spec.name, spec.default, descriptor(spec))
        values = {spec.name: self.get_parameter(spec.name).value for spec in params.PARAMS}
        from athena_ros.scenario import load_scenario

        self.scenario_path = params.resolve_scenario_path(str(values["scenario"]))
        self.scenario = load_scenario(self.scenario_path, live=True)
        self.settings = params.settings_from(values, self.scenario)
        self.core = TwinCore(self.scenario, self.settings)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._pub: dict[str, Any] = {}
        for topic in topics.OUTPUTS + (topics.DIAGNOSTICS,):
            self._pub[topic.name] = self.create_publisher(self._msg_class(topic), topic.name, qos_profile(topic.qos))
        self._resolved = {spec.name: self.resolve_topic_name(spec.name) for spec in topics.ALL_TOPICS}
        # Our own /clock subscription: knows that a clock exists even when it reads 0 (bags from t = 0).
        self._clock_ns: int | None = None
        if self.sim_time:
            self.create_subscription(ClockMsg, "/clock", self._on_clock, qos_profile(QosKind.SENSOR))
        for kind in InputKind:
            self.create_subscription(
                Float64, kind.value, self._input_callback(kind), qos_profile(kind.topic.qos), raw=True
            )

        self.bag: BagWriter | None = None
        self.bag_path: Path | None = None
        if values["record"]:
            stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S_%f")
            self.bag_path = Path(str(values["record_dir"])) / f"{self.scenario_path.stem}_{stamp}"
            self.bag = BagWriter(self.bag_path, custom_data={"scenario": str(self.scenario_path), "node": NODE_NAME})
            self.bag.open()
            for topic in topics.ALL_TOPICS:
                self.bag.add_topic(self._resolved[topic.name], topic.msgtype, topic.qos)

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        tick_rate = float(values["tick_rate"])
        self._tick_timer = self.create_timer(1.0 / tick_rate, self._tick, clock=self._steady)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics, clock=self._steady)
        self._lags: deque[float] = deque(maxlen=10_000)
        self._tick_periods: deque[float] = deque(maxlen=10_000)
        self._last_tick_wall: float | None = None
        self._window = self._window_start()
        self.ticks = 0
        self.last_diagnostics: dict[str, float] = {}
        self.get_logger().info(
            f"scenario {self.scenario_path} ({self.scenario.name}): {self.core.node_md.size} nodes, "
            f"dt {self.settings.dt:g} s, publish {1 / self.settings.publish_interval:g} Hz, "
            f"{'sim' if self.sim_time else 'wall'} time"
            + (f", recording to {self.bag_path}" if self.bag_path else "")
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
        return int(self.get_clock().now().nanoseconds)

    def _window_start(self) -> dict[str, float]:
        return {"wall": time.monotonic(), "cpu": time.process_time(), "model": self.core.model_time,
                "clock": float(self.now_ns() or 0), "ticks": 0.0, "skipped": float(self.core.skipped_ns)}

    def _on_clock(self, msg: ClockMsg) -> None:
        self._clock_ns = int(msg.clock.sec) * NS + int(msg.clock.nanosec)

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        updates: dict[str, Any] = {}
        for p in changes:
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
            self.settings = params.settings_from(values, self.scenario)
            self.core.settings = self.settings
        return SetParametersResult(successful=True)

    def _publish(self, spec: TopicSpec, msg: Any, stamp_ns: int) -> None:
        data = serialize_message(msg)
        self._pub[spec.name].publish(data)
        if self.bag is not None:
            self.bag.write_raw(self._resolved[spec.name], stamp_ns, data)

    # -- callbacks
    def _input_callback(self, kind: InputKind) -> Any:
        topic = self._resolved[kind.value]

        def on_message(data: bytes) -> None:
            now = self.now_ns()
            value = deserialize_message(data, Float64).data
            stamp = now if self.core.started else None
            rejection = self.core.receive(kind, value, stamp)
            if rejection is not None:
                self.get_logger().warning(f"rejected {kind.value}: {rejection.reason}", throttle_duration_sec=1.0)
            if self.bag is not None:
                self.bag.write_raw(topic, now if now is not None else 0, data)

        return on_message

    def _tick(self) -> None:
        wall = time.monotonic()
        if self._last_tick_wall is not None:
            self._tick_periods.append(wall - self._last_tick_wall)
        self._last_tick_wall = wall
        now = self.now_ns()
        if now is None:
            return
        if not self.core.started:
            self.core.start(now)
            self._publish(topics.STRING_MD, float_array(self.core.node_md), now)
            self._window = self._window_start()
        elif now < self.core.model_stamp_ns - self.settings.dt_ns:
            self.get_logger().warning("the clock went backwards; holding the model until it catches up",
                                      throttle_duration_sec=5.0)
        else:
            self.core.advance_to(now, deadline=time.perf_counter() + TICK_BUDGET)
        self.ticks += 1
        for sample in self.core.pop_samples():
            self._publish_sample(sample)
        for event in self.core.pop_alarms():
            self._publish(topics.ALARMS, String(data=event.line), event.stamp_ns)
            if event.raised:
                self.get_logger().warning(event.line)
            else:
                self.get_logger().info(event.line)
        after = self.now_ns()
        if after is not None:
            self._lags.append(max(0, after - self.core.model_stamp_ns) / NS)

    def _publish_sample(self, s: Sample) -> None:
        stamp = s.stamp_ns
        self._publish(topics.DOWNHOLE_TENSION, Float64(data=s.downhole_tension), stamp)
        self._publish(topics.DOWNHOLE_TORQUE, Float64(data=s.downhole_torque), stamp)
        self._publish(topics.HOOKLOAD_PREDICTED, Float64(data=s.hookload), stamp)
        self._publish(topics.TORQUE_PREDICTED, Float64(data=s.surface_torque), stamp)
        self._publish(topics.JAR_STATUS, String(data=s.jar_state), stamp)
        self._publish(topics.JAR_FORCE, Float64(data=s.jar_force), stamp)
        self._publish(topics.STRING_TENSION, float_array(s.tension), stamp)
        self._publish(topics.STRING_TORQUE, float_array(s.torque), stamp)

    def window_values(self) -> dict[str, float]:
        """Timing over the last diagnostics window: RTF vs the ROS clock and the wall, CPU share, lag."""
        w = self._window
        now = self._window_start()
        wall = max(now["wall"] - w["wall"], 1e-9)
        clock = (now["clock"] - w["clock"]) / NS
        model = now["model"] - w["model"]
        skipped = (now["skipped"] - w["skipped"]) / NS
        lags = list(self._lags)
        periods = list(self._tick_periods)
        self._lags.clear()
        self._tick_periods.clear()
        self._window = now
        values = {
            "real_time_factor": model / clock if clock > 0 else 0.0,
            "wall_real_time_factor": model / wall,
            "cpu_share": (now["cpu"] - w["cpu"]) / wall,
            "window_s": wall,
            "window_skipped_s": skipped,
            "tick_rate_hz": len(periods) / wall,
        }
        values.update(window_stats(lags))
        if periods:
            values["tick_period_p99_s"] = float(sorted(periods)[min(len(periods) - 1, int(0.99 * len(periods)))])
        return values

    def _publish_diagnostics(self) -> None:
        now = self.now_ns()
        if now is None or not self.core.started:
            return
        values = self.window_values()
        self.last_diagnostics = values
        entries = self.core.diagnostics(now, values)
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, NS)
        msg.status = [self._status(e) for e in entries]
        self._publish(topics.DIAGNOSTICS, msg, now)

    @staticmethod
    def _status(e: DiagnosticEntry) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([e.level]),
            name=e.name,
            message=e.message,
            hardware_id=e.hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in e.values.items()],
        )

    def close(self) -> None:
        """Finish the bag (idempotent)."""
        if self.bag is not None and self.bag.is_open:
            self.bag.close()
            self.get_logger().info(f"bag closed: {self.bag_path} ({self.bag.message_count} messages)")


class _Stop:
    """SIGINT / SIGTERM → a flag the spin loop checks (so the bag is closed in order)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.signal = signum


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
    context = Context()
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    node: TwinNode | None = None
    try:
        try:
            rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as err:  # rclpy's UnknownROSArgsError / RCLError: a bad --ros-args list
            print(f"athena_twin: error: bad ROS arguments: {err}", file=sys.stderr)
            return 2
        try:
            node = TwinNode(context=context)
        except ParameterException as err:
            print(f"athena_twin: error: bad parameter: {err}", file=sys.stderr)
            return 2
        except AthenaError as err:
            print(f"athena_twin: error: {err}", file=sys.stderr)
            return err.exit_code
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while stop.signal is None and context.ok():
            executor.spin_once(timeout_sec=0.05)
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
