"""Fig. 9 of the paper: the cost of every candidate horizon at every step, and the solve time per step.

:func:`plot_cost_per_horizon` draws, on top, each candidate horizon N of each step coloured by
log10 of its total cost gamma N + J_N (eq. 13), the infeasible candidates and the chosen N*; below, the
solve time of each step against the control period and the median.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rvhmpc.report._landing_common import control_period, legend, no_data, times

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from rvhmpc.mission import LandingResult
    from rvhmpc.mission import StepRecord as StepLog

__all__ = ["plot_cost_per_horizon"]

#: Cost floor before the log10 of the colour scale (a zero cost is drawn at -12).
_COST_FLOOR = 1e-12
#: Solve-time axis turns logarithmic when max / min of the positive times exceeds this ratio.
_LOG_SCALE_RATIO = 30


def plot_cost_per_horizon(result: LandingResult) -> Figure:
    """Fig. 9: cost of every candidate horizon per step, the chosen N, infeasible candidates; solve times.

    Parameters
    ----------
    result : LandingResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    steps = result.steps
    dt = control_period(result)
    fig, (ax, ax2) = plt.subplots(
        2,
        1,
        figsize=(10.5, 7.5),
        sharex=True,
        layout="constrained",
        gridspec_kw={"height_ratios": [2.2, 1.0]},
    )
    _draw_candidates(fig, ax, ax2, steps)
    if steps:
        _draw_chosen(ax, steps)
    else:
        no_data(ax)
    ax.set_ylabel("horizon N [steps]")
    ax.set_ylim(bottom=0)
    sec = ax.secondary_yaxis("right", functions=(lambda n: n * dt, lambda s: s / dt))
    sec.set_ylabel("horizon N dt [s]")
    ax.grid(True, alpha=0.3)
    if result.touchdown is not None:
        for a in (ax, ax2):
            a.axvline(
                result.touchdown.time, color="tab:red", lw=0.9, ls=":", label="touchdown" if a is ax else None
            )
    legend(ax, loc="upper right", fontsize=8, framealpha=0.9)
    dN = getattr(getattr(result.config, "mpc", None), "dN", None)
    ax.set_title(f"Fig. 9 - cost per candidate horizon and selected horizon (dN = {dN})")
    if steps:
        _draw_solve_times(ax2, steps, dt)
    else:
        no_data(ax2)
    ax2.set_ylabel("solve time [ms]")
    ax2.set_xlabel("time t [s]")
    ax2.grid(True, alpha=0.3, which="both")
    return fig


def _draw_candidates(fig: Figure, ax: Axes, ax2: Axes, steps: Sequence[StepLog]) -> None:
    """Every (t_k, N) candidate: feasible ones coloured by log10 cost (colour bar beside both panels),
    infeasible ones (infinite cost) as crosses."""
    tf, nf, cf, ti, ni = [], [], [], [], []
    for s in steps:
        for N, c in (s.cost or {}).items():
            if math.isfinite(c):
                tf.append(s.t)
                nf.append(N)
                cf.append(math.log10(max(c, _COST_FLOOR)))
            else:
                ti.append(s.t)
                ni.append(N)
    if tf:
        sc = ax.scatter(tf, nf, c=cf, cmap="viridis", s=22, marker="s", label="feasible candidate (cost)")
        cb = fig.colorbar(sc, ax=[ax, ax2], pad=0.03, fraction=0.04)
        cb.set_label("$\\log_{10}$ total cost $\\gamma N + J_N$ [-]")
    if ti:
        ax.scatter(ti, ni, color="magenta", marker="x", s=18, lw=0.9, label="infeasible candidate")


def _draw_chosen(ax: Axes, steps: Sequence[StepLog]) -> None:
    """The chosen horizon N* per step; steps that applied the safe input as open circles."""
    t = times(steps)
    Ns = np.array([s.N for s in steps], dtype=float)
    ok = np.array([s.status != "safe-input" for s in steps])
    ax.plot(t[ok], Ns[ok], color="tab:red", lw=0.8, alpha=0.6)
    ax.scatter(
        t[ok], Ns[ok], color="tab:red", s=26, zorder=3, edgecolors="k", linewidths=0.4, label="chosen $N^*$"
    )
    if np.any(~ok):
        ax.scatter(
            t[~ok],
            Ns[~ok],
            facecolors="none",
            edgecolors="tab:red",
            s=40,
            zorder=3,
            label="safe input (no feasible N)",
        )


def _draw_solve_times(ax: Axes, steps: Sequence[StepLog], dt: float) -> None:
    """Solve time per step [ms] as bars, the control period and the median."""
    t = times(steps)
    st = np.array([s.solve_time for s in steps], dtype=float) * 1e3
    ax.bar(t, st, width=0.8 * dt, color="tab:blue", alpha=0.8, label="solve time per step")
    ax.axhline(dt * 1e3, color="tab:red", ls="--", lw=1.0, label=f"control period {dt * 1e3:.0f} ms")
    ax.axhline(float(np.median(st)), color="0.3", ls=":", lw=1.0, label=f"median {np.median(st):.2f} ms")
    pos = st[st > 0]
    if len(pos) and pos.max() / max(pos.min(), 1e-9) > _LOG_SCALE_RATIO:
        ax.set_yscale("log")
    legend(ax, loc="upper right", fontsize=8, framealpha=0.9)
