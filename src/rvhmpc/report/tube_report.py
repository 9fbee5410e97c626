"""Text report of a tube design (``rvhmpc tube``)."""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as np

from rvhmpc.config import Config
from rvhmpc.mission.guarantee import PredictionBound, load_prediction_bound, touchdown_bound
from rvhmpc.models import INPUT_NAMES, STATE_NAMES
from rvhmpc.tube.design import AxisTube

__all__ = ["format_guarantee", "format_tube_report", "touchdown_bound", "tube_design_report"]


def _fmt(v: np.ndarray) -> str:
    items = ("inf" if np.isinf(x) and x > 0 else "-inf" if np.isinf(x) else f"{x:.4g}" for x in v)
    return "[" + ", ".join(items) + "]"


def format_tube_report(tubes: Mapping[str, AxisTube]) -> str:
    """One block per axis: facets, LP time, certificate margin, box bounds of E, tightened sets, mRPI size."""
    lines = []
    for name, t in tubes.items():
        lo, hi = t.E_bounds()
        klo, khi = t.KE_bounds()
        vol_ratio = ""
        if t.mrpi is not None and t.mrpi.s > 0:
            from rvhmpc.sets import Polytope

            outer = Polytope(t.mrpi.D, t.mrpi.h)
            try:
                vol_ratio = f", volume ratio {t.E.volume() / outer.volume():.3g}"
            except Exception:  # volume is a convenience figure only
                vol_ratio = ""
        states = ", ".join(STATE_NAMES[name]) if name in STATE_NAMES else ""
        lines += [
            f"axis {name}  state ({states}), input {INPUT_NAMES.get(name, ('u',))[0]}",
            f"  K = {_fmt(t.K.ravel())}   rho(A+BK) = {max(abs(np.linalg.eigvals(t.A_cl))):.4f}",
            f"  W: w_max = {_fmt(t.W.w_max)} mapped by G (discrete bound per step)",
            f"  E: {t.E.n_constraints} facets, one-step LP {1e3 * t.lp_time:.1f} ms, "
            f"certificate min margin {t.certificate.min_margin:.3e} (tol {t.certificate.tol:.0e}): "
            f"{'CERTIFIED' if t.certificate.ok else 'FAILED'}",
            f"  E box:  hi = {_fmt(hi)}  lo = {_fmt(lo)}",
            f"  K E:    [{_fmt(klo)}, {_fmt(khi)}]",
            f"  X - E:  [{_fmt(t.z_lo)}, {_fmt(t.z_hi)}]   (X: |x| <= {_fmt(t.x_max)})",
            f"  U - KE: [{_fmt(t.v_lo)}, {_fmt(t.v_hi)}]   (U: |u| <= {_fmt(t.u_max)})",
        ]
        if t.mrpi is not None:
            lines.append(
                f"  vs mRPI outer approx. (Rakovic 2005, s={t.mrpi.s}, alpha={t.mrpi.alpha:.1e}): "
                f"mean facet ratio h_E/h_mRPI = {t.mrpi_ratio():.3f}{vol_ratio}"
            )
        lines.append("")
    return "\n".join(lines)


def format_guarantee(
    tubes: Mapping[str, AxisTube],
    tolerances: Mapping[str, float],
    feasible: list[tuple[float, float]] | None = None,
    prediction: PredictionBound | None = None,
) -> str:
    """The guarantee of a tube set: its gain and W source, the touchdown bound beside the tolerances
    (``[touchdown]``: position, normal_speed, tangential_speed, attitude_deg), the bound being E's
    projection plus ``prediction``'s deck prediction error bound when given
    (:func:`rvhmpc.mission.guarantee.touchdown_bound`), and, when given, the feasible region from hover
    (Sec. V-B, per axis x, y, z) [m]."""
    lines = ["guarantee (Proposition 1 while every residual stays in W):"]
    for name, t in tubes.items():
        share = "" if t.input_share is None else f", K E within {t.input_share:g} of U"
        lines.append(f"  axis {name}: gain {t.gain}{share}; W from {t.w_source}")
    bound = touchdown_bound(tubes, prediction)
    what = (
        "E's projection; the deck prediction error is not in it"
        if prediction is None
        else f"E's projection + the deck prediction error, {100 * prediction.coverage:g} % of predictions"
    )
    lines.append(f"  guaranteed touchdown bound ({what}):")
    for key, unit in (("position", "m"), ("tangential_speed", "m/s"), ("normal_speed", "m/s"),
                      ("attitude_deg", "deg")):  # fmt: skip
        tol = tolerances[key]
        verdict = "inside" if bound[key] <= tol else "OUTSIDE"
        lines.append(f"    {key:<17} {bound[key]:8.4g} {unit:<4} tolerance {tol:g} {unit}: {verdict}")
    if feasible is not None:
        cells = ", ".join(f"{a} [{lo:.3g}, {hi:.3g}]" for a, (lo, hi) in zip("xyz", feasible))
        lines.append(f"  feasible start offsets from hover over a flat deck (Sec. V-B) [m]: {cells}")
    return "\n".join(lines) + "\n"


def tube_design_report(cfg: Config, tubes: Mapping[str, AxisTube], feasibility: bool = True) -> str:
    """``rvhmpc tube``'s report: :func:`format_tube_report`, then :func:`format_guarantee` with the
    ``[touchdown]`` tolerances and (``feasibility``) the feasible region from hover (Sec. V-B)."""
    from rvhmpc.experiments.wdata import hover_feasible_region

    feasible = hover_feasible_region(cfg, tubes) if feasibility else None
    tol = dataclasses.asdict(cfg.touchdown)
    return format_tube_report(tubes) + format_guarantee(tubes, tol, feasible, load_prediction_bound(cfg))
