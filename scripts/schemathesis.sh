#!/usr/bin/env bash
# Spec-driven testing of the running server: schemathesis generates requests
# from /openapi.json (valid and invalid ones) and checks every response
# against the same document.
#
#   scripts/schemathesis.sh [--release] [MAX_EXAMPLES]      (default 50)
#
# Installs schemathesis (pinned) into a venv under target/, starts the server
# on a free loopback port with the motor bridge enabled (a random token, a
# fresh journal) and a simulated rig `lab-arm-1` connected (`musculoplan
# bridge --sink sim`, the rig id of the document's examples), runs every
# phase (the document's examples, the coverage phase's boundary and
# negative values, random fuzzing, and stateful sequences along the
# document's links) with a bounded number of examples
# per operation and phase and the bearer token, stops both, and
# fails on any check failure (a 5xx of any kind included: the pool is sized
# for one client), any panic in the server log, or a non-zero exit of the
# server or the bridge. Traffic goes to 127.0.0.1 only.
set -euo pipefail
cd "$(dirname "$0")/.."

SCHEMATHESIS_VERSION=4.32.5
PROFILE=debug
if [[ "${1:-}" == "--release" ]]; then PROFILE=release; shift; fi
MAX_EXAMPLES=${1:-50}
SEED=${SCHEMATHESIS_SEED:-20261201}

OUT=target/schemathesis
VENV=target/schemathesis-venv
mkdir -p "$OUT"
if [[ ! -x "$VENV/bin/st" ]] || ! "$VENV/bin/st" --version | grep -q "$SCHEMATHESIS_VERSION"; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet "schemathesis==$SCHEMATHESIS_VERSION"
fi

if [[ $PROFILE == release ]]; then cargo build --release --quiet; else cargo build --quiet; fi
BIN=target/$PROFILE/musculoplan

LOG=$OUT/server.log
BRIDGE_LOG=$OUT/bridge.log
rm -f "$OUT"/journal.sqlite3*
# The token only ever travels in the environment and the Authorization header.
MUSCULOPLAN_BRIDGE_TOKEN=$(head -c 24 /dev/urandom | base64)
export MUSCULOPLAN_BRIDGE_TOKEN
source scripts/lib/server.sh
BRIDGE=
at_exit '[[ -z $BRIDGE ]] || kill -TERM "$BRIDGE" 2>/dev/null'
# The server's default cost bound (docs/model.md §24) admits every request
# the other limits allow, and relies on the time limit beyond; a debug
# build simulates far slower than a release one (1.2e7 RK4 steps of a study
# took 12 s here), so the coverage phase's largest valid study (2.4e8
# steps) would run out of the 30 s as a 504. The debug run bounds the cost
# at what it finishes in time: costlier requests are the documented 422.
COST=()
if [[ $PROFILE == debug ]]; then COST=(--max-cost 10000000); fi
server_start "$LOG" "$BIN" serve --workers 2 --queue 64 --timeout-ms 30000 \
  --journal "$OUT/journal.sqlite3" "${COST[@]}"
ADDR=$addr
BASE=$url
"$BIN" bridge --server "ws://$ADDR" --rig lab-arm-1 --sink sim >/dev/null 2>"$BRIDGE_LOG" &
BRIDGE=$!
for _ in $(seq 100); do
  grep -q '"event":"connected"' "$BRIDGE_LOG" && break
  sleep 0.1
done
grep -q '"event":"connected"' "$BRIDGE_LOG" || { cat "$BRIDGE_LOG"; echo "bridge did not connect" >&2; exit 1; }

set +e
# What a run reports (debug, 50 examples, seed 20261201: 7,085 cases over
# the four phases, 0 failures, no 5xx) besides passing: the warning
# "Schema validation mismatch: 6 operations mostly rejected generated
# data", each for a rule the document does not state:
# - POST /v1/robustness and /v1/calibrate/experiment: most generated
#   studies and designs cost more than the debug run's bound (422
#   `out_of_range` naming `robustness.samples` or `candidates`); a release
#   run, at the default bound, does not list them;
# - GET /v1/bridge is the motor bridge's WebSocket: a plain GET is 426
#   upgrade_required by design;
# - POST /v1/plan and /v1/potential share the plan request's schema, whose
#   fields are each valid but not in every combination: `k_e` only with
#   `"method": "conventional"`, `command_dt` only with tracking,
#   `robustness` only on /v1/robustness, `potential` required on
#   /v1/potential; start and goal must lie in the arm's reachable annulus
#   (422 `unreachable`);
# - POST /v1/calibrations takes exactly one of `experiment` and `tensions`,
#   and only the connected rig `lab-arm-1` (409 `rig_not_connected`).
# "Missing test data" for /v1/calibrations/{id}: the document has no link
# from the POST to the id it returns, so random ids are 404 (as they must).
# Bounded: MAX_EXAMPLES per operation and phase, a hard wall-clock cap, and a
# per-request timeout (a hang is a failure, not a stall).
# Run from $OUT: schemathesis keeps its cache in ./.schemathesis.
(cd "$OUT" && timeout 1800 "../../$VENV/bin/st" run "$BASE/openapi.json" \
  --checks not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance,response_headers_conformance \
  --phases examples,coverage,fuzzing,stateful \
  --max-examples "$MAX_EXAMPLES" \
  --seed "$SEED" \
  --header "Authorization: Bearer $MUSCULOPLAN_BRIDGE_TOKEN" \
  --workers 1 \
  --request-timeout 60 \
  --generation-database none \
  --report junit,ndjson --report-dir . \
  --no-color) 2>&1 | tee "$OUT/run.txt"
ST=${PIPESTATUS[0]}
set -e

set +e
kill -TERM "$BRIDGE"; wait "$BRIDGE"; BRIDGE_RC=$?
BRIDGE=
server_stop; SERVER_RC=$?
set -e

PANICS=$(cat "$LOG" "$BRIDGE_LOG" | grep -c "panicked" || true)
LEAKS=$(cat "$LOG" "$BRIDGE_LOG" | grep -cF "$MUSCULOPLAN_BRIDGE_TOKEN" || true)
REQUESTS=$(grep -c "finished processing request" "$LOG" || true)
STATUSES=$(grep -o 'status=[0-9]*' "$LOG" | sort | uniq -c | awk '{printf "%s:%s ", substr($2, 8), $1}')
echo "schemathesis exit $ST; server exit $SERVER_RC; bridge exit $BRIDGE_RC"
echo "requests served: $REQUESTS; status mix: $STATUSES"
echo "panics in the logs: $PANICS; token occurrences in the logs: $LEAKS"
grep -E "test cases:|[0-9]+ generated" "$OUT/run.txt" | tail -1
[[ $ST -eq 0 && $SERVER_RC -eq 0 && $BRIDGE_RC -eq 0 && $PANICS -eq 0 && $LEAKS -eq 0 ]]
