#!/usr/bin/env bash
# README command two: set up the pinned environment and run the whole test suite
# (lint, type check, the wheel check, then pytest including the real-DDS ROS tests).
# SKIP_WHEEL_CHECK=1 leaves out scripts/check_wheel.sh (a fresh venv from the wheel, ~1-2 min),
# e.g. while iterating on a few tests: SKIP_WHEEL_CHECK=1 bash scripts/test.sh -k reference -x
#
# The suite fits the 2-core machine in ~10 min by overlapping (docs/install.md, "Running the tests"):
#   * scripts/check_wheel.sh runs in the background from the start (pip installs, then a cold numba
#     compile in its own venv); its output is printed, and its status counted, at the end;
#   * one process compiles the numba kernel into the tree's cache (both arithmetic paths) while
#     ruff and mypy run, so that the pytest workers load it instead of compiling it twice;
#   * pytest runs in PYTEST_WORKERS (default 2) pytest-xdist processes, --dist loadfile: each test
#     file runs on one worker (its module-scoped fixtures, twin processes and recorded runs, are
#     built once), each worker has its own ROS domain ids (test/conftest.py).  PYTEST_WORKERS=0 runs pytest in this one process, as does
#     `-n 0` after the command (pytest options after the command win).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
export PATH="$PWD/.venv/bin:$PATH"
export MPLBACKEND=Agg

pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  rm -f "${wheel_log:-}" "${warm_log:-}"
}
trap cleanup EXIT

wheel_log=$(mktemp "${TMPDIR:-/tmp}/athena_test_wheel.XXXXXX")
wheel_pid=
if [ "${SKIP_WHEEL_CHECK:-0}" != "1" ]; then
  bash scripts/check_wheel.sh >"$wheel_log" 2>&1 &
  wheel_pid=$!
  pids+=("$wheel_pid")
fi

# Compile (or load) the kernel's numba cache once, the fast and the exact path, step and advance.
warm_log=$(mktemp "${TMPDIR:-/tmp}/athena_test_warm.XXXXXX")
python - >"$warm_log" 2>&1 <<'EOF' &
import numpy as np

from athena_ros.bench import CASES
from athena_ros.model import kernel
from athena_ros.model.commands import command_arrays
from athena_ros.model.engine import Engine

for fast in (True, False):
    scenario, command = CASES["rotating"](20)
    engine = Engine(scenario, fast_arithmetic=fast)
    engine.step(scenario.solver.dt, command)
    arrays = command_arrays([command] * 2)
    engine.advance(scenario.solver.dt, *arrays, record=np.full((2, kernel.REC_COLUMNS), np.nan))
EOF
warm_pid=$!
pids+=("$warm_pid")

echo "== ruff"
ruff check .
echo "== mypy"
mypy athena_ros
echo "== numba cache"
if ! wait "$warm_pid"; then
  # Not a test: pytest compiles what it needs and fails where the code is wrong.
  echo "test.sh: the numba warm-up failed; pytest compiles on first use:" >&2
  tail -n 5 "$warm_log" >&2
fi

echo "== pytest"
workers=${PYTEST_WORKERS:-2}
xdist=()
if [ "$workers" != "0" ]; then
  xdist=(-n "$workers" --dist loadfile)
fi
pytest_status=0
python -m pytest "${xdist[@]}" "$@" || pytest_status=$?

wheel_status=0
if [ -n "$wheel_pid" ]; then
  echo "== wheel (scripts/check_wheel.sh, run alongside)"
  wait "$wheel_pid" || wheel_status=$?
  cat "$wheel_log"
fi
if [ "$wheel_status" -ne 0 ]; then
  echo "test.sh: the wheel check failed (see '== wheel' above)" >&2
fi
if [ "$pytest_status" -ne 0 ]; then
  exit "$pytest_status"
fi
exit "$wheel_status"
