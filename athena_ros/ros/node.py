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
* robustness (docs/ros.md "Robustness"): unknown parameter names, an unreadable
  ``--params-file`` and a bad ``--ros-args`` list exit 2 with one line;
  ``use_sim_time`` is fixed at start-up; a ``dt`` whose step costs more than
  dt at start-up warns at once (``REAL TIME``); no ``/clock`` with
  ``use_sim_time`` is an ERROR and a ``NO CLOCK`` alarm; messages the
  transport lost (gaps in the publisher's sequence numbers) are counted;
* ``record: true`` → every input (as received, stamped with its reception
  time) and every output go to a rosbag2 MCAP bag in ``record_dir``, closed
  cleanly on SIGINT / SIGTERM.

Run: ``athena_twin --ros-args --params-file config/twin.yaml -p scenario:=well.yaml``
(or ``athena twin ...``, or ``ros2 run athena_ros twin ...``).
"""

from __future__ import annotations

import dataclasses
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
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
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

from athena_ros.bag import BagWriter, DiagnosticEntry, ScenarioRecord
from athena_ros.errors import AthenaError, InputError
from athena_ros.ros import params, topics
from athena_ros.ros.topics import QosKind, TopicSpec
from athena_ros.ros.twin import ERROR, NS, OK, InputKind, Sample, TwinCore, TwinSettings, window_stats

NODE_NAME = "athena_twin"
#: Wall time one tick may spend stepping before it yields to the executor, s.
TICK_BUDGET = 0.05
DIAGNOSTICS_PERIOD = 1.0
#: Wall time without /clock (use_sim_time) after which NO CLOCK is raised, s.
CLOCK_WAIT = 3.0
#: Samples and alarm lines the core keeps between ticks at most (a tick takes them all).
MAX_PENDING = 4096
#: Steps timed at start-up to see whether dt can run in real time.
STARTUP_STEPS = 20

_PARAM_TYPES = {str: ParameterType.PARAMETER_STRING, float: ParameterType.PARAMETER_DOUBLE,
                int: ParameterType.PARAMETER_INTEGER, bool: ParameterType.PARAMETER_BOOL}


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


class TwinNode(Node):
    """The live twin (see the module docstring)."""

    def __init__(self, *, context: Context | None = None, cli_args: Sequence[str] | None = None) -> None:
        super().__init__(NODE_NAME, context=context, cli_args=list(cli_args) if cli_args else None)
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
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        step_cost = self.core.measure_step_cost(STARTUP_STEPS)
        if not self.core.check_real_time(step_cost):
            self.get_logger().warning(
                f"dt {self.settings.dt:g} s cannot run in real time here: one model step costs "
                f"{step_cost * 1e6:.0f} µs (median of {STARTUP_STEPS} at start-up); the twin will fall behind "
                "and skip model time. Raise dt or coarsen the mesh (solver.element_length)."
            )

        self._pub: dict[str, Any] = {}
        for topic in topics.OUTPUTS + (topics.DIAGNOSTICS,):
            self._pub[topic.name] = self.create_publisher(self._msg_class(topic), topic.name, qos_profile(topic.qos))
        self._resolved = {spec.name: self.resolve_topic_name(spec.name) for spec in topics.ALL_TOPICS}
        # Our own /clock subscription: knows that a clock exists even when it reads 0 (bags from t = 0).
        self._clock_ns: int | None = None
        self._clock_wall: float | None = None  # monotonic time of the last /clock
        self._started_wall = time.monotonic()
        if self.sim_time:
            self.create_subscription(ClockMsg, "/clock", self._on_clock, qos_profile(QosKind.SENSOR))
        self._last_sequence: dict[InputKind, int] = {}
        for kind in InputKind:
            self.create_subscription(
                Float64, kind.value, self._input_callback(kind), qos_profile(kind.topic.qos), raw=True
            )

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
                "clock": float(self.now_ns() or 0), "ticks": 0.0, "skipped": float(self.core.skipped_ns),
                "steps": float(self.core.steps), "step_wall": self.core.step_wall_time}

    def _on_clock(self, msg: ClockMsg) -> None:
        self._clock_ns = int(msg.clock.sec) * NS + int(msg.clock.nanosec)
        self._clock_wall = time.monotonic()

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
        data = serialize_message(msg)
        self._pub[spec.name].publish(data)
        if self.bag is not None:
            self.bag.write_raw(self._resolved[spec.name], stamp_ns, data)

    # -- callbacks
    def _input_callback(self, kind: InputKind) -> Any:
        topic = self._resolved[kind.value]

        def on_message(data: bytes, info: Any) -> None:
            now = self.now_ns()
            self._count_lost(kind, info)
            value = deserialize_message(data, Float64).data
            stamp = now if self.core.started else None
            rejection = self.core.receive(kind, value, stamp)
            if rejection is not None:
                self.get_logger().warning(f"rejected {kind.value}: {rejection.reason}", throttle_duration_sec=1.0)
            if self.bag is not None:
                self.bag.write_raw(topic, now if now is not None else 0, data)

        return on_message

    def _count_lost(self, kind: InputKind, info: Any) -> None:
        """Count the messages the transport dropped: gaps in the publisher's sequence numbers.

        A full subscription queue (a burst) overwrites the oldest messages; DDS numbers every
        message of a writer, so a jump of the number is that many lost.  The numbers of two
        publishers on one topic interleave, so gaps count only while the topic has one publisher;
        a number going back is a new publisher (the count restarts, nothing is counted).
        """
        sequence = info.get("publication_sequence_number") if isinstance(info, dict) else None
        if not isinstance(sequence, int):
            return
        last = self._last_sequence.get(kind)
        self._last_sequence[kind] = sequence
        if last is not None and sequence > last + 1 and self.count_publishers(self._resolved[kind.value]) <= 1:
            self.core.count_dropped(kind, sequence - last - 1)

    def _tick(self) -> None:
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
        self._publish_alarms()
        after = self.now_ns()
        if after is not None:
            self._lags.append(max(0, after - self.core.model_stamp_ns) / NS)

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
            values["window_step_cost_us"] = (now["step_wall"] - w["step_wall"]) / steps * 1e6
        values.update(window_stats(lags))
        if periods:
            values["tick_period_p99_s"] = float(sorted(periods)[min(len(periods) - 1, int(0.99 * len(periods)))])
        return values

    def _publish_diagnostics(self) -> None:
        now = self.now_ns()
        if now is None or not self.core.started:
            self._publish_waiting()
            return
        values = self.window_values()
        self.last_diagnostics = values
        cost = values.get("window_step_cost_us")
        if cost is not None and "REAL TIME" in self.core.active_alarms and values["window_skipped_s"] == 0.0:
            self.core.check_real_time(cost * 1e-6, stamp_ns=now)  # clears it once steps fit (never raises it)
        entries = self.core.diagnostics(now, values)
        if self.sim_time and "NO CLOCK" in self.core.active_alarms:
            timing = entries[0]
            entries[0] = timing._replace(level=max(timing.level, 1),
                                         message=self.core.active_alarms["NO CLOCK"] + "; " + timing.message)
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
        stamp = time.time_ns()
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NS)
        msg.status = [self._status(e) for e in entries]
        self._publish(topics.DIAGNOSTICS, msg, stamp)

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
