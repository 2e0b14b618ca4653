"""``athena demo``: the live twin on the bundled well, fed by the bundled surface-motion bag over DDS.

Three processes in one ROS domain (localhost discovery, Fast DDS): ``--domain-id``, else
``ROS_DOMAIN_ID`` when it is set (so the demo joins the domain a ROS user already works in, e.g. to
watch it with their own tools), else a free one from ``domain_coordinator``:
the ``athena_twin`` node (wall time, recording), ``athena play`` of
``config/bags/demo_surface_motion/`` (90 s of a wireline job: ~176 ft run in
at up to 300 ft/min, the tool landing on a fish at 8,221.8 ft and sticking there
(``bottom.at_depth`` of the demo well), then two pick-up / slack-off cycles that fire
and re-cock the jar), and this process, which subscribes to the
node's outputs and ``/diagnostics`` and keeps one status line up to date
(model time, tool depth, downhole tension, downhole torque, jar state, real-time
factor, lag, alarms).  When the bag has played, the node is stopped with
SIGINT (it closes its bag), and a plot of the recorded run is written
(tool depth, hook load, downhole tension, jar force and state, real-time factor).
It prints the paths of the recorded bag and of the plot.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from athena_ros import bag as bags
from athena_ros.errors import AthenaError, InputError
from athena_ros.twin import topics
from athena_ros.units import DISPLAY_UNITS, Quantity, UnitSystem, ureg

REPO = Path(__file__).resolve().parents[2]
DEMO_SCENARIO = Path("config/bags/demo_wireline_jarring.yaml")
DEMO_BAG = Path("config/bags/demo_surface_motion")
PARAMS = Path("config/twin.yaml")
#: The node's Foxglove WebSocket server during the demo (Foxglove's usual port; layout config/foxglove/athena.json).
FOXGLOVE_PORT = 8765
#: Seconds to wait for the node to come up (engine build, DDS discovery).
STARTUP_TIMEOUT = 90.0
#: Units of the status line and the plot (forces in kN, athena_ros.units.DISPLAY_UNITS; torque in N·m, SI).
UNITS = UnitSystem.SI
FORCE = DISPLAY_UNITS[UNITS][Quantity.FORCE]
LENGTH = DISPLAY_UNITS[UNITS][Quantity.LENGTH]
#: Milliseconds per second (the lag column), from pint.
MS_PER_S = float(ureg.Quantity(1.0, "s").to("ms").magnitude)


def find_config(relative: Path) -> Path:
    """A bundled file: in the working directory, the source tree, or the installed package share."""
    for base in (Path.cwd(), REPO):
        if (base / relative).exists():
            return base / relative
    try:
        from ament_index_python.packages import get_package_share_directory

        shared = Path(get_package_share_directory("athena_ros")) / relative
        if shared.exists():
            return shared
    except (ImportError, LookupError, ValueError, OSError):  # OSError: no AMENT_PREFIX_PATH
        pass
    msg = f"cannot find {relative} (looked in {Path.cwd()}, {REPO} and the athena_ros share directory)"
    raise InputError(msg)


def ros_environment(domain_id: int) -> dict[str, str]:
    """Environment of the demo's processes: own domain, localhost only, Fast DDS."""
    env = dict(os.environ)
    env.update({"ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "PYTHONUNBUFFERED": "1"})
    return env


class Monitor:
    """Subscribes to the twin's outputs and keeps the latest values (an rclpy node on its own context)."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import Float64, Float64MultiArray, String

        from athena_ros.ros.node import qos_profile

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("athena_demo_monitor", context=self.context)
        self.values: dict[str, Any] = {}
        self.diagnostics: dict[str, str] = {}
        self.alarms: list[str] = []
        self.up = False

        def keep(name: str) -> Any:
            def callback(msg: Any) -> None:
                self.values[name] = msg.data
                self.up = True

            return callback

        for spec in (topics.DOWNHOLE_TENSION, topics.DOWNHOLE_TORQUE, topics.HOOKLOAD_PREDICTED, topics.JAR_STATUS,
                     topics.DOWNHOLE_MD):
            msg_type = String if spec.msgtype == topics.STRING else Float64
            self.node.create_subscription(msg_type, spec.name, keep(spec.name), qos_profile(spec.qos))
        self.node.create_subscription(Float64MultiArray, topics.STRING_MD.name, self._on_md,
                                      qos_profile(topics.STRING_MD.qos))
        self.node.create_subscription(String, topics.ALARMS.name, self._on_alarm, qos_profile(topics.ALARMS.qos))
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, self._on_diagnostics,
                                      qos_profile(topics.DIAGNOSTICS.qos))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_md(self, msg: Any) -> None:
        self.up = True

    def _on_alarm(self, msg: Any) -> None:
        self.alarms.append(msg.data)

    def _on_diagnostics(self, msg: Any) -> None:
        self.up = True
        for status in msg.status:
            if status.name == "athena_twin: timing":
                self.diagnostics = {kv.key: kv.value for kv in status.values}

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def line(self) -> str:
        v, d = self.values, self.diagnostics
        tension = v.get(topics.DOWNHOLE_TENSION.name)
        torque = v.get(topics.DOWNHOLE_TORQUE.name)
        depth = v.get(topics.DOWNHOLE_MD.name)
        rtf = d.get("real_time_factor", "-")
        lag = d.get("lag_p99_s")
        parts = [
            f"t {float(d.get('model_time_s', 0.0)):6.1f} s",
            f"tool at {depth * LENGTH.factor:7.1f} {LENGTH.label}" if depth is not None else "tool at    -    ",
            f"downhole tension {tension * FORCE.factor:7.2f} {FORCE.label}" if tension is not None
            else "downhole tension    -   ",
            f"torque {torque:8.1f} N·m" if torque is not None else "torque    -    ",
            f"jar {v.get(topics.JAR_STATUS.name, '-'):8s}",
            f"RTF {float(rtf):4.2f}" if rtf != "-" else "RTF  -  ",
            f"lag p99 {float(lag) * MS_PER_S:5.1f} ms" if lag is not None else "lag p99   -  ",
            f"alarms {sum(1 for a in self.alarms if a.startswith('ALARM'))}",
        ]
        return " | ".join(parts)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def _status(text: str, tty: bool) -> None:
    if tty:
        sys.stdout.write("\r" + text + "\033[K")
        sys.stdout.flush()
    else:
        print(text, flush=True)


def plot_recording(bag_path: Path, png: Path, *, title: str, units: UnitSystem = UNITS) -> Path:
    """Plot a recorded twin run: tool depth, hook load (predicted, measured), downhole tension, jar force, jar
    state, RTF.

    The bag is streamed (:func:`athena_ros.bag.iter_bag`); only the plotted scalars are kept."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    force = DISPLAY_UNITS[units][Quantity.FORCE]
    length = DISPLAY_UNITS[units][Quantity.LENGTH]
    scalar = {topics.HOOKLOAD_PREDICTED.bag_name, topics.HOOKLOAD_MEASURED.bag_name, topics.DOWNHOLE_TENSION.bag_name,
              topics.JAR_FORCE.bag_name, topics.DOWNHOLE_MD.bag_name}
    series: dict[str, list[tuple[float, float]]] = {name: [] for name in scalar}
    states: list[tuple[float, str]] = []
    rtf: list[tuple[float, float]] = []
    t0: int | None = None
    for m in bags.iter_bag(bag_path, decode=False):
        t0 = m.timestamp_ns if t0 is None else t0
        at = (m.timestamp_ns - t0) / bags.NS
        if m.topic in scalar:
            factor = length.factor if m.topic == topics.DOWNHOLE_MD.bag_name else force.factor
            series[m.topic].append((at, float(bags.decode(m).data) * factor))
        elif m.topic == topics.JAR_STATUS.bag_name:
            states.append((at, str(bags.decode(m).data)))
        elif m.topic == topics.DIAGNOSTICS.bag_name:
            for status in bags.decode(m).status:
                if status.name == "athena_twin: timing":
                    values = {kv.key: kv.value for kv in status.values}
                    rtf.append((at, float(values.get("real_time_factor", "nan"))))
    if t0 is None:
        raise AthenaError(f"bag {bag_path} is empty: nothing to plot")

    def xy(name: str) -> tuple[np.ndarray, np.ndarray]:
        arr = np.array(series[name], dtype=float).reshape(-1, 2)
        return arr[:, 0], arr[:, 1]

    fig, axes = plt.subplots(6, 1, figsize=(10, 14), sharex=True)
    t, y = xy(topics.DOWNHOLE_MD.bag_name)
    axes[0].plot(t, y, lw=1.0)
    axes[0].invert_yaxis()  # deeper is down
    axes[0].set_ylabel(f"tool depth (MD), {length.label}")
    t, y = xy(topics.HOOKLOAD_PREDICTED.bag_name)
    axes[1].plot(t, y, label="predicted", lw=1.0)
    tm, ym = xy(topics.HOOKLOAD_MEASURED.bag_name)
    if tm.size:
        axes[1].plot(tm, ym, ".", ms=1.5, alpha=0.5, label="measured (bag)")
    axes[1].legend(loc="best", fontsize=8)
    axes[1].set_ylabel(f"hook load, {force.label}")
    t, y = xy(topics.DOWNHOLE_TENSION.bag_name)
    axes[2].plot(t, y, lw=1.0)
    axes[2].set_ylabel(f"downhole tension, {force.label}")
    t, y = xy(topics.JAR_FORCE.bag_name)
    axes[3].plot(t, y, lw=1.0)
    axes[3].set_ylabel(f"jar force, {force.label}")
    names = ["none", "latched", "firing", "open", "closed"]
    if states:
        axes[4].step([s[0] for s in states], [names.index(s[1]) if s[1] in names else 0 for s in states], where="post")
    axes[4].set_yticks(range(len(names)), names)
    axes[4].set_ylabel("jar")
    if rtf:
        axes[5].plot([r[0] for r in rtf], [r[1] for r in rtf], "o-", ms=3)
    axes[5].set_ylabel("real-time factor")
    axes[5].set_xlabel("time since start of recording, s")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def _newest_bag(record_dir: Path, stem: str, before: set[Path]) -> Path:
    found = sorted((p for p in record_dir.glob(f"{stem}_*") if p.is_dir() and p not in before),
                   key=lambda p: p.stat().st_mtime)
    if not found:
        raise AthenaError(f"the twin wrote no bag in {record_dir}")
    return found[-1]


def _stop(proc: subprocess.Popen[bytes], timeout: float = 20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait()
    return int(proc.returncode)


def run_demo(out: Path, scenario: Path, bag: Path, rate: float, domain_id: int,
             env_extra: Mapping[str, str] | None = None) -> dict[str, Path]:
    """Run the demo in ``domain_id``; returns the recorded bag, the plot and the node's log."""
    out.mkdir(parents=True, exist_ok=True)
    env = ros_environment(domain_id)
    env.update(env_extra or {})
    tty = sys.stdout.isatty()
    before = set(out.glob(f"{scenario.stem}_*"))
    log_path = out / "twin.log"
    python = sys.executable
    with log_path.open("wb") as log:
        node = subprocess.Popen(
            [python, "-m", "athena_ros.ros.node", "--ros-args", "--params-file", str(find_config(PARAMS)),
             "-p", f"scenario:={scenario}", "-p", f"record_dir:={out}", "-p", "record:=true",
             "-p", f"foxglove_port:={FOXGLOVE_PORT}"],  # live view: Foxglove, ws://127.0.0.1:8765
            env=env, stdout=log, stderr=subprocess.STDOUT,
        )
        monitor = Monitor(domain_id)
        player: subprocess.Popen[bytes] | None = None
        try:
            start = time.monotonic()
            while not monitor.up:
                if node.poll() is not None:
                    raise AthenaError(f"the twin exited with status {node.returncode}; see {log_path}")
                if time.monotonic() - start > STARTUP_TIMEOUT:
                    raise AthenaError(f"the twin did not come up within {STARTUP_TIMEOUT:g} s; see {log_path}")
                monitor.spin_for(0.1)
            print(f"athena demo: twin up after {time.monotonic() - start:.1f} s (domain {domain_id}); "
                  f"playing {bag} at {rate:g}x", flush=True)
            player = subprocess.Popen(
                [python, "-m", "athena_ros.ros.player", str(bag), "--rate", str(rate), "--no-clock",
                 "--inputs-only"],
                env=env, stdout=log, stderr=subprocess.STDOUT,
            )
            last_print = 0.0
            while player.poll() is None:
                monitor.spin_for(0.1)
                if node.poll() is not None:
                    raise AthenaError(f"the twin exited with status {node.returncode}; see {log_path}")
                if tty or time.monotonic() - last_print > 5.0:
                    _status(monitor.line(), tty)
                    last_print = time.monotonic()
            monitor.spin_for(0.2)
            _status(monitor.line(), tty)
            if tty:
                print()
            if player.returncode != 0:
                raise AthenaError(f"athena play exited with status {player.returncode}; see {log_path}")
        finally:
            if player is not None and player.poll() is None:
                _stop(player)
            status = _stop(node)
            monitor.close()
    if status != 0:
        raise AthenaError(f"the twin exited with status {status}; see {log_path}")
    recorded = _newest_bag(out, scenario.stem, before)
    png = plot_recording(recorded, out / f"{recorded.name}.png", title="athena demo: live twin, wireline run to a stuck fish and jarring")
    alarms = [a for a in monitor.alarms if a.startswith("ALARM")]
    print(f"athena demo: {len(alarms)} alarm lines" + (f", first: {alarms[0]}" if alarms else ""))
    return {"bag": recorded, "plot": png, "log": log_path}


#: The ROS domain ids DDS can use (ROS_DOMAIN_ID's range on Linux).
MAX_DOMAIN_ID = 232


def environment_domain_id(environ: Mapping[str, str] | None = None) -> int | None:
    """``ROS_DOMAIN_ID`` from the environment when set (the demo then uses it rather than a free one); None
    when unset or empty; InputError in one line when it is not a whole number in 0 … 232."""
    text = (os.environ if environ is None else environ).get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_DOMAIN_ID:
        msg = f"ROS_DOMAIN_ID={text!r}: a domain id is a whole number from 0 to {MAX_DOMAIN_ID}"
        raise InputError(msg)
    return value


def run(args: argparse.Namespace) -> int:
    scenario = Path(args.scenario) if args.scenario else find_config(DEMO_SCENARIO)
    bag = Path(args.bag) if args.bag else find_config(DEMO_BAG)
    if args.rate <= 0:
        raise InputError("--rate must be positive")
    out = Path(args.out)
    chosen_id = args.domain_id if args.domain_id is not None else environment_domain_id()
    if chosen_id is not None:
        files = run_demo(out, scenario, bag, args.rate, chosen_id)
    else:
        from domain_coordinator import domain_id

        with domain_id() as free:
            chosen = int(free)
        files = run_demo(out, scenario, bag, args.rate, chosen)
    print(f"athena demo: recorded bag {files['bag']}")
    print(f"athena demo: plot         {files['plot']}")
    return 0
