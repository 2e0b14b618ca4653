#!/usr/bin/env python3
"""Make the committed bags from their scenarios: ``python scripts/make_test_bags.py [--check] [--only NAME ...]``.

Each bag is what a rig recorder would have captured while the scenario's
surface motion was run: the motion inputs (``surface/winch/velocity``,
``surface/top_drive/speed``) at every output sample of the scenario, and a
"measured" hook load or surface torque made from ``athena simulate`` of the
same scenario with a known gain error, offset and seeded noise (so replay
comparisons have a known answer).  Stamps start at a fixed epoch time
(2024-01-01T00:00:00Z), as a recording on a rig would; everything is
deterministic, so re-running the script reproduces the bags' messages.

* ``test/data/bags/cable_pickup/``        (scenarios/cable_pickup.yaml, 2.5 s)
* ``test/data/bags/topdrive_bit_stick/``  (scenarios/topdrive_bit_stick.yaml, 3 s)
* ``config/bags/demo_surface_motion/``    (config/bags/demo_wireline_jarring.yaml, 90 s: run in, land, jar)

``--check`` rebuilds into a temporary directory and fails if any message differs.  ``--only NAME``
(the folder's name, e.g. ``demo_surface_motion``; repeatable) makes or checks just those bags: the
"measured" signals come from the current engine, so regenerating every bag after a model change
rewrites the others too (regenerate a bag on purpose, in a commit that says why).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros import bag as bags  # noqa: E402
from athena_ros.scenario import load_scenario  # noqa: E402
from athena_ros.simulate import simulate  # noqa: E402
from athena_ros.twin import topics  # noqa: E402

#: 2024-01-01T00:00:00Z in ns since the Unix epoch.
EPOCH_NS = 1_704_067_200 * bags.NS


@dataclass(frozen=True)
class BagRecipe:
    """A bag: where, from which scenario, and the synthetic measurement error model."""

    out: str
    scenario: str
    gain: float  # measured = gain * simulated + offset + noise
    offset_hookload: float  # N
    offset_torque: float  # N*m
    noise_hookload: float  # N, standard deviation
    noise_torque: float  # N*m, standard deviation
    seed: int
    chunk_size: int


RECIPES = (
    BagRecipe("test/data/bags/cable_pickup", "test/data/bags/scenarios/cable_pickup.yaml",
              1.02, 200.0, 0.0, 50.0, 0.0, 1, 16 * 1024),
    BagRecipe("test/data/bags/topdrive_bit_stick", "test/data/bags/scenarios/topdrive_bit_stick.yaml",
              1.0, 0.0, 30.0, 0.0, 10.0, 2, 16 * 1024),
    BagRecipe("config/bags/demo_surface_motion", "config/bags/demo_wireline_jarring.yaml",
              1.0, 0.0, 0.0, 150.0, 0.0, 3, 64 * 1024),
)


def make_bag(recipe: BagRecipe, root: Path) -> Path:
    scenario = load_scenario(ROOT / recipe.scenario)
    result = simulate(scenario)
    rng = np.random.default_rng(recipe.seed)
    stamps = EPOCH_NS + np.rint(result.time * bags.NS).astype(np.int64)
    out = root / recipe.out
    if out.exists():
        shutil.rmtree(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    axial = scenario.surface.velocity is not None or scenario.surface.position is not None
    rotating = scenario.surface.rotary_speed is not None
    measure_hookload = recipe.noise_hookload > 0 or recipe.offset_hookload != 0
    measure_torque = recipe.noise_torque > 0 or recipe.offset_torque != 0
    hookload = recipe.gain * result["hookload"] + recipe.offset_hookload
    hookload = hookload + rng.normal(0.0, recipe.noise_hookload, hookload.size) if recipe.noise_hookload else hookload
    torque = recipe.gain * result["surface_torque"] + recipe.offset_torque
    torque = torque + rng.normal(0.0, recipe.noise_torque, torque.size) if recipe.noise_torque else torque
    custom = {"scenario": recipe.scenario, "made_by": "scripts/make_test_bags.py",
              "measurement_model": f"gain {recipe.gain}, offsets {recipe.offset_hookload} N / "
                                   f"{recipe.offset_torque} N*m, noise sd {recipe.noise_hookload} N / "
                                   f"{recipe.noise_torque} N*m, seed {recipe.seed}"}
    with bags.BagWriter(out, flush_interval=float("inf"), chunk_size=recipe.chunk_size, custom_data=custom) as bag:
        chosen = ([topics.WINCH_VELOCITY] if axial else []) + ([topics.TOP_DRIVE_SPEED] if rotating else [])
        chosen += ([topics.HOOKLOAD_MEASURED] if measure_hookload else [])
        chosen += ([topics.TORQUE_MEASURED] if measure_torque else [])
        bag.add_topics(chosen)
        for k, stamp in enumerate(stamps.tolist()):
            if axial:
                bag.write(topics.WINCH_VELOCITY.bag_name, stamp, bags.float64(result.surface_velocity[k]))
            if rotating:
                bag.write(topics.TOP_DRIVE_SPEED.bag_name, stamp, bags.float64(result.surface_rotary_speed[k]))
            if measure_hookload:
                bag.write(topics.HOOKLOAD_MEASURED.bag_name, stamp, bags.float64(hookload[k]))
            if measure_torque:
                bag.write(topics.TORQUE_MEASURED.bag_name, stamp, bags.float64(torque[k]))
    return out


def _same(a: Path, b: Path) -> bool:
    ma, mb = bags.read_bag(a, decode=False), bags.read_bag(b, decode=False)
    return [(m.topic, m.timestamp_ns, m.data) for m in ma] == [(m.topic, m.timestamp_ns, m.data) for m in mb]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="verify the committed bags instead of writing them")
    parser.add_argument("--only", action="append", metavar="NAME", help="only this bag (folder name; repeatable)")
    args = parser.parse_args(argv)
    recipes = RECIPES
    if args.only:
        known = {Path(r.out).name: r for r in RECIPES}
        unknown = [name for name in args.only if name not in known]
        if unknown:
            print(f"unknown bag {', '.join(unknown)}: one of {', '.join(known)}", file=sys.stderr)
            return 2
        recipes = tuple(known[name] for name in args.only)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            bad = [r.out for r in recipes if not _same(make_bag(r, Path(tmp)), ROOT / r.out)]
        if bad:
            print(f"out of date: {', '.join(bad)} (run scripts/make_test_bags.py)", file=sys.stderr)
            return 1
        print("all bags up to date")
        return 0
    for recipe in recipes:
        path = make_bag(recipe, ROOT)
        count = len(bags.read_bag(path, decode=False))
        print(f"wrote {path.relative_to(ROOT)} ({count} messages)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
