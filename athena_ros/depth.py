"""Where the string is in the hole: current node depths, tool depth, length in the hole, md probes.

One place for what the outputs of a moving string read from the engine (issue 10; scenario.md
"The string in the hole", model.md §8), shared by ``athena simulate`` (:mod:`athena_ros.simulate`,
the ``PROBE.md_*`` and ``length_in_hole_*`` columns), the run's :class:`~athena_ros.run.Sample`
(``downhole/md``, ``string/md``) and the live twin's depth alarms (:mod:`athena_ros.twin.depth`).
No I/O, no ROS.

What the engine provides (the payout / pull-in engine): ``Engine.node_md``, every node's
*current* measured depth (rest MD + u, measured from surface; its length changes when the top
element splits or merges), ``Engine.n_nodes``, ``Engine.tool_md`` (the bottom node's MD),
``Engine.length_in_hole`` (the rest length of string below the surface point, m),
``Engine.probe_nodes`` (kept current: node indices shift when a node enters at the surface) and
``Engine.topology_version`` (an int that changes on every split or merge).  At t = 0 every node is
at its rest MD (the string as the scenario lists it is what hangs in the hole; its initial stretch
is the reference, so a string as long as the hole stands on TD); later it is rest MD + the
displacement since t = 0.  An engine without ``topology_version`` is a fixed mesh (its
``node_md`` is the rest MD): the current MD is then rest MD + the snapshot's displacement, and the
length in the hole is the mesh's rest length.

``md`` probes (scenario ``probes:``) stay at their depth in the hole: their values are the
string's there, linear in MD between the two nodes that bracket the depth (:func:`bracket`), and
NaN (an empty CSV cell) while no string is at that depth (above the top node or below the tool).
Their ``md`` column is the fixed depth itself, always (where the probe is; only its values go
empty).  The ``stuck`` flag of an md probe is that of the nearer of the two nodes.  Section
probes, ``surface``, ``bottom`` and ``cablehead`` follow material nodes (``Engine.probe_nodes``
at each sample) and their ``md`` is that node's current MD.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from athena_ros.model.config import Scenario, SectionKind
from athena_ros.model.engine import Engine, ProbeValues, Snapshot

FloatArray = NDArray[np.float64]

NAN = math.nan


def is_moving_engine(engine: Engine) -> bool:
    """Whether the engine moves string through the surface (it reports ``topology_version``)."""
    return getattr(engine, "topology_version", None) is not None


def topology_version(engine: Engine) -> int:
    """The engine's topology version (0 for a fixed mesh: it never changes)."""
    version = getattr(engine, "topology_version", None)
    return 0 if version is None else int(version)


def node_count(engine: Engine) -> int:
    """Nodes of the engine now."""
    count = getattr(engine, "n_nodes", None)
    return int(count) if count is not None else int(np.asarray(engine.node_md).size)


def current_node_md(engine: Engine, snapshot: Snapshot | None = None) -> FloatArray:
    """Every node's current MD, m (a copy; module docstring for a fixed mesh, which needs ``snapshot``)."""
    md = np.asarray(engine.node_md, dtype=float)
    if is_moving_engine(engine):
        return md.copy()
    snap = snapshot if snapshot is not None else engine.snapshot()
    return np.asarray(md + np.asarray(snap.displacement, dtype=float), dtype=float)


def tool_md(engine: Engine, node_md: FloatArray | None = None) -> float:
    """The tool's (bottom node's) current MD, m."""
    value = getattr(engine, "tool_md", None) if is_moving_engine(engine) else None
    if value is not None:
        return float(value)
    md = current_node_md(engine) if node_md is None else node_md
    return float(md[-1])


def length_in_hole(engine: Engine) -> float:
    """Rest length of string in the hole, m (the fixed mesh: its whole rest length)."""
    value = getattr(engine, "length_in_hole", None) if is_moving_engine(engine) else None
    if value is not None:
        return float(value)
    return float(np.asarray(engine.node_md, dtype=float)[-1])


