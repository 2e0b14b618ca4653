"""Building scenarios for the physics and CLI tests.

Scenarios are built from the SI dataclasses of :mod:`athena_ros.model.config`
(so the physics tests do not depend on the YAML loader), or loaded from the
example files in ``config/scenarios`` and varied with :func:`dataclasses.replace`.
Catalogue values are written as the spec writes them (ft, in, lb, ft/kft/klb)
through the exact constants of :mod:`athena_ros.model.si`.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from athena_ros.model import si
from athena_ros.model.config import (
    STEEL,
    BottomSpec,
    DampingSpec,
    FrictionSpec,
    InitialState,
    Probe,
    Profile,
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    SurfaceSpec,
    WellShape,
    WellSpec,
)
from athena_ros.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]


# --- running under pytest-xdist (scripts/test.sh: ``-n 2 --dist loadfile``) ----------------------------
#: The ROS domain ids domain_coordinator hands out (1 … 100), shared out between the xdist workers.
_DOMAINS = 100


def _worker_domains() -> None:
    """Give this xdist worker its own slice of domain_coordinator's domain ids.

    domain_coordinator reserves a domain across processes (a bound port) only while a test is inside
    its ``with domain_id()``; in a slice of its own a worker never meets the other worker's twins,
    even those still shutting down after their test has let go of the domain.  Outside xdist
    (one process) the selector is left as it is.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    if not worker.startswith("gw") or count < 2:
        return
    try:
        import domain_coordinator.impl as impl
    except ImportError:  # no ROS wheels: the ros tests fail on their own imports
        return
    span = _DOMAINS // count
    first = 1 + int(worker[2:]) % count * span

    class WorkerSelector:
        def __init__(self) -> None:
            self._value = 0

        def __call__(self) -> int:
            value = first + self._value % span
            self._value += 1
            return value

    impl.default_selector = WorkerSelector  # type: ignore[assignment]


_worker_domains()

#: The longest test files (their module fixtures start twin processes or record long runs), first: with
#: ``--dist loadfile`` xdist hands out files in collection order, and a long file collected last kept
#: one worker busy ~1.5 min after the other had finished (durations of a clean-clone run, 2026-12-25).
LONG_FILES = ("test_ros_stamped.py", "test_ros_calibration_live.py", "test_golden.py", "test_ros_moving.py",
              "test_geometry_follow.py", "test_ros_replay.py", "test_ros_forecast.py", "test_fuzz.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The :data:`LONG_FILES` first, in that order; the rest keep theirs (a stable sort)."""
    rank = {name: k for k, name in enumerate(LONG_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONG_FILES)))

SCENARIO_DIR = REPO / "config" / "scenarios"

FOOT = si.FOOT
INCH = si.INCH
LBF = si.POUND_FORCE
FT_LBF = si.POUND_FORCE * si.FOOT
FT_PER_MIN = si.FOOT / si.MINUTE
#: Revolutions per minute → rad/s: 2π rad per revolution, 60 s per minute.
RPM = 2.0 * math.pi / si.MINUTE
#: US gallon, m³ (231 in³ exactly); ppg is lb (mass) per US gallon.
US_GALLON = 231.0 * si.INCH**3
PPG = si.POUND_MASS / US_GALLON

#: The reference cable of model.md §1 and §7: 0.464 in, 0.321 lb/ft, 0.770 ft/kft/klb.
CABLE_DIAMETER = 0.464 * INCH
CABLE_WEIGHT = 0.321 * LBF / FOOT
CABLE_STRETCH = 0.770 * FOOT / (1000.0 * FOOT) / (1000.0 * LBF)


def cable(length: float, *, name: str | None = None) -> Section:
    """The reference cable (model.md §1) of ``length`` m."""
    return Section(
        kind=SectionKind.CABLE,
        name=name,
        length=length,
        od=CABLE_DIAMETER,
        weight_per_length=CABLE_WEIGHT,
        stretch=CABLE_STRETCH,
    )


