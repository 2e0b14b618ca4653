"""The hole's geometry: survey stations and the minimum-curvature well path (model.md §3).

Frame: north, east, down (TVD).  A station's unit tangent at inclination I and
azimuth A is ``t̂ = (sin I cos A, sin I sin A, cos I)``.  Between two stations the
path is the circular arc of the minimum-curvature method: the tangent turns by
the dogleg β in the plane of t̂₁ and t̂₂ at a constant rate β/ΔMD.  Everything
else (inclination, azimuth, position, curvature at any MD) is read off that arc,
so ``d position / d md = tangent`` holds exactly between stations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athena_ros.errors import ScenarioError
from athena_ros.model import si
from athena_ros.model.config import Tortuosity, WellShape, WellSpec

FloatArray = NDArray[np.float64]

#: Slant build rate when ``build_end`` is not given: 3°/100 ft, in rad/m.
DEFAULT_BUILD_RATE = math.radians(3.0) / (100.0 * si.FOOT)
#: Largest station spacing of a generated survey (about one 100 ft survey interval), m.
STATION_SPACING = 30.0
#: Stations of a generated grid closer than this to a shape breakpoint are dropped, m.
_MERGE_TOLERANCE = 1e-6
#: Below this dogleg (rad) the ratio factor uses its Taylor series.
_SMALL_DOGLEG = 1e-4


def _frozen(values: ArrayLike) -> FloatArray:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, kw_only=True, eq=False)
class Survey:
    """Survey stations: measured depth (m, strictly increasing from 0), inclination and azimuth (rad)."""

    md: FloatArray
    inclination: FloatArray
    azimuth: FloatArray

    def __post_init__(self) -> None:
        for name in ("md", "inclination", "azimuth"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        md = self.md
        if md.ndim != 1 or md.size < 2 or self.inclination.shape != md.shape or self.azimuth.shape != md.shape:
            raise ScenarioError(f"survey needs at least two stations of (md, inclination, azimuth); got {md.shape}")
        if not (np.all(np.isfinite(md)) and np.all(np.isfinite(self.inclination))
                and np.all(np.isfinite(self.azimuth))):
            raise ScenarioError("survey has a non-finite md, inclination or azimuth")
        if md[0] != 0.0 or np.any(np.diff(md) <= 0.0):
            bad = int(np.argmax(np.diff(md) <= 0.0)) + 1 if md[0] == 0.0 else 0
            raise ScenarioError(f"survey md must start at 0 and strictly increase (station {bad}: {md[bad]} m); "
                                "sort the stations and remove repeats")


def unit_tangent(inclination: ArrayLike, azimuth: ArrayLike) -> FloatArray:
    """t̂ = (sin I cos A, sin I sin A, cos I): (north, east, down), shape (..., 3)."""
    inc, az = np.asarray(inclination, dtype=np.float64), np.asarray(azimuth, dtype=np.float64)
    return np.stack([np.sin(inc) * np.cos(az), np.sin(inc) * np.sin(az), np.cos(inc)], axis=-1)


def _angles(t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inclination atan2(√(t_N²+t_E²), t_D) and azimuth atan2(t_E, t_N) in [0, 2π) of unit tangents."""
    inc = np.arctan2(np.hypot(t[..., 0], t[..., 1]), t[..., 2])
    return inc, np.mod(np.arctan2(t[..., 1], t[..., 0]), 2.0 * np.pi)


def dogleg(t1: FloatArray, t2: FloatArray) -> FloatArray:
    """Dogleg β = 2·atan2(|t̂₂ − t̂₁|, |t̂₂ + t̂₁|): the angle between unit tangents, accurate near 0 and π."""
    return 2.0 * np.arctan2(np.linalg.norm(t2 - t1, axis=-1), np.linalg.norm(t2 + t1, axis=-1))


def ratio_factor(beta: ArrayLike) -> FloatArray:
    """RF = (2/β)·tan(β/2); the series 1 + β²/12 + β⁴/120 for β < 1e-4 (exact to rounding there)."""
    b = np.asarray(beta, dtype=np.float64)
    small = b < _SMALL_DOGLEG
    safe = np.where(small, 1.0, b)
    return np.where(small, 1.0 + b**2 / 12.0 + b**4 / 120.0, 2.0 / safe * np.tan(safe / 2.0))


