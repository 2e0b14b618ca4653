"""Draw a trip's dynamic hook load over the steady broomstick (README "Following a trip").

    .venv/bin/python scripts/plot_trip.py [--scenario config/scenarios/wireline_run_s_well.yaml]
                                          [--out docs/img/following_a_trip.png] [--units oilfield|si]

Runs ``athena simulate``'s :func:`~athena_ros.simulate.simulate` on the scenario (a run in and out),
and ``athena steady``'s :func:`~athena_ros.model.steady.broomstick` (trip-in and trip-out hook load
against bit depth at the scenario's dynamic friction factor) for the same string as long as the
deepest tool depth reached (the top section, the spooled one, lengthened: what is in the hole at
each depth is the string's lowest part, as the broomstick cuts it).  Plots the dynamic hook load
against the tool's MD (running in, pulling out, stopped) over the two steady curves, and prints,
per direction, the largest and the median deviation of the dynamic hook load from the steady curve
at the same depth while the winch runs at full speed.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros.model.steady import Operation, broomstick  # noqa: E402
from athena_ros.outdir import writing  # noqa: E402
from athena_ros.scenario import load_scenario  # noqa: E402
from athena_ros.simulate import simulate  # noqa: E402
from athena_ros.units import DISPLAY_UNITS, Quantity, UnitSystem  # noqa: E402

#: Bit depths of the steady curves.
POINTS = 80
#: Share of the largest winch speed above which a sample counts as "at full speed" (not a ramp or stop).
FULL_SPEED = 0.99


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "config" / "scenarios" / "wireline_run_s_well.yaml"))
    parser.add_argument("--out", default=str(ROOT / "docs" / "img" / "following_a_trip.png"))
    parser.add_argument("--units", choices=("oilfield", "si"), default="oilfield")
    args = parser.parse_args(argv)
    units = UnitSystem(args.units)
    scenario = load_scenario(args.scenario)
    result = simulate(scenario)
    tool = np.asarray(result["tool_md"], dtype=float)
    hook = np.asarray(result["hookload"], dtype=float)
    speed = np.asarray(result.surface_velocity, dtype=float)
    mu = scenario.friction.dynamic if scenario.friction is not None else 0.0

    deepest = float(tool.max())
    top, rest = scenario.string[0], scenario.string[1:]
    long_string = (replace(top, length=deepest - sum(s.length for s in rest)), *rest)
    steady_scenario = replace(scenario, string=long_string, probes=())
    depths = np.linspace(float(tool.min()), deepest, POINTS)
    broom = broomstick(steady_scenario, frictions=(mu,), bit_depths=depths,
                       operations=(Operation.TRIP_IN, Operation.TRIP_OUT))
    trip_in, trip_out = broom.curve(Operation.TRIP_IN, mu), broom.curve(Operation.TRIP_OUT, mu)

    full = np.abs(speed) >= FULL_SPEED * float(np.max(np.abs(speed)))
    for name, mask, curve in (("trip in", full & (speed > 0), trip_in), ("trip out", full & (speed < 0), trip_out)):
        steady_here = np.interp(tool[mask], depths, curve)
        deviation = np.abs(hook[mask] / steady_here - 1.0)
        print(f"{name}: {mask.sum()} samples at full speed, hook load within {100 * deviation.max():.2f} % "
              f"(median {100 * np.median(deviation):.2f} %) of athena steady's curve (friction {mu:g})")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    force = DISPLAY_UNITS[units][Quantity.FORCE]
    length = DISPLAY_UNITS[units][Quantity.LENGTH]
    fig, ax = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    ax.plot(trip_in * force.factor, depths * length.factor, color="darkgreen", lw=1.3, ls="--", zorder=3,
            label=f"athena steady: trip in (μ = {mu:g})")
    ax.plot(trip_out * force.factor, depths * length.factor, color="saddlebrown", lw=1.3, ls="--", zorder=3,
            label=f"athena steady: trip out (μ = {mu:g})")
    for mask, colour, label in ((speed > 0, "tab:green", "dynamic: running in"),
                                (speed < 0, "tab:orange", "dynamic: pulling out"),
                                (speed == 0, "0.3", "dynamic: stopped at a station")):
        ax.plot(hook[mask] * force.factor, tool[mask] * length.factor, ".", ms=2.0, color=colour, alpha=0.5,
                label=label, zorder=2)
    ax.invert_yaxis()
    ax.set_xlabel(f"hook load ({force.label})")
    ax.set_ylabel(f"tool MD ({length.label})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="upper right", markerscale=4)
    ax.set_title(f"{scenario.name}:\nthe dynamic hook load over the steady broomstick", fontsize="medium")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with writing(out):
        fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
