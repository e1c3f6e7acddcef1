#!/usr/bin/env python3
"""Prints the drift-aware shaping table of docs/robustness.md: at every paper
scenario, the conventional tension and the shaped optimum without and with
`max_sensitivity` (relative to the conventional tension's certified drift),
with both solvers; bulge against rest-point drift, and a Monte Carlo check.

    cargo build --release
    scripts/pareto_table.py target/release/musculoplan 200 > pareto.md

Each row is one `musculoplan plan` (5 s simulation at 10 ms output) and one
`musculoplan robustness` of that method alone (seed 1, σ = 0.5 mm per
attachment coordinate, `samples` plants)."""
import json
import subprocess
import sys

binary = sys.argv[1] if len(sys.argv) > 1 else "target/release/musculoplan"
samples = int(sys.argv[2]) if len(sys.argv) > 2 else 200
names = ["fig4"] + [f"table3-{c}" for c in "abcdefgh"]
factors = [None, 2.0, 1.5, 1.2, 1.0]
sigma = 0.0005


def run(command, request):
    out = subprocess.run([binary, command], input=json.dumps(request),
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return None, json.loads(out.stdout)["error"]
    return json.loads(out.stdout), None


def row(name, label, solver, request, method):
    plan, error = run("plan", request)
    if error is not None:
        print(f"| {name} | {label} | {solver} | {error['code']}: {error['field']} | | | | | |")
        return
    study, error = run("robustness", {
        **request,
        "robustness": {"samples": samples, "seed": 1, "methods": [method],
                       "perturbation": {"attachment": sigma}},
    })
    s = study["methods"][method]
    fe = s["final_error"] or {}
    m = plan["metrics"]
    sens = plan["sensitivity"]
    f = plan["optimizer"].get("first_stage_objective") or plan["optimizer"]["objective"]
    print(f"| {name} | {label} | {solver} | {1e3 * m['max_deviation']:.1f} | "
          f"{1e3 * m['final_error']:.3f} | {f:.4f} | {1e3 * sens['drift_per_mm']:.1f} | "
          f"{1e3 * sens['certified_per_mm']:.1f} | "
          f"{1e3 * fe.get('p50', float('nan')):.1f} / {1e3 * fe.get('p90', float('nan')):.1f} |")


print("| scenario | tension | solver | bulge [mm] | final error [mm] | Eq. (17) f* [N m] | "
      "linearised drift [mm per mm] | certified [mm per mm] | "
      f"MC final error p50 / p90 at σ = {1e3 * sigma:g} mm [mm] |")
print("|---|---|---|---|---|---|---|---|---|")
for name in names:
    preset = json.loads(subprocess.run([binary, "scenarios", name], capture_output=True,
                                       text=True, check=True).stdout)
    preset["simulate"] = {"duration": 5.0, "dt": 0.01}
    row(name, "conventional", "—", {**preset, "method": "conventional"}, "conventional")
    for factor in factors:
        label = "shaped" if factor is None else f"shaped, ≤ {factor:g}× conv."
        for solver in ["socp", "nelder_mead"]:
            request = {**preset, "method": "shaped", "solver": solver}
            if factor is not None:
                request["max_sensitivity"] = {"relative": factor}
            row(name, label, solver, request, "shaped")
