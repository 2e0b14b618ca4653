"""``athena bench`` runs and reports finite numbers (tiny sizes; no timing is asserted, ever)."""

from __future__ import annotations

import json
import math

import pytest

from athena_ros import bench


def _numbers(value: object) -> list[float]:
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return [float(value)]
    return []


def test_bench_json_runs_every_case_with_finite_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--elements", "10,20", "--steps", "3", "--repeats", "1", "--ivp-elements", "10",
            "--memory-hours", "1e-5", "--quick", "--json"]
    assert bench.main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    rows = report["rows"]
    assert {(r["case"], r["arithmetic"]) for r in rows} == {
        (case, arithmetic) for case in bench.CASES for arithmetic in ("exact", "fast")
    }
    assert {int(r["elements"]) for r in rows} == {10, 20}
    assert set(report["solve_ivp"]) >= {"engine_error", "solve_ivp_error", "solve_ivp_wall_per_s"}
    values = _numbers(report)
    assert values and all(math.isfinite(v) for v in values)
