#!/usr/bin/env bash
# README command one: set up the pinned environment and run the live twin on the bundled
# default well, fed over real DDS by the bundled surface-motion recording (about a minute).
# The demo runs in ROS_DOMAIN_ID when it is set (ROS_DOMAIN_ID=7 scripts/demo.sh), else in a free domain;
# arguments go to `athena demo` (e.g. --domain-id N, --rate 2).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
export PATH="$PWD/.venv/bin:$PATH"
export MPLBACKEND=Agg
exec athena demo "$@"
