#!/usr/bin/env bash
# Runs the README's test command N times in a row (default 20) and reports
# how many runs failed; the suite must be deterministic, so the answer is 0.
# The first run builds; the rest reuse the build.
#
#   scripts/repeat_tests.sh 20
set -uo pipefail
cd "$(dirname "$0")/.."
runs=${1:-20}
failed=0
for i in $(seq 1 "$runs"); do
  start=$(date +%s)
  if cargo test --workspace --locked --no-fail-fast > "target/repeat-$i.log" 2>&1; then
    status=ok
  else
    status=FAILED
    failed=$((failed + 1))
  fi
  passed=$(grep -Eo '[0-9]+ passed' "target/repeat-$i.log" | awk '{s += $1} END {print s}')
  echo "run $i: $status, $passed tests passed, $(( $(date +%s) - start )) s"
done
echo "$failed of $runs runs failed"
[ "$failed" -eq 0 ]
