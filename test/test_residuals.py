"""Measured vs predicted (athena_ros/twin/residuals.py): residuals, statistics, the deviation alarm.

Bags from athena_ros.synthetic on the trip of config/bags/calibration_trip.yaml
(μ_d 0.27, μ_s 0.32): the "measured" signals are the twin's own prediction plus
an offset and noise (hook load 200 N, σ 50 N; torque 30 N·m, σ 10 N·m, no gain
error here: a gain error is a real disagreement the alarm should report).  One
bag keeps the friction, one changes it at 30 s (μ_d 0.35, μ_s 0.415): the
twin at the scenario's friction must stay quiet on the first and raise
``DEVIATION`` after 30 s on the second.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from athena_ros import bag as bags
from athena_ros.errors import InputError
from athena_ros.replay import replay_bag, replay_to_folder
from athena_ros.run import NS
from athena_ros.scenario import load_scenario
from athena_ros.synthetic import FrictionChange, MeasurementModel, synthesize_bag
from athena_ros.twin import params
from athena_ros.twin.core import InputKind, TwinCore, TwinSettings
from athena_ros.twin.residuals import ALARM_PREFIX, ResidualSettings, ResidualTracker

ROOT = Path(__file__).resolve().parents[1]
TRIP = ROOT / "config" / "bags" / "calibration_trip.yaml"
MEASUREMENT = MeasurementModel(offset_hookload=200.0, noise_hookload=50.0, offset_torque=30.0, noise_torque=10.0,
                               seed=5)
CHANGE_AT = 30.0
_KINDS = {"/surface/winch/velocity": InputKind.WINCH_VELOCITY, "/surface/top_drive/speed": InputKind.TOP_DRIVE_SPEED,
          "/surface/hookload": InputKind.HOOKLOAD, "/surface/torque": InputKind.TORQUE}


@pytest.fixture(scope="session")
def bags_made(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    scenario = load_scenario(TRIP)
    assert scenario.friction is not None
    root = tmp_path_factory.mktemp("residuals")
    changed = dataclasses.replace(scenario.friction, dynamic=0.35, static=0.35 * 32 / 27)
    return {
        "steady": synthesize_bag(scenario, root / "steady", measurement=MEASUREMENT),
        "changed": synthesize_bag(scenario, root / "changed", measurement=MEASUREMENT,
                                  friction_change=FrictionChange(CHANGE_AT, changed)),
    }


def _settings() -> TwinSettings:
    scenario = load_scenario(TRIP)
    return TwinSettings(dt=scenario.solver.dt, publish_interval=0.05)


# --------------------------------------------------------------------------- the tracker


def test_measurement_waits_for_the_model_state() -> None:
    """A reading is compared with the first model state at or after its stamp, not before."""
    tracker = ResidualTracker()
    tracker.measurement("hookload", 1000.0, 10 * NS)
    tracker.state(9 * NS, hookload=900.0, torque=0.0)
    assert tracker.pop() == []
    tracker.state(10 * NS, hookload=990.0, torque=0.0)
    (r,) = tracker.pop()
    assert (r.stamp_ns, r.signal, r.measured, r.predicted, r.value) == (10 * NS, "hookload", 1000.0, 990.0, 10.0)
    assert r.topic == "surface/hookload/residual"
    stats = tracker.stats["hookload"]
    assert (stats.count, stats.mean, stats.rms, stats.max_abs) == (1, 10.0, 10.0, 10.0)


def test_statistics_are_count_mean_rms_max() -> None:
    """Residuals 3, −4, 5 N: mean 4/3, RMS √(50/3), max |r| 5."""
    tracker = ResidualTracker()
    for k, r in enumerate((3.0, -4.0, 5.0)):
        tracker.measurement("torque", 100.0 + r, k * NS)
        tracker.state(k * NS, hookload=0.0, torque=100.0)
    s = tracker.stats["torque"]
    assert s.count == 3 and s.mean == pytest.approx(4 / 3) and s.rms == pytest.approx(np.sqrt(50 / 3))
    assert s.max_abs == 5.0
    assert tracker.summary()["torque_Nm"] == {"count": 3, "mean": s.mean, "rms": s.rms, "max_abs": 5.0}
    assert tracker.summary()["hookload_N"]["mean"] is None  # no readings: null in JSON, not NaN


@pytest.mark.parametrize(("hold", "raised_at"), [(0.5, 1.5), (3.0, 6.6)])
def test_deviation_alarm_needs_the_hold_time(hold: float, raised_at: float) -> None:
    """Readings at 10 Hz, |r| = 2·threshold from t = 1 s to 8 s but for one reading at 3.5 s.

    hold 0.5 s: raised at 1.5 s, before the break.  hold 3 s: the break ends the first spell
    (2.4 s long), so the alarm waits for the second: raised at 3.6 + 3 = 6.6 s.  Either clears
    ``hold`` after the last reading above the threshold (8 s + hold).
    """
    tracker = ResidualTracker(ResidualSettings(threshold_hookload=1000.0, hold=hold))
    changes = []
    for k in range(130):
        t = k / 10
        over = 1.0 <= t < 8.0 and k != 35
        stamp = round(t * NS)
        tracker.measurement("hookload", 2000.0 if over else 100.0, stamp)
        tracker.state(stamp, hookload=0.0, torque=0.0)
        changes += [(c.active, c.stamp_ns / NS) for c in tracker.pop_alarms()]
    assert changes == [(True, pytest.approx(raised_at)), (False, pytest.approx(8.0 + hold))]
    assert tracker.active == {"hookload": False, "torque": False}


def test_residual_settings_refuse_nonsense() -> None:
    with pytest.raises(InputError, match="threshold_torque"):
        ResidualSettings(threshold_torque=0.0)
    with pytest.raises(InputError, match="hold"):
        ResidualSettings(hold=float("nan"))


def test_parameters_set_the_residual_settings() -> None:
    """The node's residual_threshold_hookload / _torque / residual_hold reach TwinSettings.residuals."""
    scenario = load_scenario(TRIP)
    values = {"residual_threshold_hookload": 5000.0, "residual_threshold_torque": 250.0, "residual_hold": 0.5}
    settings = params.settings_from(values, scenario)
    assert settings.residuals == ResidualSettings(threshold_hookload=5000.0, threshold_torque=250.0, hold=0.5)
    defaults = params.settings_from({}, scenario).residuals
    assert defaults == ResidualSettings()
    with pytest.raises(InputError, match="residual_hold"):
        params.settings_from({"residual_hold": -1.0}, scenario)


