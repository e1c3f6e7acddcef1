#!/usr/bin/env python3
"""Plan the paper's Fig. 4 and plot the end-point path to a PNG.

    python plan_fig4.py [--url URL] [--out fig4_path.png]

Fetches the preset (GET /v1/scenarios/fig4), plans it with the shaped method
and with the conventional baseline (POST /v1/plan), and draws both simulated
end-point paths against the desired straight path and its samples.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # headless: no display needed, a file is the output

import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)

from musculoplan_client import ApiError, Client, finite, for_method, parser, run  # noqa: E402

MM = 1e3


def main(args) -> None:
    client = Client(args.url)
    preset = client.get("/v1/scenarios/fig4")
    plans = {}
    for method in ("shaped", "conventional"):
        plans[method] = client.post("/v1/plan", for_method(preset, method))

    for method, plan in plans.items():
        m = plan.get("metrics")
        if not m or not plan.get("simulation"):
            raise ApiError(f"the {method} plan came back without a simulation")
        settle = m["settling_time"]
        print(
            f"{method:12s} final error {m['final_error'] * MM:.3g} mm, "
            f"max deviation {m['max_deviation'] * MM:.2f} mm, "
            f"settling {'never' if settle is None else f'{settle:.3f} s'}"
        )
        if not finite(m["final_error"]):
            raise ApiError(f"the {method} plan's final error is {m['final_error']}")

    start, goal = preset["start"], preset["goal"]
    desired = plans["shaped"]["desired"]["points"]

    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=120)
    ax.plot(
        [start[0] * MM, goal[0] * MM],
        [start[1] * MM, goal[1] * MM],
        color="0.6",
        linestyle="--",
        linewidth=1,
        label="desired straight path",
    )
    ax.plot(
        [p[0] * MM for p in desired],
        [p[1] * MM for p in desired],
        "o",
        color="black",
        markersize=5,
        label=f"desired samples (n = {len(desired)})",
    )
    styles = {"shaped": ("tab:red", "-"), "conventional": ("tab:blue", "-.")}
    for method, plan in plans.items():
        xs = plan["simulation"]["x"]
        color, ls = styles[method]
        ax.plot(
            [p[0] * MM for p in xs],
            [p[1] * MM for p in xs],
            color=color,
            linestyle=ls,
            linewidth=1.6,
            label=f"{method} (simulated)",
        )
    ax.plot(start[0] * MM, start[1] * MM, "s", color="tab:green", label="start")
    ax.plot(goal[0] * MM, goal[1] * MM, "*", color="tab:orange", markersize=12, label="goal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title("Fig. 4: end-point paths, shaped vs conventional")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out)
    plt.close(fig)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--out", default="fig4_path.png", help="PNG to write (default: %(default)s)")
    run(main, p.parse_args())