def _sinc(x: FloatArray) -> FloatArray:
    """sin(x)/x, 1 at 0."""
    return np.sinc(x / np.pi)


@dataclass(frozen=True, kw_only=True, eq=False)
class WellPath:
    """The minimum-curvature path through a survey, queried at any measured depth.

    On station interval i (ΔMD, tangents t̂₁, t̂₂, dogleg β) at fraction f = (md − md_i)/ΔMD:

    * tangent (slerp): ``t̂ = [sin((1−f)β)·t̂₁ + sin(fβ)·t̂₂] / sin β``
    * position (its integral): ``p = p_i + ΔMD·[f(1−f/2)·S(β(1−f/2))·S(fβ/2)·t̂₁ + (f²/2)·S²(fβ/2)·t̂₂]/S(β)``
      with S(x) = sin x / x; at f = 1 this is the textbook ``(ΔMD/2)(t̂₁+t̂₂)·RF``
    * curvature (dogleg severity) ``κ = β/ΔMD``, constant on the interval (the one below a station).

    Outside the survey: ``md < 0`` is clamped to 0; beyond the last station the path
    runs straight along the last tangent (κ = 0).
    """

    survey: Survey
    station_tangent: FloatArray = field(init=False, repr=False)
    station_position: FloatArray = field(init=False, repr=False)
    station_dogleg: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = unit_tangent(self.survey.inclination, self.survey.azimuth)
        beta = dogleg(t[:-1], t[1:])
        if np.any(beta > np.pi - 1e-6):
            i = int(np.argmax(beta))
            raise ScenarioError(f"survey turns back on itself between md {self.survey.md[i]} and "
                                f"{self.survey.md[i + 1]} m (dogleg 180°); check inclination/azimuth there")
        steps = 0.5 * np.diff(self.survey.md)[:, None] * (t[:-1] + t[1:]) * ratio_factor(beta)[:, None]
        position = np.vstack([np.zeros((1, 3)), np.cumsum(steps, axis=0)])
        for name, value in (("station_tangent", t), ("station_position", position), ("station_dogleg", beta)):
            object.__setattr__(self, name, _frozen(value))

    @classmethod
    def from_spec(cls, spec: WellSpec) -> WellPath:
        return cls(survey=survey_for(spec))

    def _locate(self, md: ArrayLike) -> tuple[FloatArray, NDArray[np.intp], FloatArray, FloatArray, tuple[int, ...]]:
        """Flattened md, interval index, fraction f ∈ [0, 1] and the straight run beyond the last station."""
        m = np.asarray(md, dtype=np.float64)
        flat = np.maximum(m.reshape(-1), 0.0)
        stations = self.survey.md
        i = np.clip(np.searchsorted(stations, flat, side="right") - 1, 0, stations.size - 2)
        length = stations[i + 1] - stations[i]
        f = np.clip((flat - stations[i]) / length, 0.0, 1.0)
        beyond = np.maximum(flat - stations[-1], 0.0)
        return flat, i, f, beyond, m.shape

    def tangent(self, md: ArrayLike) -> FloatArray:
        """Unit tangent (north, east, down) at md, shape md.shape + (3,)."""
        _, i, f, _, shape = self._locate(md)
        b = self.station_dogleg[i]
        a1 = (1.0 - f) * _sinc((1.0 - f) * b) / _sinc(b)
        a2 = f * _sinc(f * b) / _sinc(b)
        t = a1[:, None] * self.station_tangent[i] + a2[:, None] * self.station_tangent[i + 1]
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        return t.reshape(shape + (3,))

    def position(self, md: ArrayLike) -> FloatArray:
        """(north, east, tvd) in m at md, shape md.shape + (3,)."""
        _, i, f, beyond, shape = self._locate(md)
        b = self.station_dogleg[i]
        length = (self.survey.md[i + 1] - self.survey.md[i]) / _sinc(b)
        c1 = length * f * (1.0 - f / 2.0) * _sinc(b * (1.0 - f / 2.0)) * _sinc(f * b / 2.0)
        c2 = length * f**2 / 2.0 * _sinc(f * b / 2.0) ** 2
        p = (self.station_position[i] + c1[:, None] * self.station_tangent[i]
             + c2[:, None] * self.station_tangent[i + 1] + beyond[:, None] * self.station_tangent[-1])
        return p.reshape(shape + (3,))

    def inclination(self, md: ArrayLike) -> FloatArray:
        """Inclination (rad) of the path's tangent at md."""
        return _angles(self.tangent(md))[0]

    def azimuth(self, md: ArrayLike) -> FloatArray:
        """Azimuth (rad, [0, 2π), 0 where vertical) of the path's tangent at md."""
        return _angles(self.tangent(md))[1]

    def tvd(self, md: ArrayLike) -> FloatArray:
        """True vertical depth (m) at md."""
        return self.position(md)[..., 2]

    def dogleg_severity(self, md: ArrayLike) -> FloatArray:
        """Curvature κ = β/ΔMD (rad/m) of the interval holding md; 0 beyond the last station."""
        flat, i, _, beyond, shape = self._locate(md)
        kappa = self.station_dogleg[i] / np.diff(self.survey.md)[i]
        return np.where((beyond > 0.0) | (flat >= self.survey.md[-1]), 0.0, kappa).reshape(shape)


