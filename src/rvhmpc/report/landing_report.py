"""Figures and a text summary of one landing run (the paper's Figs. 7, 8 and 9, Sec. V-D).

:func:`write_landing_report` writes

``fig7_trajectory_3d.png``
    3D trajectory of the vehicle, the nominal initial states z_k(0) with the projected tube E drawn as
    boxes around them (rectangular because the axes are decoupled), the deck path, the deck at touchdown
    with its attitude, the reference r, and start / touchdown markers.
``fig8_states.png``
    p_x, v_x, theta and p_z, v_z, thrust over time: the measured state x, the nominal z_k(0) with the
    band z_k(0) + box(E), the reference r(k), the terminal point z_k(N_k) of each nominal plan and the
    tightened bounds X - E.
``fig9_cost_per_horizon.png``
    Cost of every candidate horizon at every step, the chosen N and the infeasible candidates, and the
    solve time per step.
``summary.txt``
    Outcome, touchdown errors, horizon history, fallback count and solve-time statistics.

Steps without a nominal plan (``z`` is None: safe input), an empty fine trajectory and runs without a
touchdown are all drawn (with what is available) rather than refused.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import NDArray

from rvhmpc.constants import GRAVITY
from rvhmpc.rotations import euler_to_matrix

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from rvhmpc.mission import LandingResult
    from rvhmpc.mission import StepRecord as StepLog

__all__ = [
    "DECK_SIZE",
    "DPI",
    "compress_horizons",
    "format_landing_summary",
    "plot_cost_per_horizon",
    "plot_states",
    "plot_trajectory_3d",
    "write_landing_report",
]

log = logging.getLogger(__name__)

#: Side of the deck square drawn at touchdown [m].
DECK_SIZE = 0.6
#: Resolution of the written figures [dots per inch].
DPI = 120
#: Approximate number of tube boxes drawn along the 3D trajectory.
N_TUBE_BOXES = 14

_AXES = ("x", "y", "z")
_C_MEAS, _C_NOM, _C_REF, _C_TERM, _C_DECK, _C_BOUND = (
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:purple",
    "0.35",
    "k",
)


# --------------------------------------------------------------------------------------------- helpers
def _times(steps: Sequence[StepLog]) -> NDArray[np.float64]:
    return np.array([s.t for s in steps], dtype=float)


def _dt(result: LandingResult) -> float:
    try:
        return float(result.config.mpc.dt)
    except AttributeError:
        steps = result.steps
        return float(steps[1].t - steps[0].t) if len(steps) > 1 else 0.05


def _nominal0(step: StepLog, axis: str) -> NDArray[np.float64] | None:
    """z_k(0) of ``axis`` or None when the step has no nominal plan."""
    z = (step.z or {}).get(axis)
    if z is None:
        return None
    z = np.asarray(z, dtype=float)
    return z[0] if z.ndim == 2 and len(z) else None


def _e_box(result: LandingResult, axis: str, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounding box (lo, hi) of E of ``axis``; zeros when the axis has no tube."""
    tube = (result.tubes or {}).get(axis)
    if tube is None:
        return np.zeros(n), np.zeros(n)
    lo, hi = tube.E.bounding_box()
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def _series(steps: Sequence[StepLog], axis: str, n: int, dt: float) -> dict[str, NDArray[np.float64]]:
    """Per-step arrays (NaN where missing): measured x, nominal z(0), reference r(k), terminal z(N)."""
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


def _touchdown_pose(result: LandingResult) -> tuple[float, NDArray[np.float64], NDArray[np.float64]] | None:
    """(time, deck centre, deck Euler angles) at touchdown, or at the end of the run without one.

    From the last trajectory sample (a touchdown ends the run at a sample), else from the last step's
    deck estimate.
    """
    traj = _trajectory(result)
    steps = result.steps
    if len(traj):
        last = traj[-1]
        return float(last[0]), last[4:7].copy(), last[7:10].copy()
    if steps:
        last_step = steps[-1]
        return float(last_step.t), np.asarray(last_step.deck_position, float), np.asarray(last_step.deck_euler, float)
    return None


