#!/usr/bin/env bash
# Timing at the sink: how steadily a controller PC's sink receives
# set-points (figures in docs/bridge.md, "Timing at the sink").
#
#   scripts/sink_timing.sh                      # as a lab runs it (see below)
#   JITTER_FRAMES=0 SINK_PRIORITY= scripts/sink_timing.sh   # buffer off, ordinary priority
#
# For each sink (a UDP socket, binary layout; the stdout sink, NDJSON on a
# Unix datagram socket the receiver hands the bridge as its standard output)
# and each rate, it runs one execution of a constant tension held for
# SECONDS on a local release server, streamed to a local `musculoplan
# bridge`, and a receiver (scripts/sink_timing.py) stamps each set-point
# twice (the kernel's receive stamp, which on the loopback and on a Unix
# socket is the sink's write, and the receiver's read) and prints p50, p99,
# p99.9 and max of |interval - 1/rate| in ms. Targets: p99 <= 0.2 ms,
# max <= 1 ms. Timing belongs here, not in cargo tests.
#
# Where the process may use SCHED_FIFO (root, or CAP_SYS_NICE), the bridge's
# sink thread runs at SINK_PRIORITY and the receiver at RECEIVER_PRIORITY,
# as a controller PC and a motor controller run their loops; and, where
# cyclictest (apt: rt-tests) is installed, it runs alongside each execution
# at OS_FLOOR_PRIORITY (below both) and reports the wake-up latency that the
# machine itself gives a real-time thread under the same load: the floor
# under any sleeping sink thread.
#
# Environment (defaults in brackets):
#   SECONDS_HELD [60]      hold of each execution [s]
#   RATES ["500 1000"]     set-point rates [Hz]
#   SINKS ["udp stdout"]   sinks to measure
#   JITTER_FRAMES [the bridge's default]  --jitter-frames (0 = off)
#   SINK_PRIORITY [80]     --sink-priority of the bridge (empty: ordinary)
#   SINK_SPIN_US [the bridge's default]   --sink-spin-us
#   RECEIVER_PRIORITY [70] SCHED_FIFO priority of the receiver (empty: ordinary)
#   OS_FLOOR [1]           1 = run cyclictest alongside, if installed
#   OS_FLOOR_PRIORITY [60]
#   WATCHDOG_MS [50]       --watchdog-ms of the bridge (raise it on a loaded
#                          machine, where stalls abort the executions)
#   SILENCE_MS [500]       --bridge-silence-ms of the server
#   SKIP_BUILD [0]         1 = use BIN as it is
#   BIN [target/release/musculoplan]
set -euo pipefail

SECONDS_HELD=${SECONDS_HELD:-60}
RATES=${RATES:-"500 1000"}
SINKS=${SINKS:-"udp stdout"}
JITTER_FRAMES=${JITTER_FRAMES-}
SINK_PRIORITY=${SINK_PRIORITY-80}
SINK_SPIN_US=${SINK_SPIN_US-}
RECEIVER_PRIORITY=${RECEIVER_PRIORITY-70}
OS_FLOOR=${OS_FLOOR:-1}
OS_FLOOR_PRIORITY=${OS_FLOOR_PRIORITY:-60}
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
source "$ROOT/scripts/lib/server.sh"
at_exit cleanup

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
field() { python3 -c "import json,sys; print(json.load(sys.stdin)$1)"; }

echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
PORT=$(free_port)
URL=http://127.0.0.1:$PORT
RUST_LOG=warn server_start "$WORK/server.log" "$BIN" serve --listen "127.0.0.1:$PORT" --journal "$WORK/journal.sqlite3" \
    --bridge-silence-ms "$SILENCE_MS"
AUTH=(-H "Authorization: Bearer $TOKEN" -H 'Content-Type: application/json')