@dataclass(frozen=True, kw_only=True, eq=False)
class NodeGeometry:
    """The hole as the string's nodes see it (model.md §3), arrays over nodes i = 0..n.

    Node i owns the hole from ``lo_i = (md_{i−1} + md_i)/2`` to ``hi_i = (md_i + md_{i+1})/2``
    (``lo_0 = md_0``, ``hi_n = md_n``: end nodes own their one half-element).

    * ``tangent``: t̂(md_i), (n+1, 3)
    * ``delta_tangent``: Δt̂_i = t̂(hi_i) − t̂(lo_i), (n+1, 3): the net turn of the share (the
      coherent part of its curvature; the contact uses the pieces below, not this)
    * ``cos_inclination``: t̂·ẑ, the along-hole share of a unit downward weight
    * ``gravity_normal``: ẑ − (ẑ·t̂)t̂, the share of a unit downward weight normal to the hole, (n+1, 3)
    * ``inclination``: I at md_i (rad), for the buckling loads
    * ``curvature``: the mean curvature magnitude over the node's share, ``Σ_p β_p/(hi_i − lo_i)``
      with β_p the turn of each piece (rad/m); on one arc it is that arc's κ, and a tortuous
      helix keeps its curvature however long the share (the net turn would cancel it)

    **Pieces.**  Each share is cut at every survey station inside it, so on a piece the
    minimum-curvature path is one circular arc (constant κ in one plane, bend direction
    fixed to O(β_p)).  Pieces p = 0..P−1 run top to bottom:

    * ``piece_node``: the node owning piece p (non-decreasing), (P,)
    * ``piece_offset``: index of node i's first piece, (n+1,) (node i owns
      ``piece_offset[i]:piece_offset[i+1]``; every node owns at least one)
    * ``piece_length``: Δs_p, m; they sum to the node's share
    * ``piece_delta_tangent``: Δt̂_p = t̂(end) − t̂(start), (P, 3): |Δt̂_p| = 2 sin(β_p/2)
    * ``piece_gravity_normal``: ĝ⊥ at the piece's mid-depth, (P, 3)
    """

    tangent: FloatArray
    delta_tangent: FloatArray
    cos_inclination: FloatArray
    gravity_normal: FloatArray
    inclination: FloatArray
    curvature: FloatArray
    piece_node: NDArray[np.int64]
    piece_offset: NDArray[np.int64]
    piece_length: FloatArray
    piece_delta_tangent: FloatArray
    piece_gravity_normal: FloatArray


def _gravity_normal(t: FloatArray) -> FloatArray:
    """ẑ − (ẑ·t̂)t̂ for unit tangents t̂, shape (..., 3)."""
    return np.array([0.0, 0.0, 1.0]) - t[..., 2:3] * t


