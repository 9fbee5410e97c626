"""Fig. 8 of the paper: the state evolution against the tube, the reference and the tightened bounds.

:func:`plot_states` draws p_x, v_x, theta (axis x, left column) and p_z, v_z (axis z) and the commanded
thrust (right column) over time: the measured state x(k), the nominal z_k(0) with the band
z_k(0) + box(E), the reference r(k), the terminal point z_k(N_k) of each nominal plan at t_k + N_k dt, the
tightened bounds X - E, the touchdown time and the control periods that fell back.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rvhmpc.constants import GRAVITY
from rvhmpc.report._landing_common import (
    C_BOUND,
    C_MEAS,
    C_NOM,
    C_REF,
    C_TERM,
    control_period,
    e_box,
    no_data,
    outcome_text,
    times,
)

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from rvhmpc.mission import LandingResult
    from rvhmpc.mission import StepRecord as StepLog

__all__ = ["plot_states"]

#: Legend entries per row of the figure legend.
_LEGEND_COLUMNS = 5


def plot_states(result: LandingResult) -> Figure:
    """Fig. 8: states against the tube z_k(0) + E, the reference r(k) and the tightened bounds.

    Left column: p_x, v_x, theta (axis x); right column: p_z, v_z (axis z) and the thrust.

    Parameters
    ----------
    result : LandingResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    steps = result.steps
    fig, axs = plt.subplots(3, 2, figsize=(12.0, 8.5), sharex=True)
    panels = [
        ("x", 0, "$p_x$ [m]", 1.0, "m", axs[0, 0]),
        ("x", 1, "$v_x$ [m/s]", 1.0, "m/s", axs[1, 0]),
        ("x", 2, "$\\theta$ (pitch) [deg]", 180.0 / math.pi, "deg", axs[2, 0]),
        ("z", 0, "$p_z$ [m]", 1.0, "m", axs[0, 1]),
        ("z", 1, "$v_z$ [m/s]", 1.0, "m/s", axs[1, 1]),
    ]
    for axis, j, ylabel, scale, unit, ax in panels:
        _draw_state_panel(ax, result, axis, j, ylabel, scale, unit)
    _draw_thrust_panel(axs[2, 1], result)
    for ax in axs.flat:
        if result.touchdown is not None:
            ax.axvline(result.touchdown.time, color="tab:red", lw=0.9, ls=":", label="touchdown")
        _shade_fallbacks(ax, steps, control_period(result))
    for ax in axs[-1]:
        ax.set_xlabel("time t [s]")
    axs[0, 0].set_title("axis x (longitudinal)")
    axs[0, 1].set_title("axis z (vertical)")
    n_labels = _figure_legend(fig, axs.flat)
    fig.suptitle(
        "Fig. 8 - state evolution: measured x, nominal z(0) with tube E, reference r "
        f"({outcome_text(result)})"
    )
    n_rows = math.ceil(n_labels / _LEGEND_COLUMNS)
    fig.tight_layout(rect=(0, 0.035 * n_rows + 0.01, 1, 1))
    return fig


def _series(steps: Sequence[StepLog], axis: str, n: int, dt: float) -> dict[str, NDArray[np.float64]]:
    """Per-step arrays (NaN where missing) of one axis with ``n`` states.

    Returns
    -------
    dict of str to ndarray
        ``"x"`` measured x(k), ``"z0"`` nominal z_k(0), ``"r"`` reference r(k), ``"zN"`` terminal z_k(N_k),
        ``"rN"`` reference r(k + N_k), each (k, n); ``"tN"`` (k,) time t_k + N_k dt [s].
    """
    k = len(steps)
    out = {name: np.full((k, n), np.nan) for name in ("x", "z0", "r", "zN", "rN")}
    out["tN"] = np.full(k, np.nan)
    for i, s in enumerate(steps):
        if axis in s.x:
            out["x"][i] = np.asarray(s.x[axis], dtype=float)[:n]
        ref = s.ref.get(axis) if s.ref else None
        if ref is not None and len(ref):
            out["r"][i] = np.asarray(ref, dtype=float)[0, :n]
        z = (s.z or {}).get(axis)
        if z is not None and len(z):
            z = np.asarray(z, dtype=float)
            out["z0"][i] = z[0, :n]
            out["zN"][i] = z[-1, :n]
            N = len(z) - 1
            out["tN"][i] = s.t + N * dt
            if ref is not None and len(ref) > N:
                out["rN"][i] = np.asarray(ref, dtype=float)[N, :n]
    return out