def pipe(length: float, od: float, id: float, *, name: str | None = None) -> Section:
    """A plain steel pipe (model.md §7 steel) of ``length`` m, ``od``/``id`` m."""
    return Section(kind=SectionKind.PIPE, name=name, length=length, od=od, id=id, material=STEEL)


def tube(kind: SectionKind, length: float, od: float, id: float = 0.0, **fields: Any) -> Section:
    """A tool, jar, accelerator or fish section (``weight`` N for the whole item, etc. in ``fields``)."""
    return Section(kind=kind, length=length, od=od, id=id, **fields)


def steady_velocity(value: float, duration: float) -> Profile:
    """A constant velocity (m/s) from t = 0 on: a velocity step at t = 0."""
    return ((0.0, value), (duration, value))


def make_scenario(
    string: tuple[Section, ...],
    *,
    depth: float | None = None,
    hole_diameter: float = 8.5 * INCH,
    fluid_density: float = 0.0,
    shape: WellShape = WellShape.VERTICAL,
    well: dict[str, Any] | None = None,
    element_length: float = 50.0 * FOOT,
    dt: float = 1e-3,
    duration: float = 1.0,
    scheme: SchemeName = SchemeName.SIMPLE,
    output_interval: float | None = 5e-3,
    solver: dict[str, Any] | None = None,
    bottom: BottomSpec | None = None,
    surface: SurfaceSpec | None = None,
    friction: FrictionSpec | None = None,
    damping: DampingSpec | None = None,
    initial: InitialState = InitialState.REST,
    probes: tuple[tuple[str, float], ...] = (),
    name: str = "test",
) -> Scenario:
    """A :class:`Scenario` in SI; the hole is as deep as the string unless ``depth`` is given.

    ``well`` and ``solver`` hold extra :class:`WellSpec` / :class:`SolverSpec` fields.
    """
    length = sum(s.length for s in string)
    return Scenario(
        name=name,
        well=WellSpec(
            shape=shape,
            depth=depth if depth is not None else length,
            hole_diameter=hole_diameter,
            fluid_density=fluid_density,
            **(well or {}),
        ),
        string=string,
        solver=SolverSpec(
            element_length=element_length,
            dt=dt,
            duration=duration,
            scheme=scheme,
            output_interval=output_interval,
            **(solver or {}),
        ),
        bottom=bottom or BottomSpec(),
        surface=surface or SurfaceSpec(),
        friction=friction,
        damping=damping or DampingSpec(),
        initial=initial,
        probes=tuple(Probe(name=n, md=md) for n, md in probes),
    )


def with_solver(scenario: Scenario, **changes: Any) -> Scenario:
    """``scenario`` with some :class:`SolverSpec` fields replaced."""
    return replace(scenario, solver=replace(scenario.solver, **changes))


def example(stem: str) -> Scenario:
    """The example scenario ``config/scenarios/<stem>.yaml``."""
    return load_scenario(SCENARIO_DIR / f"{stem}.yaml")


def reference_case_1(
    *, scheme: SchemeName, element_length: float, dt: float, duration: float, **solver: Any
) -> Scenario:
    """model.md §7 case 1 (``cable_pickup_stuck_tool.yaml``) with its solver varied."""
    return with_solver(
        example("cable_pickup_stuck_tool"),
        scheme=scheme,
        element_length=element_length,
        dt=dt,
        duration=duration,
        output_interval=5e-3,
        **solver,
    )


def reference_case_2(*, scheme: SchemeName, element_length: float, dt: float, duration: float) -> Scenario:
    """model.md §7 case 2 (``bit_stick.yaml``) with its solver varied."""
    return with_solver(
        example("bit_stick"),
        scheme=scheme,
        element_length=element_length,
        dt=dt,
        duration=duration,
        output_interval=5e-3,
    )
