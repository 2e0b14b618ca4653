"""Output folders of simulate, steady and replay (issue 8 "Outputs"; athena_ros/outdir.py).

Every bad ``--out`` is one line and exit 2: a file, below a file, a place that
cannot be written (``/proc``, for root too), a symbolic link, a folder with
the user's own files, a write that fails (a file-size limit: a real
``EFBIG`` from the kernel, for root too; and ``ENOSPC`` injected into the
CSV writer).  A run writes into a staging folder beside the target and moves
it into place only when complete: a failed or interrupted run leaves the
target absent or exactly as it was and nothing beside it; a successful one
replaces an older output whole (never mixing files).  Names with matplotlib
math (``$x^$``, an unbalanced ``$``) plot as text.  The tension and torque
plots show the surface motion that drives the run, and every probe its own
line style and marker.
"""

from __future__ import annotations

import csv
import hashlib
import importlib
import json
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from athena_ros import outdir
from athena_ros.cli import main as athena
from athena_ros.scenario import load_scenario
from athena_ros.units import OUTPUT_UNITS, Quantity, UnitSystem

ATHENA = Path(sys.executable).with_name("athena")
BAGS = Path(__file__).parent / "data" / "bags"

#: A small pickup (0.5 s) whose names hold matplotlib math: balanced, unbalanced, escaped, leading underscore.
SCENARIO = """\
name: "{name}"
well:
  shape: vertical
  depth: "2000 ft"
  hole_diameter: "6 in"
string:
  - cable: {{name: "$cab^le", length: "1000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}}
  - tool: {{name: "_tool$", length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}}
bottom:
  condition: free
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["0.1 s", "-300 ft/min"], ["{duration} s", "-300 ft/min"]]
solver:
  element_length: "50 ft"
  dt: "1 ms"
  duration: "{duration} s"
probes:
  - {{name: 'mid$\\', md: "500 ft"}}
"""
MATH_NAME = "$x^$ pickup $ with \\\\$ and $\\\\alpha_{{"


def scenario_file(tmp_path: Path, *, name: str = MATH_NAME, duration: float = 0.5) -> Path:
    path = tmp_path / "pickup.yaml"
    path.write_text(SCENARIO.format(name=name, duration=duration))
    return path


def one_line_error(capsys: pytest.CaptureFixture[str], *fragments: str) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    return err


