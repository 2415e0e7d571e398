#!/usr/bin/env bash
# The whole suite: pytest over each package's test/ folder, from the package directory (as
# `colcon test` runs it, so the ament linters see that package), then the repository's tests/
# (cross-package integration tests and the checks of the whole tree), then one total line.
# Usage: scripts/run_tests.sh [PYTEST_ARGS...]
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
status=0
summary=()
for pkg in mr_common mr_damper_plant mr_inverse_model mr_suspension_control mr_damper_bridge tests; do
  echo "== $pkg"
  if [ "$pkg" = tests ]; then dir="$root" target=tests; else dir="$root/ros2_ws/src/$pkg" target=test; fi
  out=$(cd "$dir" && python -m pytest -q -p no:cacheprovider "$target" "$@" 2>&1)
  rc=$?
  echo "$out" | tail -n 40
  [ "$rc" -eq 0 ] || status=1
  summary+=("$pkg: $(echo "$out" | grep -E '^[0-9]+ (passed|failed)|^=+ .*(passed|failed|error)' | tail -n 1 | tr -d '=' | sed 's/^ *//')")
done
echo
printf '%s\n' "${summary[@]}"
total=$(printf '%s\n' "${summary[@]}" | grep -oE '[0-9]+ passed' | awk '{s += $1} END {print s + 0}')
failed=$(printf '%s\n' "${summary[@]}" | grep -oE '[0-9]+ (failed|error)' | awk '{s += $1} END {print s + 0}')
echo "all packages: $total passed, $failed failed"
exit $status
