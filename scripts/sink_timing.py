#!/usr/bin/env python3
"""Receiver of scripts/sink_timing.sh: timestamps every set-point a
`musculoplan bridge` sink delivers and prints how steady their rate was.

    sink_timing.py udp PORT RATE_HZ     # binary UDP datagrams on 127.0.0.1:PORT
    sink_timing.py stdin RATE_HZ        # the stdout sink's NDJSON, piped in

Each frame is stamped with time.perf_counter_ns() as soon as it is read.
Only frames from the server (source 0 / "server") of one execution count;
the statistic is |interval - 1/rate| between consecutive ones. Intervals
across a tick the server skipped (its `t` advanced by more than 1.5
periods) are reported separately: no re-timing at the sink can fill them.
Prints one JSON object. Exits at end of input (stdin) or after 2 s without
a datagram once frames have arrived (udp).
"""

import gc
import json
import os
import socket
import struct
import sys
import time


def receive_udp(port):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    sock.bind(("127.0.0.1", port))
    print("ready", file=sys.stderr, flush=True)
    got = []
    sock.settimeout(120.0)
    clock = time.perf_counter_ns
    while True:
        try:
            data = sock.recv(2048)
        except socket.timeout:
            break
        got.append((clock(), data))
        sock.settimeout(2.0)
    frames = []
    for at, data in got:
        if len(data) != 60 or data[:4] != b"MPBF":
            continue
        source = data[7]
        (t,) = struct.unpack_from("<d", data, 24)
        frames.append((at, t, source == 0))
    return frames


def receive_stdin():
    # os.read returns as soon as the pipe holds data: lines that come in one
    # read arrived together, and share its stamp.
    got = []
    clock = time.perf_counter_ns
    fd = sys.stdin.fileno()
    while True:
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            break
        got.append((clock(), chunk))
    frames, rest = [], b""
    for at, chunk in got:
        *lines, rest = (rest + chunk).split(b"\n")
        for line in lines:
            try:
                f = json.loads(line)
            except ValueError:
                continue
            frames.append((at, float(f["t"]), f.get("source") == "server"))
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
        "max_ms": errors[-1] if errors else float("nan"),
    }


def main():
    mode = sys.argv[1]
    rate = float(sys.argv[-1])
    gc.disable()
    frames = receive_udp(int(sys.argv[2])) if mode == "udp" else receive_stdin()
    server = [f for f in frames if f[2]]
    period = 1.0 / rate
    all_errors, steady, skipped = [], [], 0
    for (a0, t0, _), (a1, t1, _) in zip(server, server[1:]):
        error = abs((a1 - a0) * 1e-9 - period) * 1e3
        all_errors.append(error)
        if t1 - t0 > 1.5 * period:
            skipped += 1
        else:
            steady.append(error)
    print(
        json.dumps(
            {
                "frames": len(server),
                "all": stats(all_errors),
                "skipped_ticks": skipped,
                "without_skipped": stats(steady),
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
