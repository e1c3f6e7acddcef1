"""Field-by-field comparison of the Rust service (CLI) with musculo.py.

Runs `musculoplan plan` on the paper scenarios (Fig. 4 and Table 3 A-H) for
the conventional method (Eq. 28) and the shaped method (Eqs. 15-21; the
paper's problem, min_stiffness = null, and the service default 0.5 N m/rad
when the field is supported), recomputes every field with the independent
Python implementation, prints a table of the largest differences per
quantity, and exits non-zero if any exceeds its tolerance.

Tolerances (why):
  kinematics   1e-12   closed-form IK/FK from identical inputs: only rounding.
  algebra      1e-9    (abs + rel) desired/achieved torques, N 50·1, f(v) at
                       a given v, analytic Hessian at a given v, potential
                       grid: a few hundred flops incl. an SVD pseudo-inverse
                       with cond(W) ~ 10; 1e-9 leaves 1e5x margin.
  hessian_fd   1e-8    our Hessian of P is from finite differences of P
                       (Richardson, h = 1e-2), measured error <= 1.1e-9.
  objective    1e-5    (rel) SOCP optimum: both are interior-point solutions
                       with stopping tolerances; additionally the service may
                       not beat the reference optimum by more than 1e-9 rel
                       (that would mean an infeasible v or a wrong reference).
  tension      1e-4 N + w(eps): the shaped optimum is unique but flat (f is
                       ~quadratic around it), so a solution that is eps-
                       suboptimal can sit anywhere in the eps-optimal set.  w is
                       that set's extent per muscle (computed by 12 small SOCPs)
                       at eps = the service's measured relative suboptimality
                       (floored at 1e-9).  Both solutions lie in that set, so
                       |dv| <= w is a rigorous bound, and a difference beyond it
                       would be a bug.  The raw difference is printed too.
  feasibility  1e-9    W(θd) v = 0 (Eq. 12) and 0 <= v <= v_max (Eq. 21) for
                       the service's v, checked by us.
  simulation   1e-6 m  (and rad) on the whole 1 ms output grid, both integrators
                       adaptive with tight tolerances; simulated with the
                       *service's* v so that solver tolerance does not leak in.
  metrics      1e-6    final error / max deviation / RMS path error (m) and
                       peak speed (m/s); settling time within one output step.

Usage: compare.py [--bin PATH] [--duration 5] [--dt 0.001] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import warnings

import cvxpy as cp
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import musculo as m  # noqa: E402

SCENARIOS = {
    "fig4": ([0.2, 0.4], [-0.2, 0.2], 0.5),
    "A": ([-0.2, 0.3], [-0.094, 0.406], 1.0),
    "B": ([-0.2, 0.3], [-0.200, 0.450], 0.08),
    "C": ([-0.2, 0.3], [-0.306, 0.406], 1.4),
    "D": ([-0.2, 0.3], [-0.350, 0.300], 1.4),
    "E": ([-0.2, 0.3], [-0.306, 0.194], 1.4),
    "F": ([-0.2, 0.3], [-0.200, 0.150], 0.7),
    "G": ([-0.2, 0.3], [-0.094, 0.194], 1.4),
    "H": ([-0.2, 0.3], [-0.050, 0.300], 1.4),
}
N_SAMPLES, V_MAX = 4, 500.0
GRID = {"x": [-0.45, 0.45], "y": [0.0, 0.55], "resolution": [121, 81]}

TOL = {
    "kinematics": (1e-12, 0.0),
    "algebra": (1e-9, 1e-9),
    "hessian_fd": (1e-8, 1e-8),
    "objective": (0.0, 1e-5),
    "feasibility": (1e-9, 0.0),
    "simulation": (1e-6, 0.0),
    "metrics": (1e-6, 0.0),
}


class Table:
    def __init__(self) -> None:
        self.rows: dict[str, dict] = {}

    def add(
        self,
        quantity: str,
        case: str,
        a,
        b,
        kind: str | None = None,
        atol: float | None = None,
        rtol: float | None = None,
        note: str = "",
    ) -> None:
        """a = service, b = reference; element-wise |a-b| <= atol + rtol |b|."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        if kind is not None:
            atol, rtol = TOL[kind]
        if a.shape != b.shape:
            d_abs, d_rel, ok = math.inf, math.inf, False
        else:
            d = np.abs(a - b)
            d_abs = float(np.max(d)) if d.size else 0.0
            # norm-wise relative difference (element-wise blows up at zeros)
            scale = float(np.max(np.abs(b))) if d.size else 0.0
            d_rel = float(np.max(d) / scale) if scale > 0 else float("nan")
            ok = bool(np.all(d <= atol + rtol * np.abs(b)))
        r = self.rows.setdefault(
            quantity,
            {
                "abs": 0.0,
                "rel": math.nan,
                "case_abs": "",
                "ok": True,
                "atol": atol,
                "rtol": rtol,
                "n": 0,
                "fail": [],
                "note": note,
            },
        )
        r["n"] += 1
        if d_abs > r["abs"] or r["case_abs"] == "":
            r["abs"], r["case_abs"] = d_abs, case
        if not math.isnan(d_rel):
            r["rel"] = d_rel if math.isnan(r["rel"]) else max(r["rel"], d_rel)
        # Per-case tolerance may vary (tension): keep the largest as the label.
        r["atol"] = max(r["atol"], atol)
        if not ok:
            r["ok"] = False
            r["fail"].append(case)

    def check(self, quantity: str, case: str, ok: bool, value: float, limit: str) -> None:
        r = self.rows.setdefault(
            quantity,
            {
                "abs": 0.0,
                "rel": float("nan"),
                "case_abs": "",
                "ok": True,
                "atol": float("nan"),
                "rtol": 0.0,
                "n": 0,
                "fail": [],
                "note": limit,
            },
        )
        r["n"] += 1
        if value >= r["abs"] or r["case_abs"] == "":
            r["abs"], r["case_abs"] = value, case
        if not ok:
            r["ok"] = False
            r["fail"].append(case)

    def print(self) -> bool:
        print(
            f"{'quantity':52s} {'n':>3s} {'max |Δ|':>10s} {'max rel':>10s} {'at':>14s}  "
            f"{'tolerance':22s} ok"
        )
        all_ok = True
        for q, r in self.rows.items():
            tol = r["note"] or f"{r['atol']:.0e} + {r['rtol']:.0e}·|ref|"
            rel = "" if math.isnan(r["rel"]) else f"{r['rel']:.2e}"
            print(
                f"{q:52s} {r['n']:3d} {r['abs']:10.2e} {rel:>10s} {r['case_abs']:>14s}  "
                f"{tol:22s} {'yes' if r['ok'] else 'NO ' + ','.join(r['fail'])}"
            )
            all_ok &= r["ok"]
        return all_ok


