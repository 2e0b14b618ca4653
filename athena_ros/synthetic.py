"""Synthetic rig recordings with a known answer: a bag whose "measured" hook load and torque are the twin's own.

``athena calibrate`` and the deviation alarm are tested (test/test_calibrate.py,
test/test_residuals.py) and shown (README "Calibrating friction") on bags made
here.  A bag is what a rig recorder would have captured while the scenario's
surface motion was run (``surface/winch/velocity`` and
``surface/top_drive/speed`` every ``interval``), with a "measured"
``surface/hookload`` and ``surface/torque`` at the same stamps:

    measured = gain · predicted + offset + noise,   noise ~ N(0, σ²) (seeded)

where *predicted* is the twin core's own model state at that stamp when the
same inputs drive it (:class:`~athena_ros.twin.core.TwinCore`, as
``athena replay`` and the live node run it: inputs held from their stamp).  So a
replay of the bag with the scenario's friction leaves exactly the measurement
model's error as residual, and a calibration that starts elsewhere has a known
answer.  Unlike scripts/make_test_bags.py (which samples ``athena simulate``'s
output, whose inputs are the profiles themselves, linear between samples) the
model is compared with itself, whatever the mesh does during a trip (a fixed mesh
sliding, or the string paying out).

``friction_change`` switches the well's friction at a given time
(:meth:`~athena_ros.model.engine.Engine.set_friction`): a bag on which the twin
with the scenario's friction must raise its deviation alarm.

The motion comes from the scenario's ``surface.motion.velocity`` (or none) and
``surface.rotation.rpm`` profiles, sampled at the stamps.  Stamps start at
:data:`EPOCH_NS` (2024-01-01T00:00:00Z) and lie on the model's step grid.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from athena_ros import bag as bags
from athena_ros.errors import InputError
from athena_ros.model.config import FrictionSpec, Scenario
from athena_ros.model.timeline import profile_value
from athena_ros.run import NS
from athena_ros.twin import topics
from athena_ros.twin.core import InputKind, TwinCore, TwinSettings

#: 2024-01-01T00:00:00Z in ns since the Unix epoch (the committed bags' epoch, scripts/make_test_bags.py).
EPOCH_NS = 1_704_067_200 * NS


@dataclass(frozen=True, kw_only=True)
class MeasurementModel:
    """measured = gain · predicted + offset + N(0, noise²), per signal (SI: N, N·m), seeded."""

    gain_hookload: float = 1.0
    offset_hookload: float = 0.0
    noise_hookload: float = 0.0
    gain_torque: float = 1.0
    offset_torque: float = 0.0
    noise_torque: float = 0.0
    seed: int = 0

    def describe(self) -> str:
        return (f"hook load {self.gain_hookload:g}·predicted + {self.offset_hookload:g} N + N(0, "
                f"{self.noise_hookload:g} N); torque {self.gain_torque:g}·predicted + {self.offset_torque:g} N*m + "
                f"N(0, {self.noise_torque:g} N*m); seed {self.seed}")


@dataclass(frozen=True)
class FrictionChange:
    """From ``at`` (s since the bag's start) on, the well's friction is ``friction``."""

    at: float
    friction: FrictionSpec


def synthesize_bag(
    scenario: Scenario,
    out: str | os.PathLike[str],
    *,
    measurement: MeasurementModel,
    interval: float | None = None,
    friction_change: FrictionChange | None = None,
    epoch_ns: int = EPOCH_NS,
) -> Path:
    """Write the bag (module docstring) to ``out`` (a new directory) and return its path.

    ``interval``: time between inputs (default the scenario's ``solver.output_interval``), a whole
    number of model steps.  The bag spans the scenario's ``solver.duration``.
    """
    solver = scenario.solver
    surface = scenario.surface
    if surface.position is not None:
        raise InputError("synthesize_bag: the scenario's surface motion must be a velocity profile (or none)")
    dt_ns = max(1, round(solver.dt * NS))
    every = max(1, round((interval or solver.output_interval or solver.dt) * NS / dt_ns))
    step_ns = every * dt_ns
    count = int(round(solver.duration * NS)) // step_ns + 1
    core = TwinCore(scenario, TwinSettings(dt=solver.dt, publish_interval=step_ns / NS))
    rng = np.random.default_rng(measurement.seed)
    axial = surface.velocity is not None
    rotating = surface.rotary_speed is not None
    rows: list[tuple[int, float, float, float, float]] = []
    changed = friction_change is None
    core.start(epoch_ns)
    for k in range(count):
        stamp = epoch_ns + k * step_ns
        t = k * step_ns / NS
        core.advance_to(stamp, skip=False)
        if not changed and friction_change is not None and t >= friction_change.at:
            core.engine.set_friction(friction_change.friction)
            changed = True
        snapshot = core.snapshot
        hookload, torque = float(snapshot.hookload), float(snapshot.surface_torque)
        velocity = profile_value(surface.velocity, t) if axial else 0.0
        rotary = profile_value(surface.rotary_speed, t) if rotating else 0.0
        if axial:
            core.receive(InputKind.WINCH_VELOCITY, velocity, stamp)
        if rotating:
            core.receive(InputKind.TOP_DRIVE_SPEED, rotary, stamp)
        rows.append((stamp, velocity, rotary, hookload, torque))
        core.pop_samples()
        core.pop_alarms()
    predicted_h = np.array([r[3] for r in rows])
    predicted_t = np.array([r[4] for r in rows])
    m = measurement
    measured_h = m.gain_hookload * predicted_h + m.offset_hookload + rng.normal(0.0, m.noise_hookload, count)
    measured_t = m.gain_torque * predicted_t + m.offset_torque + rng.normal(0.0, m.noise_torque, count)
    path = Path(out)
    custom = {"made_by": "athena_ros.synthetic.synthesize_bag", "scenario": scenario.name,
              "measurement_model": m.describe(),
              "friction": _friction_text(scenario.friction)
              + ("" if friction_change is None else
                 f"; from t = {friction_change.at:g} s: {_friction_text(friction_change.friction)}")}
    chosen = ([topics.WINCH_VELOCITY] if axial else []) + ([topics.TOP_DRIVE_SPEED] if rotating else [])
    chosen += [topics.HOOKLOAD_MEASURED, topics.TORQUE_MEASURED]
    with bags.BagWriter(path, flush_interval=float("inf"), custom_data=custom) as bag:
        bag.add_topics(chosen)
        for (stamp, velocity, rotary, _, _), h, q in zip(rows, measured_h.tolist(), measured_t.tolist(), strict=True):
            if axial:
                bag.write(topics.WINCH_VELOCITY.bag_name, stamp, bags.float64(velocity))
            if rotating:
                bag.write(topics.TOP_DRIVE_SPEED.bag_name, stamp, bags.float64(rotary))
            bag.write(topics.HOOKLOAD_MEASURED.bag_name, stamp, bags.float64(h))
            bag.write(topics.TORQUE_MEASURED.bag_name, stamp, bags.float64(q))
    return path


def _friction_text(friction: FrictionSpec | None) -> str:
    if friction is None:
        return "none"
    return f"mu_d {friction.dynamic:g}" + ("" if friction.static is None else f", mu_s {friction.static:g}")
