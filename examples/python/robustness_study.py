#!/usr/bin/env python3
"""Run a Monte Carlo robustness study of Fig. 4 and print its table.

    python robustness_study.py [--url URL] [--samples 100] [--seed 1] [--json FILE]

POST /v1/robustness runs each method's tension, planned on the nominal arm,
on `samples` seeded random plants (1 mm attachment error by default) and
answers percentiles of the metrics. Printed per method: the final error's
p50 and p90 beside the linearised prediction `drift_per_mm` (rest-point
drift per mm of attachment error) and its Monte Carlo counterpart
`final_error_rms_per_mm`. --json also writes those numbers to a file.
"""

from __future__ import annotations

import json

from musculoplan_client import ApiError, Client, finite, parser, run

MM = 1e3


def mm(x) -> str:
    return "-" if x is None else f"{x * MM:.4f}"


def main(args) -> None:
    client = Client(args.url)
    request = client.get("/v1/scenarios/fig4")
    request["robustness"] = {"samples": args.samples, "seed": args.seed}
    report = client.post("/v1/robustness", request)

    studies = report["methods"]
    if not studies:
        raise ApiError("the study answered no method")
    print(f"{report['samples']} plants, seed {report['seed']}")
    print(
        f"{'method':13s} {'p50 [mm]':>10s} {'p90 [mm]':>10s} "
        f"{'drift_per_mm':>13s} {'MC rms/mm':>10s} {'converged':>9s} {'failed':>6s}"
    )
    summary = {}
    for method, s in studies.items():
        fe = s["final_error"] or {}
        row = {
            "p50": fe.get("p50"),
            "p90": fe.get("p90"),
            "drift_per_mm": s["drift_per_mm"],
            "final_error_rms_per_mm": s["final_error_rms_per_mm"],
            "convergence_rate": s["convergence_rate"],
            "failed": len(s["failed"]),
        }
        summary[method] = row
        # drift_per_mm is metres per mm: times 1e3, mm per mm.
        print(
            f"{method:13s} {mm(row['p50']):>10s} {mm(row['p90']):>10s} "
            f"{mm(row['drift_per_mm']):>13s} {mm(row['final_error_rms_per_mm']):>10s} "
            f"{row['convergence_rate']:>9.2f} {row['failed']:>6d}"
        )
        if not (finite(row["p50"]) and finite(row["p90"])):
            raise ApiError(f"{method}: no finite final-error percentiles (no plant was simulated)")
    print("(drift_per_mm and MC rms/mm: mm of rest-point drift per mm of attachment error)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"samples": report["samples"], "seed": report["seed"], "methods": summary}, f, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=100, help="random plants (default: %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="seed of the plants (default: %(default)s)")
    p.add_argument("--json", help="also write the table as JSON to this file")
    run(main, p.parse_args())
