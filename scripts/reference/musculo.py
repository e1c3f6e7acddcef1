"""Independent Python reference implementation of the musculoplan model.

Written from the paper (Matsutani, Tahara and Kino, "End-point trajectory
shaping based on an arbitrary vector for feedforward control of muscular
internal forces") and the model description (docs/model.md) only, without
reference to the Rust sources, so that the two implementations cross-check
each other.  Equation numbers are the paper's.

Conventions (docs/model.md §2, §4-5): SI units; shoulder at the origin;
theta1 from the +x axis, theta2 the elbow angle relative to link 1
(counter-clockwise positive); default elbow branch theta2 > 0.  Bodies: 0 = base (world),
1 = link 1 (origin at the shoulder), 2 = link 2 (origin at the elbow); a point
on a body is [along, perpendicular] in that body's frame.

Differentiation choices (deliberately different from the Rust service, which
uses cross-product moment arms and tests them against central differences of
q):
  * W(theta) = -(dq/dtheta)^T is computed by the chain rule through the
    *velocity of each attachment point* (dp/dtheta_k = R90 (p - pivot_k)),
    and cross-checked against a complex-step derivative of q (exact to
    rounding, no subtraction error) in `self_check`.
  * The muscle-length Hessians are analytic (second derivative of |d|), and
    cross-checked by complex-stepping the analytic gradient.
  * The potential Hessian reported as "stability" is obtained from P(theta)
    alone by Richardson-extrapolated central differences of P, and compared
    to the analytic sum  sum_j v_j Hess q_j.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


# ---------------------------------------------------------------------------
# Arm (docs/model.md §2-3, paper Table 1)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Arm:
    m1: float = 1.678
    m2: float = 0.95
    l1: float = 0.315
    l2: float = 0.234
    lg1: float = 0.1575
    lg2: float = 0.117
    I1: float = 0.011
    I2: float = 0.004
    D1: float = 1.0
    D2: float = 1.0
    elbow: int = +1  # +1: theta2 > 0 (paper's workspace); -1: theta2 < 0


@dataclass(frozen=True)
class Muscle:
    name: str
    origin_body: int
    origin: tuple[float, float]
    insertion_body: int
    insertion: tuple[float, float]


def default_muscles(
    a: float = 0.120, d: float = 0.020, h: float = 0.050, s: float = 0.010, l1: float = 0.315
) -> list[Muscle]:
    """Default arrangement, docs/model.md §6 table (reconstruction of Table 2)."""
    return [
        Muscle("m1", 0, (-a, -d), 1, (d, s)),
        Muscle("m2", 0, (a, -d), 1, (d, -s)),
        Muscle("m3", 1, (l1 - a, -s), 2, (d, s)),
        Muscle("m4", 1, (l1 - a, -s), 2, (-d, -s)),
        Muscle("m5", 0, (-h, s), 2, (h, d)),
        Muscle("m6", 0, (h, s), 2, (-h, d)),
    ]


@dataclass
class Model:
    arm: Arm = field(default_factory=Arm)
    muscles: list[Muscle] = field(default_factory=default_muscles)

    def __post_init__(self) -> None:
        # Pre-pack attachment data as arrays for vectorised evaluation.
        self._ob = np.array([m.origin_body for m in self.muscles])
        self._ib = np.array([m.insertion_body for m in self.muscles])
        self._op = np.array([m.origin for m in self.muscles], dtype=float)
        self._ip = np.array([m.insertion for m in self.muscles], dtype=float)


class Unreachable(ValueError):
    pass


# Radial distance [m] from the annulus rims |l1 - l2| and l1 + l2 inside which
# a point is refused: there sin(theta2) -> 0 and J is singular.  1 mm
# (docs/model.md §2) keeps sin(theta2) >= 0.047 for the default arm; compare.py
# checks the potential grid's null pattern against the service's.
IK_MARGIN = 1e-3


def fk(arm: Arm, th: Array) -> Array:
    """End-point position, Eq. (6).  th shape (..., 2)."""
    t1, t2 = th[..., 0], th[..., 1]
    x = arm.l1 * np.cos(t1) + arm.l2 * np.cos(t1 + t2)
    y = arm.l1 * np.sin(t1) + arm.l2 * np.sin(t1 + t2)
    return np.stack([x, y], axis=-1)


def ik(arm: Arm, x: Array, strict: bool = True) -> Array:
    """Closed-form inverse of Eq. (6) on the arm's elbow branch.

    Law of cosines for theta2; theta1 = atan2(y, x) - atan2(l2 s2, l1 + l2 c2).
    Vectorised over (..., 2); unreachable points give NaN (or raise if strict).
    """
    x = np.asarray(x, dtype=float)
    px, py = x[..., 0], x[..., 1]
    r2 = px * px + py * py
    r = np.sqrt(r2)
    bad = (r < abs(arm.l1 - arm.l2) + IK_MARGIN) | (r > arm.l1 + arm.l2 - IK_MARGIN)
    c2 = (r2 - arm.l1**2 - arm.l2**2) / (2.0 * arm.l1 * arm.l2)
    if strict and np.any(bad):
        raise Unreachable(f"point {x.tolist()} outside the reachable annulus")
    c2 = np.where(bad, np.nan, c2)
    t2 = arm.elbow * np.arccos(c2)
    s2 = np.sin(t2)
    t1 = np.arctan2(py, px) - np.arctan2(arm.l2 * s2, arm.l1 + arm.l2 * np.cos(t2))
    return np.stack([t1, t2], axis=-1)


def jac(arm: Arm, th: Array) -> Array:
    """J = dx/dtheta, Eq. (7)."""
    t1, t2 = th
    s1, c1 = np.sin(t1), np.cos(t1)
    s12, c12 = np.sin(t1 + t2), np.cos(t1 + t2)
    return np.array(
        [
            [-arm.l1 * s1 - arm.l2 * s12, -arm.l2 * s12],
            [arm.l1 * c1 + arm.l2 * c12, arm.l2 * c12],
        ]
    )


def jac_dot(arm: Arm, th: Array, thd: Array) -> Array:
    """dJ/dt along theta-dot, the J-dot of Eq. (8)."""
    t1, t2 = th
    w1 = thd[0]
    w12 = thd[0] + thd[1]
    s1, c1 = np.sin(t1), np.cos(t1)
    s12, c12 = np.sin(t1 + t2), np.cos(t1 + t2)
    return np.array(
        [
            [-arm.l1 * c1 * w1 - arm.l2 * c12 * w12, -arm.l2 * c12 * w12],
            [-arm.l1 * s1 * w1 - arm.l2 * s12 * w12, -arm.l2 * s12 * w12],
        ]
    )


def mass_matrix(arm: Arm, th: Array) -> Array:
    """Inertia matrix M(theta) of Eq. (9) (docs/model.md §3)."""
    c2 = np.cos(th[1])
    m11 = (
        arm.m1 * arm.lg1**2
        + arm.I1
        + arm.m2 * (arm.l1**2 + arm.lg2**2 + 2 * arm.l1 * arm.lg2 * c2)
        + arm.I2
    )
    m12 = arm.m2 * (arm.lg2**2 + arm.l1 * arm.lg2 * c2) + arm.I2
    m22 = arm.m2 * arm.lg2**2 + arm.I2
    return np.array([[m11, m12], [m12, m22]])


def nonlinear(arm: Arm, th: Array, thd: Array) -> Array:
    """Coriolis/centrifugal term h(theta, theta-dot) of Eq. (9)."""
    k = arm.m2 * arm.l1 * arm.lg2 * np.sin(th[1])
    return np.array([-k * (2 * thd[0] * thd[1] + thd[1] ** 2), k * thd[0] ** 2])


def damping(arm: Arm) -> Array:
    return np.diag([arm.D1, arm.D2])


# ---------------------------------------------------------------------------
# Muscles (docs/model.md §4-6, Eqs. 1-3)
# ---------------------------------------------------------------------------


def _rot(phi):
    """Columns: unit axis and its +90° rotation (the body's frame)."""
    c, s = np.cos(phi), np.sin(phi)
    return c, s


def _points(model: Model, th, which: str):
    """World positions of all origins or insertions, shape (..., 6, 2).

    Complex-safe (used by the complex-step check)."""
    arm = model.arm
    bodies = model._ob if which == "o" else model._ib
    pts = model._op if which == "o" else model._ip
    t1 = th[..., 0][..., None]
    t12 = (th[..., 0] + th[..., 1])[..., None]
    # Frame angle and frame origin per body.
    zeros = 0.0 * t1
    phi = np.where(bodies == 0, zeros, np.where(bodies == 1, t1, t12))
    ox = np.where(bodies == 2, arm.l1 * np.cos(t1), zeros)
    oy = np.where(bodies == 2, arm.l1 * np.sin(t1), zeros)
    c, s = _rot(phi)
    a, p = pts[:, 0], pts[:, 1]
    x = ox + a * c - p * s
    y = oy + a * s + p * c
    return x, y


def muscle_lengths(model: Model, th) -> Array:
    """q(theta), Eq. (1): straight-line length of each muscle.  (..., 6)."""
    xo, yo = _points(model, th, "o")
    xi, yi = _points(model, th, "i")
    dx, dy = xi - xo, yi - yo
    # sqrt of the sum of squares (not abs) so complex steps propagate.
    return np.sqrt(dx * dx + dy * dy)


def _point_derivs(model: Model, th: Array, which: str):
    """Position p, first derivatives dp/dtheta_k and second derivatives of
    every attachment point.  A point on body 1 rotates with theta1 about the
    shoulder; on body 2 it rotates with theta1 about the shoulder and with
    theta2 about the elbow e: dp/dθ1 = R90 p, dp/dθ2 = R90 (p - e).
    Second derivatives: R90 R90 = -I, so d²p/dθ1² = -p and
    d²p/dθ1dθ2 = d²p/dθ2² = -(p - e) on body 2.
    Returns p (6,2), dp (6,2,2)[j, k, xy], ddp (6,2,2,2)[j,k,l,xy]."""
    x, y = _points(model, th, "o" if which == "o" else "i")
    p = np.stack([x, y], axis=-1)
    bodies = model._ob if which == "o" else model._ib
    e = model.arm.l1 * np.array([np.cos(th[0]), np.sin(th[0])])
    r90 = lambda v: np.stack([-v[..., 1], v[..., 0]], axis=-1)  # noqa: E731
    dp = np.zeros((6, 2, 2), dtype=p.dtype)
    ddp = np.zeros((6, 2, 2, 2), dtype=p.dtype)
    on1 = bodies >= 1
    on2 = bodies == 2
    dp[on1, 0] = r90(p[on1])
    ddp[on1, 0, 0] = -p[on1]
    dp[on2, 1] = r90(p[on2] - e)
    ddp[on2, 0, 1] = -(p[on2] - e)
    ddp[on2, 1, 0] = -(p[on2] - e)
    ddp[on2, 1, 1] = -(p[on2] - e)
    return p, dp, ddp


def length_derivatives(model: Model, th: Array):
    """q, grad q (6,2) and Hessians (6,2,2) of every muscle length.

    With d = p_ins - p_org, q = |d|, u = d / q:
      dq/dθk      = u · d_k
      d²q/dθk dθl = (d_k · d_l - (u·d_k)(u·d_l)) / q + u · d_kl
    """
    po, dpo, ddpo = _point_derivs(model, th, "o")
    pi, dpi, ddpi = _point_derivs(model, th, "i")
    d = pi - po
    dk = dpi - dpo
    dkl = ddpi - ddpo
    q = np.sqrt(np.sum(d * d, axis=-1))
    u = d / q[:, None]
    g = np.einsum("jx,jkx->jk", u, dk)
    hess = (np.einsum("jkx,jlx->jkl", dk, dk) - g[:, :, None] * g[:, None, :]) / q[
        :, None, None
    ] + np.einsum("jx,jklx->jkl", u, dkl)
    return q, g, hess


def moment_arms(model: Model, th: Array) -> Array:
    """W(theta) = -(dq/dtheta)^T, 2x6 (Eq. 2); tau = W alpha (Eq. 3).

    Same chain rule as `length_derivatives` (dq/dθk = u · (dp_ins − dp_org)
    with dp/dθ1 = R90 p on bodies 1-2 and dp/dθ2 = R90 (p − e) on body 2),
    without the second derivatives: this is the simulation's hot path."""
    l1 = model.arm.l1
    c1, s1 = np.cos(th[0]), np.sin(th[0])
    c12, s12 = np.cos(th[0] + th[1]), np.sin(th[0] + th[1])
    cs = np.array([1.0, c1, c12])
    sn = np.array([0.0, s1, s12])
    ex, ey = l1 * c1, l1 * s1
    oxy = np.array([[0.0, 0.0], [0.0, 0.0], [ex, ey]])

    def pt(b, p):
        x = oxy[b, 0] + p[:, 0] * cs[b] - p[:, 1] * sn[b]
        y = oxy[b, 1] + p[:, 0] * sn[b] + p[:, 1] * cs[b]
        on1, on2 = (b >= 1).astype(float), (b == 2).astype(float)
        # (d/dθ1, d/dθ2) of (x, y)
        return x, y, -y * on1, x * on1, -(y - ey) * on2, (x - ex) * on2

    xo, yo, axo, ayo, bxo, byo = pt(model._ob, model._op)
    xi, yi, axi, ayi, bxi, byi = pt(model._ib, model._ip)
    dx, dy = xi - xo, yi - yo
    q = np.sqrt(dx * dx + dy * dy)
    ux, uy = dx / q, dy / q
    return -np.array([ux * (axi - axo) + uy * (ayi - ayo), ux * (bxi - bxo) + uy * (byi - byo)])


def moment_arms_complex_step(model: Model, th: Array, h: float = 1e-30) -> Array:
    """W by complex step on q: dq/dθk = Im q(θ + i h e_k) / h (no cancellation)."""
    out = np.empty((2, 6))
    for k in range(2):
        z = np.array(th, dtype=complex)
        z[k] += 1j * h
        out[k] = -muscle_lengths(model, z).imag / h
    return out


def length_hessians_complex_step(model: Model, th: Array, h: float = 1e-30) -> Array:
    """Hess q_j by complex-stepping the analytic gradient (check only)."""
    out = np.empty((6, 2, 2))
    for k in range(2):
        z = np.array(th, dtype=complex)
        z[k] += 1j * h
        _, g, _ = length_derivatives(model, z)
        out[:, :, k] = g.imag / h
    return out


def null_projector(W: Array) -> Array:
    """N = I6 - W⁺ W (Eqs. 4-5, 11), pseudo-inverse via numpy's SVD."""
    return np.eye(W.shape[1]) - np.linalg.pinv(W) @ W


# ---------------------------------------------------------------------------
# Potential (Eq. 14)
# ---------------------------------------------------------------------------


def potential(model: Model, th, th_d: Array, v: Array):
    """P(θ) = (q(θ) - q(θd))ᵀ v (Eq. 14); θ may be (..., 2)."""
    return (muscle_lengths(model, th) - muscle_lengths(model, th_d)) @ v


def potential_hessian_fd(model: Model, th_d: Array, v: Array, h: float = 1e-2) -> Array:
    """Hessian of P at θd from P alone: second-order central differences at
    steps h and h/2, Richardson-combined (error O(h⁴) + rounding ~eps·|qv|/h²,
    measured ≲1e-9 here for h = 1e-2; smaller h is rounding-dominated)."""

    def central(hh: float) -> Array:
        H = np.empty((2, 2))
        P = lambda dt: potential(model, th_d + dt, th_d, v)  # noqa: E731
        e = np.eye(2) * hh
        p0 = P(np.zeros(2))
        for k in range(2):
            H[k, k] = (P(e[k]) - 2 * p0 + P(-e[k])) / hh**2
        H[0, 1] = H[1, 0] = (
            P(e[0] + e[1]) - P(e[0] - e[1]) - P(-e[0] + e[1]) + P(-e[0] - e[1])
        ) / (4 * hh**2)
        return H

    return (4.0 * central(h / 2) - central(h)) / 3.0


def potential_hessian_analytic(model: Model, th_d: Array, v: Array) -> Array:
    """Σ_j v_j ∇²q_j(θd) (docs/model.md §8 stability criterion)."""
    _, _, H = length_derivatives(model, th_d)
    return np.einsum("j,jkl->kl", v, H)


def potential_grid(model: Model, th_d: Array, v: Array, xs: Array, ys: Array) -> Array:
    """P on a task-space grid, rows over y, columns over x; NaN where
    unreachable (docs/model.md §8)."""
    X, Y = np.meshgrid(xs, ys)
    th = ik(model.arm, np.stack([X, Y], axis=-1), strict=False)
    return potential(model, th, th_d, v)


# ---------------------------------------------------------------------------
# Desired path and computed torque (Eqs. 22-26)
# ---------------------------------------------------------------------------


def cubic_path(x0: Array, xf: Array, T: float, t: float):
    """x_d, ẋ_d, ẍ_d of Eqs. (22), (24), (25)."""
    dx = np.asarray(xf) - np.asarray(x0)
    s = t / T
    x = dx * (-2 * s**3 + 3 * s**2) + x0
    xd = dx * (-6 * t**2 / T**3 + 6 * t / T**2)
    xdd = dx * (-12 * t / T**3 + 6 / T**2)
    return x, xd, xdd


def desired_samples(model: Model, x0, xf, T: float, n: int) -> dict:
    """Samples x_i = x_d(iT/n), i = 1..n (Eq. 23), mapped to joint space by
    IK, θ̇ = J⁻¹ẋ, θ̈ = J⁻¹(ẍ - J̇θ̇) (Eqs. 6-8), and the computed torque
    τ_d = M θ̈ + h + D θ̇ (Eq. 26)."""
    arm = model.arm
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    ts, pts, ths, thds, thdds, taus = [], [], [], [], [], []
    for i in range(1, n + 1):
        t = i * T / n
        x, xd, xdd = cubic_path(x0, xf, T, t)
        th = ik(arm, x)
        J = jac(arm, th)
        thd = np.linalg.solve(J, xd)
        thdd = np.linalg.solve(J, xdd - jac_dot(arm, th, thd) @ thd)
        tau = mass_matrix(arm, th) @ thdd + nonlinear(arm, th, thd) + damping(arm) @ thd
        ts.append(t)
        pts.append(x)
        ths.append(th)
        thds.append(thd)
        thdds.append(thdd)
        taus.append(tau)
    return {
        "t": np.array(ts),
        "points": np.array(pts),
        "joint": np.array(ths),
        "joint_vel": np.array(thds),
        "joint_acc": np.array(thdds),
        "torques": np.array(taus),
        "W": np.array([moment_arms(model, th) for th in ths]),
    }


def objective(des: dict, v: Array) -> float:
    """f of Eq. (17) written in v = N k_e: Σ_i ‖τ_d,i − W(θ_i) v‖."""
    r = des["torques"] - np.einsum("ikj,j->ik", des["W"], v)
    return float(np.sum(np.linalg.norm(r, axis=1)))


# ---------------------------------------------------------------------------
# Shaping (Eqs. 15-21) with cvxpy
# ---------------------------------------------------------------------------


def shape(
    model: Model,
    th_d: Array,
    des: dict,
    v_max: float,
    v_min: float = 0.0,
    min_stiffness: float | None = None,
    solver: str | None = None,
    **solver_opts,
):
    """Minimise Σ_i ‖τ_d,i − W(θ_i) v‖ over v with W(θd) v = 0 (Eq. 12) and
    v_min ≤ v ≤ v_max (Eq. 21) -- an equality-constrained SOCP in v itself,
    not a null-space parametrisation.  Optionally require the goal stiffness
    λ_min(Σ_j v_j ∇²q_j(θd)) ≥ min_stiffness (an LMI on a 2x2 matrix).

    Returns (v, objective, problem)."""
    import cvxpy as cp

    Wd = moment_arms(model, th_d)
    v = cp.Variable(6)
    resid = [des["torques"][i] - des["W"][i] @ v for i in range(len(des["t"]))]
    cons = [Wd @ v == 0, v >= v_min, v <= v_max]
    if min_stiffness is not None:
        _, _, Hq = length_derivatives(model, th_d)
        K = sum(v[j] * Hq[j] for j in range(6))
        K = (K + K.T) / 2
        cons.append(cp.lambda_min(K) >= min_stiffness)
    prob = cp.Problem(cp.Minimize(sum(cp.norm(r, 2) for r in resid)), cons)
    prob.solve(solver=solver or cp.CLARABEL, **solver_opts)
    if prob.status not in ("optimal",):
        raise RuntimeError(f"shaping problem status {prob.status}")
    return np.asarray(v.value), float(prob.value), prob


def optimal_set_extent(
    model: Model,
    th_d: Array,
    des: dict,
    v_max: float,
    f_star: float,
    rel: float = 1e-7,
    v_min: float = 0.0,
    min_stiffness: float | None = None,
) -> Array:
    """Range of each v_j over the near-optimal set {f(v) ≤ f*(1+rel)}: tells
    whether the optimum v is (numerically) unique, so that a tension
    comparison between two solvers is meaningful.  Returns (6, 2) [lo, hi]."""
    import cvxpy as cp

    Wd = moment_arms(model, th_d)
    v = cp.Variable(6)
    f = sum(cp.norm(des["torques"][i] - des["W"][i] @ v, 2) for i in range(len(des["t"])))
    cons = [Wd @ v == 0, v >= v_min, v <= v_max, f <= f_star * (1 + rel)]
    if min_stiffness is not None:
        _, _, Hq = length_derivatives(model, th_d)
        K = sum(v[j] * Hq[j] for j in range(6))
        cons.append(cp.lambda_min((K + K.T) / 2) >= min_stiffness)
    out = np.empty((6, 2))
    for j in range(6):
        for s, sense in enumerate((cp.Minimize, cp.Maximize)):
            p = cp.Problem(sense(v[j]), cons)
            p.solve(solver=cp.CLARABEL)
            out[j, s] = p.value
    return out


# ---------------------------------------------------------------------------
# Simulation (docs/model.md §14-15)
# ---------------------------------------------------------------------------


def simulate(
    model: Model,
    v: Array,
    x0,
    duration: float,
    dt: float,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
):
    """M θ̈ + h + D θ̇ = W(θ) v (Eq. 9 with α = v, a step input), from rest at
    x0; scipy solve_ivp with output on the grid 0, dt, ..., duration."""
    from scipy.integrate import solve_ivp

    arm = model.arm
    D = damping(arm)

    def rhs(_t, s):
        th, thd = s[:2], s[2:]
        tau = moment_arms(model, th) @ v
        thdd = np.linalg.solve(mass_matrix(arm, th), tau - nonlinear(arm, th, thd) - D @ thd)
        return np.concatenate([thd, thdd])

    th0 = ik(arm, np.asarray(x0, float))
    steps = int(round(duration / dt))
    t_eval = np.arange(steps + 1) * dt
    t_eval[-1] = min(t_eval[-1], duration)
    sol = solve_ivp(
        rhs,
        (0.0, duration),
        np.concatenate([th0, [0.0, 0.0]]),
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(sol.message)
    th = sol.y[:2].T
    thd = sol.y[2:].T
    x = fk(arm, th)
    # ẋ = J θ̇ (Eq. 7), vectorised over the output grid
    t1, t12 = th[:, 0], th[:, 0] + th[:, 1]
    w1, w12 = thd[:, 0], thd[:, 0] + thd[:, 1]
    xdot = np.stack(
        [
            -arm.l1 * np.sin(t1) * w1 - arm.l2 * np.sin(t12) * w12,
            arm.l1 * np.cos(t1) * w1 + arm.l2 * np.cos(t12) * w12,
        ],
        axis=1,
    )
    return {"t": sol.t, "theta": th, "theta_dot": thd, "x": x, "xdot": xdot, "nfev": sol.nfev}


def _point_segment_distance(p: Array, a: Array, b: Array) -> Array:
    ab = b - a
    s = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1)


def path_metrics(sim: dict, x0, xf, T: float, converged_tol: float = 1e-3) -> dict:
    """docs/model.md §15 metrics on the sampled output.

    settling_time: first output time after which |x − xf| ≤ 5% |xf − x0|
    holds for every later sample (None if not settled at the horizon).
    rms_path_error: RMS over samples of |x(t) − x_d(min(t, T))| (the desired
    path held at the goal after T).
    peak_speed: max over samples of |J(θ) θ̇| (exact end-point speed);
    peak_speed_fd: max |x_{k+1} − x_k| / dt (the sampled-path estimate).
    settled: settling_time exists.  converged: settled and final error
    ≤ converged_tol (1 mm, the service's rule, docs/model.md §15)."""
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    t, x = sim["t"], sim["x"]
    err = np.linalg.norm(x - xf, axis=1)
    tol = 0.05 * np.linalg.norm(xf - x0)
    outside = np.nonzero(err > tol)[0]
    if len(outside) == 0:
        settling = float(t[0])
    elif outside[-1] == len(t) - 1:
        settling = None
    else:
        settling = float(t[outside[-1] + 1])
    xd = np.array([cubic_path(x0, xf, T, min(tk, T))[0] for tk in t])
    return {
        "final_error": float(err[-1]),
        "settling_time": settling,
        "max_deviation": float(np.max(_point_segment_distance(x, x0, xf))),
        "rms_path_error": float(np.sqrt(np.mean(np.sum((x - xd) ** 2, axis=1)))),
        "peak_speed": float(np.max(np.linalg.norm(sim["xdot"], axis=1))),
        "peak_speed_fd": float(np.max(np.linalg.norm(np.diff(x, axis=0), axis=1) / np.diff(t))),
        "settled": settling is not None,
        "converged": settling is not None and float(err[-1]) <= converged_tol,
    }


# ---------------------------------------------------------------------------
# Whole pipeline, mirroring the service's response fields (docs/model.md §17)
# ---------------------------------------------------------------------------


def plan(
    start,
    goal,
    method: str = "shaped",
    arrival_time: float = 0.5,
    samples: int = 4,
    v_max: float = 500.0,
    v_min: float = 0.0,
    k_e=None,
    min_stiffness: float | None = None,
    simulate_spec: dict | None = None,
    potential_spec: dict | None = None,
    model: Model | None = None,
    tension_override=None,
) -> dict:
    """Plan one request.  `tension_override` simulates a given v instead of
    the planned one (used to compare integrators on identical inputs)."""
    model = model or Model()
    arm = model.arm
    th_d = ik(arm, np.asarray(goal, float))
    th_0 = ik(arm, np.asarray(start, float))
    des = desired_samples(model, start, goal, arrival_time, samples)
    Wd = moment_arms(model, th_d)
    out: dict = {"method": method, "goal_joint": th_d, "start_joint": th_0, "desired": des}
    if method == "conventional":
        ke = np.full(6, 50.0) if k_e is None else np.asarray(k_e, float)
        v = null_projector(Wd) @ ke
        out["optimizer"] = {"objective": objective(des, v)}
    elif method == "shaped":
        v, f, prob = shape(model, th_d, des, v_max, v_min, min_stiffness)
        ke = v.copy()  # N v = v: v is itself a (minimum-norm) k_e
        out["optimizer"] = {"objective": f, "solver_objective": f, "status": prob.status}
        out["optimizer"]["objective"] = objective(des, v)
    else:
        raise ValueError(f"unknown method {method!r}")
    out["k_e"], out["tension"] = ke, v
    des["achieved_torques"] = np.einsum("ikj,j->ik", des["W"], v)
    H_fd = potential_hessian_fd(model, th_d, v)
    H_an = potential_hessian_analytic(model, th_d, v)
    out["stability"] = {
        "hessian": H_fd,
        "eigenvalues": np.linalg.eigvalsh(H_fd),
        "hessian_analytic": H_an,
        "eigenvalues_analytic": np.linalg.eigvalsh(H_an),
        "stable": bool(np.all(np.linalg.eigvalsh(H_an) > 0)),
    }
    if simulate_spec is not None:
        vs = v if tension_override is None else np.asarray(tension_override, float)
        sim = simulate(model, vs, start, simulate_spec["duration"], simulate_spec["dt"])
        out["simulation"] = sim
        out["metrics"] = path_metrics(sim, start, goal, arrival_time)
    if potential_spec is not None:
        (x_lo, x_hi), (y_lo, y_hi) = potential_spec["x"], potential_spec["y"]
        nx, ny = potential_spec["resolution"]
        xs, ys = np.linspace(x_lo, x_hi, nx), np.linspace(y_lo, y_hi, ny)
        out["potential"] = {"x": xs, "y": ys, "values": potential_grid(model, th_d, v, xs, ys)}
    return out


# ---------------------------------------------------------------------------
# Self-check of this implementation (independent of the Rust service)
# ---------------------------------------------------------------------------


def self_check(verbose: bool = True) -> dict:
    """Internal consistency: FK∘IK, W vs complex step vs central differences,
    Hessians analytic vs complex step vs FD of P, W N = 0, N idempotent."""
    model = Model()
    arm = model.arm
    rng = np.random.default_rng(1)
    worst = {
        k: 0.0 for k in ("fk_ik", "W_grad", "W_cs", "W_cd", "Hq_cs", "HP_fd", "WN", "NN", "Jdot")
    }
    goals = [np.array([-0.2, 0.2]), np.array([-0.2, 0.3])] + [
        np.array([-0.2, 0.3]) + 0.15 * np.array([np.cos(a), np.sin(a)])
        for a in np.linspace(0, 2 * np.pi, 9)[:-1]
    ]
    for _ in range(30):
        goals.append(np.array([-0.2, 0.3]) + 0.15 * rng.uniform(-1, 1, 2))
    for x in goals:
        th = ik(arm, x)
        worst["fk_ik"] = max(worst["fk_ik"], np.max(np.abs(fk(arm, th) - x)))
        W = moment_arms(model, th)
        _, g, _ = length_derivatives(model, th)
        worst["W_grad"] = max(worst["W_grad"], np.max(np.abs(W + g.T)))
        worst["W_cs"] = max(worst["W_cs"], np.max(np.abs(W - moment_arms_complex_step(model, th))))
        hh = 1e-6
        Wcd = np.array(
            [
                -(muscle_lengths(model, th + hh * e) - muscle_lengths(model, th - hh * e))
                / (2 * hh)
                for e in np.eye(2)
            ]
        )
        worst["W_cd"] = max(worst["W_cd"], np.max(np.abs(W - Wcd)))
        _, _, Hq = length_derivatives(model, th)
        worst["Hq_cs"] = max(
            worst["Hq_cs"], np.max(np.abs(Hq - length_hessians_complex_step(model, th)))
        )
        N = null_projector(W)
        worst["WN"] = max(worst["WN"], np.max(np.abs(W @ N)))
        worst["NN"] = max(worst["NN"], np.max(np.abs(N @ N - N)))
        v = N @ np.full(6, 50.0)
        worst["HP_fd"] = max(
            worst["HP_fd"],
            np.max(
                np.abs(
                    potential_hessian_fd(model, th, v) - potential_hessian_analytic(model, th, v)
                )
            ),
        )
        # J̇ against a complex-step time derivative of J along θ̇.
        thd = rng.normal(size=2)
        Jcs = jac(arm, th + 1e-30j * thd).imag / 1e-30
        worst["Jdot"] = max(worst["Jdot"], np.max(np.abs(jac_dot(arm, th, thd) - Jcs)))
    if verbose:
        for k, val in worst.items():
            print(f"  self-check {k:6s} max abs diff {val:.3e}")
    return worst


if __name__ == "__main__":
    w = self_check()
    limits = {
        "fk_ik": 1e-14,
        "W_grad": 1e-15,
        "W_cs": 1e-15,
        "W_cd": 1e-9,
        "Hq_cs": 1e-14,
        "HP_fd": 5e-9,
        "WN": 1e-14,
        "NN": 1e-14,
        "Jdot": 1e-14,
    }
    bad = [k for k in w if w[k] > limits[k]]
    if bad:
        raise SystemExit(f"self-check failed: {bad}")
    print("self-check ok")
