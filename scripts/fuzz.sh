#!/usr/bin/env bash
# Bounded libFuzzer runs of every cargo-fuzz target under fuzz/.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default 60 s, all)
#
# Targets: plan_request (bytes → decode_json → planner::plan), bridge_codec
# (rig-frame binary/line codecs and the bridge's JSON messages),
# bridge_client (the controller PC's ClientCore under a hostile server).
# Each target starts from its committed seeds (fuzz/seeds/TARGET) plus the
# corpus of earlier runs (fuzz/corpus/TARGET, not committed), prints its
# execution count, and the script fails if any target found a crash (the
# input is in fuzz/artifacts/TARGET/; turn it into a test in
# tests/regressions.rs).
#
# Toolchain: cargo-fuzz needs nightly flags (-Zsanitizer=address). With a
# nightly toolchain installed (`rustup toolchain list`) it is used; without
# one (rustup cannot download toolchains offline) the stable compiler is
# told to accept them with RUSTC_BOOTSTRAP=1, which is what nightly does.
# Install the runner once with `cargo install cargo-fuzz --locked`.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

SECONDS_PER_TARGET=${1:-60}
shift || true
TARGETS=("$@")
[[ ${#TARGETS[@]} -gt 0 ]] || TARGETS=(plan_request bridge_codec bridge_client)

command -v cargo-fuzz >/dev/null || { echo "cargo-fuzz missing: cargo install cargo-fuzz --locked" >&2; exit 1; }
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
  CARGO=(cargo +nightly)
else
  export RUSTC_BOOTSTRAP=1
  CARGO=(cargo)
fi
"${CARGO[@]}" fuzz build -O >/dev/null

FAIL=0
SUMMARY=()
for t in "${TARGETS[@]}"; do
  mkdir -p "corpus/$t"
  [[ -d "seeds/$t" ]] && cp -n "seeds/$t"/* "corpus/$t/" 2>/dev/null || true
  extra=()
  [[ -f "$t.dict" ]] && extra+=("-dict=$t.dict")
  log=$(mktemp)
  set +e
  "${CARGO[@]}" fuzz run -O "$t" "corpus/$t" -- \
    -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    "${extra[@]}" >"$log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  corpus=$(find "corpus/$t" -type f | wc -l)
  if [[ $rc -eq 0 ]]; then
    SUMMARY+=("$t: ${runs:-?} executions in ${SECONDS_PER_TARGET} s, no crash (coverage ${cov:-?} edges, corpus $corpus inputs)")
  else
    FAIL=1
    SUMMARY+=("$t: CRASH after ${runs:-?} executions (exit $rc), see fuzz/artifacts/$t/")
    grep -A12 'panicked\|ERROR: libFuzzer\|ERROR: AddressSanitizer' "$log" | head -30
  fi
  rm -f "$log"
done
printf '%s\n' "${SUMMARY[@]}"
exit $FAIL
