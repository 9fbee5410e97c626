"""Fig. 7 of the paper: the 3D landing trajectory with the projected tube E around the nominal states.

:func:`plot_trajectory_3d` draws, in this order (later artists on top): the vehicle path and its samples
at the control steps, the nominal initial states z_k(0) with boxes z_k(0) + box(E) (rectangular because
the axes are decoupled), the first nominal plan and its terminal target r(N_0), the reference r(k), the
deck-centre path, the deck at touchdown (or at the end of the run) with its normal, and the start / end
markers. The axis limits give every axis its true scale but none flatter than 30 % of the largest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rvhmpc.models import AXES
from rvhmpc.report._landing_common import (
    C_DECK,
    C_MEAS,
    C_NOM,
    C_REF,
    C_TERM,
    control_period,
    e_box,
    legend,
    no_data,
    nominal0,
    outcome_text,
)
from rvhmpc.rotations import euler_to_matrix

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D

    from rvhmpc.mission import LandingResult
    from rvhmpc.mission import StepRecord as StepLog

__all__ = ["N_TUBE_BOXES", "deck_outline", "plot_trajectory_3d"]

#: Approximate number of tube boxes drawn along the 3D trajectory.
N_TUBE_BOXES = 14

_Points = list[NDArray[np.float64]]  # arrays of 3D points drawn, each (k, 3), for the axis limits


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

    steps = result.steps
    fig = plt.figure(figsize=(11.0, 7.5))
    ax = fig.add_subplot(projection="3d")
    path, deck_path, step_pos = _paths(result)
    pts: _Points = []
    pts += _draw_vehicle_path(ax, path, step_pos)
    pts += _draw_tube(ax, result)
    pts += _draw_first_plan(ax, result)
    pts += _draw_reference(ax, steps)
    if len(deck_path):
        ax.plot(*deck_path.T, color=C_DECK, lw=1.2, label="deck centre path")
        pts.append(deck_path)
    pts += _draw_final_deck(ax, result)
    _draw_start_end(ax, path, touched_down=result.touchdown is not None)
    if pts:
        _set_limits(ax, pts)
    else:
        no_data(ax)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=22, azim=-125)
    ax.set_title(f"Fig. 7 - 3D landing trajectory and projected RPI tube E ({outcome_text(result)})")
    legend(ax, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, framealpha=0.9)
    fig.subplots_adjust(left=0.03, right=0.7, bottom=0.02, top=0.95)
    return fig


# ------------------------------------------------------------------------------------------- the data
def _paths(
    result: LandingResult,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(vehicle path, deck-centre path, vehicle position at the control steps), each (k, 3) [m].

    From the fine trajectory of the landing (the hold before the first control step is cut off),
    prefixed with the first step's position; from the control steps when there is no fine trajectory.
    """
    steps = result.steps
    track = result.track
    if len(track) and steps:  # the landing only (not the hold before it)
        track = track.after(steps[0].t)
    step_pos = np.array([s.position for s in steps], dtype=float).reshape(-1, 3)
    if len(track):
        path = track.position
        if len(step_pos):
            path = np.vstack([step_pos[:1], path])  # the fine trajectory starts after the first step
        deck_path = track.deck_position
    else:
        path = step_pos
        deck_path = np.array([s.deck_position for s in steps], dtype=float).reshape(-1, 3)
    return path, deck_path, step_pos


def _nominal_positions(steps: Sequence[StepLog]) -> NDArray[np.float64]:
    """(k, 3) positions of z_k(0) [m]; a row is NaN where an axis has no nominal plan."""
    z0 = np.full((len(steps), 3), np.nan)
    for i, s in enumerate(steps):
        for j, a in enumerate(AXES):
            v = nominal0(s, a)
            if v is not None:
                z0[i, j] = v[0]
    return z0