def tree(root: Path) -> dict[str, str]:
    """Every entry below ``root`` (links not followed) → sha256 of a file, ``->target`` of a link, ``/`` of a folder."""
    out: dict[str, str] = {}
    for folder, dirs, files in os.walk(root, followlinks=False):
        for name in dirs + files:
            path = Path(folder, name)
            key = str(path.relative_to(root))
            if path.is_symlink():
                out[key] = "->" + os.readlink(path)
            elif path.is_dir():
                out[key] = "/"
            else:
                out[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def no_leftovers(target: Path) -> None:
    assert outdir.leftovers(target) == [], outdir.leftovers(target)


def simulate_args(scenario: Path, out: Path, *more: str) -> list[str]:
    return ["simulate", str(scenario), "--out", str(out), "--quiet", *more]


def steady_args(scenario: Path, out: Path, *more: str) -> list[str]:
    return ["steady", str(scenario), "--out", str(out), *more]


def replay_args(_: Path, out: Path, *more: str) -> list[str]:
    return ["replay", str(BAGS / "cable_pickup"), "--scenario", str(BAGS / "scenarios" / "cable_pickup.yaml"),
            "--out", str(out), *more]


COMMANDS: list[Any] = [
    pytest.param(simulate_args, "timeseries.csv", id="simulate"),
    pytest.param(steady_args, "steady.csv", id="steady"),
    pytest.param(replay_args, "predictions.csv", id="replay"),
]


# --------------------------------------------------------------------------- bad --out


@pytest.mark.parametrize(("args", "main_file"), COMMANDS)
def test_out_onto_or_below_a_file_is_one_line_exit_2(
    args: Callable[..., list[str]], main_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = scenario_file(tmp_path)
    a_file = tmp_path / "notes.txt"
    a_file.write_text("my notes\n")
    assert athena(args(scenario, a_file)) == 2
    one_line_error(capsys, str(a_file), "is a file, not a folder")
    assert athena(args(scenario, a_file / "below" / "out")) == 2
    one_line_error(capsys, str(a_file), "is a file, not a folder")
    assert a_file.read_text() == "my notes\n"
    no_leftovers(a_file)


@pytest.mark.parametrize("place", ["/proc/athena-no-such-folder/out", "/proc/self/athena-out", "/sys/athena-out"])
@pytest.mark.parametrize(("args", "main_file"), COMMANDS)
def test_out_where_nothing_can_be_created_is_one_line_exit_2(
    args: Callable[..., list[str]], main_file: str, place: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """/proc and /sys refuse new folders to every user, root included (chmod would not stop root)."""
    assert athena(args(scenario_file(tmp_path), Path(place))) == 2
    one_line_error(capsys, place, "cannot be created")
    assert not os.path.lexists(place)


@pytest.mark.parametrize(("args", "main_file"), COMMANDS)
def test_out_that_is_a_symbolic_link_is_refused_and_its_target_untouched(
    args: Callable[..., list[str]], main_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    real = tmp_path / "real"
    real.mkdir()
    (real / "precious.txt").write_text("keep\n")
    link = tmp_path / "latest"
    link.symlink_to(real)
    assert athena(args(scenario_file(tmp_path), link)) == 2
    one_line_error(capsys, str(link), "symbolic link")
    assert tree(real) == {"precious.txt": hashlib.sha256(b"keep\n").hexdigest()}
    assert link.is_symlink()


def test_folder_with_the_users_files_is_never_replaced(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--out`` a folder holding files athena did not write (say the home folder): refused, nothing deleted."""
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("years of work\n")
    (home / "summary.json").write_text("{}\n")  # an athena name among them does not make it athena's
    before = tree(home)
    assert athena(simulate_args(scenario_file(tmp_path), home)) == 2
    one_line_error(capsys, str(home), "thesis.tex", "athena did not write")
    assert tree(home) == before
    no_leftovers(home)


# --------------------------------------------------------------------------- failed writes


def _file_size_limit(limit: int) -> Callable[[], None]:
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # stays ignored across exec: writes fail with EFBIG

    return apply


@pytest.mark.parametrize(("args", "main_file"), COMMANDS)
def test_a_write_that_fails_leaves_the_old_output_exactly_as_it_was(
    args: Callable[..., list[str]], main_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The kernel refuses every file beyond 4 KiB (RLIMIT_FSIZE: EFBIG, as a full disk refuses, for root too):
    exit 2, one line naming the file in the target and the reason; the previous run's output unchanged,
    nothing left beside it.  (The in-process run first also warms numba's cache, so the child writes no cache.)"""
    scenario = scenario_file(tmp_path)
    out = tmp_path / "out"
    assert athena(args(scenario, out)) == 0
    capsys.readouterr()
    before = tree(out)
    assert main_file in before
    done = subprocess.run([str(ATHENA), *args(scenario, out)], capture_output=True, text=True, timeout=600,
                          preexec_fn=_file_size_limit(4096), check=False)
    assert done.returncode == 2, done.stderr
    message = done.stderr.strip()
    assert "\n" not in message and "Traceback" not in message, message
    assert "File too large" in message and str(out) in message, message
    assert tree(out) == before
    no_leftovers(out)


def test_full_disk_while_writing_the_csv_names_the_file_and_leaves_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """ENOSPC from the CSV writer (as a full disk raises it, without a file name): one line naming
    timeseries.csv in the target and "No space left on device"; no target, no staging folder."""
    import errno

    import athena_ros.output

    class FullDisk:
        def __init__(self, *_: object) -> None: ...

        def writerow(self, _: object) -> None:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(athena_ros.output.csv, "writer", FullDisk)
    out = tmp_path / "out"
    assert athena(simulate_args(scenario_file(tmp_path), out, "--no-plots")) == 2
    one_line_error(capsys, str(out / "timeseries.csv"), "No space left on device")
    assert not os.path.lexists(out)
    no_leftovers(out)


def test_interrupted_run_leaves_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C during the run: exit 130, no target and no staging folder."""
    simulate_module = importlib.import_module("athena_ros.simulate")

    def interrupted(*_: object, **__: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(simulate_module, "simulate", interrupted)
    out = tmp_path / "out"
    assert athena(simulate_args(scenario_file(tmp_path), out)) == 130
    assert not os.path.lexists(out)
    no_leftovers(out)


def test_killed_run_leaves_only_a_hidden_staging_folder(tmp_path: Path) -> None:
    """SIGKILL in the middle of a run (the staging folder exists, the run is not done): nothing has the
    target's name; what is left is the hidden ``.out.tmp-*`` folder, named as incomplete."""
    scenario = scenario_file(tmp_path, duration=60.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([str(ATHENA), *simulate_args(scenario, out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120.0
        while not list(tmp_path.glob(".out.tmp-*")) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.kill()
    finally:
        proc.wait(timeout=60)
    assert not os.path.lexists(out)
    left = outdir.leftovers(out)
    assert len(left) == 1 and left[0].name.startswith(".out.tmp-")


# --------------------------------------------------------------------------- replacing an older output


@pytest.mark.parametrize(("args", "plots"), [
    pytest.param(simulate_args, {"tension.png", "torque.png", "well_path.png"}, id="simulate"),
    pytest.param(steady_args, {"steady.png", "broomstick.png"}, id="steady"),
    pytest.param(replay_args, {"replay.png"}, id="replay"),
])
def test_a_new_run_replaces_the_old_output_whole(
    args: Callable[..., list[str]], plots: set[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run with plots, then one with ``--no-plots`` into the same folder: the old plots are gone (no
    mixing); the marker lists exactly the new files; an old link inside is removed, its target untouched."""
    scenario = scenario_file(tmp_path)
    out = tmp_path / "out"
    assert athena(args(scenario, out)) == 0
    assert plots <= set(os.listdir(out))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "precious.txt").write_text("keep\n")
    (out / "run_link").symlink_to(elsewhere)  # a link in an old output (athena's marker makes it replaceable)
    assert athena(args(scenario, out, "--no-plots")) == 0
    capsys.readouterr()
    names = set(os.listdir(out))
    assert not names & plots and "run_link" not in names
    marker = json.loads((out / outdir.MARKER).read_text())
    listed = {p for p in marker["files"]}
    on_disk = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name != outdir.MARKER}
    assert listed == on_disk
    assert (elsewhere / "precious.txt").read_text() == "keep\n"
    no_leftovers(out)


def test_an_output_from_before_the_marker_is_replaced(tmp_path: Path) -> None:
    """A folder holding only names athena writes (an output of an older athena, no marker) is replaced."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "timeseries.csv").write_text("old\n")
    (out / "torque.png").write_bytes(b"old")
    assert athena(simulate_args(scenario_file(tmp_path), out, "--no-plots")) == 0
    assert not (out / "torque.png").exists()
    assert (out / "timeseries.csv").read_text().startswith("time_s,")


# --------------------------------------------------------------------------- plots


def test_matplotlib_math_in_names_would_fail_without_literal_text(tmp_path: Path) -> None:
    """The case is real: matplotlib's default parses ``$x^$`` as math and fails when drawing it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure()
    FigureCanvasAgg(figure)
    figure.subplots().set_title(MATH_NAME)
    with pytest.raises(ValueError):
        figure.savefig(tmp_path / "fails.png")


@pytest.mark.parametrize(("args", "plots"), [
    pytest.param(simulate_args, ("tension.png", "torque.png", "well_path.png"), id="simulate"),
    pytest.param(steady_args, ("steady.png", "broomstick.png"), id="steady"),
])
def test_names_with_matplotlib_math_plot_as_text(
    args: Callable[..., list[str]], plots: tuple[str, ...], tmp_path: Path
) -> None:
    """Scenario, section and probe names ``$x^$ …``, ``$cab^le``, ``_tool$``, ``mid$\\``: exit 0, every plot written."""
    out = tmp_path / "out"
    assert athena(args(scenario_file(tmp_path), out)) == 0
    for name in plots:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def test_replay_plot_title_with_matplotlib_math(tmp_path: Path) -> None:
    from athena_ros.replay import plot_replay, replay_bag
    from athena_ros.twin.core import TwinSettings

    result = replay_bag(BAGS / "cable_pickup", load_scenario(BAGS / "scenarios" / "cable_pickup.yaml", live=True),
                        TwinSettings(dt=1e-3))
    path = plot_replay(result, tmp_path / "replay.png", title=MATH_NAME)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plots_show_the_surface_motion_and_every_probe_distinctly(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """tension.png and torque.png: a top panel with the commanded surface speed (the run's velocity profile:
    0 at t = 0, −300 ft/min = −1.524 m/s from 0.1 s); below, one line per probe, each with its own
    (line style, marker) pair, so that the surface and the cable top (equal values) both show."""
    from matplotlib.figure import Figure

    from athena_ros.output import write_plots
    from athena_ros.simulate import simulate

    figures: dict[str, Figure] = {}
    original = Figure.savefig

    def keep(self: Figure, fname: Any, *a: Any, **k: Any) -> None:
        figures[Path(fname).name] = self
        original(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", keep)
    result = simulate(load_scenario(scenario_file(tmp_path)))
    write_plots(result, tmp_path, UnitSystem.SI)
    factor = OUTPUT_UNITS[UnitSystem.SI][Quantity.VELOCITY].factor
    for name in ("tension.png", "torque.png"):
        motion, loads = figures[name].axes[:2]
        speed = motion.get_lines()[0]
        assert np.array_equal(speed.get_xdata(), result.time)
        assert np.allclose(speed.get_ydata(), result.surface_velocity * factor)
        assert speed.get_ydata()[0] == 0.0
        assert speed.get_ydata()[-1] == pytest.approx(-300 * 0.3048 / 60, rel=1e-12)
        lines = loads.get_lines()
        assert len(lines) == len(result.probe_names) >= 5
        styles = [(str(line.get_linestyle()), line.get_marker()) for line in lines]
        assert len(set(styles)) == len(styles), styles
        labels = [t.get_text() for t in loads.get_legend().get_texts()]
        assert len(labels) == len(lines) and any("_tool$" in label for label in labels)


def test_csv_is_unchanged_by_the_staging(tmp_path: Path) -> None:
    """Staging does not change the content: the CSV has the run's rows (one per 10 ms sample, t = 0 … 0.5 s)."""
    out = tmp_path / "out"
    assert athena(simulate_args(scenario_file(tmp_path), out, "--no-plots")) == 0
    with (out / "timeseries.csv").open(newline="") as handle:
        rows = list(csv.reader(handle))
    times = [float(r[0]) for r in rows[1:]]
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.5) and len(times) == 51
