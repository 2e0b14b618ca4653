"""Friction by interval (``friction.intervals``: cased and open hole by md, issue 13) in the steady and dynamic models.

Named analytic cases:

* **Straight inclined hole, trip out** (steady and dynamic).  A uniform pipe of
  buoyed weight w per length in a straight hole at inclination I presses on
  the wall with n = w·sin I per length (no curvature, no capstan), so pulling
  it out the hook load is ``T_top = Σ_k w·L_k·(cos I + μ_k·sin I)`` over the
  friction intervals k, exactly.  The boundary falls between nodes, so the
  nodes across it take the length-weighted factor of their share of hole;
  with it the sum is exact at any element length (steady: 1e-10; dynamic, a
  slow pull from ``initial: steady``: 1.5 % of the drag, at two element lengths).
* **Vertical then horizontal** (steady).  An L-well with the casing past the
  heel: in the horizontal N = w per length, so the tension of the element below
  any horizontal node i is ``w·∫ μ(s) ds`` from the bottom of node i's share to
  the bottom, exactly; casing friction above the kickoff changes nothing (no
  contact in vertical hole).
* **Stuck BHA across the casing shoe** (dynamic).  A stiff BHA lying on the low
  side of a horizontal hole, its top half in casing (μ_s 0.30) and its bottom
  half in open hole (μ_s 0.45), breaks away when the pull reaching it exceeds
  ``Σ μ_s,i·N_i = w_b·(μ_s,c·L_c + μ_s,oh·L_oh)`` (model.md §4 on a run), within
  5 % at 100, 50 and 25 ft elements, 3 % between them.
* **Broomstick scaling**: a sweep factor f sets the largest factor and scales
  the others: the hand sum with μ_k·f/μ_max.
* **Scalar path**: an interval over the whole hole with the default's factors
  changes nothing, bit for bit.
* **Loader**: every bad interval is one line naming file:line:key.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import FOOT, FT_PER_MIN, INCH, PPG, make_scenario, pipe

from athena_ros.errors import ScenarioError
from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    DampingSpec,
    FrictionInterval,
    FrictionSpec,
    InitialState,
    Scenario,
    Section,
    SectionKind,
    SurfaceSpec,
    WellShape,
)
from athena_ros.model.engine import Engine
from athena_ros.model.friction import node_factors
from athena_ros.model.steady import Operation, broomstick, solve_steady, steady_model
from athena_ros.scenario import parse_scenario
from athena_ros.simulate import simulate
from athena_ros.steady_output import main as steady_main

EXAMPLES = Path(__file__).resolve().parents[1] / "config" / "scenarios"

MUD = 10.0 * PPG
DRILL_PIPE = (5.0 * INCH, 4.276 * INCH)
SPEED = 30.0 * FT_PER_MIN


def area(od: float, id: float) -> float:
    return math.pi * (od**2 - id**2) / 4.0


def buoyed_weight_per_length(od: float, id: float) -> float:
    """w = (ρ_steel − ρ_mud)·g·A of a plain steel tube, N/m."""
    return (STEEL.density - MUD) * GRAVITY * area(od, id)


# --- straight inclined hole ------------------------------------------------------------------------

INCLINATION = math.radians(60.0)
PIPE_LENGTH = 6000.0 * FOOT
SHOE = 2230.0 * FOOT  # not on a node at 100 or 70 ft elements
CASING = FrictionInterval(end=SHOE, dynamic=0.15, static=0.20, name="casing")
OPEN_HOLE = FrictionInterval(start=SHOE, dynamic=0.35, static=0.42, name="open_hole")


def inclined_case(element_length: float, *, intervals: tuple[FrictionInterval, ...] = (CASING, OPEN_HOLE),
                  initial: InitialState = InitialState.REST, velocity: float = -SPEED) -> Scenario:
    return make_scenario(
        (pipe(PIPE_LENGTH, *DRILL_PIPE),),
        shape=WellShape.SURVEY,
        well={"stations": ((0.0, INCLINATION, 0.0), (PIPE_LENGTH, INCLINATION, 0.0))},
        fluid_density=MUD,
        element_length=element_length,
        dt=5e-3,
        duration=3.0,
        output_interval=0.05,
        friction=FrictionSpec(dynamic=0.25, intervals=intervals),
        damping=DampingSpec(stiffness_proportional=0.05),
        surface=SurfaceSpec(velocity=((0.0, velocity),)),
        initial=initial,
    )


def inclined_hand(mu_casing: float = CASING.dynamic, mu_open: float = OPEN_HOLE.dynamic) -> tuple[float, float]:
    """(T_top pulling out, the friction-free weight) = (Σ w·L_k·(cos I + μ_k·sin I), w·L·cos I)."""
    w = buoyed_weight_per_length(*DRILL_PIPE)
    lengths = ((SHOE, mu_casing), (PIPE_LENGTH - SHOE, mu_open))
    pulled = sum(w * length * (math.cos(INCLINATION) + mu * math.sin(INCLINATION)) for length, mu in lengths)
    return pulled, w * PIPE_LENGTH * math.cos(INCLINATION)


@pytest.mark.parametrize("element_length", [100.0 * FOOT, 70.0 * FOOT], ids=["100ft", "70ft"])
def test_straight_inclined_hole_trip_out_is_the_interval_sum_steady(element_length: float) -> None:
    """Steady trip out = Σ w·L_k·(cos I + μ_k·sin I) to 1e-10; the straddling node has the length-weighted factor."""
    case = inclined_case(element_length)
    model = steady_model(case)
    mu_d, mu_s = node_factors(model.mesh, case.friction)
    md = model.mesh.node_md
    half = np.concatenate([[0.0], model.mesh.element_length / 2]), np.concatenate([model.mesh.element_length / 2, [0.0]])
    top, bottom = md - half[0], md + half[1]
    inside = bottom <= SHOE
    below = top >= SHOE
    assert np.all(mu_d[inside] == CASING.dynamic) and np.all(mu_d[below] == OPEN_HOLE.dynamic)
    straddle = np.flatnonzero(~inside & ~below)
    assert straddle.size == 1  # the shoe is not on a node
    i = int(straddle[0])
    share = (SHOE - top[i]) / (bottom[i] - top[i])
    assert 0.0 < share < 1.0
    assert mu_d[i] == pytest.approx(CASING.dynamic * share + OPEN_HOLE.dynamic * (1 - share), rel=1e-14)
    assert mu_s[i] == pytest.approx(CASING.static * share + OPEN_HOLE.static * (1 - share), rel=1e-14)  # type: ignore[operator]

    result = solve_steady(case, Operation.TRIP_OUT, model=model)
    pulled, weight = inclined_hand()
    assert result.hookload == pytest.approx(pulled, rel=1e-10)
    assert solve_steady(case, Operation.STATIC, model=model).hookload == pytest.approx(weight, rel=1e-10)
    # tripping in the drag subtracts: Σ w·L_k·(cos I − μ_k·sin I)
    assert solve_steady(case, Operation.TRIP_IN, model=model).hookload == pytest.approx(2 * weight - pulled, rel=1e-10)
    # against one factor: the intervals really count (0.15 over 37 % of the hole, 0.35 below)
    single = solve_steady(replace(case, friction=FrictionSpec(dynamic=0.25)), Operation.TRIP_OUT, model=model)
    assert abs(single.hookload - pulled) > 0.02 * (pulled - weight)


@pytest.mark.parametrize("element_length", [100.0 * FOOT, 70.0 * FOOT], ids=["100ft", "70ft"])
def test_straight_inclined_hole_slow_pull_is_the_interval_sum_dynamic(element_length: float) -> None:
    """Dynamic: pulling out at 30 ft/min from ``initial: steady``, the hook load is the hand sum within 1.5 %
    of the drag, over the whole run (the steady start holds) and late."""
    case = inclined_case(element_length, initial=InitialState.STEADY)
    result = simulate(case)
    pulled, weight = inclined_hand()
    drag = pulled - weight
    hookload = result["hookload"]
    assert float(np.mean(hookload[result.time > 1.5])) == pytest.approx(pulled, abs=0.015 * drag)
    assert float(np.max(np.abs(hookload - pulled))) < 0.015 * drag


# --- vertical then horizontal --------------------------------------------------------------------

KICKOFF = 3000.0 * FOOT
BUILD_END = 4000.0 * FOOT
L_SHOE = 4550.0 * FOOT  # the casing reaches 550 ft into the horizontal
L_PIPE = 8000.0 * FOOT


def l_case(element_length: float, *, vertical_mu: float | None = None) -> Scenario:
    intervals = [FrictionInterval(end=L_SHOE, dynamic=0.2, name="casing"),
                 FrictionInterval(start=L_SHOE, dynamic=0.4, name="open_hole")]
    if vertical_mu is not None:
        intervals.insert(0, FrictionInterval(end=KICKOFF - 100.0 * FOOT, dynamic=vertical_mu, name="conductor"))
        intervals[1] = replace(intervals[1], start=KICKOFF - 100.0 * FOOT)
    return make_scenario(
        (pipe(L_PIPE, *DRILL_PIPE),),
        shape=WellShape.L_SHAPE,
        well={"kickoff": KICKOFF, "build_end": BUILD_END},
        fluid_density=MUD,
        element_length=element_length,
        friction=FrictionSpec(dynamic=0.3, intervals=tuple(intervals)),
    )


@pytest.mark.parametrize("element_length", [100.0 * FOOT, 50.0 * FOOT], ids=["100ft", "50ft"])
def test_vertical_then_horizontal_heel_tension_is_the_horizontal_drag(element_length: float) -> None:
    """In the horizontal every node presses with its weight: the element tension below horizontal node i is
    w·∫μ ds from the bottom of node i's share to the bit (casing 0.2 to the shoe, open hole 0.4 below), exactly;
    a casing factor in the vertical part (no contact there) changes nothing."""
    case = l_case(element_length)
    model = steady_model(case)
    result = solve_steady(case, Operation.TRIP_OUT, model=model)
    w = buoyed_weight_per_length(*DRILL_PIPE)
    md = model.mesh.node_md
    horizontal = np.flatnonzero((md > BUILD_END + 1.0) & (md < L_PIPE - 1.0))
    assert horizontal.size > 10
    for i in horizontal:
        share_bottom = md[i] + model.mesh.element_length[i] / 2
        integral = 0.2 * max(L_SHOE - share_bottom, 0.0) + 0.4 * (L_PIPE - max(share_bottom, L_SHOE))
        assert result.element_tension[i] == pytest.approx(w * integral, rel=1e-10)
    with_vertical = solve_steady(l_case(element_length, vertical_mu=0.6), Operation.TRIP_OUT)
    assert with_vertical.hookload == pytest.approx(result.hookload, rel=1e-12)
    # and the build, cased here, drags more than the friction-free weight by more than the horizontal alone
    static = solve_steady(case, Operation.STATIC, model=model)
    assert result.hookload - static.hookload > w * (0.2 * (L_SHOE - BUILD_END) + 0.4 * (L_PIPE - L_SHOE))


# --- a stuck BHA across the casing shoe ----------------------------------------------------------

PIPE = (3.5 * INCH, 2.764 * INCH)
COLLAR = (8.0 * INCH, 2.8125 * INCH)
BHA_PIPE_LENGTH = 3000.0 * FOOT
BHA_LENGTH = 300.0 * FOOT
BHA_SHOE = BHA_PIPE_LENGTH + 130.0 * FOOT  # 130 ft of the BHA cased, 170 ft in open hole (off the 25 ft nodes)
MU_S_CASED, MU_S_OPEN = 0.30, 0.45
BHA_MUD = 8.6 * PPG
BHA_W = (STEEL.density - BHA_MUD) * GRAVITY * area(*COLLAR)  # buoyed, N/m
BHA_STATIC = BHA_W * (MU_S_CASED * (BHA_SHOE - BHA_PIPE_LENGTH) + MU_S_OPEN * (BHA_PIPE_LENGTH + BHA_LENGTH - BHA_SHOE))


def bha_case(element_length: float) -> Scenario:
    """test_breakaway's case (a weightless pipe to a BHA lying in the horizontal, 8.6 ppg), the shoe in the BHA."""
    light_pipe = Section(
        kind=SectionKind.PIPE, name="pipe", length=BHA_PIPE_LENGTH, od=PIPE[0], id=PIPE[1],
        weight_per_length=BHA_MUD * GRAVITY * area(*PIPE),
    )
    depth = BHA_PIPE_LENGTH + BHA_LENGTH + 100.0 * FOOT
    stations = ((0.0, 0.0, 0.0), (2000.0 * FOOT, 0.0, 0.0), (2800.0 * FOOT, math.radians(90.0), 0.0),
                (depth, math.radians(90.0), 0.0))
    friction = FrictionSpec(dynamic=0.25, intervals=(
        FrictionInterval(end=BHA_SHOE, dynamic=0.25, static=MU_S_CASED, name="casing"),
        FrictionInterval(start=BHA_SHOE, dynamic=0.25, static=MU_S_OPEN, name="open_hole"),
    ))
    return make_scenario(
        (light_pipe, pipe(BHA_LENGTH, *COLLAR, name="bha")),
        shape=WellShape.SURVEY, well={"stations": stations}, depth=depth, fluid_density=BHA_MUD,
        element_length=element_length, dt=2e-3, duration=2.5, output_interval=2e-3, friction=friction,
        surface=SurfaceSpec(velocity=((0.0, -20.0 * FT_PER_MIN),)),
    )


