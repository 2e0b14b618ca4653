"""Tortuosity contact (model.md §3): the capstan of a tortuous hole is ``∫|T·κ⃗ + w·ĝ⊥| ds`` over each
node's share, so steady and dynamic drag converge to the continuous soft-string solution as
elements shrink and keep the tortuosity however long the elements are.

The reference is an independent solution of the continuous soft-string equations, tripping out
(string moving up, friction pointing downhole on it), from a free bottom (T(L) = 0) up::

    dT/ds = −w·cos I(s) − μ·|T·κ⃗(s) + w·ĝ⊥(s)|,   hook load = T(0)

with w the buoyed weight per length ``(ρ_steel − ρ_f)·g·A``, ĝ⊥ = ẑ − (ẑ·t̂)t̂ and κ⃗ = dt̂/ds,
integrated by ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-11) station interval by station
interval along the model's well path (the minimum-curvature path through the tortuosity's
stations, P/8 apart, which test_well.py holds to the helix).  On an interval of dogleg β and length
Δ the path is the slerp ``t̂(f) = [sin((1−f)β)·t̂₁ + sin(fβ)·t̂₂]/sin β``, f = (s − s₁)/Δ, so
``κ⃗ = (β/Δ)·[−cos((1−f)β)·t̂₁ + cos(fβ)·t̂₂]/sin β``: written here from the formula, not taken from
the model's contact geometry.  Drag is the hook load less the friction-free (μ = 0) hook load.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipe

from athena_ros.model import si
from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    DampingSpec,
    FrictionSpec,
    InitialState,
    Scenario,
    Section,
    SectionKind,
    SolverSpec,
    SurfaceSpec,
    Tortuosity,
    WellShape,
    WellSpec,
)
from athena_ros.model.contact import build_contact_model
from athena_ros.model.mesh import build_mesh
from athena_ros.model.steady import Operation, solve_steady
from athena_ros.model.well import WellPath, node_geometry
from athena_ros.simulate import simulate

FT = si.FOOT
OD, ID, HOLE, MUD = 5 * si.INCH, 4.276 * si.INCH, 8.5 * si.INCH, 1200.0
LENGTH = 8000 * FT
MU = 0.25
HELIX = Tortuosity(amplitude=math.radians(0.5), period=100 * FT)  # 0.5° every 100 ft
PULL = 30 * FT / si.MINUTE
W = (STEEL.density - MUD) * GRAVITY * math.pi * (OD**2 - ID**2) / 4.0  # buoyed weight per length, N/m


def well(shape: str, tortuosity: Tortuosity | None = HELIX) -> WellSpec:
    if shape == "vertical":
        return WellSpec(shape=WellShape.VERTICAL, depth=9000 * FT, hole_diameter=HOLE, fluid_density=MUD,
                        tortuosity=tortuosity)
    return WellSpec(shape=WellShape.SLANT, depth=9000 * FT, hole_diameter=HOLE, fluid_density=MUD,
                    kickoff=1000 * FT, inclination=math.radians(30.0), tortuosity=tortuosity)


def scenario(spec: WellSpec, element_length: float, *, initial: InitialState = InitialState.REST,
             duration: float = 1.0) -> Scenario:
    return Scenario(
        name="tortuosity",
        well=spec,
        string=(Section(kind=SectionKind.PIPE, length=LENGTH, od=OD, id=ID),),
        friction=FrictionSpec(dynamic=MU),
        initial=initial,
        damping=DampingSpec(stiffness_proportional=0.05),
        surface=SurfaceSpec(velocity=((0.0, -PULL),)),
        solver=SolverSpec(element_length=element_length, dt=5e-3, duration=duration, output_interval=0.05),
    )


def soft_string_hookload(spec: WellSpec, mu: float) -> float:
    """T(0) of the continuous soft-string equations tripping out (module docstring)."""
    path = WellPath.from_spec(spec)
    stations, tangents, doglegs = path.survey.md, path.station_tangent, path.station_dogleg
    down = np.array([0.0, 0.0, 1.0])
    bounds = np.concatenate([stations[stations < LENGTH], [LENGTH]])

    def rhs_on(j: int) -> Callable[[float, np.ndarray], list[float]]:
        t1, t2, beta, span = tangents[j], tangents[j + 1], float(doglegs[j]), stations[j + 1] - stations[j]

        def rhs(s: float, y: np.ndarray) -> list[float]:
            f = (s - stations[j]) / span
            if beta < 1e-12:
                t, kappa = t1, np.zeros(3)
            else:
                t = (math.sin((1 - f) * beta) * t1 + math.sin(f * beta) * t2) / math.sin(beta)
                kappa = beta / span * (-math.cos((1 - f) * beta) * t1 + math.cos(f * beta) * t2) / math.sin(beta)
            contact = np.linalg.norm(y[0] * kappa + W * (down - t[2] * t))
            return [-W * t[2] - mu * contact]

        return rhs

    tension = 0.0
    for j in range(bounds.size - 2, -1, -1):
        solution = solve_ivp(rhs_on(j), (bounds[j + 1], bounds[j]), [tension], method="DOP853", rtol=1e-11,
                             atol=1e-6)
        tension = float(solution.y[0, -1])
    return tension


def soft_string_drag(spec: WellSpec) -> float:
    return soft_string_hookload(spec, MU) - soft_string_hookload(spec, 0.0)


def test_pieces_tile_each_share_and_keep_a_helix_curvature() -> None:
    """Node shares are cut at every survey station; on a helix a share of two whole periods keeps
    the path's mean curvature (stations ≤ P/8 apart: ≈ 2·asin(sin A·sin(π/8))/(P/8), the chords of
    2π sin A/P), where its net tangent change is under 1% of that turn."""
    path = WellPath.from_spec(well("vertical"))
    md = np.arange(2000.0 * FT, 3001.0 * FT, 2 * HELIX.period)
    geometry = node_geometry(path, md)
    share = np.bincount(geometry.piece_node, weights=geometry.piece_length)
    np.testing.assert_allclose(share[1:-1], 2 * HELIX.period, rtol=1e-12)
    np.testing.assert_allclose(share[[0, -1]], HELIX.period, rtol=1e-12)
    assert np.all(np.diff(geometry.piece_node) >= 0) and np.all(geometry.piece_length > 0)
    cuts = md[0] + np.concatenate([[0.0], np.cumsum(geometry.piece_length)])
    stations = path.survey.md[(path.survey.md > md[0]) & (path.survey.md < md[-1])]
    assert np.all(np.min(np.abs(stations[:, None] - cuts[None, :]), axis=1) < 1e-9)
    mean_kappa = [np.mean(path.dogleg_severity(np.linspace(m - HELIX.period, m + HELIX.period, 20_001)))
                  for m in md[1:-1]]
    np.testing.assert_allclose(geometry.curvature[1:-1], mean_kappa, rtol=1e-3)
    chord = 2 * math.asin(math.sin(HELIX.amplitude) * math.sin(math.pi / 8)) / (HELIX.period / 8)
    np.testing.assert_allclose(geometry.curvature[1:-1], chord, rtol=0.01)
    assert np.max(np.linalg.norm(geometry.delta_tangent[1:-1], axis=1)) < 0.01 * chord * 2 * HELIX.period


@pytest.mark.parametrize("ratio", [0.25, 0.5, 1.0, 2.0, 4.0])
def test_node_owning_whole_helix_turns_gets_the_elliptic_mean(ratio: float) -> None:
    """Analytic case: in a straight 30° hole a node owning two whole periods of the helix sees the
    weight a = w·sin I (fixed, low side) and the tortuous capstan b = T·κ turning uniformly in the
    normal plane, so its contact per length is the mean of |a + b·e^{iφ}|:
    ``(2/π)(a + b)·E(4ab/(a + b)²)``.  Within 0.05% for b/a ≠ 1 (the eight arcs per period are a
    spectrally accurate quadrature of a smooth integrand) and 1% at b = a (the integrand's kink).
    The alternatives are far off: coherent + tortuous magnitudes (a + b) is 23–57% high, the
    net tangent change (≈ a) loses the tortuosity (21–75% low for b ≥ a)."""
    inclination = math.radians(30.0)
    spec = WellSpec(shape=WellShape.SURVEY, depth=3000.0, hole_diameter=HOLE,
                    stations=((0.0, inclination, 0.0), (3000.0, inclination, 0.0)), tortuosity=HELIX)
    mesh = build_mesh((Section(kind=SectionKind.PIPE, length=10 * HELIX.period, od=OD, id=ID),),
                      element_length=2 * HELIX.period)
    path = WellPath.from_spec(spec)
    geometry = node_geometry(path, mesh.node_md + 2.3 * HELIX.period)  # past the ramp, off the stations
    contact = build_contact_model(mesh, geometry, hole_diameter=HOLE)
    i = 2
    length = mesh.node_length[i]
    kappa = 2 * math.asin(math.sin(HELIX.amplitude) * math.sin(math.pi / 8)) / (HELIX.period / 8)
    a = mesh.node_buoyed_weight[i] / length * math.sin(inclination)
    tension = ratio * a / kappa
    b = tension * kappa
    elliptic = 2 / math.pi * (a + b) * ellipe(4 * a * b / (a + b) ** 2)
    per_length = contact.normal_force(np.full(mesh.n_nodes, tension))[i] / length
    assert per_length == pytest.approx(elliptic, rel=0.01 if ratio == 1.0 else 5e-4)
    net = np.linalg.norm(mesh.node_buoyed_weight[i] * geometry.gravity_normal[i]
                         + tension * geometry.delta_tangent[i]) / length
    assert net == pytest.approx(a, rel=0.03)  # the helix cancels; ĝ⊥ at the node tilts by ±A
    assert (a + b) / elliptic > 1.2
    if ratio >= 1.0:
        assert net / elliptic < 0.8


@pytest.mark.parametrize(
    ("shape", "tortuosity"),
    [("vertical", HELIX), ("slant", HELIX), ("slant", None)],
    ids=["vertical-helix", "slant-helix", "slant-untortuous"],
)
def test_steady_drag_converges_to_the_soft_string_ode(shape: str, tortuosity: Tortuosity | None) -> None:
    """Steady trip-out drag at 100, 50, 25 and 12.5 ft elements against the ODE: within 1% at
    12.5 ft, the error halving with the element length (fitted order 1 ± 0.2: the node-tension
    convention of the recursion is first order) and within 4% even at 100 ft (one element per
    helix period), where the net-tangent law kept almost none of the tortuous drag."""
    spec = well(shape, tortuosity)
    reference = soft_string_drag(spec)
    sizes = np.array([100.0, 50.0, 25.0, 12.5]) * FT
    errors = []
    for size in sizes:
        case = scenario(spec, float(size))
        drag = solve_steady(case, Operation.TRIP_OUT).hookload - solve_steady(case, Operation.STATIC).hookload
        errors.append(abs(drag / reference - 1.0))
    assert errors[-1] < 0.01
    assert errors[0] < 0.04
    assert all(later < earlier for earlier, later in zip(errors, errors[1:], strict=False))
    order = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert order == pytest.approx(1.0, abs=0.2)
    if tortuosity is not None:  # the tortuosity is most of the drag: the case can tell the laws apart
        assert reference > 1.5 * soft_string_drag(well(shape, None))


def test_dynamic_pull_through_a_tortuous_hole_converges_to_the_soft_string_ode() -> None:
    """The dynamic model, started at rest and pulled up at 30 ft/min through the vertical helix, builds
    its own drag (friction iterated with the axial solve each step); after the start transient
    (t > 10 s of 16 s; β = 0.05 s damps the axial modes) its mean hook-load drag is within 3% of the
    ODE at 100 ft elements, and the error falls with the element length to under 1% at 25 ft."""
    spec = well("vertical")
    static = soft_string_hookload(spec, 0.0)
    reference = soft_string_hookload(spec, MU) - static
    errors = []
    for size in (100 * FT, 50 * FT, 25 * FT):
        result = simulate(scenario(spec, size, duration=16.0))
        late = result.time > 10.0
        drag = float(np.mean(result["hookload"][late])) - static
        errors.append(abs(drag / reference - 1.0))
    assert errors[0] < 0.03
    assert errors[-1] < 0.01
    assert errors[2] < errors[1] < errors[0]
    assert errors[0] / errors[2] > 2.5
