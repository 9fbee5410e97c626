"""Figures of the double-integrator example (the paper's Fig. 2 and a Fig. 3 analogue).

:func:`write_example_report` writes ``fig2_double_integrator.png``, ``fig3_cost_per_horizon.png`` and
``summary.json`` for the runs of :mod:`rvhmpc.experiments.double_integrator`.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from rvhmpc.experiments.double_integrator import TARGET, X0, DIExample, DIRun
from rvhmpc.mpc.vhmpc import StepResult

__all__ = ["plot_cost_maps", "plot_fig2", "write_example_report"]

log = logging.getLogger(__name__)


def plot_fig2(ex: DIExample, runs: dict[str, DIRun], path: Path) -> Path:
    """Fig. 2: trajectories in the (p, v) plane with X, X - E and the tube along the robust run."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    fig, ax = plt.subplots(figsize=(8, 5))
    lo, hi = ex.X.bounding_box()
    ax.add_patch(Rectangle(lo, *(hi - lo), color="#f4b6b6", alpha=0.5, label=r"$\mathcal{X}$"))
    q = ex.qp_robust
    ax.add_patch(
        Rectangle(
            q.z_lo, *(q.z_hi - q.z_lo), color="#f7e26b", alpha=0.6, label=r"$\mathcal{X}\ominus\mathcal{E}$"
        )
    )
    Ev = ex.E.vertices()
    rob = runs["robust VH-MPC"]
    for i, z0 in enumerate(rob.z0):
        ax.add_patch(
            Polygon(
                Ev + z0,
                closed=True,
                color="#7fb3e6",
                alpha=0.35,
                lw=0,
                label=r"tube $z_k(0)\oplus\mathcal{E}$" if i == 0 else None,
            )
        )
    styles = {"robust VH-MPC": ("C0", "o"), "VH-MPC": ("C3", "s"), "nominal MPC": ("C2", "^")}
    for name, run in runs.items():
        c, m = styles[name]
        ax.plot(run.x[:, 0], run.x[:, 1], "-", color=c, marker=m, ms=3, lw=1.2, label=name)
        if run.infeasible_at is not None:
            p = run.x[-1]
            ax.plot(p[0], p[1], "x", color="magenta", ms=12, mew=3, label=f"{name} infeasible")
    ax.plot(*TARGET, "x", color="green", ms=14, mew=3, label="target $r$")
    ax.plot(*X0, "k*", ms=10, label="$x_0$")
    ax.set_xlabel("position $p$ [m]")
    ax.set_ylabel("velocity $v$ [m/s]")
    ax.set_xlim(lo[0] - 0.3, hi[0] + 0.3)
    ax.set_ylim(lo[1] - 0.3, hi[1] + 0.3)
    ax.set_title("Double integrator to a non-equilibrium target under bounded disturbances (Fig. 2)")
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_cost_maps(maps: dict[float, list[StepResult]], path: Path) -> Path:
    """Fig. 3 analogue: cost of each evaluated horizon per step; chosen (red dots), infeasible (magenta x)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(maps), figsize=(5 * len(maps), 4), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, (gamma, steps) in zip(axes, maps.items()):
        ks, Ns, Js, bad = [], [], [], []
        for k, s in enumerate(steps):
            for N, J in s.cost.items():
                if np.isfinite(J):
                    ks.append(k), Ns.append(N), Js.append(J)
                else:
                    bad.append((k, N))
        sc = ax.scatter(ks, Ns, c=np.log10(np.maximum(Js, 1e-3)), cmap="viridis", s=14)
        ax.plot(range(len(steps)), [s.N for s in steps], "r.", ms=7, label="chosen $N_k$")
        if bad:
            b = np.array(bad)
            ax.plot(b[:, 0], b[:, 1], "x", color="magenta", ms=6, label="infeasible")
        ax.set_title(f"gamma = {gamma}")
        ax.set_xlabel("step k")
        fig.colorbar(sc, ax=ax, label=r"$\log_{10}(J + \gamma N)$")
    axes[0].set_ylabel("horizon N")
    axes[0].legend(loc="upper right", fontsize=8)
    fig.suptitle("Cost of every evaluated horizon (Fig. 3 analogue, UAV x axis, constant reference)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_example_report(
    ex: DIExample, runs: dict[str, DIRun], maps: dict[float, list[StepResult]], out_dir: str | Path
) -> list[Path]:
    """Fig. 2, the Fig. 3 analogue and ``summary.json`` (reached, infeasible step, final state per run)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig2 = plot_fig2(ex, runs, out / "fig2_double_integrator.png")
    fig3 = plot_cost_maps(maps, out / "fig3_cost_per_horizon.png")
    summary = {
        name: {
            "reached_target": run.reached,
            "infeasible_at_step": run.infeasible_at,
            "final_state": run.x[-1].tolist(),
            "steps": int(len(run.x) - 1),
        }
        for name, run in runs.items()
    }
    path = out / "summary.json"
    path.write_text(json.dumps(summary, indent=1))
    for name, s in summary.items():
        log.info(
            "%-14s reached=%s infeasible_at=%s final=%s",
            name,
            s["reached_target"],
            s["infeasible_at_step"],
            np.round(s["final_state"], 3),
        )
    return [fig2, fig3, path]
