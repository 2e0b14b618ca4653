"""The live twin and a string that moves through the hole (issue 10): depth alarms, caches that follow the nodes.

No rclpy.  :class:`~athena_ros.twin.core.TwinCore` calls into this module from two hooks:

* **Depth alarms** (:class:`DepthAlarms`, checked at every output sample on the sample's tool MD,
  ``downhole/md``): ``APPROACHING TD`` while running in with the tool within ``td_alarm_distance``
  of TD (the well's ``depth``: the hole bottom a tool sets down on), and ``TOOL NEAR SURFACE`` while
  pulling out with its MD within ``surface_alarm_distance`` of the surface (slow the winch before the
  tool reaches the sheave / the stripper).  ``PULLED OUT``: a command that would pull the string
  out past its top section (offline: the run ends, exit 1) is not taken live: the core raises the
  alarm and steps with the surface held where it is, until the motion reverses.  Both are raised when the condition starts and cleared
  ``alarm_clear_hold`` s of model time after it ends, as the load alarms are; a distance of 0
  switches its alarm off.  Defaults: 30 m (≈ 100 ft, the usual "slow down" mark above TD for a
  wireline or CT run) and 60 m (≈ 200 ft, the usual slow-down depth when pulling a tool out).
* **Caches that depend on the node count** (:class:`NodeCaches`): the node MDs ``string/md`` carries,
  each section's node range (make-up torque alarm), the cablehead node (compression alarm), the
  element midpoints the alarm texts name, and each element's estimated breaking load (model
  plausibility).  Payout and pull-in split and merge elements at the surface, so the core rebuilds
  these whenever ``Engine.topology_version`` changes (:func:`topology_changed`, one attribute read
  per step), from the engine's own section ranges (``Engine.section_nodes()``) rather than from the
  rest MDs of the scenario's sections (those no longer match the nodes once string has moved).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

import athena_ros.depth as depth
from athena_ros.errors import InputError
from athena_ros.model.config import Scenario, SectionKind
from athena_ros.model.engine import Engine, Snapshot

#: Defaults of the alarm distances, m (module docstring).
TD_ALARM_DISTANCE = 30.0
SURFACE_ALARM_DISTANCE = 60.0

#: Payout between two samples below which the winch counts as stopped, m (the surface hold is a stiff
#: spring, not a constraint: a held top node moves by round-off).
STOPPED = 1e-6

APPROACHING_TD = "APPROACHING TD"
NEAR_SURFACE = "TOOL NEAR SURFACE"
#: The live command would pull the string out past its top section (the engine's ``pulled_out``,
#: :class:`~athena_ros.errors.PulledOutError`): the twin holds the surface instead of ending the run.
PULLED_OUT = "PULLED OUT"


@dataclass(frozen=True, kw_only=True)
class DepthAlarmSettings:
    """``td_distance`` / ``surface_distance`` (m, 0 = off): the parameters ``td_alarm_distance`` /
    ``surface_alarm_distance``."""

    td_distance: float = TD_ALARM_DISTANCE
    surface_distance: float = SURFACE_ALARM_DISTANCE

    def __post_init__(self) -> None:
        for name, value in (("td_alarm_distance", self.td_distance), ("surface_alarm_distance", self.surface_distance)):
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"twin settings: {name} must be a distance of at least 0 m, got {value!r}")


class DepthAlarms:
    """The two depth conditions at one sample: (code, text) of each active one.

    *Approaching* means moving that way: ``APPROACHING TD`` needs the surface to be running in and
    ``TOOL NEAR SURFACE`` pulling out (a tool parked on bottom or hanging at the sheave is not
    approaching anything; both clear ``alarm_clear_hold`` after the winch stops).  The direction is
    that of the string paid out at surface between two samples, ``length_in_hole`` + the top node's
    MD (:func:`payout`): the commanded motion, free of the waves that make the tool itself swing.
    """

    def __init__(self, td: float) -> None:
        self.td = float(td)
        self._last_payout: float | None = None

    def active(self, tool_md: float, payout_now: float, settings: DepthAlarmSettings) -> list[tuple[str, str]]:
        last, self._last_payout = self._last_payout, payout_now
        if not math.isfinite(tool_md) or last is None or not math.isfinite(payout_now):
            return []
        moved = payout_now - last
        out = []
        above_td = self.td - tool_md
        if settings.td_distance > 0.0 and above_td <= settings.td_distance and moved > STOPPED:
            where = "on TD" if above_td <= 0.0 else f"{above_td:.1f} m above TD"
            out.append((APPROACHING_TD, f"running in: tool at {tool_md:.1f} m MD, {where} ({self.td:.1f} m; "
                                        f"td_alarm_distance {settings.td_distance:g} m): slow down"))
        if settings.surface_distance > 0.0 and tool_md <= settings.surface_distance and moved < -STOPPED:
            out.append((NEAR_SURFACE, f"pulling out: tool at {tool_md:.1f} m MD, within surface_alarm_distance "
                                      f"{settings.surface_distance:g} m of the surface: slow down"))
        return out


def surface_position(engine: Engine, snapshot: Snapshot) -> float:
    """Where the surface is, as ``SurfaceCommand.position`` counts it (m since t = 0, + into the hole):
    the string paid out (``Engine.payout``, the payout engine) or the top node's displacement (a fixed
    mesh).  A depth counter taking over from the velocity is re-referenced to it (no jump)."""
    paid = getattr(engine, "payout", None)
    if paid is not None:
        return float(paid)
    return float(snapshot.probe("surface").displacement)


def payout(sample_length_in_hole: float, node_md: np.ndarray | None) -> float:
    """String paid out at surface so far, up to a constant: the length in the hole plus the top node's
    MD (a moving string keeps its top node at MD 0 and grows in length; a fixed mesh keeps its length
    and its top node moves with the surface)."""
    top = float(node_md[0]) if node_md is not None and np.asarray(node_md).size else 0.0
    return float(sample_length_in_hole) + top


class NodeCaches(NamedTuple):
    """What the core keeps per node or element, for the engine's current nodes (module docstring)."""

    node_md: np.ndarray  # current MD of each node, m
    sections: list[tuple[int, int]]  # first and last node of each section, top to bottom
    cablehead: int | None  # the top node of the first section below a cable
    element_md: np.ndarray  # midpoint MD of each element, m
    topology_version: int


def node_caches(scenario: Scenario, engine: Engine) -> NodeCaches:
    """The :class:`NodeCaches` of ``engine`` now."""
    node_md = depth.current_node_md(engine)
    ranges = list(engine.section_nodes().values())
    sections = [(int(r.start), int(r.stop) - 1) for r in ranges]
    cablehead = None
    seen_cable = False
    for section, (first, _) in zip(scenario.string, sections, strict=True):
        if section.kind is SectionKind.CABLE:
            seen_cable = True
            continue
        cablehead = first if seen_cable else None
        break
    return NodeCaches(node_md, sections, cablehead, 0.5 * (node_md[:-1] + node_md[1:]),
                      depth.topology_version(engine))


def topology_changed(engine: Engine, version: int) -> bool:
    """Whether nodes entered or left since ``version`` (an attribute read: the core asks every step)."""
    current = getattr(engine, "topology_version", None)
    return current is not None and int(current) != version
