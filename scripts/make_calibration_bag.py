#!/usr/bin/env python3
"""Make the bundled calibration bag: ``python scripts/make_calibration_bag.py [--check]``.

``config/bags/calibration_trip/``: the trip of ``config/bags/calibration_trip.yaml``
(S-shaped well, μ_d 0.27, μ_s 0.32, 60 s) as a rig recorder would have captured
it, made by :func:`athena_ros.synthetic.synthesize_bag`: the motion inputs every
50 ms, and a "measured" hook load and torque that are the twin's own prediction
with the committed bags' measurement errors (scripts/make_test_bags.py): hook
load gain 1.02, offset 200 N, noise σ 50 N; torque offset 30 N·m, noise σ 10 N·m;
seed 11.  README "Calibrating friction" calibrates it back from μ_d = 0.15
(docs/img/calibration.png).  The tests make their own copy (test/test_calibrate.py)
with the engine they run, so a later engine change does not make them stale.

``--check`` rebuilds into a temporary directory and fails if any message differs
(it does after an intended physics change: regenerate then).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros import bag as bags  # noqa: E402
from athena_ros.scenario import load_scenario  # noqa: E402
from athena_ros.synthetic import MeasurementModel, synthesize_bag  # noqa: E402

SCENARIO = ROOT / "config" / "bags" / "calibration_trip.yaml"
OUT = ROOT / "config" / "bags" / "calibration_trip"
MEASUREMENT = MeasurementModel(gain_hookload=1.02, offset_hookload=200.0, noise_hookload=50.0,
                               offset_torque=30.0, noise_torque=10.0, seed=11)


def make(out: Path) -> Path:
    if out.exists():
        shutil.rmtree(out)
    return synthesize_bag(load_scenario(SCENARIO), out, measurement=MEASUREMENT)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="verify the bundled bag instead of writing it")
    args = parser.parse_args(argv)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            fresh = make(Path(tmp) / "calibration_trip")
            same = ([(m.topic, m.timestamp_ns, m.data) for m in bags.read_bag(fresh, decode=False)]
                    == [(m.topic, m.timestamp_ns, m.data) for m in bags.read_bag(OUT, decode=False)])
        print("up to date" if same else f"out of date: {OUT.relative_to(ROOT)} (run scripts/make_calibration_bag.py)")
        return 0 if same else 1
    path = make(OUT)
    print(f"wrote {path.relative_to(ROOT)} ({len(bags.read_bag(path, decode=False))} messages)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