# --------------------------------------------------------------------------- on bags


def _deviations(alarms: list, t0_ns: int) -> list[tuple[str, bool, float]]:
    return [(a.code, a.raised, (a.stamp_ns - t0_ns) / NS) for a in alarms if a.code.startswith(ALARM_PREFIX)]


def test_no_deviation_alarm_when_the_friction_is_the_models(bags_made: dict[str, Path]) -> None:
    """Steady friction: the residual is the measurement error (offset and noise), and no DEVIATION."""
    result = replay_bag(bags_made["steady"], load_scenario(TRIP), _settings())
    assert _deviations(result.alarms, result.t0_ns) == []
    hook, torque = result.residuals["hookload_N"], result.residuals["torque_Nm"]
    assert hook["count"] == torque["count"] == 1201
    assert hook["mean"] == pytest.approx(200.0, abs=5.0) and torque["mean"] == pytest.approx(30.0, abs=1.0)
    assert hook["rms"] == pytest.approx(np.hypot(200.0, 50.0), rel=0.02)
    assert hook["max_abs"] < 200.0 + 5 * 50.0 and torque["max_abs"] < 30.0 + 5 * 10.0


def test_deviation_alarm_fires_when_the_friction_changes(bags_made: dict[str, Path]) -> None:
    """μ_d 0.27 → 0.35 at 30 s: DEVIATION raised after 30 s + hold (the run-in drags more), never before."""
    result = replay_bag(bags_made["changed"], load_scenario(TRIP), _settings())
    raised = [(code, t) for code, up, t in _deviations(result.alarms, result.t0_ns) if up]
    assert raised, "no deviation alarm"
    assert {code for code, _ in raised} == {ALARM_PREFIX + "surface/hookload", ALARM_PREFIX + "surface/torque"}
    assert all(CHANGE_AT + 2.0 <= t < 60.0 for _, t in raised), raised
    lines = [a.line for a in result.alarms if a.code.startswith(ALARM_PREFIX) and a.raised]
    assert all("residual_threshold_" in line for line in lines)


