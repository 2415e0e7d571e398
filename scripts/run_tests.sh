#!/usr/bin/env bash
# The whole suite: pytest over each package's test/ folder, from the package directory (as
# `colcon test` runs it, so the ament linters see that package), then the repository's tests/
# (cross-package integration tests and the checks of the whole tree), then one total line.
# Usage: scripts/run_tests.sh [PYTEST_ARGS...]
#
# The packages run in two lanes side by side (MRSUS_TEST_LANES=1: one after the other),
# and tests/ in MRSUS_TEST_WORKERS pytest-xdist workers (default 2; 1: none):
# much of the suite waits (node processes starting, discovery, realtime runs that last
# their duration), so a second lane uses what the first leaves of the two cores. Each
# session claims ROS domain ids of its own (mr_common.testing.claim_domains), so the lanes
# never hear each other. Each package's output is printed whole, in a fixed order.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
packages=(mr_common mr_damper_plant mr_inverse_model mr_suspension_control mr_damper_bridge tests)
# The integration tests (mostly graphs; the longest package: 763 s of a 13 min 40 s suite in one
# worker, 440 s of a 9 min 18 s fresh-clone .ci/run in two) beside every other package.
lanes=("mr_suspension_control mr_damper_plant mr_inverse_model mr_common mr_damper_bridge"
       "tests")
if [ "${MRSUS_TEST_LANES:-2}" = 1 ]; then lanes=("${packages[*]}"); fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run_package() {
  local pkg=$1 dir target
  shift
  if [ "$pkg" = tests ]; then dir="$root" target=tests; else dir="$root/ros2_ws/src/$pkg" target=test; fi
  local start=$SECONDS extra=()
  # The integration tests, the longest package, in workers of their own (pytest-xdist),
  # each test file whole in one worker so that its module fixtures are made once.
  if [ "$pkg" = tests ] && [ "${MRSUS_TEST_WORKERS:-2}" -gt 1 ] \
      && python -c 'import xdist' 2>/dev/null; then
    extra=(-n "${MRSUS_TEST_WORKERS:-2}" --dist loadfile)
  fi
  (cd "$dir" && python -m pytest -q -p no:cacheprovider "${extra[@]}" "$target" "$@") \
    > "$work/$pkg.out" 2>&1
  echo $? > "$work/$pkg.rc"
  echo "== $pkg done in $((SECONDS - start)) s (rc $(cat "$work/$pkg.rc"))" >&2
}

pids=()
for lane in "${lanes[@]}"; do
  ( for pkg in $lane; do run_package "$pkg" "$@"; done ) &
  pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid"; done

status=0
summary=()
for pkg in "${packages[@]}"; do
  echo "== $pkg"
  rc=$(cat "$work/$pkg.rc" 2>/dev/null || echo 1)
  # A failing package's output whole (its tracebacks), else its last lines.
  if [ "$rc" -eq 0 ]; then tail -n 40 "$work/$pkg.out"; else cat "$work/$pkg.out"; fi 2>/dev/null
  [ "$rc" -eq 0 ] || status=1
  summary+=("$pkg: $(grep -E '^[0-9]+ (passed|failed)|^=+ .*(passed|failed|error)' "$work/$pkg.out" 2>/dev/null | tail -n 1 | tr -d '=' | sed 's/^ *//')")
done
echo
printf '%s\n' "${summary[@]}"
total=$(printf '%s\n' "${summary[@]}" | grep -oE '[0-9]+ passed' | awk '{s += $1} END {print s + 0}')
failed=$(printf '%s\n' "${summary[@]}" | grep -oE '[0-9]+ (failed|error)' | awk '{s += $1} END {print s + 0}')
echo "all packages: $total passed, $failed failed"
exit $status