def test_stuck_bha_across_the_shoe_breaks_away_at_the_summed_static_capacity() -> None:
    """Breakaway pull on the BHA = Σ μ_s,i·N_i = w_b·(0.30·130 ft + 0.45·170 ft) within 5 % at 100, 50 and 25 ft
    elements (3 % between them); the engine's Σ μ_s,i·N_i over the BHA is that to 1e-9; neither factor alone."""
    pulls = []
    for h in (100.0 * FOOT, 50.0 * FOOT, 25.0 * FOOT):
        scenario = bha_case(h)
        engine = Engine(scenario)
        top = engine.probe_nodes["bha"]
        capacity = engine.mu_static * engine.static_ratio * engine.state.normal_force
        assert float(capacity[top:].sum()) == pytest.approx(BHA_STATIC, rel=1e-9)
        result = simulate(scenario)
        moved = np.flatnonzero(np.abs(result["bottom.displacement"]) > 1e-4)
        assert moved.size > 0, "the BHA never broke away"
        pull = float(result.tension_profile[moved[0] - 1, top])
        assert pull == pytest.approx(BHA_STATIC, rel=0.05)
        pulls.append(pull)
    assert max(pulls) / min(pulls) < 1.03
    assert min(pulls) > 1.1 * MU_S_CASED * BHA_W * BHA_LENGTH and max(pulls) < 0.95 * MU_S_OPEN * BHA_W * BHA_LENGTH


