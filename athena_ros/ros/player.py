"""``athena play BAG``: publish a bag's messages on their topics, in bag-time order, with ``/clock``.

A small stand-in for ``ros2 bag play`` (rosbag2 is not on PyPI).  Messages
go out as recorded (their CDR bytes, unchanged), paced by wall time at
``rate`` × real time.  With ``clock`` on (default) ``/clock`` carries bag
time: it is published first, held at the bag's first time for
``start_delay`` wall seconds (so a sim-time node pins its model time 0
there), then at every message time — always *before* the messages of that
time — and at ``clock_rate`` Hz of bag time in between.  A node stamping
inputs with its ``/clock`` therefore sees each input at its bag time.  At the
end the last time is published again for :data:`END_HOLD` wall seconds
(every :data:`END_HOLD_PERIOD`): a sim-time node takes ``/clock`` best-effort
(as ROS nodes do), and a lost last ``/clock`` would otherwise leave its model
short of the bag's end for good (seen on a loaded machine: the twin held
10 ms before the end, the test waiting for its last samples timed out).

The player waits (up to ``wait`` seconds) until every topic it plays has a
subscriber, and at the end until reliable subscribers have acknowledged
everything.  The bag is streamed (:func:`athena_ros.bag.iter_bag`, every
file of a split bag in turn): memory does not grow with its length.

``--ros-args`` (last on the line) go to ``rclpy.init`` for the player's node:
``-r __ns:=/rig1`` publishes the twin's topics under ``/rig1``
(``/rig1/surface/winch/velocity``; they are published by their relative
name whenever the node has a namespace, whatever namespace the bag was
recorded in), ``-r FROM:=TO`` remaps a topic; ``/clock`` and
``/diagnostics`` stay absolute.  A bad list is one line, exit 2.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import itertools
import os
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from athena_ros.cliutil import OneLineParser, bounded_float
from athena_ros.errors import InputError
from athena_ros.model.si import NS
from athena_ros.twin import topics
from athena_ros.twin.topics import QosKind

if TYPE_CHECKING:  # the bag module (mcap, rosbags, zstd) is imported when a bag is played, not with the CLI
    from athena_ros import bag as bags

#: Checked arguments (a NaN, infinite, zero, negative or absurd value is refused in one line, exit 2).
RATE = bounded_float("playback rate", low=1e-3, high=1e4, unit=" × real time")
CLOCK_RATE = bounded_float("clock rate", low=0.1, high=1e4, unit=" Hz")
#: Wall seconds the last /clock is published again at the end, and how often (module docstring).
END_HOLD = 0.25
END_HOLD_PERIOD = 0.025
DELAY = bounded_float("wall time", low=0.0, high=86_400.0, unit=" s")


@dataclass(frozen=True, kw_only=True)
class PlayOptions:
    rate: float = 1.0
    clock: bool = True
    clock_rate: float = 100.0
    start_delay: float = 0.5
    wait: float = 10.0
    topics: tuple[str, ...] | None = None
    inputs_only: bool = False


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Name``."""
    package, _, name = msgtype.replace("/msg/", "/").partition("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)  # type: ignore[no-any-return]
    except (ImportError, AttributeError) as err:
        msg = f"cannot publish {msgtype}: its Python message package is not installed"
        from athena_ros.errors import BagError

        raise BagError(msg) from err


def wanted(topic: str, options: PlayOptions) -> bool:
    """Whether ``topic`` is played: not the bag's own /clock (when we make one), only chosen topics."""
    if topic == "/clock" and options.clock:
        return False
    if options.topics and topic not in options.topics and topic.lstrip("/") not in options.topics:
        return False
    return not (options.inputs_only and topics.match_topic(topic, topics.INPUTS) is None)


def select(messages: Iterable[bags.BagMessage], options: PlayOptions) -> Iterator[bags.BagMessage]:
    """The messages to play (:func:`wanted`), lazily."""
    return (m for m in messages if wanted(m.topic, options))


def timeline(messages: Iterable[bags.BagMessage], options: PlayOptions) -> Iterator[tuple[int, list[bags.BagMessage]]]:
    """(bag time, messages at that time) in order, with clock-only times at ``clock_rate`` between.

    ``messages`` in log-time order (a :func:`~athena_ros.bag.iter_bag` stream); generated lazily, so
    neither a long bag nor an hour-long (or year-long) gap between messages costs memory."""
    step = max(1, round(NS / options.clock_rate))
    tick: int | None = None
    for t, group in _groups(messages):
        if options.clock:
            tick = t if tick is None else tick
            while tick < t:
                yield tick, []
                tick += step
            yield t, group
            if tick == t:
                tick += step
        else:
            yield t, group


def _groups(messages: Iterable[bags.BagMessage]) -> Iterator[tuple[int, list[bags.BagMessage]]]:
    """Consecutive messages of the same log time, grouped."""
    group: list[bags.BagMessage] = []
    for m in messages:
        if group and m.timestamp_ns != group[0].timestamp_ns:
            yield group[0].timestamp_ns, group
            group = []
        group.append(m)
    if group:
        yield group[0].timestamp_ns, group


def publish_name(topic: str, namespaced: bool) -> str:
    """The name a recorded topic is published on: under a namespace given with ``--ros-args -r __ns:=/NS``,
    the twin's relative topics by their relative name (so ``/surface/winch/velocity``, or a recording's
    ``/rig0/surface/winch/velocity``, goes out on ``/NS/surface/winch/velocity``); otherwise as recorded."""
    spec = topics.match_topic(topic)
    if namespaced and spec is not None and not spec.name.startswith("/"):
        return spec.name
    return topic


@contextlib.contextmanager
def _rcl_log_held() -> Iterator[None]:
    """What rcl writes to the process's stderr (file descriptor 2) inside the block is held back: passed
    on if the block succeeds, dropped if it raises (the one-line error says the same without C details)."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable descriptor 2: nothing to hold
        yield
        return
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        ok = False
        try:
            yield
            ok = True
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if ok:
                held.seek(0)
                text = held.read()
                if text:
                    os.write(2, text)


def check_remaps(args: Sequence[str]) -> None:
    """Each ``-r`` / ``--remap`` is ``FROM:=TO`` with both sides given (else rcl refuses it with a log line
    and a C trace): InputError in one line."""
    for i, arg in enumerate(args):
        if arg in ("-r", "--remap"):
            rule = args[i + 1] if i + 1 < len(args) else ""
            source, sep, target = rule.partition(":=")
            if not (sep and source.strip() and target.strip()):
                msg = f"{arg} {rule!r}: a remapping is FROM:=TO, e.g. -r __ns:=/rig1 or -r surface/hookload:=hookload_raw"
                raise InputError(msg)


def play(bag: str | Path, options: PlayOptions, *, domain_id: int | None = None, log: Any = print,
         ros_args: Sequence[str] | None = None) -> int:
    """Play ``bag`` on a fresh context (streamed: bounded memory); returns the number of messages published.

    ``ros_args`` (after ``--ros-args``: namespace, remapping) go to ``rclpy.init`` and apply to the player's node.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from athena_ros.ros.node import check_ros_args, rcl_message

    args = ["athena_play", "--ros-args", *ros_args] if ros_args else None
    if args is not None:
        check_ros_args(args)
        check_remaps(args)
    from athena_ros import bag as bags

    stream = bags.iter_bag(bag, decode=False)
    known = {t: msgtype for t, (msgtype, _) in bags.bag_topics(bag).items() if wanted(t, options)}
    messages = select(stream, options)
    first = next(messages, None)
    if first is None:
        if stream.problem:
            raise bags.BagError(f"nothing to play: {stream.problem}")
        log(f"athena play: nothing to play in {bag}")
        return 0
    context = Context()
    try:
        with _rcl_log_held():
            rclpy.init(args=args, context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as err:  # rclpy's UnknownROSArgsError / RCLError: a bad --ros-args list
        raise InputError(f"bad ROS arguments: {rcl_message(err)}") from None
    try:
        try:
            with _rcl_log_held():
                node = rclpy.create_node("athena_player", context=context)
        except RuntimeError as err:
            raise InputError(f"bad ROS arguments: {rcl_message(err)}") from None
        namespaced = node.get_namespace() != "/"
        publishers: dict[str, Any] = {}

        def publisher(topic: str, msgtype: str) -> Any:
            if topic not in publishers:
                spec = topics.match_topic(topic)
                latched = spec is not None and spec.qos is QosKind.LATCHED
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=1 if latched else 100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                )
                publishers[topic] = node.create_publisher(message_class(msgtype), publish_name(topic, namespaced), qos)
            return publishers[topic]

        for topic, msgtype in {**known, first.topic: first.msgtype}.items():
            publisher(topic, msgtype)
        clock_pub = node.create_publisher(Clock, "/clock", 100) if options.clock else None
        deadline = time.monotonic() + options.wait
        waiting = list(publishers.values()) + ([clock_pub] if clock_pub is not None else [])
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in waiting):
            time.sleep(0.01)
        missing = [p.topic_name for p in waiting if p.get_subscription_count() == 0]
        if missing:
            log(f"athena play: no subscriber on {', '.join(missing)} after {options.wait:g} s; playing anyway")

        def publish_clock(t_ns: int) -> None:
            if clock_pub is not None:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(t_ns, NS)
                clock_pub.publish(msg)

        start_ns = first.timestamp_ns
        events = timeline(itertools.chain([first], messages), options)
        hold_until = time.monotonic() + options.start_delay
        while True:
            publish_clock(start_ns)
            if time.monotonic() >= hold_until:
                break
            time.sleep(0.05)
        wall0 = time.monotonic()
        count = 0
        last_ns = start_ns
        for t_ns, group in events:
            target = wall0 + (t_ns - start_ns) / NS / options.rate
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            publish_clock(t_ns)
            last_ns = t_ns
            for m in group:
                publisher(m.topic, m.msgtype).publish(m.data)
                count += 1
        if clock_pub is not None:  # the end held: a best-effort reader that lost the last /clock gets it again
            for _ in range(round(END_HOLD / END_HOLD_PERIOD)):
                time.sleep(END_HOLD_PERIOD)
                publish_clock(last_ns)
        if stream.problem:
            log(f"athena play: warning: {stream.problem}")
        for p in list(publishers.values()) + ([clock_pub] if clock_pub is not None else []):
            p.wait_for_all_acked(Duration(seconds=5))
        node.destroy_node()
        return count
    finally:
        rclpy.try_shutdown(context=context)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="rosbag2 MCAP directory (or .mcap file)")
    parser.add_argument("--rate", type=RATE, default=1.0, help="playback speed, × real time (default 1)")
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument("--clock", dest="clock", action="store_true", default=True,
                       help="publish /clock with bag time (default)")
    clock.add_argument("--no-clock", dest="clock", action="store_false", help="do not publish /clock")
    parser.add_argument("--clock-rate", type=CLOCK_RATE, default=100.0,
                        help="/clock messages per second of bag time (0.1 to 10000, default 100)")
    parser.add_argument("--start-delay", type=DELAY, default=0.5,
                        help="wall seconds /clock is held at the first bag time before playing")
    parser.add_argument("--wait", type=DELAY, default=10.0, help="seconds to wait for subscribers")
    parser.add_argument("--topics", nargs="+", help="play only these topics")
    parser.add_argument("--inputs-only", action="store_true",
                        help="play only the twin's input topics (surface/...), e.g. from a recorded run")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID)")
    parser.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER,
                        help="ROS arguments for the player's node, last on the line, e.g. --ros-args -r __ns:=/rig1 "
                             "(the twin's topics then go out under /rig1) or -r surface/hookload:=hookload_raw")


def run(args: argparse.Namespace) -> int:
    for option, value, check in (("--rate", args.rate, RATE), ("--clock-rate", args.clock_rate, CLOCK_RATE),
                                 ("--start-delay", args.start_delay, DELAY), ("--wait", args.wait, DELAY)):
        try:
            check(str(value))
        except argparse.ArgumentTypeError as err:
            raise InputError(f"{option} {err}") from None
    options = PlayOptions(rate=args.rate, clock=args.clock, clock_rate=args.clock_rate,
                          start_delay=args.start_delay, wait=args.wait,
                          topics=tuple(args.topics) if args.topics else None, inputs_only=args.inputs_only)
    wall = time.monotonic()
    count = play(args.bag, options, domain_id=args.domain_id, log=lambda s: print(s, file=sys.stderr),
                 ros_args=getattr(args, "ros_args", None))
    print(f"athena play: {count} messages from {args.bag} in {time.monotonic() - wall:.1f} s")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="athena play", description=__doc__.splitlines()[0])
    add_arguments(parser)
    from athena_ros.errors import AthenaError

    try:
        return run(parser.parse_args(argv))
    except AthenaError as err:
        print(f"athena play: error: {err}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
