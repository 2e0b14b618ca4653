"""Golden outputs (issue 9 "Same answers"): every example scenario, the model.md §7 reference cases
and the mode-coverage cases of ``scripts/make_golden.py`` reproduce their stored outputs.

Each channel of :class:`~athena_ros.simulate.SimulationResult` (all samples),
the decimated tension and torque profiles, the events and the step statistics
must match ``test/data/golden/<case>.npz`` to 1e-9 of the signal's range over
the run (strings and event kinds exactly).  A change meant to change results
regenerates the files (``python scripts/make_golden.py``) in a commit that says why.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from athena_ros.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]


def _load_golden_module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_golden", ROOT / "scripts" / "make_golden.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_golden"] = module
    spec.loader.exec_module(module)
    return module


golden = _load_golden_module()
CASES = golden.golden_cases()


def test_every_case_has_a_golden_file_and_no_file_is_orphaned() -> None:
    stored = {p.stem for p in golden.GOLDEN_DIR.glob("*.npz")}
    assert stored == set(CASES)


def test_golden_files_stay_small() -> None:
    total = sum(p.stat().st_size for p in golden.GOLDEN_DIR.glob("*.npz"))
    assert total < 5 * 1024 * 1024


def test_compare_catches_a_deviation_above_the_tolerance() -> None:
    """The comparison itself: 2e-9 of the range fails, 0.5e-9 passes, a changed event kind fails."""
    base = {"ch:x": np.array([0.0, 10.0, 5.0]), "event_kind": np.array(["a"])}
    assert golden.compare(base, {"ch:x": np.array([0.0, 10.0, 5.0 + 5e-9]), "event_kind": np.array(["a"])}) == []
    assert golden.compare(base, {"ch:x": np.array([0.0, 10.0, 5.0 + 2e-8]), "event_kind": np.array(["a"])})
    assert golden.compare(base, {"ch:x": np.array([0.0, 10.0, 5.0]), "event_kind": np.array(["b"])})


@pytest.mark.parametrize("case", list(CASES))
def test_case_reproduces_its_golden_output(case: str) -> None:
    with np.load(golden.GOLDEN_DIR / f"{case}.npz") as stored:
        expected = dict(stored)
    problems = golden.compare(expected, golden.record(simulate(CASES[case]())))
    assert not problems, "\n".join(problems)
