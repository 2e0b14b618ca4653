#!/usr/bin/env bash
# CI step (scripts/test.sh runs it before pytest): athena_ros installs by the ordinary pip route
# and runs from the install, not from the source tree.
#
#   1. build a wheel from a clean copy of the working tree (tracked and untracked files that git
#      does not ignore; no build/ or egg-info left over from an earlier build), failing on any
#      warning of the build backend;
#   2. make a fresh venv and install the wheel, with its [ros], [test] and [dask] extras, at the versions
#      requirements.txt pins (used as constraints; pip's cache makes this ~30 s), then `pip check`;
#   3. from a folder outside the repository: `athena simulate` on the scenario the wheel installed
#      under share/athena_ros (outputs checked), `athena_twin --help`, and the ament index lookup
#      of the package share (launch file and params file there).
#
# Exit status 0 when all pass; otherwise 1 with one line "check_wheel: FAILED: <step>: <why>".
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
PY=${PYTHON:-python3}
SCENARIO=config/scenarios/cable_pickup_stuck_tool.yaml
start=$SECONDS

work=$(mktemp -d "${TMPDIR:-/tmp}/athena_check_wheel.XXXXXX")
trap 'rm -rf "$work"' EXIT
log=$work/log

fail() {
  echo "check_wheel: FAILED: $1" >&2
  if [ -s "$log" ]; then
    echo "---- last lines of its output:" >&2
    tail -n 25 "$log" >&2
  fi
  exit 1
}
step() { echo "check_wheel: $1 ($((SECONDS - start)) s)"; }

step "copying the working tree"
mkdir "$work/src"
git ls-files -z --cached --others --exclude-standard \
  | while IFS= read -r -d '' f; do [ -f "$f" ] && printf '%s\0' "$f"; done \
  | tar --null -T - -cf - | tar -xf - -C "$work/src" || fail "copy: cannot copy the working tree"

step "building the wheel"
"$repo/.venv/bin/python" -m pip wheel --no-deps -w "$work/dist" "$work/src" >"$log" 2>&1 \
  || fail "build: pip wheel failed"
if grep -Ei "warning" "$log" >"$work/warnings"; then
  fail "build: the build backend warned: $(head -n 1 "$work/warnings" | sed 's/^ *//')"
fi
wheel=$(ls "$work"/dist/athena_ros-*.whl 2>/dev/null | head -n 1)
[ -n "$wheel" ] || fail "build: no athena_ros wheel in $work/dist"

step "installing $(basename "$wheel") into a fresh venv"
venv=$work/venv
"$PY" -m venv "$venv" >"$log" 2>&1 || fail "venv: $PY -m venv failed"
vpy=$venv/bin/python
# Same bootstrap pins as scripts/setup_env.sh.
"$vpy" -m pip install -q "pip==26.3" "setuptools==80.9.0" "wheel==0.45.1" >"$log" 2>&1 \
  || fail "install: bootstrap pins"
# requirements.txt as constraints: the wheel's own dependencies, at the pinned versions (not the dev tools).
"$vpy" -m pip install -q -c requirements.txt "${wheel}[ros,test,dask]" >"$log" 2>&1 \
  || fail "install: the wheel with the pinned versions (are setup.py's ranges compatible with requirements.txt?)"
"$vpy" -m pip check >"$log" 2>&1 || fail "install: pip check found inconsistent dependencies"

step "running from the install"
run=$work/run
mkdir "$run"
cd "$run"
export MPLBACKEND=Agg
unset PYTHONPATH
where=$("$vpy" -c "import athena_ros, pathlib; print(pathlib.Path(athena_ros.__file__).resolve())")
case $where in
  "$venv"/*) ;;
  *) fail "import: athena_ros comes from $where, not from the venv" ;;
esac
share=$venv/share/athena_ros
for f in package.xml launch/twin.launch.py config/twin.yaml "$SCENARIO" config/bags/demo_surface_motion/metadata.yaml; do
  [ -f "$share/$f" ] || fail "data_files: share/athena_ros/$f is not installed"
done
[ -f "$venv/share/ament_index/resource_index/packages/athena_ros" ] \
  || fail "data_files: the ament index marker is not installed"
found=$(AMENT_PREFIX_PATH=$venv "$vpy" -c \
  "from ament_index_python.packages import get_package_share_directory as g; print(g('athena_ros'))" 2>"$log") \
  || fail "ament index: get_package_share_directory('athena_ros') failed"
[ "$found" = "$share" ] || fail "ament index: share directory is $found, expected $share"

"$venv/bin/athena" simulate "$share/$SCENARIO" --out "$run/out" --quiet >"$log" 2>&1 \
  || fail "athena simulate $SCENARIO failed"
for f in timeseries.csv summary.json run/metadata.yaml; do
  [ -s "$run/out/$f" ] || fail "athena simulate: no $f written"
done
ls "$run"/out/*.png >/dev/null 2>&1 || fail "athena simulate: no plots written"
"$venv/bin/athena_twin" --help >"$log" 2>&1 || fail "athena_twin --help exited non-zero"
grep -q "^usage: athena_twin" "$log" || fail "athena_twin --help printed no usage line"

cd "$repo"
step "ok: wheel builds without warnings, installs with the pinned versions and runs"
