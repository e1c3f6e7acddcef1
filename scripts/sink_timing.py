#!/usr/bin/env python3
"""Receiver of scripts/sink_timing.sh: timestamps every set-point a
`musculoplan bridge` sink delivers and prints how steady their rate was.

    sink_timing.py udp PORT RATE_HZ             # binary UDP datagrams on 127.0.0.1:PORT
    sink_timing.py stdout RATE_HZ -- BRIDGE...  # runs the bridge, its stdout sink's NDJSON

For the stdout sink the receiver runs the bridge itself, with standard
output on one end of a Unix datagram socket pair instead of a pipe: each
line the sink writes (one write per line) is one datagram, and the kernel
stamps it as it is written, which a pipe cannot. The receiver stops the
bridge (SIGTERM) when its recording ends.

Two clocks stamp each frame:
- "kernel": the kernel's receive timestamp (SO_TIMESTAMPNS). On the
  loopback and on a Unix socket the datagram is received inside the
  writer's own system call, so this is the instant the sink wrote it,
  whatever the receiver's scheduling; on a wire it is the arrival at the
  receiving host.
- "read": time.perf_counter_ns() as soon as the receiver's read returns,
  which adds this process's wake-up latency.

Only frames from the server (source 0 / "server") of one execution count;
the statistic is |interval - 1/rate| between consecutive ones. Intervals
across a tick the server skipped (its `t` advanced by more than 1.5
periods) are reported separately: no re-timing at the sink can fill them.
Prints one JSON object. Exits at end of input (stdin) or after 2 s without
a datagram once frames have arrived (udp).
"""

import gc
import json
import signal
import socket
import struct
import subprocess
import sys
import time

# Linux's value; Python exposes the name only on some builds.
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)


def stamped(sock):
    """Receives datagrams with their kernel stamps until `sock` times out."""
    sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    got = []
    clock = time.perf_counter_ns
    while True:
        try:
            data, ancillary, _, _ = sock.recvmsg(2048, 64)
        except socket.timeout:
            return got
        read = clock()
        kernel = None
        for level, kind, value in ancillary:
            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS:
                sec, nsec = struct.unpack("qq", value[:16])
                kernel = sec * 1_000_000_000 + nsec
        got.append(({"kernel": kernel, "read": read}, data))
        if len(got) == 2:
            # The bridge's startup set-point came first; the execution's
            # frames follow, and 2 s without one ends the recording.
            sock.settimeout(2.0)


def receive_udp(port):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(120.0)
    print("ready", file=sys.stderr, flush=True)
    frames = []
    for stamps, data in stamped(sock):
        if len(data) != 60 or data[:4] != b"MPBF":
            continue
        source = data[7]
        (t,) = struct.unpack_from("<d", data, 24)
        frames.append((stamps, t, source == 0))
    return frames


def receive_stdout(command):
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    ours.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    bridge = subprocess.Popen(command, stdout=theirs)
    theirs.close()
    ours.settimeout(120.0)
    got = stamped(ours)
    # The recording is over: the bridge, whose lifetime is ours, stops.
    bridge.send_signal(signal.SIGTERM)
    try:
        bridge.wait(timeout=10)
    except subprocess.TimeoutExpired:
        bridge.kill()
        bridge.wait()
    frames, rest = [], b""
    for stamps, data in got:
        *lines, rest = (rest + data).split(b"\n")
        for line in lines:
            try:
                f = json.loads(line)
            except ValueError:
                continue
            frames.append((stamps, float(f["t"]), f.get("source") == "server"))
    return frames


def quantile(sorted_values, q):
    if not sorted_values:
        return float("nan")
    i = min(len(sorted_values) - 1, int(q * len(sorted_values)))
    return sorted_values[i]


def stats(errors):
    errors = sorted(errors)
    return {
        "n": len(errors),
        "p50_ms": quantile(errors, 0.50),
        "p99_ms": quantile(errors, 0.99),
        "p999_ms": quantile(errors, 0.999),
        "max_ms": errors[-1] if errors else float("nan"),
        "over_0.2ms": sum(e > 0.2 for e in errors),
        "over_1ms": sum(e > 1.0 for e in errors),
    }


def measure(server, clock, period):
    all_errors, steady, skipped = [], [], 0
    for (s0, t0, _), (s1, t1, _) in zip(server, server[1:]):
        error = abs((s1[clock] - s0[clock]) * 1e-9 - period) * 1e3
        all_errors.append(error)
        if t1 - t0 > 1.5 * period:
            skipped += 1
        else:
            steady.append(error)
    return {
        "all": stats(all_errors),
        "skipped_ticks": skipped,
        "without_skipped": stats(steady),
    }


def main():
    mode = sys.argv[1]
    gc.disable()
    if mode == "udp":
        rate = float(sys.argv[3])
        frames = receive_udp(int(sys.argv[2]))
    else:
        rate = float(sys.argv[2])
        frames = receive_stdout(sys.argv[sys.argv.index("--") + 1 :])
    server = [f for f in frames if f[2]]
    clocks = [c for c in ("kernel", "read") if server and server[0][0].get(c) is not None]
    result = {"frames": len(server)}
    for clock in clocks:
        result[clock] = measure(server, clock, 1.0 / rate)
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