def _trajectory(result: LandingResult) -> NDArray[np.float64]:
    """The fine trajectory as a (k, 10) array [t, p (3), deck p (3), deck Euler (3)] (possibly empty)."""
    if result.trajectory is None:
        return np.zeros((0, 10))
    return np.asarray(result.trajectory, dtype=float).reshape(-1, 10)


def _box_edges(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """The 12 edges of the axis-aligned box [lo, hi] in 3D, as (2, 3) segments."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(corners[i] != corners[j]) == 1:
                edges.append(corners[[i, j]])
    return edges


def _no_data(ax: Axes, text: str = "no control steps logged") -> None:
    put = getattr(ax, "text2D", ax.text)  # Axes3D.text takes (x, y, z, s)
    put(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def _legend(ax: Axes, **kwargs: Any) -> None:
    """A legend, only when something is labelled (avoids matplotlib's empty-legend warning)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)


def _fmt_num(v: float | None, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return format(v, spec)


# ------------------------------------------------------------------------------------------ Fig. 7 (3D)
def plot_trajectory_3d(result: LandingResult) -> Figure:
    """Fig. 7: 3D landing trajectory with the projected tube E around the nominal states z_k(0).

    Parameters
    ----------
    result : LandingResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    steps = result.steps
    fig = plt.figure(figsize=(11.0, 7.5))
    ax = fig.add_subplot(projection="3d")
    pts: list[NDArray[np.float64]] = []  # everything drawn, for the limits

    traj = _trajectory(result)
    if len(traj) and steps:  # the landing only (not the hold before it)
        traj = traj[traj[:, 0] > steps[0].t - 1e-9]
    step_pos = np.array([s.position for s in steps], dtype=float).reshape(-1, 3)
    if len(traj):
        path = traj[:, 1:4]
        if len(step_pos):
            path = np.vstack([step_pos[:1], path])  # the fine trajectory starts after the first step
        deck_path = traj[:, 4:7]
    else:
        path = step_pos
        deck_path = np.array([s.deck_position for s in steps], dtype=float).reshape(-1, 3)

    if len(path):
        ax.plot(*path.T, color=_C_MEAS, lw=1.8, label="vehicle trajectory $x$")
        pts.append(path)
    if len(step_pos):
        ax.scatter(*step_pos.T, color=_C_MEAS, s=6, depthshade=False, label="$x(k)$ at control steps")

    # Nominal initial states z_k(0) and the tube boxes z_k(0) + box(E)_pos.
    z0 = np.full((len(steps), 3), np.nan)
    for i, s in enumerate(steps):
        for j, a in enumerate(_AXES):
            v = _nominal0(s, a)
            if v is not None:
                z0[i, j] = v[0]
    have = np.all(np.isfinite(z0), axis=1)
    if np.any(have):
        zz = np.where(have[:, None], z0, np.nan)
        ax.plot(*zz.T, color=_C_NOM, lw=1.2, ls="--", marker="o", ms=2.5, label="nominal $z_k(0)$")
        pts.append(z0[have])
        lo = np.array([_e_box(result, a, 3)[0][0] for a in _AXES])
        hi = np.array([_e_box(result, a, 3)[1][0] for a in _AXES])
        idx = np.flatnonzero(have)
        stride = max(1, int(math.ceil(len(idx) / N_TUBE_BOXES)))
        chosen = list(idx[::stride])
        if idx[-1] not in chosen:
            chosen.append(idx[-1])
        segs = [e for i in chosen for e in _box_edges(z0[i] + lo, z0[i] + hi)]
        ax.add_collection3d(Line3DCollection(segs, colors=_C_NOM, linewidths=0.7, alpha=0.55))
        ax.plot([], [], color=_C_NOM, lw=0.7, alpha=0.7, label="tube $z_k(0) \\oplus E$ (position box)")
        pts += [z0[chosen] + lo, z0[chosen] + hi]

    # First nominal plan and its terminal target r(N_0).
    first = next((s for s in steps if all((s.z or {}).get(a) is not None for a in _AXES)), None)
    if first is not None:
        plan = np.column_stack([np.asarray(first.z[a], dtype=float)[:, 0] for a in _AXES])
        ax.plot(*plan.T, color=_C_TERM, lw=1.0, ls=":", label=f"nominal plan at t = {first.t:.2f} s")
        n_plan = len(plan) - 1
        if all(first.ref.get(a) is not None and len(first.ref[a]) > n_plan for a in _AXES):
            r_term = np.array([first.ref[a][n_plan][0] for a in _AXES])
            ax.scatter(*r_term, color=_C_REF, marker="*", s=150, depthshade=False, edgecolors="k",
                       linewidths=0.5, label=f"target $r$ at t = {first.t + n_plan * _dt(result):.2f} s")
            pts.append(r_term[None])

    # Reference r(k) along the run.
    r0 = np.array(
        [[s.ref[a][0][0] if s.ref.get(a) is not None else np.nan for a in _AXES] for s in steps], dtype=float
    ).reshape(-1, 3)
    if len(r0) and np.any(np.isfinite(r0)):
        ax.plot(*r0.T, color=_C_REF, lw=1.2, ls="-.", label="reference $r(k)$ (deck + gear height)")
        pts.append(r0[np.all(np.isfinite(r0), axis=1)])

    if len(deck_path):
        ax.plot(*deck_path.T, color=_C_DECK, lw=1.2, label="deck centre path")
        pts.append(deck_path)

    pose = _touchdown_pose(result)
    if pose is not None:
        t_end, c, eul = pose
        R = euler_to_matrix(eul)
        h = DECK_SIZE / 2
        corners = c + (R @ np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]]).T).T
        when = "touchdown" if result.touchdown is not None else "end of run"
        deck = Poly3DCollection([corners], facecolors="0.6", edgecolors="k", linewidths=1.0, alpha=0.45)
        ax.add_collection3d(deck)
        normal = R[:, 2] * 0.25
        ax.quiver(*c, *normal, color="k", lw=1.0, arrow_length_ratio=0.25)
        ax.plot([], [], color="0.6", lw=6, alpha=0.6,
                label=f"deck {DECK_SIZE:.1f} m at {when} (t = {t_end:.2f} s), normal")
        pts.append(corners)

    if len(path):
        ax.scatter(*path[0], color="tab:green", marker="^", s=80, depthshade=False, edgecolors="k",
                   label="start")
        if result.touchdown is not None:
            ax.scatter(*path[-1], color="tab:red", marker="X", s=90, depthshade=False, edgecolors="k",
                       label="touchdown")
        else:
            ax.scatter(*path[-1], color="tab:red", marker="s", s=50, depthshade=False, edgecolors="k",
                       label="end (no touchdown)")

    if pts:
        allp = np.vstack([p.reshape(-1, 3) for p in pts])
        allp = allp[np.all(np.isfinite(allp), axis=1)]
        lo_l, hi_l = allp.min(axis=0), allp.max(axis=0)
        span = np.maximum(hi_l - lo_l, 1e-3)
        floor = 0.3 * span.max()  # equal-ish aspect: true scale, but no axis flatter than 30 %
        span_d = np.maximum(span, floor)
        mid = (lo_l + hi_l) / 2
        pad = 0.06 * span_d.max()
        ax.set_xlim(mid[0] - span_d[0] / 2 - pad, mid[0] + span_d[0] / 2 + pad)
        ax.set_ylim(mid[1] - span_d[1] / 2 - pad, mid[1] + span_d[1] / 2 + pad)
        ax.set_zlim(mid[2] - span_d[2] / 2 - pad, mid[2] + span_d[2] / 2 + pad)
        ax.set_box_aspect(tuple(span_d + 2 * pad), zoom=1.05)
    else:
        _no_data(ax)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=22, azim=-125)
    outcome = getattr(result.outcome, "value", str(result.outcome))
    ax.set_title(f"Fig. 7 - 3D landing trajectory and projected RPI tube E ({outcome})")
    _legend(ax, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, framealpha=0.9)
    fig.subplots_adjust(left=0.03, right=0.7, bottom=0.02, top=0.95)
    return fig


# ---------------------------------------------------------------------------------------- Fig. 8 (states)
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
            ax.axhline(v, color=_C_BOUND, ls="--", lw=0.9, label=label if not drawn else None)
            drawn = True
        else:
            off.append(v)
    if off:
        ax.text(0.99, 0.96, f"{label}: " + ", ".join(f"{v:+.3g}" for v in off) + f" {unit} (off-scale)",
                transform=ax.transAxes, ha="right", va="top", fontsize=7, color="0.3",
                bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5})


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
    t = _times(steps)
    fig, axs = plt.subplots(3, 2, figsize=(12.0, 8.5), sharex=True)
    td = result.touchdown
    panels = [
        ("x", 0, "$p_x$ [m]", 1.0, "m", axs[0, 0]),
        ("x", 1, "$v_x$ [m/s]", 1.0, "m/s", axs[1, 0]),
        ("x", 2, "$\\theta$ (pitch) [deg]", 180.0 / math.pi, "deg", axs[2, 0]),
        ("z", 0, "$p_z$ [m]", 1.0, "m", axs[0, 1]),
        ("z", 1, "$v_z$ [m/s]", 1.0, "m/s", axs[1, 1]),
    ]
    for axis, j, ylabel, scale, unit, ax in panels:
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if not steps:
            _no_data(ax)
            continue
        n = len(steps[0].x.get(axis, ())) or (3 if axis != "z" else 2)
        s = _series(steps, axis, n, _dt(result))
        lo, hi = _e_box(result, axis, n)
        z0 = s["z0"][:, j] * scale
        ax.fill_between(t, z0 + lo[j] * scale, z0 + hi[j] * scale, color=_C_NOM, alpha=0.25, lw=0,
                        label="tube $z_k(0) \\oplus E$")
        ax.plot(t, s["r"][:, j] * scale, color=_C_REF, ls="-.", lw=1.4, label="reference $r(k)$")
        ax.plot(t, z0, color=_C_NOM, lw=1.4, label="nominal $z_k(0)$")
        ax.plot(t, s["x"][:, j] * scale, color=_C_MEAS, lw=1.6, marker=".", ms=3, label="measured $x(k)$")
        ax.scatter(s["tN"], s["zN"][:, j] * scale, color=_C_TERM, s=9, zorder=3,
                   label="terminal $z_k(N_k)$ at $t_k + N_k\\,dt$")
        none_idx = np.flatnonzero(~np.isfinite(s["z0"][:, j]))
        if len(none_idx):
            ax.scatter(t[none_idx], s["x"][none_idx, j] * scale, color="tab:red", marker="x", s=25, zorder=4,
                       label="no nominal plan (safe input)")
        ax.relim()
        ax.autoscale_view()
        tube = (result.tubes or {}).get(axis)
        if tube is not None:
            _bound_lines(ax, float(tube.z_lo[j]), float(tube.z_hi[j]), scale, unit,
                         "tightened bound $X \\ominus E$")

    # Thrust.
    ax = axs[2, 1]
    ax.set_ylabel("thrust $T$ [N]")
    ax.grid(True, alpha=0.3)
    if steps:
        thrust = np.array([s.thrust for s in steps], dtype=float)
        ax.step(t, thrust, where="post", color=_C_MEAS, lw=1.5, label="commanded thrust")
        try:
            mass = float(result.config.vehicle.mass)
            ax.axhline(mass * GRAVITY, color="0.5", ls=":", lw=1.0, label=f"hover thrust m g = {mass * GRAVITY:.1f} N")
            t_max = float(result.config.vehicle.max_thrust)
        except AttributeError:
            t_max = math.inf
        ax.relim()
        ax.autoscale_view()
        _bound_lines(ax, math.inf, t_max, 1.0, "N", "max thrust")
    else:
        _no_data(ax)

    for ax in axs.flat:
        if td is not None:
            ax.axvline(td.time, color="tab:red", lw=0.9, ls=":", label="touchdown")
        _shade_fallbacks(ax, steps, _dt(result))
    for ax in axs[-1]:
        ax.set_xlabel("time t [s]")
    axs[0, 0].set_title("axis x (longitudinal)")
    axs[0, 1].set_title("axis z (vertical)")

    # One legend for the whole figure (union of the labels of every panel).
    handles, labels = [], []
    for ax in axs.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(5, len(labels)), fontsize=8, framealpha=0.9)
    outcome = getattr(result.outcome, "value", str(result.outcome))
    fig.suptitle(f"Fig. 8 - state evolution: measured x, nominal z(0) with tube E, reference r ({outcome})")
    n_rows = int(math.ceil(len(labels) / 5)) if handles else 0
    fig.tight_layout(rect=(0, 0.035 * n_rows + 0.01, 1, 1))
    return fig


def _shade_fallbacks(ax: Axes, steps: Sequence[StepLog], dt: float) -> None:
    """Shade the control periods whose step was not 'optimal' (widened window or safe input)."""
    first = True
    for s in steps:
        if s.status != "optimal":
            color = "tab:red" if s.status == "safe-input" else "gold"
            ax.axvspan(s.t, s.t + dt, color=color, alpha=0.15, lw=0,
                       label="fallback step (widened / safe input)" if first else None)
            first = False


# ---------------------------------------------------------------------------------- Fig. 9 (cost per N)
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
    dt = _dt(result)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10.5, 7.5), sharex=True, layout="constrained",
                                  gridspec_kw={"height_ratios": [2.2, 1.0]})
    tf, nf, cf, ti, ni = [], [], [], [], []
    for s in steps:
        for N, c in (s.cost or {}).items():
            if math.isfinite(c):
                tf.append(s.t)
                nf.append(N)
                cf.append(math.log10(max(c, 1e-12)))
            else:
                ti.append(s.t)
                ni.append(N)
    if tf:
        sc = ax.scatter(tf, nf, c=cf, cmap="viridis", s=22, marker="s", label="feasible candidate (cost)")
        cb = fig.colorbar(sc, ax=[ax, ax2], pad=0.03, fraction=0.04)
        cb.set_label("$\\log_{10}$ total cost $\\gamma N + J_N$ [-]")
    if ti:
        ax.scatter(ti, ni, color="magenta", marker="x", s=18, lw=0.9, label="infeasible candidate")
    if steps:
        t = _times(steps)
        Ns = np.array([s.N for s in steps], dtype=float)
        ok = np.array([s.status != "safe-input" for s in steps])
        ax.plot(t[ok], Ns[ok], color="tab:red", lw=0.8, alpha=0.6)
        ax.scatter(t[ok], Ns[ok], color="tab:red", s=26, zorder=3, edgecolors="k", linewidths=0.4,
                   label="chosen $N^*$")
        if np.any(~ok):
            ax.scatter(t[~ok], Ns[~ok], facecolors="none", edgecolors="tab:red", s=40, zorder=3,
                       label="safe input (no feasible N)")
    else:
        _no_data(ax)
    ax.set_ylabel("horizon N [steps]")
    ax.set_ylim(bottom=0)
    sec = ax.secondary_yaxis("right", functions=(lambda n: n * dt, lambda s: s / dt))
    sec.set_ylabel("horizon N dt [s]")
    ax.grid(True, alpha=0.3)
    if result.touchdown is not None:
        for a in (ax, ax2):
            a.axvline(result.touchdown.time, color="tab:red", lw=0.9, ls=":",
                      label="touchdown" if a is ax else None)
    _legend(ax, loc="upper right", fontsize=8, framealpha=0.9)
    dN = getattr(getattr(result.config, "mpc", None), "dN", None)
    ax.set_title(f"Fig. 9 - cost per candidate horizon and selected horizon (dN = {dN})")

    if steps:
        st = np.array([s.solve_time for s in steps], dtype=float) * 1e3
        ax2.bar(t, st, width=0.8 * dt, color="tab:blue", alpha=0.8, label="solve time per step")
        ax2.axhline(dt * 1e3, color="tab:red", ls="--", lw=1.0, label=f"control period {dt * 1e3:.0f} ms")
        ax2.axhline(float(np.median(st)), color="0.3", ls=":", lw=1.0, label=f"median {np.median(st):.2f} ms")
        pos = st[st > 0]
        if len(pos) and pos.max() / max(pos.min(), 1e-9) > 30:
            ax2.set_yscale("log")
        _legend(ax2, loc="upper right", fontsize=8, framealpha=0.9)
    else:
        _no_data(ax2)
    ax2.set_ylabel("solve time [ms]")
    ax2.set_xlabel("time t [s]")
    ax2.grid(True, alpha=0.3, which="both")
    return fig


# ---------------------------------------------------------------------------------------------- summary
def compress_horizons(horizons: Sequence[int]) -> str:
    """Run-length form of a horizon history: repeats as ``30 x12``, unit decrements as ``29..24``.

    Parameters
    ----------
    horizons : sequence of int

    Returns
    -------
    str
        E.g. ``"30 x12, 29..26, 24..3, 1 x4"``; ``"-"`` for an empty history.
    """
    h = [int(v) for v in horizons]
    if not h:
        return "-"
    parts = []
    i = 0
    while i < len(h):
        j = i
        while j + 1 < len(h) and h[j + 1] == h[i]:
            j += 1
        if j > i:
            parts.append(f"{h[i]} x{j - i + 1}")
            i = j + 1
            continue
        while j + 1 < len(h) and h[j + 1] == h[j] - 1 and not (j + 2 < len(h) and h[j + 2] == h[j + 1]):
            j += 1
        parts.append(f"{h[i]}..{h[j]}" if j > i else f"{h[i]}")
        i = j + 1
    return ", ".join(parts)


def _tube_membership(result: LandingResult) -> tuple[int, int]:
    """(steps with x(k) - z_k(0) in E on every axis, steps with a nominal plan on every axis)."""
    inside = total = 0
    for s in result.steps:
        ok, have = True, True
        for a in _AXES:
            z0 = _nominal0(s, a)
            tube = (result.tubes or {}).get(a)
            if z0 is None or tube is None or a not in s.x:
                have = False
                break
            ok &= bool(tube.E.contains(np.asarray(s.x[a], dtype=float) - z0, tol=1e-6))
        if have:
            total += 1
            inside += ok
    return inside, total


def format_landing_summary(result: LandingResult) -> str:
    """Human-readable summary of a landing run (the text of ``summary.txt``).

    Parameters
    ----------
    result : LandingResult

    Returns
    -------
    str
    """
    summ: dict[str, Any] = result.summary()
    cfg = result.config
    lines = [
        "rvhmpc landing report",
        "=====================",
        f"outcome      : {summ['outcome']} ({'SUCCESS' if summ['success'] else 'FAILURE'})",
        f"message      : {summ['message']}",
    ]
    if summ.get("reasons"):
        lines.append("reasons      : " + "; ".join(str(r) for r in summ["reasons"]))
    deck_kind = getattr(getattr(cfg, "deck", None), "kind", "?")
    ekf = getattr(getattr(cfg, "deck", None), "use_ekf", "?")
    lines.append(
        f"setup        : plant={summ.get('plant')}, deck={deck_kind} (EKF {ekf}), "
        f"solver={summ.get('solver')}, dN={summ.get('dN')}, dt={_dt(result):g} s"
    )
    lines.append("")
    td = summ.get("touchdown")
    if td is None:
        lines.append("touchdown    : none")
        if result.steps:
            last = result.steps[-1]
            lines.append(
                f"last state   : t = {last.t:.2f} s, height above deck "
                f"{float(last.position[2] - last.deck_position[2]):.3f} m"
            )
    else:
        tol = getattr(cfg, "touchdown", None)

        def lim(name: str, unit: str) -> str:
            v = getattr(tol, name, None)
            return f"  (tolerance {v:g} {unit})" if v is not None else ""

        lines += [
            "touchdown",
            f"  time               : {td['time_s']:.3f} s",
            f"  position error     : {td['position_error_m']:.3f} m{lim('position', 'm')}",
            f"  normal speed       : {td['normal_speed_mps']:.3f} m/s{lim('normal_speed', 'm/s')}",
            f"  tangential speed   : {td['tangential_speed_mps']:.3f} m/s{lim('tangential_speed', 'm/s')}",
            f"  attitude error     : {td['attitude_error_deg']:.2f} deg{lim('attitude_deg', 'deg')}",
        ]
        off = getattr(result.touchdown, "position_offset_deck", None)
        if off is not None:
            lines.append(f"  offset (deck frame): ({off[0]:+.3f}, {off[1]:+.3f}) m")
    lines.append("")
    steps = result.steps
    t_end = steps[-1].t + _dt(result) if steps else 0.0
    statuses: dict[str, int] = {}
    for s in steps:
        statuses[s.status] = statuses.get(s.status, 0) + 1
    lines += [
        f"control steps: {summ['steps']} ({t_end:.2f} s of flight)",
        f"horizons N*  : {compress_horizons(summ['horizons'])}",
        f"fallbacks    : {summ['fallback_steps']} of {summ['steps']} steps "
        f"({', '.join(f'{k}: {v}' for k, v in sorted(statuses.items())) or 'no steps'})",
    ]
    inside, total = _tube_membership(result)
    if total:
        lines.append(f"tube         : x(k) - z_k(0) in E at {inside} of {total} steps with a nominal plan")
    st = summ["solve_time_ms"]
    if st["median"] is None:
        lines.append("solve time   : n/a (no steps)")
    else:
        lines.append(
            f"solve time   : median {_fmt_num(st['median'], '.2f')} ms, p99 {_fmt_num(st['p99'], '.2f')} ms, "
            f"max {_fmt_num(st['max'], '.2f')} ms"
        )
    lines.append(f"total cost   : {summ['cumulative_cost']:.6g}")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------------ entry
def write_landing_report(result: LandingResult, out_dir: str | Path) -> list[Path]:
    """Write Figs. 7, 8, 9 (PNG) and ``summary.txt`` of one landing run.

    Parameters
    ----------
    result : LandingResult
    out_dir : str or Path
        Created if missing.

    Returns
    -------
    list of Path
        The written files, in the order Fig. 7, Fig. 8, Fig. 9, summary.
    """
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    for name, make in (
        ("fig7_trajectory_3d.png", plot_trajectory_3d),
        ("fig8_states.png", plot_states),
        ("fig9_cost_per_horizon.png", plot_cost_per_horizon),
    ):
        fig = make(result)
        path = out / name
        try:
            fig.savefig(path, dpi=DPI)
        finally:
            plt.close(fig)
        files.append(path)
        log.debug("wrote %s", path)
    path = out / "summary.txt"
    path.write_text(format_landing_summary(result), encoding="utf-8")
    files.append(path)
    log.info("landing report: %d files in %s", len(files), out)
    return files
