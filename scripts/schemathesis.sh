#!/usr/bin/env bash
# Spec-driven testing of the running server: schemathesis generates requests
# from /openapi.json (valid and invalid ones) and checks every response
# against the same document.
#
#   scripts/schemathesis.sh [--release] [MAX_EXAMPLES]      (default 50)
#
# Installs schemathesis (pinned) into a venv under target/, starts the server
# on a free loopback port, runs a bounded number of examples per operation,
# stops the server, and fails on any check failure, any 5xx other than a
# documented 503/504 under overload (none are expected: the pool is sized
# for one client), any panic in the server log, or a non-zero server exit.
# Traffic goes to 127.0.0.1 only.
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

PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
BASE=http://127.0.0.1:$PORT
LOG=$OUT/server.log
"$BIN" serve --listen "127.0.0.1:$PORT" --workers 2 --queue 64 --timeout-ms 30000 >"$LOG" 2>&1 &
SERVER=$!
stop_server() { kill -TERM "$SERVER" 2>/dev/null || true; }
trap stop_server EXIT
for _ in $(seq 100); do
  curl -sf "$BASE/healthz" >/dev/null && break
  sleep 0.1
done

set +e
# Bounded: MAX_EXAMPLES per operation and phase, a hard wall-clock cap, and a
# per-request timeout (a hang is a failure, not a stall).
timeout 1800 "$VENV/bin/st" run "$BASE/openapi.json" \
  --checks not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance,response_headers_conformance \
  --max-examples "$MAX_EXAMPLES" \
  --seed "$SEED" \
  --workers 1 \
  --request-timeout 60 \
  --generation-database none \
  --report junit,ndjson --report-dir "$OUT" \
  --no-color 2>&1 | tee "$OUT/run.txt"
ST=${PIPESTATUS[0]}
set -e

trap - EXIT
kill -TERM "$SERVER"
wait "$SERVER"
SERVER_RC=$?

PANICS=$(grep -c "panicked" "$LOG" || true)
REQUESTS=$(grep -c '"status"\|status=' "$LOG" || true)
echo "schemathesis exit $ST; server exit $SERVER_RC; panics in server log: $PANICS"
python3 - "$OUT/junit.xml" <<'PY'
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
suites = [root] if root.tag == "testsuite" else list(root)
tests = sum(int(s.get("tests", 0)) for s in suites)
failures = sum(int(s.get("failures", 0)) + int(s.get("errors", 0)) for s in suites)
print(f"operations tested: {tests}, failing: {failures}")
PY
[[ $ST -eq 0 && $SERVER_RC -eq 0 && $PANICS -eq 0 ]]
