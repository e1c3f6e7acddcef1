#!/usr/bin/env bash
# Load test of the HTTP service against its performance targets (figures in
# docs/benchmarks.md).
#
#   scripts/loadtest.sh                # build the release server, run, print the figures
#   PROFILE=mixed scripts/loadtest.sh  # small plans alone, then beside running studies
#
# What it does, bounded in time (about DURATION + WARMUP + 40 s after the build):
#   1. installs wrk, curl and jq with apt-get when they are missing;
#   2. builds `musculoplan` in release mode and starts `musculoplan serve` on
#      127.0.0.1 with port 0 (the kernel picks a free port; the server logs it);
#   3. reads the server's RSS (VmRSS/VmHWM of /proc/PID/status) while idle;
#   4. runs wrk for a fixed duration with a fixed number of connections against
#      POST /v1/plan (shaped Fig. 4, simulated 3 s at dt = 0.01), sampling RSS,
#      and prints requests/s, latency p50/p90/p99/max, non-2xx responses and
#      socket errors;
#   5. times POST /v1/batch holding the nine paper presets exactly as
#      GET /v1/scenarios returns them (each simulated 5 s at 1 ms, ~4 MB of
#      JSON back), then the same nine with "simulate": false, then simulated
#      like the /v1/plan load (3 s at dt = 0.01), BATCH_RUNS times each
#      with curl (server plus transfer time, from curl's own clock: no
#      process start-up);
#   6. stops the server (SIGTERM, then SIGKILL after 10 s) and exits.
# With PROFILE=mixed, steps 4-5 are replaced by the lanes' check
# (docs/reliability.md, "Lanes"): wrk with MIXED_CONNECTIONS connections posts
# small plans (Fig. 4, "simulate": false) for DURATION alone, then again while
# STUDIES curl loops post 1,000-plant studies to /v1/robustness back to back;
# it prints the small plans' latency percentiles both times and the studies'
# statuses.
#
# Environment (defaults in brackets):
#   DURATION [15s] WARMUP [3s] CONNECTIONS [32] THREADS [2]  wrk's settings
#   BATCH_RUNS [50]                                           timed batch requests
#   WORKERS []        --workers of the server (default: the number of cores + 1)
#   PROFILE [plan]    plan, or mixed (small plans beside studies)
#   STUDIES [2] MIXED_CONNECTIONS [2]                         the mixed profile's load
#   SERVER_LOG [info] RUST_LOG of the server (its default, info, logs one line per request;
#                     "warn,musculoplan=info" keeps only the start-up line the script reads)
#   SKIP_BUILD [0]    1 = use target/release/musculoplan as it is
#   BIN [target/release/musculoplan]
set -euo pipefail

DURATION=${DURATION:-15s}
WARMUP=${WARMUP:-3s}
CONNECTIONS=${CONNECTIONS:-32}
THREADS=${THREADS:-2}
BATCH_RUNS=${BATCH_RUNS:-50}
WORKERS=${WORKERS:-}
SERVER_LOG=${SERVER_LOG:-info}
SKIP_BUILD=${SKIP_BUILD:-0}
PROFILE=${PROFILE:-plan}
STUDIES=${STUDIES:-2}
MIXED_CONNECTIONS=${MIXED_CONNECTIONS:-2}
[[ $PROFILE == plan || $PROFILE == mixed ]] || { echo "PROFILE must be plan or mixed, not $PROFILE" >&2; exit 2; }

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BIN:-$ROOT/target/release/musculoplan}
BODY='{"start":[0.2,0.4],"goal":[-0.2,0.2],"simulate":{"duration":3.0,"dt":0.01}}'

