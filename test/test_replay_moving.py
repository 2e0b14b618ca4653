"""A run-in replayed (issue 10, "Live: a bag of a run-in replayed through the node gives the same tool
depth and hook load as athena simulate of the same motion"): ``athena simulate``'s ``run/`` bag of a
wireline run-in fed through ``athena replay`` (the twin core in bag time) gives the simulation's tool
depth (``downhole/md``) and hook load at every sample, and its ``string/md`` whenever nodes entered.
The same through the live node over DDS: test_ros_moving.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from athena_ros import bag as bags
from athena_ros.cli import main as athena
from athena_ros.replay import replay_bag
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate
from athena_ros.twin import topics
from athena_ros.twin.core import NS, TwinSettings
from athena_ros.twin.messages import write_simulation_bag

#: 300 m of cable and a tool in a 1,000 m hole, run in at 1 m/s for 5 s (5 m paid out: with 2 m
#: elements, nodes enter at the surface).  The start is a velocity step: its compression wave,
#: (w/g)·C·V ≈ 1.7 kN, stays below the 2.7 kN hanging load (no slack cable).
RUN_IN = """\
name: Short wireline run-in
well: {shape: vertical, depth: "1000 m", hole_diameter: "6 in"}
string:
  - cable: {name: cable, length: "300 m", diameter: "0.464 in", weight: "0.321 lb/ft",
            stretch: "0.770 ft/kft/klb"}
  - tool: {name: tool, length: "3 m", od: "3.5 in", id: "1.5 in", weight: "300 lb"}
surface:
  motion:
    velocity: [["0 s", "1 m/s"], ["5 s", "1 m/s"]]
solver: {element_length: "2 m", dt: "1 ms", duration: "5 s", output_interval: "10 ms"}
"""


def write_run_in(directory: Path) -> Path:
    path = directory / "run_in.yaml"
    path.write_text(RUN_IN)
    return path


def test_replay_of_a_simulated_run_in_gives_its_tool_depth_and_hook_load(tmp_path: Path) -> None:
    """Every sample: tool MD within 1e-6 of its travel and hook load within 1 N (2e-4 of its range), same
    stamps, the tool 5 m deeper at the end; string/md in the output bag at the start and once per
    topology version after it, each the length of the profiles that follow it.

    Not bit-equal: simulate commands the profile's integral V·t as the surface position, the twin
    sums V·dt (5,000 roundings, ~1e-13 m apart by the end), and the surface hold, a spring of
    HOLD_FACTOR × the stiffest element (2.9e12 N/m with 2 m elements), reads those last bits as
    0.06–0.9 N of hook load at some samples; the state itself agrees (the other samples are bit-equal)."""
    scenario_file = write_run_in(tmp_path)
    result = simulate(load_scenario(scenario_file))
    run = write_simulation_bag(result, tmp_path / "run")
    out = tmp_path / "replayed"
    replayed = replay_bag(run, load_scenario(scenario_file, live=True), TwinSettings(dt=1e-3, publish_interval=0.01),
                          output_bag=out)
    samples = replayed.samples
    assert replayed.problem is None and len(samples) == result.time.size
    t = np.array([(s.stamp_ns - samples[0].stamp_ns) / NS for s in samples])
    np.testing.assert_allclose(t, result.time, atol=1e-9)
    tool = np.array([s.tool_md for s in samples])
    hook = np.array([s.hookload for s in samples])
    travel = float(np.ptp(result["tool_md"]))
    assert travel == pytest.approx(5.0, abs=0.3)  # 5 m paid out, ± the tool's swing on the start-up wave
    assert np.max(np.abs(tool - result["tool_md"])) <= 1e-6 * travel
    assert np.max(np.abs(hook - result["hookload"])) <= 1.0 <= 2e-4 * float(np.ptp(result["hookload"]))
    np.testing.assert_allclose([s.length_in_hole for s in samples], result["length_in_hole"], atol=1e-9)
    versions = [int(v) for v in result.topology_version]
    assert [s.topology_version for s in samples] == versions
    messages = bags.read_bag(out)
    md_sizes = [len(m.value.data) for m in messages if m.topic == topics.STRING_MD.bag_name]
    assert len(md_sizes) == 1 + len(set(versions) - {versions[0]})
    current = None
    for m in messages:
        if m.topic == topics.STRING_MD.bag_name:
            current = len(m.value.data)
        elif m.topic == topics.STRING_TENSION.bag_name:
            assert len(m.value.data) == current
    replayed_md = [m.value.data for m in messages if m.topic == topics.DOWNHOLE_MD.bag_name]
    assert replayed_md == tool.tolist()


def test_athena_replay_cli_of_the_run_in(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``athena replay run/`` (the bag records its scenario, no --scenario): exit 0, its output bag's
    downhole/md is the simulation's tool depth within 1e-6 of the travel."""
    scenario_file = write_run_in(tmp_path)
    sim = tmp_path / "sim"
    assert athena(["simulate", str(scenario_file), "--out", str(sim), "--no-plots"]) == 0
    out = tmp_path / "out"
    assert athena(["replay", str(sim / "run"), "--out", str(out), "--no-plots", "--dt", "0.001",
                   "--publish-rate", "100"]) == 0
    capsys.readouterr()
    simulated = [m.value.data for m in bags.read_bag(sim / "run") if m.topic == topics.DOWNHOLE_MD.bag_name]
    replayed = [m.value.data for m in bags.read_bag(out / "replay") if m.topic == topics.DOWNHOLE_MD.bag_name]
    assert len(replayed) == len(simulated)
    travel = max(simulated) - min(simulated)
    assert max(abs(a - b) for a, b in zip(replayed, simulated, strict=True)) <= 1e-6 * travel
