#!/usr/bin/env python3
"""Working tension down at realistic winch speeds: ``python scripts/working_tension_down.py [--out PNG]``.

Runs the paper's cycle on ``config/scenarios/working_tension_s_well.yaml`` (pick up
100 ft, slack off 25, pick up to 100, slack off 6.25, pick up to 100, 10 s
pauses) at 30 and 60 ft/min on 100 ft elements and a 5 ms step, prints the tool
(cablehead) tension after the first pickup and after the cycle, and plots tool
tension and hook load against the cycle (docs/physics-notes.md, section 4; the
grey "unbounded runs" curve there came from the engine of commit 9438bde,
before stuck runs were cut at their transfer length).  About a minute.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from athena_ros.model import si
from athena_ros.scenario import load_scenario
from athena_ros.simulate import SimulationResult, simulate

REPO = Path(__file__).resolve().parents[1]
MOVES_FT = (-100.0, 25.0, -25.0, 6.25, -6.25)  # + = slack off (into the hole)
PAUSE = 10.0  # s


def cycle(speed_ft_per_min: float) -> tuple[SimulationResult, float, float, np.ndarray]:
    """Run the cycle at ``speed``; (result, time after the first pickup's pause, end time, position profile)."""
    speed = speed_ft_per_min * si.FOOT / si.MINUTE
    points = [(0.0, 0.0)]
    t, x = 0.0, 0.0
    marks = []
    for move in MOVES_FT:
        t += abs(move) * si.FOOT / speed
        x += move * si.FOOT
        points.append((t, x))
        t += PAUSE
        points.append((t, x))
        marks.append(t)
    scenario = load_scenario(REPO / "config" / "scenarios" / "working_tension_s_well.yaml")
    scenario = replace(
        scenario,
        surface=replace(scenario.surface, position=tuple(points), velocity=None),
        solver=replace(scenario.solver, element_length=100.0 * si.FOOT, dt=5e-3, duration=t, output_interval=0.1),
    )
    result = simulate(scenario)
    position = np.interp(result.time, [p[0] for p in points], [p[1] for p in points])
    return result, marks[0], marks[-1], position


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "img" / "working_tension_down.png")
    args = parser.parse_args()
    fig, ax = plt.subplots(3, 1, figsize=(9, 9.5), gridspec_kw={"height_ratios": [1, 2, 2]})
    for speed, color in ((60.0, "C0"), (30.0, "C1")):
        result, first, end, position = cycle(speed)
        t = result.time
        tool = result["cablehead.tension"]
        before = float(tool[np.argmin(np.abs(t - first))])
        after = float(tool[np.argmin(np.abs(t - end))])
        lbf = si.POUND_FORCE
        print(f"{speed:.0f} ft/min: tool tension {before / lbf:,.0f} lbf after the first pickup, "
              f"{after / lbf:,.0f} lbf after working ({100 * (after / before - 1):+.3f} %)")
        frac = t / t[-1]
        label = f"{speed:.0f} ft/min"
        ax[0].plot(frac, -position / si.FOOT, color=color, label=label)
        ax[1].plot(frac, tool / lbf, color=color, label=label)
        ax[2].plot(frac, result["hookload"] / lbf, color=color, label=label)
    for level, text in ((5500.0, "paper: after the first pickup"), (7150.0, "paper: after working")):
        ax[1].axhline(level, color="C3", lw=0.8, ls=":")
        ax[1].text(0.01, level + 50.0, f"{text} ({level:,.0f} lbf)", color="C3", fontsize=8)
    ax[0].set_ylabel("picked up, ft")
    ax[1].set_ylabel("tool (cablehead) tension, lbf")
    ax[1].set_ylim(5000, 8000)
    ax[2].set_ylabel("hook load, lbf")
    ax[2].set_xlabel("fraction of the cycle (up 100 ft, down 25, up, down 6.25, up; 10 s pauses)")
    ax[1].legend(fontsize=8, loc="lower right")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