def downhole_node(scenario: Scenario, engine: Engine) -> int:
    """The default downhole node: the top node of the first tool-like section (tool, jar, accelerator,
    fish: a wireline string's cablehead, a pipe string's BHA top), else the bottom node.

    From the engine's own section ranges (``Engine.section_nodes()``), not from the sections' rest MDs:
    the current MDs of a stretched or moving string no longer match those
    (:func:`athena_ros.twin.messages.default_downhole_node` is the rest-MD version).
    """
    for section, nodes in zip(scenario.string, engine.section_nodes().values(), strict=True):
        if section.kind not in (SectionKind.CABLE, SectionKind.PIPE):
            return int(nodes.start)
    return node_count(engine) - 1


def md_probes(scenario: Scenario) -> dict[str, float]:
    """The scenario's ``md`` probes: name → fixed depth in the hole, m."""
    return {probe.name: float(probe.md) for probe in scenario.probes}


class Bracket(NamedTuple):
    """A depth between nodes ``node`` and ``node + 1``: value = (1 − w)·v[node] + w·v[node + 1]."""

    node: int
    weight: float


def bracket(node_md: FloatArray, depth: float) -> Bracket | None:
    """The two nodes around ``depth`` (``node_md`` increasing), or None while no string is there.

    A depth exactly at the top or bottom node is inside (weight 0 or 1).
    """
    md = np.asarray(node_md, dtype=float)
    if md.size == 0 or not (md[0] <= depth <= md[-1]):
        return None
    if md.size == 1:
        return Bracket(0, 0.0)
    i = int(np.searchsorted(md, depth, side="right")) - 1
    i = min(max(i, 0), md.size - 2)
    span = float(md[i + 1] - md[i])
    weight = 0.0 if span <= 0.0 else (depth - float(md[i])) / span
    return Bracket(i, min(max(weight, 0.0), 1.0))


def _at(values: Any, where: Bracket) -> float:
    v = np.asarray(values, dtype=float)
    i, w = where
    if w == 0.0 or i + 1 >= v.size:
        return float(v[i])
    return float((1.0 - w) * v[i] + w * v[i + 1])


#: ProbeValues of an md probe while no string is at its depth.
EMPTY = ProbeValues(tension=NAN, torque=NAN, displacement=NAN, velocity=NAN, rotary_speed=NAN,
                    normal_force=NAN, stuck=False)


def md_probe_values(snapshot: Snapshot, node_md: FloatArray, depth: float) -> tuple[ProbeValues, bool]:
    """What an md probe at ``depth`` reads (module docstring), and whether string is there."""
    where = bracket(node_md, depth)
    if where is None:
        return EMPTY, False
    tension = snapshot.tension if snapshot.tension_at_node is None else snapshot.tension_at_node
    torque = snapshot.torque if snapshot.torque_at_node is None else snapshot.torque_at_node
    nearer = where.node + (1 if where.weight > 0.5 else 0)
    stuck = bool(snapshot.stuck[nearer]) or (snapshot.bottom_held and nearer == snapshot.stuck.size - 1)
    return ProbeValues(
        tension=_at(tension, where),
        torque=_at(torque, where),
        displacement=_at(snapshot.displacement, where),
        velocity=_at(snapshot.velocity, where),
        rotary_speed=_at(snapshot.rotary_speed, where),
        normal_force=_at(snapshot.normal_force, where),
        stuck=stuck,
    ), True


class ProbeReading(NamedTuple):
    """One probe at one sample: its values, its current MD and whether string is there."""

    values: ProbeValues
    md: float
    present: bool


def read_probes(snapshot: Snapshot, node_md: FloatArray, probe_nodes: Mapping[str, int],
                fixed: Mapping[str, float]) -> dict[str, ProbeReading]:
    """Every probe now: md probes (``fixed``: name → depth) interpolated, the others at their node."""
    out: dict[str, ProbeReading] = {}
    for name, node in probe_nodes.items():
        depth = fixed.get(name)
        if depth is None:
            out[name] = ProbeReading(snapshot.probe(name), float(node_md[node]), True)
        else:
            values, present = md_probe_values(snapshot, node_md, depth)
            out[name] = ProbeReading(values, depth, present)
    return out