def test_residual_statistics_equal_between_replay_and_twin_core(bags_made: dict[str, Path], tmp_path: Path) -> None:
    """``athena replay``'s summary.json residuals = those of a TwinCore fed the bag as the live node feeds it
    (each message stamped on arrival, the model advanced input_delay = 50 ms behind the clock); the output
    bag holds one residual message per reading."""
    bag = bags_made["changed"]
    scenario = load_scenario(TRIP)
    settings = _settings()
    out = tmp_path / "replay"
    out.mkdir()
    replay_to_folder(bag, scenario, settings, out, scenario_name=scenario.name, plot=False)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))["residuals"]

    messages = bags.read_bag(bag)
    core = TwinCore(scenario, settings)
    delay = round(0.05 * NS)
    core.start(messages[0].timestamp_ns)
    for m in messages:
        core.advance_to(m.timestamp_ns - delay)
        assert core.receive(_KINDS[m.topic], float(m.value.data), m.timestamp_ns) is None
    core.advance_to(messages[-1].timestamp_ns)
    live = core.residuals.summary()
    assert summary["hookload_N"] == live["hookload_N"] and summary["torque_Nm"] == live["torque_Nm"]
    assert live["hookload_N"]["count"] == 1201
    diagnostic = {e.name: e for e in core.diagnostics(core.model_stamp_ns)}["athena_twin: residuals"]
    assert diagnostic.values["hookload_count"] == "1201"
    assert float(diagnostic.values["torque_rms_Nm"]) == pytest.approx(live["torque_Nm"]["rms"], rel=1e-5)
    recorded = bags.read_bag(out / "replay", topics=["/surface/hookload/residual", "/surface/torque/residual"])
    assert len(recorded) == 2 * 1201


# --------------------------------------------------------------------------- over real DDS


@pytest.mark.ros
def test_node_publishes_residuals_and_raises_the_deviation_alarm(tmp_path: Path) -> None:
    """The live node (a real process, its own DDS domain) on the cable pickup well: a cable carries no
    torque, so surface/torque/predicted is 0 and a measured surface torque of 2 kN·m must come back as
    residuals of exactly +2 kN·m on surface/torque/residual, their statistics in /diagnostics, and
    (threshold 500 N·m, hold 0.2 s) the DEVIATION alarm on ``alarms``.  (The hook load is compared the
    same way; its prediction moves with the string, so the exact case is the torque.)  Waits on
    conditions with deadlines, never fixed sleeps."""
    from domain_coordinator import domain_id

    from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_values
    from athena_ros.twin import topics

    startup = 60.0
    measured = 2000.0
    scenario = ROOT / "test" / "data" / "bags" / "scenarios" / "cable_pickup.yaml"
    params_file = tmp_path / "params.yaml"
    params_file.write_text(
        "athena_twin:\n  ros__parameters:\n"
        f"    scenario: {scenario}\n    dt: 0.001\n    publish_rate: 50.0\n    record: false\n"
        "    residual_threshold_torque: 500.0\n    residual_hold: 0.2\n", encoding="utf-8")
    with domain_id() as free, TwinProcess(int(free), {}, params_file=params_file, log=tmp_path / "twin.log") as twin, \
            RosPeer(int(free)) as peer:
        residuals = peer.subscribe(topics.TORQUE_RESIDUAL)
        predicted = peer.subscribe(topics.TORQUE_PREDICTED)
        alarms = peer.subscribe(topics.ALARMS)
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)
        peer.wait_for_subscribers([topics.TORQUE_MEASURED], startup)
        peer.wait_until(lambda: len(predicted) > 0, startup, "surface/torque/predicted")

        def counted() -> tuple[int, float]:
            for _, msg in reversed(diagnostics):
                values = diagnostic_values(msg, "athena_twin: residuals")
                if values is not None and values["torque_count"] != "0":
                    return int(values["torque_count"]), float(values["torque_mean_Nm"])
            return 0, 0.0

        peer.wait_until(lambda: len(residuals) >= 20 and counted()[0] >= 20 and any(
            "ALARM DEVIATION surface/torque" in m.data for _, m in alarms), 30.0,
            "residuals, their statistics and the deviation alarm",
            every=lambda: peer.publish_float(topics.TORQUE_MEASURED, measured), period=0.05)
        assert twin.running, twin.output()
        assert all(float(m.data) == 0.0 for _, m in predicted)
        assert [float(m.data) for _, m in residuals] == [measured] * len(residuals)
        assert counted()[1] == pytest.approx(measured, rel=1e-9)
        line = next(m.data for _, m in alarms if "ALARM DEVIATION surface/torque" in m.data)
        assert "residual_threshold_torque" in line and "+2000 N*m" in line
