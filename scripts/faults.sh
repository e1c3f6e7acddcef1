#!/usr/bin/env bash
# Load and fault tests against a real server process on 127.0.0.1 (nothing
# else is contacted). Bounded in time: about 2 × LOAD_SECONDS + 15 s.
#
#   scripts/faults.sh [--release]        LOAD_SECONDS=20 CONNECTIONS=16
#
# 1. Overload: a deliberately small pool (--workers 1 --queue 2) under wrk
#    (scripts/faults/mix.lua: valid and invalid plans, a potential grid, a
#    batch, health probes) for two consecutive phases. 503 (overloaded) and
#    504 (timeout) are allowed; any other 5xx, any socket error (connect,
#    read, write, timeout = a dropped connection), a panic in the server log,
#    or resident memory growing from phase 1 to phase 2 by more than
#    RSS_SLACK_KB fails. The server must then answer a plan with 200.
# 2. SIGTERM under load: curl loops keep the pool and queue full; the server
#    gets SIGTERM. Every request the server started must finish (started =
#    finished in its log, counted by request id), no client may see a
#    dropped connection (only an HTTP status, or "connection refused" once
#    the listener is closed), and the process must exit 0.
# 3. Bridge faults under load: the bridge enabled (random token, a fresh
#    SQLite journal), a simulated rig connected (`musculoplan bridge --sink
#    sim`), executions started back to back while wrk loads the planner;
#    the bridge client is killed (SIGKILL) and restarted KILLS times, a
#    second controller tries to take the rig id while it is connected, and
#    finally the server gets SIGTERM with an execution running. Every
#    execution the server accepted (201) must be in the journal, in a
#    terminal state, with as many journalled frames as it reports sent
#    (lost must be 0); the journal must reopen and list them all after a
#    restart; the token must appear in no log and not in the journal.
set -euo pipefail
cd "$(dirname "$0")/.."

PROFILE=debug
if [[ "${1:-}" == "--release" ]]; then PROFILE=release; shift; fi
LOAD_SECONDS=${LOAD_SECONDS:-20}
CONNECTIONS=${CONNECTIONS:-16}
RSS_SLACK_KB=${RSS_SLACK_KB:-16384}
OUT=target/faults
rm -rf "$OUT"; mkdir -p "$OUT"
command -v wrk >/dev/null || { echo "wrk is required (apt-get install wrk)" >&2; exit 1; }
if [[ $PROFILE == release ]]; then cargo build --release --quiet; else cargo build --quiet; fi
BIN=target/$PROFILE/musculoplan

FAIL=0
fail() { echo "FAIL: $*"; FAIL=1; }

source scripts/lib/server.sh
# start_server LOG ARGS... : `serve --log-format json ARGS` (server_start of
# scripts/lib/server.sh: sets server_pid); sets BASE (http://addr).
start_server() {
  local log=$1; shift
  server_start "$log" "$BIN" serve --log-format json "$@"
  BASE=$url
}
rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$1/status"; }

at_exit '[[ -z ${BRIDGE:-} ]] || kill "$BRIDGE" 2>/dev/null'

# ---------------------------------------------------------------- 1. overload
echo "== 1. overload: --workers 1 --queue 2, wrk -c$CONNECTIONS, 2 × ${LOAD_SECONDS}s"
LOG1=$OUT/overload.log
start_server "$LOG1" --workers 1 --queue 2 --timeout-ms 5000
RSS0=$(rss_kb "$server_pid")
declare -a RSS_AFTER
for phase in 1 2; do
  wrk -t2 -c"$CONNECTIONS" -d"${LOAD_SECONDS}s" --timeout 30s -s scripts/faults/mix.lua "$BASE" \
    >"$OUT/wrk$phase.txt" 2>&1
  RSS_AFTER[$phase]=$(rss_kb "$server_pid")
  grep STATUS_MIX "$OUT/wrk$phase.txt" | sed "s/^STATUS_MIX/phase $phase:/"
done
echo "RSS: start ${RSS0} kB, after phase 1 ${RSS_AFTER[1]} kB, after phase 2 ${RSS_AFTER[2]} kB"
python3 - "$OUT/wrk1.txt" "$OUT/wrk2.txt" >"$OUT/overload-check.txt" <<'PY' || FAIL=1
import json, sys
bad = []
total = {}
for path in sys.argv[1:]:
    line = next(l for l in open(path) if l.startswith("STATUS_MIX"))
    mix = json.loads(line.split(" ", 1)[1])
    for s, n in mix["statuses"].items():
        total[s] = total.get(s, 0) + n
    for k, n in mix["errors"].items():
        if k != "status" and n:
            bad.append(f"{path}: {n} socket {k} errors (dropped connections)")
