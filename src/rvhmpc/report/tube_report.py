"""Text report of a tube design (``rvhmpc tube``)."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from rvhmpc.models import INPUT_NAMES, STATE_NAMES
from rvhmpc.tube.design import AxisTube

__all__ = ["format_tube_report"]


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
