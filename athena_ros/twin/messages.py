"""From the twin's output samples to their ROS messages (one place), and the bag export of a simulation.

:func:`sample_messages` is the one map from a :class:`~athena_ros.run.Sample` to the messages of
the sample topics (``downhole/*``, ``hookload/predicted``, ``torque/predicted``, ``jar/*``,
``string/tension``, ``string/torque``).  The live node (rclpy messages), ``athena replay`` and
:func:`write_simulation_bag` (rosbags messages) all call it; only the message classes differ, so
each passes its :class:`MessageMaker` (:data:`BAG_MESSAGES` for bags).

:func:`default_downhole_node` and :func:`jar_state_text` are the twin's conventions for what
``downhole/*`` and ``jar/status`` report.  Moved out of :mod:`athena_ros.bag` and ``ros/twin.py``
(issue 9): the bag module only writes and reads bags and no longer imports the twin.
"""

from __future__ import annotations

import enum
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

import athena_ros.bag as bags
from athena_ros.model.config import Scenario, SectionKind
from athena_ros.run import NS, Sample
from athena_ros.twin import topics
from athena_ros.twin.topics import TopicSpec

__all__ = [
    "BAG_MESSAGES",
    "JAR_STATES",
    "MessageMaker",
    "StringMdWatch",
    "default_downhole_node",
    "jar_state_text",
    "sample_messages",
    "write_simulation_bag",
]

#: Jar states of the engine, as ``jar/status`` strings.
JAR_STATES: tuple[str, ...] = ("none", "latched", "firing", "open", "closed")


def jar_state_text(state: object) -> str:
    """The ``jar/status`` text for an engine jar state (a name, or its index in :data:`JAR_STATES`)."""
    if isinstance(state, str):
        return state
    if isinstance(state, enum.Enum):
        return str(state.value)
    index = int(state)  # type: ignore[call-overload]
    return JAR_STATES[index] if 0 <= index < len(JAR_STATES) else "none"


def default_downhole_node(scenario: Scenario | None, node_md: np.ndarray) -> int:
    """The default downhole probe: the top of the first tool-like section (tool, jar,
    accelerator, fish) — the cablehead of a wireline string, the BHA top of a pipe
    string — else the bottom node."""
    if scenario is not None:
        md = 0.0
        for section in scenario.string:
            if section.kind not in (SectionKind.CABLE, SectionKind.PIPE):
                return int(np.argmin(np.abs(node_md - md)))
            md += section.length
    return int(node_md.size - 1)


class MessageMaker(NamedTuple):
    """How one transport builds the three message types of the sample topics."""

    float64: Callable[[float], Any]
    string: Callable[[str], Any]
    float64_array: Callable[[np.ndarray], Any]


#: rosbags typestore messages (bags: ``athena replay``, the bag export of ``athena simulate``).
BAG_MESSAGES = MessageMaker(float64=bags.float64, string=bags.string, float64_array=bags.float64_array)


def sample_messages(sample: Sample, make: MessageMaker = BAG_MESSAGES) -> list[tuple[TopicSpec, Any]]:
    """The messages of one output sample, (topic, message) in publishing order (:data:`topics.SAMPLE_OUTPUTS`)."""
    return [
        (topics.DOWNHOLE_TENSION, make.float64(sample.downhole_tension)),
        (topics.DOWNHOLE_TORQUE, make.float64(sample.downhole_torque)),
        (topics.HOOKLOAD_PREDICTED, make.float64(sample.hookload)),
        (topics.TORQUE_PREDICTED, make.float64(sample.surface_torque)),
        (topics.JAR_STATUS, make.string(sample.jar_state)),
        (topics.JAR_FORCE, make.float64(sample.jar_force)),
        (topics.STRING_TENSION, make.float64_array(sample.tension)),
        (topics.STRING_TORQUE, make.float64_array(sample.torque)),
        (topics.DOWNHOLE_MD, make.float64(sample.tool_md)),
    ]


class StringMdWatch:
    """When ``string/md`` is due again: at the first sample, and whenever the engine's topology version
    changes (nodes entered or left at the surface: the profiles' node count changed).  Live node,
    replay and the bag export of a simulation share it, so they republish at the same samples."""

    def __init__(self, initial: int | None = None) -> None:
        """``initial``: the version whose ``string/md`` was published already (None: none yet)."""
        self.version: int | None = initial

    def due(self, sample: Sample) -> np.ndarray | None:
        """The node MDs to publish with ``sample``, or None when the last ones still stand."""
        if sample.node_md is None or sample.topology_version == self.version:
            return None
        self.version = sample.topology_version
        return np.asarray(sample.node_md, dtype=float)


def write_sample(writer: bags.BagWriter, sample: Sample) -> None:
    """One output sample on the sample topics of a bag, stamped ``sample.stamp_ns``."""
    for spec, msg in sample_messages(sample):
        writer.write(spec.bag_name, sample.stamp_ns, msg)


