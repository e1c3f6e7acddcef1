#!/usr/bin/env bash
# Timing at the sink: how steadily a controller PC's sink receives
# set-points (figures in docs/bridge.md, "Timing at the sink").
#
#   scripts/sink_timing.sh                      # buffer on (the default depth)
#   JITTER_FRAMES=0 scripts/sink_timing.sh      # buffer off: written on arrival
#
# For each sink (a UDP socket, binary layout; the stdout sink, NDJSON piped
# into the receiver) and each rate, it runs one execution of a constant
# tension held for SECONDS on a local release server, streamed to a local
# `musculoplan bridge`, and a receiver (scripts/sink_timing.py) stamps each
# set-point on arrival and prints p50/p99/max of |interval - 1/rate| in ms
# (also without the intervals across a tick the server skipped). Targets:
# p99 <= 0.2 ms, max <= 1 ms. Timing belongs here, not in cargo tests.
#
# Environment (defaults in brackets):
#   SECONDS_HELD [60]      hold of each execution [s]
#   RATES ["500 1000"]     set-point rates [Hz]
#   SINKS ["udp stdout"]   sinks to measure
#   JITTER_FRAMES [3]      --jitter-frames of the bridge (0 = off)
#   WATCHDOG_MS [50]       --watchdog-ms of the bridge (raise it on a loaded
#                          machine, where stalls abort the executions)
#   SILENCE_MS [500]       --bridge-silence-ms of the server
#   SKIP_BUILD [0]         1 = use BIN as it is
#   BIN [target/release/musculoplan]
set -euo pipefail

SECONDS_HELD=${SECONDS_HELD:-60}
RATES=${RATES:-"500 1000"}
SINKS=${SINKS:-"udp stdout"}
JITTER_FRAMES=${JITTER_FRAMES:-3}
WATCHDOG_MS=${WATCHDOG_MS:-50}
SILENCE_MS=${SILENCE_MS:-500}
SKIP_BUILD=${SKIP_BUILD:-0}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BIN:-$ROOT/target/release/musculoplan}
RECEIVER=$ROOT/scripts/sink_timing.py
TOKEN=sink-timing-token-0123456789
export MUSCULOPLAN_BRIDGE_TOKEN=$TOKEN

command -v curl >/dev/null || { echo "needs curl" >&2; exit 1; }
command -v python3 >/dev/null || { echo "needs python3" >&2; exit 1; }
if [[ $SKIP_BUILD != 1 ]]; then
    (cd "$ROOT" && cargo build --release --locked --bin musculoplan)
fi

WORK=$(mktemp -d)
PIDS=()
stop() { # SIGTERM, then SIGKILL after 5 s
    local pid=$1
    kill -0 "$pid" 2>/dev/null || return 0
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || return 0; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
}
cleanup() {
    for pid in "${PIDS[@]}"; do stop "$pid"; done
    rm -rf "$WORK"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
field() { python3 -c "import json,sys; print(json.load(sys.stdin)$1)"; }

echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
PORT=$(free_port)
URL=http://127.0.0.1:$PORT
RUST_LOG=warn "$BIN" serve --listen "127.0.0.1:$PORT" --journal "$WORK/journal.sqlite3" \
    --bridge-silence-ms "$SILENCE_MS" \
    2>"$WORK/server.log" &
SERVER_PID=$!
PIDS+=("$SERVER_PID")
for _ in $(seq 100); do curl -sf -m 1 "$URL/healthz" >/dev/null && break; sleep 0.1; done
AUTH=(-H "Authorization: Bearer $TOKEN" -H 'Content-Type: application/json')

# Starts an execution on RIG once its bridge is connected; waits for its end.
run_execution() {
    local rig=$1 rate=$2 body id state
    body=$(printf '{"rig":"%s","tension":[20,20,20,20,20,20],"ramp":0.5,"hold":%s,"release":0.5,"rate_hz":%s}' \
        "$rig" "$SECONDS_HELD" "$rate")
    for _ in $(seq 100); do
        if id=$(curl -sf -m 5 "${AUTH[@]}" -d "$body" "$URL/v1/executions" | field '["id"]'); then
            break
        fi
        id=
        sleep 0.1
    done
    [[ -n $id ]] || { echo "execution on $rig did not start" >&2; return 1; }
    while :; do
        state=$(curl -sf -m 5 "${AUTH[@]}" "$URL/v1/executions/$id" | field '["state"]')
        [[ $state == pending || $state == running ]] || break
        sleep 0.5
    done
    echo "$id $state"
}

bridge() { # rig sink (exec: in the background, $! is the bridge itself)
    RUST_LOG=warn exec "$BIN" bridge --server "ws://127.0.0.1:$PORT" --rig "$1" --sink "$2" \
        --v-max 100 --jitter-frames "$JITTER_FRAMES" --watchdog-ms "$WATCHDOG_MS"
}

echo "== bridge --jitter-frames $JITTER_FRAMES --watchdog-ms $WATCHDOG_MS, ${SECONDS_HELD} s hold per run"
for sink in $SINKS; do
    for rate in $RATES; do
        rig=timing-$JITTER_FRAMES-$sink-$rate
        out=$WORK/$rig.json
        case $sink in
            udp)
                uport=$(free_port)
                python3 "$RECEIVER" udp "$uport" "$rate" >"$out" 2>"$WORK/$rig.receiver" &
                receiver=$!
                for _ in $(seq 50); do grep -q ready "$WORK/$rig.receiver" 2>/dev/null && break; sleep 0.1; done
                bridge "$rig" "udp://127.0.0.1:$uport" 2>"$WORK/$rig.bridge" &
                bridge_pid=$!
                ;;
            stdout)
                # The bridge is the pipe's writer: $! is the receiver.
                bridge "$rig" stdout 2>"$WORK/$rig.bridge" | python3 "$RECEIVER" stdin "$rate" >"$out" &
                receiver=$!
                bridge_pid=
                for _ in $(seq 50); do
                    bridge_pid=$(pgrep -n -f -- "--rig $rig " || true)
                    [[ -n $bridge_pid ]] && break
                    sleep 0.1
                done
                ;;
            *) echo "unknown sink $sink" >&2; exit 2 ;;
        esac
        PIDS+=("$bridge_pid")
        result=$(run_execution "$rig" "$rate")
        sleep 0.5
        stop "$bridge_pid"
        wait "$receiver" || true
        printf '%-6s %5s Hz  execution %s  load %s\n  %s\n' "$sink" "$rate" "$result" \
            "$(cut -d' ' -f1-3 /proc/loadavg)" "$(cat "$out")"
        grep -h '"event":"summary"' "$WORK/$rig.bridge" | sed 's/^/  bridge: /' || true
    done
done
