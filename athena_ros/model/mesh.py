"""The lumped-mass mesh of the string (model.md §1).

Nodes run from the surface (node 0) to the bottom (node n).  Element
boundaries fall on section boundaries; inside a section the elements have the
user's element length, the last one shorter (a remainder below 1e-6 of the
element length is merged into the previous element).  A jar or accelerator is
always exactly one element, since it is one mechanism.

A much shorter last element (10 ft after 50 ft ones) is stiffer than its
neighbours and carries a local mode above what the mesh can propagate; the
dissipative ``simple`` scheme damps it, ``forward`` lets it ring (see
:class:`~athena_ros.model.config.DampingSpec` for the remedy).  Choosing an
element length that divides the section, or a little stiffness-proportional
damping, avoids it.

Per element e (nodes e, e+1, length L): ``k_ax = EA/L``, ``k_rot = GJ/L``.
Lumped mass: half of each element's mass ``m'·L`` goes to each of its nodes,
rotational inertia likewise (``ρJ·L/2``), buoyed weight likewise.  So a
tool's weight ends on the tool's own nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from athena_ros.model.config import Section, SectionKind
from athena_ros.model.sections import BarProperties, bar_properties

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_SINGLE_ELEMENT = (SectionKind.JAR, SectionKind.ACCELERATOR)


@dataclass(frozen=True, kw_only=True, eq=False)
class Mesh:
    """Element and node arrays of a meshed string.  n elements, n+1 nodes."""

    sections: tuple[Section, ...]
    properties: tuple[BarProperties, ...]
    node_md: FloatArray  # (n+1,) measured depth of each node at rest, m
    element_length: FloatArray  # (n,) m
    element_section: IntArray  # (n,) index into sections
    axial_stiffness: FloatArray  # (n,) EA/L, N/m
    torsional_stiffness: FloatArray  # (n,) GJ/L, N·m/rad
    node_mass: FloatArray  # (n+1,) kg
    node_inertia: FloatArray  # (n+1,) kg·m²
    node_buoyed_weight: FloatArray  # (n+1,) N
    node_radius: FloatArray  # (n+1,) contact radius OD/2 (largest adjacent), m
    node_length: FloatArray  # (n+1,) length of string the node stands for (half of each adjacent element), m
    rotation_active: BoolArray  # (n+1,) node belongs to at least one torque-carrying element
    section_top_node: IntArray  # (sections,) node index of each section's top
    jar_element: int | None
    accelerator_element: int | None

    @property
    def n_elements(self) -> int:
        return int(self.element_length.size)

    @property
    def n_nodes(self) -> int:
        return int(self.node_md.size)

    @property
    def element_md(self) -> FloatArray:
        """Measured depth of each element's midpoint, m."""
        return 0.5 * (self.node_md[:-1] + self.node_md[1:])

    def element_property(self, name: str) -> FloatArray:
        """A :class:`BarProperties` field as an (n,) array over the elements."""
        per_section = np.array([getattr(p, name) for p in self.properties], dtype=float)
        return per_section[self.element_section]


def element_lengths(length: float, element_length: float) -> list[float]:
    """Split ``length`` into elements of ``element_length``, the last one shorter."""
    count = max(1, math.ceil(length / element_length - 1e-6))
    lengths = [element_length] * (count - 1)
    lengths.append(length - element_length * (count - 1))
    return lengths


def build_mesh(string: tuple[Section, ...], *, element_length: float, fluid_density: float = 0.0) -> Mesh:
    """Mesh ``string`` (top to bottom) with elements of at most ``element_length`` (m)."""
    props = tuple(bar_properties(s, fluid_density=fluid_density) for s in string)
    lengths: list[float] = []
    owner: list[int] = []
    tops: list[int] = []
    jar: int | None = None
    accelerator: int | None = None
    for index, section in enumerate(string):
        tops.append(len(lengths))
        pieces = [section.length] if section.kind in _SINGLE_ELEMENT else element_lengths(
            section.length, element_length
        )
        if section.kind is SectionKind.JAR:
            jar = len(lengths)
        if section.kind is SectionKind.ACCELERATOR:
            accelerator = len(lengths)
        lengths.extend(pieces)
        owner.extend([index] * len(pieces))

    L = np.asarray(lengths, dtype=float)
    sec = np.asarray(owner, dtype=np.int64)

    def per_element(name: str) -> FloatArray:
        return np.array([getattr(p, name) for p in props], dtype=float)[sec]

    k_ax = per_element("axial_stiffness") / L
    k_rot = per_element("torsional_stiffness") / L
    carries = np.array([p.carries_torque for p in props], dtype=bool)[sec]

    n = L.size
    md = np.concatenate([[0.0], np.cumsum(L)])

    def lump(per_length: FloatArray) -> FloatArray:
        half = 0.5 * per_length * L
        out = np.zeros(n + 1)
        out[:-1] += half
        out[1:] += half
        return out

    radius_el = per_element("outer_radius")
    radius = np.zeros(n + 1)
    radius[:-1] = radius_el
    radius[1:] = np.maximum(radius[1:], radius_el)
    active = np.zeros(n + 1, dtype=bool)
    active[:-1] |= carries
    active[1:] |= carries

    return Mesh(
        sections=string,
        properties=props,
        node_md=md,
        element_length=L,
        element_section=sec,
        axial_stiffness=k_ax,
        torsional_stiffness=np.where(carries, k_rot, 0.0),
        node_mass=lump(per_element("mass_per_length")),
        node_inertia=lump(per_element("rotational_inertia_per_length")),
        node_buoyed_weight=lump(per_element("buoyed_weight_per_length")),
        node_radius=radius,
        node_length=lump(np.ones(n)),
        rotation_active=active,
        section_top_node=np.asarray(tops, dtype=np.int64),
        jar_element=jar,
        accelerator_element=accelerator,
    )


def node_below_share(mesh: Mesh) -> FloatArray:
    """s_i: the share of node i's lumped load that comes from its half-element below (see :func:`point_values`).

    The buoyed weight of the two half-elements (their length where a weight is
    not positive); node 0 has no half above (s₀ = 1), node n none below (s_n = 0).
    """
    weight = mesh.element_property("buoyed_weight_per_length") * mesh.element_length
    length = mesh.element_length.copy()
    half = np.where(weight > 0.0, weight, length) / 2.0
    above = np.concatenate([[0.0], half])
    below = np.concatenate([half, [0.0]])
    share = below / (above + below)
    return np.asarray(share, dtype=float)