class SimulationRecord(Protocol):
    """What :func:`write_simulation_bag` reads of a :class:`~athena_ros.simulate.SimulationResult`."""

    @property
    def scenario(self) -> Scenario: ...
    @property
    def time(self) -> np.ndarray: ...
    @property
    def channels(self) -> Mapping[str, np.ndarray]: ...
    @property
    def node_md(self) -> np.ndarray: ...
    @property
    def tension_profile(self) -> np.ndarray: ...
    @property
    def torque_profile(self) -> np.ndarray: ...
    @property
    def surface_velocity(self) -> np.ndarray: ...
    @property
    def surface_rotary_speed(self) -> np.ndarray: ...
    @property
    def downhole_tension(self) -> np.ndarray: ...
    @property
    def downhole_torque(self) -> np.ndarray: ...
    @property
    def depth(self) -> Mapping[str, np.ndarray]: ...
    @property
    def node_md_profile(self) -> np.ndarray: ...
    @property
    def node_count(self) -> np.ndarray: ...
    @property
    def topology_version(self) -> np.ndarray: ...


def simulation_samples(result: SimulationRecord) -> list[Sample]:
    """The :class:`~athena_ros.run.Sample` stream of a simulation (stamps: sim time from 0)."""
    ch = result.channels
    times = np.asarray(result.time, dtype=float)
    stamps = np.rint(times * NS).astype(np.int64).tolist()
    jar_states = ch.get("jar.state")
    jar_force = ch.get("jar.force")
    tool_md = result.depth.get("tool_md")
    in_hole = result.depth.get("length_in_hole")
    counts = np.asarray(result.node_count)
    versions = np.asarray(result.topology_version)

    def nodes(k: int) -> int:
        return int(counts[k]) if counts.size else int(np.asarray(result.tension_profile).shape[1])

    return [
        Sample(
            stamp_ns=int(stamp),
            model_time=float(times[k]),
            downhole_tension=float(result.downhole_tension[k]),
            downhole_torque=float(result.downhole_torque[k]),
            hookload=float(ch["hookload"][k]),
            surface_torque=float(ch["surface_torque"][k]),
            jar_state=jar_state_text(jar_states[k]) if jar_states is not None else "none",
            jar_force=float(jar_force[k]) if jar_force is not None else 0.0,
            tension=np.asarray(result.tension_profile[k, : nodes(k)], dtype=float),
            torque=np.asarray(result.torque_profile[k, : nodes(k)], dtype=float),
            iterations=int(ch["iterations"][k]) if "iterations" in ch else 0,
            converged=bool(ch["converged"][k]) if "converged" in ch else True,
            tool_md=float(tool_md[k]) if tool_md is not None else math.nan,
            length_in_hole=float(in_hole[k]) if in_hole is not None else math.nan,
            node_md=(np.asarray(result.node_md_profile[k, : nodes(k)], dtype=float)
                     if np.asarray(result.node_md_profile).size else None),
            topology_version=int(versions[k]) if versions.size else 0,
        )
        for k, stamp in enumerate(stamps)
    ]


def write_simulation_bag(result: SimulationRecord, path: str | os.PathLike[str]) -> Path:
    """Write a simulation as the live node's topics (scenario.md ``run/``); stamps are sim time.

    The scenario file (``scenario.source``) is recorded (:class:`~athena_ros.bag.ScenarioRecord`), so
    ``athena replay run/`` needs no ``--scenario``.  One message per output sample on every sample
    output (:func:`sample_messages` of :func:`simulation_samples`: the downhole values are the
    simulation's, at the node points of :func:`default_downhole_node`, as the live twin publishes
    them), the commanded surface motion on ``surface/winch/velocity`` (and
    ``surface/top_drive/speed`` where the run rotates), and ``string/md`` at t = 0 and again whenever
    nodes entered or left at the surface (:class:`StringMdWatch`).
    """
    node_md = np.asarray(result.node_md, dtype=float)
    samples = simulation_samples(result)
    velocity = np.asarray(result.surface_velocity, dtype=float)
    rotary = result.surface_rotary_speed
    rotary_arr = None if rotary is None else np.asarray(rotary, dtype=float)
    rotating = rotary_arr is not None and bool(np.any(np.isfinite(rotary_arr)))
    source = getattr(result.scenario, "source", None)
    record = bags.ScenarioRecord.read(source) if source is not None and Path(source).is_file() else None
    out = Path(path)
    with bags.BagWriter(out, flush_interval=math.inf, custom_data={"source": "athena simulate"},
                        scenario=record) as bag:
        inputs = [topics.WINCH_VELOCITY] + ([topics.TOP_DRIVE_SPEED] if rotating else [])
        bag.add_topics(inputs)
        bag.add_topics(topics.SAMPLE_OUTPUTS + (topics.STRING_MD,))
        watch = StringMdWatch()
        if not samples or samples[0].node_md is None:
            bag.write(topics.STRING_MD.bag_name, samples[0].stamp_ns if samples else 0, bags.float64_array(node_md))
        for k, sample in enumerate(samples):
            stamp = sample.stamp_ns
            md = watch.due(sample)
            if md is not None:
                bag.write(topics.STRING_MD.bag_name, stamp, bags.float64_array(md))
            bag.write(topics.WINCH_VELOCITY.bag_name, stamp, bags.float64(velocity[k]))
            if rotating and rotary_arr is not None and math.isfinite(rotary_arr[k]):
                bag.write(topics.TOP_DRIVE_SPEED.bag_name, stamp, bags.float64(rotary_arr[k]))
            write_sample(bag, sample)
    return out