# --- broomstick, scalar path --------------------------------------------------------------------

def test_broomstick_factor_sets_the_largest_and_scales_the_others() -> None:
    """A sweep factor f is the largest factor (open hole 0.35) and casing scales with it: the hand sum with
    0.15·f/0.35 and f; f = 0.35 is the scenario as given, and solve_steady reports it."""
    case = inclined_case(100.0 * FOOT)
    chart = broomstick(case, frictions=(0.1, 0.35, 0.5), bit_depths=[PIPE_LENGTH], operations=(Operation.TRIP_OUT,))
    for f in chart.frictions:
        pulled, _ = inclined_hand(CASING.dynamic * f / OPEN_HOLE.dynamic, f)
        assert chart.curve(Operation.TRIP_OUT, f)[0] == pytest.approx(pulled, rel=1e-10)
    default = solve_steady(case, Operation.TRIP_OUT)
    assert default.friction == OPEN_HOLE.dynamic
    assert chart.curve(Operation.TRIP_OUT, 0.35)[0] == pytest.approx(default.hookload, rel=1e-14)


def test_an_interval_over_the_whole_hole_with_the_default_factors_changes_nothing() -> None:
    """Per-node arrays equal to the scalar give the scalar run bit for bit (dynamic with stick-slip, and steady)."""
    base = inclined_case(100.0 * FOOT, intervals=())
    base = replace(base, friction=FrictionSpec(dynamic=0.25, static=0.3), solver=replace(base.solver, duration=0.5))
    whole = replace(base, friction=replace(base.friction, intervals=(  # type: ignore[type-var]
        FrictionInterval(dynamic=0.25, static=0.3),)))
    a, b = simulate(base), simulate(whole)
    assert np.array_equal(a["hookload"], b["hookload"])
    assert np.array_equal(a.tension_profile, b.tension_profile)
    for operation in (Operation.TRIP_OUT, Operation.TRIP_IN):
        assert solve_steady(base, operation).hookload == solve_steady(whole, operation).hookload