def _draw_state_panel(
    ax: Axes, result: LandingResult, axis: str, j: int, ylabel: str, scale: float, unit: str
) -> None:
    """State ``j`` of ``axis`` (shown times ``scale`` in ``unit``): tube band, r, z(0), x, z(N), bounds."""
    steps = result.steps
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if not steps:
        no_data(ax)
        return
    t = times(steps)
    n = len(steps[0].x.get(axis, ())) or (3 if axis != "z" else 2)
    s = _series(steps, axis, n, control_period(result))
    lo, hi = e_box(result, axis, n)
    z0 = s["z0"][:, j] * scale
    ax.fill_between(
        t,
        z0 + lo[j] * scale,
        z0 + hi[j] * scale,
        color=C_NOM,
        alpha=0.25,
        lw=0,
        label="tube $z_k(0) \\oplus E$",
    )
    ax.plot(t, s["r"][:, j] * scale, color=C_REF, ls="-.", lw=1.4, label="reference $r(k)$")
    ax.plot(t, z0, color=C_NOM, lw=1.4, label="nominal $z_k(0)$")
    ax.plot(t, s["x"][:, j] * scale, color=C_MEAS, lw=1.6, marker=".", ms=3, label="measured $x(k)$")
    ax.scatter(
        s["tN"],
        s["zN"][:, j] * scale,
        color=C_TERM,
        s=9,
        zorder=3,
        label="terminal $z_k(N_k)$ at $t_k + N_k\\,dt$",
    )
    none_idx = np.flatnonzero(~np.isfinite(s["z0"][:, j]))
    if len(none_idx):
        ax.scatter(
            t[none_idx],
            s["x"][none_idx, j] * scale,
            color="tab:red",
            marker="x",
            s=25,
            zorder=4,
            label="no nominal plan (safe input)",
        )
    ax.relim()
    ax.autoscale_view()
    tube = (result.tubes or {}).get(axis)
    if tube is not None:
        _bound_lines(
            ax, float(tube.z_lo[j]), float(tube.z_hi[j]), scale, unit, "tightened bound $X \\ominus E$"
        )


def _draw_thrust_panel(ax: Axes, result: LandingResult) -> None:
    """Commanded thrust [N], the hover thrust m g and the thrust limit."""
    steps = result.steps
    ax.set_ylabel("thrust $T$ [N]")
    ax.grid(True, alpha=0.3)
    if not steps:
        no_data(ax)
        return
    thrust = np.array([s.thrust for s in steps], dtype=float)
    ax.step(times(steps), thrust, where="post", color=C_MEAS, lw=1.5, label="commanded thrust")
    try:
        mass = float(result.config.vehicle.mass)
        ax.axhline(
            mass * GRAVITY, color="0.5", ls=":", lw=1.0, label=f"hover thrust m g = {mass * GRAVITY:.1f} N"
        )
        t_max = float(result.config.vehicle.max_thrust)
    except AttributeError:
        t_max = math.inf
    ax.relim()
    ax.autoscale_view()
    _bound_lines(ax, math.inf, t_max, 1.0, "N", "max thrust")


def _bound_lines(ax: Axes, lo: float, hi: float, scale: float, unit: str, label: str) -> None:
    """Dashed lines at the finite bounds that fall near the data; off-scale bounds are written as text."""
    y0, y1 = ax.get_ylim()
    span = max(y1 - y0, 1e-9)
    near_lo, near_hi = y0 - 0.6 * span, y1 + 0.6 * span
    off = []
    drawn = False
    for b in (lo, hi):
        if not math.isfinite(b):
            continue
        v = b * scale
        if near_lo <= v <= near_hi:
            ax.axhline(v, color=C_BOUND, ls="--", lw=0.9, label=label if not drawn else None)
            drawn = True
        else:
            off.append(v)
    if off:
        ax.text(
            0.99,
            0.96,
            f"{label}: " + ", ".join(f"{v:+.3g}" for v in off) + f" {unit} (off-scale)",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize=7,
            color="0.3",
            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5},
        )


def _shade_fallbacks(ax: Axes, steps: Sequence[StepLog], dt: float) -> None:
    """Shade the control periods whose step was not 'optimal' (widened window or safe input)."""
    first = True
    for s in steps:
        if s.status != "optimal":
            color = "tab:red" if s.status == "safe-input" else "gold"
            ax.axvspan(
                s.t,
                s.t + dt,
                color=color,
                alpha=0.15,
                lw=0,
                label="fallback step (widened / safe input)" if first else None,
            )
            first = False


def _figure_legend(fig: Figure, axes: Iterable[Axes]) -> int:
    """One legend below the panels with the union of their labels; returns the number of entries."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(
            handles,
            labels,
            loc="lower center",
            ncol=min(_LEGEND_COLUMNS, len(labels)),
            fontsize=8,
            framealpha=0.9,
        )
    return len(labels)
