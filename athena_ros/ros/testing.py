"""Helpers to run the twin as a real process and talk to it over DDS (tests, bench, demo).

* :func:`ros_environment` — the environment of a private ROS domain:
  localhost discovery, Fast DDS.
* :class:`TwinProcess` — ``python -m athena_ros.ros.node --ros-args ...`` as a
  subprocess, with its output in a log file and stop by signal.
* :class:`RosPeer` — an rclpy node on its own context in that domain that
  publishes inputs, records what the twin publishes, waits on conditions
  with deadlines (never fixed sleeps) and runs ``athena play`` to its end.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from athena_ros.twin import topics
from athena_ros.twin.topics import QosKind, TopicSpec


def ros_environment(domain_id: int, extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """os.environ plus a private domain, localhost-only discovery and Fast DDS."""
    env = dict(os.environ)
    env.update(
        {
            "ROS_DOMAIN_ID": str(domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
            "PYTHONUNBUFFERED": "1",
        }
    )
    env.update(extra or {})
    return env


def parameter_args(parameters: Mapping[str, object]) -> list[str]:
    """``-p name:=value`` pairs (bools lower case, as ROS expects)."""
    out: list[str] = []
    for name, value in parameters.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        out += ["-p", f"{name}:={text}"]
    return out


class TwinProcess:
    """The node as a subprocess; a context manager that stops it (SIGINT) on exit."""

    def __init__(
        self,
        domain_id: int,
        parameters: Mapping[str, object],
        *,
        log: Path,
        params_file: Path | None = None,
        env: Mapping[str, str] | None = None,
        extra_args: Sequence[str] = (),
    ) -> None:
        args = [sys.executable, "-m", "athena_ros.ros.node", "--ros-args"]
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        args += parameter_args(parameters)
        args += list(extra_args)
        self.args = args
        self.log_path = log
        self._log = log.open("wb")
        self.proc = subprocess.Popen(args, env=ros_environment(domain_id, env), stdout=self._log,
                                     stderr=subprocess.STDOUT)

    def __enter__(self) -> TwinProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, signum: int = signal.SIGINT, timeout: float = 20.0) -> int:
        """Send ``signum`` and wait; SIGKILL if it does not exit in ``timeout``."""
        if self.proc.poll() is None:
            self.proc.send_signal(signum)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return int(self.proc.returncode)

    def wait(self, timeout: float) -> int:
        rc = self.proc.wait(timeout=timeout)
        self._log.close()
        return int(rc)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(encoding="utf-8", errors="replace")


class RosPeer:
    """The other side of the wire: publish inputs, record outputs, wait with deadlines."""

    def __init__(self, domain_id: int, name: str = "athena_test_peer") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.domain_id = domain_id
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list[tuple[float, Any]]] = {}
        self._publishers: dict[str, Any] = {}

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> RosPeer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def play(self, bag: Path, *options: str, timeout: float) -> tuple[int, str]:
        """``athena play BAG OPTIONS...`` as its own process in this peer's domain, the peer spinning until it
        ends: its exit status and output (AssertionError, the player killed, after ``timeout`` s)."""
        player = subprocess.Popen([sys.executable, "-m", "athena_ros.ros.player", str(bag), *options],
                                  env=ros_environment(self.domain_id), stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True)
        try:
            self.wait_until(lambda: player.poll() is not None, timeout, "athena play to finish")
        finally:
            if player.poll() is None:
                player.kill()
        output = player.communicate()[0]
        return player.returncode, output

    @staticmethod
    def _msg_class(spec: TopicSpec) -> type:
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, Float64MultiArray, String

        return {topics.FLOAT64: Float64, topics.STRING: String, topics.FLOAT64_ARRAY: Float64MultiArray,
                topics.DIAGNOSTIC_ARRAY: DiagnosticArray, topics.JOINT_STATE: JointState}[spec.msgtype]

    def subscribe(self, spec: TopicSpec) -> list[tuple[float, Any]]:
        """Keep every message of ``spec`` as (monotonic receive time, message)."""
        from athena_ros.ros.node import qos_profile

        store = self.received.setdefault(spec.name, [])
        qos = qos_profile(QosKind.LATCHED if spec.qos is QosKind.LATCHED else QosKind.RELIABLE)
        self.node.create_subscription(self._msg_class(spec), spec.name,
                                      lambda msg: store.append((time.monotonic(), msg)), qos)
        return store

    def publisher(self, spec: TopicSpec, *, best_effort: bool = False) -> Any:
        from rclpy.qos import qos_profile_sensor_data

        from athena_ros.ros.node import qos_profile

        if spec.name not in self._publishers:
            qos = qos_profile_sensor_data if best_effort else qos_profile(QosKind.RELIABLE)
            self._publishers[spec.name] = self.node.create_publisher(self._msg_class(spec), spec.name, qos)
        return self._publishers[spec.name]

    def publish_float(self, spec: TopicSpec, value: float) -> None:
        from std_msgs.msg import Float64

        self.publisher(spec).publish(Float64(data=float(value)))

    def publish_clock(self, stamp_ns: int) -> None:
        """Publish ``/clock`` at ``stamp_ns`` (as ``athena play`` does)."""
        from rosgraph_msgs.msg import Clock

        if "/clock" not in self._publishers:
            from athena_ros.ros.node import qos_profile

            self._publishers["/clock"] = self.node.create_publisher(Clock, "/clock", qos_profile(QosKind.RELIABLE))
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self._publishers["/clock"].publish(msg)

    def result(self, future: Any, timeout: float = 20.0) -> Any:
        """Spin until an rclpy future (a service call) is done; its result."""
        self.wait_until(future.done, timeout, "a service reply")
        return future.result()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(0.02, left))

    def wait_until(self, condition: Callable[[], bool], timeout: float, what: str,
                   every: Callable[[], None] | None = None, period: float = 0.02) -> float:
        """Spin until ``condition()``; call ``every()`` each ``period`` s; AssertionError after ``timeout`` s."""
        start = time.monotonic()
        next_call = start
        while not condition():
            now = time.monotonic()
            if now - start > timeout:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            if every is not None and now >= next_call:
                every()
                next_call = now + period
            self.executor.spin_once(timeout_sec=0.01)
        return time.monotonic() - start

    def wait_for_subscribers(self, specs: Sequence[TopicSpec], timeout: float) -> float:
        pubs = [self.publisher(s) for s in specs]
        return self.wait_until(lambda: all(p.get_subscription_count() > 0 for p in pubs), timeout,
                               "the twin to subscribe to " + ", ".join(s.name for s in specs))


def diagnostic_values(msg: Any, name: str) -> dict[str, str] | None:
    """The key/values of the status ``name`` in a DiagnosticArray, or None."""
    for status in msg.status:
        if status.name == name:
            return {kv.key: kv.value for kv in status.values}
    return None


def diagnostic_message(msg: Any, name: str) -> str | None:
    """The message text of the status ``name`` in a DiagnosticArray, or None."""
    for status in msg.status:
        if status.name == name:
            return str(status.message)
    return None


def diagnostic_level(msg: Any, name: str) -> int | None:
    for status in msg.status:
        if status.name == name:
            level = status.level
            return level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    return None


def stop_all(processes: Sequence[TwinProcess], signum: int = signal.SIGINT) -> list[int]:
    return [p.stop(signum) for p in processes]
