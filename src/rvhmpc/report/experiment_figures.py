"""Figures of the paper experiments' reports (matplotlib, written to files only).

One function per experiment, ``fig_NAME(result, path)``, drawing our figures beside the paper's where
the paper has numbers; :mod:`rvhmpc.report.experiment_report` calls them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["fig_feasibility", "fig_fig3", "fig_hardware", "fig_table2", "pyplot"]


def pyplot():
    """matplotlib.pyplot on a file backend (Agg unless a file backend is set)."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_table2(result: Any, path: Path) -> None:
    """Table II: solve time (log scale), landing time and total cost per dN, ours beside the paper's."""
    plt = pyplot()
    rows = result.rows
    x = np.arange(len(rows))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    pairs = [
        ("solve_ms", "paper_solve_ms", "solve time [ms]"),
        ("landing_time", "paper_landing_time", "landing time [s]"),
        ("total_cost_k", "paper_total_cost_k", r"total cost $\times 10^3$"),
    ]
    for ax, (ours, paper, label) in zip(axes, pairs):
        ax.errorbar(
            x - 0.1,
            [getattr(r, ours).mean for r in rows],
            [getattr(r, ours).std for r in rows],
            fmt="o",
            label="ours",
        )
        pm = [getattr(r, paper).mean for r in rows]
        ax.errorbar(
            x + 0.1,
            [np.nan if v is None else v for v in pm],
            [np.nan if getattr(r, paper).std is None else getattr(r, paper).std for r in rows],
            fmt="s",
            label="paper (Pi 5)" if ours == "solve_ms" else "paper",
        )
        ax.set_xticks(x, [r.dN for r in rows])
        ax.set_xlabel(r"$\Delta N$")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    axes[0].set_yscale("log")
    fig.suptitle("Table II: ours beside the paper")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_fig3(result: Any, path: Path) -> None:
    """Fig. 3: the cost of every evaluated horizon at every step, one panel per gamma."""
    plt = pyplot()
    gammas = [r.gamma for r in result.runs]
    fig, axes = plt.subplots(1, len(gammas), figsize=(4.2 * len(gammas), 3.8), sharey=True, squeeze=False)
    for ax, g in zip(axes[0], gammas):
        cs = [c for c in result.costs if c.gamma == g]
        ok = [c for c in cs if math.isfinite(c.cost)]
        bad = [c for c in cs if not math.isfinite(c.cost)]
        if ok:
            sc = ax.scatter(
                [c.k for c in ok], [c.N for c in ok], c=np.log10([max(c.cost, 1e-3) for c in ok]), s=12
            )
            fig.colorbar(sc, ax=ax, label=r"$\log_{10}(J + \gamma N)$")
        ch = [c for c in cs if c.chosen]
        ax.plot([c.k for c in ch], [c.N for c in ch], "r.", ms=7, label="chosen $N_k$")
        if bad:
            ax.plot([c.k for c in bad], [c.N for c in bad], "mx", ms=5, label="infeasible")
        ax.set_title(f"gamma = {g:g}")
        ax.set_xlabel("step k")
    axes[0][0].set_ylabel("horizon N")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Fig. 3: cost of every evaluated horizon")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_feasibility(result: Any, path: Path) -> None:
    """Sec. V-B: our feasible intervals (blue) beside the paper's (black), per case, variant and axis."""
    plt = pyplot()
    cases = list(dict.fromkeys(r.case for r in result.rows))
    fig, axes = plt.subplots(1, len(cases), figsize=(6.5 * len(cases), 4), squeeze=False)
    for ax, case in zip(axes[0], cases):
        rows = [r for r in result.rows if r.case == case]
        labels = []
        for i, r in enumerate(rows):
            labels.append(f"{r.variant} {r.axis}")
            if math.isfinite(r.lo) and math.isfinite(r.hi):
                ax.plot([r.lo, r.hi], [i, i], "-", lw=5, color="C0")
            ax.plot([r.paper_lo, r.paper_hi], [i + 0.25, i + 0.25], "-", lw=2, color="k")
        ax.set_yticks(range(len(rows)), labels, fontsize=7)
        ax.set_xlabel("start offset from the target [m] (blue: ours, black: paper)")
        ax.set_title(case)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_hardware(result: Any, path: Path) -> None:
    """The Stewart-platform landings: position error against landing time, landed or failed."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for ok, c, lab in ((True, "C2", "landed"), (False, "C3", "failed")):
        rs = [r for r in result.runs if r.success == ok and math.isfinite(r.position_error)]
        ax.scatter([r.landing_time for r in rs], [r.position_error for r in rs], c=c, label=lab, s=18)
    ax.set_xlabel("landing time [s]")
    ax.set_ylabel("position error [m]")
    ax.legend()
    ax.set_title("Stewart platform landings")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