for s in total:
    if int(s) >= 500 and s not in ("503", "504"):
        bad.append(f"{total[s]} responses with status {s}")
print("total", json.dumps({"requests": sum(total.values()), "statuses": dict(sorted(total.items()))}))
for b in bad:
    print("FAIL:", b)
sys.exit(1 if bad else 0)
PY
cat "$OUT/overload-check.txt"
(( RSS_AFTER[2] <= RSS_AFTER[1] + RSS_SLACK_KB )) ||
  fail "RSS grew from ${RSS_AFTER[1]} kB to ${RSS_AFTER[2]} kB between equal load phases"
code=$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/json' \
  -d '{"start":[0.2,0.4],"goal":[-0.2,0.2],"simulate":false}' "$BASE/v1/plan")
[[ $code == 200 ]] || fail "after the load a plan answered $code"
server_stop || fail "server exit code $? after phase 1"
P=$(grep -c panicked "$LOG1" || true)
[[ $P -eq 0 ]] || fail "$P panics in $LOG1"
# tower-http logs every 5xx at ERROR, the expected 503/504 included: any
# other error line is a fault.
ERRORS=$(grep '"level":"ERROR"' "$LOG1" | grep -cv 'Status code: 50[34] ' || true)
[[ $ERRORS -eq 0 ]] || fail "$ERRORS unexpected ERROR lines in $LOG1"

# ------------------------------------------------------ 2. SIGTERM under load
echo "== 2. SIGTERM under load: 6 curl loops, --study-workers 1 --queue 2"
LOG2=$OUT/sigterm.log
RUST_LOG=info,tower_http=debug start_server "$LOG2" --workers 1 --study-workers 1 --queue 2 --timeout-ms 20000
# A plan that computes for a while (a 5 s simulation at 0.1 ms output steps,
# a study-lane job): the lane is busy and its queue full when the signal
# arrives; during the drain's grace the loops get 503, then refused connections.
BODY='{"start":[0.2,0.4],"goal":[-0.2,0.2],"simulate":{"duration":5.0,"dt":0.0001}}'
LOOPS=()
for k in 1 2 3 4 5 6; do
  (
    while :; do
      t0=$(date +%s%N)
      set +e
      code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 60 -H 'Content-Type: application/json' -d "$BODY" "$BASE/v1/plan")
      rc=$?
      set -e
      echo "$k $t0 $(date +%s%N) $rc $code"
      [[ $rc -eq 7 ]] && break # connection refused: the listener is closed
    done
  ) >"$OUT/client$k.txt" &
  LOOPS+=($!)
done
# Signal once the study lane is saturated (or after 10 s).
for _ in $(seq 100); do
  curl -s "$BASE/readyz" | grep -q '"study":{[^}]*"queued":2}' && break
  sleep 0.1
done
sleep 2
SIG_NS=$(date +%s%N)
set +e; server_stop; RC=$?; set -e
for p in "${LOOPS[@]}"; do wait "$p"; done
python3 - "$LOG2" "$SIG_NS" "$OUT"/client*.txt >"$OUT/sigterm-check.txt" <<'PY' || FAIL=1
import json, sys
log, sig_ns, clients = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
started, finished, statuses = {}, {}, {}
shutdown_at = None
for line in open(log):
    try:
        e = json.loads(line)
    except ValueError:
        continue
    msg = e.get("fields", {}).get("message", "")
    rid = (e.get("span") or {}).get("request_id")
    if msg == "started processing request":
        started[rid] = e["timestamp"]
    elif msg == "finished processing request":
        finished[rid] = e["timestamp"]
        s = str(e["fields"].get("status"))
        statuses[s] = statuses.get(s, 0) + 1
    elif msg.startswith("shutting down"):
        shutdown_at = e["timestamp"]
in_flight = [r for r in started if shutdown_at and started[r] <= shutdown_at and (r not in finished or finished[r] >= shutdown_at)]
unfinished = [r for r in started if r not in finished]
client = {"http": 0, "refused": 0, "dropped": 0}
client_status = {}
for path in clients:
    for l in open(path):
        k, t0, t1, rc, code = l.split()
        if rc == "0":
            client["http"] += 1
            client_status[code] = client_status.get(code, 0) + 1
        elif rc == "7":
            client["refused"] += 1
        else:
            client["dropped"] += 1
            print(f"dropped: client {k} curl exit {rc} (started {(int(t0) - sig_ns) / 1e6:+.0f} ms from SIGTERM)")
print(json.dumps({"server_started": len(started), "server_finished": len(finished),
                  "in_flight_at_sigterm": len(in_flight), "unfinished": len(unfinished),
                  "server_statuses": statuses, "client": client, "client_statuses": client_status}))
