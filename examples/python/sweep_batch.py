#!/usr/bin/env python3
"""Sweep goals over a grid with POST /v1/batch and write the metrics to CSV.

    python sweep_batch.py [--url URL] [--out sweep.csv] [--n 6] [--span 0.1]

Every goal of an n x n grid (side `span` metres, centred on the Fig. 4 goal,
same start) is planned with each method; the requests go in batches of at
most 64, the server's limit. One CSV row per goal and method: goal_x,
goal_y, method, final_error, max_deviation, settling_time (metres and
seconds; settling_time empty if it never settled), and error (the server's
error code when that request failed, e.g. an unstable goal; the other
columns are then empty).
"""

from __future__ import annotations

import csv
import itertools

from musculoplan_client import ApiError, Client, for_method, parser, run

MAX_BATCH = 64  # POST /v1/batch takes 1-64 requests
FIELDS = ["goal_x", "goal_y", "method", "final_error", "max_deviation", "settling_time", "error"]


def grid(center, span, n):
    if n == 1:
        return [tuple(center)]
    step = span / (n - 1)
    offsets = [-span / 2 + i * step for i in range(n)]
    return [
        (round(center[0] + dx, 6), round(center[1] + dy, 6))
        for dy, dx in itertools.product(offsets, offsets)
    ]


def main(args) -> None:
    client = Client(args.url)
    preset = client.get("/v1/scenarios/fig4")
    # The metrics are measured on a fine grid whatever the output step; a
    # coarse one keeps each answer small (a sweep needs no trajectories).
    preset["simulate"] = {"duration": 5.0, "dt": 0.05}
    methods = args.methods.split(",")
    jobs = [
        (goal, method)
        for goal in grid(preset["goal"], args.span, args.n)
        for method in methods
    ]
    plan_requests = [dict(for_method(preset, method), goal=list(goal)) for goal, method in jobs]

    results = []
    for i in range(0, len(plan_requests), MAX_BATCH):
        chunk = plan_requests[i : i + MAX_BATCH]
        answer = client.post("/v1/batch", {"requests": chunk})
        if len(answer.get("results", [])) != len(chunk):
            raise ApiError(f"batch of {len(chunk)} came back with {len(answer.get('results', []))} results")
        results.extend(answer["results"])
        print(f"batch {i // MAX_BATCH + 1}: {len(chunk)} requests")

    failed = 0
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for (goal, method), result in zip(jobs, results):
            row = {"goal_x": goal[0], "goal_y": goal[1], "method": method}
            if "error" in result:
                # One request's failure is its own slot; the others stand.
                failed += 1
                row["error"] = result["error"]["code"]
            else:
                m = result["metrics"]
                row.update(
                    final_error=m["final_error"],
                    max_deviation=m["max_deviation"],
                    settling_time="" if m["settling_time"] is None else m["settling_time"],
                    error="",
                )
            w.writerow(row)
    print(f"wrote {args.out}: {len(jobs)} rows ({failed} failed requests)")
    if failed == len(jobs):
        raise ApiError("every request of the sweep failed")


if __name__ == "__main__":
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--out", default="sweep.csv", help="CSV to write (default: %(default)s)")
    p.add_argument("--n", type=int, default=6, help="goals per grid side (default: %(default)s)")
    p.add_argument("--span", type=float, default=0.1, help="grid side [m] (default: %(default)s)")
    p.add_argument(
        "--methods",
        default="shaped,conventional",
        help="comma-separated methods: shaped, conventional, tracking (default: %(default)s)",
    )
    a = p.parse_args()
    if a.n < 1:
        p.error("--n must be at least 1")
    run(main, a)