def solve_reference(model: m.Model, ctx: dict, kmin):
    """Reference optimum: Clarabel at the tightest stopping tolerance that
    still reports "optimal" (1e-12, loosened by decades up to 1e-9; the
    stiffness LMI variant sometimes stalls at 1e-12)."""
    for tol in (1e-12, 1e-11, 1e-10, 1e-9):
        try:
            v, f, _ = m.shape(
                model,
                ctx["th_d"],
                ctx["des"],
                V_MAX,
                min_stiffness=kmin,
                tol_gap_abs=tol,
                tol_gap_rel=tol,
                tol_feas=tol,
            )
            return v, f, tol
        except RuntimeError:
            continue
    raise RuntimeError("reference SOCP did not reach tolerance 1e-9")


def run_cli(binary: str, req: dict) -> dict:
    p = subprocess.run([binary, "plan"], input=json.dumps(req), capture_output=True, text=True)
    out = json.loads(p.stdout) if p.stdout.strip() else {}
    if p.returncode != 0 or "error" in out:
        raise RuntimeError(f"service rejected {json.dumps(req)}: {p.stdout or p.stderr}")
    return out


def supports_min_stiffness(binary: str) -> bool:
    req = {"start": [0.2, 0.4], "goal": [-0.2, 0.2], "min_stiffness": None, "simulate": False}
    p = subprocess.run([binary, "plan"], input=json.dumps(req), capture_output=True, text=True)
    return p.returncode == 0


def nan_nulls(rows) -> np.ndarray:
    return np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)


def compare_common(t: Table, case: str, model: m.Model, svc: dict, x0, xf, T: float) -> dict:
    arm = model.arm
    th_d, th_0 = m.ik(arm, np.array(xf)), m.ik(arm, np.array(x0))
    des = m.desired_samples(model, x0, xf, T, N_SAMPLES)
    t.add(
        "goal_joint, start_joint",
        case,
        svc["goal_joint"] + svc["start_joint"],
        np.concatenate([th_d, th_0]),
        "kinematics",
    )
    sd = svc["desired"]
    t.add(
        "desired t, points, joint (Eqs. 22-23)",
        case,
        np.concatenate([np.ravel(sd["t"]), np.ravel(sd["points"]), np.ravel(sd["joint"])]),
        np.concatenate([des["t"], des["points"].ravel(), des["joint"].ravel()]),
        "kinematics",
    )
    t.add("desired torques τ_d (Eq. 26)", case, sd["torques"], des["torques"], "algebra")
    return {"th_d": th_d, "des": des}