def node_geometry(path: WellPath, node_md: ArrayLike) -> NodeGeometry:
    """Per-node tangent, tangent change, gravity components, curvature and pieces (see :class:`NodeGeometry`)."""
    md = np.asarray(node_md, dtype=np.float64)
    if md.ndim != 1 or md.size == 0 or np.any(np.diff(md) <= 0.0):
        raise ValueError(f"node_md must be a non-empty, strictly increasing 1-D array; got shape {md.shape}")
    mid = (md[:-1] + md[1:]) / 2.0
    lo, hi = np.concatenate([md[:1], mid]), np.concatenate([mid, md[-1:]])
    t = path.tangent(md)
    delta = path.tangent(hi) - path.tangent(lo)
    share = hi - lo

    stations = path.survey.md
    cuts = np.union1d(np.concatenate([lo, hi[-1:]]), stations[(stations > md[0]) & (stations < md[-1])])
    if cuts.size < 2:  # a single node: one piece of zero length
        cuts = np.array([md[0], md[0]])
    start, end = cuts[:-1], cuts[1:]
    piece_node = np.minimum(np.searchsorted(hi, 0.5 * (start + end)), md.size - 1).astype(np.int64)
    piece_offset = np.searchsorted(piece_node, np.arange(md.size)).astype(np.int64)
    cut_tangent = path.tangent(cuts)
    piece_delta = cut_tangent[1:] - cut_tangent[:-1]
    piece_turn = 2.0 * np.arcsin(np.minimum(np.linalg.norm(piece_delta, axis=1) / 2.0, 1.0))
    turn = np.bincount(piece_node, weights=piece_turn, minlength=md.size)
    curvature = np.divide(turn, share, out=np.zeros_like(turn), where=share > 0.0)
    down = t[:, 2]
    return NodeGeometry(tangent=t, delta_tangent=delta, cos_inclination=down, gravity_normal=_gravity_normal(t),
                        inclination=_angles(t)[0], curvature=curvature, piece_node=piece_node,
                        piece_offset=piece_offset, piece_length=end - start, piece_delta_tangent=piece_delta,
                        piece_gravity_normal=_gravity_normal(path.tangent(0.5 * (start + end))))


def _station_grid(end: float, knots: FloatArray, step: float) -> FloatArray:
    """0, end, every knot inside (0, end), and a uniform grid of spacing ≤ step (points near a knot dropped)."""
    uniform = np.linspace(0.0, end, max(1, math.ceil(end / step)) + 1)
    inside = np.unique(knots[(knots > _MERGE_TOLERANCE) & (knots < end - _MERGE_TOLERANCE)])
    if inside.size:
        j = np.clip(np.searchsorted(inside, uniform), 1, inside.size) - 1
        near = np.minimum(np.abs(uniform - inside[j]), np.abs(uniform - inside[np.minimum(j + 1, inside.size - 1)]))
        uniform = uniform[near > _MERGE_TOLERANCE]
    return np.union1d(uniform, np.concatenate([[0.0, end], inside]))


def _require(spec: WellSpec, *names: str) -> list[float]:
    missing = [n for n in names if getattr(spec, n) is None]
    if missing:
        raise ScenarioError(f"well shape {spec.shape.value!r} needs {', '.join(missing)}")
    return [float(getattr(spec, n)) for n in names]


def _shape_knots(spec: WellSpec) -> tuple[FloatArray, FloatArray]:
    """(md, inclination) breakpoints of a named shape; inclination is linear in md between them."""
    if spec.shape is WellShape.VERTICAL:
        return np.zeros(1), np.zeros(1)
    if spec.shape is WellShape.SLANT:
        kickoff, inc = _require(spec, "kickoff", "inclination")
        build_end = spec.build_end if spec.build_end is not None else kickoff + inc / DEFAULT_BUILD_RATE
        md, incs = [0.0, kickoff, build_end], [0.0, 0.0, inc]
    elif spec.shape is WellShape.L_SHAPE:
        kickoff, build_end = _require(spec, "kickoff", "build_end")
        md, incs = [0.0, kickoff, build_end], [0.0, 0.0, np.pi / 2.0]
    else:
        kickoff, build_end, inc, drop_start, drop_end = _require(
            spec, "kickoff", "build_end", "inclination", "drop_start", "drop_end")
        md, incs = [0.0, kickoff, build_end, drop_start, drop_end], [0.0, 0.0, inc, inc, 0.0]
    step, turn = np.diff(md), np.diff(incs)
    if np.any(step < 0.0) or np.any((step == 0.0) & (turn != 0.0)):
        raise ScenarioError(f"well shape {spec.shape.value!r}: need 0 ≤ kickoff < build_end ≤ drop_start < "
                            f"drop_end; got md breakpoints {md} m")
    return np.array(md), np.array(incs)


