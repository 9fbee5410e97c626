"""Figures and a text summary of one landing run (the paper's Figs. 7, 8 and 9, Sec. V-D).

:func:`write_landing_report` writes

``fig7_trajectory_3d.png``
    3D trajectory of the vehicle, the nominal initial states z_k(0) with the projected tube E drawn as
    boxes around them (rectangular because the axes are decoupled), the deck path, the deck at touchdown
    with its attitude, the reference r, and start / touchdown markers (:mod:`.fig7_trajectory`).
``fig8_states.png``
    p_x, v_x, theta and p_z, v_z, thrust over time: the measured state x, the nominal z_k(0) with the
    band z_k(0) + box(E), the reference r(k), the terminal point z_k(N_k) of each nominal plan and the
    tightened bounds X - E (:mod:`.fig8_states`).
``fig9_cost_per_horizon.png``
    Cost of every candidate horizon at every step, the chosen N and the infeasible candidates, and the
    solve time per step (:mod:`.fig9_cost`).
``summary.txt``
    Outcome, touchdown errors, horizon history, fallback count, solve-time statistics and the guarantee
    (residuals in W, x - z_0 in E, the certified touchdown bound beside the tolerances, the verdict:
    :mod:`rvhmpc.mission.guarantee`) (:func:`format_landing_summary`, this module).

Steps without a nominal plan (``z`` is None: safe input), an empty fine trajectory and runs without a
touchdown are all drawn (with what is available) rather than refused.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rvhmpc.config.method import describe_method
from rvhmpc.report._landing_common import control_period, stamp_method
from rvhmpc.report.camera_report import plot_camera
from rvhmpc.report.fig7_trajectory import plot_trajectory_3d
from rvhmpc.report.fig8_states import plot_states
from rvhmpc.report.fig9_cost import plot_cost_per_horizon

if TYPE_CHECKING:  # pragma: no cover - typing only
    from rvhmpc.mission import LandingResult

__all__ = [
    "DPI",
    "compress_horizons",
    "format_landing_summary",
    "plot_cost_per_horizon",
    "plot_states",
    "plot_trajectory_3d",
    "write_landing_report",
]

log = logging.getLogger(__name__)

#: Resolution of the written figures [dots per inch].
DPI = 120


def _fmt_num(v: float | None, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return format(v, spec)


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


def _touchdown_lines(result: LandingResult, td: dict[str, Any] | None) -> list[str]:
    """The touchdown block of the summary: the errors against their tolerances, or the last state."""
    if td is None:
        lines = ["touchdown    : none"]
        if result.steps:
            last = result.steps[-1]
            lines.append(
                f"last state   : t = {last.t:.2f} s, height above deck "
                f"{float(last.position[2] - last.deck_position[2]):.3f} m"
            )
        return lines
    tol = getattr(result.config, "touchdown", None)

    def lim(name: str, unit: str) -> str:
        v = getattr(tol, name, None)
        return f"  (tolerance {v:g} {unit})" if v is not None else ""

    lines = [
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
    return lines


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
        describe_method(cfg).replace("method: ", "method       : ", 1),
    ]
    if summ.get("reasons"):
        lines.append("reasons      : " + "; ".join(str(r) for r in summ["reasons"]))
    deck_kind = getattr(getattr(cfg, "deck", None), "kind", "?")
    ekf = getattr(getattr(cfg, "deck", None), "use_ekf", "?")
    lines.append(
        f"setup        : plant={summ.get('plant')}, deck={deck_kind} (EKF {ekf}), "
        f"solver={summ.get('solver')}, dN={summ.get('dN')}, dt={control_period(result):g} s"
    )
    lines.append("")
    lines += _touchdown_lines(result, summ.get("touchdown"))
    lines.append("")
    steps = result.steps
    t_end = steps[-1].t + control_period(result) if steps else 0.0
    statuses: dict[str, int] = {}
    for s in steps:
        statuses[s.status] = statuses.get(s.status, 0) + 1
    lines += [
        f"control steps: {summ['steps']} ({t_end:.2f} s of flight)",
        f"horizons N*  : {compress_horizons(summ['horizons'])}",
        (
            f"fallbacks    : {summ['fallback_steps']} of {summ['steps']} steps "
            f"({', '.join(f'{k}: {v}' for k, v in sorted(statuses.items())) or 'no steps'})"
        ),
    ]
    st = summ["solve_time_ms"]
    if st["median"] is None:
        lines.append("solve time   : n/a (no steps)")
    else:
        lines.append(
            f"solve time   : median {_fmt_num(st['median'], '.2f')} ms, p99 {_fmt_num(st['p99'], '.2f')} ms, "
            f"max {_fmt_num(st['max'], '.2f')} ms"
        )
    lines.append(f"total cost   : {summ['cumulative_cost']:.6g}")
    if result.tubes:
        lines += ["", *result.guarantee().lines()]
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
        The written files, in the order Fig. 7, Fig. 8, Fig. 9, (camera.png with a camera deck sensor,)
        summary.
    """
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    figures = [
        ("fig7_trajectory_3d.png", plot_trajectory_3d),
        ("fig8_states.png", plot_states),
        ("fig9_cost_per_horizon.png", plot_cost_per_horizon),
    ]
    if result.deck_samples:  # a camera-measured deck: frames and camera vs truth
        figures.append(("camera.png", plot_camera))
    for name, make in figures:
        fig = make(result)
        stamp_method(fig, result.config)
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
