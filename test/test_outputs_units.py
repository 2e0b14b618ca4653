"""Units where engineers read them (docs/outputs.md "Units") and the demo's ROS domain.

* ``athena replay --units oilfield``: predictions.csv and the comparison CSV in lbf / ft·lbf (scenario.md's
  suffixes), the same numbers as the SI run converted; summary.json in lbf with a ``display`` block in klbf;
  the printed comparison line in klbf.
* ``athena simulate --units oilfield``: every summary extreme keeps its CSV unit and adds ``display``
  (klbf, ft·lbf, ft/min); the reference pickup's surface speed shows as −300 ft/min.
* ``athena steady --units oilfield``: ``hookload_klbf`` and ``axial_speed_ftpmin`` beside the CSV-unit keys.
* ``athena demo`` takes ROS_DOMAIN_ID when set, refuses a bad one in one line.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from athena_ros.cli import main as athena
from athena_ros.errors import InputError
from athena_ros.model import si
from athena_ros.ros import demo

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "test" / "data" / "bags"
PICKUP = DATA / "scenarios" / "cable_pickup.yaml"
REFERENCE = ROOT / "config" / "scenarios" / "cable_pickup_stuck_tool.yaml"
LBF = si.POUND_FORCE
FT_PER_MIN = si.FOOT / si.MINUTE


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    header = rows[0]
    numeric = [i for i, name in enumerate(header) if name != "jar_state"]
    return [header[i] for i in numeric], np.array([[float(r[i]) for i in numeric] for r in rows[1:]])


def test_replay_in_oilfield_units(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Same replay in SI and oilfield units: the CSV columns are renamed N → lbf, Nm → ftlbf and hold the SI
    values divided by 4.4482216152605 N/lbf (to the 6 significant digits each file writes); summary bias in lbf = SI bias / lbf,
    its display block in klbf = that / 1000; the printed line reads klbf."""
    common = ["--scenario", str(PICKUP), "--publish-rate", "100", "--no-plots"]
    assert athena(["replay", str(DATA / "cable_pickup"), "--out", str(tmp_path / "si"), *common]) == 0
    capsys.readouterr()
    assert athena(["replay", str(DATA / "cable_pickup"), "--out", str(tmp_path / "oil"), "--units", "oilfield",
                   *common]) == 0
    printed = capsys.readouterr().out
    head_si, si_values = _table(tmp_path / "si" / "predictions.csv")
    head_oil, oil_values = _table(tmp_path / "oil" / "predictions.csv")
    assert head_si == ["time_s", "downhole_tension_N", "downhole_torque_Nm", "hookload_N", "surface_torque_Nm",
                       "jar_force_N", "iterations", "converged"]
    assert head_oil == [h.replace("_Nm", "_ftlbf").replace("_N", "_lbf") for h in head_si]
    factor = np.array([1.0, LBF, LBF * si.FOOT, LBF, LBF * si.FOOT, LBF, 1.0, 1.0])
    np.testing.assert_allclose(oil_values * factor, si_values, rtol=1e-5, atol=1e-9)
    cmp_head, cmp_oil = _table(tmp_path / "oil" / "hookload_comparison.csv")
    _, cmp_si = _table(tmp_path / "si" / "hookload_comparison.csv")
    assert cmp_head == ["time_s", "measured_lbf", "predicted_lbf", "error_lbf"]
    np.testing.assert_allclose(cmp_oil[:, 1:3] * LBF, cmp_si[:, 1:3], rtol=1e-5)
    s_si = json.loads((tmp_path / "si" / "summary.json").read_text())["comparisons"][0]
    oil = json.loads((tmp_path / "oil" / "summary.json").read_text())
    s_oil = oil["comparisons"][0]
    assert oil["units"] == "oilfield" and s_si["unit"] == "N" and s_oil["unit"] == "lbf"
    assert s_oil["bias"] == pytest.approx(s_si["bias"] / LBF, rel=1e-12)
    assert s_oil["display"]["unit"] == "klbf" and s_oil["display"]["bias"] == pytest.approx(s_oil["bias"] / 1000)
    assert s_si["display"]["unit"] == "kN" and s_si["display"]["rms_error"] == pytest.approx(s_si["rms_error"] / 1000)
    assert s_oil["r_squared"] == s_si["r_squared"]
    assert f"bias {s_oil['display']['bias']:+.4g} klbf" in printed


