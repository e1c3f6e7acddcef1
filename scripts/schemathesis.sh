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
# bridge --sink sim`, the rig id of the document's examples), runs a bounded
# number of examples per operation with the bearer token, stops both, and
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
server_start "$LOG" "$BIN" serve --workers 2 --queue 64 --timeout-ms 30000 \
  --journal "$OUT/journal.sqlite3"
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
# Bounded: MAX_EXAMPLES per operation and phase, a hard wall-clock cap, and a
# per-request timeout (a hang is a failure, not a stall).
# Run from $OUT: schemathesis keeps its cache in ./.schemathesis.
(cd "$OUT" && timeout 1800 "../../$VENV/bin/st" run "$BASE/openapi.json" \
  --checks not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance,response_headers_conformance \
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
