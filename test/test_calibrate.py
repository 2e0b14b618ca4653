"""``athena calibrate`` (athena_ros/calibrate.py): friction fitted to a bag with a known answer.

The bag (athena_ros.synthetic, made once per session): the trip of
config/bags/calibration_trip.yaml in its S-shaped well with μ_d = 0.27,
μ_s = 0.32, its "measured" hook load and torque the twin's own prediction with
the committed bags' measurement errors (scripts/make_test_bags.py): hook load
gain 1.02, offset 200 N, noise σ 50 N (as cable_pickup), torque offset 30 N·m,
noise σ 10 N·m (as topdrive_bit_stick).  The model is compared with itself at
known friction, so the answer does not depend on how the mesh follows the trip.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from athena_ros.calibrate import calibrate, main, read_problem
from athena_ros.scenario import load_scenario
from athena_ros.synthetic import MeasurementModel, synthesize_bag

ROOT = Path(__file__).resolve().parents[1]
TRIP = ROOT / "config" / "bags" / "calibration_trip.yaml"
MU_D, MU_S = 0.27, 0.32
#: The committed bags' measurement errors (module docstring).
MEASUREMENT = MeasurementModel(gain_hookload=1.02, offset_hookload=200.0, noise_hookload=50.0,
                               offset_torque=30.0, noise_torque=10.0, seed=11)


@pytest.fixture(scope="session")
def trip_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scenario = load_scenario(TRIP)
    assert scenario.friction is not None
    assert scenario.friction.dynamic == MU_D and scenario.friction.static == pytest.approx(MU_S, abs=1e-12)
    return synthesize_bag(scenario, tmp_path_factory.mktemp("calibration") / "trip", measurement=MEASUREMENT)


def _start_scenario(tmp_path: Path, dynamic: float = 0.15) -> Path:
    """The trip scenario with μ_d = ``dynamic`` (μ_s follows by its static_factor)."""
    text = TRIP.read_text(encoding="utf-8").replace(f"dynamic: {MU_D}", f"dynamic: {dynamic}")
    path = tmp_path / "start.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_calibrate_recovers_dynamic_friction(trip_bag: Path, tmp_path: Path) -> None:
    """From μ_d = 0.15 the fit finds 0.27 within 2 %, its 1-σ covers the truth, and the outputs are complete."""
    start = _start_scenario(tmp_path)
    out = tmp_path / "cal"
    assert main([str(trip_bag), "--scenario", str(start), "--fit", "friction.dynamic", "--sensor", "linear",
                 "--out", str(out)]) == 0
    report = json.loads((out / "calibration.json").read_text(encoding="utf-8"))
    fitted = report["fitted"]["friction.dynamic"]
    assert fitted["initial"] == 0.15
    assert abs(fitted["value"] - MU_D) < 0.02 * MU_D
    assert 0 < fitted["sigma"] < 0.01 * MU_D
    assert abs(fitted["value"] - MU_D) <= fitted["sigma"], (fitted, "1-sigma does not cover the truth")
    # the residual is the measurement noise once the friction is right (σ 50 N, 10 N·m), far from it before
    signals = report["signals"]
    assert signals["hookload_N"]["rms_after"] == pytest.approx(50.0, rel=0.1)
    assert signals["torque_Nm"]["rms_after"] == pytest.approx(10.0, rel=0.1)
    assert signals["hookload_N"]["rms_before"] > 100 * signals["hookload_N"]["rms_after"]
    assert report["rms_after"] < 0.01 * report["rms_before"]
    # the sensor terms: the hook load's gain error and both offsets are found as well
    assert signals["hookload_N"]["sensor_gain_after"] == pytest.approx(1.02, abs=2e-4)
    assert signals["torque_Nm"]["sensor_offset_after"] == pytest.approx(30.0, abs=2.0)
    # calibrated.yaml: the scenario with the fitted value, loads back, comments and units kept
    calibrated_text = (out / "calibrated.yaml").read_text(encoding="utf-8")
    assert "# A short trip in an S-shaped well" in calibrated_text and '"9000 ft"' in calibrated_text
    calibrated = load_scenario(out / "calibrated.yaml")
    assert calibrated.friction is not None
    assert calibrated.friction.dynamic == pytest.approx(fitted["value"], rel=1e-7)
    assert calibrated.friction.static == pytest.approx(fitted["value"] * 32 / 27, rel=1e-7)  # static_factor kept
    assert (out / "calibration.png").stat().st_size > 10_000


def test_jacobian_columns_go_through_the_mapper(trip_bag: Path) -> None:
    """``calibrate(..., mapper=...)``: the Jacobian's columns are computed by the given map-like callable
    (athena calibrate --scheduler hands them to a cluster); μ_d and μ_s together over a window (the stop
    and the first rotation, 15-30 s), fitted as μ_d and μ_s/μ_d so that μ_s ≥ μ_d holds throughout."""
    scenario = load_scenario(TRIP)
    names = ("friction.dynamic", "friction.static")
    problem = read_problem(trip_bag, scenario, names, mode="static_factor", window=(15.0, 30.0), sensor="linear")
    assert problem.readings.values["torque"].size == 301
    calls: list[int] = []

    def recording_map(function, points):  # type: ignore[no-untyped-def]
        points = list(points)
        calls.append(len(points))
        return [function(p) for p in points]

    fit = calibrate(problem, mapper=recording_map, max_evaluations=12)
    assert calls and all(n == len(names) for n in calls)
    # started at the truth (μ_d 0.27, μ_s 0.32): stays there (the gain is fitted), σ finite and positive
    assert fit.value[0] == pytest.approx(MU_D, abs=max(3 * fit.sigma[0], 1e-4))
    assert fit.value[1] == pytest.approx(MU_S, abs=max(3 * fit.sigma[1], 1e-3))
    assert fit.value[1] >= fit.value[0]
    assert np.all(np.isfinite(fit.sigma)) and np.all(fit.sigma > 0)
    assert fit.covariance.shape == (2, 2) and fit.covariance[0, 0] == pytest.approx(fit.sigma[0] ** 2)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--fit", "friction.dynamc"], "did you mean 'friction.dynamic'"),
        (["--fit", "friction.static,friction.static_factor"], "not both"),
        (["--fit", "friction.dynamic", "--window", "5:2"], "--window"),
        (["--fit", "friction.dynamic", "--window", "abc"], "--window"),
        (["--fit", "friction.dynamic", "--window", "70:80"], "no surface/hookload or surface/torque readings"),
        (["--fit", "friction.dynamic", "--noise-torque", "-1"], "torque noise"),
        (["--fit", "friction.dynamic", "--max-evaluations", "1"], "--max-evaluations"),
    ],
)
def test_cli_bad_input(trip_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str],
                       needle: str) -> None:
    """Bad input: one line naming it, exit 2, no output folder."""
    out = tmp_path / "out"
    try:
        code = main([str(trip_bag), "--scenario", str(TRIP), "--out", str(out), *args])
    except SystemExit as stop:  # argparse's own checks (cliutil.OneLineParser: one line, exit 2)
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_cli_bad_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A missing bag, a file that is no bag, a scenario without friction: one line each, exit 2."""
    frictionless = tmp_path / "frictionless.yaml"
    text = TRIP.read_text(encoding="utf-8")
    frictionless.write_text(text[: text.index("friction:")] + text[text.index("initial:"):], encoding="utf-8")
    cases = [
        ([str(tmp_path / "none"), "--scenario", str(TRIP)], "no such file or directory"),
        ([str(TRIP), "--scenario", str(TRIP)], "not an MCAP file"),
        ([str(tmp_path), "--scenario", str(frictionless)], "no friction block"),
    ]
    for args, needle in cases:
        code = main([*args, "--fit", "friction.dynamic", "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert code == 2, err
        assert needle in err and err.count("\n") == 1, err


def test_athena_lists_calibrate(capsys: pytest.CaptureFixture[str]) -> None:
    """``athena calibrate`` is a verb of the athena command (cli.py) and passes its arguments through."""
    from athena_ros.cli import main as athena

    with pytest.raises(SystemExit) as stop:
        athena(["calibrate", "-h"])
    assert stop.value.code == 0
    assert "--fit" in capsys.readouterr().out


def test_live_estimate_converges_within_a_minute(trip_bag: Path, tmp_path: Path) -> None:
    """Live calibration (twin/calibration.py) in ``athena replay``: the twin starts at μ_d = 0.15 on the
    trip bag (truth 0.27); with calibration_window 20 s, calibration_period 10 s and calibration_apply,
    every estimate from the first full window (20 s of bag time) on is within 2 % of 0.27 (the live fit takes
    the hook load's gain and offset and the torque's offset: test_calibration_gain.py), each is applied
    (a CALIBRATION line on alarms), and friction/estimate is in the output bag."""
    from athena_ros import bag as bags
    from athena_ros.replay import replay_to_folder
    from athena_ros.twin import params

    scenario = load_scenario(_start_scenario(tmp_path))
    values = {"calibration_window": 20.0, "calibration_period": 10.0, "calibration_apply": True,
              "publish_rate": 20.0}
    settings = params.settings_from(values, scenario)
    out = tmp_path / "replay"
    out.mkdir()
    result = replay_to_folder(trip_bag, scenario, settings, out, scenario_name=scenario.name, plot=False)
    times = [(e.stamp_ns - result.t0_ns) / 1e9 for e in result.estimates]
    assert times == pytest.approx([20.0, 30.0, 40.0, 50.0, 60.0])
    for e in result.estimates:
        assert e.names == ("friction.dynamic",)
        assert abs(e.values[0] - MU_D) < 0.02 * MU_D, e
        assert 0 < e.sigmas[0] < 0.01
    applied = [a.line for a in result.alarms if a.code == "CALIBRATION"]
    assert len(applied) == len(result.estimates)
    assert applied[0].startswith("ALARM CALIBRATION: friction.dynamic set to 0.27") and "(was 0.15;" in applied[0]
    recorded = bags.read_bag(out / "replay", topics=["/friction/estimate"])
    assert len(recorded) == 5
    first = recorded[0].value
    assert [d.label for d in first.layout.dim] == ["friction.dynamic", "value,sigma"]
    assert list(first.data) == pytest.approx(result.estimates[0].data)
    alarm_lines = [m.value.data for m in bags.read_bag(out / "replay", topics=["/alarms"])]
    assert any(line.startswith("ALARM CALIBRATION") for line in alarm_lines)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["friction_estimates"][-1]["values"][0] == pytest.approx(result.estimates[-1].values[0])


def test_calibration_parameters() -> None:
    """calibration_window / _period / _apply reach TwinSettings.calibration; off by default; ranges refused."""
    from athena_ros.errors import InputError
    from athena_ros.twin import params
    from athena_ros.twin.calibration import CalibrationSettings

    scenario = load_scenario(TRIP)
    assert params.settings_from({}, scenario).calibration == CalibrationSettings()
    assert not CalibrationSettings().enabled
    got = params.settings_from({"calibration_window": 30.0, "calibration_period": 5.0, "calibration_apply": True},
                               scenario).calibration
    assert got == CalibrationSettings(window=30.0, period=5.0, apply=True) and got.enabled
    with pytest.raises(InputError, match="calibration_period"):
        params.settings_from({"calibration_period": 0.0}, scenario)
    with pytest.raises(InputError, match="calibration_apply"):
        params.settings_from({"calibration_apply": "yes"}, scenario)


def test_live_refit_runs_in_a_background_thread(trip_bag: Path, tmp_path: Path) -> None:
    """As in the live node: the refit runs beside the stepping (a thread), the estimate is taken at a later
    advance, and the model's friction is left alone without calibration_apply."""
    from athena_ros import bag as bags
    from athena_ros.run import NS
    from athena_ros.twin.calibration import CalibrationSettings
    from athena_ros.twin.core import InputKind, TwinCore, TwinSettings

    scenario = load_scenario(_start_scenario(tmp_path))
    settings = TwinSettings(dt=scenario.solver.dt, calibration=CalibrationSettings(window=20.0, period=10.0))
    core = TwinCore(scenario, settings)
    calibrator = core.calibrator
    assert calibrator is not None and calibrator.background
    kinds = {"/surface/winch/velocity": InputKind.WINCH_VELOCITY, "/surface/top_drive/speed": InputKind.TOP_DRIVE_SPEED,
             "/surface/hookload": InputKind.HOOKLOAD, "/surface/torque": InputKind.TORQUE}
    messages = bags.read_bag(trip_bag)
    t0 = messages[0].timestamp_ns
    core.start(t0)
    estimates = []
    for m in messages:
        if m.timestamp_ns > t0 + 25 * NS:
            break
        core.advance_to(m.timestamp_ns)
        core.receive(kinds[m.topic], float(m.value.data), m.timestamp_ns)
        estimates += core.pop_estimates()
    calibrator.wait(timeout=300.0)
    core.advance_to(t0 + 25 * NS + 5 * 10**6)
    estimates += core.pop_estimates()
    assert len(estimates) == 1
    (estimate,) = estimates
    assert estimate.stamp_ns == t0 + 20 * NS
    assert abs(estimate.values[0] - MU_D) < 0.02 * MU_D
    assert core.engine.mu_dynamic[0] == 0.15  # not applied
    status = {e.name: e for e in core.diagnostics(core.model_stamp_ns)}["athena_twin: calibration"]
    assert status.values["estimates"] == "1"
    assert float(status.values["friction.dynamic"]) == pytest.approx(estimate.values[0], rel=1e-5)