def compare_at_v(t: Table, case: str, model: m.Model, svc: dict, ctx: dict, label: str) -> None:
    """Everything that is a deterministic function of the service's v."""
    v = np.array(svc["tension"])
    des, th_d = ctx["des"], ctx["th_d"]
    t.add(
        f"achieved torques W(θ_i)v [{label}]",
        case,
        svc["desired"]["achieved_torques"],
        np.einsum("ikj,j->ik", des["W"], v),
        "algebra",
    )
    t.add(
        f"objective f(v) at service v [{label}]",
        case,
        svc["optimizer"]["objective"],
        m.objective(des, v),
        "algebra",
    )
    H_an = m.potential_hessian_analytic(model, th_d, v)
    H_fd = m.potential_hessian_fd(model, th_d, v)
    st = svc["stability"]
    t.add(f"goal Hessian vs analytic Σv∇²q [{label}]", case, st["hessian"], H_an, "algebra")
    t.add(f"goal Hessian vs FD of P [{label}]", case, st["hessian"], H_fd, "hessian_fd")
    t.add(
        f"Hessian eigenvalues vs analytic [{label}]",
        case,
        st["eigenvalues"],
        np.linalg.eigvalsh(H_an),
        "algebra",
    )
    t.add(
        f"Hessian eigenvalues vs FD of P [{label}]",
        case,
        st["eigenvalues"],
        np.linalg.eigvalsh(H_fd),
        "hessian_fd",
    )
    t.check(
        f"stable verdict [{label}]",
        case,
        st["stable"] == bool(np.all(np.linalg.eigvalsh(H_an) > 0)),
        0.0,
        "equal",
    )
    Wd = m.moment_arms(model, th_d)
    t.add(
        f"feasibility of service v: W(θd)v, bounds [{label}]",
        case,
        np.concatenate([np.abs(Wd @ v), np.maximum(0, -v), np.maximum(0, v - V_MAX)]),
        np.zeros(2 + 12),
        "feasibility",
    )
    if "simulation" in svc:
        x0, xf, T = ctx["x0"], ctx["xf"], ctx["T"]
        sim = m.simulate(model, v, x0, ctx["duration"], ctx["dt"])
        ss = svc["simulation"]
        t.add(f"simulation time grid [{label}]", case, ss["t"], sim["t"], "kinematics")
        t.add(f"simulated x(t), whole grid [{label}]", case, ss["x"], sim["x"], "simulation")
        t.add(
            f"simulated θ(t), whole grid [{label}]", case, ss["theta"], sim["theta"], "simulation"
        )
        t.add(f"final position x(T_end) [{label}]", case, ss["x"][-1], sim["x"][-1], "simulation")
        mt = m.path_metrics(sim, x0, xf, T)
        sm = svc["metrics"]
        for key in ("final_error", "max_deviation", "rms_path_error"):
            t.add(f"metric {key} [{label}]", case, sm[key], mt[key], "metrics")
        # The service's peak speed is the finite difference of sampled x
        # (found by comparison); it is O(dt) below the exact |J θ̇|.
        t.add(
            f"metric peak_speed vs max|Δx|/dt [{label}]",
            case,
            sm["peak_speed"],
            mt["peak_speed_fd"],
            "metrics",
        )
        t.add(
            f"metric peak_speed vs exact max|Jθ̇| [{label}]",
            case,
            sm["peak_speed"],
            mt["peak_speed"],
            atol=math.inf,
            rtol=0.0,
            note="report only",
        )
        a, b = sm["settling_time"], mt["settling_time"]
        ok = (a is None and b is None) or (
            a is not None and b is not None and abs(a - b) <= ctx["dt"] * (1 + 1e-9)
        )
        t.check(
            f"metric settling_time (5%) [{label}]",
            case,
            ok,
            abs(a - b) if (a is not None and b is not None) else (0.0 if ok else math.inf),
            "≤ one output step",
        )
        t.check(
            f"metric converged [{label}]", case, sm["converged"] == mt["converged"], 0.0, "equal"
        )
        ctx.setdefault("metrics", {})[label] = (sm, mt)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--bin", default=os.environ.get("MUSCULOPLAN_BIN", "/work/main/target/release/musculoplan")
    )
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--dt", type=float, default=0.001)
    ap.add_argument("--json", help="write per-scenario details here")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")

    model = m.Model()
    has_ms = supports_min_stiffness(args.bin)
    ver = subprocess.run([args.bin, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"service: {args.bin} ({ver}); min_stiffness field supported: {has_ms}")
    print(
        f"reference: numpy {np.__version__}, cvxpy {cp.__version__} (Clarabel, SCS), "
        f"IK margin {m.IK_MARGIN} m"
    )
    shaped_variants = [("shaped k_min=null", {"min_stiffness": None}, None)]
    if has_ms:
        shaped_variants.append(("shaped k_min=0.5", {"min_stiffness": 0.5}, 0.5))
    else:
        # Before the field exists the service solves the unconstrained-
        # stiffness problem, i.e. the paper's; the request simply omits it.
        shaped_variants[0] = ("shaped k_min=null", {}, None)

    t = Table()
    details: dict = {}
    sim_spec = {"duration": args.duration, "dt": args.dt}
    for case, (x0, xf, T) in SCENARIOS.items():
        base = {"start": x0, "goal": xf, "arrival_time": T, "samples": N_SAMPLES, "v_max": V_MAX}
        # -- conventional (Eq. 28): everything deterministic ------------------
        svc = run_cli(
            args.bin,
            {
                **base,
                "method": "conventional",
                "simulate": sim_spec,
                **({"potential": GRID} if case in ("fig4", "G") else {}),
            },
        )
        ctx = compare_common(t, case, model, svc, x0, xf, T)
        ctx.update(x0=x0, xf=xf, T=T, **sim_spec)
        Wd = m.moment_arms(model, ctx["th_d"])
        v_conv = m.null_projector(Wd) @ np.full(6, 50.0)
        t.add("conventional tension N(θd)·50·1 (Eq. 28)", case, svc["tension"], v_conv, "algebra")
        t.add(
            "conventional objective f (Eq. 17)",
            case,
            svc["optimizer"]["objective"],
            m.objective(ctx["des"], v_conv),
            "algebra",
        )
        compare_at_v(t, case, model, svc, ctx, "conv")
        if "potential" in svc:
            sp = svc["potential"]
            xs = np.linspace(*GRID["x"], GRID["resolution"][0])
            ys = np.linspace(*GRID["y"], GRID["resolution"][1])
            ref = m.potential_grid(model, ctx["th_d"], np.array(svc["tension"]), xs, ys)
            got = nan_nulls(sp["values"])
            t.add(
                "potential grid axes",
                case,
                np.concatenate([sp["x"], sp["y"]]),
                np.concatenate([xs, ys]),
                "kinematics",
            )
            both = ~np.isnan(got) & ~np.isnan(ref)
            t.add(
                "potential grid P(x,y) (Eq. 14), common cells",
                case,
                got[both],
                ref[both],
                "algebra",
            )
            mism = int(np.sum(np.isnan(got) != np.isnan(ref)))
            t.check("potential grid null-pattern mismatches", case, mism == 0, mism, "0 cells")
        details[case] = {"conventional": {"tension": svc["tension"], "metrics": svc["metrics"]}}

        # -- shaped (Eqs. 15-21) ----------------------------------------------
        for label, extra, kmin in shaped_variants:
            svc = run_cli(args.bin, {**base, "method": "shaped", "simulate": sim_spec, **extra})
            short = label.split()[1]
            v_ref, f_ref, tol_used = solve_reference(model, ctx, kmin)
            f_svc = svc["optimizer"]["objective"]
            # How well is the optimum itself determined?  A second conic solver
            # (SCS, first-order) on the same problem.
            v_scs, f_scs, _ = m.shape(
                model,
                ctx["th_d"],
                ctx["des"],
                V_MAX,
                min_stiffness=kmin,
                solver=cp.SCS,
                eps_abs=1e-12,
                eps_rel=1e-12,
                max_iters=1_000_000,
            )
            t.add(
                f"reference f*: Clarabel vs SCS [{short}]", case, f_scs, f_ref, atol=0.0, rtol=1e-9
            )
            t.add(
                f"reference v: Clarabel vs SCS [{short}]",
                case,
                v_scs,
                v_ref,
                atol=math.inf,
                rtol=0.0,
                note="report only",
            )
            t.add(f"shaped optimum objective f* [{short}]", case, f_svc, f_ref, "objective")
            t.check(
                f"service f* not below reference [{short}]",
                case,
                f_svc >= f_ref * (1 - 1e-9),
                (f_ref - f_svc) / f_ref,
                "≥ −1e-9 rel",
            )
            excess = (m.objective(ctx["des"], np.array(svc["tension"])) - f_ref) / f_ref
            eps = max(1e-9, excess)
            gap = svc["optimizer"].get("gap")
            if gap is not None:
                # The service's duality-gap certificate must bound its excess.
                t.check(
                    f"service certificate: f_svc − f* ≤ gap [{short}]",
                    case,
                    f_svc - f_ref <= gap + 1e-12 * f_ref,
                    (f_svc - f_ref) - gap,
                    "≤ 0",
                )
            ext = m.optimal_set_extent(
                model, ctx["th_d"], ctx["des"], V_MAX, f_ref, eps, min_stiffness=kmin
            )
            width = ext[:, 1] - ext[:, 0]
            dv = np.abs(np.array(svc["tension"]) - v_ref)
            t.add(
                f"shaped tension v (raw |Δ|) [{short}]",
                case,
                svc["tension"],
                v_ref,
                atol=math.inf,
                rtol=0.0,
                note="report only",
            )
            t.check(
                f"shaped |Δv_j| ≤ 1e-4 + w_j(eps) [{short}]",
                case,
                bool(np.all(dv <= 1e-4 + width)),
                float(np.max(dv - width)),
                "per muscle",
            )
            t.add(
                f"shaped k_e = v (min-norm k_e) [{short}]",
                case,
                svc["k_e"],
                svc["tension"],
                "algebra",
            )
            if kmin is not None:
                lam = np.linalg.eigvalsh(
                    m.potential_hessian_analytic(model, ctx["th_d"], np.array(svc["tension"]))
                )[0]
                t.check(
                    f"service λ_min ≥ k_min [{short}]",
                    case,
                    lam >= kmin - 1e-7,
                    kmin - lam,
                    "≥ k_min − 1e-7",
                )
            compare_at_v(t, case, model, svc, ctx, short)
            details[case][label] = {
                "service": {
                    "tension": svc["tension"],
                    "objective": f_svc,
                    "gap": svc["optimizer"].get("gap"),
                    "metrics": svc["metrics"],
                },
                "reference": {
                    "tension": v_ref.tolist(),
                    "objective": f_ref,
                    "scs_tension": v_scs.tolist(),
                    "scs_objective": f_scs,
                },
                "ref_tol": tol_used,
                "excess": excess,
                "eps": eps,
                "eps_optimal_width": width.tolist(),
                "dv": dv.tolist(),
            }
        # The service default must equal the explicit 0.5 once the field exists.
        if has_ms:
            d = run_cli(args.bin, {**base, "method": "shaped", "simulate": False})
            e = run_cli(
                args.bin, {**base, "method": "shaped", "simulate": False, "min_stiffness": 0.5}
            )
            t.add(
                "shaped default == explicit min_stiffness 0.5",
                case,
                d["tension"],
                e["tension"],
                atol=0.0,
                rtol=0.0,
            )
        print(f"  {case} done", file=sys.stderr)

    print()
    ok = t.print()
    print()
    print("shaped optimum, service vs reference (tight Clarabel):")
    for case, dd in details.items():
        for label, r in dd.items():
            if label == "conventional":
                continue
            s, ref = r["service"], r["reference"]
            print(
                f"  {case:5s} {label:18s} f_svc={s['objective']:.10f} f_ref={ref['objective']:.10f}"
                f" (ref tol {r['ref_tol']:.0e})"
                f" excess={r['excess']:.1e} gap={s['gap']:.1e} max|Δv|={max(r['dv']):.2e}"
                f" w(eps)max={max(r['eps_optimal_width']):.2e}"
            )
    print()
    print("path metrics (service; reference recomputed on the service's v agree per table):")
    for case, dd in details.items():
        for label, r in dd.items():
            mm = r["metrics"] if label == "conventional" else r["service"]["metrics"]
            print(
                f"  {case:5s} {label:18s} max_dev={1e3 * mm['max_deviation']:7.2f} mm "
                f"settle={mm['settling_time']} s final={mm['final_error']:.2e} m "
                f"rms={1e3 * mm['rms_path_error']:.2f} mm"
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"min_stiffness_supported": has_ms, "details": details}, f, indent=1)
    print("\nALL WITHIN TOLERANCE" if ok else "\nSOME QUANTITIES EXCEED TOLERANCE")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