# Starts an execution on RIG once its bridge is connected; waits for its end.
run_execution() {
    local rig=$1 rate=$2 body id state
    body=$(printf '{"rig":"%s","tension":[20,20,20,20,20,20],"ramp":0.5,"hold":%s,"release":0.5,"rate_hz":%s}' \
        "$rig" "$SECONDS_HELD" "$rate")
    for _ in $(seq 100); do
        if id=$(curl -sf -m 5 "${AUTH[@]}" -d "$body" "$URL/v1/executions" | field '["id"]' 2>/dev/null); then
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

# SCHED_FIFO where this process may use it; otherwise ordinary scheduling.
if ! chrt -f 1 true 2>/dev/null; then
    echo "SCHED_FIFO not permitted here: sink thread and receiver at ordinary priority" >&2
    SINK_PRIORITY= RECEIVER_PRIORITY= OS_FLOOR=0
fi
command -v cyclictest >/dev/null || OS_FLOOR=0
receiver() { # args of sink_timing.py
    if [[ -n $RECEIVER_PRIORITY ]]; then
        exec chrt -f "$RECEIVER_PRIORITY" python3 "$RECEIVER" "$@"
    fi
    exec python3 "$RECEIVER" "$@"
}
BRIDGE_FLAGS=(--v-max 100 --watchdog-ms "$WATCHDOG_MS")
[[ -n $JITTER_FRAMES ]] && BRIDGE_FLAGS+=(--jitter-frames "$JITTER_FRAMES")
[[ -n $SINK_PRIORITY ]] && BRIDGE_FLAGS+=(--sink-priority "$SINK_PRIORITY")
[[ -n $SINK_SPIN_US ]] && BRIDGE_FLAGS+=(--sink-spin-us "$SINK_SPIN_US")
bridge_command() { # rig sink
    BRIDGE=("$BIN" bridge --server "ws://127.0.0.1:$PORT" --rig "$1" --sink "$2" "${BRIDGE_FLAGS[@]}")
}
# Summarises a cyclictest histogram: the wake-up latency of a SCHED_FIFO
# thread sleeping 1 ms at a time (p50, p99, p99.9, max in ms; wake-ups
# later than 0.2 and 1 ms).
os_floor() {
    python3 - "$1" <<'PY'
import json, sys
hist = {}
for line in open(sys.argv[1]):
    parts = line.split()
    if len(parts) >= 2 and parts[0].isdigit():
        hist[int(parts[0])] = int(parts[1])
    elif line.startswith("# Max Latencies:"):
        top = int(line.split(":")[1].split()[0])
n = sum(hist.values())
def q(p):
    acc = 0
    for us in sorted(hist):
        acc += hist[us]
        if acc >= p * n:
            return us / 1000
print(json.dumps({"wakeups": n, "p50_ms": q(0.5), "p99_ms": q(0.99), "p999_ms": q(0.999),
                  "max_ms": top / 1000,
                  "over_0.2ms": sum(v for us, v in hist.items() if us > 200),
                  "over_1ms": sum(v for us, v in hist.items() if us > 1000)}))
PY
}

echo "== bridge ${BRIDGE_FLAGS[*]}, receiver priority ${RECEIVER_PRIORITY:-ordinary}, ${SECONDS_HELD} s hold per run"
for sink in $SINKS; do
    for rate in $RATES; do
        rig=timing-$sink-$rate
        out=$WORK/$rig.json
        case $sink in
            udp)
                uport=$(free_port)
                receiver udp "$uport" "$rate" >"$out" 2>"$WORK/$rig.receiver" &
                receiver=$!
                for _ in $(seq 50); do grep -q ready "$WORK/$rig.receiver" 2>/dev/null && break; sleep 0.1; done
                bridge_command "$rig" "udp://127.0.0.1:$uport"
                RUST_LOG=warn "${BRIDGE[@]}" 2>"$WORK/$rig.bridge" &
                bridge_pid=$!
                ;;
            stdout)
                # The receiver runs the bridge, its stdout on a socket, and
                # stops it when the recording ends.
                bridge_command "$rig" stdout
                RUST_LOG=warn receiver stdout "$rate" -- "${BRIDGE[@]}" >"$out" 2>"$WORK/$rig.bridge" &
                receiver=$!
                bridge_pid=$receiver
                ;;
            *) echo "unknown sink $sink" >&2; exit 2 ;;
        esac
        PIDS+=("$bridge_pid")
        floor=
        if [[ $OS_FLOOR == 1 ]]; then
            cyclictest -q -m -p "$OS_FLOOR_PRIORITY" -t 1 -i 1000 -D "$((SECONDS_HELD + 1))" \
                -h 100000 >"$WORK/$rig.cyclictest" 2>&1 &
            floor=$!
            PIDS+=("$floor")
        fi
        result=$(run_execution "$rig" "$rate")
        sleep 0.5
        [[ $sink == stdout ]] || stop "$bridge_pid"
        wait "$receiver" || true
        printf '%-6s %5s Hz  execution %s  load %s\n  %s\n' "$sink" "$rate" "$result" \
            "$(cut -d' ' -f1-3 /proc/loadavg)" "$(cat "$out")"
        grep -h '"event":"summary"' "$WORK/$rig.bridge" | sed 's/^/  bridge: /' || true
        grep -h '"event":"execution"' "$WORK/$rig.bridge" | grep -o '"sink_writes":{[^}]*}' |
            sed 's/^/  bridge, its own write timing: /' || true
        if [[ -n $floor ]]; then
            wait "$floor" || true
            echo "  os floor (cyclictest, SCHED_FIFO $OS_FLOOR_PRIORITY, 1 ms sleeps): $(os_floor "$WORK/$rig.cyclictest")"
        fi
    done
done
