"""Timings of the Python reference pipeline (the "straightforward
alternative a user might pick" of the performance targets in
docs/benchmarks.md): numpy + scipy + cvxpy, run in-process.

Figures (Fig. 4 scenario: x0 = [0.2, 0.4], xf = [-0.2, 0.2], T = 0.5, n = 4,
v_max = 500):
  plan_shaped         whole shaped plan without simulation: IK, desired
                      samples + computed torque (Eqs. 22-26), cvxpy problem
                      built and solved by Clarabel (Eqs. 15-21), goal Hessian.
                      This is what a user writes first (a fresh cvxpy Problem
                      per request).
  plan_shaped_kmin    the same with the stiffness LMI lambda_min >= 0.5.
  solve_shaped_dpp    only the SOCP, as a cvxpy Parameter problem compiled
                      once and re-solved (the tuned Python variant).
  plan_conventional   v = N(θd)·50·1 plus desired torques and Hessian.
  simulate_3s         3 s of Eq. (9) with solve_ivp DOP853 (rtol 1e-10,
                      atol 1e-12), output every 1 ms (3001 points).
  simulate_3s_rk45    the same with RK45 (scipy's default method).
  potential_200x200   P(x, y) on a 200 x 200 task-space grid (vectorised IK
                      and muscle lengths).

Each figure: timeit.repeat(repeat=R, number=k) with k from autorange (>= 0.2 s
per repeat); per-call median, min, max and inter-quartile range over the R
repeats.  Optionally (--cli) the Rust CLI end to end on the same requests
(process start + JSON included) for orientation; the in-process Rust figures
are the criterion benchmarks (docs/benchmarks.md).

Usage: bench.py [--repeat 15] [--cli PATH] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import timeit
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import musculo as m  # noqa: E402

X0, XF, T, N, VMAX = [0.2, 0.4], [-0.2, 0.2], 0.5, 4, 500.0


def dpp_solver(model: m.Model, th_d: np.ndarray):
    """cvxpy problem with the sampled torques and W's as Parameters, so the
    canonicalisation is done once and each call only re-solves."""
    import cvxpy as cp

    tau = [cp.Parameter(2) for _ in range(N)]
    Wp = [cp.Parameter((2, 6)) for _ in range(N)]
    Wd = cp.Parameter((2, 6))
    v = cp.Variable(6)
    prob = cp.Problem(
        cp.Minimize(sum(cp.norm(tau[i] - Wp[i] @ v, 2) for i in range(N))),
        [Wd @ v == 0, v >= 0, v <= VMAX],
    )
    assert prob.is_dpp()

    def solve():
        des = m.desired_samples(model, X0, XF, T, N)
        for i in range(N):
            tau[i].value = des["torques"][i]
            Wp[i].value = des["W"][i]
        Wd.value = m.moment_arms(model, th_d)
        prob.solve(solver=cp.CLARABEL)
        return v.value

    return solve


def stats(times_per_call: list[float]) -> dict:
    a = np.array(times_per_call)
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    return {"median": med, "min": a.min(), "max": a.max(), "iqr": q3 - q1, "repeats": len(a)}


def bench(fn, repeat: int) -> dict:
    fn()  # warm-up (imports, cvxpy/scipy first-call costs)
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    number = max(1, number)
    runs = timer.repeat(repeat=repeat, number=number)
    s = stats([r / number for r in runs])
    s["number"] = number
    return s


def fmt(sec: float) -> str:
    if sec < 1e-3:
        return f"{sec * 1e6:8.1f} µs"
    if sec < 1.0:
        return f"{sec * 1e3:8.2f} ms"
    return f"{sec:8.3f} s "


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--cli", help="also time this musculoplan binary end to end")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")

    import cvxpy
    import scipy

    model = m.Model()
    th_d = m.ik(model.arm, np.array(XF))
    v_conv = m.null_projector(m.moment_arms(model, th_d)) @ np.full(6, 50.0)
    xs, ys = np.linspace(-0.45, 0.45, 200), np.linspace(0.0, 0.55, 200)
    solve = dpp_solver(model, th_d)

    cases = {
        "plan_shaped": lambda: m.plan(X0, XF, "shaped", T, N, VMAX),
        "plan_shaped_kmin": lambda: m.plan(X0, XF, "shaped", T, N, VMAX, min_stiffness=0.5),
        "solve_shaped_dpp": solve,
        "plan_conventional": lambda: m.plan(X0, XF, "conventional", T, N, VMAX),
        "simulate_3s": lambda: m.simulate(model, v_conv, X0, 3.0, 0.001),
        "simulate_3s_rk45": lambda: m.simulate(model, v_conv, X0, 3.0, 0.001, method="RK45"),
        "potential_200x200": lambda: m.potential_grid(model, th_d, v_conv, xs, ys),
    }
    machine = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cvxpy": cvxpy.__version__,
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.uname().machine,
        "loadavg_at_start": [round(x, 2) for x in os.getloadavg()],
    }
    print("machine:", json.dumps(machine))
    results = {}
    print(f"{'figure':22s} {'median':>11s} {'min':>11s} {'max':>11s} {'IQR':>11s}  loops×repeats")
    for name, fn in cases.items():
        s = bench(fn, args.repeat)
        results[name] = s
        print(
            f"{name:22s} {fmt(s['median'])} {fmt(s['min'])} {fmt(s['max'])} {fmt(s['iqr'])}"
            f"  {s['number']}×{s['repeats']}"
        )
    sim = m.simulate(model, v_conv, X0, 3.0, 0.001)
    sim45 = m.simulate(model, v_conv, X0, 3.0, 0.001, method="RK45")
    print(
        f"(DOP853: {sim['nfev']} rhs evaluations; RK45: {sim45['nfev']}; "
        f"max |Δx| DOP853 vs RK45 {np.abs(sim['x'] - sim45['x']).max():.1e} m)"
    )

    if args.cli:
        reqs = {
            "cli_plan_shaped": {
                "start": X0,
                "goal": XF,
                "arrival_time": T,
                "samples": N,
                "v_max": VMAX,
                "method": "shaped",
                "simulate": False,
            },
            "cli_plan_shaped_sim3s": {
                "start": X0,
                "goal": XF,
                "arrival_time": T,
                "samples": N,
                "v_max": VMAX,
                "method": "shaped",
                "simulate": {"duration": 3.0, "dt": 0.001},
            },
            "cli_potential_200x200": {
                "start": X0,
                "goal": XF,
                "method": "conventional",
                "simulate": False,
                "potential": {"x": [-0.45, 0.45], "y": [0.0, 0.55], "resolution": [200, 200]},
            },
        }
        for name, req in reqs.items():
            body = json.dumps(req)

            def run(body=body):
                subprocess.run(
                    [args.cli, "plan"], input=body, capture_output=True, text=True, check=True
                )

            s = bench(run, args.repeat)
            results[name] = s
            print(
                f"{name:22s} {fmt(s['median'])} {fmt(s['min'])} {fmt(s['max'])} "
                f"{fmt(s['iqr'])}  {s['number']}×{s['repeats']}  (process + JSON)"
            )
        out = json.loads(
            subprocess.run(
                [args.cli, "plan"],
                input=json.dumps(reqs["cli_plan_shaped"]),
                capture_output=True,
                text=True,
            ).stdout
        )
        print(
            f"(service-reported SOCP solve_seconds for plan_shaped: "
            f"{out['optimizer']['solve_seconds'] * 1e6:.0f} µs)"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine, "results": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