def _given_survey(spec: WellSpec) -> Survey:
    if not spec.stations:
        raise ScenarioError("well shape 'survey' needs stations (md, inclination, azimuth)")
    rows = np.array(spec.stations, dtype=np.float64).reshape(-1, 3)
    if rows[0, 0] > 0.0:
        rows = np.vstack([[0.0, 0.0, rows[0, 2]], rows])
    if rows[-1, 0] < spec.depth:
        rows = np.vstack([rows, [spec.depth, rows[-1, 1], rows[-1, 2]]])
    return Survey(md=rows[:, 0], inclination=rows[:, 1], azimuth=rows[:, 2])


def _with_tortuosity(survey: Survey, tortuosity: Tortuosity, start: float) -> Survey:
    """Superimpose a helix: the tangent circles its nominal direction t̂₀ at angle a(s), one turn per period P.

    With s = max(md − start, 0), φ = 2πs/P and the ramp a(s) = A·min(1, s/P) (so the path
    has no kink at ``start``)::

        t̂ = cos a·t̂₀ + sin a·(sin φ·ê_I + cos φ·ê_A)
        ê_I = (cos I₀ cos A₀, cos I₀ sin A₀, −sin I₀)   (∂t̂/∂I, high side)
        ê_A = (−sin A₀, cos A₀, 0)                     (∂t̂/∂A / sin I₀, right side)

    To first order, inclination += a·sin φ and azimuth += a·cos φ / sin I₀.  In a vertical
    hole the tangent sits on a cone of half-angle A, so κ = 2π·sin A/P once ramped.
    Stations are resampled (nominal arc, plus every original station) at spacing ≤ P/8.
    """
    amplitude, period = tortuosity.amplitude, tortuosity.period
    if period <= 0.0:
        raise ScenarioError(f"tortuosity period must be positive; got {period} m")
    nominal = WellPath(survey=survey)
    md = _station_grid(float(survey.md[-1]), survey.md, min(STATION_SPACING, period / 8.0))
    t0 = nominal.tangent(md)
    inc0, az0 = _angles(t0)
    e_inc = unit_tangent(inc0 + np.pi / 2.0, az0)
    e_az = np.stack([-np.sin(az0), np.cos(az0), np.zeros_like(az0)], axis=-1)
    s = np.maximum(md - start, 0.0)
    phase = 2.0 * np.pi * s / period
    a = (amplitude * np.minimum(1.0, s / period))[:, None]
    t = np.cos(a) * t0 + np.sin(a) * (np.sin(phase)[:, None] * e_inc + np.cos(phase)[:, None] * e_az)
    inc, az = _angles(t)
    return Survey(md=md, inclination=inc, azimuth=az)


def survey_for(spec: WellSpec) -> Survey:
    """The survey of a well: generated for a named shape, or the given stations.

    Named shapes (azimuth 0, inclination piecewise linear in md, i.e. constant-rate arcs,
    stations at every breakpoint and at most :data:`STATION_SPACING` apart, to ``depth``):

    * ``vertical``: I = 0.
    * ``slant``: vertical to ``kickoff``, constant build to ``inclination`` at ``build_end``
      (default ``kickoff + inclination/DEFAULT_BUILD_RATE``, i.e. 3°/100 ft), tangent to depth.
    * ``l_shape``: vertical to ``kickoff``, constant build to 90° at ``build_end``, horizontal to depth.
    * ``s_shape``: vertical to ``kickoff``, build to ``inclination`` at ``build_end``, tangent,
      constant drop from ``drop_start`` to 0° at ``drop_end``, vertical to depth.
    * ``survey``: ``stations``, with an (md 0, I 0) station prepended if missing and the last
      station extended straight to ``depth`` if the survey is shorter.

    ``tortuosity`` (see :func:`_with_tortuosity`) starts at the kickoff, or at the surface
    for ``vertical`` and ``survey``.
    """
    if spec.depth <= 0.0:
        raise ScenarioError(f"well depth must be positive; got {spec.depth} m")
    if spec.shape is WellShape.SURVEY:
        survey, start = _given_survey(spec), 0.0
    else:
        knots, incs = _shape_knots(spec)
        md = _station_grid(spec.depth, knots, STATION_SPACING)
        survey = Survey(md=md, inclination=np.interp(md, knots, incs), azimuth=np.zeros_like(md))
        start = float(knots[1]) if knots.size > 1 else 0.0
    if spec.tortuosity is None:
        return survey
    return _with_tortuosity(survey, spec.tortuosity, start)