# --- loader ----------------------------------------------------------------------------------------

_YAML = """\
well: {shape: l_shape, depth: "12000 ft", kickoff: "6000 ft", build_end: "7000 ft", hole_diameter: "8.5 in"}
string: [{pipe: {length: "11000 ft", od: "5 in", id: "4.276 in"}}]
solver: {element_length: "100 ft", dt: "2 ms", duration: "1 s"}
friction:
  dynamic: 0.25
  static_factor: 1.2
  intervals:
    - {to: "9500 ft", dynamic: 0.18, name: casing}
    - INTERVAL
"""


def test_loader_reads_intervals_with_units_and_inheritance() -> None:
    scenario = parse_scenario(_YAML.replace("INTERVAL", '{from: "2895.6 m", dynamic: 0.32, static: 0.38, name: open_hole}'))
    assert scenario.friction is not None
    casing, open_hole = scenario.friction.intervals
    assert (casing.start, casing.end, casing.dynamic, casing.name) == (0.0, pytest.approx(9500 * FOOT), 0.18, "casing")
    assert casing.static == pytest.approx(1.2 * 0.18, rel=1e-15)  # the default's static_factor × its μ_d
    assert open_hole.start == pytest.approx(9500 * FOOT) and open_hole.end == math.inf  # to TD
    assert (open_hole.dynamic, open_hole.static, open_hole.name) == (0.32, 0.38, "open_hole")
    # from omitted: where the interval before ends; a default given as static: its ratio
    text = _YAML.replace("static_factor: 1.2", "static: 0.3").replace("INTERVAL", "{dynamic: 0.4}")
    scenario = parse_scenario(text)
    assert scenario.friction is not None
    assert scenario.friction.intervals[1].start == pytest.approx(9500 * FOOT)
    assert scenario.friction.intervals[1].static == pytest.approx(0.4 * 0.3 / 0.25, rel=1e-15)