def test_simulate_summary_offers_klbf_and_ft_per_min(tmp_path: Path) -> None:
    """The reference pickup at 300 ft/min: surface_speed extreme −300 ft/min in its display block (−5 ft/s in
    the CSV unit), hook load display = the lbf value / 1000, torque display in ft·lbf."""
    out = tmp_path / "oil"
    assert athena(["simulate", str(REFERENCE), "--out", str(out), "--units", "oilfield", "--no-plots", "--quiet"]) == 0
    extremes = json.loads((out / "summary.json").read_text())["extremes"]
    speed = extremes["surface_speed"]
    assert speed["unit"] == "ftps" and speed["min"] == pytest.approx(-5.0, rel=1e-9)
    assert speed["display"]["unit"] == "ft/min" and speed["display"]["min"] == pytest.approx(-300.0, rel=1e-9)
    hook = extremes["hookload"]
    assert hook["unit"] == "lbf" and hook["display"]["unit"] == "klbf"
    assert hook["display"]["max"] == pytest.approx(hook["max"] / 1000, rel=1e-12)
    assert extremes["surface_torque"]["display"]["unit"] == "ft·lbf"


def test_steady_summary_adds_display_keys(tmp_path: Path) -> None:
    out = tmp_path / "steady"
    assert athena(["steady", str(REFERENCE), "--out", str(out), "--units", "oilfield", "--no-plots"]) == 0
    trip_out = json.loads((out / "steady_summary.json").read_text())["operations"]["trip_out"]
    assert trip_out["hookload_klbf"] == pytest.approx(trip_out["hookload_lbf"] / 1000, rel=1e-12)
    assert trip_out["max_tension_klbf"] == pytest.approx(trip_out["max_tension_lbf"] / 1000, rel=1e-12)
    assert trip_out["axial_speed_ftpmin"] == pytest.approx(trip_out["axial_speed_ftps"] * 60, rel=1e-12)
    assert abs(trip_out["axial_speed_ftpmin"]) == pytest.approx(60.0, rel=1e-9)  # solve_steady's 60 ft/min
    assert "surface_torque_ftlbf" in trip_out and "surface_torque_kNm" not in trip_out


# --------------------------------------------------------------------------- the demo's domain


def test_the_demo_uses_ros_domain_id_when_set(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """ROS_DOMAIN_ID=57 → the demo runs in 57 (no free-domain search); --domain-id still wins; unset or empty
    → a free one."""
    chosen: list[int] = []

    def fake_run_demo(out: Path, scenario: Path, bag: Path, rate: float, domain_id: int, **_: Any) -> dict[str, Path]:
        chosen.append(domain_id)
        return {"bag": out / "bag", "plot": out / "plot.png", "log": out / "twin.log"}

    monkeypatch.setattr(demo, "run_demo", fake_run_demo)
    args = argparse.Namespace(scenario=None, bag=None, rate=1.0, out=str(tmp_path), domain_id=None)
    monkeypatch.setenv("ROS_DOMAIN_ID", "57")
    assert demo.run(args) == 0
    assert demo.run(argparse.Namespace(**{**vars(args), "domain_id": 12})) == 0
    monkeypatch.setenv("ROS_DOMAIN_ID", "")
    assert demo.run(args) == 0
    assert chosen[:2] == [57, 12] and chosen[2] != 57
    assert demo.environment_domain_id({}) is None


@pytest.mark.parametrize("value", ["abc", "-1", "233", "1.5"])
def test_a_bad_ros_domain_id_is_refused_in_one_line(value: str) -> None:
    with pytest.raises(InputError, match="ROS_DOMAIN_ID") as info:
        demo.environment_domain_id({"ROS_DOMAIN_ID": value})
    assert "\n" not in str(info.value) and "0 to 232" in str(info.value)