def _touchdown_pose(result: LandingResult) -> tuple[float, NDArray[np.float64], NDArray[np.float64]] | None:
    """(time, deck centre, deck Euler angles) at touchdown, or at the end of the run without one.

    From the last trajectory sample (a touchdown ends the run at a sample), else from the last step's
    deck estimate.
    """
    track = result.track
    steps = result.steps
    if len(track):
        return float(track.t[-1]), track.deck_position[-1].copy(), track.deck_euler[-1].copy()
    if steps:
        last_step = steps[-1]
        return (
            float(last_step.t),
            np.asarray(last_step.deck_position, float),
            np.asarray(last_step.deck_euler, float),
        )
    return None


def _box_edges(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """The 12 edges of the axis-aligned box [lo, hi] in 3D, as (2, 3) segments."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(corners[i] != corners[j]) == 1:
                edges.append(corners[[i, j]])
    return edges


# --------------------------------------------------------------------------------- one layer each
def _draw_vehicle_path(ax: Axes3D, path: NDArray[np.float64], step_pos: NDArray[np.float64]) -> _Points:
    """The vehicle trajectory x and its samples x(k) at the control steps."""
    if len(path):
        ax.plot(*path.T, color=C_MEAS, lw=1.8, label="vehicle trajectory $x$")
    if len(step_pos):
        ax.scatter(*step_pos.T, color=C_MEAS, s=6, depthshade=False, label="$x(k)$ at control steps")
    return [path] if len(path) else []


def _draw_tube(ax: Axes3D, result: LandingResult) -> _Points:
    """Nominal initial states z_k(0) and about :data:`N_TUBE_BOXES` tube boxes z_k(0) + box(E)_pos."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    z0 = _nominal_positions(result.steps)
    have = np.all(np.isfinite(z0), axis=1)
    if not np.any(have):
        return []
    zz = np.where(have[:, None], z0, np.nan)
    ax.plot(*zz.T, color=C_NOM, lw=1.2, ls="--", marker="o", ms=2.5, label="nominal $z_k(0)$")
    lo = np.array([e_box(result, a, 3)[0][0] for a in AXES])
    hi = np.array([e_box(result, a, 3)[1][0] for a in AXES])
    idx = np.flatnonzero(have)
    stride = max(1, math.ceil(len(idx) / N_TUBE_BOXES))
    chosen = list(idx[::stride])
    if idx[-1] not in chosen:
        chosen.append(idx[-1])
    segs = [e for i in chosen for e in _box_edges(z0[i] + lo, z0[i] + hi)]
    ax.add_collection3d(Line3DCollection(segs, colors=C_NOM, linewidths=0.7, alpha=0.55))
    ax.plot([], [], color=C_NOM, lw=0.7, alpha=0.7, label="tube $z_k(0) \\oplus E$ (position box)")
    return [z0[have], z0[chosen] + lo, z0[chosen] + hi]


def _draw_first_plan(ax: Axes3D, result: LandingResult) -> _Points:
    """The first complete nominal plan z_0(0..N_0) and its terminal target r(N_0)."""
    first = next((s for s in result.steps if all((s.z or {}).get(a) is not None for a in AXES)), None)
    if first is None:
        return []
    plan = np.column_stack([np.asarray(first.z[a], dtype=float)[:, 0] for a in AXES])
    ax.plot(*plan.T, color=C_TERM, lw=1.0, ls=":", label=f"nominal plan at t = {first.t:.2f} s")
    n_plan = len(plan) - 1
    if not all(first.ref.get(a) is not None and len(first.ref[a]) > n_plan for a in AXES):
        return []
    r_term = np.array([first.ref[a][n_plan][0] for a in AXES])
    ax.scatter(
        *r_term,
        color=C_REF,
        marker="*",
        s=150,
        depthshade=False,
        edgecolors="k",
        linewidths=0.5,
        label=f"target $r$ at t = {first.t + n_plan * control_period(result):.2f} s",
    )
    return [r_term[None]]


def _draw_reference(ax: Axes3D, steps: Sequence[StepLog]) -> _Points:
    """The reference r(k) along the run (deck pose + gear height)."""
    r0 = np.array(
        [[s.ref[a][0][0] if s.ref.get(a) is not None else np.nan for a in AXES] for s in steps], dtype=float
    ).reshape(-1, 3)
    if not (len(r0) and np.any(np.isfinite(r0))):
        return []
    ax.plot(*r0.T, color=C_REF, lw=1.2, ls="-.", label="reference $r(k)$ (deck + gear height)")
    return [r0[np.all(np.isfinite(r0), axis=1)]]


def deck_outline(
    center: NDArray[np.float64], euler: NDArray[np.float64], size: tuple[float, float]
) -> NDArray[np.float64]:
    """(4, 3) corners [m] of the deck surface ``size`` = (length, width) [m] centred at ``center`` with
    the deck's Euler angles [rad]: its edges along the deck frame's x and y axes."""
    hx, hy = size[0] / 2, size[1] / 2
    local = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
    return np.asarray(center, float) + local @ euler_to_matrix(euler).T


def _draw_final_deck(ax: Axes3D, result: LandingResult) -> _Points:
    """The deck surface the landing is scored on (``deck.size``: length x width, in the deck frame) at
    touchdown (or at the end of the run), and its normal."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    pose = _touchdown_pose(result)
    if pose is None:
        return []
    t_end, c, eul = pose
    R = euler_to_matrix(eul)
    length, width = (float(v) for v in result.config.deck.size)
    corners = deck_outline(c, eul, (length, width))
    when = "touchdown" if result.touchdown is not None else "end of run"
    deck = Poly3DCollection([corners], facecolors="0.6", edgecolors="k", linewidths=1.0, alpha=0.45)
    ax.add_collection3d(deck)
    normal = R[:, 2] * 0.25
    ax.quiver(*c, *normal, color="k", lw=1.0, arrow_length_ratio=0.25)
    ax.plot(
        [],
        [],
        color="0.6",
        lw=6,
        alpha=0.6,
        label=f"deck {length:g} x {width:g} m at {when} (t = {t_end:.2f} s), normal",
    )
    return [corners]


def _draw_start_end(ax: Axes3D, path: NDArray[np.float64], *, touched_down: bool) -> None:
    """Start marker and touchdown (or end-of-run) marker on the vehicle path."""
    if not len(path):
        return
    ax.scatter(*path[0], color="tab:green", marker="^", s=80, depthshade=False, edgecolors="k", label="start")
    if touched_down:
        ax.scatter(
            *path[-1], color="tab:red", marker="X", s=90, depthshade=False, edgecolors="k", label="touchdown"
        )
    else:
        ax.scatter(
            *path[-1],
            color="tab:red",
            marker="s",
            s=50,
            depthshade=False,
            edgecolors="k",
            label="end (no touchdown)",
        )


def _set_limits(ax: Axes3D, pts: _Points) -> None:
    """Limits around everything drawn: true scale, but no axis flatter than 30 % of the largest span."""
    allp = np.vstack([p.reshape(-1, 3) for p in pts])
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo_l, hi_l = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi_l - lo_l, 1e-3)
    floor = 0.3 * span.max()
    span_d = np.maximum(span, floor)
    mid = (lo_l + hi_l) / 2
    pad = 0.06 * span_d.max()
    ax.set_xlim(mid[0] - span_d[0] / 2 - pad, mid[0] + span_d[0] / 2 + pad)
    ax.set_ylim(mid[1] - span_d[1] / 2 - pad, mid[1] + span_d[1] / 2 + pad)
    ax.set_zlim(mid[2] - span_d[2] / 2 - pad, mid[2] + span_d[2] / 2 + pad)
    ax.set_box_aspect(tuple(span_d + 2 * pad), zoom=1.05)