ok = not unfinished and client["dropped"] == 0 and shutdown_at is not None and in_flight
sys.exit(0 if ok else 1)
PY
cat "$OUT/sigterm-check.txt"
[[ $RC -eq 0 ]] || fail "server exited $RC after SIGTERM"
echo "server exit code after SIGTERM: $RC"
P=$(grep -c panicked "$LOG2" || true)
[[ $P -eq 0 ]] || fail "$P panics in $LOG2"

# ---------------------------------------------------- 3. bridge under faults
KILLS=${KILLS:-5}
echo "== 3. bridge: client killed and restarted $KILLS times under load, then server SIGTERM"
command -v sqlite3 >/dev/null || { echo "sqlite3 is required (apt-get install sqlite3)" >&2; exit 1; }
LOG3=$OUT/bridge-server.log
BLOG=$OUT/bridge-client.log
JOURNAL=$OUT/journal.sqlite3
MUSCULOPLAN_BRIDGE_TOKEN=$(head -c 24 /dev/urandom | base64)
export MUSCULOPLAN_BRIDGE_TOKEN
AUTH="Authorization: Bearer $MUSCULOPLAN_BRIDGE_TOKEN"
start_server "$LOG3" --workers 1 --queue 2 --timeout-ms 5000 --journal "$JOURNAL"
ADDR=${BASE#http://}
# RUST_LOG=trace: the most verbose the bridge can be made, for the token check.
start_bridge() {
  RUST_LOG=trace "$BIN" bridge --server "ws://$ADDR" --rig rig-a --sink sim \
    --backoff-min-ms 50 --backoff-max-ms 200 >/dev/null 2>>"$BLOG" &
  BRIDGE=$!
}
wait_connected() { # $1: how many "connected" events the log must hold
  for _ in $(seq 200); do
    [[ $(grep -c '"event":"connected"' "$BLOG" || true) -ge $1 ]] && return 0
    sleep 0.05
  done
  return 1
}
: >"$BLOG"
start_bridge
wait_connected 1 || fail "bridge did not connect"
# A second controller for the connected rig, with the right token, is
# refused, and the first keeps its session.
session() { curl -s -H "$AUTH" "$BASE/v1/bridge/status" | grep -o '"session":[0-9]*' | head -1; }
S0=$(session)
HIJACK=$(curl -s -o /dev/null -w '%{http_code}' --max-time 5 -H "$AUTH" -H 'Connection: Upgrade' \
  -H 'Upgrade: websocket' -H 'Sec-WebSocket-Version: 13' -H 'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==' \
  "$BASE/v1/bridge?rig=rig-a")
S1=$(session)
[[ -n $S0 && $S0 == "$S1" ]] || fail "the rig's session changed during a second connection: $S0 → $S1"
wrk -t1 -c4 -d"$((KILLS * 2 + 6))s" --timeout 30s -s scripts/faults/mix.lua "$BASE" >"$OUT/wrk3.txt" 2>&1 &
WRK=$!
EXEC='{"rig":"rig-a","tension":[0,20,40,0,30,30],"ramp":0.05,"hold":0.3,"release":0.05,"rate_hz":200}'
(
  while :; do
    resp=$(curl -s -w '\n%{http_code}' --max-time 10 -H "$AUTH" -H 'Content-Type: application/json' \
      -d "$EXEC" "$BASE/v1/executions") || { echo "curl-failed $?"; break; }
    code=${resp##*$'\n'}
    id=$(printf '%s' "${resp%$'\n'*}" | grep -o '"id":[0-9]*' | head -1 | cut -d: -f2 || true)
    echo "$code ${id:--}"
    [[ -f $OUT/stop-executions ]] && break
    sleep 0.05
  done
) >"$OUT/executions.txt" &
DRIVER=$!
for k in $(seq "$KILLS"); do
  sleep 1.5
  kill -KILL "$BRIDGE"; wait "$BRIDGE" 2>/dev/null || true
  sleep 0.3
  start_bridge
  wait_connected $((k + 1)) || fail "bridge did not reconnect after kill $k"
done
[[ $HIJACK == 409 ]] || fail "a second controller for a connected rig got $HIJACK, not 409"
NOAUTH=$(curl -s -o /dev/null -w '%{http_code}' "$BASE/v1/executions")
[[ $NOAUTH == 401 ]] || fail "GET /v1/executions without the token answered $NOAUTH"
# SIGTERM with an execution running (or about to): wait for one to start.
for _ in $(seq 100); do
  curl -s -H "$AUTH" "$BASE/v1/executions?rig=rig-a&limit=1" | grep -q '"state":"running"' && break
  sleep 0.02
done
touch "$OUT/stop-executions"
kill -INT "$WRK"; wait "$WRK" 2>/dev/null || true # wrk prints its tally on SIGINT
set +e; server_stop; RC3=$?; set -e
wait "$DRIVER" 2>/dev/null || true
kill -TERM "$BRIDGE" 2>/dev/null; wait "$BRIDGE" 2>/dev/null || true
[[ $RC3 -eq 0 ]] || fail "server exited $RC3 after SIGTERM (bridge phase)"
# The journal after the server is gone, then once more through a restarted server.
ACCEPTED=$(awk '$1 == 201 {print $2}' "$OUT/executions.txt" | sort -n)
python3 - "$JOURNAL" "$OUT/executions.txt" >"$OUT/journal-check.txt" <<'PY' || FAIL=1
import collections, json, sqlite3, sys
db = sqlite3.connect(sys.argv[1])
accepted = [int(l.split()[1]) for l in open(sys.argv[2]) if l.startswith("201 ")]
codes = collections.Counter(l.split()[0] for l in open(sys.argv[2]))
rows = {r[0]: r[1:] for r in db.execute("SELECT id, state, reason, frames_sent FROM executions")}
frames = dict(db.execute("SELECT execution, SUM(count) FROM frames GROUP BY execution"))
lost = [i for i in accepted if i not in rows]
# Journalled but answered 409: the rig's session ended between the journal
# insert and the start; recorded as aborted, never left open.
refused = {i: rows[i][1] for i in rows if i not in accepted}
unfinished = [i for i, r in rows.items() if r[0] not in ("completed", "stopped", "aborted")]
mismatch = [i for i, r in rows.items() if frames.get(i, 0) != r[2]]
states = collections.Counter(r[0] for r in rows.values())
reasons = collections.Counter((r[1] or "").split(":")[0] for r in rows.values() if r[0] == "aborted")
print(json.dumps({"accepted": len(accepted), "journalled": len(rows), "lost": len(lost),
                  "journalled_but_refused": refused,
                  "unfinished": len(unfinished), "frame_count_mismatch": len(mismatch),
                  "frames_journalled": sum(frames.values()), "states": states,
                  "abort_reasons": reasons, "execution_post_statuses": codes}))
bad_refused = [i for i, r in refused.items() if rows[i][0] != "aborted"]
sys.exit(1 if lost or unfinished or mismatch or bad_refused or not accepted else 0)
PY
cat "$OUT/journal-check.txt"
start_server "$OUT/bridge-restart.log" --journal "$JOURNAL"
LISTED=$(curl -s -H "$AUTH" "$BASE/v1/executions?limit=1000" | grep -o '"id":[0-9]*' | cut -d: -f2 | sort -n | uniq)
MISSING=$(comm -23 <(echo "$ACCEPTED") <(echo "$LISTED") | grep -c . || true)
echo "after a restart the server lists $(echo "$LISTED" | grep -c .) executions; accepted but missing: $MISSING"
[[ $MISSING -eq 0 ]] || fail "$MISSING accepted executions missing after a restart"
server_stop || fail "restarted server exit code $?"
grep -q '"event":"connected"' "$BLOG" || fail "no bridge connection logged"
LEAKS=$(cat "$LOG3" "$BLOG" "$OUT/bridge-restart.log" | grep -cF "$MUSCULOPLAN_BRIDGE_TOKEN" || true)
JLEAK=$(grep -caF "$MUSCULOPLAN_BRIDGE_TOKEN" "$JOURNAL" || true)
echo "token occurrences: logs $LEAKS, journal $JLEAK; second controller: $HIJACK; no token: $NOAUTH"
[[ $LEAKS -eq 0 && $JLEAK -eq 0 ]] || fail "the bridge token leaked (logs $LEAKS, journal $JLEAK)"
P=$(cat "$LOG3" "$BLOG" | grep -c panicked || true)
[[ $P -eq 0 ]] || fail "$P panics in the bridge phase logs"
grep STATUS_MIX "$OUT/wrk3.txt" | sed 's/^STATUS_MIX/planner load during the bridge phase:/'
python3 - "$OUT/wrk3.txt" <<'PY' || fail "dropped connections or unexpected 5xx during the bridge phase"
import json, sys
mix = json.loads(next(l for l in open(sys.argv[1]) if l.startswith("STATUS_MIX")).split(" ", 1)[1])
bad = [k for k, n in mix["errors"].items() if k != "status" and n]
bad += [s for s in mix["statuses"] if int(s) >= 500 and s not in ("503", "504")]
sys.exit(1 if bad else 0)
PY

if [[ $FAIL -eq 0 ]]; then echo "faults: all checks passed"; else echo "faults: FAILED (logs in $OUT)"; fi
exit $FAIL
