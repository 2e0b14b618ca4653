#!/usr/bin/env bash
# README command two: set up the pinned environment and run the whole test suite
# (lint, type check, the wheel check, then pytest including the real-DDS ROS tests).
# SKIP_WHEEL_CHECK=1 leaves out scripts/check_wheel.sh (a fresh venv from the wheel, ~1 min),
# e.g. while iterating on a few tests: SKIP_WHEEL_CHECK=1 bash scripts/test.sh -k reference -x
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
export PATH="$PWD/.venv/bin:$PATH"
export MPLBACKEND=Agg
echo "== ruff"
ruff check .
echo "== mypy"
mypy athena_ros
wheel_status=0
if [ "${SKIP_WHEEL_CHECK:-0}" != "1" ]; then
  echo "== wheel (scripts/check_wheel.sh)"
  bash scripts/check_wheel.sh || wheel_status=$?
fi
echo "== pytest"
pytest_status=0
python -m pytest "$@" || pytest_status=$?
if [ "$wheel_status" -ne 0 ]; then
  echo "test.sh: the wheel check failed (see '== wheel' above)" >&2
fi
if [ "$pytest_status" -ne 0 ]; then
  exit "$pytest_status"
fi
exit "$wheel_status"
