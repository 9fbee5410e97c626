"""Helpers shared by the landing-report figures (Figs. 7, 8, 9) and its summary text.

They read a :class:`~rvhmpc.mission.LandingResult` tolerantly: a step without a nominal plan (``z`` is
None), an axis without a tube, a result without a config all give NaN, zeros or a fallback instead of an
error, so that every figure can be drawn from whatever a run logged.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes

    from rvhmpc.mission import LandingResult
    from rvhmpc.mission import StepRecord as StepLog


#: Colours: measured x, nominal z, reference r, terminal z(N), deck, constraint bounds.
C_MEAS, C_NOM, C_REF, C_TERM, C_DECK, C_BOUND = (
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:purple",
    "0.35",
    "k",
)


def times(steps: Sequence[StepLog]) -> NDArray[np.float64]:
    """(k,) control-step times [s]."""
    return np.array([s.t for s in steps], dtype=float)


def control_period(result: LandingResult) -> float:
    """The control period dt [s]: ``config.mpc.dt``, else the spacing of the first two steps, else 0.05."""
    try:
        return float(result.config.mpc.dt)
    except AttributeError:
        steps = result.steps
        return float(steps[1].t - steps[0].t) if len(steps) > 1 else 0.05


def nominal0(step: StepLog, axis: str) -> NDArray[np.float64] | None:
    """z_k(0) of ``axis`` or None when the step has no nominal plan."""
    z = (step.z or {}).get(axis)
    if z is None:
        return None
    z = np.asarray(z, dtype=float)
    return z[0] if z.ndim == 2 and len(z) else None


def e_box(result: LandingResult, axis: str, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounding box (lo, hi), each (n,), of the RPI set E of ``axis``; zeros when the axis has no tube."""
    tube = (result.tubes or {}).get(axis)
    if tube is None:
        return np.zeros(n), np.zeros(n)
    lo, hi = tube.E.bounding_box()
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def outcome_text(result: LandingResult) -> str:
    """The outcome's value (``"success"``, ``"timeout"``, ...) for a figure title."""
    return getattr(result.outcome, "value", str(result.outcome))


def no_data(ax: Axes, text: str = "no control steps logged") -> None:
    """Write ``text`` in the middle of an empty panel (2D or 3D)."""
    put = getattr(ax, "text2D", ax.text)  # Axes3D.text takes (x, y, z, s)
    put(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def legend(ax: Axes, **kwargs: Any) -> None:
    """A legend, only when something is labelled (avoids matplotlib's empty-legend warning)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)


def stamp_method(fig: Any, cfg: Any) -> None:
    """Write which controller ran in the figure's top right corner: the method and how many departures
    from the paper's problem it has (``summary.txt`` names them, :mod:`rvhmpc.config.method`)."""
    from rvhmpc.config.method import departures, method_name

    n = len(departures(cfg))
    text = f"method: {method_name(cfg)}" + (f" ({n} departures from the paper)" if n else "")
    fig.text(0.995, 0.995, text, ha="right", va="top", fontsize=8, color="0.25")
