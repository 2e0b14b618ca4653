"""Live calibration against a hook-load gain error (twin/calibration.py, issue 11).

A bag synthesised with known friction (athena_ros.synthetic: the trip of
config/bags/calibration_trip.yaml, S-shaped well, μ_d = 0.27, μ_s = 0.32) whose
"measured" hook load is g·predicted + 200 N + N(0, 50 N) and torque predicted +
30 N·m + N(0, 10 N·m), replayed (``athena replay``: the live core, the refit
inline) by a twin started at μ_d = 0.15 with calibration_window 20 s,
calibration_period 10 s and calibration_apply.

Analytic expectation: the closed-form sensor terms of the fit (the hook load's
gain and offset, the torque's offset) are the least-squares projection of the
residual off span{predicted, 1}; a measurement g·p + b + n then leaves n's
projection alone, whatever g and b: the estimate does not depend on the gain
(up to the noise level estimated from the readings, which a gain scales by its
smooth part only).  Fitting the offsets alone leaves (g − 1)·(p − p̄) in the
residual, which μ_d absorbs: the estimate is pulled up by a few % at g = 1.05.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from athena_ros.errors import InputError
from athena_ros.replay import replay_to_folder
from athena_ros.scenario import load_scenario
from athena_ros.synthetic import MeasurementModel, synthesize_bag
from athena_ros.twin import params
from athena_ros.twin.calibration import CalibrationSettings, sensor_terms

ROOT = Path(__file__).resolve().parents[1]
TRIP = ROOT / "config" / "bags" / "calibration_trip.yaml"
MU_D = 0.27
START = 0.15
GAINS = (1.02, 1.05)


def _measurement(gain: float) -> MeasurementModel:
    return MeasurementModel(gain_hookload=gain, offset_hookload=200.0, noise_hookload=50.0,
                            offset_torque=30.0, noise_torque=10.0, seed=11)


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[float, Path]:
    scenario = load_scenario(TRIP)
    assert scenario.friction is not None and scenario.friction.dynamic == MU_D
    folder = tmp_path_factory.mktemp("gain")
    return {g: synthesize_bag(scenario, folder / f"trip_gain_{g:g}", measurement=_measurement(g)) for g in GAINS}


def _estimates(bag: Path, tmp_path: Path, sensor: str) -> list[tuple[float, float, float]]:
    """(s of bag time, μ_d, σ) of each live estimate of a replay from μ_d = 0.15."""
    start = tmp_path / f"start_{sensor}.yaml"
    start.write_text(TRIP.read_text(encoding="utf-8").replace(f"dynamic: {MU_D}", f"dynamic: {START}"),
                     encoding="utf-8")
    scenario = load_scenario(start)
    settings = params.settings_from({"calibration_window": 20.0, "calibration_period": 10.0,
                                     "calibration_apply": True, "publish_rate": 20.0}, scenario)
    assert settings.calibration.sensor == "linear"  # the default
    settings = dataclasses.replace(settings, calibration=dataclasses.replace(settings.calibration, sensor=sensor))
    out = tmp_path / f"replay_{sensor}_{bag.name}"
    out.mkdir()
    result = replay_to_folder(bag, scenario, settings, out, scenario_name=scenario.name, plot=False)
    return [((e.stamp_ns - result.t0_ns) / 1e9, e.values[0], e.sigmas[0]) for e in result.estimates]


def test_gain_error_does_not_bias_the_live_estimate(bags: dict[float, Path], tmp_path: Path) -> None:
    """Gain 1.05: every estimate, from the first full window (20 s of bag time) to 60 s, within 2 % of 0.27
    with a finite σ; and the same estimates as at gain 1.02 (the sensor terms take the gain out)."""
    high = _estimates(bags[1.05], tmp_path, "linear")
    assert [t for t, _, _ in high] == pytest.approx([20.0, 30.0, 40.0, 50.0, 60.0])
    for t, mu, sigma in high:
        assert abs(mu - MU_D) < 0.02 * MU_D, (t, mu)
        assert 0.0 < sigma < 0.01 * MU_D, (t, sigma)
    low = _estimates(bags[1.02], tmp_path, "linear")
    assert [mu for _, mu, _ in low] == pytest.approx([mu for _, mu, _ in high], rel=2e-3)


def test_offset_only_fit_is_biased_by_the_gain(bags: dict[float, Path], tmp_path: Path) -> None:
    """The fit before the gain term (``sensor="offset"``) on the same gain-1.05 bag: the estimates are pulled up,
    on the mean by more than 2 % of 0.27 (the error the linear sensor removes), each of them upward."""
    offset = _estimates(bags[1.05], tmp_path, "offset")
    assert len(offset) == 5
    values = np.array([mu for _, mu, _ in offset])
    assert np.all(values > MU_D), values
    assert float(np.mean(values)) - MU_D > 0.02 * MU_D, values


def test_sensor_terms_closed_form() -> None:
    """measured = g·p + b exactly: (g, b) back for the hook load under ``linear``; the torque takes its mean
    offset only (its gain is trusted), and ``offset`` gives the hook load no gain."""
    p = np.linspace(5.0e5, 7.0e5, 50)
    m = 1.05 * p + 200.0
    assert sensor_terms("hookload", m, p, "linear") == pytest.approx((1.05, 200.0), rel=1e-6)
    assert sensor_terms("torque", m, p, "linear") == pytest.approx((1.0, float(np.mean(m - p))))
    assert sensor_terms("hookload", m, p, "offset") == pytest.approx((1.0, float(np.mean(m - p))))
    with pytest.raises(InputError, match="sensor"):
        CalibrationSettings(window=20.0, sensor="gain")