@pytest.mark.parametrize(
    ("interval", "message"),
    [
        ('{from: "9000 ft", dynamic: 0.3}', r'friction\.intervals\[1\]\.from: "9000 ft" overlaps the interval before'),
        ('{from: "9500 ft", to: "13000 ft", dynamic: 0.3}',
         r'friction\.intervals\[1\]\.to: "13000 ft" is deeper than well\.depth'),
        ('{from: "12000 ft", dynamic: 0.3}', r'friction\.intervals\[1\]\.from: "12000 ft" is not above well\.depth'),
        ('{from: "10000 ft", to: "9900 ft", dynamic: 0.3}', r"friction\.intervals\[1\]\.to: \"9900 ft\" must be deeper"),
        ('{from: "9500 lbf", dynamic: 0.3}', r'friction\.intervals\[1\]\.from: "9500 lbf" is a force, expected a length'),
        ("{dynamic: 1.6}", r"friction\.intervals\[1\]\.dynamic: 1\.6 is more than any friction coefficient"),
        ("{dynamic: -0.1}", r"friction\.intervals\[1\]\.dynamic: -0\.1 must not be negative"),
        ("{dynamic: 0.3, static: 0.2}", r"friction\.intervals\[1\]\.static: 0\.2 is less than friction\.intervals\[1\]\.dynamic"),
        ("{dynamic: 0.3, static: 1.7}", r"friction\.intervals\[1\]\.static: 1\.7 is more than any friction coefficient"),
        ("{dynamic: 1.3}", r"friction\.intervals\[1\]\.dynamic: 1\.3 makes the static friction 1\.56"),
        ("{dynamic: 0.3, static: 0.4, static_factor: 1.1}",
         r'friction\.intervals\[1\]\.static_factor: give "static" or "static_factor", not both'),
        ('{from: "9500 ft"}', r'friction\.intervals\[1\]: missing required key "dynamic"'),
        ("{dynamic: 0.3, mu: 1}", r"friction\.intervals\[1\]\.mu: unknown key; valid keys: dynamic, from, name"),
        ('{dynamic: 0.3, name: "open.hole"}', r"friction\.intervals\[1\]\.name: name 'open\.hole' must not"),
    ],
)
def test_loader_refuses_bad_intervals_in_one_line(interval: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=rf"^well\.yaml:9: {message}") as error:
        parse_scenario(_YAML.replace("INTERVAL", interval), source="well.yaml")
    assert "\n" not in str(error.value)


def test_loader_needs_a_static_factor_where_the_default_ratio_is_undefined() -> None:
    text = _YAML.replace("dynamic: 0.25\n  static_factor: 1.2", "dynamic: 0.0\n  static: 0.3").replace(
        "INTERVAL", "{dynamic: 0.3}")
    with pytest.raises(ScenarioError, match=r"^well\.yaml:8: friction\.intervals\[0\]: give \"static\""):
        parse_scenario(text, source="well.yaml")


def test_steady_summary_lists_the_intervals_in_the_output_units(tmp_path: Path) -> None:
    """`athena steady --units oilfield` on the cased/open-hole example: the summary's intervals carry their md
    range in ft (5,000 ft shoe as given, open hole to TD = null) and the factors as given."""
    out = tmp_path / "out"
    rc = steady_main([str(EXAMPLES / "drill_pipe_cased_open_hole.yaml"), "--out", str(out), "--units", "oilfield",
                      "--no-plots", "--friction", "0.32"])
    assert rc == 0
    intervals = json.loads((out / "steady_summary.json").read_text())["friction_intervals"]
    assert [i["name"] for i in intervals] == ["casing", "open_hole"]
    assert intervals[0]["from_ft"] == pytest.approx(0.0, abs=1e-9)
    assert intervals[0]["to_ft"] == pytest.approx(5000.0, rel=1e-12)
    assert intervals[1]["from_ft"] == pytest.approx(5000.0, rel=1e-12) and intervals[1]["to_ft"] is None
    assert [i["dynamic"] for i in intervals] == [0.18, 0.32]