need() {
    local missing=()
    for tool in "$@"; do command -v "$tool" >/dev/null 2>&1 || missing+=("$tool"); done
    if ((${#missing[@]})); then
        echo "installing ${missing[*]} (apt-get)" >&2
        if ! apt-get install -y "${missing[@]}" >/dev/null 2>&1; then
            apt-get update >/dev/null 2>&1 || true
            apt-get install -y "${missing[@]}" >/dev/null
        fi
    fi
}
need wrk curl jq

if [[ $SKIP_BUILD != 1 ]]; then
    (cd "$ROOT" && cargo build --release --bin musculoplan)
fi

WORK=$(mktemp -d)
SAMPLER_PID=
source "$ROOT/scripts/lib/server.sh"
at_exit '[[ -z $SAMPLER_PID ]] || kill "$SAMPLER_PID" 2>/dev/null'
at_exit 'rm -rf "$WORK"'

mem() { # VmRSS and VmHWM of the server, in MiB
    awk '/^VmRSS|^VmHWM/ {printf "%s %.1f MiB  ", $1, $2 / 1024} END {print ""}' "/proc/$server_pid/status"
}
rss_kib() { awk '/^VmRSS/ {print $2}' "/proc/$server_pid/status"; }
# User + system CPU time of the server so far, in clock ticks (fields 14 and 15
# of /proc/PID/stat; the command name in field 2 has no spaces here).
cpu_ticks() { awk '{print $14 + $15}' "/proc/$server_pid/stat"; }
TICKS=$(getconf CLK_TCK)
# Busy and total clock ticks of the whole machine (first line of /proc/stat).
machine_ticks() { awk '/^cpu / {busy = $2 + $3 + $4 + $7 + $8; print busy, busy + $5 + $6}' /proc/stat; }

echo "== machine"
echo "nproc: $(nproc); CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"

server_args=(serve --listen 127.0.0.1:0)
if [[ -n $WORKERS ]]; then server_args+=(--workers "$WORKERS"); fi
RUST_LOG=$SERVER_LOG server_start "$WORK/server.log" "$BIN" "${server_args[@]}"
URL=$url
echo "server: pid $server_pid at $URL, $(grep -o 'workers=[0-9]*' "$WORK/server.log" | head -1), RUST_LOG=$SERVER_LOG"
echo "idle after start:   $(mem)"

# One checked request: the load below must be answering real plans.
code=$(curl -s -m 10 -o "$WORK/plan.json" -w '%{http_code}' -H 'Content-Type: application/json' \
    --data-binary "$BODY" "$URL/v1/plan")
[[ $code == 200 ]] || { echo "POST /v1/plan answered $code: $(head -c 300 "$WORK/plan.json")" >&2; exit 1; }
echo "POST /v1/plan: 200, $(wc -c <"$WORK/plan.json") bytes, $(jq '.simulation.t | length' "$WORK/plan.json") samples, optimizer $(jq -c '{status: .optimizer.status, objective: .optimizer.objective}' "$WORK/plan.json")"

# A wrk script posting $1 that prints one SUMMARY line labelled $2.
wrk_script() {
    cat <<EOF
wrk.method = "POST"
wrk.body = '$1'
wrk.headers["Content-Type"] = "application/json"

function done(summary, latency, requests)
  local e = summary.errors
  io.write(string.format("SUMMARY $2 requests=%d rps=%.1f p50_ms=%.3f p90_ms=%.3f p99_ms=%.3f max_ms=%.3f non2xx=%d socket_errors=%d\n",
    summary.requests, summary.requests / (summary.duration / 1e6),
    latency:percentile(50) / 1e3, latency:percentile(90) / 1e3, latency:percentile(99) / 1e3,
    latency.max / 1e3, e.status, e.connect + e.read + e.write + e.timeout))
end
EOF
}

if [[ $PROFILE == mixed ]]; then
    SMALL='{"start":[0.2,0.4],"goal":[-0.2,0.2],"simulate":false}'
    STUDY='{"start":[0.2,0.4],"goal":[-0.2,0.2],"robustness":{"samples":1000,"seed":1}}'
    wrk_script "$SMALL" small-alone >"$WORK/small-alone.lua"
    wrk_script "$SMALL" small-beside-studies >"$WORK/small-studies.lua"
    echo
    echo "== mixed: small plans (Fig. 4, simulate false), wrk -t1 -c$MIXED_CONNECTIONS -d$DURATION --latency"
    timeout 120 wrk -t1 -c"$MIXED_CONNECTIONS" -d"$WARMUP" -s "$WORK/small-alone.lua" "$URL/v1/plan" >/dev/null
    echo "-- alone"
    timeout 300 wrk -t1 -c"$MIXED_CONNECTIONS" -d"$DURATION" --latency --timeout 5s \
        -s "$WORK/small-alone.lua" "$URL/v1/plan" | grep '^SUMMARY'
    echo "-- beside $STUDIES loops of 1,000-plant studies (POST /v1/robustness back to back)"
    LOOP_PIDS=()
    for k in $(seq "$STUDIES"); do
        (while :; do
            curl -s -m 120 -o /dev/null -w '%{http_code} %{time_total}\n' -H 'Content-Type: application/json' \
                --data-binary "$STUDY" "$URL/v1/robustness" || break
        done) >"$WORK/studies-$k.txt" &
        LOOP_PIDS+=($!)
    done
    at_exit 'for p in "${LOOP_PIDS[@]}"; do kill "$p" 2>/dev/null; done'
    until curl -s "$URL/readyz" | jq -e '.lanes.study.busy > 0' >/dev/null; do sleep 0.05; done
    echo "readyz with a study running: $(curl -s -w ' %{http_code}' "$URL/readyz")"
    timeout 300 wrk -t1 -c"$MIXED_CONNECTIONS" -d"$DURATION" --latency --timeout 5s \
        -s "$WORK/small-studies.lua" "$URL/v1/plan" | grep '^SUMMARY'
    for p in "${LOOP_PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
    wait "${LOOP_PIDS[@]}" 2>/dev/null || true
    cat "$WORK"/studies-*.txt | awk '{n[$1]++; if ($1 == 200) {t += $2; ok++}} END {
        printf "SUMMARY studies"; for (c in n) printf " http_%s=%d", c, n[c]
        if (ok) printf " mean_200_s=%.2f", t / ok; print "" }'
    echo "idle after load:    $(mem)"
    echo "load at end: $(cut -d' ' -f1-3 /proc/loadavg)"
    exit 0
fi

cat >"$WORK/plan.lua" <<EOF
wrk.method = "POST"
wrk.body = '$BODY'
wrk.headers["Content-Type"] = "application/json"

function done(summary, latency, requests)
  local e = summary.errors
  io.write(string.format("SUMMARY requests=%d duration_s=%.3f rps=%.1f p50_ms=%.3f p90_ms=%.3f p99_ms=%.3f max_ms=%.3f non2xx=%d connect=%d read=%d write=%d timeout=%d\n",
    summary.requests, summary.duration / 1e6, summary.requests / (summary.duration / 1e6),
    latency:percentile(50) / 1e3, latency:percentile(90) / 1e3, latency:percentile(99) / 1e3,
    latency.max / 1e3, e.status, e.connect, e.read, e.write, e.timeout))
end
EOF

echo
echo "== warm-up: wrk -t$THREADS -c$CONNECTIONS -d$WARMUP (not reported)"
timeout 120 wrk -t"$THREADS" -c"$CONNECTIONS" -d"$WARMUP" -s "$WORK/plan.lua" "$URL/v1/plan" >/dev/null

echo
echo "== POST /v1/plan: wrk -t$THREADS -c$CONNECTIONS -d$DURATION --latency (shaped Fig. 4, simulate 3 s at dt = 0.01)"
(while kill -0 "$server_pid" 2>/dev/null; do rss_kib; sleep 0.5; done) >"$WORK/rss.txt" &
SAMPLER_PID=$!
cpu0=$(cpu_ticks)
read -r mbusy0 mtotal0 < <(machine_ticks)
timeout 300 wrk -t"$THREADS" -c"$CONNECTIONS" -d"$DURATION" --latency --timeout 5s \
    -s "$WORK/plan.lua" "$URL/v1/plan" | tee "$WORK/wrk.txt"
cpu1=$(cpu_ticks)
read -r mbusy1 mtotal1 < <(machine_ticks)
kill "$SAMPLER_PID" 2>/dev/null || true
wait "$SAMPLER_PID" 2>/dev/null || true
SAMPLER_PID=
# CPU per request is the load-independent figure: on a machine shared with
# other work, requests/s falls with the CPU left over, CPU per request does not.
awk -v c0="$cpu0" -v c1="$cpu1" -v hz="$TICKS" -v ncpu="$(nproc)" \
    -v mb="$((mbusy1 - mbusy0))" -v mt="$((mtotal1 - mtotal0))" '/^SUMMARY/ {
    for (i = 2; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
    cpu = (c1 - c0) / hz
    printf "SUMMARY server_cpu_s=%.2f cpu_per_request_ms=%.3f server_cores=%.2f machine_busy_cores=%.2f (of %d; the rest of the busy time is wrk and other processes)\n",
        cpu, 1000 * cpu / v["requests"], cpu / v["duration_s"], ncpu * mb / mt, ncpu }' "$WORK/wrk.txt"
echo "RSS under load: max sampled VmRSS $(sort -n "$WORK/rss.txt" | tail -1 | awk '{printf "%.1f MiB", $1 / 1024}'); $(mem)"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"

# Times BATCH_RUNS sequential POSTs of the batch body in file $2 (after one
# warm-up request), labelled $1, from curl's own clock.
time_batch() {
    local label=$1 body=$2 out code secs size
    : >"$WORK/batch-times.txt"
    for i in $(seq 0 "$BATCH_RUNS"); do
        out=$(curl -s -m 30 -o "$WORK/batch-out.json" -w '%{http_code} %{time_total} %{size_download}' \
            -H 'Content-Type: application/json' --data-binary @"$body" "$URL/v1/batch")
        read -r code secs size <<<"$out"
        [[ $code == 200 ]] || { echo "POST /v1/batch answered $code" >&2; exit 1; }
        ((i == 0)) || echo "$secs" >>"$WORK/batch-times.txt"
    done
    local errors
    errors=$(jq '[.results[] | select(.error != null)] | length' "$WORK/batch-out.json")
    echo "response: $size bytes, $(jq '.results | length' "$WORK/batch-out.json") results, $errors errors"
    sort -g "$WORK/batch-times.txt" | awk -v label="$label" '{t[NR] = $1 * 1000} END {
        printf "SUMMARY batch=%s runs=%d median_ms=%.2f p10_ms=%.2f p90_ms=%.2f min_ms=%.2f max_ms=%.2f\n",
            label, NR, t[int((NR + 1) / 2)], t[int(NR * 0.1) + 1], t[int(NR * 0.9)], t[1], t[NR]}'
}

echo
echo "== POST /v1/batch: the 9 presets of GET /v1/scenarios, $BATCH_RUNS sequential requests (curl time_total)"
curl -sf -m 10 "$URL/v1/scenarios" | jq -c '{requests: [.[]]}' >"$WORK/batch.json"
echo "request: $(jq '.requests | length' "$WORK/batch.json") plans as preset (default simulation: 5 s at 1 ms), $(wc -c <"$WORK/batch.json") bytes"
time_batch presets "$WORK/batch.json"
echo "the same 9 plans with \"simulate\": false (planning only)"
jq -c '{requests: [.requests[] | .simulate = false]}' "$WORK/batch.json" >"$WORK/batch-nosim.json"
time_batch presets-no-sim "$WORK/batch-nosim.json"
echo "the same 9 plans simulated like the /v1/plan load above (3 s at dt = 0.01)"
jq -c '{requests: [.requests[] | .simulate = {duration: 3.0, dt: 0.01}]}' "$WORK/batch.json" >"$WORK/batch-3s.json"
time_batch presets-3s-10ms "$WORK/batch-3s.json"
echo "idle after load:    $(mem)"
echo "load at end: $(cut -d' ' -f1-3 /proc/loadavg)"
