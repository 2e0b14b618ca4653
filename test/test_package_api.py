"""The package's documented Python entry points (README "From Python", ``athena_ros/__init__.py``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_snippet_gives_the_functions() -> None:
    """``from athena_ros import load_scenario, simulate`` in a fresh interpreter: both are the functions (not the
    ``athena_ros.simulate`` module the import system binds over the name), and the README's pickup runs: the
    surface step of reference case 1, (w/g)·V·C ≈ 570 lbf, is there after the first sample."""
    code = (
        "from athena_ros import load_scenario, simulate\n"
        "import athena_ros.simulate as again\n"
        "assert callable(simulate) and simulate.__name__ == 'simulate', simulate\n"
        "from athena_ros import simulate as same\n"
        "assert same is simulate\n"
        "r = simulate(load_scenario('config/scenarios/cable_pickup_stuck_tool.yaml'))\n"
        "from athena_ros.model import si\n"
        "i = int((r.time >= 0.5).argmax())\n"
        "step = (r['surface.tension'][i] - r['surface.tension'][0]) / si.POUND_FORCE\n"
        "print(round(step))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert abs(int(done.stdout.strip()) - 570) <= 0.03 * 570
