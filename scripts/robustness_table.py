#!/usr/bin/env python3
"""Prints the robustness table of docs/robustness.md: every paper scenario at
several attachment errors and at an inertial error, every method
(conventional, shaped, tracking), the Monte Carlo final error beside the
linearised prediction.

    cargo build --release
    scripts/robustness_table.py target/release/musculoplan 500 > table.md

Runs `musculoplan robustness` once per scenario and perturbation (seed 1,
the default 5 s simulation at 10 ms output)."""
import json
import subprocess
import sys

binary = sys.argv[1] if len(sys.argv) > 1 else "target/release/musculoplan"
samples = int(sys.argv[2]) if len(sys.argv) > 2 else 500
names = ["fig4"] + [f"table3-{c}" for c in "abcdefgh"]
perturbations = [
    ("σ = 0.25 mm", {"attachment": 0.00025}),
    ("σ = 0.5 mm", {"attachment": 0.0005}),
    ("σ = 1 mm", {"attachment": 0.001}),
    ("σ = 2 mm", {"attachment": 0.002}),
    ("10 % inertial", {"attachment": 0.0, "mass": 0.1, "inertia": 0.1}),
    ("20 % inertial", {"attachment": 0.0, "mass": 0.2, "inertia": 0.2}),
]


def run(request):
    out = subprocess.run([binary, "robustness"], input=json.dumps(request),
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"musculoplan robustness failed: {out.stdout}{out.stderr}")
    return json.loads(out.stdout)


print("| scenario | errors | method | converged | final error p50 / p90 / max [mm] | "
      "bulge p50 [mm] | MC RMS final error per mm σ | linearised drift per mm | failed |")
print("|---|---|---|---|---|---|---|---|---|")
for name in names:
    preset = json.loads(subprocess.run([binary, "scenarios", name], capture_output=True,
                                       text=True, check=True).stdout)
    for label, pert in perturbations:
        request = dict(preset)
        request["simulate"] = {"duration": 5.0, "dt": 0.01}
        request["robustness"] = {"samples": samples, "seed": 1, "perturbation": pert,
                                 "methods": ["conventional", "shaped", "tracking"]}
        report = run(request)
        for method in ["conventional", "shaped", "tracking"]:
            s = report["methods"][method]
            fe = s["final_error"] or {}
            md = s["max_deviation"] or {}
            mc = s["final_error_rms_per_mm"]
            lin = s["drift_per_mm"]
            print(f"| {name} | {label} | {method} | {100 * s['convergence_rate']:.0f} % | "
                  f"{1e3 * fe.get('p50', float('nan')):.2f} / {1e3 * fe.get('p90', float('nan')):.2f} / "
                  f"{1e3 * fe.get('max', float('nan')):.2f} | {1e3 * md.get('p50', float('nan')):.1f} | "
                  f"{'—' if mc is None else f'{1e3 * mc:.1f} mm'} | "
                  f"{'—' if lin is None else f'{1e3 * lin:.1f} mm'} | {len(s['failed'])} |")
